/* The distributed world (engine/par/dist.c) on whatever rank count the test
 * runs with (meson runs it alone and on 1, 2, 3 and 4 ranks under mpirun,
 * tests/mpi/run.sh):
 * every case compares against the same scene stepped in one world on each
 * rank, bit for bit, and checks that the exchanges it relies on happened. */
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "base/comm.h"
#include "engine/dem/world.h"
#include "engine/par/dist.h"
#include "engine/sim/run.h"
#include "engine/sim/sim.h"
#include "fixtures.h"
#include "harness.h"
#include "mpi/ranks.h"
#include "vtp_read.h"

/* every rank of the job (tests/mpi/ranks.c starts them) */
#define comm dx_test_world()

/* A scene of the source tree with overrides; NULL (the case failed) when
 * it cannot be read. */
static dx_scene *load(const char *path, const char *const *ov, int nov) {
  dx_error e = {0};
  dx_scene *s = NULL;
  if (dx_scene_load(path, ov, nov, &s, &e) != DX_OK) dx_test_fail(__FILE__, __LINE__, "%s", e.message);
  return s;
}

/* The distributed world of s over every rank; NULL (the case failed, with
 * the message) when it cannot be made. */
static dx_dist *make_dist(const dx_scene *s) {
  dx_error e = {0};
  dx_dist *d = NULL;
  if (dx_dist_create(comm, s, &d, &e) != DX_OK) dx_test_fail(__FILE__, __LINE__, "dist: %s", e.message);
  return d;
}

/* the walls' group forces at the end of the last run of each kind (N) */
static double serial_groups[16][2], dist_groups[16][2];
static int serial_ngroups, dist_ngroups;

/* the serial hash after n steps (and after n/2 in *mid) */
static uint64_t serial_hash(const dx_scene *s, int64_t n, uint64_t *mid) {
  dx_error e = {0};
  dx_world *w = NULL;
  if (dx_world_create(s, &w, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "serial: %s", e.message);
    return 0;
  }
  DX_EXPECT(dx_world_step(w, n / 2, &e) == DX_OK);
  *mid = dx_world_hash(w);
  DX_EXPECT(dx_world_step(w, n - n / 2, &e) == DX_OK);
  uint64_t h = dx_world_hash(w);
  serial_ngroups = w->ngroups;
  for (int g = 0; g < w->ngroups; g++)
    serial_groups[g][0] = w->groups[g].force[0], serial_groups[g][1] = w->groups[g].force[1];
  dx_world_destroy(w);
  return h;
}

/* The distributed run's hashes, its counters summed over the ranks. */
static uint64_t dist_hash(const dx_scene *s, int64_t n, uint64_t *mid, dx_dist_stats *sum) {
  dx_error e = {0};
  dx_dist *d = make_dist(s);
  if (!d) return 0;
  uint64_t h = 0;
  DX_EXPECT(dx_dist_step(d, n / 2, &e) == DX_OK);
  DX_EXPECT(dx_dist_hash(d, mid, &e) == DX_OK);
  DX_EXPECT(dx_dist_step(d, n - n / 2, &e) == DX_OK);
  DX_EXPECT(dx_dist_hash(d, &h, &e) == DX_OK);
  dx_dist_stats st;
  dx_dist_stats_get(d, &st);
  const dx_world *w = dx_dist_local(d);
  dist_ngroups = w->ngroups;
  for (int g = 0; g < w->ngroups; g++)
    dist_groups[g][0] = w->groups[g].force[0], dist_groups[g][1] = w->groups[g].force[1];
  int64_t v[7] = {st.owned, st.ghosts, st.rebuilds, st.rebalances, st.migrated, st.step_bytes,
                  st.light_rebuilds};
  DX_EXPECT(dx_comm_allreduce_i64(comm, v, 7, DX_COMM_SUM, &e) == DX_OK);
  memset(sum, 0, sizeof *sum);
  sum->owned = v[0], sum->ghosts = v[1], sum->rebuilds = v[2], sum->rebalances = v[3];
  sum->migrated = v[4], sum->step_bytes = v[5], sum->light_rebuilds = v[6];
  dx_dist_destroy(d);
  return h;
}

/* traffic: the scene keeps particles near the parts' boundaries (ghosts
 * and step messages at the end) */
static void same_as_serial_traffic(const dx_scene *s, int64_t n, dx_dist_stats *sum, int traffic) {
  uint64_t ms, md;
  uint64_t hs = serial_hash(s, n, &ms);
  uint64_t hd = dist_hash(s, n, &md, sum);
  DX_EXPECT_MSG(ms == md, "halfway: serial %016llx, %d ranks %016llx", (unsigned long long)ms,
                dx_comm_size(comm), (unsigned long long)md);
  DX_EXPECT_MSG(hs == hd, "end: serial %016llx, %d ranks %016llx", (unsigned long long)hs,
                dx_comm_size(comm), (unsigned long long)hd);
  /* the walls' forces (what a servo reads) on every rank, bit for bit */
  DX_EXPECT_INT(dist_ngroups, serial_ngroups);
  for (int g = 0; g < serial_ngroups && g < dist_ngroups; g++)
    DX_EXPECT_MSG(dist_groups[g][0] == serial_groups[g][0] && dist_groups[g][1] == serial_groups[g][1],
                  "group %d: force (%.17g, %.17g) N on rank %d, (%.17g, %.17g) N serially", g,
                  dist_groups[g][0], dist_groups[g][1], dx_comm_rank(comm), serial_groups[g][0],
                  serial_groups[g][1]);
  /* every particle is owned exactly once */
  DX_EXPECT_INT(sum->owned, (int64_t)s->nbodies);
  if (dx_comm_size(comm) > 1 && traffic) {
    DX_EXPECT(sum->ghosts > 0);
    DX_EXPECT(sum->step_bytes > 0);
  }
}

