/* PLACEHOLDER: replaced by the real benchmark. */
#include <stdio.h>
#include "tools/commands.h"
int dx_bench_fracture(int argc, char **argv) { (void)argc; (void)argv; fprintf(stderr, "bench fracture: not built yet\n"); return 2; }
