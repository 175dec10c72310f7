/* The public embedding API (include/dexfem/dexfem.h): views that are the
 * engine's own arrays, the generation and stale views, two simulations in
 * one process (interleaved and on two threads) giving the hash of one
 * alone, a stop requested from another thread or from a row callback of a
 * results run (which then resumes), checkpoint round trips,
 * errors with messages, the row callback against the series rows, and a
 * run to the end equal to `dexfem run`'s (state hash and rows). */
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "dexfem/dexfem.h"
#include "engine/breakage/breakage.h"
#include "engine/sim/sim.h"
#include "fixtures.h"
#include "harness.h"

/* A quick shear scene: 60 particles in a 3 m x 1.5 m box, no void ratio
 * bisection, sheared to 1 % RLD (~65000 steps, about a second). */
static const char *const QUICK[] = {"generator.count=60", "shear_box.length=3",
                                    "shear_box.height=1.5", "shear_box.target_void_ratio=0",
                                    "shear_box.rld_end=0.01"};
#define NQUICK 5
#define SMALL "scenes/direct-shear-small.json"

static dx_scene *quick_scene(void) {
  dx_scene *s = NULL;
  dx_error e = {0};
  if (dx_scene_load(SMALL, QUICK, NQUICK, &s, &e) != DX_OK)
    dx_test_fail(__FILE__, __LINE__, "scene: %s", e.message);
  return s;
}

static dx_sim *new_sim(const dx_scene *s) {
  dx_sim *sim = NULL;
  dx_error e = {0};
  if (!s || dx_sim_create(s, &sim, &e) != DX_OK)
    dx_test_fail(__FILE__, __LINE__, "sim: %s", s ? e.message : "no scene");
  return sim;
}

static uint64_t hash_of(const dx_sim *sim) { return dx_world_hash(dx_sim_world(sim)); }

/* The quick scene run to its end alone: the reference of several cases. */
static uint64_t quick_hash_alone(const dx_scene *s) {
  static uint64_t h;
  if (h) return h;
  dx_sim *sim = new_sim(s);
  dx_error e = {0};
  if (sim && dx_sim_run(sim, DX_RLD_END, &e) != DX_OK) dx_test_fail(__FILE__, __LINE__, "run: %s", e.message);
  if (sim) h = hash_of(sim);
  dx_sim_destroy(sim);
  return h;
}

DX_TEST(api_version_and_columns) {
  DX_EXPECT_INT(dx_api_version(), DX_API_VERSION);
  int n = dx_series_ncolumns();
  DX_EXPECT(n > 10);
  DX_EXPECT(!strcmp(dx_series_column(0), "step"));
  DX_EXPECT(dx_series_column(n - 1) != NULL);
  DX_EXPECT(dx_series_column(n) == NULL && dx_series_column(-1) == NULL);
}

