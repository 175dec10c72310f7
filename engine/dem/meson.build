dx_engine_src += files('world.c', 'contacts.c', 'pipeline.c', 'world_order.c')
