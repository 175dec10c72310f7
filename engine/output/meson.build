dx_engine_src += files('output_csv.c', 'output_vtk.c', 'output_fs.c', 'run_row.c')
