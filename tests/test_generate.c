/* engine/input/generate.c: shapes, gradation by mass, non-overlapping placement.
 * The checks use their own geometry (shoelace areas, Sutherland-Hodgman
 * clipping for the overlap area), not the generator's SAT test. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/input/generate.h"
#include "engine/input/scene.h"
#include "harness.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* A paper-like generator: 20 shapes of 4..8 vertices, largest 0.9 m (a
 * tenth of the 9 m box height). */
static dx_generator paper_gen(int64_t count, double w, double h, uint64_t seed) {
  dx_generator g;
  memset(&g, 0, sizeof g);
  g.enabled = true;
  g.count = count;
  g.shapes = 20;
  g.min_verts = 4;
  g.max_verts = 8;
  g.aspect_min = 0.5;
  g.ngrad = 4;
  double s[] = {0.3, 0.45, 0.6, 0.9}, p[] = {0, 30, 60, 100};
  memcpy(g.grad_size, s, sizeof s);
  memcpy(g.grad_pass, p, sizeof p);
  g.region[0] = 0;
  g.region[1] = 0;
  g.region[2] = w;
  g.region[3] = h;
  g.seed = seed;
  return g;
}

static double shoelace(int n, const double *x, const double *y) {
  double a = 0;
  for (int i = 0; i < n; i++) {
    int j = (i + 1) % n;
    a += x[i] * y[j] - x[j] * y[i];
  }
  return 0.5 * a;
}

/* Area of the intersection of two convex CCW polygons (clip a by b). */
static double clip_area(int na, const double *ax, const double *ay, int nb, const double *bx,
                        const double *by) {
  double px[64], py[64], qx[64], qy[64];
  int n = na;
  memcpy(px, ax, sizeof(double) * (size_t)na);
  memcpy(py, ay, sizeof(double) * (size_t)na);
  for (int e = 0; e < nb && n > 0; e++) {
    double x0 = bx[e], y0 = by[e], x1 = bx[(e + 1) % nb], y1 = by[(e + 1) % nb];
    int m = 0;
    for (int i = 0; i < n; i++) {
      int j = (i + 1) % n;
      double si = (x1 - x0) * (py[i] - y0) - (y1 - y0) * (px[i] - x0);
      double sj = (x1 - x0) * (py[j] - y0) - (y1 - y0) * (px[j] - x0);
      if (si >= 0) { qx[m] = px[i]; qy[m] = py[i]; m++; }
      if ((si >= 0) != (sj >= 0)) {
        double t = si / (si - sj);
        qx[m] = px[i] + t * (px[j] - px[i]);
        qy[m] = py[i] + t * (py[j] - py[i]);
        m++;
      }
    }
    n = m;
    memcpy(px, qx, sizeof(double) * (size_t)m);
    memcpy(py, qy, sizeof(double) * (size_t)m);
  }
  return n >= 3 ? shoelace(n, px, py) : 0;
}

#define VX(r, k) ((r)->vx + (r)->begin[k])
#define VY(r, k) ((r)->vy + (r)->begin[k])

typedef struct { double x; int64_t k; } xkey;
static int cmp_xkey(const void *a, const void *b) {
  double u = ((const xkey *)a)->x, v = ((const xkey *)b)->x;
  return (u > v) - (u < v);
}

/* Largest pairwise overlap area (m^2), by a sweep along x over the boxes:
 * exact for any n, independent of the generator's grid. */
static double max_overlap(const dx_gen_result *r, int64_t *npairs_tested) {
  int64_t n = r->n;
  double *bb = malloc(sizeof(double) * 4 * (size_t)n);
  xkey *ord = malloc(sizeof(xkey) * (size_t)n);
  for (int64_t k = 0; k < n; k++) {
    double *b = bb + 4 * k;
    b[0] = b[1] = INFINITY;
    b[2] = b[3] = -INFINITY;
    for (int v = 0; v < r->nverts[k]; v++) {
      b[0] = fmin(b[0], VX(r, k)[v]); b[2] = fmax(b[2], VX(r, k)[v]);
      b[1] = fmin(b[1], VY(r, k)[v]); b[3] = fmax(b[3], VY(r, k)[v]);
    }
    ord[k].x = b[0];
    ord[k].k = k;
  }
  qsort(ord, (size_t)n, sizeof *ord, cmp_xkey);
  double worst = 0;
  int64_t tested = 0;
  for (int64_t a = 0; a < n; a++) {
    int64_t i = ord[a].k;
    const double *bi = bb + 4 * i;
    for (int64_t c = a + 1; c < n && ord[c].x <= bi[2]; c++) {
      int64_t j = ord[c].k;
      const double *bj = bb + 4 * j;
      if (bj[1] > bi[3] || bj[3] < bi[1]) continue;
      tested++;
      double ov = clip_area(r->nverts[i], VX(r, i), VY(r, i), r->nverts[j], VX(r, j), VY(r, j));
      worst = fmax(worst, ov);
    }
  }
  free(bb);
  free(ord);
  if (npairs_tested) *npairs_tested = tested;
  return worst;
}

