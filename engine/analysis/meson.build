dx_engine_src += files('analysis.c')