static void same_as_serial(const dx_scene *s, int64_t n, dx_dist_stats *sum) {
  same_as_serial_traffic(s, n, sum, 1);
}

DX_TEST(falling_box_same_hash_on_any_rank_count) {
  dx_scene *s = load("scenes/examples/falling-box.json", NULL, 0);
  if (!s) return;
  dx_dist_stats sum;
  same_as_serial(s, 4000, &sum);
  dx_scene_destroy(s);
}

/* Two particles on up to four ranks: the ranks that own nothing step,
 * exchange and reduce with the others all the same. */
DX_TEST(ranks_that_own_nothing_take_part) {
  dx_error e = {0};
  dx_scene *s = load("scenes/examples/two-particles.json", NULL, 0);
  if (!s) return;
  dx_dist_stats sum;
  same_as_serial_traffic(s, 3000, &sum, 0);
  dx_dist *d = NULL;
  if (dx_dist_create(comm, s, &d, &e) == DX_OK) {
    dx_dist_stats st;
    dx_dist_stats_get(d, &st);
    int64_t empty = st.owned == 0;
    DX_EXPECT(dx_comm_allreduce_i64(comm, &empty, 1, DX_COMM_SUM, &e) == DX_OK);
    /* more ranks than bodies: some rank owns none */
    if (dx_comm_size(comm) > s->nbodies) DX_EXPECT(empty > 0);
    dx_dist_destroy(d);
  }
  dx_scene_destroy(s);
}

/* 600 polygons settling in a box under gravity: contacts form and slide
 * across the parts' boundaries, on 1 and 2 threads a rank. */
DX_TEST(settling_assembly_same_hash_threads) {
  for (int t = 1; t <= 2; t++) {
    omp_set_num_threads(t);
    dx_scene *s = fx_assembly();
    dx_dist_stats sum;
    same_as_serial(s, 3000, &sum);
    DX_EXPECT(sum.rebuilds > 0);
    /* over ranks both kinds of rebuild happen: light ones (the particles
     * within the ghost margin of where the ghosts were chosen) and full
     * ones, with the same trajectory as one world */
    if (dx_comm_size(comm) > 1)
      DX_EXPECT_MSG(sum.light_rebuilds > 0 && sum.light_rebuilds < sum.rebuilds,
                    "%lld light rebuilds of %lld", (long long)sum.light_rebuilds, (long long)sum.rebuilds);
    fx_scene_free(s);
  }
  omp_set_num_threads(1);
}

/* the energy law carries its own per-contact length and chord ends */
DX_TEST(energy_law_same_hash) {
  dx_scene *s = fx_assembly();
  s->law = DX_LAW_ENERGY;
  dx_dist_stats sum;
  same_as_serial(s, 1500, &sum);
  fx_scene_free(s);
}

/* A cloud drifting across the cuts at 4 m/s: every particle changes parts,
 * migrating with its contacts' history, and the decomposition follows. */
DX_TEST(drifting_cloud_migrates_and_rebalances) {
  dx_scene *s = fx_scene();
  s->materials[0].damping = 0.0;
  uint64_t r = 11;
  for (int i = 0; i < 12; i++)
    for (int j = 0; j < 12; j++) {
      r = r * 6364136223846793005ull + 1442695040888963407ull;
      double u = (double)(r >> 11) * 0x1.0p-53;
      dx_scene_body *b = fx_ngon(s, 3 + (int)(u * 5), 0.2, 0.45 * j, 0.45 * i, 6 * u);
      b->vel[0] = 4.0 + 0.6 * (u - 0.5);
      b->vel[1] = 0.6 * (0.5 - u);
    }
  s->duration = 0;
  dx_dist_stats sum;
  same_as_serial(s, 6000, &sum);
  if (dx_comm_size(comm) > 1) {
    DX_EXPECT_MSG(sum.migrated > 0, "no particle migrated");
    DX_EXPECT_MSG(sum.rebalances > dx_comm_size(comm), "%lld decompositions on %d ranks",
                  (long long)sum.rebalances, dx_comm_size(comm));
  }
  fx_scene_free(s);
}

/* The XFEM part of the cost counts (dx_dist_set_xfem_dofs): apart, still
 * rectangles (no contacts: each costs 1), the left half given bodies of 400
 * DOFs checked every 20 steps (each weighs 400 DX_DIST_DOF_COST / 20): the next rebuild's
 * decomposition balances the weighted cost, so the ranks' particle counts
 * differ (a cut through the middle of the unweighted counts would leave
 * the weighted imbalance near 2). */
