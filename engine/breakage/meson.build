dx_engine_src += files('breakage.c')
