# One module per file; a file listed here that does not exist yet is skipped.
foreach f : ['error.c', 'polygon.c', 'polygon_check.c', 'json.c', 'scene.c', 'world.c', 'pipeline.c', 'contacts.c',
             'generate.c', 'protocol_shear.c', 'servo.c', 'checkpoint.c',
             'analysis.c', 'output_csv.c', 'output_vtk.c', 'output_runjson.c',
             'profile.c', 'run.c', 'output_fs.c', 'run_row.c', 'breakage.c', 'split.c',
             'xfem_mesh.c', 'xfem_enrich.c', 'xfem_assemble.c', 'xfem_solve.c',
             'xfem_sif.c', 'xfem_criteria.c', 'xfem_grow.c', 'xfem_body.c',
             'xfem_brazilian.c', 'xfem_scene.c']
  if fs.exists(f)
    dx_engine_src += files(f)
  endif
endforeach
