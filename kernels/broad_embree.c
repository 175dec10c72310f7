/* Broad phase with Embree 3: a BVH over one user geometry (one primitive per
 * box) and rtcCollide of the scene with itself.
 *
 * Exactness: Embree stores float boxes.  Each double box is rounded outward
 * (min to the largest float <= min, max to the smallest float >= max, then
 * one more float step out), so the float box contains the double box and no
 * overlapping pair can be lost; every candidate Embree reports is re-tested
 * exactly in double with the reference's rule (kernels/broad_ref.c), so no
 * false pair survives.  The set equals dx_broad_ref's exactly.
 *
 * Determinism: rtcCollide calls the callback concurrently from its worker
 * threads, in small batches (~8 candidates per call measured), in no fixed
 * order, and may report (i, j), (j, i) and self pairs.  The callback
 * normalises each candidate to i < j, drops self, skipped and
 * non-overlapping pairs, and appends the 64-bit key i << 32 | j to a buffer
 * owned by the calling thread (registered on the thread's first callback of
 * the query), so no atomic is touched per batch.  After the collide the keys
 * of all threads are radix sorted (two stable counting passes, by j then by
 * i) and duplicates are dropped, so the output depends only on the boxes.
 *
 * Threads: one RTCDevice per dx_broad, configured "threads=N" (see
 * docs/broad-phase.md for why and for the TBB caveat). */
#include <embree3/rtcore.h>
#include <float.h>
#include <math.h>
#include <omp.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "kernels/broad.h"

/* Per-thread key buffers: one per thread that ran a callback during the
 * query.  Threads beyond MAX_SLOTS share one more buffer under a spin lock
 * (only reachable with more worker threads than any 2-core setup has). */
#define MAX_SLOTS 64

/* From this many boxes on, the query's scratch (per-thread key buffers, the
 * sort arrays, the packed boxes: ~50 bytes a box and ~30 a candidate pair)
 * is released at the end of every dx_broad_find instead of being kept for
 * the next one.  Rebuilds are rare (a particle must move half the skin), so
 * for a large world the memory between rebuilds matters more than the page
 * faults of allocating again; below it, keeping the buffers is cheaper and
 * the memory small.  Either way the results are the same. */
#define TRIM_MIN_BOXES 262144

typedef struct key_slot {
  _Alignas(64) uint64_t *keys; /* own cache line: no false sharing */
  size_t count, cap;
  size_t raw;                  /* candidates seen, before filtering */
  int failed;                  /* a growth failed: keys were dropped */
} key_slot;

/* Identifies the query a thread's registration belongs to: unique over all
 * dx_broad objects and calls, so a reused address never matches a stale
 * registration. */
static _Atomic uint64_t query_counter = 1;
static _Thread_local uint64_t tls_query;
static _Thread_local int tls_slot;

/* A refitted tree keeps its old topology: after particles have moved far its
 * nodes overlap more and rtcCollide reports more candidates.  AUTO rebuilds
 * when the raw candidate count has grown by REFIT_GROWTH over the count just
 * after the last build, and at the latest after REFITS_PER_REBUILD refits. */
#define REFIT_GROWTH 1.5
#define REFITS_PER_REBUILD 100

struct dx_broad {
  RTCDevice device;
  RTCScene scene;        /* NULL until the first build */
  RTCGeometry geom;
  size_t n_tree;         /* primitive count of the current tree */
  int refit_capable;     /* tree was built with REFIT geometry quality */
  dx_broad_update mode;
  int refits_in_row;
  int64_t builds, refits;

  const dx_boxes *boxes; /* valid during dx_broad_find only */
  /* the boxes packed as minx, miny, maxx, maxy per item: the callbacks touch
   * one 32-byte block per box instead of four scattered doubles */
  double *pack;
  size_t pack_cap;

  /* candidate keys written by the collide callback, per thread */
  key_slot slots[MAX_SLOTS + 1];  /* the last one is the shared overflow */
  atomic_int nslots;              /* registrations in this query */
  atomic_flag overflow_lock;
  uint64_t query;                 /* id of the query in flight */
  size_t raw_at_build;            /* raw candidates of the first collide after a build */
  size_t raw_last;                /* raw candidates of the last collide */
  int fresh;                      /* the tree was built (not refitted) this call */

  uint64_t *tmp;                  /* keys sorted by j (radix sort pass 1) */
  size_t key_cap;                 /* length of tmp */
  uint32_t *hist;           /* n + 1 counters */
  size_t hist_cap;

  /* first Embree error reported through the error callback */
  atomic_int err_seen;
  enum RTCError err_code;
  char err_msg[256];
};

