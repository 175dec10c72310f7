/* The particle generator (engine/input/generate.h, docs/generator.md).
 *
 * Three stages, each from its own random stream derived from the seed, so
 * that changing the count does not change the shapes:
 *   1. base shapes: random convex polygons around an ellipse, rejected until
 *      they are "angular but not degenerate", normalized to unit size (or the
 *      scene's own polygons, generator.shapes_file, normalized the same way);
 *   2. sizes: stratified inverse-CDF sampling of the NUMBER density implied
 *      by the MASS gradation (n(d) ~ m(d) / d^2 in 2D);
 *   3. placement: random sequential addition, largest first, random
 *      orientation, exact separating-axis test against the neighbours found
 *      in a uniform grid of cells. */
#include "engine/input/generate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"

_Static_assert(DX_GEN_MAX_VERTS <= DX_MAX_VERTS, "generated polygons must fit the world's storage");

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- acceptance rules for a base shape (unit size) ------------------- */
#define SHAPE_MAX_INTERIOR_DEG 170.0 /* every interior angle below this */
#define SHAPE_MIN_EDGE 0.05          /* edges at least 5 % of the size */
#define SHAPE_WIDTH_SLACK 0.7        /* min width / diameter >= 0.7 aspect_min */
#define SHAPE_TRIES 10000            /* tries per shape before giving up */
/* ---- placement -------------------------------------------------------- */
#define PLACE_TRIES 2000             /* random positions per particle */
/* Above this solid fraction no random placement can succeed: fail at once
 * (RSA of polydisperse convex particles jams around 0.55..0.65). */
#define PLACE_MAX_FRACTION 0.8

/* ---- PRNG: xoshiro256** seeded by splitmix64 (never rand()) ---------- */
typedef struct rng { uint64_t s[4]; } rng;

static uint64_t splitmix64(uint64_t *x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static void rng_seed(rng *r, uint64_t seed, uint64_t stream) {
  uint64_t x = seed ^ (stream * 0xD1B54A32D192ED03ull);
  for (int k = 0; k < 4; k++) r->s[k] = splitmix64(&x);
}

static inline uint64_t rotl(uint64_t v, int k) { return (v << k) | (v >> (64 - k)); }

static uint64_t rng_next(rng *r) {
  uint64_t *s = r->s;
  uint64_t out = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
  s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3];
  s[2] ^= t; s[3] = rotl(s[3], 45);
  return out;
}

/* uniform in [0, 1) with 53 random bits */
static double rng_u(rng *r) { return (double)(rng_next(r) >> 11) * 0x1.0p-53; }

/* uniform integer in [0, n) (n > 0); the modulo bias is < n / 2^64 */
static uint64_t rng_below(rng *r, uint64_t n) { return rng_next(r) % n; }