DX_TEST(xfem_dofs_weigh_in_the_decomposition) {
  const int P = dx_comm_size(comm);
  if (P < 2) {
    printf("  one rank: nothing to decompose\n");
    return;
  }
  dx_scene *s = fx_scene();
  for (int i = 0; i < 8; i++)
    for (int j = 0; j < 24; j++) {
      /* rows shifted by 3 cm each: no two centroids share an x, so a cut
       * can fall between any two particles */
      const double x0 = 0.5 * j + 0.03 * i;
      fx_rect(s, x0, 0.5 * i, x0 + 0.3, 0.5 * i + 0.3);
    }
  s->gravity[0] = s->gravity[1] = 0;
  s->duration = 0;
  dx_error e = {0};
  dx_dist *d = make_dist(s);
  if (!d) {
    fx_scene_free(s);
    return;
  }
  /* the left half by id, from a whole world every rank makes alike */
  dx_world *w = NULL;
  DX_EXPECT(dx_world_create(s, &w, &e) == DX_OK);
  const size_t n = w ? w->p.count : 0;
  int32_t *id = malloc((n + 1) * sizeof *id), *dofs = malloc((n + 1) * sizeof *dofs);
  size_t nh = 0;
  for (size_t k = 0; k < n; k++)
    if (w->p.x[k] < 6.0) id[nh] = w->p.id[k], dofs[nh++] = 400;
  DX_EXPECT(nh == n / 2);
  DX_EXPECT(dx_dist_set_xfem_dofs(d, id, dofs, nh, 20, &e) == DX_OK);
  DX_EXPECT(dx_dist_xfem_weight(d, id[0]) == (int64_t)ceil(400 * DX_DIST_DOF_COST / 20));
  DX_EXPECT(dx_dist_xfem_weight(d, w->p.id[n - 1]) == 0);
  DX_EXPECT(dx_dist_rebuild_now(d, dx_dist_local(d), &e) == DX_OK);
  dx_dist_stats st;
  dx_dist_stats_get(d, &st);
  /* each rank's weighted cost, and its particles */
  int64_t cost = 0;
  const dx_world *l = dx_dist_local(d);
  for (size_t k = 0; k < l->p.count; k++)
    if (dx_dist_owns(d, k)) cost += 1 + dx_dist_xfem_weight(d, l->p.id[k]);
  int64_t mx[2] = {cost, st.owned}, mn[2] = {-cost, -st.owned}, tot[1] = {cost};
  DX_EXPECT(dx_comm_allreduce_i64(comm, mx, 2, DX_COMM_MAX, &e) == DX_OK);
  DX_EXPECT(dx_comm_allreduce_i64(comm, mn, 2, DX_COMM_MAX, &e) == DX_OK);
  DX_EXPECT(dx_comm_allreduce_i64(comm, tot, 1, DX_COMM_SUM, &e) == DX_OK);
  /* the weighted costs balanced as the threshold asks; the counts not */
  DX_EXPECT_MSG((double)mx[0] <= DX_DIST_REBALANCE * (double)tot[0] / P,
                "heaviest part %lld of a mean %.1f", (long long)mx[0], (double)tot[0] / P);
  DX_EXPECT_MSG(mx[1] >= 2 * -mn[1], "particles per rank %lld to %lld", (long long)-mn[1],
                (long long)mx[1]);
  DX_EXPECT(st.imbalance <= DX_DIST_REBALANCE);
  free(id), free(dofs);
  dx_world_destroy(w);
  dx_dist_destroy(d);
  fx_scene_free(s);
}

DX_TEST(gathered_world_is_the_serial_world) {
  dx_scene *s = fx_assembly();
  dx_error e = {0};
  dx_world *w = NULL;
  dx_dist *d = NULL;
  DX_EXPECT(dx_world_create(s, &w, &e) == DX_OK);
  DX_EXPECT(dx_dist_create(comm, s, &d, &e) == DX_OK);
  if (!w || !d) goto out;
  DX_EXPECT(dx_world_step(w, 800, &e) == DX_OK);
  DX_EXPECT(dx_dist_step(d, 800, &e) == DX_OK);
  dx_world *f = NULL;
  DX_EXPECT(dx_dist_gather(d, &f, &e) == DX_OK);
  if (dx_comm_rank(comm) != 0) {
    DX_EXPECT(f == NULL);
    goto out;
  }
  DX_EXPECT(f != NULL);
  if (!f) goto out;
  DX_EXPECT(dx_world_hash(f) == dx_world_hash(w));
  DX_EXPECT_INT(f->c.count, w->c.count);
  /* the contacts' forces and the particles' resultants, bit for bit */
  int same = f->c.count == w->c.count;
  for (size_t k = 0; same && k < w->c.count; k++)
    same = f->c.fn[k] == w->c.fn[k] && f->c.area[k] == w->c.area[k] && f->c.px[k] == w->c.px[k];
  for (size_t k = 0; same && k < w->p.count; k++)
    same = f->p.fx[k] == w->p.fx[k] && f->p.torque[k] == w->p.torque[k];
  DX_EXPECT_MSG(same, "the gathered contacts or resultants differ from the serial world's");
  for (int g = 0; g < w->ngroups; g++)
    DX_EXPECT(f->groups[g].force[1] == w->groups[g].force[1]);
out:
  dx_dist_destroy(d);
  dx_world_destroy(w);
  fx_scene_free(s);
}

DX_TEST(scene_with_a_protocol_is_refused_on_every_rank) {
  dx_error e = {0};
  dx_scene *s = load("scenes/direct-shear-small.json", NULL, 0);
  if (!s) return;
  dx_dist *d = NULL;
  DX_EXPECT(dx_dist_create(comm, s, &d, &e) == DX_ERR_UNSUPPORTED);
  DX_EXPECT(d == NULL);
  DX_EXPECT(strstr(e.message, "shear box") != NULL);
  dx_scene_destroy(s);
}

/* A dt far above the stable one: the state blows up; every rank returns
 * the error within 256 steps, naming the particle (and, on the others, the
 * rank that found it). */
DX_TEST(an_unstable_state_stops_every_rank) {
  dx_scene *s = fx_assembly();
  s->dt = 0.05;
  s->dt_safety = 0;
  dx_error e = {0};
  dx_dist *d = make_dist(s);
  if (!d) {
    fx_scene_free(s);
    return;
  }
  dx_status st = dx_dist_step(d, 2000, &e);
  DX_EXPECT_INT(st, DX_ERR_NUMERIC);
  DX_EXPECT(strstr(e.message, "particle") != NULL);
  int64_t step = dx_dist_local(d)->step;
  int64_t lo = step, hi = step;
  DX_EXPECT(dx_comm_allreduce_i64(comm, &lo, 1, DX_COMM_MIN, &e) == DX_OK);
  DX_EXPECT(dx_comm_allreduce_i64(comm, &hi, 1, DX_COMM_MAX, &e) == DX_OK);
  DX_EXPECT_INT(lo, hi);
  DX_EXPECT(step < 2000);
  dx_dist_destroy(d);
  fx_scene_free(s);
}

/* The shear box over the ranks, through the run driver: the protocol's
 * servos read the wall forces and contact counts of the whole world, its
 * phases test the out-of-balance and void ratios (whose search restarts
 * the preparation from the generated poses, every particle migrating
 * back), and rank 0 writes the results folder from the gathered state: the
 * files of one rank's run, byte for byte. */
