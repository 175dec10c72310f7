/* Broad phase: pairs of particles whose (skin-inflated) axis-aligned boxes
 * overlap.  The fast version is an Embree 3 BVH over user geometry queried
 * with rtcCollide; the reference tests all pairs.  Both return the same set:
 * unique pairs with i < j, sorted by (i, j), so the result is deterministic
 * whatever the threads. */
#ifndef DX_KERNELS_BROAD_H
#define DX_KERNELS_BROAD_H

#include <stddef.h>
#include <stdint.h>

#include "dexfem/dexfem.h"
#include "soa.h"

/* Boxes (m), one per item, arrays of length n. */
typedef struct dx_boxes {
  size_t n;
  const double *minx, *miny, *maxx, *maxy;
  /* optional (may be NULL): pairs where both items have skip[k] != 0 are
   * not reported (two walls never collide) */
  const uint8_t *skip;
} dx_boxes;

/* Grows out->i/j with dx_pairs_reserve as needed. */
dx_status dx_pairs_reserve(dx_pairs *pairs, size_t capacity, dx_error *err);
void dx_pairs_free(dx_pairs *pairs);

dx_status dx_broad_ref(const dx_boxes *boxes, dx_pairs *out, dx_error *err);

/* Validates boxes: n fits int32 indices, every coordinate finite and within
 * +-1e30 m (so it converts to a finite float), min <= max.  Both broad
 * phases call it; the message names the box and the value. */
dx_status dx_boxes_check(const dx_boxes *boxes, dx_error *err);

typedef struct dx_broad dx_broad;
/* nthreads: threads Embree may use (0 = as many as OpenMP has). */
dx_status dx_broad_create(int nthreads, dx_broad **out, dx_error *err);
void dx_broad_destroy(dx_broad *b);
/* Builds (or refits, when n is unchanged since the last call) the BVH over
 * boxes and writes the overlapping pairs. */
dx_status dx_broad_find(dx_broad *b, const dx_boxes *boxes, dx_pairs *out, dx_error *err);
/* Counters: builds and refits since creation. */
void dx_broad_stats(const dx_broad *b, int64_t *builds, int64_t *refits);

/* How dx_broad_find updates the BVH when n is unchanged (n changed always
 * rebuilds).  AUTO is the measured choice (docs/broad-phase.md); the other
 * two exist so bench/ can compare them and tests can check both. */
typedef enum dx_broad_update {
  DX_BROAD_AUTO = 0,
  DX_BROAD_REFIT = 1,   /* Embree RTC_BUILD_QUALITY_REFIT: refit the old tree */
  DX_BROAD_REBUILD = 2  /* build a new tree every call */
} dx_broad_update;
void dx_broad_set_update(dx_broad *b, dx_broad_update mode);

/* The float interval Embree is given for the double interval [lo, hi]:
 * rounded outward, so *flo <= lo and *fhi >= hi always.  Exposed for tests. */
void dx_broad_float_bounds(double lo, double hi, float *flo, float *fhi);

#endif