/* ---- validation --------------------------------------------------------- */
static dx_status validate(const dx_generator *g, dx_error *err) {
  if (g->count < 1)
    return dx_error_set(err, DX_ERR_SCENE, "generator.count: must be >= 1, got %lld",
                        (long long)g->count);
  if (g->shapes < 1)
    return dx_error_set(err, DX_ERR_SCENE, "generator.shapes: must be >= 1, got %d", g->shapes);
  if (g->min_verts < 3 || g->min_verts > DX_GEN_MAX_VERTS)
    return dx_error_set(err, DX_ERR_SCENE, "generator.min_vertices: must be in [3, %d], got %d",
                        DX_GEN_MAX_VERTS, g->min_verts);
  if (g->max_verts < g->min_verts || g->max_verts > DX_GEN_MAX_VERTS)
    return dx_error_set(err, DX_ERR_SCENE,
                        "generator.max_vertices: must be in [min_vertices = %d, %d], got %d",
                        g->min_verts, DX_GEN_MAX_VERTS, g->max_verts);
  if (!(g->aspect_min > 0 && g->aspect_min <= 1))
    return dx_error_set(err, DX_ERR_SCENE, "generator.aspect_min: must be in (0, 1], got %g",
                        g->aspect_min);
  if (g->ngrad < 1 || g->ngrad > DX_MAX_GRADATION)
    return dx_error_set(err, DX_ERR_SCENE, "generator.gradation: needs 1..%d points, got %d",
                        DX_MAX_GRADATION, g->ngrad);
  for (int k = 0; k < g->ngrad; k++) {
    double d = g->grad_size[k], p = g->grad_pass[k];
    if (!(isfinite(d) && d > 0))
      return dx_error_set(err, DX_ERR_SCENE, "generator.gradation.size[%d]: must be > 0 m, got %g",
                          k, d);
    if (k > 0 && !(d > g->grad_size[k - 1]))
      return dx_error_set(err, DX_ERR_SCENE,
                          "generator.gradation.size[%d]: sizes must increase, got %g after %g",
                          k, d, g->grad_size[k - 1]);
    if (!(p >= 0 && p <= 100))
      return dx_error_set(err, DX_ERR_SCENE,
                          "generator.gradation.passing[%d]: must be in [0, 100] %%, got %g", k, p);
    if (k > 0 && p < g->grad_pass[k - 1])
      return dx_error_set(err, DX_ERR_SCENE,
                          "generator.gradation.passing[%d]: must not decrease, got %g after %g",
                          k, p, g->grad_pass[k - 1]);
  }
  if (fabs(g->grad_pass[g->ngrad - 1] - 100) > 1e-9)
    return dx_error_set(err, DX_ERR_SCENE,
                        "generator.gradation.passing[%d]: the last point must be 100 %%, got %g",
                        g->ngrad - 1, g->grad_pass[g->ngrad - 1]);
  if (g->nuser_shapes < 0 || (g->nuser_shapes > 0 && !(g->user_begin && g->user_x && g->user_y)))
    return dx_error_set(err, DX_ERR_SCENE, "generator: %d given shapes without their vertices",
                        g->nuser_shapes);
  const double *r = g->region;
  for (int k = 0; k < 4; k++)
    if (!isfinite(r[k]))
      return dx_error_set(err, DX_ERR_SCENE, "generator.region[%d]: not finite (%g)", k, r[k]);
  if (!(r[2] > r[0] && r[3] > r[1]))
    return dx_error_set(err, DX_ERR_SCENE,
                        "generator.region: needs xmax > xmin and ymax > ymin, got [%g, %g, %g, %g]",
                        r[0], r[1], r[2], r[3]);
  return DX_OK;
}

/* ---- polygon helpers ---------------------------------------------------- */
static double cross3(double ox, double oy, double ax, double ay, double bx, double by) {
  return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox);
}

/* Convex hull (Andrew's monotone chain), CCW, collinear points dropped.
 * Writes at most n points to hx, hy; returns their number. */
static int hull(int n, const double *px, const double *py, double *hx, double *hy) {
  int idx[2 * DX_GEN_MAX_VERTS + 2], ord[DX_GEN_MAX_VERTS];
  for (int i = 0; i < n; i++) ord[i] = i;
  for (int i = 1; i < n; i++) { /* insertion sort by (x, y) */
    int v = ord[i], j = i - 1;
    while (j >= 0 && (px[ord[j]] > px[v] || (px[ord[j]] == px[v] && py[ord[j]] > py[v]))) {
      ord[j + 1] = ord[j];
      j--;
    }
    ord[j + 1] = v;
  }
  int m = 0;
  for (int i = 0; i < n; i++) { /* lower hull */
    int v = ord[i];
    while (m >= 2 && cross3(px[idx[m - 2]], py[idx[m - 2]], px[idx[m - 1]], py[idx[m - 1]],
                            px[v], py[v]) <= 0)
      m--;
    idx[m++] = v;
  }
  for (int i = n - 2, lo = m + 1; i >= 0; i--) { /* upper hull */
    int v = ord[i];
    while (m >= lo && cross3(px[idx[m - 2]], py[idx[m - 2]], px[idx[m - 1]], py[idx[m - 1]],
                             px[v], py[v]) <= 0)
      m--;
    idx[m++] = v;
  }
  m--; /* the first point is repeated at the end */
  for (int i = 0; i < m; i++) {
    hx[i] = px[idx[i]];
    hy[i] = py[idx[i]];
  }
  return m;
}

/* Area (shoelace, positive for CCW) and centroid. */
static double poly_area_centroid(int n, const double *x, const double *y, double *cx,
                                 double *cy) {
  double a = 0, sx = 0, sy = 0;
  for (int i = 0; i < n; i++) {
    int j = (i + 1) % n;
    double c = x[i] * y[j] - x[j] * y[i];
    a += c;
    sx += (x[i] + x[j]) * c;
    sy += (y[i] + y[j]) * c;
  }
  a *= 0.5;
  *cx = sx / (6 * a);
  *cy = sy / (6 * a);
  return a;
}

