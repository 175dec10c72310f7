/* dexfem bench fracture [--threads LIST] [--reps N] [--n PARTICLES] [--h FRAC]
 *                       [--accuracy-csv FILE] [--only particle,batch,refactor,accuracy]
 *                       [--malloc-keep]
 * The XFEM fracture module (engine/xfem_*.c) at the sizes the DEM coupling
 * uses.  CSV on stdout, one table after another (each with its header):
 *  1. a typical particle (irregular 9-gon ~0.6 m across, h = FRAC x size,
 *     default 0.25, also 0.1 and 0.05): DOFs, analysis, factorization,
 *     solve, SIF times of an uncracked and of a cracked particle;
 *  2. batch throughput: uncracked-particle checks (new contact loads, one
 *     solve with the cached factor, the Hoek-Brown scan) per second over N
 *     particles, OpenMP parallel for, one worker (cholmod_common) per thread;
 *  3. the re-solve after a crack step on a ~1000-DOF particle (enrichment,
 *     assembly, analysis, factorization, solve), Schur and plain factor
 *     paths taking turns;
 *  4. accuracy vs cost of the central crack (a/W = 1/4): K_I error against
 *     sqrt(sec(pi a/W)) vs h, q radius and enrichment, with the time
 *     (to --accuracy-csv FILE if given, else stdout).
 * Medians (and minima) over --reps repetitions.  --malloc-keep makes glibc
 * keep freed memory (mallopt: no mmap below 64 MiB, no trimming below
 * 128 MiB): on the development VM a fresh page costs a slow fault, and a
 * crack step's new factor lands on fresh pages otherwise. */
#include <malloc.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench.h"
#include "bench_util.h"
#include "base/error.h"
#include "engine/xfem/xfem.h"

#define MAXREP 101

static int usage(void) {
  fprintf(stderr, "usage: dexfem bench fracture [--threads LIST] [--reps N] [--n PARTICLES] "
                  "[--h FRAC] [--accuracy-csv FILE] [--only particle,batch,refactor,accuracy] "
                  "[--malloc-keep]\n");
  return 2;
}

static dx_xfem_material rock(void) {
  return (dx_xfem_material){.E = 20e9, .nu = 0.2, .K_IC = 0.2e6, .sigma_ci = 30e6, .m_i = 25,
                            .thickness = 1, .plane_strain = false};
}

/* Particle k: an irregular convex 9-gon, circumradius 0.3 m (+-5 %), CCW. */
static void particle(int k, double *x, double *y) {
  for (int i = 0; i < 9; i++) {
    double jit = 0.25 * sin(1.7 * k + 2.3 * i);
    double a = 2 * M_PI * (i + 0.5 * jit) / 9 + 0.37 * k;
    double r = 0.3 * (1 + 0.05 * cos(3.1 * k + 1.3 * i));
    x[i] = r * cos(a);
    y[i] = r * sin(a);
  }
}

static dx_xfem_body *make_particle(int k, double h, dx_error *err) {
  double x[9], y[9];
  particle(k, x, y);
  dx_xfem_material m = rock();
  dx_xfem_options o;
  dx_xfem_options_default(&o);
  o.h = h;
  dx_xfem_body *b = NULL;
  if (dx_xfem_body_create(x, y, 9, &m, &o, &b, err) != DX_OK) return NULL;
  dx_xfem_body_free(b, -1, -1);
  return b;
}

/* Three contact forces on the boundary, pointing inwards, varying with
 * `load` (the DEM step): a particle squeezed by its neighbours. */
static dx_status contact_loads(dx_xfem_body *b, int load, dx_error *err) {
  dx_xfem_body_clear_forces(b);
  for (int c = 0; c < 3; c++) {
    int v = (c * 3 + load) % b->npoly, w = (v + 1) % b->npoly;
    double t = 0.3 + 0.4 * fabs(sin(0.7 * load + c));
    double px = b->px[v] + t * (b->px[w] - b->px[v]), py = b->py[v] + t * (b->py[w] - b->py[v]);
    double f = 1e5 * (1 + 0.3 * cos(load + 2.0 * c));
    double r = hypot(px, py);
    DX_CHECK(dx_xfem_body_point_load(b, px, py, -f * px / r, -f * py / r, err));
  }
  return DX_OK;
}

static double size_of(const dx_xfem_body *b) {
  double s = 0;
  for (int i = 0; i < b->npoly; i++)
    for (int j = i + 1; j < b->npoly; j++) s = fmax(s, hypot(b->px[i] - b->px[j], b->py[i] - b->py[j]));
  return s;
}