DX_TEST(api_views_are_the_engine_arrays) {
  dx_scene *s = quick_scene();
  dx_sim *sim = new_sim(s);
  if (!sim) return;
  dx_error e = {0};
  DX_EXPECT_MSG(dx_sim_step(sim, 300, &e) == DX_OK, "%s", e.message);
  const dx_world *w = sim->w;
  DX_EXPECT(dx_sim_world(sim) == w);
  dx_particles_view pv;
  dx_sim_particles(sim, &pv);
  DX_EXPECT_INT(pv.generation, dx_sim_generation(sim));
  DX_EXPECT_INT(pv.count, w->p.count);
  DX_EXPECT_INT(pv.count, dx_world_particle_count(w));
  /* the very arrays, not copies */
  DX_EXPECT(pv.x == w->p.x && pv.y == w->p.y && pv.theta == w->p.theta);
  DX_EXPECT(pv.vx == w->p.vx && pv.vy == w->p.vy && pv.omega == w->p.omega);
  DX_EXPECT(pv.fx == w->p.fx && pv.fy == w->p.fy && pv.torque == w->p.torque);
  DX_EXPECT(pv.mass == w->p.mass && pv.inertia == w->p.inertia && pv.area == w->p.area);
  DX_EXPECT(pv.radius == w->p.radius && pv.id == w->p.id && pv.parent == w->p.parent);
  DX_EXPECT(pv.material == w->p.material && pv.group == w->p.group && pv.flags == w->p.flags);
  DX_EXPECT(pv.vert_begin == w->p.vert_begin && pv.vert_count == w->p.vert_count);
  DX_EXPECT_INT(pv.vertex_count, w->v.count);
  DX_EXPECT(pv.lx == w->v.lx && pv.ly == w->v.ly && pv.wx == w->v.wx && pv.wy == w->v.wy);
  size_t walls = 0;
  for (size_t k = 0; k < pv.count; k++) walls += (pv.flags[k] & DX_PARTICLE_WALL) != 0;
  DX_EXPECT(walls >= 4 && walls < pv.count);
  dx_contacts_view cv;
  dx_sim_contacts(sim, &cv);
  DX_EXPECT_INT(cv.count, w->c.count);
  DX_EXPECT(cv.count > 0);
  /* the world counts the contacts that overlap now */
  size_t touching = 0;
  for (size_t k = 0; k < cv.count; k++) touching += cv.area[k] > 0;
  DX_EXPECT_INT(touching, dx_world_contact_count(w));
  DX_EXPECT(cv.i == w->c.i && cv.j == w->c.j && cv.nx == w->c.nx && cv.ny == w->c.ny);
  DX_EXPECT(cv.px == w->c.px && cv.py == w->c.py && cv.area == w->c.area && cv.chord == w->c.chord);
  DX_EXPECT(cv.fn == w->c.fn && cv.ft == w->c.ft && cv.age == w->c.age && cv.slip == w->c.slip);
  for (size_t k = 0; k < cv.count; k++) DX_EXPECT(cv.i[k] < cv.j[k] && (size_t)cv.j[k] < pv.count);
  /* without breakage: no cracks, no fragments */
  dx_cracks_view kv;
  DX_EXPECT(dx_sim_cracks(sim, &kv, &e) == DX_OK);
  DX_EXPECT_INT(kv.count, 0);
  DX_EXPECT_INT(kv.generation, dx_sim_generation(sim));
  dx_fragments_view fv;
  dx_sim_fragments(sim, &fv);
  DX_EXPECT_INT(fv.count, pv.count);
  DX_EXPECT(fv.id == w->p.id && fv.parent == w->p.parent && fv.flags == w->p.flags);
  DX_EXPECT_INT(fv.fragments, 0);
  dx_sim_state st;
  dx_sim_get_state(sim, &st);
  DX_EXPECT_INT(st.step, 300);
  DX_EXPECT_INT(st.particles, pv.count);
  DX_EXPECT_INT(st.contacts, cv.count);
  DX_EXPECT_INT(st.phase, DX_PHASE_COMPACTION);
  DX_EXPECT(st.time == w->t && st.dt == w->dt && !st.finished);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
}


