/* dexfem bench step [--n N] [--threads LIST] [--steps S] [--reps R] [--ref]
 *                   [--cache on|off|two|both|all] [--scene lattice|pyramid]
 * A generated dense random assembly settling under gravity in a box: the
 * full time step, particle-steps per second, the share of each stage, the
 * broad-phase rebuild frequency and the bytes per particle.  CSV on stdout.
 * --cache: contact.cache, the narrow phase's memory: on (the default: with
 * the narrow phase and the law in one pass), two (on, the two as separate
 * stages), off; both = off and on, all = off, two and on, each thread count
 * run in each mode back to back, with the paired ratio to off and the
 * memory's hit rate.
 * --scene pyramid: instead of the lattice, the scene a Box2D user knows (its
 * "large pyramid" benchmark): rows of 1 m boxes under gravity on a static
 * ground, the smallest pyramid of at least N boxes (docs/benchmarks.md,
 * "Against Box2D"; scenes/examples/pyramid-20.json is the 20-row one).
 * --drift V: the lattice starts sheared, vx = V (y - ymid) / height (m/s),
 *   so particles cross the ranks' part boundaries within the timed steps.
 * --ghost-margin M: contact.ghost_margin over ranks (skins; default 3).
 * Under mpirun with more than one rank (docs/scale-out.md): the lattice is
 * stepped by the distributed world (engine/par/dist.h) over all ranks of
 * the job, each with --threads' first count; rank 0 prints one CSV row per
 * repetition set and each rank's counters.  One rank: the path above. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "bench_util.h"
#include "base/comm.h"
#include "engine/dem/contacts.h"
#include "engine/dem/world.h"
#include "engine/par/dist.h"

/* A field of /proc/self/status in KiB: "VmRSS:" (resident now) or
 * "VmHWM:" (the peak resident size of the process so far). */
static long status_kib(const char *field) {
  FILE *f = fopen("/proc/self/status", "r");
  char line[256];
  long kb = -1;
  size_t len = strlen(field);
  while (f && fgets(line, sizeof line, f))
    if (!strncmp(line, field, len)) kb = atol(line + len);
  if (f) fclose(f);
  return kb;
}

static long rss_kib(void) { return status_kib("VmRSS:"); }

/* Bytes the world's own arrays hold (capacity, not count); arrays a scene
 * does not need (energy-law, viscous) are NULL and count nothing. */
static double world_bytes(const dx_world *w) {
  double b = 0;
  const dx_particles *p = &w->p;
  const void *pd[] = {p->x, p->y, p->theta, p->vx, p->vy, p->omega, p->fx, p->fy, p->torque,
                      p->mass, p->inertia, p->inv_mass, p->inv_inertia, p->area, p->radius};
  const void *pi[] = {p->vert_begin, p->vert_count, p->material, p->flags, p->id, p->parent,
                      p->crack, p->group};
  for (size_t k = 0; k < sizeof pd / sizeof pd[0]; k++) b += pd[k] ? 8.0 * (double)p->capacity : 0;
  for (size_t k = 0; k < sizeof pi / sizeof pi[0]; k++) b += pi[k] ? 4.0 * (double)p->capacity : 0;
  b += 4 * 8.0 * (double)w->v.capacity;
  const dx_contacts *c = &w->c;
  const void *cd[] = {c->nx, c->ny, c->px, c->py, c->area, c->chord, c->fn, c->ft,
                      c->l0, w->ov.ax, w->ov.ay, w->ov.bx, w->ov.by, w->c_kn, w->c_ks, w->c_mu,
                      w->c_cn};
  for (size_t k = 0; k < sizeof cd / sizeof cd[0]; k++) b += cd[k] ? 8.0 * (double)c->capacity : 0;
  b += (4 + 4 + 1 + 4) * (double)c->capacity;     /* i, j, slip, age */
  b += c->nkey ? 2.0 * (double)c->capacity : 0;   /* the narrow phase's memory */
  b += 4.0 * 2 * (double)c->count + 4.0 * (double)p->count; /* incidence */
  b += (7 * 8.0 + 1) * (double)p->count;          /* boxes, rebuild poses, skip flags */
  b += 3 * 8.0 * (double)p->count;                /* reference poses */
  return b;
}

