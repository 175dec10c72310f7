/* dexfem bench broad [--threads N] [--reps R]
 * The broad phase's update strategies against the sort-and-sweep reference,
 * interleaved in one run so that machine noise hits all alike: boxes of
 * particles of radius 0.36..0.56 m (one per m^2, 1e4 m from the origin,
 * skin 0.01 m) moving 1e-3 m per call.  CSV: per find call, the median and
 * min over R repetitions of the mean of a batch of calls (us). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "bench_util.h"
#include "kernels/broad.h"

static uint64_t rng = 12345;
static double urand(void) {
  rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
  return (double)(rng >> 11) * 0x1.0p-53;
}

int dx_bench_broad(int argc, char **argv) {
  int threads = 2, reps = 15;
  for (int k = 0; k < argc; k++) {
    if (!strcmp(argv[k], "--threads") && k + 1 < argc) threads = dx_bench_parse_pos_int(argv[++k]);
    else if (!strcmp(argv[k], "--reps") && k + 1 < argc) reps = dx_bench_parse_pos_int(argv[++k]);
    else threads = -1;
  }
  if (threads < 1 || reps < 1 || reps > 64) {
    fprintf(stderr, "usage: dexfem bench broad [--threads N] [--reps R (1..64)]\n");
    return 2;
  }
  const size_t ns[] = {1000, 3000, 10000, 30000, 100000};
  const char *names[] = {"embree_refit", "embree_rebuild", "reference"};
  printf("n,threads,mode,pairs,median_us,min_us\n");
  for (size_t a = 0; a < sizeof ns / sizeof ns[0]; a++) {
    size_t n = ns[a];
    int calls = n <= 10000 ? 20 : 5, nmodes = n <= 30000 ? 3 : 2; /* the O(n log n) sweep is slow at 1e5 */
    double *buf = malloc(7 * n * sizeof(double));
    if (!buf) return 1;
    double *x = buf, *y = buf + n, *r = buf + 2 * n, *x0 = buf + 3 * n, *y0 = buf + 4 * n,
           *x1 = buf + 5 * n, *y1 = buf + 6 * n;
    double L = sqrt((double)n);
    for (size_t k = 0; k < n; k++) x[k] = 1e4 + L * urand(), y[k] = L * urand(), r[k] = 0.36 + 0.2 * urand();
    dx_boxes boxes = {n, x0, y0, x1, y1, NULL};
    dx_broad *bp[2] = {NULL, NULL};
    dx_pairs pairs[3] = {{0}};
    dx_error err = {0};
    for (int m = 0; m < 2; m++) {
      if (dx_broad_create(threads, &bp[m], &err) != DX_OK) {
        fprintf(stderr, "bench broad: %s\n", err.message);
        return 1;
      }
      dx_broad_set_update(bp[m], m == 0 ? DX_BROAD_REFIT : DX_BROAD_REBUILD);
    }
    double t[3][64];
    for (int rep = -1; rep < reps; rep++) { /* rep -1: warm-up */
      double tot[3] = {0, 0, 0};
      for (int c = 0; c < calls; c++) {
        for (size_t k = 0; k < n; k++) {
          x[k] += 1e-3 * (2 * urand() - 1), y[k] += 1e-3 * (2 * urand() - 1);
          x0[k] = x[k] - r[k] - 0.01, x1[k] = x[k] + r[k] + 0.01;
          y0[k] = y[k] - r[k] - 0.01, y1[k] = y[k] + r[k] + 0.01;
        }
        for (int m = 0; m < nmodes; m++) {
          double t0 = dx_bench_now();
          dx_status st = m == 2 ? dx_broad_ref(&boxes, &pairs[m], &err) : dx_broad_find(bp[m], &boxes, &pairs[m], &err);
          tot[m] += dx_bench_now() - t0;
          if (st != DX_OK) {
            fprintf(stderr, "bench broad: %s\n", err.message);
            return 1;
          }
        }
        if (pairs[0].count != pairs[1].count || (nmodes == 3 && pairs[0].count != pairs[2].count)) {
          fprintf(stderr, "bench broad: the strategies disagree on the pair count at n = %zu\n", n);
          return 1;
        }
      }
      if (rep >= 0)
        for (int m = 0; m < nmodes; m++) t[m][rep] = tot[m] / calls * 1e6;
    }
    for (int m = 0; m < nmodes; m++)
      printf("%zu,%d,%s,%zu,%.1f,%.1f\n", n, threads, names[m], pairs[m].count,
             dx_bench_median(t[m], reps), dx_bench_min(t[m], reps));
    fflush(stdout);
    for (int m = 0; m < 2; m++) dx_broad_destroy(bp[m]);
    for (int m = 0; m < 3; m++) dx_pairs_free(&pairs[m]);
    free(buf);
  }
  return 0;
}