static void stat(double *v, int n, double *med, double *mn) {
  *mn = dx_bench_min(v, n);
  *med = dx_bench_median(v, n);
}

/* 1. one particle: timings of the stages, uncracked and cracked */
static int table_particle(dx_xfem_worker *w, int reps, double frac) {
  dx_error err;
  printf("table,h_over_size,state,dofs,elements,analysis_s_med,factor_s_med,solve_s_med,sif_s_med,"
         "analysis_s_min,factor_s_min,solve_s_min,sif_s_min\n");
  double fracs[3] = {frac, 0.1, 0.05};
  for (int f = 0; f < 3; f++) {
    if (f > 0 && fabs(fracs[f] - frac) < 1e-12) continue;
    for (int cracked = 0; cracked < 2; cracked++) {
      double ta[MAXREP], tf[MAXREP], ts[MAXREP], tk[MAXREP];
      int ndof = 0, ne = 0;
      for (int r = 0; r < reps; r++) {
        dx_xfem_body *b0 = make_particle(0, 1, &err);
        double s = b0 ? size_of(b0) : 0;
        dx_xfem_body_destroy(b0);
        dx_xfem_body *b = make_particle(0, fracs[f] * s, &err);
        if (!b || contact_loads(b, 0, &err) != DX_OK) goto fail;
        if (cracked) {
          /* a crack 0.3 x size long through the middle, two tips */
          double cx[2] = {-0.15 * s, 0.15 * s}, cy[2] = {0.01 * s, -0.02 * s};
          if (dx_xfem_body_add_crack(b, cx, cy, 2, &err) != DX_OK) goto fail;
        }
        if (dx_xfem_solve(w, b, &err) != DX_OK) goto fail;
        double t0 = dx_bench_now();
        dx_xfem_tip tips[8];
        int nt = dx_xfem_sif(b, tips, 8);
        tk[r] = dx_bench_now() - t0;
        if (nt != 2 * cracked) {
          fprintf(stderr, "bench fracture: expected %d tips, got %d\n", 2 * cracked, nt);
          dx_xfem_body_destroy(b);
          return 1;
        }
        if (!cracked) { /* the Hoek-Brown scan is the SIF stage of an uncracked check */
          dx_xfem_hb_point hp;
          t0 = dx_bench_now();
          if (dx_xfem_hb_worst(b, 0, &hp, &err) != DX_OK) goto fail;
          tk[r] = dx_bench_now() - t0;
        }
        ta[r] = b->t_analyze;
        tf[r] = b->t_factor;
        ts[r] = b->t_solve;
        ndof = b->ndof;
        ne = b->mesh->ne;
        dx_xfem_body_destroy(b);
        continue;
      fail:
        fprintf(stderr, "bench fracture: %s\n", err.message);
        dx_xfem_body_destroy(b);
        return 1;
      }
      double m[4], n[4];
      stat(ta, reps, &m[0], &n[0]);
      stat(tf, reps, &m[1], &n[1]);
      stat(ts, reps, &m[2], &n[2]);
      stat(tk, reps, &m[3], &n[3]);
      printf("particle,%.3f,%s,%d,%d,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e\n", fracs[f],
             cracked ? "cracked(sif)" : "uncracked(hb)", ndof, ne, m[0], m[1], m[2], m[3], n[0],
             n[1], n[2], n[3]);
    }
  }
  printf("\n");
  return 0;
}

