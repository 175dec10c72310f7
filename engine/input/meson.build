dx_engine_src += files('json.c', 'scene.c', 'scene_keys.c', 'generate.c')
