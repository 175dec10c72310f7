dx_engine_src += files('xfem_mesh.c', 'xfem_enrich.c', 'xfem_assemble.c', 'xfem_solve.c',
                       'xfem_sif.c', 'xfem_criteria.c', 'xfem_grow.c', 'xfem_body.c',
                       'xfem_brazilian.c', 'xfem_scene.c', 'xfem_flaw.c')
