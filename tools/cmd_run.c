/* PLACEHOLDER: replaced by the real command. */
#include <stdio.h>
#include "commands.h"
int dx_cmd_run(int argc, char **argv) { (void)argc; (void)argv; fprintf(stderr, "dexfem run: not built yet\n"); return 2; }
