# The public embedding API (include/dexfem/dexfem.h) over the simulation:
# stepping and running, the read-only views, the series, checkpoints.
dx_engine_src += files('api_sim.c', 'api_views.c')