/* Tries to make one base shape; returns its vertex count (0 = rejected). */
static int shape_try(const dx_generator *g, rng *r, double *sx, double *sy) {
  int nv = g->min_verts + (int)rng_below(r, (uint64_t)(g->max_verts - g->min_verts + 1));
  double aspect = g->aspect_min + (1 - g->aspect_min) * rng_u(r);
  double t0 = 2 * M_PI * rng_u(r);
  double px[DX_GEN_MAX_VERTS], py[DX_GEN_MAX_VERTS];
  /* parametric angles spread around the ellipse with +-30 % jitter of their
   * spacing, and +-15 % radial jitter: angular, never a near-regular polygon */
  for (int k = 0; k < nv; k++) {
    double t = t0 + 2 * M_PI * (k + 0.6 * (rng_u(r) - 0.5)) / nv;
    double rad = 1 + 0.15 * (2 * rng_u(r) - 1);
    px[k] = rad * cos(t);
    py[k] = aspect * rad * sin(t);
  }
  int m = hull(nv, px, py, sx, sy);
  if (m < g->min_verts) return 0; /* the hull swallowed vertices */
  double cx, cy, a = poly_area_centroid(m, sx, sy, &cx, &cy);
  if (!(a > 0)) return 0;
  double scale = 1 / sqrt(4 * a / M_PI); /* equal-area diameter -> 1 */
  for (int k = 0; k < m; k++) {
    sx[k] = (sx[k] - cx) * scale;
    sy[k] = (sy[k] - cy) * scale;
  }
  /* interior angle < 170 deg <=> turning angle > 10 deg at every vertex */
  double min_turn = (180.0 - SHAPE_MAX_INTERIOR_DEG) * M_PI / 180.0;
  for (int k = 0; k < m; k++) {
    int kp = (k + m - 1) % m, kn = (k + 1) % m;
    double ax = sx[k] - sx[kp], ay = sy[k] - sy[kp];
    double bx = sx[kn] - sx[k], by = sy[kn] - sy[k];
    if (hypot(bx, by) < SHAPE_MIN_EDGE) return 0;
    if (atan2(ax * by - ay * bx, ax * bx + ay * by) < min_turn) return 0;
  }
  /* elongation: min caliper width over diameter (max vertex distance) */
  double diam = 0, width = INFINITY;
  for (int i = 0; i < m; i++)
    for (int j = i + 1; j < m; j++) diam = fmax(diam, hypot(sx[i] - sx[j], sy[i] - sy[j]));
  for (int k = 0; k < m; k++) {
    int kn = (k + 1) % m;
    double el = hypot(sx[kn] - sx[k], sy[kn] - sy[k]), w = 0;
    for (int i = 0; i < m; i++)
      w = fmax(w, cross3(sx[k], sy[k], sx[kn], sy[kn], sx[i], sy[i]) / el);
    width = fmin(width, w);
  }
  if (width < SHAPE_WIDTH_SLACK * g->aspect_min * diam) return 0;
  return m;
}

/* The scene's own shapes (generator.shapes_file / shape_polygons) as base
 * shapes: each moved to its centroid and scaled to unit equal-area diameter,
 * so that the size the generator samples for a particle is its size whatever
 * the units of the outline. */
static dx_status user_shapes(const dx_generator *g, dx_gen_result *out, dx_error *err) {
  int32_t off = 0;
  for (int s = 0; s < g->nuser_shapes; s++) {
    int32_t b = g->user_begin[s];
    int m = (int)(g->user_begin[s + 1] - b);
    out->shape_begin[s] = off;
    double cx, cy, a = poly_area_centroid(m, g->user_x + b, g->user_y + b, &cx, &cy);
    if (!(m >= 3 && m <= DX_GEN_MAX_VERTS && a > 0 && isfinite(a)))
      return dx_error_set(err, DX_ERR_SCENE,
                          "generator: given shape %d has %d vertices and area %g (needs 3..%d "
                          "vertices counter-clockwise, area > 0)",
                          s, m, a, DX_GEN_MAX_VERTS);
    double scale = 1 / sqrt(4 * a / M_PI); /* equal-area diameter -> 1 */
    for (int k = 0; k < m; k++) {
      out->shape_vx[off + k] = (g->user_x[b + k] - cx) * scale;
      out->shape_vy[off + k] = (g->user_y[b + k] - cy) * scale;
    }
    off += m;
  }
  out->shape_begin[g->nuser_shapes] = off;
  return DX_OK;
}