static const char *rtc_error_name(enum RTCError e) {
  switch (e) {
    case RTC_ERROR_NONE: return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN: return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT: return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION: return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY: return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU: return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED: return "RTC_ERROR_CANCELLED";
  }
  return "RTC_ERROR_?";
}

static dx_status status_of(enum RTCError e) {
  switch (e) {
    case RTC_ERROR_OUT_OF_MEMORY: return DX_ERR_NOMEM;
    case RTC_ERROR_UNSUPPORTED_CPU: return DX_ERR_UNSUPPORTED;
    default: return DX_ERR_INTERNAL; /* invalid argument/operation: our bug */
  }
}

/* Called by Embree on any thread; keeps the first message. */
static void on_error(void *user, enum RTCError code, const char *str) {
  dx_broad *b = user;
  if (atomic_exchange(&b->err_seen, 1)) return;
  b->err_code = code;
  snprintf(b->err_msg, sizeof b->err_msg, "%s", str ? str : "");
}

/* Turns a pending Embree error (callback or rtcGetDeviceError) into a
 * status; `what` names the call that failed. */
static dx_status embree_status(dx_broad *b, const char *what, dx_error *err) {
  enum RTCError code = rtcGetDeviceError(b->device);
  if (code == RTC_ERROR_NONE && !atomic_load(&b->err_seen)) return DX_OK;
  if (atomic_load(&b->err_seen)) {
    if (code == RTC_ERROR_NONE) code = b->err_code;
    dx_status s = dx_error_set(err, status_of(code), "broad phase: Embree %s failed: %s: %s", what,
                               rtc_error_name(code), b->err_msg);
    atomic_store(&b->err_seen, 0);
    return s;
  }
  return dx_error_set(err, status_of(code), "broad phase: Embree %s failed: %s", what,
                      rtc_error_name(code));
}

dx_status dx_broad_create(int nthreads, dx_broad **out, dx_error *err) {
  *out = NULL;
  if (nthreads < 0)
    return dx_error_set(err, DX_ERR_SCENE, "broad phase: threads = %d, must be >= 0", nthreads);
  if (nthreads == 0) nthreads = omp_get_max_threads();
  /* aligned: key_slot members are 64-byte aligned */
  dx_broad *b = aligned_alloc(_Alignof(dx_broad), (sizeof *b + 63) & ~(size_t)63);
  if (!b) return dx_error_set(err, DX_ERR_NOMEM, "broad phase: cannot allocate the broad phase");
  memset(b, 0, sizeof *b);
  atomic_flag_clear(&b->overflow_lock);
  char config[64];
  snprintf(config, sizeof config, "threads=%d", nthreads);
  b->device = rtcNewDevice(config);
  if (!b->device) {
    enum RTCError code = rtcGetDeviceError(NULL);
    free(b);
    return dx_error_set(err, status_of(code), "broad phase: rtcNewDevice(\"%s\") failed: %s",
                        config, rtc_error_name(code));
  }
  rtcSetDeviceErrorFunction(b->device, on_error, b);
  b->mode = DX_BROAD_AUTO;
  *out = b;
  return DX_OK;
}

static void release_tree(dx_broad *b) {
  if (b->geom) rtcReleaseGeometry(b->geom);
  if (b->scene) rtcReleaseScene(b->scene);
  b->geom = NULL;
  b->scene = NULL;
  b->n_tree = 0;
}

/* Frees the buffers of one query (not the tree, which a refit reuses). */
static void release_scratch(dx_broad *b) {
  for (int k = 0; k <= MAX_SLOTS; k++) {
    free(b->slots[k].keys);
    b->slots[k].keys = NULL;
    b->slots[k].count = b->slots[k].cap = 0;
  }
  free(b->tmp);
  free(b->hist);
  free(b->pack);
  b->tmp = NULL;
  b->hist = NULL;
  b->pack = NULL;
  b->key_cap = b->hist_cap = b->pack_cap = 0;
}

void dx_broad_destroy(dx_broad *b) {
  if (!b) return;
  release_tree(b);
  if (b->device) rtcReleaseDevice(b->device);
  release_scratch(b);
  free(b);
}

void dx_broad_stats(const dx_broad *b, int64_t *builds, int64_t *refits) {
  if (builds) *builds = b->builds;
  if (refits) *refits = b->refits;
}

void dx_broad_set_update(dx_broad *b, dx_broad_update mode) {
  b->mode = mode;
  b->refits_in_row = 0;
}

/* ---- float bounds ------------------------------------------------------- */

