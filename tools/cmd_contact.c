/* PLACEHOLDER: replaced by the real command. */
#include <stdio.h>
#include "commands.h"
int dx_cmd_contact(int argc, char **argv) { (void)argc; (void)argv; fprintf(stderr, "dexfem contact: not built yet\n"); return 2; }
