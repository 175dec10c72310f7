/* PLACEHOLDER: replaced by the real command. */
#include <stdio.h>
#include "commands.h"
int dx_cmd_brazilian(int argc, char **argv) { (void)argc; (void)argv; fprintf(stderr, "dexfem brazilian: not built yet\n"); return 2; }
