dx_tool_src = files('dexfem.c', 'cmd_run.c', 'cmd_contact.c', 'cmd_sif.c', 'cmd_brazilian.c',
                    'cmd_bench.c', 'cmd_xfem_io.c', 'cmd_export.c', 'vtp_read.c')
