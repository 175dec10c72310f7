dx_engine_src += files('sim.c', 'sim_ranks.c', 'sim_row.c', 'checkpoint.c', 'checkpoint_file.c', 'checkpoint_ranks.c', 'run.c', 'run_dist.c')