/* One float step toward -inf / +inf, for finite f (as nextafterf, without
 * the libm call: this runs 4 times per box per step). */
static float step_down(float f) {
  if (f == 0.0f) return -FLT_TRUE_MIN; /* +0 and -0 */
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  u = f > 0.0f ? u - 1 : u + 1;
  memcpy(&f, &u, sizeof f);
  return f;
}

static float step_up(float f) {
  if (f == 0.0f) return FLT_TRUE_MIN;
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  u = f > 0.0f ? u + 1 : u - 1;
  memcpy(&f, &u, sizeof f);
  return f;
}

/* Rounds d down to the largest float f <= d, then one float step further
 * down: Embree's own overlap test is closed, so the directed rounding alone
 * keeps every pair; the extra step is a margin against any rounding inside
 * Embree and costs only a few more candidates.  |d| <= 1e30
 * (dx_boxes_check), so f stays finite. */
static float float_below(double d) {
  float f = (float)d;
  if ((double)f > d) f = step_down(f);
  return step_down(f);
}

static float float_above(double d) {
  float f = (float)d;
  if ((double)f < d) f = step_up(f);
  return step_up(f);
}

void dx_broad_float_bounds(double lo, double hi, float *flo, float *fhi) {
  *flo = float_below(lo);
  *fhi = float_above(hi);
}

static void bounds_cb(const struct RTCBoundsFunctionArguments *args) {
  const dx_broad *b = args->geometryUserPtr;
  const double *q = b->pack + 4 * (size_t)args->primID;
  struct RTCBounds *o = args->bounds_o;
  o->lower_x = float_below(q[0]);
  o->lower_y = float_below(q[1]);
  o->upper_x = float_above(q[2]);
  o->upper_y = float_above(q[3]);
  /* 2D: every box spans the same z slab */
  o->lower_z = -1.0f;
  o->upper_z = 1.0f;
}

/* ---- the collide callback ---------------------------------------------- */

/* Appends key to slot sl, growing it (rarely: buffers are kept between
 * queries).  A failed growth is recorded and reported after the collide. */
static void slot_push(key_slot *sl, uint64_t key) {
  if (sl->count == sl->cap) {
    size_t cap = sl->cap ? 2 * sl->cap : 4096;
    uint64_t *k = realloc(sl->keys, cap * sizeof *k);
    if (!k) {
      sl->failed = 1;
      return;
    }
    sl->keys = k;
    sl->cap = cap;
  }
  sl->keys[sl->count++] = key;
}

static void collide_cb(void *user, struct RTCCollision *c, unsigned int num) {
  dx_broad *b = user;
  const dx_boxes *x = b->boxes;
  if (tls_query != b->query) { /* this thread's first batch of the query */
    int s = atomic_fetch_add_explicit(&b->nslots, 1, memory_order_relaxed);
    tls_slot = s < MAX_SLOTS ? s : MAX_SLOTS;
    tls_query = b->query;
    if (s < MAX_SLOTS) {
      b->slots[s].count = 0;
      b->slots[s].raw = 0;
      b->slots[s].failed = 0;
    }
  }
  int shared = tls_slot == MAX_SLOTS;
  if (shared)
    while (atomic_flag_test_and_set_explicit(&b->overflow_lock, memory_order_acquire)) {
    }
  key_slot *sl = &b->slots[tls_slot];
  sl->raw += num;
  for (unsigned int k = 0; k < num; k++) {
    unsigned p = c[k].primID0, q = c[k].primID1;
    if (p == q) continue;
    unsigned i = p < q ? p : q, j = p < q ? q : p;
    if (x->skip && x->skip[i] && x->skip[j]) continue;
    /* the exact test, identical to the reference's (kernels/broad_ref.c) */
    const double *a = b->pack + 4 * (size_t)i, *o = b->pack + 4 * (size_t)j;
    if (!(a[0] <= o[2] && o[0] <= a[2] && a[1] <= o[3] && o[1] <= a[3])) continue;
    slot_push(sl, (uint64_t)i << 32 | j);
  }
  if (shared) atomic_flag_clear_explicit(&b->overflow_lock, memory_order_release);
}

/* ---- tree maintenance --------------------------------------------------- */