static dx_status make_shapes(const dx_generator *g, dx_gen_result *out, dx_error *err) {
  rng r;
  rng_seed(&r, g->seed, 1);
  int ns = g->nuser_shapes > 0 ? g->nuser_shapes : g->shapes;
  out->nshapes = ns;
  out->shape_begin = malloc(sizeof(int32_t) * (size_t)(ns + 1));
  out->shape_vx = malloc(sizeof(double) * (size_t)ns * DX_GEN_MAX_VERTS);
  out->shape_vy = malloc(sizeof(double) * (size_t)ns * DX_GEN_MAX_VERTS);
  if (!out->shape_begin || !out->shape_vx || !out->shape_vy)
    return dx_error_set(err, DX_ERR_NOMEM, "generator: no memory for %d base shapes", ns);
  if (g->nuser_shapes > 0) return user_shapes(g, out, err);
  int32_t off = 0;
  for (int s = 0; s < ns; s++) {
    out->shape_begin[s] = off;
    int m = 0;
    for (int t = 0; t < SHAPE_TRIES && !m; t++)
      m = shape_try(g, &r, out->shape_vx + off, out->shape_vy + off);
    if (!m)
      return dx_error_set(err, DX_ERR_SCENE,
                          "generator: no acceptable shape with %d..%d vertices and aspect_min %g "
                          "after %d tries (every interior angle < %g deg, edges >= %g of the "
                          "size): lower min_vertices or raise aspect_min",
                          g->min_verts, g->max_verts, g->aspect_min, SHAPE_TRIES,
                          SHAPE_MAX_INTERIOR_DEG, SHAPE_MIN_EDGE);
    off += m;
  }
  out->shape_begin[ns] = off;
  return DX_OK;
}

/* ---- sizes: mass gradation -> number density ----------------------------
 * With P(d) the mass fraction passing, linear in u = ln d on segment k with
 * slope c_k = dP/du, and a particle's mass ~ d^2 = e^{2u}, the number density
 * is n(u) ~ c_k e^{-2u}.  Segment k then holds the number weight
 * w_k = c_k (d_k^-2 - d_{k+1}^-2) / 2, and inside it d^-2 is uniform between
 * d_k^-2 and d_{k+1}^-2.  A non-zero first passing P_0 is a point mass at
 * d_0 of number weight P_0 / d_0^2. */
typedef struct size_law {
  int nseg;                       /* ngrad - 1 segments + 1 point mass */
  double w[DX_MAX_GRADATION + 1]; /* cumulative number weight, w[0] = 0 */
} size_law;

static void size_law_init(const dx_generator *g, size_law *L) {
  const double *d = g->grad_size, *p = g->grad_pass;
  L->nseg = g->ngrad; /* segment 0 = point mass at d_0, k >= 1 = [d_{k-1}, d_k] */
  L->w[0] = 0;
  L->w[1] = p[0] / (d[0] * d[0]);
  for (int k = 1; k < g->ngrad; k++) {
    double c = (p[k] - p[k - 1]) / log(d[k] / d[k - 1]);
    L->w[k + 1] = L->w[k] + 0.5 * c * (1 / (d[k - 1] * d[k - 1]) - 1 / (d[k] * d[k]));
  }
}

/* Inverse of the number CDF at q in [0, 1). */
static double size_law_inv(const dx_generator *g, const size_law *L, double q) {
  const double *d = g->grad_size;
  double t = q * L->w[L->nseg];
  int k = 0;
  while (k < L->nseg - 1 && (t >= L->w[k + 1] || L->w[k + 1] == L->w[k])) k++;
  if (k == 0) return d[0];
  double f = (t - L->w[k]) / (L->w[k + 1] - L->w[k]);
  f = fmin(fmax(f, 0), 1);
  double a = 1 / (d[k - 1] * d[k - 1]), b = 1 / (d[k] * d[k]);
  return fmin(fmax(1 / sqrt(a - f * (a - b)), d[k - 1]), d[k]);
}

