foreach f : ['dexfem.c', 'cmd_run.c', 'cmd_contact.c', 'cmd_sif.c', 'cmd_brazilian.c',
             'cmd_bench.c', 'cmd_xfem_io.c', 'pairs_io.c']
  if fs.exists(f)
    dx_tool_src += files(f)
  endif
endforeach