/* A dense assembly that starts near equilibrium, so the timed steps see a
 * loaded, slowly evolving contact network (as in a compacted sample)
 * rather than an explosion or a free fall: hexagons on a triangular lattice
 * of pitch 1 m, 0.2 % larger than their cells (every particle presses on
 * its six neighbours), each turned by a random angle of up to +-4 degrees
 * (face contacts become random vertex-face ones), inside four walls. */
/* margin: contact.ghost_margin (skins; read over ranks only) */
static dx_scene *make_scene(long n, uint64_t seed, double drift, double margin) {
  dx_scene *s = calloc(1, sizeof *s);
  s->nmaterials = 1;
  dx_material *m = &s->materials[0];
  strcpy(m->name, "rock");
  m->density = 2500, m->kn = 2e7, m->ks = 2e7, m->mu = 0.6, m->mu_wall = 0.4, m->damping = 0.7;
  m->young = 20e9, m->poisson = 0.2, m->sigma_ci = 30e6, m->m_i = 25, m->k_ic = 0.2e6;
  s->dt_safety = 0.1, s->thickness = 1, s->law = DX_LAW_POLY, s->overlap_tol = 1.0;
  s->ghost_margin = margin;
  long cols = (long)ceil(sqrt((double)n * 2 / sqrt(3.0)));
  long rows = (n + cols - 1) / cols;
  const double h = sqrt(3.0) / 2; /* row spacing */
  const double rad = 1.002 / sqrt(3.0); /* circumradius: flat-to-flat 1.002 m */
  s->bodies = calloc((size_t)n + 4, sizeof *s->bodies);
  uint64_t r = seed * 0x9E3779B97F4A7C15ull + 1;
  for (long k = 0; k < n; k++) {
    dx_scene_body *b = &s->bodies[s->nbodies++];
    r ^= r >> 12, r ^= r << 25, r ^= r >> 27;
    double u = (double)((r * 2685821657736338717ull) >> 11) * 0x1.0p-53;
    long row = k / cols, col = k % cols;
    double cx = 1.0 + (double)col + 0.5 * (double)(row & 1), cy = 1.0 + h * (double)row;
    /* flat faces towards the six neighbours: vertices at 30 + 60 k degrees */
    double a0 = M_PI / 6 + (u - 0.5) * (8.0 * M_PI / 180);
    b->nverts = 6;
    for (int q = 0; q < 6; q++) {
      double a = a0 + M_PI / 3 * q;
      b->vx[q] = cx + rad * cos(a);
      b->vy[q] = cy + rad * sin(a);
    }
  }
  double x1 = (double)cols + 1.5, y1 = 1.0 + h * (double)(rows - 1) + 0.5;
  /* --drift: a simple shear between the (static) bottom and top walls; V
   * is the velocity difference across the height, in m/s */
  if (drift != 0) {
    const double ymid = 0.5 * (0.5 + y1), height = y1 - 0.5;
    for (long k = 0; k < n; k++) {
      double cy = 1.0 + h * (double)(k / cols);
      s->bodies[k].vel[0] = drift * (cy - ymid) / height;
    }
  }
  double walls[4][4] = {{-1, -0.5, x1 + 1, 0.5}, {-1, 0.5, 0.5, y1}, {x1, 0.5, x1 + 1, y1},
                        {-1, y1, x1 + 1, y1 + 1}};
  for (int k = 0; k < 4; k++) {
    dx_scene_body *b = &s->bodies[s->nbodies++];
    double *q = walls[k];
    double xs[4] = {q[0], q[2], q[2], q[0]}, ys[4] = {q[1], q[1], q[3], q[3]};
    b->nverts = 4;
    memcpy(b->vx, xs, sizeof xs);
    memcpy(b->vy, ys, sizeof ys);
    b->kinematic = true;
    b->group = (uint32_t)k + 1;
  }
  return s;
}

