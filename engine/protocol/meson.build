dx_engine_src += files('protocol_shear.c')
