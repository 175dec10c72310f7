dx_engine_src += files('sim.c', 'checkpoint.c', 'run.c')