/* A pyramid of `rows` rows of 1 m x 1 m boxes (row k from the bottom has
 * rows - k boxes) on a static ground box, gravity -9.81 m/s^2: the layout of
 * Box2D's large-pyramid benchmark, with gaps so that no two boxes touch at
 * t = 0 (1 cm between the boxes of a row, 1 mm between rows: the pyramid
 * settles by a fall of at most 1 mm a row).  The same positions as
 * tools/box2d_compare.py writes for both engines. */
static dx_scene *make_pyramid(long rows) {
  dx_scene *s = calloc(1, sizeof *s);
  s->nmaterials = 1;
  dx_material *m = &s->materials[0];
  strcpy(m->name, "rock");
  m->density = 2500, m->kn = 2e7, m->ks = 2e7, m->mu = 0.6, m->mu_wall = 0.6, m->damping = 0.7;
  m->young = 20e9, m->poisson = 0.2, m->sigma_ci = 30e6, m->m_i = 25, m->k_ic = 0.2e6;
  s->dt_safety = 0.1, s->thickness = 1, s->law = DX_LAW_POLY, s->overlap_tol = 1e-3;
  s->gravity[1] = -9.81;
  const long n = rows * (rows + 1) / 2;
  s->bodies = calloc((size_t)n + 1, sizeof *s->bodies);
  const double pitch = 1.01, lift = 1.001; /* m, centre to centre */
  for (long k = 0; k < rows; k++)
    for (long q = 0; q < rows - k; q++) {
      dx_scene_body *b = &s->bodies[s->nbodies++];
      double cx = pitch * ((double)q + 0.5 * (double)k), cy = 0.5005 + lift * (double)k;
      double xs[4] = {cx - 0.5, cx + 0.5, cx + 0.5, cx - 0.5};
      double ys[4] = {cy - 0.5, cy - 0.5, cy + 0.5, cy + 0.5};
      b->nverts = 4;
      memcpy(b->vx, xs, sizeof xs);
      memcpy(b->vy, ys, sizeof ys);
    }
  dx_scene_body *g = &s->bodies[s->nbodies++];
  double x1 = pitch * (double)rows + 2;
  double gx[4] = {-2, x1, x1, -2}, gy[4] = {-1, -1, 0, 0};
  g->nverts = 4;
  memcpy(g->vx, gx, sizeof gx);
  memcpy(g->vy, gy, sizeof gy);
  g->kinematic = true;
  g->group = 1;
  return s;
}

/* One rank's counters over the timed steps, gathered on rank 0. */
typedef struct rank_row {
  int64_t owned, ghosts, contacts, computed, step_bytes, migrated, migrated_timed, rebuilds,
      rebuilds_timed, light_timed, rebalances, rebalances_timed, rebuild_bytes_timed;
  double comm_s, step_s, imbalance;
  char stages[240]; /* the local world's stage seconds over the timed steps */
} rank_row;

/* The lattice over the ranks of the job (dx_dist): the same scene, warm-up
 * and timed steps as the one-rank path, timed between barriers so the
 * time is the slowest rank's (each rank's clock starts when all are ready
 * and stops when all are done).  Every rank runs this; rank 0 prints. */
