/* PLACEHOLDER: replaced by the real benchmark. */
#include <stdio.h>
#include "tools/commands.h"
int dx_bench_step(int argc, char **argv) { (void)argc; (void)argv; fprintf(stderr, "bench step: not built yet\n"); return 2; }
