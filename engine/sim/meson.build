dx_engine_src += files('checkpoint.c', 'run.c')