DX_TEST(api_cracks_and_fragments_views) {
  dx_scene *s = fx_squeeze(true); /* cracks, then splits */
  dx_sim *sim = new_sim(s);
  if (!sim) return;
  dx_error e = {0};
  /* until a particle has cracked (a split uses its crack up) */
  dx_fragments_view fv;
  size_t cracked = 0;
  while (sim->w->step < 6000 && cracked == 0) {
    if (dx_sim_step(sim, 10, &e) != DX_OK) break;
    dx_sim_fragments(sim, &fv);
    for (size_t k = 0; k < fv.count; k++) cracked += (fv.flags[k] & DX_PARTICLE_CRACKED) != 0;
  }
  DX_EXPECT_MSG(cracked >= 1, "no crack after %lld steps", (long long)sim->w->step);
  dx_cracks_view kv, kv2;
  DX_EXPECT(dx_sim_cracks(sim, &kv, &e) == DX_OK);
  DX_EXPECT(dx_sim_cracks(sim, &kv2, &e) == DX_OK);
  /* one buffer per generation */
  DX_EXPECT(kv.x == kv2.x && kv.offset == kv2.offset && kv.count == kv2.count);
  dx_crack_lines l;
  DX_EXPECT(dx_breakage_crack_lines(sim->bk, sim->w, &l, &e) == DX_OK);
  DX_EXPECT(kv.count >= 1);
  DX_EXPECT_INT(kv.count, l.nlines);
  DX_EXPECT_INT(kv.point_count, l.npoints);
  for (size_t q = 0; q < l.nlines && q < kv.count; q++) {
    DX_EXPECT_INT(kv.offset[q + 1], l.offset[q + 1]);
    DX_EXPECT_INT(kv.particle[q], l.particle[q]);
  }
  for (size_t q = 0; q < l.npoints && q < kv.point_count; q++)
    DX_EXPECT(kv.x[q] == l.x[q] && kv.y[q] == l.y[q]);
  dx_crack_lines_free(&l);
  const dx_breakage_counters *bc = dx_breakage_counters_get(sim->bk);
  while (sim->w->step < 8000 && bc->breaks == 0)
    if (dx_sim_step(sim, 10, &e) != DX_OK) break;
  DX_EXPECT_MSG(bc->breaks >= 1, "no break after %lld steps", (long long)sim->w->step);
  dx_sim_fragments(sim, &fv);
  int64_t flagged = 0;
  for (size_t k = 0; k < fv.count; k++)
    if (fv.flags[k] & DX_PARTICLE_FRAGMENT) {
      flagged++;
      DX_EXPECT(fv.parent[k] >= 0);
    }
  DX_EXPECT_INT(fv.fragments, flagged);
  DX_EXPECT(fv.fragments >= 2 && fv.broken_pct > 0 && fv.cracked_pct >= fv.broken_pct);
  /* the next step: new lines (the old view is stale) */
  DX_EXPECT(dx_sim_cracks(sim, &kv, &e) == DX_OK);
  uint64_t g = dx_sim_generation(sim);
  DX_EXPECT(dx_sim_step(sim, 1, &e) == DX_OK);
  DX_EXPECT(dx_sim_generation(sim) == g + 1 && kv.generation == g);
  DX_EXPECT(dx_sim_cracks(sim, &kv2, &e) == DX_OK);
  DX_EXPECT(kv2.generation == g + 1);
  dx_sim_destroy(sim);
  fx_scene_free(s);
}

DX_TEST(api_generation_bumps_and_stale_views) {
  dx_scene *s = quick_scene();
  dx_sim *sim = new_sim(s);
  if (!sim) return;
  dx_error e = {0};
  uint64_t g0 = dx_sim_generation(sim);
  DX_EXPECT_INT(g0, 1);
  dx_particles_view pv;
  dx_sim_particles(sim, &pv);
  DX_EXPECT(pv.generation == g0);
  /* no steps, nothing reallocated: the view stays current */
  DX_EXPECT(dx_sim_step(sim, 0, &e) == DX_OK);
  DX_EXPECT(dx_sim_generation(sim) == g0);
  /* every step counts */
  DX_EXPECT(dx_sim_step(sim, 5, &e) == DX_OK);
  DX_EXPECT_INT(dx_sim_generation(sim), g0 + 5);
  DX_EXPECT(pv.generation != dx_sim_generation(sim));
  /* the contacts are rebuilt as the particles move: the arrays a stale view
   * points to are not necessarily the current ones any more */
  dx_contacts_view cv;
  dx_sim_contacts(sim, &cv);
  uint64_t gc = cv.generation;
  DX_EXPECT(dx_sim_step(sim, 2000, &e) == DX_OK);
  DX_EXPECT(cv.generation == gc && dx_sim_generation(sim) == gc + 2000);
  /* a restore advances it too */
  char path[128];
  snprintf(path, sizeof path, "/tmp/dx-api-gen-%d.dxc", (int)getpid());
  DX_EXPECT_MSG(dx_sim_checkpoint(sim, path, &e) == DX_OK, "%s", e.message);
  uint64_t g1 = dx_sim_generation(sim);
  DX_EXPECT(dx_sim_restore(sim, path, &e) == DX_OK);
  DX_EXPECT(dx_sim_generation(sim) == g1 + 1);
  dx_sim_state st;
  dx_sim_get_state(sim, &st);
  DX_EXPECT(st.generation == g1 + 1);
  unlink(path);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
}