static int same_file(const char *a, const char *b) {
  FILE *f = fopen(a, "rb"), *g = fopen(b, "rb");
  int same = f && g;
  while (same) {
    int x = fgetc(f), y = fgetc(g);
    if (x != y) same = 0;
    if (x == EOF || y == EOF) break;
  }
  if (f) fclose(f);
  if (g) fclose(g);
  return same;
}

/* A file's text (up to 1 MB) in a buffer the next call overwrites; NULL
 * when it cannot be read. */
static char *slurp_text(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  static char txt[1 << 20];
  size_t m = fread(txt, 1, sizeof txt - 1, f);
  fclose(f);
  txt[m] = 0;
  return txt;
}

/* A JSON file parsed (NULL when absent or not JSON); the caller deletes it. */
static cJSON *read_json(const char *path) {
  const char *t = slurp_text(path);
  return t ? cJSON_Parse(t) : NULL;
}

static char *hash_of(const char *run_json, char *buf, size_t n) {
  const char *txt = slurp_text(run_json);
  buf[0] = 0;
  if (!txt) return buf;
  const char *h = strstr(txt, "\"state_hash\"");
  if (h && (h = strchr(h + 12, '"'))) snprintf(buf, n, "%.16s", h + 1);
  return buf;
}

/* The scene run once on rank 0 alone and once on every rank, the files
 * compared byte for byte (rank 0), then one rank's last checkpoint resumed
 * on every rank to the uninterrupted hash.  The folders are
 * /tmp/dx-test-dist-PID-*, PID rank 0's (*pid). */