double dx_gen_curve_passing(const dx_generator *g, double d) {
  const double *s = g->grad_size, *p = g->grad_pass;
  if (d < s[0]) return 0;
  for (int k = 1; k < g->ngrad; k++)
    if (d < s[k]) return p[k - 1] + (p[k] - p[k - 1]) * log(d / s[k - 1]) / log(s[k] / s[k - 1]);
  return 100;
}

double dx_gen_result_passing(const dx_gen_result *r, double d) {
  double below = 0, all = 0;
  for (int64_t i = 0; i < r->n; i++) {
    double m = r->size[i] * r->size[i];
    all += m;
    if (r->size[i] <= d) below += m;
  }
  return all > 0 ? 100 * below / all : 0;
}

/* ---- placement: uniform grid of cells, each a linked list of particles -- */
typedef struct grid {
  double x0, y0, h;       /* origin and cell size (m) */
  int64_t nx, ny;
  int64_t *head;          /* nx * ny, -1 = empty */
  int64_t *next;          /* per entry */
  int64_t *item;          /* per entry: particle index */
  int64_t nent, cap;
} grid;

static dx_status grid_add(grid *G, int64_t cell, int64_t p, dx_error *err) {
  if (G->nent == G->cap) {
    int64_t cap = G->cap ? 2 * G->cap : 1024;
    int64_t *nn = realloc(G->next, sizeof(int64_t) * (size_t)cap);
    if (!nn) return dx_error_set(err, DX_ERR_NOMEM, "generator: no memory for the grid");
    G->next = nn;
    int64_t *ni = realloc(G->item, sizeof(int64_t) * (size_t)cap);
    if (!ni) return dx_error_set(err, DX_ERR_NOMEM, "generator: no memory for the grid");
    G->item = ni;
    G->cap = cap;
  }
  G->item[G->nent] = p;
  G->next[G->nent] = G->head[cell];
  G->head[cell] = G->nent++;
  return DX_OK;
}

static int64_t clampi(int64_t v, int64_t lo, int64_t hi) { return v < lo ? lo : v > hi ? hi : v; }

static void grid_range(const grid *G, double lo, double hi, double o, int64_t n, int64_t *a,
                       int64_t *b) {
  *a = clampi((int64_t)floor((lo - o) / G->h), 0, n - 1);
  *b = clampi((int64_t)floor((hi - o) / G->h), 0, n - 1);
}

/* Exact test for convex CCW polygons: true when a separating axis exists
 * (an edge normal of either with a positive gap).  Touching is overlap. */
static int separated(int na, const double *ax, const double *ay, int nb, const double *bx,
                     const double *by) {
  for (int pass = 0; pass < 2; pass++) {
    for (int i = 0; i < na; i++) {
      int j = (i + 1) % na;
      double nx = ay[j] - ay[i], ny = -(ax[j] - ax[i]); /* outward for CCW */
      double amax = nx * ax[i] + ny * ay[i], bmin = INFINITY;
      for (int k = 0; k < nb; k++) bmin = fmin(bmin, nx * bx[k] + ny * by[k]);
      if (bmin > amax) return 1;
    }
    const double *tx = ax, *ty = ay;
    int tn = na;
    ax = bx; ay = by; na = nb;
    bx = tx; by = ty; nb = tn;
  }
  return 0;
}

static dx_status fail_region(const dx_generator *g, double need, const char *why,
                             dx_error *err) {
  const double *r = g->region;
  return dx_error_set(err, DX_ERR_SCENE,
                      "generator: the region [%g, %g, %g, %g] (%g m^2) cannot hold count = %lld "
                      "particles: they need solid fraction %.3g (%s); random sequential placement "
                      "jams near 0.55..0.6: enlarge generator.region or lower count or the "
                      "gradation sizes",
                      r[0], r[1], r[2], r[3], (r[2] - r[0]) * (r[3] - r[1]),
                      (long long)g->count, need, why);
}