DX_TEST(api_two_sims_interleaved_match_one_alone) {
  dx_scene *s = quick_scene();
  uint64_t alone = quick_hash_alone(s);
  dx_sim *a = new_sim(s), *b = new_sim(s);
  if (!a || !b) return;
  dx_error e = {0};
  /* a and b in turns, a split at an RLD on the way: the same trajectory */
  dx_sim_state sa, sb;
  for (int k = 0; k < 40; k++) {
    DX_EXPECT(dx_sim_step(a, 997, &e) == DX_OK);
    DX_EXPECT(dx_sim_step(b, 1009, &e) == DX_OK);
  }
  DX_EXPECT_MSG(dx_sim_run(a, 0.005, &e) == DX_OK, "%s", e.message);
  dx_sim_get_state(a, &sa);
  DX_EXPECT(sa.phase == DX_PHASE_SHEARING && sa.rld >= 0.005 && sa.rld < 0.0051 && !sa.finished);
  DX_EXPECT(dx_sim_run(b, DX_RLD_END, &e) == DX_OK);
  DX_EXPECT(dx_sim_run(a, DX_RLD_END, &e) == DX_OK);
  dx_sim_get_state(a, &sa);
  dx_sim_get_state(b, &sb);
  DX_EXPECT(sa.finished && sb.finished && sa.step == sb.step);
  DX_EXPECT_MSG(hash_of(a) == alone && hash_of(b) == alone, "%016llx %016llx vs %016llx",
                (unsigned long long)hash_of(a), (unsigned long long)hash_of(b),
                (unsigned long long)alone);
  /* after the end: nothing more to do */
  DX_EXPECT(dx_sim_run(a, DX_RLD_END, &e) == DX_OK);
  DX_EXPECT(dx_sim_generation(a) == sa.generation);
  dx_sim_destroy(a);
  dx_sim_destroy(b);
  dx_scene_destroy(s);
}

typedef struct runner {
  dx_sim *sim;
  double until;
  dx_status st;
  dx_error err;
} runner;

static void *run_thread(void *arg) {
  runner *r = arg;
  r->st = dx_sim_run(r->sim, r->until, &r->err);
  return NULL;
}

DX_TEST(api_two_sims_on_two_threads_match_one_alone) {
  dx_scene *s = quick_scene();
  uint64_t alone = quick_hash_alone(s);
  runner r[2] = {{.sim = new_sim(s), .until = DX_RLD_END}, {.sim = new_sim(s), .until = DX_RLD_END}};
  if (!r[0].sim || !r[1].sim) return;
  pthread_t t[2];
  for (int k = 0; k < 2; k++) DX_EXPECT(pthread_create(&t[k], NULL, run_thread, &r[k]) == 0);
  for (int k = 0; k < 2; k++) pthread_join(t[k], NULL);
  for (int k = 0; k < 2; k++) {
    DX_EXPECT_MSG(r[k].st == DX_OK, "%s", r[k].err.message);
    DX_EXPECT(hash_of(r[k].sim) == alone);
    dx_sim_destroy(r[k].sim);
  }
  dx_scene_destroy(s);
}

static atomic_int rows_seen;
static void count_row(void *user, dx_sim *sim, const double *v, int n) {
  (void)sim;
  (void)v;
  (void)n;
  if (user) (*(int *)user)++;
  atomic_fetch_add(&rows_seen, 1);
}