static void one_and_all(const dx_scene *s, const char *const *files, size_t nfiles, int64_t *pid) {
  dx_error e = {0};
  *pid = 0;
  if (dx_comm_size(comm) == 1) {
    /* one rank runs the one-rank driver: nothing to compare (meson runs
     * these cases on 2 to 4 ranks) */
    printf("  one rank: the run cases compare 2 or more ranks with one\n");
    return;
  }
  const int me = dx_comm_rank(comm);
  *pid = (int64_t)getpid();
  DX_EXPECT(dx_comm_bcast(comm, pid, sizeof *pid, 0, &e) == DX_OK);
  char one[256], all[256];
  snprintf(one, sizeof one, "/tmp/dx-test-dist-%lld-one", (long long)*pid);
  snprintf(all, sizeof all, "/tmp/dx-test-dist-%lld-all", (long long)*pid);
  dx_run_options o1 = {.out_dir = one, .force = true}, oa = {.out_dir = all, .force = true};
  int64_t ok1 = 1;
  if (me == 0) ok1 = dx_run_scene(s, &o1, NULL, &e) == DX_OK;
  DX_EXPECT(dx_comm_bcast(comm, &ok1, sizeof ok1, 0, &e) == DX_OK);
  DX_EXPECT_MSG(ok1, "the one-rank run: %s", e.message);
  dx_run_summary sum = {0};
  dx_status st = dx_run_scene_ranks(s, &oa, &sum, &e);
  DX_EXPECT_MSG(st == DX_OK, "%d ranks: %s", dx_comm_size(comm), e.message);
  if (me == 0 && st == DX_OK && ok1) {
    for (size_t q = 0; q < nfiles; q++) {
      char a[600], b[600];
      snprintf(a, sizeof a, "%s/%s", one, files[q]);
      snprintf(b, sizeof b, "%s/%s", all, files[q]);
      DX_EXPECT_MSG(same_file(a, b), "%s differs between 1 and %d ranks", files[q], dx_comm_size(comm));
    }
    char a[600], b[600], h1[32], h2[32];
    snprintf(a, sizeof a, "%s/run.json", one);
    snprintf(b, sizeof b, "%s/run.json", all);
    DX_EXPECT_MSG(hash_of(a, h1, sizeof h1)[0] && !strcmp(h1, hash_of(b, h2, sizeof h2)),
                  "state hash %s on one rank, %s on %d", h1, h2, dx_comm_size(comm));
    /* run.json's ranks: every rank's stages and their sums; every rank
     * reduces its resultants once a step */
    cJSON *j = read_json(b);
    const cJSON *rk = cJSON_GetObjectItem(j, "ranks");
    const cJSON *steps = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "counters"), "steps");
    DX_EXPECT(rk && cJSON_GetObjectItem(rk, "count") &&
              cJSON_GetObjectItem(rk, "count")->valuedouble == dx_comm_size(comm));
    DX_EXPECT(cJSON_GetArraySize(cJSON_GetObjectItem(rk, "each")) == dx_comm_size(comm));
    double reduces = -1;
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(rk, "stages_summed"))
      if (!strcmp(cJSON_GetObjectItem(e, "name")->valuestring, "reduce"))
        reduces = cJSON_GetObjectItem(e, "calls")->valuedouble;
    DX_EXPECT_MSG(steps && reduces == dx_comm_size(comm) * steps->valuedouble,
                  "summed reduce calls %g, %d ranks x %g steps", reduces, dx_comm_size(comm),
                  steps ? steps->valuedouble : -1);
    /* the rebuilds: light ones with the default ghost margin, none with 0 */
    double rebuilds = 0, light = 0;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(rk, "each")) {
      rebuilds += cJSON_GetObjectItem(e, "rebuilds")->valuedouble;
      light += cJSON_GetObjectItem(e, "light_rebuilds")->valuedouble;
    }
    if (dx_comm_size(comm) > 1)
      DX_EXPECT_MSG(s->ghost_margin > 0 ? light > 0 && light < rebuilds : light == 0,
                    "%g light rebuilds of %g at ghost margin %g", light, rebuilds, s->ghost_margin);
    /* breakage: each check ran on one rank (the solves over the ranks are
     * the one rank's), every rank took a share, and each body sent to a
     * new checker arrived */
    cJSON *j1 = cJSON_GetObjectItem(j, "breakage") ? read_json(a) : NULL;
    const cJSON *bk1 = cJSON_GetObjectItem(j1, "breakage");
    if (bk1) {
      double solves = 0, jobs = 0, most = 0, in = 0, out = 0;
      cJSON_ArrayForEach(e, cJSON_GetObjectItem(rk, "each")) {
        double n = cJSON_GetObjectItem(e, "fracture_jobs")->valuedouble;
        solves += cJSON_GetObjectItem(e, "fracture_solves")->valuedouble;
        /* every rank that checked weighed its bodies (the decomposition's
         * XFEM cost counts) */
        if (n > 0) DX_EXPECT(cJSON_GetObjectItem(e, "fracture_dofs")->valuedouble >= 2 * n);
        in += cJSON_GetObjectItem(e, "bodies_received")->valuedouble;
        out += cJSON_GetObjectItem(e, "bodies_sent")->valuedouble;
        jobs += n;
        most = n > most ? n : most;
      }
      const double solves1 = cJSON_GetObjectItem(bk1, "solves")->valuedouble;
      DX_EXPECT_MSG(solves1 > 0 && solves == solves1, "solves summed over %d ranks %g, one rank %g",
                    dx_comm_size(comm), solves, solves1);
      DX_EXPECT_MSG(most < 0.75 * jobs, "one rank ran %g of the %g fracture jobs", most, jobs);
      DX_EXPECT_MSG(in > 0 && in == out, "bodies sent %g, received %g", out, in);
    }
    cJSON_Delete(j1);
    cJSON_Delete(j);
  }
  /* the one rank's last checkpoint, read on every rank and split as it
   * lies: the run ends with the uninterrupted run's hash */
  char from[600], res[256];
  snprintf(from, sizeof from, "%s/checkpoint-last.dxc", one);
  snprintf(res, sizeof res, "/tmp/dx-test-dist-%lld-from", (long long)*pid);
  dx_run_options of = {.out_dir = res, .force = true, .from = from};
  st = dx_run_scene_ranks(s, &of, NULL, &e);
  DX_EXPECT_MSG(st == DX_OK, "from %s on %d ranks: %s", from, dx_comm_size(comm), e.message);
  if (me == 0 && st == DX_OK) {
    char a[600], b[600], h1[32], h2[32];
    snprintf(a, sizeof a, "%s/run.json", one);
    snprintf(b, sizeof b, "%s/run.json", res);
    DX_EXPECT_MSG(hash_of(a, h1, sizeof h1)[0] && !strcmp(h1, hash_of(b, h2, sizeof h2)),
                  "state hash %s uninterrupted, %s from its last checkpoint on %d ranks", h1, h2,
                  dx_comm_size(comm));
  }
  /* the ranks' own checkpoints: a manifest and one part per rank (the
   * older generations' parts gone), which resume on every rank and on
   * rank 0 alone to the uninterrupted hash */
  if (me == 0) {
    char cmd[900];
    snprintf(cmd, sizeof cmd, "test $(ls %s | grep -c '^checkpoint-last.dxc.part-') -eq %d", all,
             dx_comm_size(comm));
    DX_EXPECT_MSG(system(cmd) == 0, "%s: not one checkpoint-last part per rank", all);
  }
  snprintf(from, sizeof from, "%s/checkpoint-last.dxc", all);
  for (int alone = 0; alone < 2; alone++) {
    snprintf(res, sizeof res, "/tmp/dx-test-dist-%lld-from-%s", (long long)*pid, alone ? "one" : "all");
    dx_run_options om = {.out_dir = res, .force = true, .from = from};
    int64_t ok = 1;
    if (!alone) ok = dx_run_scene_ranks(s, &om, NULL, &e) == DX_OK;
    else if (me == 0) ok = dx_run_scene(s, &om, NULL, &e) == DX_OK;
    DX_EXPECT_MSG(ok, "from %s on %s: %s", from, alone ? "one rank" : "every rank", e.message);
    if (me == 0 && ok) {
      char a[600], b[600], h1[32], h2[32];
      snprintf(a, sizeof a, "%s/run.json", one);
      snprintf(b, sizeof b, "%s/run.json", res);
      DX_EXPECT_MSG(hash_of(a, h1, sizeof h1)[0] && !strcmp(h1, hash_of(b, h2, sizeof h2)),
                    "state hash %s uninterrupted, %s from the %d ranks' checkpoint on %s", h1, h2,
                    dx_comm_size(comm), alone ? "one rank" : "every rank");
    }
    DX_EXPECT(dx_comm_barrier(comm, &e) == DX_OK);
  }
}

/* A copy of the ranks' last checkpoint with one part broken (cmd, run in
 * the copy's folder by rank 0) is refused on every rank with a message
 * that has want in it. */
static void broken_part_refused(const dx_scene *s, int64_t pid, const char *cmd, const char *want) {
  dx_error e = {0};
  char dir[256], sh[1400], from[600];
  snprintf(dir, sizeof dir, "/tmp/dx-test-dist-%lld-broken", (long long)pid);
  if (dx_comm_rank(comm) == 0) {
    snprintf(sh, sizeof sh,
             "rm -rf %s && mkdir -p %s && cp /tmp/dx-test-dist-%lld-all/checkpoint-last.dxc* %s && cd %s && %s",
             dir, dir, (long long)pid, dir, dir, cmd);
    DX_EXPECT_MSG(system(sh) == 0, "%s", sh);
  }
  DX_EXPECT(dx_comm_barrier(comm, &e) == DX_OK);
  snprintf(from, sizeof from, "%s/checkpoint-last.dxc", dir);
  char out[300];
  snprintf(out, sizeof out, "%s-run", dir);
  dx_run_options o = {.out_dir = out, .force = true, .from = from};
  DX_EXPECT_INT(dx_run_scene_ranks(s, &o, NULL, &e), DX_ERR_CHECKPOINT);
  DX_EXPECT_MSG(strstr(e.message, want) && strstr(e.message, "checkpoint-last.dxc.part-"), "%s", e.message);
}

