# Breakage, one file per job: state and the fracture stage, contact loads,
# the split, the saved state, the stage over MPI ranks (breakage_internal.h
# holds what they share).
dx_engine_src += files('breakage.c', 'breakage_loads.c', 'breakage_split.c', 'breakage_save.c',
                       'breakage_ranks.c')
