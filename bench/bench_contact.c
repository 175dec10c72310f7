/* dexfem bench contact --pairs FILE [--reps N] [--threads list] [--warm]
 *
 * Time per pair of the narrow phase: the scalar reference, and the fast
 * kernel at every SIMD level this CPU has and every thread count asked for.
 * With --warm, the pairs are stepped as a DEM step moves them: NFRAMES
 * copies of the file, each a small rigid motion (WARM_MOVE rad and
 * WARM_MOVE of the size) of the one before, run in turn; and two more rows
 * per SIMD level and thread count: the kernel with a memory
 * (dx_narrow_cached_fast) on keys carried from pass to pass ("cached", with
 * its hit rate), and on keys reset before every pass ("cached-cold": what
 * the memory costs where nothing persists).
 * Each repetition runs the whole file enough times to last >= 30 ms; the
 * median and min over N repetitions are reported, and speedups are the
 * reference's median over this row's median, measured in the same run.
 * CSV on stdout, a short summary on stderr. */
#include <math.h>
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
/* --warm: frames, and the motion from one to the next (rad, and a fraction
 * of the polygon's size: a DEM step at dt_safety 0.2 moves a particle far
 * less than 1e-4 of its size in a slow shear, more in a collapse) */
#define NFRAMES 8
#define WARM_MOVE 1e-4

enum { K_REF, K_FAST, K_CACHED, K_CACHED_COLD };
static const char *const kname[] = {"ref", "fast", "cached", "cached-cold"};

/* One configuration: kernel, SIMD level, threads. */
typedef struct config {
  int kernel;            /* K_* */
  dx_simd_level simd;
  int threads;
  int passes;            /* whole-file runs per repetition (>= 30 ms) */
  int frame;             /* the next frame (--warm) */
  size_t hits, runs;     /* pairs whose key hit, pairs run (cached rows) */
  dx_narrow_key *key;    /* the memory (cached rows) */
  double t[MAX_REPS];    /* ns per pair, per repetition */
} config;

static void run_once(config *c, const dx_pairs_file *pf, const dx_polys *frames, int nframes,
                     dx_overlap *ov) {
  const dx_polys *polys = &frames[c->frame];
  c->frame = c->frame + 1 == nframes ? 0 : c->frame + 1;
  switch (c->kernel) {
    case K_REF: dx_narrow_ref(polys, pf->pi, pf->pj, pf->count, ov); break;
    case K_FAST: dx_narrow_fast(polys, pf->pi, pf->pj, pf->count, ov); break;
    default:
      if (c->kernel == K_CACHED_COLD) memset(c->key, 0, pf->count * sizeof *c->key);
      c->hits += dx_narrow_cached_fast(polys, pf->pi, pf->pj, pf->count, c->key, ov);
      c->runs += pf->count;
  }
}

/* Frame f + 1 = frame f with every polygon turned by up to WARM_MOVE rad
 * about its vertex centroid and moved by up to WARM_MOVE of its size
 * (a fixed pseudo-random sequence: every run benchmarks the same frames). */
static void make_frames(const dx_pairs_file *pf, size_t nv, double *x, double *y) {
  uint64_t s = 0x9e3779b97f4a7c15ull;
  for (int f = 1; f < NFRAMES; f++) {
    const double *px = x + (size_t)(f - 1) * nv, *py = y + (size_t)(f - 1) * nv;
    double *qx = x + (size_t)f * nv, *qy = y + (size_t)f * nv;
    for (size_t p = 0; p < 2 * pf->count; p++) {
      const int32_t b = pf->begin[p], n = pf->nverts[p];
      double cx = 0, cy = 0, r = 0, u[3];
      for (int v = 0; v < n; v++) cx += px[b + v] / n, cy += py[b + v] / n;
      for (int v = 0; v < n; v++) r = fmax(r, hypot(px[b + v] - cx, py[b + v] - cy));
      for (int q = 0; q < 3; q++) { /* xorshift64*, uniform in [-1, 1) */
        s ^= s >> 12, s ^= s << 25, s ^= s >> 27;
        u[q] = (double)((s * 2685821657736338717ull) >> 11) * 0x1.0p-52 - 1;
      }
      const double th = WARM_MOVE * u[0], c = cos(th), sn = sin(th);
      for (int v = 0; v < n; v++) {
        const double ux = px[b + v] - cx, uy = py[b + v] - cy;
        qx[b + v] = cx + WARM_MOVE * r * u[1] + c * ux - sn * uy;
        qy[b + v] = cy + WARM_MOVE * r * u[2] + sn * ux + c * uy;
      }
    }
  }
}

static void select_config(const config *c) {
  omp_set_num_threads(c->threads);
  if (c->kernel != K_REF) dx_simd_set(c->simd, NULL);
}

static int usage(void) {
  fprintf(stderr,
          "usage: dexfem bench contact --pairs FILE [--reps N] [--threads 1,2] [--warm]\n");
  return 2;
}