static void clean(int64_t pid) {
  dx_error e = {0};
  if (!pid) return;
  DX_EXPECT(dx_comm_barrier(comm, &e) == DX_OK);
  if (dx_comm_rank(comm) == 0) {
    char cmd[900];
    snprintf(cmd, sizeof cmd, "rm -rf /tmp/dx-test-dist-%lld-*", (long long)pid);
    DX_EXPECT(system(cmd) == 0);
  }
}

/* ---- snapshots over ranks: one piece per rank and a .pvtp --------------- */

/* The cells of snapshot files as strings, one a cell: its key fields
 * first (id; id_i, id_j; particle), then every other field and its points'
 * coordinates, each value as read (%.17g: every bit, the sign of -0 too).
 * Sorted, two lists are equal when the files hold the same cells with the
 * same values, whatever their order: a cell written twice or missing
 * makes them differ. */
typedef struct cells {
  char **r;
  size_t n, cap;
} cells;

static void cells_free(cells *c) {
  for (size_t q = 0; q < c->n; q++) free(c->r[q]);
  free(c->r);
  memset(c, 0, sizeof *c);
}

static void put_values(char *buf, size_t cap, size_t *len, const dx_vtp_array *a, long c) {
  *len += (size_t)snprintf(buf + *len, cap - *len, "%s=", a->name);
  for (int q = 0; q < a->ncomp && *len < cap; q++)
    *len += (size_t)snprintf(buf + *len, cap - *len, "%.17g ", a->v[(size_t)c * (size_t)a->ncomp + (size_t)q]);
}

static int is_key(const char *name, const char *const *keys) {
  for (int q = 0; keys[q]; q++)
    if (!strcmp(name, keys[q])) return 1;
  return 0;
}