DX_TEST(api_stop_from_another_thread) {
  dx_scene *s = quick_scene();
  uint64_t alone = quick_hash_alone(s);
  runner r = {.sim = new_sim(s), .until = DX_RLD_END};
  if (!r.sim) return;
  atomic_store(&rows_seen, 0);
  dx_sim_set_row_callback(r.sim, count_row, NULL);
  pthread_t t;
  DX_EXPECT(pthread_create(&t, NULL, run_thread, &r) == 0);
  /* once the run is under way (its first row), stop it from here */
  struct timespec ms = {0, 1000000};
  for (int k = 0; k < 20000 && atomic_load(&rows_seen) < 1; k++) nanosleep(&ms, NULL);
  dx_sim_request_stop(r.sim);
  pthread_join(t, NULL);
  DX_EXPECT_INT(r.st, DX_ERR_INTERRUPTED);
  DX_EXPECT_MSG(strstr(r.err.message, "stopped") != NULL, "message: %s", r.err.message);
  dx_sim_state st;
  dx_sim_get_state(r.sim, &st);
  DX_EXPECT(!st.finished && st.step > 0);
  /* the request is used up: the run goes on to the trajectory's end */
  dx_error e = {0};
  DX_EXPECT_MSG(dx_sim_run(r.sim, DX_RLD_END, &e) == DX_OK, "%s", e.message);
  DX_EXPECT(hash_of(r.sim) == alone);
  /* a request made between calls stops the next one before its first step */
  dx_sim_get_state(r.sim, &st);
  int64_t step = st.step;
  dx_sim_request_stop(r.sim);
  DX_EXPECT_INT(dx_sim_step(r.sim, 10, &e), DX_ERR_INTERRUPTED);
  dx_sim_get_state(r.sim, &st);
  DX_EXPECT_INT(st.step, step);
  DX_EXPECT(dx_sim_step(r.sim, 10, &e) == DX_OK);
  dx_sim_destroy(r.sim);
  dx_scene_destroy(s);
}

DX_TEST(api_checkpoint_round_trip) {
  dx_scene *s = quick_scene();
  dx_sim *a = new_sim(s), *b = new_sim(s);
  if (!a || !b) return;
  dx_error e = {0};
  char path[128];
  snprintf(path, sizeof path, "/tmp/dx-api-ckpt-%d.dxc", (int)getpid());
  DX_EXPECT(dx_sim_step(a, 3000, &e) == DX_OK);
  DX_EXPECT_MSG(dx_sim_checkpoint(a, path, &e) == DX_OK, "%s", e.message);
  uint64_t h1 = hash_of(a);
  DX_EXPECT(dx_sim_run(a, DX_RLD_END, &e) == DX_OK);
  uint64_t h2 = hash_of(a);
  DX_EXPECT(h2 != h1);
  /* into a fresh simulation: the state, then the same continuation */
  DX_EXPECT_MSG(dx_sim_restore(b, path, &e) == DX_OK, "%s", e.message);
  DX_EXPECT(hash_of(b) == h1);
  DX_EXPECT(dx_sim_run(b, DX_RLD_END, &e) == DX_OK);
  DX_EXPECT(hash_of(b) == h2);
  /* into the finished one itself (rewound): it runs again, to the same end */
  DX_EXPECT(dx_sim_restore(a, path, &e) == DX_OK);
  DX_EXPECT(hash_of(a) == h1);
  dx_sim_state st;
  dx_sim_get_state(a, &st);
  DX_EXPECT(!st.finished && st.step == 3000);
  DX_EXPECT(dx_sim_run(a, DX_RLD_END, &e) == DX_OK);
  DX_EXPECT(hash_of(a) == h2);
  /* a damaged file is refused by name, the state untouched */
  FILE *f = fopen(path, "r+b");
  if (f) {
    fseek(f, 200, SEEK_SET);
    fputc(0x5a, f);
    fclose(f);
  }
  dx_error e2 = {0};
  DX_EXPECT_INT(dx_sim_restore(a, path, &e2), DX_ERR_CHECKPOINT);
  DX_EXPECT_MSG(strstr(e2.message, path) != NULL, "message: %s", e2.message);
  DX_EXPECT(hash_of(a) == h2);
  unlink(path);
  dx_sim_destroy(a);
  dx_sim_destroy(b);
  dx_scene_destroy(s);
}