/* Brute-force O(n^2) version for small n. */
static double max_overlap_brute(const dx_gen_result *r) {
  double worst = 0;
  for (int64_t i = 0; i < r->n; i++)
    for (int64_t j = i + 1; j < r->n; j++)
      worst = fmax(worst, clip_area(r->nverts[i], VX(r, i), VY(r, i), r->nverts[j], VX(r, j),
                                    VY(r, j)));
  return worst;
}

/* Convex, CCW, vertex count in range, area = pi d^2 / 4, inside region. */
static void check_polygons(const dx_generator *g, const dx_gen_result *r) {
  int bad = 0;
  for (int64_t k = 0; k < r->n && bad < 5; k++) {
    int n = r->nverts[k];
    const double *x = VX(r, k), *y = VY(r, k);
    if (n < g->min_verts || n > g->max_verts) {
      DX_EXPECT_MSG(0, "particle %lld: %d vertices", (long long)k, n);
      bad++;
    }
    for (int i = 0; i < n; i++) {
      int j = (i + 1) % n, l = (i + 2) % n;
      double c = (x[j] - x[i]) * (y[l] - y[j]) - (y[j] - y[i]) * (x[l] - x[j]);
      if (!(c > 0)) {
        DX_EXPECT_MSG(0, "particle %lld: turn at vertex %d not CCW (%g)", (long long)k, j, c);
        bad++;
      }
      if (!(x[i] > g->region[0] && x[i] < g->region[2] && y[i] > g->region[1] &&
            y[i] < g->region[3])) {
        DX_EXPECT_MSG(0, "particle %lld vertex %d (%g, %g) outside region", (long long)k, i,
                      x[i], y[i]);
        bad++;
      }
    }
    double a = shoelace(n, x, y), want = M_PI / 4 * r->size[k] * r->size[k];
    if (!(fabs(a - want) <= 1e-9 * want)) {
      DX_EXPECT_MSG(0, "particle %lld: area %.17g, pi d^2/4 = %.17g", (long long)k, a, want);
      bad++;
    }
  }
}

