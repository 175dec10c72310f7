dx_engine_src += files('polygon.c', 'polygon_check.c', 'split.c')
