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

#include "bench.h"
#include "bench_util.h"
#include "kernels/kernels.h"
#include "engine/input/pairs_io.h"

#define MAX_REPS 1000
#define MAX_THREADS_LIST 16

/* One configuration: kernel, SIMD level, threads. */
typedef struct config {
  int use_ref;
  dx_simd_level simd;
  int threads;
  int passes;            /* whole-file runs per repetition (>= 30 ms) */
  double t[MAX_REPS];    /* ns per pair, per repetition */
} config;

static void run_once(const config *c, const dx_pairs_file *pf, const dx_polys *polys,
                     dx_overlap *ov) {
  if (c->use_ref) dx_narrow_ref(polys, pf->pi, pf->pj, pf->count, ov);
  else dx_narrow_fast(polys, pf->pi, pf->pj, pf->count, ov);
}

static void select_config(const config *c) {
  omp_set_num_threads(c->threads);
  if (!c->use_ref) dx_simd_set(c->simd, NULL);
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
  const dx_polys polys = dx_pairs_file_polys(pf);
  dx_simd_level saved = dx_simd_get();

  /* the configurations: the reference (serial), then the fast kernel at
   * every SIMD level and thread count */
  config *cf = calloc(1 + 3 * (size_t)nthreads, sizeof *cf);
  if (!cf) {
    fprintf(stderr, "bench contact: out of memory\n");
    dx_overlap_buf_free(&ov);
    dx_pairs_file_destroy(pf);
    return 1;
  }
  int nc = 0;
  cf[nc++] = (config){.use_ref = 1, .simd = DX_SIMD_NONE, .threads = 1};
  for (int lvl = DX_SIMD_NONE; lvl <= (int)dx_simd_best(); lvl++)
    for (int t = 0; t < nthreads; t++)
      cf[nc++] = (config){.use_ref = 0, .simd = (dx_simd_level)lvl, .threads = threads[t]};

  /* warm-up and calibration */
  for (int q = 0; q < nc; q++) {
    select_config(&cf[q]);
    run_once(&cf[q], pf, &polys, &ov);
    double t0 = dx_bench_now();
    run_once(&cf[q], pf, &polys, &ov);
    double one = dx_bench_now() - t0;
    cf[q].passes = one > 0 ? (int)(0.03 / one) + 1 : 1;
  }
  /* repetitions interleave the configurations, so that a slow spell of a
   * noisy machine hits all of them rather than one */
  for (int r = 0; r < reps; r++)
    for (int q = 0; q < nc; q++) {
      select_config(&cf[q]);
      double t0 = dx_bench_now();
      for (int p = 0; p < cf[q].passes; p++) run_once(&cf[q], pf, &polys, &ov);
      cf[q].t[r] = (dx_bench_now() - t0) / cf[q].passes / (double)pf->count * 1e9;
    }

  printf("kernel,simd,threads,ns_per_pair_median,ns_per_pair_min,speedup_vs_ref\n");
  fprintf(stderr, "bench contact: %zu pairs from %s, %d repetitions (median, min ns per pair)\n",
          pf->count, path, reps);
  double ref_med = 0;
  for (int q = 0; q < nc; q++) {
    double mn = dx_bench_min(cf[q].t, reps), med = dx_bench_median(cf[q].t, reps);
    if (q == 0) ref_med = med;
    const char *simd = cf[q].use_ref ? "scalar" : dx_simd_name(cf[q].simd);
    printf("%s,%s,%d,%.2f,%.2f,%.2f\n", cf[q].use_ref ? "ref" : "fast", simd, cf[q].threads, med,
           mn, ref_med / med);
    fprintf(stderr, "  %-4s %-6s %d thread%s: %7.1f  (min %6.1f)  %.2fx the reference\n",
            cf[q].use_ref ? "ref" : "fast", simd, cf[q].threads, cf[q].threads > 1 ? "s" : " ",
            med, mn, ref_med / med);
  }
  free(cf);
  dx_simd_set(saved, NULL);
  dx_overlap_buf_free(&ov);
  dx_pairs_file_destroy(pf);
  return 0;
}