DX_TEST(generate_paper_assembly_is_valid) {
  dx_generator g = paper_gen(1000, 18, 24, 42);
  dx_gen_result r;
  dx_error e = {0};
  dx_status st = dx_generate(&g, &r, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s", e.message);
  if (st != DX_OK) { dx_gen_result_free(&r); return; }
  DX_EXPECT_INT(r.n, 1000);
  DX_EXPECT_INT(r.nshapes, 20);
  check_polygons(&g, &r);
  /* largest-first order, top size respected */
  for (int64_t k = 1; k < r.n; k++) DX_EXPECT(r.size[k] <= r.size[k - 1]);
  DX_EXPECT(r.size[0] <= 0.9);
  DX_EXPECT(r.size[r.n - 1] >= 0.3);
  int64_t tested = 0;
  double worst = max_overlap(&r, &tested);
  DX_EXPECT_MSG(worst == 0, "max overlap area %g m^2", worst);
  DX_EXPECT(tested > 100); /* the sweep really compared neighbours */
  /* the reported solid fraction is the shoelace sum over the region */
  double sum = 0;
  for (int64_t k = 0; k < r.n; k++) sum += shoelace(r.nverts[k], VX(&r, k), VY(&r, k));
  DX_EXPECT_REL(r.solid_fraction, sum / (18.0 * 24.0), 1e-9);
  dx_gen_result_free(&r);
}

DX_TEST(generate_brute_force_no_overlap_and_checker_detects_one) {
  dx_generator g = paper_gen(300, 11, 11, 7); /* solid fraction ~0.47: crowded */
  dx_gen_result r;
  dx_error e = {0};
  dx_status st = dx_generate(&g, &r, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s", e.message);
  if (st != DX_OK) { dx_gen_result_free(&r); return; }
  DX_EXPECT_MSG(r.solid_fraction > 0.4, "solid fraction %g", r.solid_fraction);
  DX_EXPECT_NEAR(max_overlap_brute(&r), 0, 0);
  DX_EXPECT_NEAR(max_overlap(&r, NULL), 0, 0);
  /* move particle 1 onto particle 0's centroid: both checkers must see it */
  double dx = r.x[0] - r.x[1], dy = r.y[0] - r.y[1];
  for (int v = 0; v < r.nverts[1]; v++) { VX(&r, 1)[v] += dx; VY(&r, 1)[v] += dy; }
  double want = fmin(shoelace(r.nverts[1], VX(&r, 1), VY(&r, 1)), 0.1);
  DX_EXPECT(max_overlap_brute(&r) > want);
  DX_EXPECT(max_overlap(&r, NULL) > want);
  dx_gen_result_free(&r);
}

/* Every particle is its base shape scaled, rotated and moved; and, judged by
 * rotation/scale invariants alone, exactly `shapes` distinct shapes occur. */
DX_TEST(generate_uses_exactly_the_base_shapes) {
  dx_generator g = paper_gen(1000, 18, 24, 3);
  dx_gen_result r;
  dx_error e = {0};
  dx_status st = dx_generate(&g, &r, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s", e.message);
  if (st != DX_OK) { dx_gen_result_free(&r); return; }
  int bad = 0;
  for (int64_t k = 0; k < r.n && bad < 5; k++) {
    int s = r.shape[k];
    const double *sx = r.shape_vx + r.shape_begin[s], *sy = r.shape_vy + r.shape_begin[s];
    double c = cos(r.theta[k]), sn = sin(r.theta[k]), d = r.size[k];
    for (int v = 0; v < r.nverts[k]; v++) {
      double wx = r.x[k] + d * (c * sx[v] - sn * sy[v]), wy = r.y[k] + d * (sn * sx[v] + c * sy[v]);
      if (hypot(wx - VX(&r, k)[v], wy - VY(&r, k)[v]) > 1e-12 * (1 + fabs(r.x[k]) + fabs(r.y[k]))) {
        DX_EXPECT_MSG(0, "particle %lld vertex %d is not base shape %d moved", (long long)k, v, s);
        bad++;
      }
    }
  }
  /* invariant: vertex count + the cyclic sequence of edge lengths / size,
   * started at the longest edge */
  enum { MAXS = 64 };
  double sig[MAXS][13];
  int nsig = 0;
  for (int64_t k = 0; k < r.n; k++) {
    int n = r.nverts[k];
    double len[12], cur[13];
    int start = 0;
    for (int i = 0; i < n; i++) {
      int j = (i + 1) % n;
      len[i] = hypot(VX(&r, k)[j] - VX(&r, k)[i], VY(&r, k)[j] - VY(&r, k)[i]) /
               sqrt(4 * fabs(shoelace(n, VX(&r, k), VY(&r, k))) / M_PI);
      if (len[i] > len[start]) start = i;
    }
    cur[0] = n;
    for (int i = 0; i < n; i++) cur[1 + i] = len[(start + i) % n];
    for (int i = n; i < 12; i++) cur[1 + i] = 0;
    int found = 0;
    for (int q = 0; q < nsig && !found; q++) {
      double dmax = 0;
      for (int i = 0; i < 13; i++) dmax = fmax(dmax, fabs(sig[q][i] - cur[i]));
      found = dmax < 1e-6;
    }
    if (!found && nsig < MAXS) memcpy(sig[nsig++], cur, sizeof cur);
  }
  DX_EXPECT_INT(nsig, 20);
  /* base shapes: unit size, centroid at origin, angular but not degenerate */
  for (int s = 0; s < r.nshapes; s++) {
    int n = r.shape_begin[s + 1] - r.shape_begin[s];
    const double *x = r.shape_vx + r.shape_begin[s], *y = r.shape_vy + r.shape_begin[s];
    DX_EXPECT_REL(shoelace(n, x, y), M_PI / 4, 1e-12);
    double cx = 0, cy = 0;
    for (int i = 0; i < n; i++) {
      int j = (i + 1) % n, l = (i + 2) % n;
      double cr = x[i] * y[j] - x[j] * y[i];
      cx += (x[i] + x[j]) * cr;
      cy += (y[i] + y[j]) * cr;
      DX_EXPECT(hypot(x[j] - x[i], y[j] - y[i]) >= 0.05);
      double ax = x[j] - x[i], ay = y[j] - y[i], bx = x[l] - x[j], by = y[l] - y[j];
      double interior = M_PI - atan2(ax * by - ay * bx, ax * bx + ay * by);
      DX_EXPECT(interior < 170.0 * M_PI / 180.0);
    }
    DX_EXPECT_NEAR(cx, 0, 1e-12);
    DX_EXPECT_NEAR(cy, 0, 1e-12);
  }
  dx_gen_result_free(&r);
}

static int results_equal(const dx_gen_result *a, const dx_gen_result *b) {
  if (a->n != b->n || a->begin[a->n] != b->begin[b->n]) return 0;
  size_t n = (size_t)a->n, nv = (size_t)a->begin[a->n];
  return !memcmp(a->vx, b->vx, nv * sizeof(double)) && !memcmp(a->vy, b->vy, nv * sizeof(double)) &&
         !memcmp(a->size, b->size, n * sizeof(double)) &&
         !memcmp(a->shape, b->shape, n * sizeof(int32_t)) &&
         !memcmp(a->nverts, b->nverts, n * sizeof(int32_t));
}

DX_TEST(generate_is_deterministic_per_seed) {
  dx_generator g = paper_gen(500, 18, 18, 11);
  dx_gen_result a, b, c;
  dx_error e;
  int ok = dx_generate(&g, &a, &e) == DX_OK;
  ok &= dx_generate(&g, &b, &e) == DX_OK;
  g.seed = 12;
  ok &= dx_generate(&g, &c, &e) == DX_OK;
  DX_EXPECT(ok);
  if (!ok) goto out;
  DX_EXPECT(results_equal(&a, &b));
  DX_EXPECT(!results_equal(&a, &c));
  DX_EXPECT(a.vx[0] != c.vx[0]);
  /* the shapes come from their own stream: another count, same shapes */
  dx_gen_result d;
  g.seed = 11;
  g.count = 100;
  DX_EXPECT_INT(dx_generate(&g, &d, &e), DX_OK);
  DX_EXPECT(d.nshapes == a.nshapes && d.shape_begin[d.nshapes] == a.shape_begin[a.nshapes] &&
            !memcmp(d.shape_vx, a.shape_vx, sizeof(double) * (size_t)a.shape_begin[a.nshapes]));
  dx_gen_result_free(&d);
out:
  dx_gen_result_free(&a);
  dx_gen_result_free(&b);
  dx_gen_result_free(&c);
}

/* percent by mass (area from the vertices) with size <= d, and by number */
static double passing(const dx_gen_result *r, double d, int by_number) {
  double below = 0, all = 0;
  for (int64_t k = 0; k < r->n; k++) {
    double m = by_number ? 1 : shoelace(r->nverts[k], VX(r, k), VY(r, k));
    all += m;
    if (r->size[k] <= d * (1 + 1e-12)) below += m;
  }
  return 100 * below / all;
}

DX_TEST(generate_mass_gradation_follows_the_curve) {
  /* a wide curve (ratio 10) with 20 % of the mass at the first size */
  dx_generator g = paper_gen(20000, 100, 100, 5);
  g.ngrad = 4;
  double s[] = {0.1, 0.2, 0.5, 1.0}, p[] = {20, 35, 80, 100};
  memcpy(g.grad_size, s, sizeof s);
  memcpy(g.grad_pass, p, sizeof p);
  dx_gen_result r;
  dx_error e = {0};
  dx_status st = dx_generate(&g, &r, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s", e.message);
  if (st != DX_OK) { dx_gen_result_free(&r); return; }
  for (int k = 0; k < g.ngrad; k++) {
    DX_EXPECT_NEAR(passing(&r, s[k], 0), p[k], 1.0);
    DX_EXPECT_NEAR(dx_gen_result_passing(&r, s[k]), p[k], 1.0);
  }
  /* halfway in log size between 0.2 and 0.5: (35 + 80) / 2 */
  double mid = sqrt(0.2 * 0.5);
  DX_EXPECT_NEAR(dx_gen_curve_passing(&g, mid), 57.5, 1e-9);
  DX_EXPECT_NEAR(passing(&r, mid, 0), 57.5, 1.5);
  /* by number: segment weights p_k-share * (d_{k-1}^-2 - d_k^-2) / (2 ln ratio),
   * computed here on their own */
  double w[4], wsum = 0;
  w[0] = p[0] / (s[0] * s[0]);
  for (int k = 1; k < 4; k++)
    w[k] = (p[k] - p[k - 1]) / log(s[k] / s[k - 1]) * 0.5 * (1 / (s[k - 1] * s[k - 1]) - 1 / (s[k] * s[k]));
  for (int k = 0; k < 4; k++) wsum += w[k];
  double cum = 0;
  for (int k = 0; k < 4; k++) {
    cum += w[k];
    DX_EXPECT_NEAR(passing(&r, s[k], 1), 100 * cum / wsum, 0.1);
  }
  /* the number curve is far from the mass curve: a generator that sampled
   * sizes by number from the mass curve would fail the checks above */
  DX_EXPECT(passing(&r, s[1], 1) - p[1] > 20);
  /* top size: never above it, and the stratified draw comes close to it */
  DX_EXPECT(r.size[0] <= 1.0);
  DX_EXPECT(r.size[0] > 0.95);
  check_polygons(&g, &r);
  DX_EXPECT_NEAR(max_overlap(&r, NULL), 0, 0);
  dx_gen_result_free(&r);
}

DX_TEST(generate_single_size_and_small_counts) {
  dx_generator g = paper_gen(7, 10, 10, 1);
  g.ngrad = 1;
  g.grad_size[0] = 0.5;
  g.grad_pass[0] = 100;
  g.min_verts = g.max_verts = 5;
  dx_gen_result r;
  dx_error e = {0};
  dx_status st = dx_generate(&g, &r, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s", e.message);
  if (st != DX_OK) { dx_gen_result_free(&r); return; }
  DX_EXPECT_INT(r.n, 7);
  for (int64_t k = 0; k < r.n; k++) {
    DX_EXPECT_NEAR(r.size[k], 0.5, 0);
    DX_EXPECT_INT(r.nverts[k], 5);
  }
  /* fewer particles than shapes: all distinct shapes */
  for (int64_t i = 0; i < r.n; i++)
    for (int64_t j = i + 1; j < r.n; j++) DX_EXPECT(r.shape[i] != r.shape[j]);
  dx_gen_result_free(&r);
}

DX_TEST(generate_large_loose_assembly) {
  /* 1e5 particles (the benchmark's size) at solid fraction ~0.3 */
  dx_generator g = paper_gen(100000, 250, 250, 9);
  dx_gen_result r;
  dx_error e = {0};
  dx_status st = dx_generate(&g, &r, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s", e.message);
  if (st == DX_OK) {
    DX_EXPECT_INT(r.n, 100000);
    DX_EXPECT_NEAR(r.solid_fraction, 0.3, 0.05);
    check_polygons(&g, &r);
    DX_EXPECT_NEAR(max_overlap(&r, NULL), 0, 0);
    for (int k = 0; k < g.ngrad; k++)
      DX_EXPECT_NEAR(passing(&r, g.grad_size[k], 0), g.grad_pass[k], 0.5);
  }
  dx_gen_result_free(&r);
}

DX_TEST(generate_region_too_small_is_an_error) {
  dx_generator g = paper_gen(1000, 2, 2, 1);
  dx_gen_result r;
  dx_error e = {0};
  DX_EXPECT_INT(dx_generate(&g, &r, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(strstr(e.message, "count = 1000") && strstr(e.message, "[0, 0, 2, 2]") &&
                strstr(e.message, "solid fraction"), "message: %s", e.message);
  /* the fraction it names is the real one: sum of pi d^2/4 over 4 m^2 */
  double named = atof(strstr(e.message, "solid fraction") + strlen("solid fraction"));
  double sum = 0;
  for (int64_t k = 0; k < r.n; k++) sum += M_PI / 4 * r.size[k] * r.size[k];
  DX_EXPECT_REL(named, sum / 4, 6e-3);
  DX_EXPECT(named > 10);
  dx_gen_result_free(&r);
  /* below the up-front limit but beyond what random placement reaches
   * (monodisperse, 0.7): fails while placing, naming the particle */
  g = paper_gen(400, 10, 10, 1);
  g.ngrad = 1;
  g.grad_size[0] = 0.472; /* 400 * pi/4 * 0.472^2 = 70 m^2 of 100 */
  g.grad_pass[0] = 100;
  DX_EXPECT_INT(dx_generate(&g, &r, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(strstr(e.message, "count = 400") && strstr(e.message, "no free place") &&
                strstr(e.message, "solid fraction 0.7"), "message: %s", e.message);
  dx_gen_result_free(&r);
  /* a region that the particle cannot enter in any orientation */
  g = paper_gen(1, 0.1, 10, 1);
  DX_EXPECT_INT(dx_generate(&g, &r, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(strstr(e.message, "particle 0"), "message: %s", e.message);
  dx_gen_result_free(&r);
}

DX_TEST(generate_rejects_bad_parameters) {
  dx_gen_result r;
  dx_error e;
  struct { const char *key; int what; } cases[] = {
      {"generator.count", 0},          {"generator.shapes", 1},
      {"generator.max_vertices", 2},   {"generator.aspect_min", 3},
      {"generator.gradation.size[2]", 4}, {"generator.gradation.passing[3]", 5},
      {"generator.gradation.passing[2]", 6}, {"generator.region", 7},
  };
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    dx_generator g = paper_gen(10, 10, 10, 1);
    switch (cases[c].what) {
      case 0: g.count = 0; break;
      case 1: g.shapes = 0; break;
      case 2: g.max_verts = 3; break;
      case 3: g.aspect_min = 0; break;
      case 4: g.grad_size[2] = 0.45; break;             /* not increasing */
      case 5: g.grad_pass[3] = 99; break;               /* last != 100 */
      case 6: g.grad_pass[2] = 20; break;               /* decreasing */
      case 7: g.region[2] = g.region[0]; break;
    }
    memset(&e, 0, sizeof e);
    DX_EXPECT_INT(dx_generate(&g, &r, &e), DX_ERR_SCENE);
    DX_EXPECT_MSG(strstr(e.message, cases[c].key), "case %s: message %s", cases[c].key, e.message);
    dx_gen_result_free(&r);
  }
  dx_gen_result_free(NULL);
}

/* ---- generator.gradation_file, shapes_file, shape_polygons ------------- */

static char files_dir[256];

/* path of name in this run's temporary folder (made once) */
static const char *tmp_file(const char *name) {
  static char path[512];
  if (!files_dir[0]) {
    snprintf(files_dir, sizeof files_dir, "/tmp/dx-gen-files-XXXXXX");
    if (!mkdtemp(files_dir)) dx_test_fail(__FILE__, __LINE__, "mkdtemp failed");
  }
  snprintf(path, sizeof path, "%s/%s", files_dir, name);
  return path;
}

static void write_file(const char *name, const char *text) {
  FILE *f = fopen(tmp_file(name), "w");
  DX_EXPECT(f != NULL);
  if (!f) return;
  fputs(text, f);
  fclose(f);
}

/* A free-run scene in the temporary folder whose generator section gets
 * `gen` (the files it names are relative to it). */
static dx_status load_gen_scene(const char *gen, dx_scene **sc, dx_error *e) {
  char text[4096];
  snprintf(text, sizeof text,
           "{\"name\": \"files\", \"generator\": {\"enabled\": true, \"count\": 60,"
           " \"region\": [0, 0, 6, 6], %s}}",
           gen);
  write_file("scene.json", text);
  memset(e, 0, sizeof *e);
  return dx_scene_load(tmp_file("scene.json"), NULL, 0, sc, e);
}

/* The scene with generator section gen fails with st, its message holding want. */
static void expect_load_fails(const char *gen, dx_status st, const char *want) {
  dx_scene *sc = NULL;
  dx_error e;
  dx_status got = load_gen_scene(gen, &sc, &e);
  DX_EXPECT_MSG(got == st && strstr(e.message, want), "status %d, message %s (want %d, %s)",
                (int)got, e.message, (int)st, want);
  dx_scene_destroy(sc);
}

DX_TEST(generate_gradation_file_is_the_curve) {
  write_file("sieve.csv",
             "# a sieve curve: size (m), percent passing by mass\n"
             "size_m, passing_pct\n"
             "0.2, 0\n"
             "\n"
             "0.3, 40   # the middle point\n"
             "0.45,100\n");
  dx_scene *sc = NULL;
  dx_error e;
  DX_EXPECT_MSG(load_gen_scene("\"gradation_file\": \"sieve.csv\"", &sc, &e) == DX_OK, "%s",
                e.message);
  if (!sc) return;
  DX_EXPECT_INT(sc->gen.ngrad, 3);
  DX_EXPECT_NEAR(sc->gen.grad_size[1], 0.3, 0);
  DX_EXPECT_NEAR(sc->gen.grad_pass[1], 40, 0);
  DX_EXPECT_NEAR(sc->gen.grad_size[2], 0.45, 0);
  /* the resolved scene carries the curve, not the file name */
  char *json = NULL;
  DX_EXPECT(dx_scene_to_json(sc, &json, &e) == DX_OK);
  DX_EXPECT(json && strstr(json, "\"gradation\"") && !strstr(json, "gradation_file"));
  free(json);
  dx_gen_result r;
  DX_EXPECT_MSG(dx_generate(&sc->gen, &r, &e) == DX_OK, "%s", e.message);
  for (int64_t k = 0; k < r.n; k++) DX_EXPECT(r.size[k] >= 0.2 - 1e-12 && r.size[k] <= 0.45 + 1e-12);
  dx_gen_result_free(&r);
  dx_scene_destroy(sc);
}

DX_TEST(generate_gradation_file_errors_name_file_and_line) {
  struct { const char *text, *want; } cases[] = {
      {"0.2, 0\n0.3, 40\n0.25, 100\n", "sieve.csv:3: sizes must increase"},
      {"0.2, 0\n0.3, 140\n0.4, 100\n", "sieve.csv:2: passing must be in [0, 100]"},
      {"0.2, 50\n0.3, 40\n0.4, 100\n", "sieve.csv:2: percent passing must not decrease"},
      {"# c\n0, 0\n0.3, 100\n", "sieve.csv:2: size must be > 0"},
      {"0.2, 0\n0.3, 90\n", "sieve.csv:2: the last passing must be 100"},
      {"0.2, 0\n0.3, x\n", "sieve.csv:2: expected \"size, passing\""},
      {"0.2, 0, 1\n", "sieve.csv:1: expected \"size, passing\""},
      {"0.2, 100\n", "needs 2 to 32"},
  };
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    write_file("sieve.csv", cases[c].text);
    dx_scene *sc = NULL;
    dx_error e;
    DX_EXPECT(load_gen_scene("\"gradation_file\": \"sieve.csv\"", &sc, &e) == DX_ERR_SCENE);
    DX_EXPECT_MSG(strstr(e.message, cases[c].want) && strstr(e.message, "generator.gradation_file"),
                  "case %zu: %s", c, e.message);
    dx_scene_destroy(sc);
  }
  expect_load_fails("\"gradation_file\": \"no-such.csv\"", DX_ERR_IO, "no-such.csv: cannot open");
  write_file("sieve.csv", "0.2, 0\n0.3, 100\n");
  expect_load_fails("\"gradation_file\": \"sieve.csv\", \"gradation\": {\"size\": [0.2, 0.3],"
                    " \"passing\": [0, 100]}",
                    DX_ERR_SCENE, "not both");
  expect_load_fails("\"seed\": 3", DX_ERR_SCENE, "or give 'gradation_file'"); /* no curve */
}

/* Each particle is its base shape, scaled: the given outline up to a
 * similarity (same vertex count, same angles). */
static double min_edge_ratio(int n, const double *x, const double *y) {
  double lo = INFINITY, hi = 0;
  for (int i = 0; i < n; i++) {
    int j = (i + 1) % n;
    double l = hypot(x[j] - x[i], y[j] - y[i]);
    lo = fmin(lo, l), hi = fmax(hi, l);
  }
  return lo / hi;
}

DX_TEST(generate_shapes_file_json_and_csv) {
  /* a clockwise 2:1 rectangle in mm and a triangle: any units, any order */
  write_file("shapes.json", "[ [[0, 0], [0, 10], [20, 10], [20, 0]],\n"
                            "  [[0, 0], [3, 0], [0, 4]] ]\n");
  write_file("shapes.csv", "# x0, y0, x1, y1, ...\n"
                           "0, 0, 20, 0, 20, 10, 0, 10\n"
                           "0, 0, 3, 0, 0, 4\n");
  const char *files[] = {"shapes.json", "shapes.csv"};
  for (int f = 0; f < 2; f++) {
    char gen[512];
    snprintf(gen, sizeof gen,
             "\"shapes_file\": \"%s\", \"gradation\": {\"size\": [0.3, 0.5], \"passing\": [0, 100]}",
             files[f]);
    dx_scene *sc = NULL;
    dx_error e;
    DX_EXPECT_MSG(load_gen_scene(gen, &sc, &e) == DX_OK, "%s: %s", files[f], e.message);
    if (!sc) continue;
    DX_EXPECT_INT(sc->gen.nuser_shapes, 2);
    DX_EXPECT_INT(sc->gen.user_begin[1], 4);
    DX_EXPECT_INT(sc->gen.user_begin[2], 7);
    DX_EXPECT(shoelace(4, sc->gen.user_x, sc->gen.user_y) > 0); /* stored CCW */
    dx_gen_result r;
    DX_EXPECT_MSG(dx_generate(&sc->gen, &r, &e) == DX_OK, "%s", e.message);
    DX_EXPECT_INT(r.nshapes, 2);
    int seen[2] = {0, 0};
    for (int64_t k = 0; k < r.n; k++) {
      int s = r.shape[k], nv = r.nverts[k];
      const double *x = r.vx + r.begin[k], *y = r.vy + r.begin[k];
      seen[s]++;
      DX_EXPECT_INT(nv, s == 0 ? 4 : 3);
      /* scaled to the sampled size: area pi d^2 / 4 */
      DX_EXPECT_REL(shoelace(nv, x, y), M_PI / 4 * r.size[k] * r.size[k], 1e-9);
      DX_EXPECT_NEAR(min_edge_ratio(nv, x, y), s == 0 ? 0.5 : 0.6, 1e-9);
    }
    DX_EXPECT(seen[0] == 30 && seen[1] == 30);
    /* the resolved scene has the polygons inline, and reads back to them */
    char *json = NULL;
    DX_EXPECT(dx_scene_to_json(sc, &json, &e) == DX_OK);
    DX_EXPECT(json && strstr(json, "\"shape_polygons\"") && !strstr(json, "shapes_file"));
    dx_scene *back = NULL;
    DX_EXPECT_MSG(json && dx_scene_parse("resolved", json, NULL, 0, &back, &e) == DX_OK, "%s",
                  e.message);
    if (back) {
      DX_EXPECT_INT(back->gen.nuser_shapes, 2);
      for (int v = 0; v < 7; v++) {
        DX_EXPECT_NEAR(back->gen.user_x[v], sc->gen.user_x[v], 0);
        DX_EXPECT_NEAR(back->gen.user_y[v], sc->gen.user_y[v], 0);
      }
    }
    dx_scene_destroy(back);
    free(json);
    dx_gen_result_free(&r);
    dx_scene_destroy(sc);
  }
}

DX_TEST(generate_shapes_file_errors_name_file_and_line) {
  struct { const char *name, *text, *want; dx_status st; } cases[] = {
      {"bad.csv", "0,0, 1,0, 1,1, 0,1\n# comment\n0,0, 2,0, 1,0.2, 2,2, 0,2\n",
       "bad.csv:3: shape 1: not convex", DX_ERR_GEOMETRY},
      {"bad.csv", "0,0, 1,0, 2,0, 1,1\n", "bad.csv:1: shape 0: ", DX_ERR_GEOMETRY},
      {"bad.csv", "0,0, 1,0\n", "bad.csv:1: shape 0: 2 vertices", DX_ERR_GEOMETRY},
      {"bad.csv", "0,0, 1,0, 1\n", "bad.csv:1: 5 numbers", DX_ERR_SCENE},
      {"bad.csv", "0,0, 1,0, a,1\n", "bad.csv:1: field 5 is not a finite number", DX_ERR_SCENE},
      {"bad.csv", "# nothing\n", "no polygons", DX_ERR_SCENE},
      {"bad.json", "[\n [[0,0],[1,0],[1,1]],\n [[0,0],[1,0],[0.5,0.5],[1,1],[0,1]]\n]\n",
       "bad.json:3:", DX_ERR_GEOMETRY},
      {"bad.json", "[ [[0,0],[1,0],[1]] ]", "shapes[0][2]: expected [x, y]", DX_ERR_SCENE},
      {"bad.json", "{\"a\": 1}", "expected a list of polygons", DX_ERR_SCENE},
  };
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    write_file(cases[c].name, cases[c].text);
    char gen[512];
    snprintf(gen, sizeof gen,
             "\"shapes_file\": \"%s\", \"gradation\": {\"size\": [0.3, 0.5], \"passing\": [0, 100]}",
             cases[c].name);
    dx_scene *sc = NULL;
    dx_error e;
    dx_status st = load_gen_scene(gen, &sc, &e);
    DX_EXPECT_MSG(st == cases[c].st, "case %zu: status %d: %s", c, (int)st, e.message);
    DX_EXPECT_MSG(strstr(e.message, cases[c].want) && strstr(e.message, "generator.shapes_file"),
                  "case %zu: %s", c, e.message);
    dx_scene_destroy(sc);
  }
  /* inline polygons: the same checks, positioned in the scene */
  expect_load_fails("\"shape_polygons\": [[[0,0],[1,0],[0.5,0.1],[1,1],[0,1]]],"
                    " \"gradation\": {\"size\": [0.3, 0.5], \"passing\": [0, 100]}",
                    DX_ERR_GEOMETRY, "generator.shape_polygons[0]: not convex");
  write_file("ok.csv", "0,0, 1,0, 0,1\n");
  expect_load_fails("\"shapes_file\": \"ok.csv\", \"shape_polygons\": [[[0,0],[1,0],[0,1]]],"
                    " \"gradation\": {\"size\": [0.3, 0.5], \"passing\": [0, 100]}",
                    DX_ERR_SCENE, "not both");
}
