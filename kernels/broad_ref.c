/* Broad phase reference: every pair i < j whose closed boxes overlap, by an
 * all-pairs test for small n and a sort-and-sweep on x for larger n.  Also
 * the pair-list storage (dx_pairs_reserve/free) and the box validation that
 * the Embree version shares.
 *
 * Overlap rule (both versions): boxes a and b overlap when
 *   a.minx <= b.maxx && b.minx <= a.maxx && a.miny <= b.maxy && b.miny <= a.maxy
 * so touching boxes (equal edge coordinate) and zero-size boxes count.  A
 * pair where both items have skip != 0 is not reported. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "kernels/broad.h"

/* Up to this n the reference is the plain double loop: obviously correct,
 * and below ~500 boxes the sweep's sort does not pay. */
#define BRUTE_MAX_N 512

/* Coordinates beyond this (m) are refused: they would not convert to a
 * finite float for Embree, and no scene is that large. */
#define BOX_COORD_MAX 1e30

/* ---- pair storage ------------------------------------------------------ */

static void *alloc64(size_t bytes) {
  /* aligned_alloc wants a size that is a multiple of the alignment */
  size_t rounded = (bytes + 63u) & ~(size_t)63u;
  return aligned_alloc(64, rounded ? rounded : 64);
}

dx_status dx_pairs_reserve(dx_pairs *pairs, size_t capacity, dx_error *err) {
  if (capacity <= pairs->capacity) return DX_OK;
  /* geometric growth: amortized O(1) per appended pair */
  size_t cap = pairs->capacity * 2;
  if (cap < capacity) cap = capacity;
  if (cap < 64) cap = 64;
  if (cap > (size_t)INT32_MAX * 4u || cap > SIZE_MAX / sizeof(int32_t))
    return dx_error_set(err, DX_ERR_NOMEM, "pair list: capacity %zu is too large", capacity);
  int32_t *ni = alloc64(cap * sizeof(int32_t));
  int32_t *nj = alloc64(cap * sizeof(int32_t));
  if (!ni || !nj) {
    free(ni);
    free(nj);
    return dx_error_set(err, DX_ERR_NOMEM, "pair list: cannot allocate %zu pairs (%zu bytes)",
                        cap, 2 * cap * sizeof(int32_t));
  }
  if (pairs->count) {
    memcpy(ni, pairs->i, pairs->count * sizeof(int32_t));
    memcpy(nj, pairs->j, pairs->count * sizeof(int32_t));
  }
  free(pairs->i);
  free(pairs->j);
  pairs->i = ni;
  pairs->j = nj;
  pairs->capacity = cap;
  return DX_OK;
}

void dx_pairs_free(dx_pairs *pairs) {
  if (!pairs) return;
  free(pairs->i);
  free(pairs->j);
  pairs->i = pairs->j = NULL;
  pairs->count = pairs->capacity = 0;
}

/* ---- validation -------------------------------------------------------- */

static dx_status check_coord(size_t k, const char *name, double v, dx_error *err) {
  if (!isfinite(v))
    return dx_error_set(err, DX_ERR_NUMERIC, "broad phase: box %zu: %s = %g is not finite", k,
                        name, v);
  if (fabs(v) > BOX_COORD_MAX)
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "broad phase: box %zu: %s = %g m is beyond +-%g m", k, name, v,
                        BOX_COORD_MAX);
  return DX_OK;
}

dx_status dx_boxes_check(const dx_boxes *boxes, dx_error *err) {
  size_t n = boxes->n;
  if (n > (size_t)INT32_MAX)
    return dx_error_set(err, DX_ERR_UNSUPPORTED,
                        "broad phase: %zu boxes, more than the %d that int32 indices allow", n,
                        INT32_MAX);
  if (n == 0) return DX_OK;
  /* NULL arrays with n > 0 are a programmer error, not user input */
  if (!boxes->minx || !boxes->miny || !boxes->maxx || !boxes->maxy)
    return dx_error_set(err, DX_ERR_INTERNAL, "broad phase: %zu boxes but a NULL array", n);
  for (size_t k = 0; k < n; k++) {
    DX_CHECK(check_coord(k, "minx", boxes->minx[k], err));
    DX_CHECK(check_coord(k, "miny", boxes->miny[k], err));
    DX_CHECK(check_coord(k, "maxx", boxes->maxx[k], err));
    DX_CHECK(check_coord(k, "maxy", boxes->maxy[k], err));
    if (boxes->minx[k] > boxes->maxx[k])
      return dx_error_set(err, DX_ERR_GEOMETRY,
                          "broad phase: box %zu: minx = %.17g > maxx = %.17g", k,
                          boxes->minx[k], boxes->maxx[k]);
    if (boxes->miny[k] > boxes->maxy[k])
      return dx_error_set(err, DX_ERR_GEOMETRY,
                          "broad phase: box %zu: miny = %.17g > maxy = %.17g", k,
                          boxes->miny[k], boxes->maxy[k]);
  }
  return DX_OK;
}