DX_TEST(api_errors_carry_messages) {
  dx_scene *s = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(dx_scene_load("scenes/no-such-scene.json", NULL, 0, &s, &e), DX_ERR_IO);
  DX_EXPECT_MSG(strstr(e.message, "no-such-scene.json") != NULL, "message: %s", e.message);
  DX_EXPECT_INT(e.status, DX_ERR_IO);
  const char *bad[] = {"materials[0].kn=-5"};
  memset(&e, 0, sizeof e);
  DX_EXPECT_INT(dx_scene_load(SMALL, bad, 1, &s, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(strstr(e.message, "kn") != NULL, "message: %s", e.message);
  /* NULL objects and bad counts: DX_ERR_ARGUMENT, not a crash */
  DX_EXPECT_INT(dx_sim_step(NULL, 1, &e), DX_ERR_ARGUMENT);
  DX_EXPECT_MSG(strstr(e.message, "NULL") != NULL, "message: %s", e.message);
  DX_EXPECT_INT(dx_sim_run(NULL, 0.1, &e), DX_ERR_ARGUMENT);
  DX_EXPECT_INT(dx_sim_checkpoint(NULL, "/tmp/x", &e), DX_ERR_ARGUMENT);
  DX_EXPECT_INT(dx_sim_restore(NULL, "/tmp/x", &e), DX_ERR_ARGUMENT);
  DX_EXPECT(dx_sim_generation(NULL) == 0 && dx_sim_world(NULL) == NULL);
  dx_sim_request_stop(NULL);
  DX_EXPECT(strcmp(dx_status_name(DX_ERR_ARGUMENT), dx_status_name(DX_ERR_INTERNAL)) != 0);
  s = quick_scene();
  dx_sim *sim = new_sim(s);
  if (!sim) return;
  DX_EXPECT_INT(dx_sim_step(sim, -1, &e), DX_ERR_ARGUMENT);
  DX_EXPECT_MSG(strstr(e.message, "-1") != NULL, "message: %s", e.message);
  double row[4];
  DX_EXPECT_INT(dx_sim_series_row(sim, row, 4, &e), DX_ERR_ARGUMENT);
  DX_EXPECT_INT(dx_sim_restore(sim, "/tmp/dx-api-no-such.dxc", &e), DX_ERR_IO);
  DX_EXPECT_MSG(strstr(e.message, "dx-api-no-such.dxc") != NULL, "message: %s", e.message);
  DX_EXPECT_INT(dx_sim_checkpoint(sim, "/nonexistent-dir/x.dxc", &e), DX_ERR_IO);
  DX_EXPECT_MSG(strstr(e.message, "/nonexistent-dir/x.dxc") != NULL, "message: %s", e.message);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
  /* a free scene has no RLD */
  DX_EXPECT(dx_scene_load("scenes/examples/falling-box.json", NULL, 0, &s, &e) == DX_OK);
  sim = new_sim(s);
  DX_EXPECT_INT(dx_sim_run(sim, 0.1, &e), DX_ERR_UNSUPPORTED);
  DX_EXPECT_MSG(strstr(e.message, "shear box") != NULL, "message: %s", e.message);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
}

static char tmpdir[256];
static const char *tmp_path(const char *name) {
  static char p[512];
  if (!tmpdir[0]) {
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dx-api-XXXXXX");
    if (!mkdtemp(tmpdir)) dx_test_fail(__FILE__, __LINE__, "mkdtemp failed");
  }
  snprintf(p, sizeof p, "%s/%s", tmpdir, name);
  return p;
}

/* The last row handed to the callback. */
typedef struct last_row {
  int count;
  double v[128];
} last_row;
static void keep_row(void *user, dx_sim *sim, const double *v, int n) {
  (void)sim;
  last_row *r = user;
  r->count++;
  memcpy(r->v, v, (size_t)(n < 128 ? n : 128) * sizeof *v);
}

DX_TEST(api_row_callback_counts_the_series_rows) {
  /* the results folder run: one callback per series.csv row */
  dx_scene *s = quick_scene();
  dx_sim *sim = new_sim(s);
  if (!sim) return;
  last_row lr = {0};
  dx_sim_set_row_callback(sim, keep_row, &lr);
  dx_run_options opt = {.out_dir = tmp_path("quick"), .progress_interval = -1, .command_line = "test"};
  dx_run_summary sum;
  dx_error e = {0};
  DX_EXPECT_MSG(dx_sim_run_results(sim, &opt, &sum, &e) == DX_OK, "%s", e.message);
  char p[600];
  snprintf(p, sizeof p, "%s/series.csv", opt.out_dir);
  DX_EXPECT(lr.count > 5);
  DX_EXPECT_INT(lr.count, sum.rows);
  FILE *f = fopen(p, "r");
  int lines = 0;
  for (char line[8192]; f && fgets(line, sizeof line, f);) lines++;
  if (f) fclose(f);
  DX_EXPECT_INT(lr.count, lines - 1); /* less the header */
  /* the last row is the state's own: dx_sim_series_row now gives it again */
  double *now = calloc((size_t)dx_series_ncolumns(), sizeof *now);
  DX_EXPECT(dx_sim_series_row(sim, now, (size_t)dx_series_ncolumns(), &e) == DX_OK);
  for (int k = 0; k < dx_series_ncolumns(); k++)
    DX_EXPECT_MSG(memcmp(&now[k], &lr.v[k], sizeof(double)) == 0, "column %s: %g vs %g",
                  dx_series_column(k), now[k], lr.v[k]);
  DX_EXPECT_INT(now[0], sim->w->step);
  free(now);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
  /* a free run in memory gives the rows of the same run to a folder, its
   * start row included */
  const char *sets[] = {"time.duration=0.3", "output.interval=500", "output.vtk=false"};
  DX_EXPECT(dx_scene_load("scenes/examples/falling-box.json", sets, 3, &s, &e) == DX_OK);
  opt.out_dir = tmp_path("free");
  DX_EXPECT_MSG(dx_run_scene(s, &opt, &sum, &e) == DX_OK, "%s", e.message);
  sim = new_sim(s);
  memset(&lr, 0, sizeof lr);
  dx_sim_set_row_callback(sim, keep_row, &lr);
  DX_EXPECT_MSG(dx_sim_run(sim, DX_RLD_END, &e) == DX_OK, "%s", e.message);
  DX_EXPECT(lr.count >= 3);
  DX_EXPECT_INT(lr.count, sum.rows);
  DX_EXPECT_INT(sim->w->step, sum.steps);
  dx_sim_state st;
  dx_sim_get_state(sim, &st);
  DX_EXPECT(st.finished && st.phase == DX_PHASE_FREE);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
  snprintf(p, sizeof p, "rm -rf %s", tmpdir);
  if (system(p) != 0) fprintf(stderr, "  could not remove %s\n", tmpdir);
}

/* Stops the run at its third row, from inside (the callback's thread). */
static void stop_at_third(void *user, dx_sim *sim, const double *v, int n) {
  (void)v, (void)n;
  if (++*(int *)user == 3) dx_sim_request_stop(sim);
}

DX_TEST(api_stop_request_ends_a_results_run_that_resumes) {
  dx_scene *s = quick_scene();
  uint64_t alone = quick_hash_alone(s);
  dx_sim *sim = new_sim(s);
  if (!sim) return;
  int rows = 0;
  dx_sim_set_row_callback(sim, stop_at_third, &rows);
  char dir[128], p[300];
  snprintf(dir, sizeof dir, "/tmp/dx-api-resume-%d", (int)getpid());
  dx_run_options opt = {.out_dir = dir, .progress_interval = -1};
  dx_run_summary sum;
  dx_error e = {0};
  DX_EXPECT_INT(dx_sim_run_results(sim, &opt, &sum, &e), DX_ERR_INTERRUPTED);
  DX_EXPECT_MSG(strstr(e.message, "--resume") != NULL, "message: %s", e.message);
  DX_EXPECT_INT(rows, 3);
  snprintf(p, sizeof p, "%s/checkpoint-last.dxc", dir);
  DX_EXPECT(access(p, R_OK) == 0);
  snprintf(p, sizeof p, "%s/run.json", dir);
  DX_EXPECT(access(p, R_OK) != 0);
  dx_sim_destroy(sim);
  /* a new simulation resumes it to the end of the uninterrupted run */
  sim = new_sim(s);
  opt.resume = true;
  DX_EXPECT_MSG(dx_sim_run_results(sim, &opt, &sum, &e) == DX_OK, "%s", e.message);
  DX_EXPECT(hash_of(sim) == alone);
  DX_EXPECT(access(p, R_OK) == 0);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
  snprintf(p, sizeof p, "rm -rf %s", dir);
  if (system(p) != 0) fprintf(stderr, "  could not remove %s\n", dir);
}

/* A counter of run.json, as text ("state_hash": "..." or "series_rows": N). */
static int run_json_value(const char *path, const char *key, char *out, size_t cap) {
  FILE *f = fopen(path, "r");
  if (!f) return 0;
  char line[1024];
  int found = 0;
  while (!found && fgets(line, sizeof line, f)) {
    char *k = strstr(line, key);
    if (!k) continue;
    char *v = strchr(k + strlen(key), ':');
    if (!v) continue;
    v++;
    while (*v == ' ' || *v == '\t' || *v == '"') v++;
    size_t n = strcspn(v, "\",\n");
    snprintf(out, cap, "%.*s", (int)n, v);
    found = 1;
  }
  fclose(f);
  return found;
}

DX_TEST(api_run_to_the_end_is_dexfem_runs_trajectory) {
  const char *bd = getenv("DX_BUILD_DIR"); /* no guessing: a stale binary misleads */
  if (!bd) {
    fprintf(stderr, "  (DX_BUILD_DIR not set: skipped)\n");
    return;
  }
  char dir[128], cmd[1024], json[256], hash[64] = "", rows[64] = "";
  snprintf(dir, sizeof dir, "/tmp/dx-api-cli-%d", (int)getpid());
  /* the CLI in the background while the library runs the same scene here */
  snprintf(cmd, sizeof cmd, "'%s/dexfem' run %s --out %s --quiet --no-figures", bd, SMALL, dir);
  FILE *cli = popen(cmd, "r");
  DX_EXPECT(cli != NULL);
  dx_scene *s = NULL;
  dx_error e = {0};
  DX_EXPECT(dx_scene_load(SMALL, NULL, 0, &s, &e) == DX_OK);
  dx_sim *sim = new_sim(s);
  int nrows = 0;
  dx_sim_set_row_callback(sim, count_row, &nrows);
  DX_EXPECT_MSG(dx_sim_run(sim, DX_RLD_END, &e) == DX_OK, "%s", e.message);
  DX_EXPECT(cli && pclose(cli) == 0);
  snprintf(json, sizeof json, "%s/run.json", dir);
  DX_EXPECT(run_json_value(json, "\"state_hash\"", hash, sizeof hash));
  DX_EXPECT(run_json_value(json, "\"series_rows\"", rows, sizeof rows));
  char mine[32];
  snprintf(mine, sizeof mine, "%016llx", (unsigned long long)hash_of(sim));
  DX_EXPECT_MSG(!strcmp(mine, hash), "library %s, dexfem run %s", mine, hash);
  DX_EXPECT_MSG(nrows == atoi(rows), "%d rows to the callback, %s in series.csv", nrows, rows);
  dx_sim_destroy(sim);
  dx_scene_destroy(s);
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  if (system(cmd) != 0) fprintf(stderr, "  could not remove %s\n", dir);
}
