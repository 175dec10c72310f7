/* dexfem bench contact --pairs FILE [--reps N] [--threads list]
 *
 * Time per pair of the narrow phase: the scalar reference, and the fast
 * kernel at every SIMD level this CPU has and every thread count asked for.
 * Each repetition runs the whole file enough times to last >= 30 ms; the
 * median and min over N repetitions are reported, and speedups are the
 * reference's median over this row's median, measured in the same run.
 * CSV on stdout, a short summary on stderr. */
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "kernels/kernels.h"
#include "tools/commands.h"
#include "tools/pairs_io.h"

#define MAX_REPS 1000
#define MAX_THREADS_LIST 16

typedef struct run_ctx {
  const dx_pairs_file *pf;
  dx_polys polys;
  dx_overlap *ov;
  int use_ref;
} run_ctx;

static void run_once(const run_ctx *c) {
  if (c->use_ref) dx_narrow_ref(&c->polys, c->pf->pi, c->pf->pj, c->pf->count, c->ov);
  else dx_narrow_fast(&c->polys, c->pf->pi, c->pf->pj, c->pf->count, c->ov);
}

/* Median and min ns per pair over reps repetitions. */
static void time_kernel(const run_ctx *c, int reps, double *med, double *mn) {
  double t[MAX_REPS];
  run_once(c); /* warm-up: caches, OpenMP threads */
  double t0 = dx_bench_now();
  run_once(c);
  double one = dx_bench_now() - t0;
  int passes = one > 0 ? (int)(0.03 / one) + 1 : 1;
  for (int r = 0; r < reps; r++) {
    double s = dx_bench_now();
    for (int p = 0; p < passes; p++) run_once(c);
    t[r] = (dx_bench_now() - s) / passes / (double)c->pf->count * 1e9;
  }
  *mn = dx_bench_min(t, reps);
  *med = dx_bench_median(t, reps);
}

static int usage(void) {
  fprintf(stderr, "usage: dexfem bench contact --pairs FILE [--reps N] [--threads 1,2]\n");
  return 2;
}

int dx_bench_contact(int argc, char **argv) {
  const char *path = NULL;
  int reps = 7;
  int threads[MAX_THREADS_LIST] = {1, 2}, nthreads = 2;
  for (int a = 0; a < argc; a++) {
    if (!strcmp(argv[a], "--pairs") && a + 1 < argc) {
      path = argv[++a];
    } else if (!strcmp(argv[a], "--reps") && a + 1 < argc) {
      reps = dx_bench_parse_pos_int(argv[++a]);
      if (reps < 1 || reps > MAX_REPS) {
        fprintf(stderr, "bench contact: --reps '%s': expected an integer in 1..%d\n", argv[a],
                MAX_REPS);
        return 2;
      }
    } else if (!strcmp(argv[a], "--threads") && a + 1 < argc) {
      nthreads = dx_bench_parse_int_list(argv[++a], threads, MAX_THREADS_LIST);
      if (nthreads < 1) {
        fprintf(stderr, "bench contact: --threads '%s': expected a list like 1,2\n", argv[a]);
        return 2;
      }
    } else {
      fprintf(stderr, "bench contact: unknown or incomplete argument '%s'\n", argv[a]);
      return usage();
    }
  }
  if (!path) return usage();
  dx_error err = {0};
  dx_pairs_file *pf = NULL;
  if (dx_pairs_file_read(path, &pf, &err) != DX_OK) {
    fprintf(stderr, "bench contact: %s\n", err.message);
    return 1;
  }
  if (pf->count == 0) {
    fprintf(stderr, "bench contact: %s has no pairs\n", path);
    dx_pairs_file_destroy(pf);
    return 1;
  }
  dx_overlap ov;
  if (dx_overlap_buf_alloc(&ov, pf->count, &err) != DX_OK) {
    fprintf(stderr, "bench contact: %s\n", err.message);
    dx_pairs_file_destroy(pf);
    return 1;
  }
  run_ctx c = {pf, dx_pairs_file_polys(pf), &ov, 1};
  dx_simd_level saved = dx_simd_get();

  printf("kernel,simd,threads,ns_per_pair_median,ns_per_pair_min,speedup_vs_ref\n");
  omp_set_num_threads(1);
  double ref_med, ref_min;
  time_kernel(&c, reps, &ref_med, &ref_min);
  printf("ref,scalar,1,%.2f,%.2f,%.2f\n", ref_med, ref_min, 1.0);
  fprintf(stderr, "bench contact: %zu pairs from %s, %d repetitions\n", pf->count, path, reps);
  fprintf(stderr, "  ref   scalar  1 thread : %7.1f ns/pair (min %.1f)\n", ref_med, ref_min);

  c.use_ref = 0;
  dx_simd_level best = dx_simd_best();
  for (int lvl = DX_SIMD_NONE; lvl <= (int)best; lvl++) {
    if (dx_simd_set((dx_simd_level)lvl, &err) != DX_OK) continue;
    for (int t = 0; t < nthreads; t++) {
      omp_set_num_threads(threads[t]);
      double med, mn;
      time_kernel(&c, reps, &med, &mn);
      printf("fast,%s,%d,%.2f,%.2f,%.2f\n", dx_simd_name((dx_simd_level)lvl), threads[t], med, mn,
             ref_med / med);
      fprintf(stderr, "  fast  %-6s  %d thread%s: %7.1f ns/pair (min %.1f), %.2fx the reference\n",
              dx_simd_name((dx_simd_level)lvl), threads[t], threads[t] > 1 ? "s" : " ", med, mn,
              ref_med / med);
    }
  }
  dx_simd_set(saved, NULL);
  dx_overlap_buf_free(&ov);
  dx_pairs_file_destroy(pf);
  return 0;
}