/* 2. batch of uncracked-particle checks with cached factors */
static int table_batch(int nthreads_list_n, const int *threads, int reps, int np, double frac) {
  dx_error err;
  int maxt = 1;
  for (int i = 0; i < nthreads_list_n; i++) maxt = threads[i] > maxt ? threads[i] : maxt;
  dx_xfem_worker **ws = calloc((size_t)maxt, sizeof *ws);
  dx_xfem_body **bs = calloc((size_t)np, sizeof *bs);
  int rc = 1;
  for (int t = 0; t < maxt; t++)
    if (dx_xfem_worker_create(&ws[t], &err) != DX_OK) goto done;
  for (int k = 0; k < np; k++) {
    dx_xfem_body *b0 = make_particle(k, 1, &err);
    double s = b0 ? size_of(b0) : 0;
    dx_xfem_body_destroy(b0);
    bs[k] = make_particle(k, frac * s, &err);
    /* first solve: analysis and factorization, cached from here on */
    if (!bs[k] || contact_loads(bs[k], 0, &err) != DX_OK || dx_xfem_solve(ws[0], bs[k], &err) != DX_OK)
      goto done;
  }
  printf("table,h_over_size,particles,threads,dofs,checks_per_s_med,checks_per_s_max,"
         "speedup_vs_first_med,checks_per_cpu_s_med,refactorizations\n");
  /* the thread counts take turns within each repetition, so that a shared,
   * noisy machine loads them alike; the ratio is per repetition too */
  static double rate[8][MAXREP], ratio[8][MAXREP], cpu_rate[8][MAXREP];
  long nfac0 = 0;
  for (int k = 0; k < np; k++) nfac0 += bs[k]->n_factor;
  int failed = 0;
  for (int r = 0; r < reps; r++)
    for (int ti = 0; ti < nthreads_list_n; ti++) {
      int nt = threads[ti];
      double t0 = dx_bench_now(), cpu = 0;
      /* contiguous blocks: a thread's bodies are its own (no line of a body
       * written by two threads); the checks cost about the same.  The CPU
       * time the threads get is summed too: on a shared machine the wall
       * clock shows how many cores we got, checks per CPU second show
       * whether the threads slow each other down */
#pragma omp parallel num_threads(nt) reduction(+ : failed, cpu)
      {
        struct timespec c0, c1;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
#pragma omp for schedule(static)
        for (int k = 0; k < np; k++) {
          dx_error e;
          dx_xfem_worker *w = ws[omp_get_thread_num()];
          dx_xfem_hb_point hp;
          if (contact_loads(bs[k], r + 1, &e) != DX_OK || dx_xfem_solve(w, bs[k], &e) != DX_OK ||
              dx_xfem_hb_worst(bs[k], 0, &hp, &e) != DX_OK)
            failed++;
        }
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        cpu += (double)(c1.tv_sec - c0.tv_sec) + 1e-9 * (double)(c1.tv_nsec - c0.tv_nsec);
      }
      rate[ti][r] = np / (dx_bench_now() - t0);
      cpu_rate[ti][r] = np / cpu;
      ratio[ti][r] = rate[ti][r] / rate[0][r];
    }
  if (failed) {
    fprintf(stderr, "bench fracture: %d checks failed\n", failed);
    goto done;
  }
  long nfac = -nfac0;
  for (int k = 0; k < np; k++) nfac += bs[k]->n_factor;
  for (int ti = 0; ti < nthreads_list_n; ti++) {
    double mx = 0;
    for (int r = 0; r < reps; r++) mx = fmax(mx, rate[ti][r]);
    printf("batch,%.3f,%d,%d,%d,%.0f,%.0f,%.2f,%.0f,%ld\n", frac, np, threads[ti], bs[0]->ndof,
           dx_bench_median(rate[ti], reps), mx, dx_bench_median(ratio[ti], reps),
           dx_bench_median(cpu_rate[ti], reps), nfac);
  }
  printf("\n");
  rc = 0;
done:
  if (rc) fprintf(stderr, "bench fracture: %s\n", err.message);
  for (int k = 0; k < np; k++) dx_xfem_body_destroy(bs[k]);
  for (int t = 0; t < maxt; t++) dx_xfem_worker_destroy(ws[t]);
  free(bs);
  free(ws);
  return rc;
}

/* 3. a crack step on a ~1000-DOF particle: the re-solve after both tips
 * grew, i.e. the wall time of dx_xfem_solve = enrichment update + assembly
 * + analysis + factorization + solve.  Two factor paths, taking turns in
 * each repetition: "schur" (the default: the standard block's factor,
 * made by the body's first solve, is reused and only the Schur complement
 * of the enriched DOFs is new) and "plain" (CHOLMOD factors the whole K;
 * symbolic analysis because the pattern changed).  Each repetition is a
 * fresh body (first solve with the crack, SIFs, growth, then the timed
 * solve), so caches are as cold as after a DEM step's other work. */