static dx_status place(const dx_generator *g, dx_gen_result *o, dx_error *err) {
  rng r;
  rng_seed(&r, g->seed, 3);
  const int64_t n = o->n;
  const double X0 = g->region[0], Y0 = g->region[1], W = g->region[2] - X0,
               H = g->region[3] - Y0;
  dx_status st = DX_OK;
  grid G = {0};
  double *bb = malloc(sizeof(double) * 4 * (size_t)n); /* minx, miny, maxx, maxy */
  uint64_t *seen = calloc((size_t)n, sizeof(uint64_t));
  if (!bb || !seen) {
    st = dx_error_set(err, DX_ERR_NOMEM, "generator: no memory to place %lld particles",
                      (long long)n);
    goto done;
  }
  /* cell size: the mean bounding diameter, but at most ~2 cells a particle */
  double mean_d = 0;
  for (int64_t i = 0; i < n; i++) mean_d += o->size[i];
  mean_d = 1.3 * mean_d / (double)n; /* bounding diameter ~ 1.1..1.5 x size */
  G.h = fmax(mean_d, sqrt(W * H / (2.0 * (double)n)));
  G.x0 = X0;
  G.y0 = Y0;
  G.nx = (int64_t)ceil(W / G.h);
  G.ny = (int64_t)ceil(H / G.h);
  if (G.nx < 1) G.nx = 1;
  if (G.ny < 1) G.ny = 1;
  G.head = malloc(sizeof(int64_t) * (size_t)(G.nx * G.ny));
  if (!G.head) {
    st = dx_error_set(err, DX_ERR_NOMEM, "generator: no memory for the grid");
    goto done;
  }
  for (int64_t c = 0; c < G.nx * G.ny; c++) G.head[c] = -1;

  uint64_t stamp = 0;
  for (int64_t i = 0; i < n; i++) {
    const int s = o->shape[i];
    const int nv = o->nverts[i];
    const double *sx = o->shape_vx + o->shape_begin[s], *sy = o->shape_vy + o->shape_begin[s];
    const double d = o->size[i];
    double *wx = o->vx + o->begin[i], *wy = o->vy + o->begin[i];
    int placed = 0;
    for (int t = 0; t < PLACE_TRIES && !placed; t++) {
      double th = 2 * M_PI * rng_u(&r), c = cos(th), sn = sin(th);
      double rx[DX_GEN_MAX_VERTS], ry[DX_GEN_MAX_VERTS];
      double lx = INFINITY, ly = INFINITY, hx = -INFINITY, hy = -INFINITY;
      for (int k = 0; k < nv; k++) {
        rx[k] = d * (c * sx[k] - sn * sy[k]);
        ry[k] = d * (sn * sx[k] + c * sy[k]);
        lx = fmin(lx, rx[k]); hx = fmax(hx, rx[k]);
        ly = fmin(ly, ry[k]); hy = fmax(hy, ry[k]);
      }
      /* keep a margin of 1e-9 of the size inside the region against rounding */
      double eps = 1e-9 * d, fw = W - (hx - lx) - 2 * eps, fh = H - (hy - ly) - 2 * eps;
      if (fw <= 0 || fh <= 0) continue; /* this orientation does not fit */
      double px = X0 + eps - lx + fw * rng_u(&r), py = Y0 + eps - ly + fh * rng_u(&r);
      double qx[DX_GEN_MAX_VERTS], qy[DX_GEN_MAX_VERTS];
      for (int k = 0; k < nv; k++) {
        qx[k] = px + rx[k];
        qy[k] = py + ry[k];
      }
      double bx0 = px + lx, by0 = py + ly, bx1 = px + hx, by1 = py + hy;
      int64_t ia, ib, ja, jb;
      grid_range(&G, bx0, bx1, G.x0, G.nx, &ia, &ib);
      grid_range(&G, by0, by1, G.y0, G.ny, &ja, &jb);
      stamp++;
      int hit = 0;
      for (int64_t cj = ja; cj <= jb && !hit; cj++)
        for (int64_t ci = ia; ci <= ib && !hit; ci++)
          for (int64_t e = G.head[cj * G.nx + ci]; e >= 0 && !hit; e = G.next[e]) {
            int64_t j = G.item[e];
            if (seen[j] == stamp) continue;
            seen[j] = stamp;
            const double *b = bb + 4 * j;
            if (b[0] > bx1 || b[2] < bx0 || b[1] > by1 || b[3] < by0) continue;
            if (!separated(nv, qx, qy, o->nverts[j], o->vx + o->begin[j], o->vy + o->begin[j]))
              hit = 1;
          }
      if (hit) continue;
      memcpy(wx, qx, sizeof(double) * (size_t)nv);
      memcpy(wy, qy, sizeof(double) * (size_t)nv);
      o->x[i] = px;
      o->y[i] = py;
      o->theta[i] = th;
      double *b = bb + 4 * i;
      b[0] = bx0; b[1] = by0; b[2] = bx1; b[3] = by1;
      for (int64_t cj = ja; cj <= jb; cj++)
        for (int64_t ci = ia; ci <= ib; ci++)
          DX_GOTO(grid_add(&G, cj * G.nx + ci, i, err), done);
      placed = 1;
    }
    if (!placed) {
      char why[160];
      snprintf(why, sizeof why,
               "particle %lld of size %g m found no free place after %d tries", (long long)i,
               d, PLACE_TRIES);
      st = fail_region(g, o->solid_fraction, why, err);
      goto done;
    }
  }
done:
  free(bb);
  free(seen);
  free(G.head);
  free(G.next);
  free(G.item);
  return st;
}

