/* Narrow phase: dx_narrow_ref and dx_narrow_fast against the reference
 * areas and chords of ../shared/bench/pairs-50k.txt (computed independently
 * by make_pairs.py), against each other at every SIMD level and thread
 * count, against analytic overlaps of hard cases, and against the defining
 * property of n and L: moving j by h along n changes the area by -L h. */
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "engine/input/pairs_io.h"
#include "harness.h"
#include "kernels/kernels.h"

/* ---- small polygon sets ---------------------------------------------- */
#define SET_POLYS 64
typedef struct pset {
  int np, nv;
  double x[SET_POLYS * DX_MAX_VERTS], y[SET_POLYS * DX_MAX_VERTS];
  int32_t begin[SET_POLYS], count[SET_POLYS];
} pset;

static int add_poly(pset *s, const double *x, const double *y, int n, double dx, double dy) {
  s->begin[s->np] = s->nv;
  s->count[s->np] = n;
  for (int v = 0; v < n; v++) {
    s->x[s->nv] = x[v] + dx;
    s->y[s->nv] = y[v] + dy;
    s->nv++;
  }
  return s->np++;
}

static int add_rect(pset *s, double x0, double y0, double x1, double y1) {
  double x[4] = {x0, x1, x1, x0}, y[4] = {y0, y0, y1, y1};
  return add_poly(s, x, y, 4, 0, 0);
}

/* regular n-gon of circumradius r centred at (cx, cy), first vertex at angle a0 */
static int add_ngon(pset *s, int n, double r, double cx, double cy, double a0) {
  double x[DX_MAX_VERTS], y[DX_MAX_VERTS];
  for (int v = 0; v < n; v++) {
    x[v] = cx + r * cos(a0 + 2 * M_PI * v / n);
    y[v] = cy + r * sin(a0 + 2 * M_PI * v / n);
  }
  return add_poly(s, x, y, n, 0, 0);
}

static dx_polys view(const pset *s) {
  dx_polys p = {s->x, s->y, s->begin, s->count};
  return p;
}

/* one pair's result */
typedef struct ov1 {
  double area, cx, cy, ax, ay, bx, by, chord, nx, ny;
} ov1;

static ov1 narrow1(const pset *s, int i, int j, int fast) {
  ov1 r;
  dx_overlap o = {&r.area, &r.cx, &r.cy, &r.ax, &r.ay, &r.bx, &r.by, &r.chord, &r.nx, &r.ny};
  dx_polys p = view(s);
  int32_t pi = i, pj = j;
  if (fast) dx_narrow_fast(&p, &pi, &pj, 1, &o);
  else dx_narrow_ref(&p, &pi, &pj, 1, &o);
  return r;
}

/* The invariants every result must satisfy; returns the number of broken ones. */
static int check_invariants(const ov1 *r, const char *what) {
  int bad = 0;
  const double *f = &r->area;
  for (int q = 0; q < 10; q++)
    if (!isfinite(f[q])) {
      dx_test_fail(__FILE__, __LINE__, "%s: field %d not finite", what, q);
      bad++;
    }
  if (r->area > 0) {
    double nn = hypot(r->nx, r->ny);
    if (!(fabs(nn - 1) < 1e-12)) bad++, dx_test_fail(__FILE__, __LINE__, "%s: |n| = %.17g", what, nn);
    if (!(r->chord > 0)) bad++, dx_test_fail(__FILE__, __LINE__, "%s: chord %g", what, r->chord);
    double L = hypot(r->bx - r->ax, r->by - r->ay);
    if (!(fabs(L - r->chord) <= 1e-12 * (1 + L)))
      bad++, dx_test_fail(__FILE__, __LINE__, "%s: chord %.17g but |b-a| %.17g", what, r->chord, L);
    double dot = (r->bx - r->ax) * r->nx + (r->by - r->ay) * r->ny;
    if (!(fabs(dot) <= 1e-12 * (1 + L)))
      bad++, dx_test_fail(__FILE__, __LINE__, "%s: n not perpendicular to the chord (%g)", what, dot);
  } else {
    for (int q = 0; q < 10; q++)
      if (f[q] != 0) {
        dx_test_fail(__FILE__, __LINE__, "%s: no overlap but field %d = %g", what, q, f[q]);
        bad++;
        break;
      }
  }
  return bad;
}

/* ---- comparison of two result arrays ---------------------------------- */
typedef struct ovbuf {
  size_t n;
  dx_overlap o;
} ovbuf;

static void ovbuf_init(ovbuf *b, size_t n) {
  b->n = n;
  dx_error err;
  if (dx_overlap_buf_alloc(&b->o, n, &err) != DX_OK) abort();
}

/* Number of pairs whose fields differ by more than rounding.  scale[k] is
 * a length of pair k (m): positions and chords get 1e-12 scale, the area
 * 1e-12 scale^2, the normal 1e-13 scale / chord (its rounding grows as the
 * chord shrinks).  The first mismatch is described in msg. */
static size_t compare_ov(const dx_overlap *a, const dx_overlap *b, size_t n, const double *scale,
                         char *msg, size_t msglen) {
  size_t bad = 0;
  static const char *names[10] = {"area", "cx", "cy", "ax", "ay", "bx", "by", "chord", "nx", "ny"};
  for (size_t k = 0; k < n; k++) {
    double s = scale[k];
    const double *fa[10] = {a->area, a->cx, a->cy, a->ax, a->ay, a->bx, a->by, a->chord, a->nx, a->ny};
    const double *fb[10] = {b->area, b->cx, b->cy, b->ax, b->ay, b->bx, b->by, b->chord, b->nx, b->ny};
    double L = fmax(a->chord[k], 1e-300);
    int pair_bad = 0;
    for (int q = 0; q < 10; q++) {
      double tol = q == 0 ? 1e-12 * s * s : q >= 8 ? 1e-13 * s / L + 1e-14 : 1e-12 * s;
      double d = fabs(fa[q][k] - fb[q][k]);
      if (!(d <= tol)) {
        if (!bad && !pair_bad && msg)
          snprintf(msg, msglen, "pair %zu: %s %.17g vs %.17g (|diff| %.3g > %.3g)", k, names[q],
                   fa[q][k], fb[q][k], d, tol);
        pair_bad = 1;
      }
    }
    bad += pair_bad;
  }
  return bad;
}