static int bench_step_ranks(long n, int steps, int warmup, int reps, int threads, double drift,
                            double margin, int cache) {
  dx_error e = {0};
  dx_comm *c = NULL;
  if (dx_comm_create(&c, 0, &e) != DX_OK) {
    fprintf(stderr, "bench step: %s\n", e.message);
    return 1;
  }
  const int rank = dx_comm_rank(c), size = dx_comm_size(c);
  enum { MAXR = 16 };
  int nr = reps > MAXR ? MAXR : reps;
  double rate[MAXR];
  uint64_t hash = 0;
  rank_row *all = NULL; /* rank 0: every rank's row of the last repetition */
  size_t *off = calloc((size_t)size + 1, sizeof *off);
  omp_set_num_threads(threads);
  int rc = 0;
  for (int r = 0; r < nr && !rc; r++) {
    dx_scene *s = make_scene(n, 1, drift, margin);
    s->threads = threads;
    s->contact_cache = cache > 0;
    dx_dist *d = NULL;
    if (dx_dist_create(c, s, &d, &e) != DX_OK) {
      fprintf(stderr, "bench step: rank %d: %s\n", rank, e.message);
      rc = 1;
      free(s->bodies), free(s);
      break;
    }
    dx_dist_local(d)->two_pass = cache == 1;
    free(s->bodies);
    s->bodies = NULL;
    s->nbodies = 0;
    dx_dist_stats st0, st1;
    if (dx_dist_step(d, warmup, &e) != DX_OK) rc = 1;
    dx_dist_stats_get(d, &st0);
    memset(&dx_dist_local(d)->prof, 0, sizeof dx_dist_local(d)->prof);
    double t0 = 0, t1 = 0, el = 0;
    if (!rc && dx_comm_barrier(c, &e) == DX_OK) {
      t0 = dx_bench_now();
      if (dx_dist_step(d, steps, &e) != DX_OK) rc = 1;
      el = dx_bench_now() - t0; /* this rank's own time, before the barrier */
      if (!rc && dx_comm_barrier(c, &e) != DX_OK) rc = 1;
      t1 = dx_bench_now();
    } else
      rc = 1;
    if (!rc && dx_dist_hash(d, &hash, &e) != DX_OK) rc = 1;
    if (rc) {
      fprintf(stderr, "bench step: rank %d: %s\n", rank, e.message);
      dx_dist_destroy(d);
      free(s);
      break;
    }
    rate[r] = (double)n * steps / (t1 - t0);
    dx_dist_stats_get(d, &st1);
    rank_row me = {st1.owned, st1.ghosts, st1.contacts, st1.computed, st1.step_bytes,
                   st1.migrated, st1.migrated - st0.migrated, st1.rebuilds,
                   st1.rebuilds - st0.rebuilds, st1.light_rebuilds - st0.light_rebuilds, st1.rebalances, st1.rebalances - st0.rebalances,
                   st1.rebuild_bytes - st0.rebuild_bytes, st1.comm_s - st0.comm_s, el,
                   st1.imbalance, ""};
    const dx_profile *pf = &dx_dist_local(d)->prof;
    size_t len = 0;
    for (int k = 0; k < pf->n && len < sizeof me.stages - 40; k++)
      len += (size_t)snprintf(me.stages + len, sizeof me.stages - len, "%s%s=%.3f", k ? ";" : "",
                              pf->name[k], pf->seconds[k]);
    void *buf = NULL;
    if (dx_comm_allgatherv(c, &me, sizeof me, &buf, off, &e) != DX_OK) {
      fprintf(stderr, "bench step: rank %d: %s\n", rank, e.message);
      rc = 1;
    }
    free(all);
    all = buf;
    dx_dist_destroy(d);
    free(s);
  }
  if (!rc && rank == 0) {
    double med = dx_bench_median(rate, nr), mn = dx_bench_min(rate, nr);
    printf("n,ranks,threads,steps,drift,particle_steps_per_s_median,particle_steps_per_s_min,"
           "reps,hash\n");
    printf("%ld,%d,%d,%d,%g,%.6g,%.6g,%d,%016llx\n", n, size, threads, steps, drift, med, mn, nr,
           (unsigned long long)hash);
    /* per rank, from the last repetition: step_bytes is what the rank
     * sends each step now; comm_share the rank's seconds in exchanges and
     * reductions over its own time in the timed steps */
    printf("rank,owned,ghosts,contacts,computed,step_bytes,bytes_per_ghost,comm_s,step_s,"
           "comm_share,rebuilds_timed,light_rebuilds_timed,rebuild_bytes_timed,migrated_timed,migrated_total,"
           "rebalances,rebalances_timed,imbalance,stage_s\n");
    for (int q = 0; q < size; q++) {
      const rank_row *o = &all[q];
      printf("%d,%lld,%lld,%lld,%lld,%lld,%.1f,%.4f,%.4f,%.4f,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%.4f,%s\n", q,
             (long long)o->owned, (long long)o->ghosts, (long long)o->contacts,
             (long long)o->computed, (long long)o->step_bytes,
             o->ghosts ? (double)o->step_bytes / (double)o->ghosts : 0.0, o->comm_s, o->step_s,
             o->step_s > 0 ? o->comm_s / o->step_s : 0.0, (long long)o->rebuilds_timed,
             (long long)o->light_timed,
             (long long)o->rebuild_bytes_timed, (long long)o->migrated_timed,
             (long long)o->migrated, (long long)o->rebalances, (long long)o->rebalances_timed,
             o->imbalance, o->stages);
    }
    fprintf(stderr,
            "bench step: n %ld over %d ranks x %d thread(s): %.3g particle-steps/s (median of %d), "
            "state hash %016llx\n",
            n, size, threads, med, nr, (unsigned long long)hash);
  }
  free(all);
  free(off);
  dx_comm_destroy(c);
  return rc;
}