/* Adds the cells of one read file (a .vtp, or a .pvtp read as one) to out. */
static void cells_add(cells *out, const dx_vtp *v, const char *const *keys) {
  static char buf[1 << 16];
  const dx_vtp_array *pts = dx_vtp_get(v, "Points"), *conn = dx_vtp_get(v, "connectivity"),
                     *off = dx_vtp_get(v, "offsets");
  const long ncells = v->npolys ? v->npolys : v->nlines;
  DX_EXPECT(pts && conn && off && (long)off->n == ncells);
  if (!pts || !conn || !off || (long)off->n != ncells) return;
  for (long c = 0; c < ncells; c++) {
    size_t len = 0;
    for (int q = 0; keys[q]; q++) {
      const dx_vtp_array *a = dx_vtp_get(v, keys[q]);
      DX_EXPECT_MSG(a, "no array %s", keys[q]);
      if (a) put_values(buf, sizeof buf, &len, a, c);
    }
    for (int k = 0; k < v->narrays; k++) {
      const dx_vtp_array *a = &v->arrays[k];
      if (a == pts || a == conn || a == off || is_key(a->name, keys)) continue;
      put_values(buf, sizeof buf, &len, a, c);
    }
    const size_t b = c ? (size_t)off->v[c - 1] : 0, e = (size_t)off->v[c];
    for (size_t q = b; q < e && q < conn->n && len < sizeof buf; q++) {
      const size_t pt = (size_t)conn->v[q];
      len += (size_t)snprintf(buf + len, sizeof buf - len, "(%.17g %.17g)", pts->v[3 * pt], pts->v[3 * pt + 1]);
    }
    DX_EXPECT(len < sizeof buf - 1);
    if (out->n == out->cap) {
      out->cap = out->cap ? 2 * out->cap : 256;
      out->r = realloc(out->r, out->cap * sizeof *out->r);
    }
    out->r[out->n++] = strdup(buf);
  }
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* Whether a and b hold the same cells (sorted in place); what differs first
 * is reported under what. */
static int cells_same(cells *a, cells *b, const char *what) {
  if (a->n) qsort(a->r, a->n, sizeof *a->r, cmp_str);
  if (b->n) qsort(b->r, b->n, sizeof *b->r, cmp_str);
  DX_EXPECT_MSG(a->n == b->n, "%s: %zu cells on one rank, %zu on %d", what, a->n, b->n, dx_comm_size(comm));
  for (size_t q = 0; q < a->n && q < b->n; q++)
    if (strcmp(a->r[q], b->r[q])) {
      DX_EXPECT_MSG(0, "%s: one rank's cell\n    %.300s\n  is on %d ranks\n    %.300s", what, a->r[q],
                    dx_comm_size(comm), b->r[q]);
      return 0;
    }
  return a->n == b->n;
}

static int read_into(const char *path, cells *c, const char *const *keys) {
  dx_vtp v;
  char why[600];
  if (dx_vtp_read(path, &v, why, sizeof why)) {
    DX_EXPECT_MSG(0, "%s", why);
    return 0;
  }
  cells_add(c, &v, keys);
  dx_vtp_free(&v);
  return 1;
}


/* Snapshot k of kind: the one-rank folder has kind_k.vtp, the folder of P
 * ranks kind_k.pvtp naming kind_k_0.vtp .. kind_k_{P-1}.vtp in rank order
 * (and no kind_k.vtp); the pieces' cells together are the one-rank file's
 * (each read alone), and so are those of the .pvtp read as one (the
 * reader). */
static void same_snapshot(const char *one, const char *all, const char *kind, int k,
                          const char *const *keys) {
  const int P = dx_comm_size(comm);
  char a[700], b[700], what[160];
  snprintf(what, sizeof what, "%s_%d", kind, k);
  snprintf(a, sizeof a, "%s/snapshots/%s_%d.pvtp", one, kind, k);
  DX_EXPECT_MSG(access(a, F_OK) != 0, "%s: a one-rank run wrote a .pvtp", a);
  snprintf(b, sizeof b, "%s/snapshots/%s_%d.vtp", all, kind, k);
  DX_EXPECT_MSG(access(b, F_OK) != 0, "%s: a run on %d ranks wrote a whole .vtp", b, P);
  snprintf(b, sizeof b, "%s/snapshots/%s_%d.pvtp", all, kind, k);
  const char *t = slurp_text(b);
  DX_EXPECT_MSG(t && strstr(t, "<VTKFile type=\"PPolyData\"") && strstr(t, "<PPoints>"), "%s", b);
  if (!t) return;
  int npieces = 0;
  for (const char *p = t; (p = strstr(p, "<Piece Source=\"")); p++, npieces++) {
    char want[200];
    snprintf(want, sizeof want, "<Piece Source=\"%s_%d_%d.vtp\"/>", kind, k, npieces);
    DX_EXPECT_MSG(!strncmp(p, want, strlen(want)), "%s: piece %d is not %s", b, npieces, want);
  }
  DX_EXPECT_MSG(npieces == P, "%s names %d pieces, %d ranks ran", b, npieces, P);
  cells c1 = {0}, cp = {0}, cw = {0};
  snprintf(a, sizeof a, "%s/snapshots/%s_%d.vtp", one, kind, k);
  read_into(a, &c1, keys);
  for (int r = 0; r < P; r++) {
    char piece[700];
    snprintf(piece, sizeof piece, "%s/snapshots/%s_%d_%d.vtp", all, kind, k, r);
    read_into(piece, &cp, keys);
  }
  read_into(b, &cw, keys);
  cells_same(&c1, &cp, what);
  DX_EXPECT_MSG(cw.n == cp.n, "%s: the .pvtp read as one has %zu cells, its pieces %zu", b, cw.n, cp.n);
  cells_same(&c1, &cw, b);
  cells_free(&c1), cells_free(&cp), cells_free(&cw);
}

/* `dexfem export` of the snapshot: the same rows from the .pvtp as from
 * the one-rank .vtp, after sorting (the index column, a row's place in its
 * file, left out) */
static void same_export(const char *one, const char *all, int k) {
  static char out[1 << 14];
  char cmd[2000];
  int st = dx_test_dexfem(out, sizeof out, "export %s --snapshot %d --csv --out %s/export-one", one, k, all);
  if (st < 0) {
    printf("  (export not compared: no DX_BUILD_DIR/dexfem)\n");
    return;
  }
  DX_EXPECT_MSG(st == 0, "export of the one-rank run: %s", out);
  st = dx_test_dexfem(out, sizeof out, "export %s --snapshot %d --csv --out %s/export-all", all, k, all);
  DX_EXPECT_MSG(st == 0, "export of the run on %d ranks: %s", dx_comm_size(comm), out);
  const char *files[] = {"particles", "vertices", "contacts"};
  for (int q = 0; q < 3; q++) {
    snprintf(cmd, sizeof cmd,
             "n=$(wc -l < %s/export-one/%s_%d.csv) && [ \"$n\" -gt 1 ] && "
             "cmp -s <(cut -d, -f2- %s/export-one/%s_%d.csv | sort) <(cut -d, -f2- %s/export-all/%s_%d.csv | sort)",
             all, files[q], k, all, files[q], k, all, files[q], k);
    char sh[2200];
    snprintf(sh, sizeof sh, "bash -c '%s'", cmd);
    DX_EXPECT_MSG(system(sh) == 0, "%s_%d.csv: the export of the .pvtp is not the one-rank export's", files[q], k);
  }
}

static const char *const particle_keys[] = {"id", NULL};
static const char *const contact_keys[] = {"id_i", "id_j", NULL};
static const char *const crack_keys[] = {"particle", NULL};

/* Every snapshot of index.csv: pieces against the one-rank files, and the
 * collections naming the .pvtp; n > 0 of them. */
static void same_snapshots(int64_t pid, int cracks) {
  if (!pid || dx_comm_rank(comm) != 0) return;
  char one[256], all[256], path[600];
  snprintf(one, sizeof one, "/tmp/dx-test-dist-%lld-one", (long long)pid);
  snprintf(all, sizeof all, "/tmp/dx-test-dist-%lld-all", (long long)pid);
  snprintf(path, sizeof path, "%s/snapshots/index.csv", one);
  int n = -1;
  FILE *f = fopen(path, "r");
  for (char line[512]; f && fgets(line, sizeof line, f);) n++;
  if (f) fclose(f);
  DX_EXPECT_MSG(n > 0, "%s: %d snapshots", path, n);
  for (int k = 0; k < n; k++) {
    same_snapshot(one, all, "particles", k, particle_keys);
    same_snapshot(one, all, "contacts", k, contact_keys);
    if (cracks) same_snapshot(one, all, "cracks", k, crack_keys);
  }
  /* the cracks of the last snapshot were compared only if there are some */
  if (cracks) {
    snprintf(path, sizeof path, "%s/snapshots/cracks_%d.vtp", one, n - 1);
    const char *t = slurp_text(path);
    DX_EXPECT_MSG(t && !strstr(t, "NumberOfLines=\"0\""), "%s: no crack to compare", path);
  }
  snprintf(path, sizeof path, "%s/particles.pvd", all);
  const char *t = slurp_text(path);
  char want[64];
  snprintf(want, sizeof want, "file=\"snapshots/particles_%d.pvtp\"", n - 1);
  DX_EXPECT_MSG(t && strstr(t, "file=\"snapshots/particles_0.pvtp\"") && strstr(t, want) &&
                    !strstr(t, ".vtp\""),
                "%s names the .vtp files", path);
  same_export(one, all, n - 1);
}

DX_TEST(shear_box_run_writes_the_files_of_one_rank_and_resumes) {
  /* rows every 0.01 % RLD: checkpoint-last.dxc is written every 20 rows */
  const char *ov[] = {"shear_box.rld_end=0.002", "output.vtk=true", "shear_box.output_rld=0.0001"};
  dx_error e = {0};
  dx_scene *s = load("scenes/direct-shear-small.json", ov, 3);
  if (!s) return;
  /* the snapshots are pieces over ranks: compared cell by cell below; the
   * checkpoints are parts and a manifest: resumed below */
  const char *files[] = {"series.csv", "gradation.csv", "snapshots/index.csv"};
  int64_t pid = 0;
  one_and_all(s, files, sizeof files / sizeof *files, &pid);
  same_snapshots(pid, 0);
  if (!pid) {
    dx_scene_destroy(s);
    return;
  }
  char from[600];
  snprintf(from, sizeof from, "/tmp/dx-test-dist-%lld-one/checkpoint-last.dxc", (long long)pid);
  /* a checkpoint of another scene (another seed) is refused on every rank,
   * naming what differs, and nothing runs */
  {
    dx_scene *s2 = NULL;
    const char *ov2[] = {"shear_box.rld_end=0.002", "seed=2"};
    DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", ov2, 2, &s2, &e) == DX_OK);
    char other[256];
    snprintf(other, sizeof other, "/tmp/dx-test-dist-%lld-other", (long long)pid);
    dx_run_options oo = {.out_dir = other, .force = true, .from = from};
    dx_error e2 = {0};
    if (s2) DX_EXPECT_INT(dx_run_scene_ranks(s2, &oo, NULL, &e2), DX_ERR_CHECKPOINT);
    DX_EXPECT_MSG(strstr(e2.message, "another scene") && strstr(e2.message, "seed"), "%s", e2.message);
    dx_scene_destroy(s2);
  }
  /* the ranks' checkpoint with a part missing, or damaged, is refused on
   * every rank, naming the part */
  broken_part_refused(s, pid, "rm checkpoint-last.dxc.part-*-1-*", "missing");
  broken_part_refused(s, pid,
                      "f=$(ls checkpoint-last.dxc.part-*-0-*) && printf 'X' | dd of=$f bs=1 seek=200 conv=notrunc status=none",
                      "damaged");
  clean(pid);
  dx_scene_destroy(s);
}

/* Breakage across ranks: the fracture stage runs on every rank's whole
 * world (gathered, the same on each), each check on its particle's checker
 * with the results shared, and the shares are laid out from it;
 * the small BE scene (its own preparation, particles breaking from the
 * start of shearing) writes one rank's series, breaks.csv and
 * checkpoint-last.dxc, and its last checkpoint (cracks, bonds, holds)
 * resumes on every rank count to the uninterrupted hash. */
/* The small BE scene with overrides ov through one_and_all (series.csv,
 * breaks.csv and the snapshots' index byte for byte, the checkpoints
 * resumed) and its snapshots' pieces, the cracks' included; the pid of its
 * folders, 0 when it ran nothing.  Under the sanitizers (meson sets
 * ASAN_OPTIONS) only a case that checks seldom (sanitize) runs: the others,
 * minutes more there, are left to the release suite. */
static int64_t be_case(const char *const *ov, int nov, bool sanitize) {
  if (getenv("ASAN_OPTIONS") && !sanitize) {
    printf("  sanitize build: left to the release suite\n");
    return 0;
  }
  dx_scene *s = load("scenes/direct-shear-small-be.json", ov, nov);
  if (!s) return 0;
  const char *files[] = {"series.csv", "breaks.csv", "snapshots/index.csv"};
  int64_t pid = 0;
  one_and_all(s, files, sizeof files / sizeof *files, &pid);
  same_snapshots(pid, 1);
  dx_scene_destroy(s);
  return pid;
}

DX_TEST(breakage_run_writes_the_files_of_one_rank_and_resumes) {
  /* 22 rows: the last checkpoint at the 20th */
  const char *ov[] = {"shear_box.rld_end=0.0045", "shear_box.output_rld=0.0002"};
  clean(be_case(ov, 2, false));
}

/* A snapshot long after the last fracture stage (checks every 1000 steps):
 * particles have migrated since, so some owners hold copies of bodies that
 * another rank checks, fetched for the snapshot (dx_sim_sync_bodies); the
 * crack pieces are still the one-rank cracks.  contact.ghost_margin 0:
 * every rebuild a full one, with its migrations (with the default margin
 * the particles stay with their owners between these stages); so this
 * case also runs breakage through full rebuilds only, the other one
 * through light ones too. */
DX_TEST(snapshot_between_fracture_stages_has_the_cracks_of_one_rank) {
  const char *ov[] = {"shear_box.rld_end=0.0045", "shear_box.output_rld=0.0002", "xfem.interval=1000",
                      "contact.ghost_margin=0"};
  /* checks every 1000 steps: cheap enough for the sanitize build, where it
   * covers the breakage code over ranks (the checks on their checkers, the
   * bodies' moves and copies, the checkpoint parts with bodies) */
  int64_t pid = be_case(ov, 4, true);
  if (pid && dx_comm_rank(comm) == 0 && dx_comm_size(comm) == 3) {
    /* on 3 ranks this trajectory leaves bodies away from their owners at a
     * snapshot; on 2 and 4 the cuts of the (XFEM-weighted) decomposition
     * lie where no checked particle crosses one between the stages */
    char path[300];
    snprintf(path, sizeof path, "/tmp/dx-test-dist-%lld-all/run.json", (long long)pid);
    cJSON *j = read_json(path);
    double synced = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(cJSON_GetObjectItem(j, "ranks"), "each"))
      synced += cJSON_GetObjectItem(e, "bodies_to_owners")->valuedouble;
    DX_EXPECT_MSG(synced > 0, "no body copied to its owner for the snapshots on %d ranks", dx_comm_size(comm));
    cJSON_Delete(j);
  }
  clean(pid);
}