/* ---- (1) the reference file ------------------------------------------- */
static dx_pairs_file *load_50k(void) {
  const char *path = dx_test_shared("bench/pairs-50k.txt");
  if (!path) {
    printf("  note: ../shared/bench/pairs-50k.txt absent, skipped\n");
    return NULL;
  }
  dx_error err;
  dx_pairs_file *pf = NULL;
  dx_status st = dx_pairs_file_read(path, &pf, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  return st == DX_OK ? pf : NULL;
}

DX_TEST(file_area_and_chord_match_make_pairs) {
  dx_pairs_file *pf = load_50k();
  if (!pf) return;
  DX_EXPECT_INT(pf->count, 50000);
  dx_polys p = dx_pairs_file_polys(pf);
  for (int fast = 0; fast < 2; fast++) {
    ovbuf b;
    ovbuf_init(&b, pf->count);
    if (fast) dx_narrow_fast(&p, pf->pi, pf->pj, pf->count, &b.o);
    else dx_narrow_ref(&p, pf->pi, pf->pj, pf->count, &b.o);
    size_t bad_area = 0, bad_chord = 0, contained = 0, overlapping = 0, bad_inv = 0;
    for (size_t k = 0; k < pf->count; k++) {
      double A = pf->ref_area[k], C = pf->ref_chord[k];
      if (!(fabs(b.o.area[k] - A) <= fmax(1e-12, 1e-9 * A))) {
        if (!bad_area)
          dx_test_fail(__FILE__, __LINE__, "%s pair %zu: area %.17g, file %.17g",
                       fast ? "fast" : "ref", k, b.o.area[k], A);
        bad_area++;
      }
      if (A > 0) overlapping++;
      /* make_pairs.py: chord = the distance of the two crossing points (the
       * largest distance when there are more), 0 without crossings */
      if (C > 0 && !(fabs(b.o.chord[k] - C) <= fmax(1e-12, 1e-9 * C))) {
        if (!bad_chord)
          dx_test_fail(__FILE__, __LINE__, "%s pair %zu: chord %.17g, file %.17g",
                       fast ? "fast" : "ref", k, b.o.chord[k], C);
        bad_chord++;
      }
      if (C == 0 && A > 0) contained++; /* our fallback chord must be > 0 */
      ov1 r = {b.o.area[k], b.o.cx[k], b.o.cy[k], b.o.ax[k], b.o.ay[k],
               b.o.bx[k], b.o.by[k], b.o.chord[k], b.o.nx[k], b.o.ny[k]};
      if (bad_inv < 3) bad_inv += check_invariants(&r, fast ? "fast" : "ref");
    }
    DX_EXPECT_INT(bad_area, 0);
    DX_EXPECT_INT(bad_chord, 0);
    DX_EXPECT_INT(bad_inv, 0);
    DX_EXPECT(overlapping > 30000); /* the file is mostly contacts */
    printf("  %s: %zu overlapping pairs, %zu without crossings\n", fast ? "fast" : "ref",
           overlapping, contained);
    dx_overlap_buf_free(&b.o);
  }
  dx_pairs_file_destroy(pf);
}

/* ---- (2) fast vs reference on random pairs ----------------------------- */
static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double urand(void) { /* xorshift64*, uniform in [0, 1) */
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return (double)((rng_state * 2685821657736338717ull) >> 11) * 0x1.0p-53;
}

/* A random convex polygon: sorted random angles on an ellipse, radius size,
 * rotated by rot, centred at (cx, cy).  n in 3..nmax. */
static int random_poly(pset *s, int nmax, double size, double cx, double cy) {
  int n = 3 + (int)(urand() * (nmax - 2));
  double ang[DX_MAX_VERTS], x[DX_MAX_VERTS], y[DX_MAX_VERTS];
  for (int v = 0; v < n; v++) ang[v] = 2 * M_PI * (v + 0.15 + 0.7 * urand()) / n;
  double asp = 0.4 + 0.6 * urand(), rot = 2 * M_PI * urand();
  for (int v = 0; v < n; v++) {
    double lx = size * cos(ang[v]), ly = size * asp * sin(ang[v]);
    x[v] = cx + cos(rot) * lx - sin(rot) * ly;
    y[v] = cy + sin(rot) * lx + cos(rot) * ly;
  }
  return add_poly(s, x, y, n, 0, 0);
}

typedef struct rand_pairs {
  size_t n;
  double *x, *y, *scale;
  int32_t *begin, *count, *pi, *pj;
} rand_pairs;

/* n random pairs: sizes 0.01..1 m (ratios up to 100), centres at distances
 * from deep overlap to near miss, some far from the origin. */
static void make_random_pairs(rand_pairs *rp, size_t n) {
  rp->n = n;
  rp->x = malloc(2 * n * DX_MAX_VERTS * sizeof(double));
  rp->y = malloc(2 * n * DX_MAX_VERTS * sizeof(double));
  rp->scale = malloc(n * sizeof(double));
  rp->begin = malloc(2 * n * sizeof(int32_t));
  rp->count = malloc(2 * n * sizeof(int32_t));
  rp->pi = malloc(n * sizeof(int32_t));
  rp->pj = malloc(n * sizeof(int32_t));
  size_t nv = 0;
  for (size_t k = 0; k < n; k++) {
    pset s;
    s.np = s.nv = 0;
    double sa = pow(10, -2 + 2 * urand()), sb = pow(10, -2 + 2 * urand());
    double far = urand() < 0.1 ? 1e4 : 0;
    double ox = far * (urand() - 0.5), oy = far * (urand() - 0.5);
    double d = (sa + sb) * (0.2 + 0.9 * urand()), th = 2 * M_PI * urand();
    int nmax = urand() < 0.1 ? DX_MAX_VERTS : 12;
    random_poly(&s, nmax, sa, ox, oy);
    random_poly(&s, nmax, sb, ox + d * cos(th), oy + d * sin(th));
    for (int q = 0; q < 2; q++) {
      rp->begin[2 * k + q] = (int32_t)nv;
      rp->count[2 * k + q] = s.count[q];
      for (int v = 0; v < s.count[q]; v++, nv++) {
        rp->x[nv] = s.x[s.begin[q] + v];
        rp->y[nv] = s.y[s.begin[q] + v];
      }
    }
    rp->pi[k] = (int32_t)(2 * k);
    rp->pj[k] = (int32_t)(2 * k + 1);
    rp->scale[k] = (sa > sb ? sa : sb) + (far ? 1e4 : 0);
  }
}

static void free_random_pairs(rand_pairs *rp) {
  free(rp->x);
  free(rp->y);
  free(rp->scale);
  free(rp->begin);
  free(rp->count);
  free(rp->pi);
  free(rp->pj);
}

DX_TEST(fast_equals_ref_random_every_simd_and_threads) {
  rand_pairs rp;
  make_random_pairs(&rp, 20000);
  dx_polys p = {rp.x, rp.y, rp.begin, rp.count};
  ovbuf ref, fast, first;
  ovbuf_init(&ref, rp.n);
  ovbuf_init(&fast, rp.n);
  ovbuf_init(&first, rp.n);
  dx_narrow_ref(&p, rp.pi, rp.pj, rp.n, &ref.o);
  size_t overl = 0;
  for (size_t k = 0; k < rp.n; k++) overl += ref.o.area[k] > 0;
  DX_EXPECT(overl > rp.n / 4 && overl < rp.n); /* both kinds present */
  dx_simd_level saved = dx_simd_get();
  int runs = 0;
  for (int lvl = DX_SIMD_NONE; lvl <= (int)dx_simd_best(); lvl++) {
    dx_error err;
    DX_EXPECT(dx_simd_set((dx_simd_level)lvl, &err) == DX_OK);
    for (int t = 1; t <= 2; t++) {
      omp_set_num_threads(t);
      memset(fast.o.area, 0xff, 10 * rp.n * sizeof(double)); /* NaN: unwritten shows */
      dx_narrow_fast(&p, rp.pi, rp.pj, rp.n, &fast.o);
      char msg[256] = "";
      size_t bad = compare_ov(&fast.o, &ref.o, rp.n, rp.scale, msg, sizeof msg);
      DX_EXPECT_MSG(bad == 0, "simd %s, %d threads: %zu pairs differ; %s",
                    dx_simd_name((dx_simd_level)lvl), t, bad, msg);
      /* and bitwise the same for any thread count and SIMD level */
      if (!runs) memcpy(first.o.area, fast.o.area, 10 * rp.n * sizeof(double));
      else
        DX_EXPECT_MSG(!memcmp(first.o.area, fast.o.area, 10 * rp.n * sizeof(double)),
                      "simd %s, %d threads: not bitwise equal to the first run",
                      dx_simd_name((dx_simd_level)lvl), t);
      runs++;
    }
  }
  printf("  %d SIMD x thread configurations, %zu of %zu pairs overlap\n", runs, overl, rp.n);
  dx_simd_set(saved, NULL);
  omp_set_num_threads(2);
  dx_overlap_buf_free(&ref.o);
  dx_overlap_buf_free(&fast.o);
  dx_overlap_buf_free(&first.o);
  free_random_pairs(&rp);
}

/* A pair's result must not depend on the batch it comes in: the step
 * pipeline calls the kernel with anything from a few pairs (serial, below
 * the OpenMP threshold) to many thousands (threaded).  The same pairs in
 * one call of 20000 (2 threads) and in calls of 1, 7 and 37 pairs: bitwise
 * equal, at every SIMD level. */
DX_TEST(fast_result_independent_of_batch_size) {
  /* leave the generator as found: the next test picks its pair from it */
  const uint64_t rng_saved = rng_state;
  rand_pairs rp;
  make_random_pairs(&rp, 20000);
  rng_state = rng_saved;
  dx_polys p = {rp.x, rp.y, rp.begin, rp.count};
  ovbuf whole, parts;
  ovbuf_init(&whole, rp.n);
  ovbuf_init(&parts, rp.n);
  dx_simd_level saved = dx_simd_get();
  omp_set_num_threads(2);
  for (int lvl = DX_SIMD_NONE; lvl <= (int)dx_simd_best(); lvl++) {
    dx_error err;
    DX_EXPECT(dx_simd_set((dx_simd_level)lvl, &err) == DX_OK);
    dx_narrow_fast(&p, rp.pi, rp.pj, rp.n, &whole.o);
    const size_t sizes[3] = {1, 7, 37};
    for (int q = 0; q < 3; q++) {
      memset(parts.o.area, 0xff, 10 * rp.n * sizeof(double));
      for (size_t k = 0; k < rp.n; k += sizes[q]) {
        size_t m = rp.n - k < sizes[q] ? rp.n - k : sizes[q];
        dx_overlap o = {parts.o.area + k, parts.o.cx + k, parts.o.cy + k, parts.o.ax + k,
                        parts.o.ay + k, parts.o.bx + k, parts.o.by + k, parts.o.chord + k,
                        parts.o.nx + k, parts.o.ny + k};
        dx_narrow_fast(&p, rp.pi + k, rp.pj + k, m, &o);
      }
      DX_EXPECT_MSG(!memcmp(whole.o.area, parts.o.area, 10 * rp.n * sizeof(double)),
                    "simd %s: batches of %zu differ from one batch of %zu",
                    dx_simd_name((dx_simd_level)lvl), sizes[q], rp.n);
    }
    /* the check sees a one-ulp change */
    parts.o.cx[rp.n / 2] = nextafter(parts.o.cx[rp.n / 2], INFINITY);
    DX_EXPECT(memcmp(whole.o.area, parts.o.area, 10 * rp.n * sizeof(double)) != 0);
  }
  dx_simd_set(saved, NULL);
  dx_overlap_buf_free(&whole.o);
  dx_overlap_buf_free(&parts.o);
  free_random_pairs(&rp);
}

/* ---- (3) the comparison can fail ----------------------------------------- */
DX_TEST(comparison_detects_a_perturbed_output) {
  rand_pairs rp;
  make_random_pairs(&rp, 2000);
  dx_polys p = {rp.x, rp.y, rp.begin, rp.count};
  ovbuf a, b;
  ovbuf_init(&a, rp.n);
  ovbuf_init(&b, rp.n);
  dx_narrow_ref(&p, rp.pi, rp.pj, rp.n, &a.o);
  dx_narrow_fast(&p, rp.pi, rp.pj, rp.n, &b.o);
  DX_EXPECT_INT(compare_ov(&a.o, &b.o, rp.n, rp.scale, NULL, 0), 0);
  size_t k = 0;
  while (k < rp.n && !(a.o.area[k] > 0)) k++;
  DX_EXPECT(k < rp.n);
  double *fields[4] = {b.o.area, b.o.cx, b.o.ny, b.o.by};
  for (int q = 0; q < 4; q++) {
    double keep = fields[q][k];
    fields[q][k] = keep * (1 + 1e-9) + 1e-9 * rp.scale[k];
    char msg[256] = "";
    DX_EXPECT_INT(compare_ov(&a.o, &b.o, rp.n, rp.scale, msg, sizeof msg), 1);
    DX_EXPECT(strstr(msg, "pair") != NULL);
    fields[q][k] = keep;
  }
  /* polygon j of that pair moved by 1e-6 of its size: the kernels see it */
  for (int v = 0; v < rp.count[rp.pj[k]]; v++) rp.x[rp.begin[rp.pj[k]] + v] += 1e-6 * rp.scale[k];
  dx_narrow_fast(&p, rp.pi, rp.pj, rp.n, &b.o);
  DX_EXPECT_INT(compare_ov(&a.o, &b.o, rp.n, rp.scale, NULL, 0), 1);
  dx_overlap_buf_free(&a.o);
  dx_overlap_buf_free(&b.o);
  free_random_pairs(&rp);
}

/* ---- (4) hard cases --------------------------------------------------- */
/* both kernels on (i, j), invariants checked, must agree */
static ov1 both(const pset *s, int i, int j, const char *what) {
  ov1 r = narrow1(s, i, j, 0), f = narrow1(s, i, j, 1);
  check_invariants(&r, what);
  check_invariants(&f, what);
  const double *a = &r.area, *b = &f.area;
  for (int q = 0; q < 10; q++)
    DX_EXPECT_MSG(fabs(a[q] - b[q]) <= 1e-12 * (1 + fabs(a[q])), "%s: field %d ref %.17g fast %.17g",
                  what, q, a[q], b[q]);
  return r;
}

DX_TEST(hard_shifted_unit_squares) {
  const double ds[] = {0.0, 0.3, 0.5, 0.9, 0.999999, 1 - 1e-9};
  for (size_t q = 0; q < sizeof ds / sizeof ds[0]; q++) {
    double d = ds[q];
    pset s = {0};
    int i = add_rect(&s, 0, 0, 1, 1), j = add_rect(&s, d, 0, 1 + d, 1);
    ov1 r = both(&s, i, j, "shifted squares");
    DX_EXPECT_REL(r.area, 1 - d, 1e-9);
    if (d > 0) { /* coincident top and bottom edges: chord along j's left edge */
      DX_EXPECT_NEAR(r.chord, 1, 1e-12);
      DX_EXPECT_NEAR(r.nx, 1, 1e-12);
      DX_EXPECT_NEAR(r.ny, 0, 1e-12);
      DX_EXPECT_REL(r.cx, 0.5 * (1 + d), 1e-9);
      DX_EXPECT_NEAR(r.cy, 0.5, 1e-12);
    }
  }
  /* along y the normal turns with it */
  pset s = {0};
  int i = add_rect(&s, 0, 0, 1, 1), j = add_rect(&s, 0, 0.25, 1, 1.25);
  ov1 r = both(&s, i, j, "shifted up");
  DX_EXPECT_NEAR(r.area, 0.75, 1e-12);
  DX_EXPECT_NEAR(r.ny, 1, 1e-12);
}

DX_TEST(hard_touching_gives_zero) {
  pset s = {0};
  int sq = add_rect(&s, 0, 0, 1, 1);
  int right = add_rect(&s, 1, 0, 2, 1);       /* edge on edge */
  int corner = add_rect(&s, 1, 1, 2, 2);      /* vertex on vertex */
  int beyond = add_rect(&s, 1 + 1e-12, 0.2, 2, 0.8);
  double tx[3] = {1, 2, 2}, ty[3] = {0.5, 0, 1}; /* triangle tip on the edge */
  int tip = add_poly(&s, tx, ty, 3, 0, 0);
  int diamond = add_ngon(&s, 4, 0.5, 1.5, 0.5, M_PI); /* its left vertex at (1, 0.5) */
  const int others[] = {right, corner, beyond, tip, diamond};
  for (int q = 0; q < 5; q++) {
    ov1 a = both(&s, sq, others[q], "touching");
    ov1 b = both(&s, others[q], sq, "touching, swapped");
    DX_EXPECT_MSG(a.area <= 1e-15 && b.area <= 1e-15, "touching case %d: areas %g %g", q, a.area,
                  b.area);
  }
}

DX_TEST(hard_containment) {
  pset s = {0};
  int big = add_rect(&s, 0, 0, 1, 1);
  int small = add_rect(&s, 0.05, 0.3, 0.25, 0.5); /* closest to big's left edge */
  ov1 a = both(&s, big, small, "small inside big");
  DX_EXPECT_REL(a.area, 0.04, 1e-12);
  DX_EXPECT_NEAR(a.cx, 0.15, 1e-12);
  DX_EXPECT_NEAR(a.cy, 0.4, 1e-12);
  /* j inside i: the outward normal of the edge of i j would leave by */
  DX_EXPECT_NEAR(a.nx, -1, 1e-12);
  DX_EXPECT_NEAR(a.ny, 0, 1e-12);
  DX_EXPECT_NEAR(a.chord, 0.2, 1e-12); /* extent of the overlap across n */
  ov1 b = both(&s, small, big, "big around small");
  DX_EXPECT_REL(b.area, 0.04, 1e-12);
  DX_EXPECT_NEAR(b.nx, 1, 1e-12); /* from i (small) into j: away from the near edge */
  DX_EXPECT_NEAR(b.chord, 0.2, 1e-12);
  /* continuity of n at the containment boundary: small square poking 1e-9
   * out through big's left edge has nearly the containment normal */
  int poke = add_rect(&s, -1e-9, 0.3, 0.2 - 1e-9, 0.5);
  ov1 c = both(&s, big, poke, "poking out");
  DX_EXPECT_NEAR(c.nx, a.nx, 1e-9);
  DX_EXPECT_NEAR(c.ny, a.ny, 1e-9);
  DX_EXPECT_REL(c.area, 0.04 - 0.2e-9, 1e-9);
}

DX_TEST(hard_vertex_on_vertex_and_corners) {
  pset s = {0};
  int i = add_rect(&s, 0, 0, 1, 1), j = add_rect(&s, 0.5, 0.5, 1.5, 1.5);
  ov1 r = both(&s, i, j, "corner overlap");
  DX_EXPECT_NEAR(r.area, 0.25, 1e-12);
  DX_EXPECT_NEAR(r.chord, M_SQRT1_2, 1e-12);
  DX_EXPECT_NEAR(r.nx, M_SQRT1_2, 1e-12);
  DX_EXPECT_NEAR(r.ny, M_SQRT1_2, 1e-12);
  DX_EXPECT_NEAR(0.5 * (r.ax + r.bx), 0.75, 1e-12);
  DX_EXPECT_NEAR(0.5 * (r.ay + r.by), 0.75, 1e-12);
  /* a diamond whose left vertex sits exactly on the square's corner (1, 1)
   * while overlapping: the diamond centred (1.4, 1) with radius 0.4 */
  int d = add_ngon(&s, 4, 0.4, 1.4, 1.0, M_PI);
  ov1 v = both(&s, i, d, "vertex on vertex");
  DX_EXPECT_NEAR(v.area, 0, 1e-15); /* only the corner point is shared */
  int d2 = add_ngon(&s, 4, 0.4, 1.3, 1.0, M_PI); /* vertex 0.1 inside, on y = 1 */
  ov1 w = both(&s, i, d2, "vertex on edge line");
  DX_EXPECT_NEAR(w.area, 0.5 * 0.1 * 0.1, 1e-12); /* the lower half of a 0.1 diamond tip */
  /* a square and the same square turned 45 degrees: 8 crossings */
  int sq = add_ngon(&s, 4, 1, 0, 0, M_PI / 4), oct = add_ngon(&s, 4, 1, 1e-3, 0, 0);
  ov1 e = both(&s, sq, oct, "8 crossings");
  /* unshifted, the overlap is the regular octagon of inradius 1/sqrt(2):
   * area 8 tan(pi/8) / 2; a 1e-3 shift changes it by O(1e-6) */
  DX_EXPECT_REL(e.area, 4 * tan(M_PI / 8), 1e-5);
  DX_EXPECT(e.nx > 0); /* j is shifted by +x */
}

/* area and normal through degenerate poses, pose changed by 1e-9 m */
DX_TEST(hard_continuity_through_degenerate_poses) {
  const double eps = 1e-9, delta = 0.01;
  /* (a) coincident bottom edges sliding past each other: the area is
   * continuous; n has a documented O(delta) kink (the gradient of the true
   * area is discontinuous there) */
  ov1 r[3];
  for (int q = 0; q < 3; q++) {
    pset s = {0};
    double y0 = (q - 1) * eps;
    int i = add_rect(&s, 0, 0, 1, 1), j = add_rect(&s, 1 - delta, y0, 2 - delta, 1 + y0);
    r[q] = both(&s, i, j, "coincident edges");
  }
  for (int q = 0; q < 2; q++) {
    DX_EXPECT_NEAR(r[q].area, r[q + 1].area, 2 * delta * eps);
    DX_EXPECT_NEAR(r[q].nx, r[q + 1].nx, 3 * delta * delta);
    DX_EXPECT_NEAR(r[q].ny, r[q + 1].ny, 3 * delta);
  }
  /* (b) a corner of i crossing an edge line of a tilted j, and (c) a vertex
   * of j passing exactly through a vertex of i: the area gradient is
   * continuous there, so n must be too */
  for (int c = 0; c < 2; c++) {
    for (int q = 0; q < 3; q++) {
      pset s = {0};
      double t = (q - 1) * eps;
      int i = add_rect(&s, 0, 0, 1, 1), j;
      double x[4], y[4];
      if (c == 0) { /* tilted unit square whose top edge line contains (1, 1 + t) */
        double a = 0.2, cx = 1.3;
        for (int v = 0; v < 4; v++) {
          double lx = (v == 1 || v == 2) ? 0.5 : -0.5, ly = v >= 2 ? 0.5 : -0.5;
          x[v] = lx * cos(a) - ly * sin(a);
          y[v] = lx * sin(a) + ly * cos(a);
        }
        double ex = x[2] - x[3], ey = y[2] - y[3];
        double cy = 1 + t - y[3] - (1 - cx - x[3]) * ey / ex;
        j = add_poly(&s, x, y, 4, cx, cy);
      } else { /* square of side 0.6 turned 0.4 rad, its vertex 2 at (1, 1 + t) */
        const double lx[4] = {-0.6, 0, 0, -0.6}, ly[4] = {-0.6, -0.6, 0, 0}, a = 0.4;
        for (int v = 0; v < 4; v++) {
          x[v] = lx[v] * cos(a) - ly[v] * sin(a);
          y[v] = lx[v] * sin(a) + ly[v] * cos(a);
        }
        j = add_poly(&s, x, y, 4, 1, 1 + t);
      }
      r[q] = both(&s, i, j, c == 0 ? "corner through edge line" : "vertex through vertex");
      DX_EXPECT(r[q].area > 0);
    }
    for (int q = 0; q < 2; q++) {
      DX_EXPECT_NEAR(r[q].area, r[q + 1].area, 1e-8);
      DX_EXPECT_NEAR(r[q].nx, r[q + 1].nx, 1e-6);
      DX_EXPECT_NEAR(r[q].ny, r[q + 1].ny, 1e-6);
      DX_EXPECT_NEAR(r[q].chord, r[q + 1].chord, 1e-6);
    }
  }
}

DX_TEST(hard_thin_sliver) {
  const double depths[] = {1e-6, 1e-9, 1e-11};
  for (int q = 0; q < 3; q++) {
    pset s = {0};
    double d = depths[q];
    int i = add_rect(&s, 0, 0, 1, 1), j = add_ngon(&s, 3, 1, 1 - d + 1, 0.5, M_PI);
    /* j: triangle with a vertex pointing -x at x = 1 - d: a tip of depth d */
    ov1 r = both(&s, i, j, "sliver");
    /* tip of an equilateral triangle (60 degrees): area = d^2 tan(30) */
    /* the depth itself is known to ~1e-16 m (coordinates of order 1 m) */
    double rel = 1e-6 + 4e-16 / d;
    DX_EXPECT_REL(r.area, d * d * tan(M_PI / 6), 2 * rel);
    DX_EXPECT_NEAR(r.nx, 1, 1e-9);
    DX_EXPECT_REL(r.chord, 2 * d * tan(M_PI / 6), rel);
  }
}

DX_TEST(hard_size_ratio_1000_and_far_from_origin) {
  const double far[2] = {0, 1e4};
  double base_area[2] = {0, 0};
  for (int f = 0; f < 2; f++) {
    double o = far[f];
    pset s = {0};
    int big = add_rect(&s, o, o, o + 1000, o + 1000);
    int small = add_rect(&s, o + 999.5, o + 500, o + 1000.5, o + 501);
    int dia = add_ngon(&s, 4, 0.7, o + 1000, o + 300, 0.0); /* centred on the edge */
    ov1 a = both(&s, big, small, "1000x");
    DX_EXPECT_REL(a.area, 0.5, 1e-9);
    DX_EXPECT_NEAR(a.nx, 1, 1e-9);
    DX_EXPECT_NEAR(a.chord, 1, 1e-9);
    ov1 b = both(&s, small, big, "1000x swapped");
    DX_EXPECT_REL(b.area, 0.5, 1e-9);
    DX_EXPECT_NEAR(b.nx, -1, 1e-9);
    ov1 c = both(&s, big, dia, "diamond on the edge");
    DX_EXPECT_REL(c.area, 0.49, 1e-9); /* half of 2 r^2 */
    DX_EXPECT_REL(c.chord, 1.4, 1e-9);
    /* random pair, same relative pose at the origin and at 1e4 m */
    rng_state = 12345;
    pset t = {0};
    random_poly(&t, 9, 0.4, o, o);
    random_poly(&t, 9, 0.3, o + 0.3, o + 0.1);
    ov1 d = both(&t, 0, 1, "random far");
    if (f == 0) base_area[0] = d.area, base_area[1] = d.nx;
    else {
      DX_EXPECT(base_area[0] > 0);
      DX_EXPECT_REL(d.area, base_area[0], 1e-9);
      DX_EXPECT_NEAR(d.nx, base_area[1], 1e-6);
    }
  }
}

/* The 8-lane kernel (both polygons <= 8 vertices) by vertex count and
 * numbering: every (ni, nj) in 3..8 x 3..8, every choice of vertex 0 of
 * either polygon (so that the runs of the overlap boundary wrap past vertex
 * 0 at every place, and the padded lanes change), in three poses: a shallow
 * contact with both runs, a vertex of j poking into an edge of i (i's run
 * empty) and the reverse (j's run empty).  At every SIMD level: within
 * rounding of the reference, and bitwise the same across levels. */
static int add_ngon_rot(pset *s, int n, double r, double cx, double cy, double a0, int rot) {
  double x[DX_MAX_VERTS], y[DX_MAX_VERTS];
  for (int v = 0; v < n; v++) {
    int u = (v + rot) % n; /* vertex v of the polygon is corner u */
    x[v] = cx + r * cos(a0 + 2 * M_PI * u / n);
    y[v] = cy + r * sin(a0 + 2 * M_PI * u / n);
  }
  return add_poly(s, x, y, n, 0, 0);
}

DX_TEST(fast8_every_vertex_count_and_numbering) {
  /* pose q: j's centre at distance d along angle th from i's (both radius
   * 1); i's vertex 0 at angle ai, j's at aj.  q = 1: j's corner (angle pi
   * from its centre) points at i's edge midpoint; q = 2: the reverse. */
  enum { MAXP = 3 * 6 * 6 * 8 * 8 };
  static double x[2 * MAXP * 8], y[2 * MAXP * 8], scale[MAXP];
  static int32_t begin[2 * MAXP], count[2 * MAXP], pi[MAXP], pj[MAXP];
  size_t np = 0, nv = 0;
  for (int q = 0; q < 3; q++)
    for (int ni = 3; ni <= 8; ni++)
      for (int nj = 3; nj <= 8; nj++)
        for (int ri = 0; ri < ni; ri++)
          for (int rj = 0; rj < nj; rj++) {
            pset s = {0};
            double ai, aj, d;
            if (q == 0) { /* shallow, generic angles */
              ai = 0.3, aj = 1.1, d = 1.7;
            } else if (q == 1) { /* j's corner 0.05 deep into i's edge at angle pi/ni */
              ai = 0, aj = M_PI / ni + M_PI, d = cos(M_PI / ni) + 1 - 0.05;
            } else { /* i's corner into j's edge */
              ai = M_PI / nj, aj = M_PI, d = cos(M_PI / nj) + 1 - 0.05;
            }
            double th = q == 1 ? M_PI / ni : q == 2 ? M_PI / nj : 0.2;
            if (q == 2) { /* i's corner (angle th) faces j's edge (midpoint at th + pi) */
              ai = M_PI / nj, aj = M_PI, th = M_PI / nj;
            }
            add_ngon_rot(&s, ni, 1.0, 0, 0, ai, ri);
            add_ngon_rot(&s, nj, 1.0, d * cos(th), d * sin(th), aj, rj);
            for (int k = 0; k < 2; k++) {
              begin[2 * np + k] = (int32_t)nv;
              count[2 * np + k] = s.count[k];
              for (int v = 0; v < s.count[k]; v++, nv++) {
                x[nv] = s.x[s.begin[k] + v];
                y[nv] = s.y[s.begin[k] + v];
              }
            }
            pi[np] = (int32_t)(2 * np);
            pj[np] = (int32_t)(2 * np + 1);
            scale[np] = 1;
            np++;
          }
  dx_polys p = {x, y, begin, count};
  ovbuf ref, fast, first;
  ovbuf_init(&ref, np);
  ovbuf_init(&fast, np);
  ovbuf_init(&first, np);
  dx_narrow_ref(&p, pi, pj, np, &ref.o);
  size_t overl = 0;
  for (size_t k = 0; k < np; k++) overl += ref.o.area[k] > 0;
  DX_EXPECT_INT(overl, np); /* every pose overlaps */
  dx_simd_level saved = dx_simd_get();
  for (int lvl = DX_SIMD_NONE; lvl <= (int)dx_simd_best(); lvl++) {
    DX_EXPECT(dx_simd_set((dx_simd_level)lvl, NULL) == DX_OK);
    memset(fast.o.area, 0xff, 10 * np * sizeof(double));
    dx_narrow_fast(&p, pi, pj, np, &fast.o);
    char msg[256] = "";
    size_t bad = compare_ov(&fast.o, &ref.o, np, scale, msg, sizeof msg);
    DX_EXPECT_MSG(bad == 0, "simd %s: %zu of %zu pairs differ; %s",
                  dx_simd_name((dx_simd_level)lvl), bad, np, msg);
    if (lvl == DX_SIMD_NONE) memcpy(first.o.area, fast.o.area, 10 * np * sizeof(double));
    else
      DX_EXPECT_MSG(!memcmp(first.o.area, fast.o.area, 10 * np * sizeof(double)),
                    "simd %s: not bitwise equal to the base build",
                    dx_simd_name((dx_simd_level)lvl));
  }
  /* the poke poses against the analytic tip: a corner of interior angle
   * pi (1 - 2/n) pushed 0.05 deep through a straight edge cuts a triangle
   * of height h = 0.05 and base 2 h tan(half angle); the corner is vertex
   * (n/2 - rot) mod n of the poking polygon, any numbering gives the same */
  size_t k = 0, bad_tip = 0;
  for (int q = 0; q < 3; q++)
    for (int ni = 3; ni <= 8; ni++)
      for (int nj = 3; nj <= 8; nj++)
        for (int r = 0; r < ni * nj; r++, k++) {
          if (q == 0) continue;
          int n = q == 1 ? nj : ni;
          double half = M_PI / 2 * (1 - 2.0 / n), h = 0.05;
          double A = h * h * tan(half);
          if (!(fabs(fast.o.area[k] - A) <= 1e-12) ||
              !(fabs(fast.o.chord[k] - 2 * h * tan(half)) <= 1e-12)) {
            if (!bad_tip)
              dx_test_fail(__FILE__, __LINE__,
                           "pose %d, %d x %d: area %.17g (tip %.17g), chord %.17g", q, ni, nj,
                           fast.o.area[k], A, fast.o.chord[k]);
            bad_tip++;
          }
        }
  DX_EXPECT_INT(bad_tip, 0);
  printf("  %zu pairs (3..8 x 3..8 vertices, every numbering, 3 poses)\n", np);
  dx_simd_set(saved, NULL);
  dx_overlap_buf_free(&ref.o);
  dx_overlap_buf_free(&fast.o);
  dx_overlap_buf_free(&first.o);
}

/* ---- (5) orientation and magnitude of n L ------------------------------ */
/* Moving j by h along n reduces the area by L h (the energy law's
 * identity dA/dx_j = -L n), and moving it along the chord changes nothing
 * to first order.  Central differences on random overlapping pairs. */
DX_TEST(normal_is_minus_area_gradient) {
  rng_state = 777;
  int tested = 0, fails = 0, multi_n = 0;
  for (int trial = 0; trial < 400 && fails < 5; trial++) {
    pset s = {0};
    double sa = 0.2 + urand(), sb = 0.2 + urand();
    random_poly(&s, 10, sa, 0, 0);
    double th = 2 * M_PI * urand(), d = (sa + sb) * (0.6 + 0.4 * urand());
    random_poly(&s, 10, sb, d * cos(th), d * sin(th));
    double pa[2] = {0, 0}; /* polygon areas: containment has dA/dx = 0 */
    for (int q = 0; q < 2; q++)
      for (int v = 0; v < s.count[q]; v++) {
        int b = s.begin[q], v1 = (v + 1) % s.count[q];
        pa[q] += 0.5 * (s.x[b + v] * s.y[b + v1] - s.x[b + v1] * s.y[b + v]);
      }
    for (int fast = 0; fast < 2; fast++) {
      ov1 r = narrow1(&s, 0, 1, fast);
      if (!(r.area > 1e-6)) continue;
      if (fabs(r.area - pa[0]) < 1e-9 || fabs(r.area - pa[1]) < 1e-9) continue;
      double h = 1e-6;
      double dirs[2][2] = {{r.nx, r.ny}, {r.ny, -r.nx}};
      double dA[2];
      for (int q = 0; q < 2; q++) {
        pset p = s, m = s;
        for (int v = 0; v < s.count[1]; v++) {
          p.x[s.begin[1] + v] += h * dirs[q][0];
          p.y[s.begin[1] + v] += h * dirs[q][1];
          m.x[s.begin[1] + v] -= h * dirs[q][0];
          m.y[s.begin[1] + v] -= h * dirs[q][1];
        }
        dA[q] = (narrow1(&p, 0, 1, fast).area - narrow1(&m, 0, 1, fast).area) / (2 * h);
      }
      int ok = fabs(dA[0] + r.chord) <= 1e-4 * r.chord && fabs(dA[1]) <= 1e-4 * r.chord;
      /* pairs with more than two crossings use a chord that is not the
       * gradient's length: only the sign is promised there */
      int multi = !ok && dA[0] < 0;
      multi_n += multi;
      if (!ok && !multi) {
        fails++;
        dx_test_fail(__FILE__, __LINE__,
                     "trial %d %s: dA/dh along n %.9g (expected -L = %.9g), along t %.3g", trial,
                     fast ? "fast" : "ref", dA[0], -r.chord, dA[1]);
      }
      tested += ok;
    }
  }
  DX_EXPECT(tested > 300);
  DX_EXPECT(multi_n < tested / 10);
  printf("  %d pairs with dA/dx_j = -L n to 1e-4, %d with more crossings (sign only)\n", tested,
         multi_n);
}

/* ---- (6) the memory: dx_narrow_cached_* against the full kernel -------- */
/* Moves every polygon of (x, y) by a random rigid motion: a rotation by up
 * to rot rad about its vertex centroid and a translation by up to shift
 * times its size (the largest centroid-vertex distance), as a DEM step
 * moves a particle. */
static void move_polys(double *x, double *y, const int32_t *begin, const int32_t *count,
                       size_t npoly, double rot, double shift) {
  for (size_t p = 0; p < npoly; p++) {
    const int32_t b = begin[p], n = count[p];
    double cx = 0, cy = 0, r = 0;
    for (int v = 0; v < n; v++) cx += x[b + v] / n, cy += y[b + v] / n;
    for (int v = 0; v < n; v++) r = fmax(r, hypot(x[b + v] - cx, y[b + v] - cy));
    const double th = rot * (2 * urand() - 1), c = cos(th), s = sin(th);
    const double dx = shift * r * (2 * urand() - 1), dy = shift * r * (2 * urand() - 1);
    for (int v = 0; v < n; v++) {
      const double ux = x[b + v] - cx, uy = y[b + v] - cy;
      x[b + v] = cx + dx + c * ux - s * uy;
      y[b + v] = cy + dy + s * ux + c * uy;
    }
  }
}

/* A set of pairs stepped with the memory: the full kernel's outputs (full),
 * the cached fast kernel's at each SIMD level and the reference's, each
 * with its own keys. */
typedef struct stepper {
  size_t n, npoly;
  double *x, *y;
  const int32_t *begin, *count, *pi, *pj;
  ovbuf full, cached;
  dx_narrow_key *kref, *kfast[DX_SIMD_AVX512 + 1];
} stepper;

static void stepper_init(stepper *s, size_t n, size_t npoly, size_t nv, const double *x,
                         const double *y, const int32_t *begin, const int32_t *count,
                         const int32_t *pi, const int32_t *pj) {
  s->n = n, s->npoly = npoly;
  s->x = malloc(nv * sizeof(double)), s->y = malloc(nv * sizeof(double));
  memcpy(s->x, x, nv * sizeof(double)), memcpy(s->y, y, nv * sizeof(double));
  s->begin = begin, s->count = count, s->pi = pi, s->pj = pj;
  ovbuf_init(&s->full, n);
  ovbuf_init(&s->cached, n);
  s->kref = calloc(n, sizeof(dx_narrow_key));
  for (int l = 0; l <= DX_SIMD_AVX512; l++) s->kfast[l] = calloc(n, sizeof(dx_narrow_key));
}

static void stepper_free(stepper *s) {
  free(s->x), free(s->y), free(s->kref);
  for (int l = 0; l <= DX_SIMD_AVX512; l++) free(s->kfast[l]);
  dx_overlap_buf_free(&s->full.o);
  dx_overlap_buf_free(&s->cached.o);
}

/* One step on the current coordinates: every cached run bitwise equal to
 * the full kernel, every SIMD level's keys equal to the reference's.
 * Returns the reference's hits; *bad counts the runs that differed. */
static size_t stepper_check(stepper *s, int threads, const char *what, int step, int *bad) {
  dx_polys p = {s->x, s->y, s->begin, s->count};
  const size_t bytes = 10 * s->n * sizeof(double);
  omp_set_num_threads(threads);
  dx_narrow_fast(&p, s->pi, s->pj, s->n, &s->full.o);
  memset(s->cached.o.area, 0xff, bytes); /* NaN: an unwritten slot shows */
  const size_t hits = dx_narrow_cached_ref(&p, s->pi, s->pj, s->n, s->kref, &s->cached.o);
  if (memcmp(s->full.o.area, s->cached.o.area, bytes)) {
    ++*bad;
    dx_test_fail(__FILE__, __LINE__, "%s step %d: the reference with memory differs", what, step);
  }
  dx_simd_level saved = dx_simd_get();
  for (int lvl = DX_SIMD_NONE; lvl <= (int)dx_simd_best(); lvl++) {
    DX_EXPECT(dx_simd_set((dx_simd_level)lvl, NULL) == DX_OK);
    memset(s->cached.o.area, 0xff, bytes);
    const size_t h = dx_narrow_cached_fast(&p, s->pi, s->pj, s->n, s->kfast[lvl], &s->cached.o);
    if (memcmp(s->full.o.area, s->cached.o.area, bytes) || h != hits ||
        memcmp(s->kfast[lvl], s->kref, s->n * sizeof(dx_narrow_key))) {
      ++*bad;
      dx_test_fail(__FILE__, __LINE__,
                   "%s step %d, simd %s, %d threads: cached outputs, hits (%zu vs %zu) or keys "
                   "differ from the full kernel's and the reference's",
                   what, step, dx_simd_name((dx_simd_level)lvl), threads, h, hits);
    }
  }
  dx_simd_set(saved, NULL);
  return hits;
}

/* Every pair of the shared file, 6 steps of small rigid motions (1e-3 rad,
 * 1e-3 of the size: a DEM step moves a particle far less), 1 and 2
 * threads: bitwise the full kernel, and most keys hit. */
DX_TEST(cached_equals_full_on_shared_pairs_small_motions) {
  dx_pairs_file *pf = load_50k();
  if (!pf) return;
  const size_t npoly = 2 * pf->count;
  const size_t nv = (size_t)(pf->begin[npoly - 1] + pf->nverts[npoly - 1]);
  rng_state = 4242;
  for (int threads = 1; threads <= 2; threads++) {
    stepper s;
    stepper_init(&s, pf->count, npoly, nv, pf->x, pf->y, pf->begin, pf->nverts, pf->pi, pf->pj);
    int bad = 0;
    size_t hits = 0, total = 0;
    for (int step = 0; step < 6 && bad < 3; step++) {
      size_t h = stepper_check(&s, threads, "pairs-50k", step, &bad);
      if (step == 0) DX_EXPECT_INT(h, 0); /* nothing learned yet */
      else hits += h, total += s.n;
      move_polys(s.x, s.y, s.begin, s.count, npoly, 1e-3, 1e-3);
    }
    DX_EXPECT_INT(bad, 0);
    printf("  %d thread(s): 5 warm steps of %zu pairs, %.1f %% hits\n", threads, s.n,
           100.0 * (double)hits / (double)total);
    DX_EXPECT(hits > total * 8 / 10);
    stepper_free(&s);
  }
  omp_set_num_threads(2);
  dx_pairs_file_destroy(pf);
}

/* The random pairs (up to 32 vertices: no memory there; 1e4 m from the
 * origin; deep overlaps to near misses) under small motions, then a large
 * one that changes the crossing edges of most pairs: the checks must fail
 * there (far fewer hits, keys rewritten) and the bits still match; then
 * garbage keys, which only cost the full kernel. */
DX_TEST(cached_stale_and_garbage_keys_fall_back) {
  rand_pairs rp;
  make_random_pairs(&rp, 20000);
  size_t nv = (size_t)(rp.begin[2 * rp.n - 1] + rp.count[2 * rp.n - 1]);
  stepper s;
  stepper_init(&s, rp.n, 2 * rp.n, nv, rp.x, rp.y, rp.begin, rp.count, rp.pi, rp.pj);
  int bad = 0;
  size_t warm = 0, small = 0; /* pairs with a memory: both polygons of <= 8 vertices */
  for (size_t k = 0; k < rp.n; k++) small += rp.count[rp.pi[k]] <= 8 && rp.count[rp.pj[k]] <= 8;
  for (int step = 0; step < 4; step++) {
    size_t h = stepper_check(&s, 2, "random", step, &bad);
    if (step > 0) warm += h;
    move_polys(s.x, s.y, s.begin, s.count, s.npoly, 1e-4, 1e-4);
  }
  /* most hit under small motions; containments (a small polygon inside a
   * large one) are the reference's and have no memory */
  DX_EXPECT(warm > 3 * small * 2 / 3);
  /* the keys before a large motion: crossing edges and separating lines */
  dx_narrow_key *before = malloc(rp.n * sizeof(dx_narrow_key));
  memcpy(before, s.kref, rp.n * sizeof(dx_narrow_key));
  move_polys(s.x, s.y, s.begin, s.count, s.npoly, 0.8, 0.5);
  const size_t h = stepper_check(&s, 2, "random, large motion", 4, &bad);
  size_t changed = 0, cross = 0;
  for (size_t k = 0; k < rp.n; k++) {
    changed += before[k] != s.kref[k];
    cross += DX_NKEY_KIND(before[k]) == 3;
  }
  printf("  %zu of %zu pairs with a memory; 3 warm steps: %.1f %% hits; large motion: %zu hits, "
         "%zu keys rewritten (%zu were crossings)\n",
         small, rp.n, 100.0 * (double)warm / (double)(3 * small), h, changed, cross);
  /* a stale key that were used unchecked would give other bits on each of
   * these pairs: the check turned them down and the outputs still match */
  DX_EXPECT(changed > small / 2);
  DX_EXPECT(h < small / 2);
  /* garbage: every 16-bit value pattern the kernels may meet */
  for (size_t k = 0; k < rp.n; k++) {
    s.kref[k] = (dx_narrow_key)(urand() * 65536);
    for (int l = 0; l <= DX_SIMD_AVX512; l++) s.kfast[l][k] = s.kref[k];
  }
  stepper_check(&s, 2, "random, garbage keys", 5, &bad);
  /* keys of the right kind with indices past the vertex counts */
  for (size_t k = 0; k < rp.n; k++) {
    const unsigned kind = 1 + (unsigned)(urand() * 3);
    s.kref[k] = kind == 3 ? DX_NKEY_CROSS(63, 62) : (dx_narrow_key)(kind << 12 | 31);
    for (int l = 0; l <= DX_SIMD_AVX512; l++) s.kfast[l][k] = s.kref[k];
  }
  stepper_check(&s, 2, "random, keys out of range", 6, &bad);
  DX_EXPECT_INT(bad, 0);
  free(before);
  stepper_free(&s);
  free_random_pairs(&rp);
  omp_set_num_threads(2);
}

/* The check itself can fail: a key taken from a pair before a large motion
 * and used unchecked (the reference's overlap from those crossings, written
 * here as a deliberately broken check that always passes) gives other bits
 * than the full kernel on the moved pair; the real check refuses it. */
DX_TEST(cached_unchecked_stale_key_would_differ) {
  pset s = {0};
  const int i = add_ngon(&s, 6, 1.0, 0, 0, 0.1);
  const int j = add_ngon(&s, 5, 0.8, 1.3, 0.2, 0.3);
  dx_polys p = view(&s);
  int32_t pi = i, pj = j;
  ovbuf a, b;
  ovbuf_init(&a, 1);
  ovbuf_init(&b, 1);
  dx_narrow_key key = 0;
  dx_narrow_cached_fast(&p, &pi, &pj, 1, &key, &a.o);
  DX_EXPECT_INT(DX_NKEY_KIND(key), 3);
  const dx_narrow_key learned = key;
  /* turn j by 0.6 rad about its centre and move it up 0.5 m: other edges
   * cross */
  for (int v = 0; v < s.count[j]; v++) {
    double ux = s.x[s.begin[j] + v] - 1.3, uy = s.y[s.begin[j] + v] - 0.2;
    s.x[s.begin[j] + v] = 1.3 + cos(0.6) * ux - sin(0.6) * uy;
    s.y[s.begin[j] + v] = 0.7 + sin(0.6) * ux + cos(0.6) * uy;
  }
  dx_narrow_fast(&p, &pi, &pj, 1, &a.o);
  DX_EXPECT(a.o.area[0] > 0);
  /* the broken check: accept the stale key whatever the geometry.  With
   * the crossing edges changed the overlap it builds is another polygon. */
  dx_narrow_key fresh = 0;
  dx_narrow_cached_ref(&p, &pi, &pj, 1, &fresh, &b.o);
  DX_EXPECT(fresh != learned); /* the crossings did change */
  const int pE = DX_NKEY_A(learned), pX = DX_NKEY_B(learned);
  double Ex, Ey, Xx, Xy; /* the stale crossing points, on the stale edges */
  {
    const int aE = pE >> 3, bE = pE & 7, aX = pX >> 3, bX = pX & 7;
    const double *X = s.x, *Y = s.y;
    const int bi = s.begin[i], bj = s.begin[j], ni = s.count[i], nj = s.count[j];
    double t, sp, sq, ex, ey;
    ex = X[bj + (bE + 1) % nj] - X[bj + bE], ey = Y[bj + (bE + 1) % nj] - Y[bj + bE];
    sp = ex * (Y[bi + aE] - Y[bj + bE]) - ey * (X[bi + aE] - X[bj + bE]);
    sq = ex * (Y[bi + (aE + 1) % ni] - Y[bj + bE]) - ey * (X[bi + (aE + 1) % ni] - X[bj + bE]);
    t = sp / (sp - sq);
    Ex = X[bi + aE] + t * (X[bi + (aE + 1) % ni] - X[bi + aE]);
    Ey = Y[bi + aE] + t * (Y[bi + (aE + 1) % ni] - Y[bi + aE]);
    ex = X[bj + (bX + 1) % nj] - X[bj + bX], ey = Y[bj + (bX + 1) % nj] - Y[bj + bX];
    sp = ex * (Y[bi + aX] - Y[bj + bX]) - ey * (X[bi + aX] - X[bj + bX]);
    sq = ex * (Y[bi + (aX + 1) % ni] - Y[bj + bX]) - ey * (X[bi + (aX + 1) % ni] - X[bj + bX]);
    t = sp / (sp - sq);
    Xx = X[bi + aX] + t * (X[bi + (aX + 1) % ni] - X[bi + aX]);
    Xy = Y[bi + aX] + t * (Y[bi + (aX + 1) % ni] - Y[bi + aX]);
  }
  /* the stale chord (E - X) is not the true one */
  const double stale_chord = hypot(Ex - Xx, Ey - Xy);
  DX_EXPECT_MSG(fabs(stale_chord - a.o.chord[0]) > 1e-3, "stale chord %.17g, true %.17g",
                stale_chord, a.o.chord[0]);
  /* and the real check refused the stale key: the cached kernels match */
  key = learned;
  size_t hits = dx_narrow_cached_fast(&p, &pi, &pj, 1, &key, &b.o);
  DX_EXPECT_INT(hits, 0);
  DX_EXPECT(!memcmp(a.o.area, b.o.area, 10 * sizeof(double)));
  DX_EXPECT(key == fresh);
  /* a one-ulp change of one output is seen by the comparison used above */
  b.o.nx[0] = nextafter(b.o.nx[0], INFINITY);
  DX_EXPECT(memcmp(a.o.area, b.o.area, 10 * sizeof(double)) != 0);
  dx_overlap_buf_free(&a.o);
  dx_overlap_buf_free(&b.o);
}

/* ---- (7) one pass over each contact: dx_contact_pass_* ----------------- */
/* The shared pairs as contacts (i = 2k, j = 2k + 1) of particles at their
 * vertex centroids with random velocities and tangential histories, in the
 * world's layout (the overlap written into the contact arrays; the energy
 * law's chord ends apart).  One world per way of running the step. */
typedef struct cworld {
  dx_particles p;
  dx_contacts c;
  dx_overlap ov;
  dx_narrow_key *key;
  double *kn, *ks, *mu, *cn;
} cworld;

static void cworld_init(cworld *w, const dx_pairs_file *pf, const double *x, const double *y) {
  const size_t n = pf->count, np = 2 * n;
  memset(w, 0, sizeof *w);
  dx_particles *p = &w->p;
  p->count = p->capacity = np;
  p->x = calloc(np, 8), p->y = calloc(np, 8), p->vx = calloc(np, 8), p->vy = calloc(np, 8);
  p->omega = calloc(np, 8), p->radius = calloc(np, 8);
  uint64_t saved = rng_state;
  rng_state = 99;
  for (size_t q = 0; q < np; q++) {
    const int32_t b = pf->begin[q], m = pf->nverts[q];
    for (int v = 0; v < m; v++) p->x[q] += x[b + v] / m, p->y[q] += y[b + v] / m;
    p->vx[q] = urand() - 0.5, p->vy[q] = urand() - 0.5, p->omega[q] = 2 * urand() - 1;
    /* the bounding radius (the poly law's depth cap) */
    for (int v = 0; v < m; v++)
      p->radius[q] = fmax(p->radius[q], hypot(x[b + v] - p->x[q], y[b + v] - p->y[q]));
  }
  dx_contacts *c = &w->c;
  c->count = c->capacity = n;
  double **cd[] = {&c->nx, &c->ny, &c->px, &c->py, &c->area, &c->chord, &c->fn, &c->ft, &c->l0,
                   &w->kn, &w->ks, &w->mu, &w->cn, &w->ov.ax, &w->ov.ay, &w->ov.bx, &w->ov.by};
  for (size_t q = 0; q < sizeof cd / sizeof cd[0]; q++) *cd[q] = calloc(n, 8);
  c->i = calloc(n, 4), c->j = calloc(n, 4), c->slip = calloc(n, 1), c->age = calloc(n, 4);
  w->key = calloc(n, sizeof *w->key);
  for (size_t k = 0; k < n; k++) {
    c->i[k] = pf->pi[k], c->j[k] = pf->pj[k];
    c->ft[k] = 50 * (urand() - 0.5), c->age[k] = (int32_t)(k % 7), c->l0[k] = 0.01;
    w->kn[k] = 2e7, w->ks[k] = 1e7, w->mu[k] = 0.5, w->cn[k] = k % 3 ? 0 : 1e3;
  }
  rng_state = saved;
  w->ov.area = c->area, w->ov.nx = c->nx, w->ov.ny = c->ny, w->ov.chord = c->chord;
  w->ov.cx = c->px, w->ov.cy = c->py;
}

static void cworld_free(cworld *w) {
  void *a[] = {w->p.x, w->p.y, w->p.vx, w->p.vy, w->p.omega, w->p.radius, w->c.nx, w->c.ny, w->c.px,
               w->c.py, w->c.area, w->c.chord, w->c.fn, w->c.ft, w->c.l0, w->kn, w->ks, w->mu,
               w->cn, w->ov.ax, w->ov.ay, w->ov.bx, w->ov.by, w->c.i, w->c.j, w->c.slip,
               w->c.age, w->key};
  for (size_t q = 0; q < sizeof a / sizeof a[0]; q++) free(a[q]);
}

/* Every output of a against b, bitwise; the number of arrays that differ. */
static int cworld_diff(const cworld *a, const cworld *b, int energy) {
  const size_t n = a->c.count;
  const double *da[] = {a->c.nx, a->c.ny, a->c.px, a->c.py, a->c.area, a->c.chord, a->c.fn,
                        a->c.ft, a->ov.ax, a->ov.ay, a->ov.bx, a->ov.by};
  const double *db[] = {b->c.nx, b->c.ny, b->c.px, b->c.py, b->c.area, b->c.chord, b->c.fn,
                        b->c.ft, b->ov.ax, b->ov.ay, b->ov.bx, b->ov.by};
  int bad = 0;
  for (int q = 0; q < (energy ? 12 : 8); q++) bad += memcmp(da[q], db[q], n * 8) != 0;
  bad += memcmp(a->c.slip, b->c.slip, n) != 0;
  bad += memcmp(a->c.age, b->c.age, n * 4) != 0;
  bad += memcmp(a->key, b->key, n * sizeof *a->key) != 0;
  return bad;
}

/* Four steps of small motions on every shared pair, both laws, every SIMD
 * level, 1 and 2 threads: the fused pass (fast and reference) gives the
 * bits of the two passes it replaces (dx_narrow_cached_fast, then
 * dx_forces_fast), keys included; and the comparison sees a change of one
 * velocity. */
DX_TEST(contact_pass_equals_narrow_then_forces) {
  dx_pairs_file *pf = load_50k();
  if (!pf) return;
  const size_t npoly = 2 * pf->count;
  const size_t nv = (size_t)(pf->begin[npoly - 1] + pf->nverts[npoly - 1]);
  dx_simd_level saved = dx_simd_get();
  int runs = 0;
  for (int law = 0; law < 2; law++)
    for (int lvl = DX_SIMD_NONE; lvl <= (int)dx_simd_best(); lvl++)
      for (int threads = 1; threads <= 2; threads++) {
        DX_EXPECT(dx_simd_set((dx_simd_level)lvl, NULL) == DX_OK);
        omp_set_num_threads(threads);
        double *x = malloc(nv * 8), *y = malloc(nv * 8);
        memcpy(x, pf->x, nv * 8), memcpy(y, pf->y, nv * 8);
        dx_polys polys = {x, y, pf->begin, pf->nverts};
        cworld two, fused, ref;
        cworld_init(&two, pf, x, y), cworld_init(&fused, pf, x, y), cworld_init(&ref, pf, x, y);
        cworld *all[3] = {&two, &fused, &ref};
        for (int q = 0; q < 3 && !law; q++) { /* the poly law's world has no chord ends */
          free(all[q]->ov.ax), free(all[q]->ov.ay), free(all[q]->ov.bx), free(all[q]->ov.by);
          all[q]->ov.ax = all[q]->ov.ay = all[q]->ov.bx = all[q]->ov.by = NULL;
        }
        rng_state = 31337;
        for (int step = 0; step < 4; step++) {
          dx_contact_params cp[3];
          for (int q = 0; q < 3; q++)
            cp[q] = (dx_contact_params){(dx_contact_law)law, 1e-4, all[q]->kn, all[q]->ks,
                                        all[q]->mu, all[q]->cn, 100};
          dx_narrow_cached_fast(&polys, two.c.i, two.c.j, two.c.count, two.key, &two.ov);
          dx_forces_fast(&two.p, &two.ov, &cp[0], &two.c);
          const size_t hf = dx_contact_pass_fast(&polys, &fused.p, fused.key, &fused.ov, &cp[1],
                                                 &fused.c);
          const size_t hr = dx_contact_pass_ref(&polys, &ref.p, ref.key, &ref.ov, &cp[2], &ref.c);
          const int bf = cworld_diff(&two, &fused, law), br = cworld_diff(&two, &ref, law);
          DX_EXPECT_MSG(bf == 0 && br == 0 && hf == hr,
                        "law %d, simd %s, %d threads, step %d: %d (fast) and %d (reference) "
                        "output arrays differ from the two passes'; hits %zu and %zu",
                        law, dx_simd_name((dx_simd_level)lvl), threads, step, bf, br, hf, hr);
          if (step > 0) DX_EXPECT(hf > pf->count * 9 / 10);
          move_polys(x, y, pf->begin, pf->nverts, npoly, 1e-4, 1e-4);
        }
        runs++;
        /* the comparison can fail: one velocity 1e-3 m/s off (an ulp of it
         * would be lost in the tangential spring's rounding) */
        if (lvl == (int)dx_simd_best() && threads == 2) {
          size_t k = 0;
          while (k < pf->count && !(fused.c.area[k] > 0)) k++;
          fused.p.vx[fused.c.j[k]] += 1e-3;
          dx_contact_params c1 = {(dx_contact_law)law, 1e-4, fused.kn, fused.ks, fused.mu,
                                  fused.cn, 100};
          dx_contact_params c0 = {(dx_contact_law)law, 1e-4, two.kn, two.ks, two.mu, two.cn, 100};
          dx_narrow_cached_fast(&polys, two.c.i, two.c.j, two.c.count, two.key, &two.ov);
          dx_forces_fast(&two.p, &two.ov, &c0, &two.c);
          dx_contact_pass_fast(&polys, &fused.p, fused.key, &fused.ov, &c1, &fused.c);
          DX_EXPECT(cworld_diff(&two, &fused, law) > 0);
        }
        for (int q = 0; q < 3; q++) cworld_free(all[q]);
        free(x), free(y);
      }
  printf("  %d law x SIMD x thread configurations, 4 steps each, bitwise\n", runs);
  dx_simd_set(saved, NULL);
  omp_set_num_threads(2);
  dx_pairs_file_destroy(pf);
}