int dx_bench_step(int argc, char **argv) {
  long n = 10000;
  int steps = 200, reps = 3, ref = 0, nthreads = 2, threads[8] = {1, 2}, warmup = 50;
  /* mode per configuration: 0 cache off, 1 on in two stages, 2 on in one pass */
  int caches[3] = {2, 0, 0}, ncache = 1;
  static const char *const mode_name[3] = {"off", "two", "on"};
  int pyramid = 0;
  double drift = 0, ghost_margin = DX_SCENE_GHOST_MARGIN;
  for (int k = 0; k < argc; k++) {
    if (!strcmp(argv[k], "--n") && k + 1 < argc) n = atol(argv[++k]);
    else if (!strcmp(argv[k], "--steps") && k + 1 < argc) steps = atoi(argv[++k]);
    else if (!strcmp(argv[k], "--reps") && k + 1 < argc) reps = atoi(argv[++k]);
    else if (!strcmp(argv[k], "--threads") && k + 1 < argc) nthreads = dx_bench_parse_int_list(argv[++k], threads, 8);
    else if (!strcmp(argv[k], "--warmup") && k + 1 < argc) warmup = atoi(argv[++k]);
    else if (!strcmp(argv[k], "--ref")) ref = 1;
    else if (!strcmp(argv[k], "--drift") && k + 1 < argc) drift = atof(argv[++k]);
    else if (!strcmp(argv[k], "--ghost-margin") && k + 1 < argc) ghost_margin = atof(argv[++k]);
    else if (!strcmp(argv[k], "--scene") && k + 1 < argc && !strcmp(argv[k + 1], "lattice")) k++;
    else if (!strcmp(argv[k], "--scene") && k + 1 < argc && !strcmp(argv[k + 1], "pyramid"))
      pyramid = 1, k++;
    else if (!strcmp(argv[k], "--cache") && k + 1 < argc && !strcmp(argv[k + 1], "on")) k++;
    else if (!strcmp(argv[k], "--cache") && k + 1 < argc && !strcmp(argv[k + 1], "off"))
      caches[0] = 0, k++;
    else if (!strcmp(argv[k], "--cache") && k + 1 < argc && !strcmp(argv[k + 1], "two"))
      caches[0] = 1, k++;
    else if (!strcmp(argv[k], "--cache") && k + 1 < argc && !strcmp(argv[k + 1], "both"))
      caches[0] = 0, caches[1] = 2, ncache = 2, k++;
    else if (!strcmp(argv[k], "--cache") && k + 1 < argc && !strcmp(argv[k + 1], "all"))
      caches[0] = 0, caches[1] = 1, caches[2] = 2, ncache = 3, k++;
    else {
      fprintf(stderr, "usage: dexfem bench step [--n N] [--threads 1,2] [--steps S] [--warmup W] [--reps R] [--ref] [--cache on|off|two|both|all] [--scene lattice|pyramid] [--drift V] [--ghost-margin M]\n");
      return 2;
    }
  }
  if (n < 1 || steps < 1 || reps < 1 || nthreads < 1 || !(ghost_margin >= 0)) {
    fprintf(stderr, "bench step: --n, --steps, --reps and --threads must be positive, --ghost-margin not negative\n");
    return 2;
  }
  if (dx_comm_world_size() > 1) {
    if (pyramid || ref || ncache > 1) {
      fprintf(stderr, "bench step: over ranks, the lattice only, without --ref, one --cache mode\n");
      return 2;
    }
    return bench_step_ranks(n, steps, warmup, reps, threads[0], drift, ghost_margin, caches[0]);
  }
  long rows = 0;
  if (pyramid) { /* the smallest pyramid of at least n boxes */
    while (rows * (rows + 1) / 2 < n) rows++;
    n = rows * (rows + 1) / 2;
  }
  printf("n,threads,kernels,steps,particle_steps_per_s_median,particle_steps_per_s_min,"
         "speedup_vs_first_paired_median,contacts,broad_rebuilds_per_step,"
         "bytes_per_particle_arrays,bytes_per_particle_rss,bytes_per_particle_peak,cache,"
         "narrow_hit_rate,speedup_vs_cache_off_paired_median,stage_shares\n");
  /* One result per thread count.  The repetitions interleave the thread
   * counts (rep 1: 1, 2 threads; rep 2: 1, 2 ...), so a slow spell of a
   * shared machine hits every configuration, and the speedup is the median
   * of the per-repetition ratios of runs made back to back. */
  enum { MAXT = 16, MAXR = 16 };
  struct result {
    double rate[MAXR];
    char shares[512];
    size_t contacts;
    double rebuilds, bpp, bpp_rss, bpp_peak, hits;
    uint64_t hash; /* the state after warm-up and timed steps (dx_world_hash) */
  } *res = calloc(3 * (size_t)MAXT, sizeof *res);
  if (!res) return 1;
  int nr = reps > MAXR ? MAXR : reps;
  if (nthreads > MAXT) nthreads = MAXT;
  /* configuration q: thread count threads[q / ncache], cache caches[q % ncache] */
  const int nconf = nthreads * ncache;
  for (int r = 0; r < nr; r++) {
    for (int q = 0; q < nconf; q++) {
      const int t = q / ncache;
      struct result *o = &res[q];
      omp_set_num_threads(threads[t]);
      long rss0 = rss_kib();
      dx_scene *s = pyramid ? make_pyramid(rows) : make_scene(n, 1, drift, ghost_margin);
      s->threads = threads[t];
      s->contact_cache = caches[q % ncache] > 0;
      dx_world *w = NULL;
      dx_error e = {0};
      if (dx_world_create(s, &w, &e) != DX_OK) {
        fprintf(stderr, "bench step: %s\n", e.message);
        return 1;
      }
      w->use_ref = ref;
      w->two_pass = caches[q % ncache] == 1;
      /* the explicit body list is input (600 bytes a body), not world
       * state: the world copied what it needs */
      free(s->bodies);
      s->bodies = NULL;
      s->nbodies = 0;
      /* From here the peak resident size is the running world's: reset the
       * process's high-water mark (Linux >= 4.0; the scene's body list,
       * input the world has copied, has just been freed) and force one
       * contact rebuild, whose scratch (broad phase, merge) is the peak of
       * a run; the 1 M lattice would not rebuild within the timed steps. */
      FILE *cr = fopen("/proc/self/clear_refs", "w");
      if (cr) fputs("5", cr), fclose(cr);
      if (dx_contacts_rebuild(w, &e) != DX_OK) {
        fprintf(stderr, "bench step: %s\n", e.message);
        return 1;
      }
      /* untimed: the lattice's initial overlaps relax (damped) and the
       * contact network settles, as in a compacted sample */
      dx_world_step(w, warmup, &e);
      memset(&w->prof, 0, sizeof w->prof);
      int64_t b0 = w->broad_builds;
      w->narrow_pairs = w->narrow_hits = 0;
      double t0 = dx_bench_now();
      if (dx_world_step(w, steps, &e) != DX_OK) {
        fprintf(stderr, "bench step: %s\n", e.message);
        return 1;
      }
      double el = dx_bench_now() - t0;
      o->rate[r] = (double)n * steps / el;
      o->contacts = dx_world_contact_count(w);
      o->hash = dx_world_hash(w);
      o->hits = w->narrow_pairs ? (double)w->narrow_hits / (double)w->narrow_pairs : 0;
      o->rebuilds = (double)(w->broad_builds - b0) / steps;
      o->bpp = world_bytes(w) / (double)n;
      o->bpp_rss = (double)(rss_kib() - rss0) * 1024.0 / (double)n;
      /* peak since the reset above (where clear_refs is not writable, the
       * process's peak: an upper bound) */
      o->bpp_peak = (double)(status_kib("VmHWM:") - rss0) * 1024.0 / (double)n;
      double tot = 0;
      for (int k = 0; k < w->prof.n; k++) tot += w->prof.seconds[k];
      size_t len = 0;
      o->shares[0] = 0;
      for (int k = 0; k < w->prof.n && len < sizeof o->shares - 40; k++)
        len += (size_t)snprintf(o->shares + len, sizeof o->shares - len, "%s%s=%.1f%%",
                                k ? ";" : "", w->prof.name[k], 100 * w->prof.seconds[k] / tot);
      dx_world_destroy(w);
      free(s->bodies);
      free(s);
    }
  }
  /* the pairing first: dx_bench_median sorts its argument */
  /* speedup vs the first configuration with the same cache setting (the
   * first thread count), and vs the same thread count without the cache */
  double ratio[3 * MAXT][MAXR], vs_off[3 * MAXT][MAXR];
  for (int q = 0; q < nconf; q++)
    for (int r = 0; r < nr; r++) {
      ratio[q][r] = res[q].rate[r] / res[q % ncache].rate[r];
      vs_off[q][r] = res[q].rate[r] / res[q - q % ncache].rate[r];
    }
  for (int q = 0; q < nconf; q++) {
    const int t = q / ncache, cache = caches[q % ncache];
    const char *mode = mode_name[cache];
    struct result *o = &res[q];
    double med = dx_bench_median(o->rate, nr), mn = dx_bench_min(o->rate, nr);
    double sp = dx_bench_median(ratio[q], nr), so = dx_bench_median(vs_off[q], nr);
    printf("%ld,%d,%s,%d,%.6g,%.6g,%.3f,%zu,%.4f,%.0f,%.0f,%.0f,%s,%.4f,%.3f,%s\n", n, threads[t],
           ref ? "ref" : "fast", steps, med, mn, sp, o->contacts, o->rebuilds, o->bpp, o->bpp_rss,
           o->bpp_peak, mode, o->hits, ncache > 1 ? so : 1.0, o->shares);
    fprintf(stderr,
            "bench step: n %ld, %d thread(s), cache %s: %.3g particle-steps/s (median of %d)", n,
            threads[t], mode, med, nr);
    if (cache) fprintf(stderr, ", %.1f %% narrow-phase hits", 100 * o->hits);
    fprintf(stderr, ", state hash %016llx", (unsigned long long)o->hash);
    fputc('\n', stderr);
    if (t > 0) fprintf(stderr, "  speedup vs %d thread(s): %.2fx (median of paired ratios)\n",
                       threads[0], sp);
    if (ncache > 1 && cache)
      fprintf(stderr, "  speedup vs cache off: %.2fx (median of paired ratios)\n", so);
  }
  free(res);
  return 0;
}