static dx_status build_tree(dx_broad *b, size_t n, int refit_capable, dx_error *err) {
  release_tree(b);
  b->scene = rtcNewScene(b->device);
  DX_CHECK(embree_status(b, "rtcNewScene", err));
  /* Embree refits a user geometry only in a DYNAMIC scene of LOW quality
   * with REFIT geometry quality (measured: with a MEDIUM scene the "refit"
   * commit rebuilds in full).  LOW is the morton builder, also the fastest
   * full build. */
  if (refit_capable) rtcSetSceneFlags(b->scene, RTC_SCENE_FLAG_DYNAMIC);
  rtcSetSceneBuildQuality(b->scene, RTC_BUILD_QUALITY_LOW);
  b->geom = rtcNewGeometry(b->device, RTC_GEOMETRY_TYPE_USER);
  DX_CHECK(embree_status(b, "rtcNewGeometry", err));
  rtcSetGeometryBuildQuality(b->geom, refit_capable ? RTC_BUILD_QUALITY_REFIT : RTC_BUILD_QUALITY_LOW);
  rtcSetGeometryUserPrimitiveCount(b->geom, (unsigned)n);
  rtcSetGeometryUserData(b->geom, b);
  rtcSetGeometryBoundsFunction(b->geom, bounds_cb, b);
  rtcCommitGeometry(b->geom);
  rtcAttachGeometry(b->scene, b->geom);
  DX_CHECK(embree_status(b, "geometry setup", err));
  rtcCommitScene(b->scene);
  DX_CHECK(embree_status(b, "rtcCommitScene (build)", err));
  b->n_tree = n;
  b->refit_capable = refit_capable;
  b->builds++;
  b->refits_in_row = 0;
  b->fresh = 1;
  return DX_OK;
}

static dx_status update_tree(dx_broad *b, size_t n, dx_error *err) {
  dx_broad_update mode = b->mode == DX_BROAD_AUTO ? DX_BROAD_REFIT : b->mode;
  int want_refit = mode == DX_BROAD_REFIT;
  if (!b->scene || b->n_tree != n || b->refit_capable != want_refit)
    return build_tree(b, n, want_refit, err);
  if (!want_refit) return build_tree(b, n, 0, err);
  if (b->mode == DX_BROAD_AUTO &&
      (b->refits_in_row >= REFITS_PER_REBUILD ||
       (double)b->raw_last > REFIT_GROWTH * (double)b->raw_at_build + 1024.0))
    return build_tree(b, n, 1, err);
  /* same topology, new bounds */
  rtcCommitGeometry(b->geom);
  rtcCommitScene(b->scene);
  DX_CHECK(embree_status(b, "rtcCommitScene (refit)", err));
  b->refits++;
  b->refits_in_row++;
  return DX_OK;
}

/* ---- sorting ------------------------------------------------------------ */

static dx_status reserve_sort(dx_broad *b, size_t m, size_t n, dx_error *err) {
  if (m > UINT32_MAX) /* the counting sort's counters are 32-bit */
    return dx_error_set(err, DX_ERR_UNSUPPORTED, "broad phase: %zu candidate pairs, more than %u",
                        m, UINT32_MAX);
  if (m > b->key_cap) {
    /* exactly m for a large world (released after the query anyway), a
     * quarter more otherwise so a slowly growing count does not reallocate */
    size_t cap = n >= TRIM_MIN_BOXES ? m : m + m / 4;
    uint64_t *t = malloc(cap * sizeof *t);
    if (!t)
      return dx_error_set(err, DX_ERR_NOMEM, "broad phase: cannot allocate %zu candidate pairs",
                          cap);
    free(b->tmp);
    b->tmp = t;
    b->key_cap = cap;
  }
  if (n + 1 > b->hist_cap) {
    uint32_t *h = malloc((n + 1) * sizeof *h);
    if (!h) return dx_error_set(err, DX_ERR_NOMEM, "broad phase: cannot allocate for %zu boxes", n);
    free(b->hist);
    b->hist = h;
    b->hist_cap = n + 1;
  }
  return DX_OK;
}

/* ---- the query ---------------------------------------------------------- */

/* Runs rtcCollide; afterwards slots[0 .. used) hold the filtered keys. */
static dx_status collide(dx_broad *b, int *used, dx_error *err) {
  b->query = atomic_fetch_add(&query_counter, 1);
  atomic_store(&b->nslots, 0);
  b->slots[MAX_SLOTS].count = b->slots[MAX_SLOTS].raw = 0;
  b->slots[MAX_SLOTS].failed = 0;
  rtcCollide(b->scene, b->scene, collide_cb, b);
  DX_CHECK(embree_status(b, "rtcCollide", err));
  int ns = atomic_load(&b->nslots);
  *used = ns < MAX_SLOTS ? ns : MAX_SLOTS;
  size_t raw = 0;
  for (int k = 0; k <= MAX_SLOTS; k++) {
    if (k >= *used && k != MAX_SLOTS) continue;
    if (b->slots[k].failed)
      return dx_error_set(err, DX_ERR_NOMEM,
                          "broad phase: cannot grow a candidate buffer beyond %zu pairs",
                          b->slots[k].cap);
    raw += b->slots[k].raw;
  }
  b->raw_last = raw;
  if (b->fresh) b->raw_at_build = raw;
  b->fresh = 0;
  return DX_OK;
}

