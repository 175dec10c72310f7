/* dexfem bench KIND ...: the benchmarks of bench/.  The CLI calls down
 * into bench/ through bench/bench.h; bench/ never includes tools/. */
#include <stdio.h>
#include <string.h>

#include "bench/bench.h"
#include "commands.h"

int dx_cmd_bench(int argc, char **argv) {
#ifdef DX_WITH_BENCH
  if (argc >= 1 && !strcmp(argv[0], "contact")) return dx_bench_contact(argc - 1, argv + 1);
  if (argc >= 1 && !strcmp(argv[0], "step")) return dx_bench_step(argc - 1, argv + 1);
  if (argc >= 1 && !strcmp(argv[0], "fracture")) return dx_bench_fracture(argc - 1, argv + 1);
  if (argc >= 1 && !strcmp(argv[0], "broad")) return dx_bench_broad(argc - 1, argv + 1);
  fprintf(stderr, "usage: dexfem bench contact|step|fracture|broad [options]\n");
  return 2;
#else
  (void)argc;
  (void)argv;
  fprintf(stderr, "dexfem: built without benchmarks (meson option bench=false)\n");
  return 2;
#endif
}