int dx_bench_contact(int argc, char **argv) {
  const char *path = NULL;
  int reps = 7;
  int threads[MAX_THREADS_LIST] = {1, 2}, nthreads = 2, warm = 0;
  for (int a = 0; a < argc; a++) {
    if (!strcmp(argv[a], "--warm")) {
      warm = 1;
    } else if (!strcmp(argv[a], "--pairs") && a + 1 < argc) {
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
  dx_simd_level saved = dx_simd_get();
  /* the frames: the file itself, and with --warm NFRAMES - 1 small motions */
  const int nframes = warm ? NFRAMES : 1;
  const size_t nv = (size_t)(pf->begin[2 * pf->count - 1] + pf->nverts[2 * pf->count - 1]);
  double *fx = malloc((size_t)nframes * nv * sizeof(double));
  double *fy = malloc((size_t)nframes * nv * sizeof(double));
  dx_polys frames[NFRAMES];
  /* the configurations: the reference (serial), then the fast kernel at
   * every SIMD level and thread count (with --warm, the memory too) */
  const int per = warm ? 3 : 1;
  config *cf = calloc(1 + 3 * (size_t)(per * nthreads), sizeof *cf);
  dx_narrow_key *keys = calloc((size_t)(3 * 2 * nthreads) * pf->count + 1, sizeof *keys);
  if (!cf || !fx || !fy || !keys) {
    fprintf(stderr, "bench contact: out of memory\n");
    free(cf), free(fx), free(fy), free(keys);
    dx_overlap_buf_free(&ov);
    dx_pairs_file_destroy(pf);
    return 1;
  }
  memcpy(fx, pf->x, nv * sizeof(double));
  memcpy(fy, pf->y, nv * sizeof(double));
  if (warm) make_frames(pf, nv, fx, fy);
  for (int f = 0; f < nframes; f++)
    frames[f] = (dx_polys){fx + (size_t)f * nv, fy + (size_t)f * nv, pf->begin, pf->nverts};
  int nc = 0, nk = 0;
  cf[nc++] = (config){.kernel = K_REF, .simd = DX_SIMD_NONE, .threads = 1};
  for (int lvl = DX_SIMD_NONE; lvl <= (int)dx_simd_best(); lvl++)
    for (int t = 0; t < nthreads; t++)
      for (int kq = K_FAST; kq < K_FAST + per; kq++) {
        cf[nc] = (config){.kernel = kq, .simd = (dx_simd_level)lvl, .threads = threads[t]};
        if (kq != K_FAST) cf[nc].key = keys + (size_t)(nk++) * pf->count;
        nc++;
      }

  /* warm-up and calibration (the memory learns here: the cached rows are
   * timed warm from their first repetition on) */
  for (int q = 0; q < nc; q++) {
    select_config(&cf[q]);
    run_once(&cf[q], pf, frames, nframes, &ov);
    double t0 = dx_bench_now();
    run_once(&cf[q], pf, frames, nframes, &ov);
    double one = dx_bench_now() - t0;
    cf[q].passes = one > 0 ? (int)(0.03 / one) + 1 : 1;
    cf[q].hits = cf[q].runs = 0;
  }
  /* repetitions interleave the configurations, so that a slow spell of a
   * noisy machine hits all of them rather than one */
  for (int r = 0; r < reps; r++)
    for (int q = 0; q < nc; q++) {
      select_config(&cf[q]);
      double t0 = dx_bench_now();
      for (int p = 0; p < cf[q].passes; p++) run_once(&cf[q], pf, frames, nframes, &ov);
      cf[q].t[r] = (dx_bench_now() - t0) / cf[q].passes / (double)pf->count * 1e9;
    }

  printf("kernel,simd,threads,ns_per_pair_median,ns_per_pair_min,speedup_vs_ref,"
         "speedup_vs_fast,hit_rate\n");
  fprintf(stderr,
          "bench contact: %zu pairs from %s%s, %d repetitions (median, min ns per pair)\n",
          pf->count, path, warm ? ", warm (stepped by small motions)" : "", reps);
  double ref_med = 0, fast_med = 0;
  for (int q = 0; q < nc; q++) {
    double mn = dx_bench_min(cf[q].t, reps), med = dx_bench_median(cf[q].t, reps);
    if (q == 0) ref_med = med;
    if (cf[q].kernel == K_FAST) fast_med = med; /* the row this one's memory is compared to */
    const char *simd = cf[q].kernel == K_REF ? "scalar" : dx_simd_name(cf[q].simd);
    const double hit = cf[q].runs ? (double)cf[q].hits / (double)cf[q].runs : 0;
    const double vs_fast = cf[q].kernel >= K_FAST ? fast_med / med : 0;
    printf("%s,%s,%d,%.2f,%.2f,%.2f,%.3f,%.4f\n", kname[cf[q].kernel], simd, cf[q].threads, med,
           mn, ref_med / med, vs_fast, hit);
    fprintf(stderr, "  %-11s %-6s %d thread%s: %7.1f  (min %6.1f)  %.2fx the reference", kname[cf[q].kernel],
            simd, cf[q].threads, cf[q].threads > 1 ? "s" : " ", med, mn, ref_med / med);
    if (cf[q].kernel > K_FAST) fprintf(stderr, ", %.2fx fast, %.1f %% hits", vs_fast, 100 * hit);
    fputc('\n', stderr);
  }
  free(cf), free(fx), free(fy), free(keys);
  dx_simd_set(saved, NULL);
  dx_overlap_buf_free(&ov);
  dx_pairs_file_destroy(pf);
  return 0;
}
