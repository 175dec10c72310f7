dx_engine_src += files('json.c', 'scene_keys.c', 'scene.c', 'generate.c', 'gen_files.c', 'pairs_io.c')
