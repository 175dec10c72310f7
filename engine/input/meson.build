dx_engine_src += files('json.c', 'scene.c', 'generate.c', 'pairs_io.c')