dx_status dx_broad_find(dx_broad *b, const dx_boxes *boxes, dx_pairs *out, dx_error *err) {
  out->count = 0;
  DX_CHECK(dx_boxes_check(boxes, err));
  size_t n = boxes->n;
  if (n < 2) return DX_OK; /* no pair possible; the tree is left as it was */
  if (n > b->pack_cap) {
    size_t cap = n + n / 2;
    double *pk = aligned_alloc(64, (cap * 4 * sizeof(double) + 63) & ~(size_t)63);
    if (!pk) return dx_error_set(err, DX_ERR_NOMEM, "broad phase: cannot allocate for %zu boxes", n);
    free(b->pack);
    b->pack = pk;
    b->pack_cap = cap;
  }
  for (size_t k = 0; k < n; k++) {
    b->pack[4 * k + 0] = boxes->minx[k];
    b->pack[4 * k + 1] = boxes->miny[k];
    b->pack[4 * k + 2] = boxes->maxx[k];
    b->pack[4 * k + 3] = boxes->maxy[k];
  }
  b->boxes = boxes;
  int used = 0;
  dx_status st = update_tree(b, n, err);
  if (st == DX_OK) st = collide(b, &used, err);
  b->boxes = NULL;
  DX_CHECK(st);

  /* the slots in use, plus the shared one */
  key_slot *sl[MAX_SLOTS + 1];
  int nsl = 0;
  size_t m = 0;
  for (int k = 0; k < used; k++) sl[nsl++] = &b->slots[k];
  sl[nsl++] = &b->slots[MAX_SLOTS];
  for (int k = 0; k < nsl; k++) m += sl[k]->count;
  DX_CHECK(reserve_sort(b, m, n, err));

  /* pass 1: stable counting sort by j, reading every slot in turn (the
   * order of the slots does not matter: pass 2 and the unique step make the
   * result depend only on the set of keys) */
  uint32_t *hist = b->hist;
  memset(hist, 0, (n + 1) * sizeof *hist);
  for (int s = 0; s < nsl; s++)
    for (size_t k = 0; k < sl[s]->count; k++) hist[(sl[s]->keys[k] & 0xffffffffu) + 1]++;
  for (size_t v = 0; v < n; v++) hist[v + 1] += hist[v];
  for (int s = 0; s < nsl; s++)
    for (size_t k = 0; k < sl[s]->count; k++)
      b->tmp[hist[sl[s]->keys[k] & 0xffffffffu]++] = sl[s]->keys[k];
  /* a large world gives the slots back before the output is allocated:
   * the peak of a query is then slots + tmp, or tmp + output */
  int trim = n >= TRIM_MIN_BOXES;
  if (trim)
    for (int k = 0; k <= MAX_SLOTS; k++) {
      free(b->slots[k].keys);
      b->slots[k].keys = NULL;
      b->slots[k].count = b->slots[k].cap = 0;
    }
  /* pass 2: stable by i, straight into the output pairs (at most m; the
   * duplicates are dropped in place after) */
  DX_CHECK(dx_pairs_reserve(out, m, err));
  memset(hist, 0, (n + 1) * sizeof *hist);
  for (size_t k = 0; k < m; k++) hist[(b->tmp[k] >> 32) + 1]++;
  for (size_t v = 0; v < n; v++) hist[v + 1] += hist[v];
  for (size_t k = 0; k < m; k++) {
    size_t d = hist[b->tmp[k] >> 32]++;
    out->i[d] = (int32_t)(b->tmp[k] >> 32);
    out->j[d] = (int32_t)(b->tmp[k] & 0xffffffffu);
  }
  size_t u = 0;
  for (size_t k = 0; k < m; k++)
    if (u == 0 || out->i[k] != out->i[u - 1] || out->j[k] != out->j[u - 1]) {
      out->i[u] = out->i[k];
      out->j[u] = out->j[k];
      u++;
    }
  out->count = u;
  /* the refit's bounds callback reads pack, but dx_broad_find fills it
   * again before every tree update, so it is scratch too */
  if (trim) release_scratch(b);
  return DX_OK;
}
