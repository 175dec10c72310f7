/* Broad phase: the reference (kernels/broad_ref.c) against an independent
 * all-pairs loop written here and against analytical pair counts, and the
 * Embree version (kernels/broad_embree.c) against both, on random and
 * hand-made hard cases.  Every comparison is exact set equality. */
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "kernels/broad.h"

/* ---- helpers ------------------------------------------------------------ */

typedef struct box_set {
  size_t n;
  double *minx, *miny, *maxx, *maxy;
  uint8_t *skip;
} box_set;

static box_set set_alloc(size_t n) {
  box_set s = {n, NULL, NULL, NULL, NULL, NULL};
  size_t c = n ? n : 1;
  s.minx = calloc(c, sizeof(double));
  s.miny = calloc(c, sizeof(double));
  s.maxx = calloc(c, sizeof(double));
  s.maxy = calloc(c, sizeof(double));
  s.skip = calloc(c, 1);
  return s;
}

static void set_free(box_set *s) {
  free(s->minx);
  free(s->miny);
  free(s->maxx);
  free(s->maxy);
  free(s->skip);
}

static dx_boxes view(const box_set *s, int with_skip) {
  dx_boxes b = {s->n, s->minx, s->miny, s->maxx, s->maxy, with_skip ? s->skip : NULL};
  return b;
}

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static uint64_t rng_next(void) { /* splitmix64 */
  uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
static double rng_unit(void) { return (double)(rng_next() >> 11) * 0x1.0p-53; }

/* Random boxes in a square of side L around (x0, y0), sized so each box
 * overlaps a handful of others; a share of them is made hard: snapped to a
 * grid (many exactly touching edges), copied from an earlier box
 * (identical), or shrunk to a point or a segment (zero size). */
static box_set random_set(size_t n, double x0, double y0, unsigned seed) {
  rng_state = 0x1234567ull + seed * 7919u;
  box_set s = set_alloc(n);
  double L = sqrt((double)(n ? n : 1)) * 0.6; /* ~2.8 boxes per m^2 */
  double h = 0.25;                            /* grid step (m) */
  for (size_t k = 0; k < n; k++) {
    double cx = x0 + L * rng_unit(), cy = y0 + L * rng_unit();
    double w = 0.9 * rng_unit(), t = 0.9 * rng_unit();
    int kind = (int)(rng_next() % 10);
    if (kind <= 2) { /* grid snapped: edges at x0 + m h exactly */
      double gx = floor((cx - x0) / h), gy = floor((cy - y0) / h);
      s.minx[k] = x0 + gx * h;
      s.miny[k] = y0 + gy * h;
      s.maxx[k] = x0 + (gx + 1 + (double)(rng_next() % 3)) * h;
      s.maxy[k] = y0 + (gy + 1 + (double)(rng_next() % 3)) * h;
    } else if (kind == 3 && k > 0) { /* identical to an earlier box */
      size_t o = (size_t)(rng_next() % k);
      s.minx[k] = s.minx[o];
      s.miny[k] = s.miny[o];
      s.maxx[k] = s.maxx[o];
      s.maxy[k] = s.maxy[o];
    } else if (kind == 4) { /* a point or a segment */
      s.minx[k] = s.maxx[k] = cx;
      s.miny[k] = cy;
      s.maxy[k] = (rng_next() & 1) ? cy : cy + t;
    } else {
      s.minx[k] = cx - 0.5 * w;
      s.maxx[k] = cx + 0.5 * w;
      s.miny[k] = cy - 0.5 * t;
      s.maxy[k] = cy + 0.5 * t;
    }
    s.skip[k] = (rng_next() % 8) == 0;
  }
  return s;
}

/* The independent expectation: the rule written out once more, O(n^2). */
static void all_pairs(const dx_boxes *b, dx_pairs *out) {
  out->count = 0;
  for (size_t i = 0; i < b->n; i++)
    for (size_t j = i + 1; j < b->n; j++) {
      if (b->skip && b->skip[i] && b->skip[j]) continue;
      int ox = !(b->maxx[i] < b->minx[j] || b->maxx[j] < b->minx[i]);
      int oy = !(b->maxy[i] < b->miny[j] || b->maxy[j] < b->miny[i]);
      if (ox && oy) {
        if (out->count == out->capacity) dx_pairs_reserve(out, out->count + 1, NULL);
        out->i[out->count] = (int32_t)i;
        out->j[out->count] = (int32_t)j;
        out->count++;
      }
    }
}

/* Compares two pair lists exactly.  Returns 0 when equal; otherwise prints
 * the first difference (when `label` is given) and returns 1. */
static int pairs_differ(const dx_pairs *a, const dx_pairs *b, const char *label) {
  size_t k = 0;
  while (k < a->count && k < b->count && a->i[k] == b->i[k] && a->j[k] == b->j[k]) k++;
  if (k == a->count && k == b->count) return 0;
  if (label) {
    if (k < a->count && k < b->count)
      fprintf(stderr, "  %s: %zu vs %zu pairs, first difference at %zu: (%d,%d) vs (%d,%d)\n",
              label, a->count, b->count, k, a->i[k], a->j[k], b->i[k], b->j[k]);
    else
      fprintf(stderr, "  %s: %zu vs %zu pairs, one is a prefix of the other\n", label, a->count,
              b->count);
  }
  return 1;
}

/* Output invariant: strictly increasing (i, j) with i < j < n. */
static int well_formed(const dx_pairs *p, size_t n) {
  for (size_t k = 0; k < p->count; k++) {
    if (p->i[k] < 0 || p->i[k] >= p->j[k] || (size_t)p->j[k] >= n) return 0;
    if (k && ((int64_t)p->i[k - 1] << 32 | p->j[k - 1]) >= ((int64_t)p->i[k] << 32 | p->j[k]))
      return 0;
  }
  return 1;
}

static int has_pair(const dx_pairs *p, int i, int j) {
  for (size_t k = 0; k < p->count; k++)
    if (p->i[k] == i && p->j[k] == j) return 1;
  return 0;
}

/* Runs reference and Embree on b, checks both against each other (and
 * against the all-pairs loop when brute is set); returns the pair count. */
static size_t check_all(const dx_boxes *b, int brute, const char *label) {
  dx_pairs ref = {0}, emb = {0}, exp = {0};
  dx_error e = {0};
  dx_broad *bp = NULL;
  DX_EXPECT_INT(dx_broad_ref(b, &ref, &e), DX_OK);
  DX_EXPECT_INT(dx_broad_create(2, &bp, &e), DX_OK);
  if (bp) DX_EXPECT_INT(dx_broad_find(bp, b, &emb, &e), DX_OK);
  DX_EXPECT_MSG(well_formed(&ref, b->n), "%s: reference output not sorted/unique", label);
  DX_EXPECT_MSG(well_formed(&emb, b->n), "%s: Embree output not sorted/unique", label);
  DX_EXPECT_MSG(!pairs_differ(&emb, &ref, label), "%s: Embree != reference", label);
  if (brute) {
    all_pairs(b, &exp);
    DX_EXPECT_MSG(!pairs_differ(&ref, &exp, label), "%s: reference != all-pairs loop", label);
  }
  size_t count = ref.count;
  dx_broad_destroy(bp);
  dx_pairs_free(&ref);
  dx_pairs_free(&emb);
  dx_pairs_free(&exp);
  return count;
}

/* ---- the comparison itself can fail ------------------------------------ */

DX_TEST(broad_compare_detects_differences) {
  box_set s = random_set(300, 0, 0, 1);
  dx_boxes b = view(&s, 1);
  dx_pairs p = {0}, q = {0};
  DX_EXPECT_INT(dx_broad_ref(&b, &p, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_ref(&b, &q, NULL), DX_OK);
  DX_EXPECT(p.count > 10);
  DX_EXPECT(!pairs_differ(&p, &q, NULL));
  /* drop one pair from the middle */
  size_t mid = q.count / 2;
  memmove(q.i + mid, q.i + mid + 1, (q.count - mid - 1) * sizeof(int32_t));
  memmove(q.j + mid, q.j + mid + 1, (q.count - mid - 1) * sizeof(int32_t));
  q.count--;
  DX_EXPECT(pairs_differ(&p, &q, NULL));
  DX_EXPECT(pairs_differ(&q, &p, NULL));
  /* same count, one member changed */
  q.count++;
  DX_EXPECT_INT(dx_broad_ref(&b, &q, NULL), DX_OK);
  q.j[q.count - 1] += 1;
  DX_EXPECT(pairs_differ(&p, &q, NULL));
  /* dropping the last pair (a prefix) */
  DX_EXPECT_INT(dx_broad_ref(&b, &q, NULL), DX_OK);
  q.count--;
  DX_EXPECT(pairs_differ(&p, &q, NULL));
  /* Embree's output compared with a reference made to differ: also caught */
  dx_broad *bp = NULL;
  dx_pairs emb = {0};
  DX_EXPECT_INT(dx_broad_create(2, &bp, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &emb, NULL), DX_OK);
  DX_EXPECT(!pairs_differ(&emb, &p, NULL));
  DX_EXPECT(pairs_differ(&emb, &q, NULL));
  dx_broad_destroy(bp);
  dx_pairs_free(&emb);
  dx_pairs_free(&p);
  dx_pairs_free(&q);
  set_free(&s);
}

/* ---- storage ------------------------------------------------------------ */

DX_TEST(broad_pairs_reserve_grows_aligned_and_keeps_content) {
  dx_pairs p = {0};
  DX_EXPECT_INT(dx_pairs_reserve(&p, 10, NULL), DX_OK);
  DX_EXPECT(p.capacity >= 10);
  DX_EXPECT(((uintptr_t)p.i & 63u) == 0 && ((uintptr_t)p.j & 63u) == 0);
  for (int k = 0; k < 10; k++) {
    p.i[k] = k;
    p.j[k] = 100 + k;
  }
  p.count = 10;
  size_t cap0 = p.capacity;
  DX_EXPECT_INT(dx_pairs_reserve(&p, cap0 + 1, NULL), DX_OK);
  DX_EXPECT(p.capacity >= 2 * cap0); /* geometric */
  DX_EXPECT(((uintptr_t)p.i & 63u) == 0 && ((uintptr_t)p.j & 63u) == 0);
  int ok = 1;
  for (int k = 0; k < 10; k++) ok &= p.i[k] == k && p.j[k] == 100 + k;
  DX_EXPECT(ok);
  size_t cap1 = p.capacity;
  DX_EXPECT_INT(dx_pairs_reserve(&p, 5, NULL), DX_OK); /* never shrinks */
  DX_EXPECT_INT(p.capacity, cap1);
  dx_pairs_free(&p);
  DX_EXPECT(p.i == NULL && p.capacity == 0);
  dx_pairs_free(&p);   /* twice is fine */
  dx_pairs_free(NULL);
}

/* ---- analytical cases --------------------------------------------------- */

DX_TEST(broad_empty_and_single) {
  box_set s = set_alloc(1);
  s.minx[0] = s.miny[0] = 0;
  s.maxx[0] = s.maxy[0] = 1;
  dx_boxes b0 = {0, NULL, NULL, NULL, NULL, NULL};
  dx_boxes b1 = view(&s, 0);
  DX_EXPECT_INT(check_all(&b0, 1, "n=0"), 0);
  DX_EXPECT_INT(check_all(&b1, 1, "n=1"), 0);
  /* a dx_broad used for n = 0/1 and then for real boxes still works */
  dx_broad *bp = NULL;
  dx_pairs p = {0};
  p.count = 99;
  DX_EXPECT_INT(dx_broad_create(1, &bp, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_find(bp, &b0, &p, NULL), DX_OK);
  DX_EXPECT_INT(p.count, 0);
  DX_EXPECT_INT(dx_broad_find(bp, &b1, &p, NULL), DX_OK);
  DX_EXPECT_INT(p.count, 0);
  dx_broad_destroy(bp);
  dx_broad_destroy(NULL);
  dx_pairs_free(&p);
  set_free(&s);
}

/* An m x m grid of touching squares of side h placed at (x0, y0): with
 * closed intervals each square touches its 8 neighbours (edges and
 * corners), so the pair count is 2 m (m-1) + 2 (m-1)^2.  Placed at 1e4 m
 * with h = 0.1 m (not a float, not even a double) the shared edges are
 * exact in double but fall between floats. */
static void grid_case(int m, double x0, double y0, double h, const char *label) {
  box_set s = set_alloc((size_t)m * m);
  for (int r = 0; r < m; r++)
    for (int c = 0; c < m; c++) {
      size_t k = (size_t)r * m + c;
      /* the same expression gives the shared edge of both neighbours */
      s.minx[k] = x0 + c * h;
      s.maxx[k] = x0 + (c + 1) * h;
      s.miny[k] = y0 + r * h;
      s.maxy[k] = y0 + (r + 1) * h;
    }
  dx_boxes b = view(&s, 0);
  size_t expect = 2u * m * (m - 1) + 2u * (m - 1) * (m - 1);
  DX_EXPECT_MSG(check_all(&b, 1, label) == expect, "%s: expected %zu pairs", label, expect);
  set_free(&s);
}

DX_TEST(broad_touching_grid_counts) {
  grid_case(30, 0.0, 0.0, 1.0, "grid at origin");
  grid_case(30, 1e4, -1e4, 0.1, "grid at 1e4 m, h = 0.1");
  grid_case(70, 12345.678, 9876.54321, 0.0137, "grid at 1e4 m, h = 0.0137");
}

DX_TEST(broad_identical_and_zero_size) {
  /* k identical boxes: k (k-1) / 2 pairs */
  box_set s = set_alloc(40);
  for (size_t k = 0; k < 40; k++) {
    s.minx[k] = 1e4 + 0.3;
    s.maxx[k] = 1e4 + 0.7;
    s.miny[k] = -0.1;
    s.maxy[k] = 0.2;
  }
  dx_boxes b = view(&s, 0);
  DX_EXPECT_INT(check_all(&b, 1, "identical"), 40 * 39 / 2);
  set_free(&s);

  /* box 1 and points: 0 inside it, 2 on its corner, 3 on its edge, 4 the
   * same point as 0, 5 just outside (by one double ulp at 1e4 m): pairs
   * (0,1) (0,4) (1,2) (1,3) (1,4) */
  box_set z = set_alloc(6);
  double X = 1e4 + 0.1, Y = 1e4 + 0.2;
  double px[6] = {X + 0.5, X, X + 1.0, X + 1.0, X + 0.5, nextafter(X + 1.0, 2e4)};
  double py[6] = {Y + 0.5, Y + 0.5, Y + 1.0, Y + 0.25, Y + 0.5, Y + 0.5};
  for (int k = 0; k < 6; k++) z.minx[k] = z.maxx[k] = px[k], z.miny[k] = z.maxy[k] = py[k];
  z.minx[1] = X;
  z.maxx[1] = X + 1.0;
  z.miny[1] = Y;
  z.maxy[1] = Y + 1.0;
  dx_boxes bz = view(&z, 0);
  dx_pairs p = {0};
  DX_EXPECT_INT(check_all(&bz, 1, "zero size"), 5);
  DX_EXPECT_INT(dx_broad_ref(&bz, &p, NULL), DX_OK);
  DX_EXPECT(has_pair(&p, 0, 1) && has_pair(&p, 1, 2) && has_pair(&p, 1, 3) &&
            has_pair(&p, 0, 4) && has_pair(&p, 1, 4));
  DX_EXPECT(!has_pair(&p, 1, 5));
  dx_pairs_free(&p);
  set_free(&z);
}

/* Coordinates chosen where float rounding matters: near 1e4 m a float step
 * is ~1e-3 m, so overlaps and gaps of 1e-9 m vanish in float.  A pair that
 * overlaps by 1e-9 m (or touches at a non-float coordinate) must be found; a
 * pair separated by 1e-9 m must not be, although its float boxes overlap. */
DX_TEST(broad_float_rounding_cases) {
  /* nearest rounding moves X up (a min there would move inward) and Xd
   * down (a max there would move inward) */
  double X = 1e4 + 0.2, Xd = 1e4 + 0.1;
  DX_EXPECT((double)(float)X > X && (double)(float)Xd < Xd);
  box_set s = set_alloc(8);
  /* 0-1 touch at X */
  s.minx[0] = X - 1; s.maxx[0] = X;
  s.minx[1] = X;     s.maxx[1] = X + 1;
  /* 2-3 overlap by 1e-9 at Xd */
  s.minx[2] = Xd - 1;    s.maxx[2] = Xd;
  s.minx[3] = Xd - 1e-9; s.maxx[3] = Xd + 1;
  /* 4-5 separated by 1e-9 at X (same float boxes, no pair) */
  s.minx[4] = X - 1;     s.maxx[4] = X;
  s.minx[5] = X + 1e-9;  s.maxx[5] = X + 1;
  /* 6-7 separated by one double ulp */
  s.minx[6] = Xd - 1;              s.maxx[6] = Xd;
  s.minx[7] = nextafter(Xd, 1e9);  s.maxx[7] = Xd + 1;
  for (int k = 0; k < 8; k++) {
    /* each pair k, k+1 in its own y band; bands 10 m apart */
    s.miny[k] = 10.0 * (k / 2);
    s.maxy[k] = 10.0 * (k / 2) + 1;
  }
  dx_boxes b = view(&s, 0);
  DX_EXPECT_INT(check_all(&b, 1, "float rounding"), 2);
  dx_pairs p = {0};
  dx_broad *bp = NULL;
  DX_EXPECT_INT(dx_broad_create(1, &bp, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p, NULL), DX_OK);
  DX_EXPECT(has_pair(&p, 0, 1) && has_pair(&p, 2, 3));
  DX_EXPECT(!has_pair(&p, 4, 5) && !has_pair(&p, 6, 7));
  /* the same in y: swap the axes */
  box_set t = set_alloc(8);
  memcpy(t.minx, s.miny, 8 * sizeof(double));
  memcpy(t.maxx, s.maxy, 8 * sizeof(double));
  memcpy(t.miny, s.minx, 8 * sizeof(double));
  memcpy(t.maxy, s.maxx, 8 * sizeof(double));
  dx_boxes bt = view(&t, 0);
  DX_EXPECT_INT(check_all(&bt, 1, "float rounding, y"), 2);
  /* negative coordinates far from the origin */
  for (int k = 0; k < 8; k++) {
    t.minx[k] = -s.maxx[k];
    t.maxx[k] = -s.minx[k];
    t.miny[k] = s.miny[k];
    t.maxy[k] = s.maxy[k];
  }
  DX_EXPECT_INT(check_all(&bt, 1, "float rounding, negative"), 2);
  dx_broad_destroy(bp);
  dx_pairs_free(&p);
  set_free(&s);
  set_free(&t);
}

/* The float box handed to Embree contains the double box, also where
 * round-to-nearest would move an edge inward (min up or max down), which
 * would lose a touching or barely overlapping pair. */
DX_TEST(broad_float_bounds_round_outward) {
  rng_state = 77;
  int inward_nearest = 0;
  for (int k = 0; k < 100000; k++) {
    double scale = pow(10.0, -3.0 + 8.0 * rng_unit()); /* 1e-3 .. 1e5 m */
    double d = scale * (2 * rng_unit() - 1);
    float lo, hi;
    dx_broad_float_bounds(d, d, &lo, &hi);
    if (!((double)lo <= d && (double)hi >= d && lo < hi)) {
      DX_EXPECT_MSG(0, "d = %.17g: float bounds [%.9g, %.9g] do not contain it", d, lo, hi);
      break;
    }
    if ((double)(float)d > d) inward_nearest++;
  }
  /* the sample did contain values where nearest rounding goes up */
  DX_EXPECT(inward_nearest > 10000);
  float lo, hi;
  dx_broad_float_bounds(1e4 + 0.2, 1e4 + 0.1, &lo, &hi);
  DX_EXPECT((double)(float)(1e4 + 0.2) > 1e4 + 0.2); /* nearest: min up */
  DX_EXPECT((double)(float)(1e4 + 0.1) < 1e4 + 0.1); /* nearest: max down */
  DX_EXPECT((double)lo < 1e4 + 0.2 && (double)hi > 1e4 + 0.1);
  dx_broad_float_bounds(0.0, 0.0, &lo, &hi);
  DX_EXPECT(lo < 0.0f && hi > 0.0f);
}

DX_TEST(broad_skip_rule) {
  /* three boxes over one another; 0 and 1 are walls */
  box_set s = set_alloc(4);
  for (int k = 0; k < 4; k++) {
    s.minx[k] = 0.1 * k;
    s.maxx[k] = 1 + 0.1 * k;
    s.miny[k] = 0;
    s.maxy[k] = 1;
  }
  s.skip[0] = 1;
  s.skip[1] = 2; /* any nonzero value */
  s.skip[3] = 1;
  dx_boxes with = view(&s, 1), without = view(&s, 0);
  DX_EXPECT_INT(check_all(&without, 1, "skip off"), 6);
  /* walls 0, 1, 3: only the pairs with box 2 remain */
  DX_EXPECT_INT(check_all(&with, 1, "skip on"), 3);
  dx_pairs p = {0};
  DX_EXPECT_INT(dx_broad_ref(&with, &p, NULL), DX_OK);
  DX_EXPECT(has_pair(&p, 0, 2) && has_pair(&p, 1, 2) && has_pair(&p, 2, 3));
  dx_pairs_free(&p);
  set_free(&s);
}

/* ---- random sets --------------------------------------------------------- */

DX_TEST(broad_random_vs_all_pairs) {
  /* below and above the reference's brute/sweep switch, at the origin and
   * far from it; the all-pairs loop here is the independent expectation */
  size_t ns[] = {2, 3, 17, 100, 511, 512, 513, 1000, 2000};
  double off[][2] = {{0, 0}, {1e4, -1e4}, {-3e4 + 0.1, 2e4 + 0.3}};
  for (size_t a = 0; a < sizeof ns / sizeof *ns; a++)
    for (size_t o = 0; o < 3; o++)
      for (int with_skip = 0; with_skip < 2; with_skip++) {
        box_set s = random_set(ns[a], off[o][0], off[o][1], (unsigned)(a * 10 + o));
        dx_boxes b = view(&s, with_skip);
        char label[96];
        snprintf(label, sizeof label, "n=%zu offset=%g skip=%d", ns[a], off[o][0], with_skip);
        size_t c = check_all(&b, 1, label);
        if (ns[a] >= 100) DX_EXPECT_MSG(c >= ns[a] / 2, "%s: only %zu pairs", label, c);
        set_free(&s);
      }
}

DX_TEST(broad_random_large_vs_sweep) {
  size_t ns[] = {5000, 20000};
  for (size_t a = 0; a < 2; a++) {
    box_set s = random_set(ns[a], 1e4, 1e4, 100 + (unsigned)a);
    dx_boxes b = view(&s, 1);
    char label[64];
    snprintf(label, sizeof label, "n=%zu", ns[a]);
    /* the sweep itself was checked against all pairs above; once more here
     * at 5000 where that is still cheap */
    size_t c = check_all(&b, ns[a] <= 5000, label);
    DX_EXPECT_MSG(c >= ns[a], "%s: only %zu pairs", label, c);
    set_free(&s);
  }
}

/* ---- updates and threads ------------------------------------------------ */

static void jitter(box_set *s, double amp) {
  for (size_t k = 0; k < s->n; k++) {
    double dx = amp * (2 * rng_unit() - 1), dy = amp * (2 * rng_unit() - 1);
    s->minx[k] += dx;
    s->maxx[k] += dx;
    s->miny[k] += dy;
    s->maxy[k] += dy;
  }
}

/* From 262144 boxes on the broad phase releases its scratch after every
 * query (kernels/broad_embree.c, TRIM_MIN_BOXES): the second and third
 * queries of one dx_broad (a refit, then a rebuild after a move) start
 * from empty buffers and must give the sweep's set exactly. */
DX_TEST(broad_large_world_releases_scratch_and_stays_exact) {
  box_set s = random_set(300000, 1e4, -1e4, 11);
  dx_boxes b = view(&s, 1);
  dx_broad *bp = NULL;
  dx_pairs emb = {0}, ref = {0};
  DX_EXPECT_INT(dx_broad_create(2, &bp, NULL), DX_OK);
  for (int q = 0; q < 3; q++) {
    if (q == 2) jitter(&s, 0.05);
    DX_EXPECT_INT(dx_broad_find(bp, &b, &emb, NULL), DX_OK);
    DX_EXPECT_INT(dx_broad_ref(&b, &ref, NULL), DX_OK);
    DX_EXPECT_MSG(well_formed(&emb, b.n), "query %d: not sorted/unique", q);
    DX_EXPECT_MSG(!pairs_differ(&emb, &ref, "large"), "query %d: Embree != sweep", q);
    DX_EXPECT_MSG(ref.count >= 300000, "query %d: only %zu pairs", q, ref.count);
  }
  dx_broad_destroy(bp);
  dx_pairs_free(&emb);
  dx_pairs_free(&ref);
  set_free(&s);
}

static void refit_case(dx_broad_update mode, const char *label) {
  box_set s = random_set(3000, 1e4, 0, 7);
  dx_boxes b = view(&s, 1);
  dx_broad *bp = NULL;
  dx_pairs emb = {0}, ref = {0};
  int64_t builds = -1, refits = -1;
  DX_EXPECT_INT(dx_broad_create(2, &bp, NULL), DX_OK);
  dx_broad_set_update(bp, mode);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &emb, NULL), DX_OK);
  dx_broad_stats(bp, &builds, &refits);
  DX_EXPECT_INT(builds, 1);
  DX_EXPECT_INT(refits, 0);
  size_t first = emb.count;
  /* small moves (a DEM step), then large ones (the tree is badly out of
   * date but must still be exact) */
  double amps[] = {1e-3, 1e-2, 0.3, 5.0};
  for (int k = 0; k < 4; k++) {
    jitter(&s, amps[k]);
    DX_EXPECT_INT(dx_broad_find(bp, &b, &emb, NULL), DX_OK);
    DX_EXPECT_INT(dx_broad_ref(&b, &ref, NULL), DX_OK);
    DX_EXPECT_MSG(!pairs_differ(&emb, &ref, label), "%s: after move %g", label, amps[k]);
  }
  DX_EXPECT(emb.count != first); /* the moves did change the set */
  dx_broad_stats(bp, &builds, &refits);
  if (mode == DX_BROAD_REBUILD) {
    DX_EXPECT_INT(builds, 5);
    DX_EXPECT_INT(refits, 0);
  } else {
    DX_EXPECT_INT(builds, 1);
    DX_EXPECT_INT(refits, 4);
  }
  /* a changed n rebuilds */
  b.n = 2500;
  DX_EXPECT_INT(dx_broad_find(bp, &b, &emb, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_ref(&b, &ref, NULL), DX_OK);
  DX_EXPECT_MSG(!pairs_differ(&emb, &ref, label), "%s: after n change", label);
  int64_t builds2 = 0, refits2 = 0;
  dx_broad_stats(bp, &builds2, &refits2);
  DX_EXPECT_INT(builds2, builds + 1);
  DX_EXPECT_INT(refits2, refits);
  dx_broad_destroy(bp);
  dx_pairs_free(&emb);
  dx_pairs_free(&ref);
  set_free(&s);
}

DX_TEST(broad_refit_after_moves) {
  refit_case(DX_BROAD_AUTO, "auto");
  refit_case(DX_BROAD_REFIT, "refit");
  refit_case(DX_BROAD_REBUILD, "rebuild");
}

DX_TEST(broad_auto_rebuilds_after_many_refits) {
  box_set s = random_set(500, 0, 0, 9);
  dx_boxes b = view(&s, 0);
  dx_broad *bp = NULL;
  dx_pairs emb = {0}, ref = {0};
  DX_EXPECT_INT(dx_broad_create(1, &bp, NULL), DX_OK);
  for (int k = 0; k < 200; k++) {
    jitter(&s, 0.05);
    DX_EXPECT_INT(dx_broad_find(bp, &b, &emb, NULL), DX_OK);
  }
  DX_EXPECT_INT(dx_broad_ref(&b, &ref, NULL), DX_OK);
  DX_EXPECT(!pairs_differ(&emb, &ref, "after 200 updates"));
  int64_t builds = 0, refits = 0;
  dx_broad_stats(bp, &builds, &refits);
  DX_EXPECT_INT(builds + refits, 200);
  DX_EXPECT(builds >= 2 && refits >= 150);
  dx_broad_destroy(bp);
  dx_pairs_free(&emb);
  dx_pairs_free(&ref);
  set_free(&s);
}

DX_TEST(broad_one_and_two_threads_identical) {
  box_set s = random_set(20000, 0, 0, 42);
  dx_boxes b = view(&s, 1);
  dx_pairs p1 = {0}, p2 = {0}, p0 = {0};
  dx_broad *bp = NULL;
  /* one device at a time: Embree's TBB thread limit is process-wide */
  DX_EXPECT_INT(dx_broad_create(1, &bp, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p1, NULL), DX_OK);
  dx_broad_destroy(bp);
  DX_EXPECT_INT(dx_broad_create(2, &bp, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p2, NULL), DX_OK);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p0, NULL), DX_OK); /* and a refit */
  dx_broad_destroy(bp);
  DX_EXPECT(p1.count > 20000);
  DX_EXPECT(!pairs_differ(&p1, &p2, "1 vs 2 threads"));
  DX_EXPECT(!pairs_differ(&p2, &p0, "build vs refit"));
  DX_EXPECT_INT(dx_broad_create(0, &bp, NULL), DX_OK); /* 0 = OpenMP's count */
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p0, NULL), DX_OK);
  DX_EXPECT(!pairs_differ(&p1, &p0, "1 vs default threads"));
  dx_broad_destroy(bp);
  dx_pairs_free(&p0);
  dx_pairs_free(&p1);
  dx_pairs_free(&p2);
  set_free(&s);
}