static int table_refactor(dx_xfem_worker *w, int reps) {
  dx_error err;
  static double tas[2][MAXREP], tan_[2][MAXREP], tfa[2][MAXREP], tso[2][MAXREP], tall[2][MAXREP],
      ten[2][MAXREP], ratio[MAXREP];
  int ndof[2] = {0, 0}, nenr[2] = {0, 0}, schur[2] = {0, 0};
  for (int r = 0; r < reps; r++) {
    for (int path = 0; path < 2; path++) {
      dx_xfem_body *b0 = make_particle(0, 1, &err);
      double s = b0 ? size_of(b0) : 0;
      dx_xfem_body_destroy(b0);
      /* spokes ~0.3 m cut in 10: ~500 nodes, ~1000 DOFs */
      dx_xfem_body *b = make_particle(0, 0.3 * 1.05 / 10, &err);
      if (b) b->plain_factor = path == 1;
      double cx[2] = {-0.1 * s, 0.1 * s}, cy[2] = {0.01 * s, -0.01 * s};
      if (!b || contact_loads(b, 0, &err) != DX_OK || dx_xfem_body_add_crack(b, cx, cy, 2, &err) != DX_OK ||
          dx_xfem_solve(w, b, &err) != DX_OK)
        goto fail;
      dx_xfem_tip tips[8];
      int nt = dx_xfem_sif(b, tips, 8), grown;
      /* grow both tips one increment (scale large: every tip grows) */
      if (dx_xfem_grow(b, tips, nt, 1e30, &grown, &err) != DX_OK) goto fail;
      double t0 = dx_bench_now();
      if (dx_xfem_solve(w, b, &err) != DX_OK) goto fail;
      tall[path][r] = dx_bench_now() - t0;
      tas[path][r] = b->t_assemble;
      ten[path][r] = b->t_enrich;
      tan_[path][r] = b->t_analyze;
      tfa[path][r] = b->t_factor;
      tso[path][r] = b->t_solve;
      ndof[path] = b->ndof;
      nenr[path] = b->ndof - 2 * b->mesh->nn;
      schur[path] = b->schur;
      dx_xfem_body_destroy(b);
      continue;
    fail:
      fprintf(stderr, "bench fracture: %s\n", err.message);
      dx_xfem_body_destroy(b);
      return 1;
    }
    ratio[r] = tall[1][r] / tall[0][r];
  }
  printf("table,path,dofs,enriched_dofs,enrich_s_med,enrich_assemble_s_med,analysis_s_med,"
         "factor_s_med,solve_s_med,total_s_med,total_s_min,enrich_s_min,enrich_assemble_s_min,"
         "analysis_s_min,factor_s_min,plain_over_schur_total_med\n");
  for (int path = 0; path < 2; path++) {
    double m[6], n[6];
    stat(ten[path], reps, &m[5], &n[5]);
    stat(tas[path], reps, &m[0], &n[0]);
    stat(tan_[path], reps, &m[1], &n[1]);
    stat(tfa[path], reps, &m[2], &n[2]);
    stat(tso[path], reps, &m[3], &n[3]);
    stat(tall[path], reps, &m[4], &n[4]);
    printf("crack_step,%s,%d,%d,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.3e,%.2f\n",
           schur[path] ? "schur" : "plain", ndof[path], nenr[path], m[5], m[0], m[1], m[2], m[3],
           m[4], n[4], n[5], n[0], n[1], n[2], dx_bench_median(ratio, reps));
  }
  printf("\n");
  return 0;
}