/* ---- the whole ------------------------------------------------------------ */
void dx_gen_result_free(dx_gen_result *r) {
  if (!r) return;
  free(r->begin); free(r->nverts); free(r->vx); free(r->vy);
  free(r->x); free(r->y); free(r->theta); free(r->shape); free(r->size);
  free(r->shape_begin); free(r->shape_vx); free(r->shape_vy);
  memset(r, 0, sizeof *r);
}

dx_status dx_generate(const dx_generator *g, dx_gen_result *out, dx_error *err) {
  memset(out, 0, sizeof *out);
  DX_CHECK(validate(g, err));
  DX_CHECK(make_shapes(g, out, err));

  const int64_t n = g->count;
  const size_t un = (size_t)n;
  out->n = n;
  out->begin = malloc(sizeof(int64_t) * (un + 1));
  out->nverts = malloc(sizeof(int32_t) * un);
  out->x = malloc(sizeof(double) * un);
  out->y = malloc(sizeof(double) * un);
  out->theta = malloc(sizeof(double) * un);
  out->shape = malloc(sizeof(int32_t) * un);
  out->size = malloc(sizeof(double) * un);
  if (!out->begin || !out->nverts || !out->x || !out->y || !out->theta || !out->shape ||
      !out->size)
    return dx_error_set(err, DX_ERR_NOMEM, "generator: no memory for %lld particles",
                        (long long)n);

  /* sizes: stratified quantiles q_i = (i + U_i) / n of the number CDF give a
   * realized mass curve far closer to the request than independent draws
   * (the mass sits in the few largest particles).  Ascending in i, so the
   * placement order, largest first, is i -> n - 1 - i. */
  rng rs;
  rng_seed(&rs, g->seed, 2);
  size_law L;
  size_law_init(g, &L);
  for (int64_t i = 0; i < n; i++) {
    double q = ((double)i + rng_u(&rs)) / (double)n;
    out->size[n - 1 - i] = size_law_inv(g, &L, q);
  }
  /* shapes: each of the base shapes used about equally often (all of them
   * when count >= shapes), in a random order independent of size */
  for (int64_t i = 0; i < n; i++) out->shape[i] = (int32_t)(i % out->nshapes);
  for (int64_t i = n - 1; i > 0; i--) {
    int64_t j = (int64_t)rng_below(&rs, (uint64_t)(i + 1));
    int32_t t = out->shape[i];
    out->shape[i] = out->shape[j];
    out->shape[j] = t;
  }
  int64_t nvtot = 0;
  double area = 0;
  for (int64_t i = 0; i < n; i++) {
    int s = out->shape[i];
    out->nverts[i] = out->shape_begin[s + 1] - out->shape_begin[s];
    out->begin[i] = nvtot;
    nvtot += out->nverts[i];
    area += M_PI / 4 * out->size[i] * out->size[i];
  }
  out->begin[n] = nvtot;
  const double region_area = (g->region[2] - g->region[0]) * (g->region[3] - g->region[1]);
  out->solid_area = area;
  out->solid_fraction = area / region_area;
  if (out->solid_fraction > PLACE_MAX_FRACTION)
    return fail_region(g, out->solid_fraction, "above 0.8, which no random placement reaches", err);

  out->vx = malloc(sizeof(double) * (size_t)nvtot);
  out->vy = malloc(sizeof(double) * (size_t)nvtot);
  if (!out->vx || !out->vy)
    return dx_error_set(err, DX_ERR_NOMEM, "generator: no memory for %lld vertices",
                        (long long)nvtot);
  return place(g, out, err);
}