/* ---- the reference ------------------------------------------------------ */

static int overlap(const dx_boxes *b, size_t i, size_t j) {
  if (b->skip && b->skip[i] && b->skip[j]) return 0;
  return b->minx[i] <= b->maxx[j] && b->minx[j] <= b->maxx[i] && b->miny[i] <= b->maxy[j] &&
         b->miny[j] <= b->maxy[i];
}

/* Appends (i, j) to out, growing it. */
static dx_status push(dx_pairs *out, size_t i, size_t j, dx_error *err) {
  if (out->count == out->capacity) DX_CHECK(dx_pairs_reserve(out, out->count + 1, err));
  out->i[out->count] = (int32_t)i;
  out->j[out->count] = (int32_t)j;
  out->count++;
  return DX_OK;
}

/* All pairs: the loop order i < j emits them already sorted by (i, j). */
static dx_status brute(const dx_boxes *b, dx_pairs *out, dx_error *err) {
  for (size_t i = 0; i < b->n; i++)
    for (size_t j = i + 1; j < b->n; j++)
      if (overlap(b, i, j)) DX_CHECK(push(out, i, j, err));
  return DX_OK;
}

typedef struct sweep_item {
  double minx;
  uint32_t idx;
} sweep_item;

static int cmp_sweep(const void *pa, const void *pb) {
  const sweep_item *a = pa, *b = pb;
  if (a->minx != b->minx) return a->minx < b->minx ? -1 : 1;
  return (a->idx > b->idx) - (a->idx < b->idx);
}

static int cmp_u64(const void *pa, const void *pb) {
  uint64_t a = *(const uint64_t *)pa, b = *(const uint64_t *)pb;
  return (a > b) - (a < b);
}

/* Sort-and-sweep on x: after sorting by minx, every box b that overlaps a
 * in x and comes after a in that order has a.minx <= b.minx <= a.maxx, so the
 * inner loop stops at the first b with b.minx > a.maxx.  Each unordered pair
 * is visited once (from whichever comes first in the order); the full
 * overlap() test is still applied, so the sweep only prunes.  The pairs come
 * out in sweep order and are sorted by the key i << 32 | j at the end. */
static dx_status sweep(const dx_boxes *b, dx_pairs *out, dx_error *err) {
  dx_status st = DX_OK;
  size_t n = b->n, nkeys = 0, capkeys = 4 * n;
  sweep_item *items = malloc(n * sizeof *items);
  uint64_t *keys = malloc(capkeys * sizeof *keys);
  if (!items || !keys) {
    st = dx_error_set(err, DX_ERR_NOMEM, "broad phase reference: cannot allocate for %zu boxes", n);
    goto done;
  }
  for (size_t k = 0; k < n; k++) {
    items[k].minx = b->minx[k];
    items[k].idx = (uint32_t)k;
  }
  qsort(items, n, sizeof *items, cmp_sweep);
  for (size_t a = 0; a < n; a++) {
    size_t ia = items[a].idx;
    double reach = b->maxx[ia];
    for (size_t c = a + 1; c < n && items[c].minx <= reach; c++) {
      size_t ic = items[c].idx;
      if (!overlap(b, ia, ic)) continue;
      if (nkeys == capkeys) {
        capkeys *= 2;
        uint64_t *grown = realloc(keys, capkeys * sizeof *keys);
        if (!grown) {
          st = dx_error_set(err, DX_ERR_NOMEM, "broad phase reference: cannot grow to %zu pairs",
                            capkeys);
          goto done;
        }
        keys = grown;
      }
      uint64_t lo = ia < ic ? ia : ic, hi = ia < ic ? ic : ia;
      keys[nkeys++] = lo << 32 | hi;
    }
  }
  qsort(keys, nkeys, sizeof *keys, cmp_u64);
  DX_GOTO(dx_pairs_reserve(out, nkeys, err), done);
  for (size_t k = 0; k < nkeys; k++) {
    out->i[k] = (int32_t)(keys[k] >> 32);
    out->j[k] = (int32_t)(keys[k] & 0xffffffffu);
  }
  out->count = nkeys;
done:
  free(items);
  free(keys);
  return st;
}

dx_status dx_broad_ref(const dx_boxes *boxes, dx_pairs *out, dx_error *err) {
  out->count = 0;
  DX_CHECK(dx_boxes_check(boxes, err));
  if (boxes->n <= BRUTE_MAX_N) return brute(boxes, out, err);
  return sweep(boxes, out, err);
}
