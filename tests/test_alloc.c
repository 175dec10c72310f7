/* Allocation-failure injection on the loaders: every allocation of a scene
 * load, a world's creation, a checkpoint restore, an XFEM scene and a pairs
 * file fails in turn (the n-th one, for n = 1, 2, ... until the operation
 * makes fewer than n), and each failure must give an error status with a
 * message, never a crash or a success built on a missing block.  Leaks on
 * those error paths are LeakSanitizer's to find: in the sanitize build this
 * executable runs under it like every test (tests/meson.build).
 *
 * The executable is linked with -Wl,--wrap=malloc,... (tests/meson.build):
 * every call from the library's and the test's objects goes through the
 * __wrap_ functions below; cJSON, a shared library, gets them through
 * cJSON_InitHooks.  Allocations inside libc, Embree and libgomp are not
 * counted (they are not ours to make fail). */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/error.h"
#include "engine/input/pairs_io.h"
#include "engine/sim/checkpoint.h"
#include "engine/xfem/xfem.h"
#include "fixtures.h"
#include "harness.h"

void *__real_malloc(size_t n);
void *__real_calloc(size_t m, size_t n);
void *__real_realloc(void *p, size_t n);
void *__real_aligned_alloc(size_t a, size_t n);
int __real_posix_memalign(void **p, size_t a, size_t n);
char *__real_strdup(const char *s);
char *__real_strndup(const char *s, size_t n);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t m, size_t n);
void *__wrap_realloc(void *p, size_t n);
void *__wrap_aligned_alloc(size_t a, size_t n);
int __wrap_posix_memalign(void **p, size_t a, size_t n);
char *__wrap_strdup(const char *s);
char *__wrap_strndup(const char *s, size_t n);

/* fail_at = n > 0: the n-th allocation counted from the arming fails. */
static long counted, fail_at;
static int injected;

/* DX_ALLOC_ABORT=n aborts at the n-th failed allocation of the run instead
 * (a debugger's backtrace then shows the caller that mishandled it). */
static long abort_at = -1;
static long n_injected;
static int fail_now(void) {
  if (fail_at <= 0) return 0;
  if (++counted != fail_at) return 0;
  injected = 1;
  if (abort_at < 0) abort_at = getenv("DX_ALLOC_ABORT") ? atol(getenv("DX_ALLOC_ABORT")) : 0;
  if (++n_injected == abort_at) abort();
  return 1;
}
void *__wrap_malloc(size_t n) { return fail_now() ? NULL : __real_malloc(n); }
void *__wrap_calloc(size_t m, size_t n) { return fail_now() ? NULL : __real_calloc(m, n); }
void *__wrap_realloc(void *p, size_t n) { return fail_now() ? NULL : __real_realloc(p, n); }
void *__wrap_aligned_alloc(size_t a, size_t n) { return fail_now() ? NULL : __real_aligned_alloc(a, n); }
int __wrap_posix_memalign(void **p, size_t a, size_t n) { return fail_now() ? 12 : __real_posix_memalign(p, a, n); }
char *__wrap_strdup(const char *s) { return fail_now() ? NULL : __real_strdup(s); }
char *__wrap_strndup(const char *s, size_t n) { return fail_now() ? NULL : __real_strndup(s, n); }

static void hooks(void) {
  static int done;
  if (done) return;
  cJSON_Hooks h = {__wrap_malloc, free};
  cJSON_InitHooks(&h);
  done = 1;
}

/* One operation under injection: setup (not injected), the operation,
 * cleanup; returns the status and fills err. */
typedef struct op {
  const char *name;
  void (*setup)(void);
  dx_status (*run)(dx_error *e);
  void (*cleanup)(void);
  /* optional, after a run that succeeded despite a failed allocation: is
   * the result the one of a run without failure? */
  bool (*same)(void);
} op;

/* Every allocation of o fails in turn; the report says how many there were
 * and which statuses the failures gave. */
static void inject_all(const op *o) {
  hooks();
  long n_alloc = -1, nomem = 0, other = 0, recovered = 0;
  for (long n = 1; n < 100000; n++) {
    if (o->setup) o->setup();
    dx_error e = {0};
    counted = 0, injected = 0, fail_at = n;
    dx_status st = o->run(&e);
    fail_at = 0;
    bool same = st != DX_OK || !injected || !o->same || o->same();
    if (o->cleanup) o->cleanup();
    if (!injected) {
      /* fewer than n allocations: the run without a failure must succeed */
      DX_EXPECT_MSG(st == DX_OK, "%s: fails without an injected failure: %s", o->name, e.message);
      n_alloc = n - 1;
      break;
    }
    if (st == DX_OK) {
      /* the library retried (engine/input/json.c parse_text) and got it;
       * a success that lost something on the way is a bug */
      recovered++;
      DX_EXPECT_MSG(same, "%s: allocation %ld failed and the call succeeded with another result",
                    o->name, n);
    } else if (!e.message[0]) {
      dx_test_fail(__FILE__, __LINE__, "%s: allocation %ld failed: status %d with no message", o->name,
                   n, (int)st);
    } else if (st == DX_ERR_NOMEM) {
      nomem++;
    } else {
      other++;
      dx_test_fail(__FILE__, __LINE__, "%s: allocation %ld failed: status %d, not DX_ERR_NOMEM: %s",
                   o->name, n, (int)st, e.message);
    }
    if (dx_test_failures() > 20) break;
  }
  printf("  %s: %ld allocations, each failed in turn: %ld DX_ERR_NOMEM, %ld recovered, %ld other\n",
         o->name, n_alloc, nomem, recovered, other);
  DX_EXPECT(n_alloc > 0);
}