/* ---- bad input ------------------------------------------------------------ */

DX_TEST(broad_bad_input_is_reported) {
  box_set s = random_set(10, 0, 0, 3);
  dx_boxes b = view(&s, 0);
  dx_pairs p = {0};
  dx_error e = {0};
  dx_broad *bp = NULL;
  DX_EXPECT_INT(dx_broad_create(2, &bp, &e), DX_OK);

  s.maxy[3] = NAN;
  DX_EXPECT_INT(dx_broad_ref(&b, &p, &e), DX_ERR_NUMERIC);
  DX_EXPECT_MSG(strstr(e.message, "box 3") && strstr(e.message, "maxy"), "message: %s", e.message);
  memset(&e, 0, sizeof e);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p, &e), DX_ERR_NUMERIC);
  DX_EXPECT_MSG(strstr(e.message, "box 3"), "message: %s", e.message);
  s.maxy[3] = s.miny[3] + 0.1;

  s.minx[7] = INFINITY;
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p, &e), DX_ERR_NUMERIC);
  s.minx[7] = 1e31;
  s.maxx[7] = 2e31;
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p, &e), DX_ERR_NUMERIC);
  DX_EXPECT_MSG(strstr(e.message, "box 7"), "message: %s", e.message);
  s.minx[7] = 0;
  s.maxx[7] = 0.5;

  s.minx[5] = s.maxx[5] + 1; /* inverted */
  DX_EXPECT_INT(dx_broad_ref(&b, &p, &e), DX_ERR_GEOMETRY);
  DX_EXPECT_MSG(strstr(e.message, "box 5") && strstr(e.message, "minx"), "message: %s", e.message);
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p, &e), DX_ERR_GEOMETRY);
  s.minx[5] = s.maxx[5] - 0.2;

  /* after the errors the same object still works */
  DX_EXPECT_INT(dx_broad_find(bp, &b, &p, &e), DX_OK);
  dx_pairs r = {0};
  DX_EXPECT_INT(dx_broad_ref(&b, &r, &e), DX_OK);
  DX_EXPECT(!pairs_differ(&p, &r, "after errors"));

  dx_broad *bad = (dx_broad *)&e; /* any value: create sets it to NULL on failure */
  DX_EXPECT_INT(dx_broad_create(-1, &bad, &e), DX_ERR_SCENE);
  DX_EXPECT(bad == NULL);
  DX_EXPECT_MSG(strstr(e.message, "threads"), "message: %s", e.message);

  dx_broad_destroy(bp);
  dx_pairs_free(&p);
  dx_pairs_free(&r);
  set_free(&s);
}