/* 4. the central crack: a/W = 1/4, W x 2W, through the scene reader */
static int table_accuracy(dx_xfem_worker *w, int reps, FILE *out) {
  const double exact = 1.0 / sqrt(cos(M_PI * 0.25));
  fprintf(out, "h_over_W,branch,q_radius,dofs,Kbar,err_pct,solve_s_med,sif_s_med,total_s_med\n");
  typedef struct acase { int nx; const char *branch; double q; } acase;
  acase cases[64];
  int nc = 0;
  const int nxs[4] = {11, 21, 41, 81};
  for (int i = 0; i < 4; i++)
    for (int e = 0; e < 2; e++) cases[nc++] = (acase){nxs[i], e ? "radius" : "tip", 2.5};
  const double qs[5] = {1.5, 2, 3, 3.5, 4};
  for (int i = 0; i < 5; i++)
    for (int e = 0; e < 2; e++) cases[nc++] = (acase){41, e ? "radius" : "tip", qs[i]};
  for (int c = 0; c < nc; c++) {
    char text[2048];
    snprintf(text, sizeof text,
             "{\"test\": \"sif\", \"body\": {\"rectangle\": {\"width\": 1, \"height\": 2}},"
             " \"material\": {\"E\": 20e9, \"nu\": 0.2, \"K_IC\": 0.2e6},"
             " \"mesh\": {\"h\": %.17g}, \"enrichment\": {\"branch\": \"%s\", \"radius\": 2},"
             " \"sif\": {\"q_radius\": %g},"
             " \"loads\": {\"tractions\": [{\"from\": [-0.5, 1], \"to\": [0.5, 1], \"traction\": [0, 1e6]},"
             " {\"from\": [-0.5, -1], \"to\": [0.5, -1], \"traction\": [0, -1e6]}]},"
             " \"cracks\": [{\"points\": [[-0.25, 0], [0.25, 0]]}]}",
             1.0 / cases[c].nx, cases[c].branch, cases[c].q);
    double tt[MAXREP], tsv[MAXREP], tk[MAXREP], kbar = 0;
    int ndof = 0, nr = cases[c].nx >= 81 ? (reps < 3 ? reps : 3) : reps;
    for (int r = 0; r < nr; r++) {
      dx_error err;
      dx_xfem_scene *s = NULL;
      dx_xfem_run run;
      double t0 = dx_bench_now();
      if (dx_xfem_scene_parse("accuracy", text, &s, &err) != DX_OK ||
          dx_xfem_run_sif(w, s->body, 0, DX_XFEM_LOAD_CONSTANT, &run, &err) != DX_OK) {
        fprintf(stderr, "bench fracture: %s\n", err.message);
        dx_xfem_scene_destroy(s);
        return 1;
      }
      tt[r] = dx_bench_now() - t0;
      tsv[r] = run.t_analyze + run.t_factor + run.t_solve + s->body->t_assemble;
      tk[r] = run.t_sif;
      kbar = 0.5 * (run.tips[0].K_I + run.tips[1].K_I) / (1e6 * sqrt(M_PI * 0.25));
      ndof = run.ndof[0];
      dx_xfem_run_free(&run);
      dx_xfem_scene_destroy(s);
    }
    fprintf(out, "%.5f,%s,%.1f,%d,%.5f,%.3f,%.3e,%.3e,%.3e\n", 1.0 / cases[c].nx, cases[c].branch,
            cases[c].q, ndof, kbar, 100 * fabs(kbar / exact - 1), dx_bench_median(tsv, nr),
            dx_bench_median(tk, nr), dx_bench_median(tt, nr));
    fflush(out);
  }
  return 0;
}

int dx_bench_fracture(int argc, char **argv) {
  int threads[8] = {1, 2}, nthreads = 2, reps = 5, np = 2000;
  double frac = 0.25;
  const char *csv = NULL, *only = NULL;
  for (int a = 0; a < argc; a++) {
    if (!strcmp(argv[a], "--threads") && a + 1 < argc) {
      if ((nthreads = dx_bench_parse_int_list(argv[++a], threads, 8)) < 0) return usage();
    } else if (!strcmp(argv[a], "--reps") && a + 1 < argc) {
      if ((reps = dx_bench_parse_pos_int(argv[++a])) < 0 || reps > MAXREP) return usage();
    } else if (!strcmp(argv[a], "--n") && a + 1 < argc) {
      if ((np = dx_bench_parse_pos_int(argv[++a])) < 0) return usage();
    } else if (!strcmp(argv[a], "--h") && a + 1 < argc) {
      char *end;
      frac = strtod(argv[++a], &end);
      if (*end || !(frac > 0.01) || !(frac <= 1)) return usage();
    } else if (!strcmp(argv[a], "--accuracy-csv") && a + 1 < argc) {
      csv = argv[++a];
    } else if (!strcmp(argv[a], "--malloc-keep")) {
      mallopt(M_MMAP_THRESHOLD, 64 << 20);
      mallopt(M_TRIM_THRESHOLD, 128 << 20);
    } else if (!strcmp(argv[a], "--only") && a + 1 < argc) {
      only = argv[++a];
    } else {
      fprintf(stderr, "dexfem bench fracture: unknown or incomplete argument '%s'\n", argv[a]);
      return usage();
    }
  }
  dx_error err;
  dx_xfem_worker *w = NULL;
  if (dx_xfem_worker_create(&w, &err) != DX_OK) {
    fprintf(stderr, "bench fracture: %s\n", err.message);
    return 1;
  }
#define WANT(name) (!only || strstr(only, name))
  int rc = WANT("particle") ? table_particle(w, reps, frac) : 0;
  if (!rc && WANT("batch")) rc = table_batch(nthreads, threads, reps, np, frac);
  if (!rc && WANT("refactor")) rc = table_refactor(w, reps);
  if (!rc && WANT("accuracy")) {
    FILE *out = csv ? fopen(csv, "w") : stdout;
    if (!out) {
      fprintf(stderr, "bench fracture: cannot write %s\n", csv);
      rc = 1;
    } else {
      rc = table_accuracy(w, reps, out);
      if (csv) fclose(out);
    }
  }
#undef WANT
  dx_xfem_worker_destroy(w);
  return rc;
}