/* ---- scene ---- */
static dx_scene *scene;
static void scene_free(void) {
  dx_scene_destroy(scene);
  scene = NULL;
}
/* the resolved scene of a run without failures, to compare with */
static char *scene_ref;
static bool scene_same(void) {
  char *j = NULL;
  dx_error e = {0};
  fail_at = 0;
  bool same = dx_scene_to_json(scene, &j, &e) == DX_OK && strcmp(j, scene_ref) == 0;
  free(j);
  return same;
}
static void scene_case(const char *name, dx_status (*run)(dx_error *)) {
  dx_error e = {0};
  if (run(&e) != DX_OK || dx_scene_to_json(scene, &scene_ref, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "%s: %s", name, e.message);
    return;
  }
  scene_free();
  inject_all(&(op){name, NULL, run, scene_free, scene_same});
  free(scene_ref);
  scene_ref = NULL;
}
static dx_status scene_box(dx_error *e) {
  const char *ov[] = {"gravity=[0,-5]", "materials[0].mu=0.5"};
  return dx_scene_load("scenes/examples/falling-box.json", ov, 2, &scene, e);
}
static dx_status scene_full(dx_error *e) {
  return dx_scene_load("tests/scenes/full.json", NULL, 0, &scene, e);
}

DX_TEST(scene_load_survives_every_failed_allocation) {
  scene_case("falling-box.json with two --set", scene_box);
  scene_case("tests/scenes/full.json", scene_full);
}

/* ---- world ---- */
static dx_scene *base_scene;
static dx_sim *sim;
static void sim_free(void) {
  dx_sim_destroy(sim);
  sim = NULL;
}
static dx_status sim_make(dx_error *e) { return dx_sim_create(base_scene, &sim, e); }

static void load_base(const char *path, const char *ov) {
  dx_error e = {0};
  dx_scene_destroy(base_scene);
  base_scene = NULL;
  const char *ovs[1] = {ov};
  if (dx_scene_load(path, ovs, ov ? 1 : 0, &base_scene, &e) != DX_OK)
    dx_test_fail(__FILE__, __LINE__, "%s: %s", path, e.message);
}

DX_TEST(world_creation_survives_every_failed_allocation) {
  load_base("scenes/examples/falling-box.json", NULL);
  if (base_scene) inject_all(&(op){"dx_sim_create falling-box", NULL, sim_make, sim_free, NULL});
  dx_scene_destroy(base_scene);
  base_scene = NULL;
}

/* ---- checkpoint ---- */
static char ckpt[256];
static void sim_setup(void) {
  dx_error e = {0};
  if (dx_sim_create(base_scene, &sim, &e) != DX_OK) dx_test_fail(__FILE__, __LINE__, "sim: %s", e.message);
}
static dx_status restore(dx_error *e) {
  if (!sim) return dx_error_set(e, DX_ERR_INTERNAL, "no simulation");
  return dx_sim_restore(sim, ckpt, e);
}

static void checkpoint_case(const char *path, const char *ov, int64_t steps) {
  load_base(path, ov);
  if (!base_scene) return;
  dx_error e = {0};
  snprintf(ckpt, sizeof ckpt, "/tmp/dx-test-alloc-%ld.dxc", (long)getpid());
  sim_setup();
  if (sim && (dx_sim_step(sim, steps, &e) != DX_OK || dx_sim_checkpoint(sim, ckpt, &e) != DX_OK))
    dx_test_fail(__FILE__, __LINE__, "%s: %s", path, e.message);
  sim_free();
  char name[300];
  snprintf(name, sizeof name, "dx_sim_restore %s", path);
  inject_all(&(op){name, sim_setup, restore, sim_free, NULL});
  remove(ckpt);
  dx_scene_destroy(base_scene);
  base_scene = NULL;
}

DX_TEST(checkpoint_restore_survives_every_failed_allocation) {
  checkpoint_case("scenes/examples/falling-box.json", NULL, 200);
  /* a protocol state (PROT) and contacts from the generated sample */
  checkpoint_case("scenes/direct-shear-small.json", "generator.count=30", 300);
}

/* ---- XFEM scenes and pairs ---- */
static dx_xfem_scene *xs;
static void xs_free(void) {
  dx_xfem_scene_destroy(xs);
  xs = NULL;
}
static dx_status sif(dx_error *e) { return dx_xfem_scene_load("scenes/verify/center-crack.json", &xs, e); }
static dx_status braz(dx_error *e) { return dx_xfem_scene_load("scenes/verify/granite.json", &xs, e); }

static dx_pairs_file *pf;
static void pf_free(void) {
  dx_pairs_file_destroy(pf);
  pf = NULL;
}
static dx_status pairs(dx_error *e) { return dx_pairs_file_read("tests/fuzz/corpus/pairs/pairs-3.txt", &pf, e); }

DX_TEST(xfem_scene_and_pairs_survive_every_failed_allocation) {
  inject_all(&(op){"scenes/verify/center-crack.json", NULL, sif, xs_free, NULL});
  inject_all(&(op){"scenes/verify/granite.json", NULL, braz, xs_free, NULL});
  inject_all(&(op){"pairs-3.txt", NULL, pairs, pf_free, NULL});
}
