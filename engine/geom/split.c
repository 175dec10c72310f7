/* Chord split of a convex polygon (see split.h). */
#include "engine/geom/split.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>

#include "engine/geom/polygon.h"

const char *dx_split_result_name(dx_split_result r) {
  switch (r) {
  case DX_SPLIT_OK: return "ok";
  case DX_SPLIT_DEGENERATE: return "degenerate";
  case DX_SPLIT_SLIVER: return "sliver";
  case DX_SPLIT_TOO_MANY_VERTS: return "too many vertices";
  }
  return "?";
}

/* Position of p on the boundary as a boundary coordinate s in [0, n):
 * vertex k is at s = k, a point on edge k -> k+1 at k + t.  Writes the
 * snapped point q and returns the distance from p to the boundary. */
static double locate(const double *px, const double *py, int n, const double p[2], double snap,
                     double *s, double q[2]) {
  double best = INFINITY;
  for (int k = 0; k < n; k++) {
    int k1 = (k + 1) % n;
    double ex = px[k1] - px[k], ey = py[k1] - py[k], l2 = ex * ex + ey * ey;
    double t = l2 > 0 ? ((p[0] - px[k]) * ex + (p[1] - py[k]) * ey) / l2 : 0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    double d = hypot(p[0] - px[k] - t * ex, p[1] - py[k] - t * ey);
    if (d < best) {
      best = d;
      double len = sqrt(l2);
      if (t * len <= snap) {
        *s = k, q[0] = px[k], q[1] = py[k];
      } else if ((1 - t) * len <= snap) {
        *s = k1, q[0] = px[k1], q[1] = py[k1];
      } else {
        *s = k + t, q[0] = px[k] + t * ex, q[1] = py[k] + t * ey;
      }
    }
  }
  return best;
}

/* Walks the boundary counter-clockwise from boundary coordinate s0 (point
 * q0) to s1 (point q1): q0, the vertices strictly between, q1.  Returns
 * the vertex count written (may exceed cap: then only cap are written). */
static int walk(const double *px, const double *py, int n, double s0, const double q0[2],
                double s1, const double q1[2], double *ox, double *oy, int cap) {
  int m = 0;
#define PUT(X, Y)          \
  do {                     \
    if (m < cap) {         \
      ox[m] = (X);         \
      oy[m] = (Y);         \
    }                      \
    m++;                   \
  } while (0)
  PUT(q0[0], q0[1]);
  double span = fmod(s1 - s0 + n, (double)n);
  int first = (int)floor(s0) + 1;
  for (int step = 0; step < n; step++) {
    int k = (first + step) % n;
    double d = fmod(k - s0 + 2.0 * n, (double)n);
    if (!(d > 0 && d < span)) break;
    PUT(px[k], py[k]);
  }
  PUT(q1[0], q1[1]);
#undef PUT
  return m;
}

static double min_edge(const double *x, const double *y, int n) {
  double m = INFINITY;
  for (int k = 0; k < n; k++) m = fmin(m, hypot(x[(k + 1) % n] - x[k], y[(k + 1) % n] - y[k]));
  return m;
}

dx_split_result dx_split_polygon(const double *px, const double *py, int n, const double p0[2],
                                 const double p1[2], double min_fraction, double *ax, double *ay,
                                 int *na, double *bx, double *by, int *nb) {
  *na = *nb = 0;
  double area, cx, cy, polar;
  dx_polygon_props(px, py, n, &area, &cx, &cy, &polar);
  double size = 2 * dx_polygon_radius(px, py, n, cx, cy);
  double s0, s1, q0[2], q1[2];
  double d0 = locate(px, py, n, p0, 1e-4 * size, &s0, q0);
  double d1 = locate(px, py, n, p1, 1e-4 * size, &s1, q1);
  if (d0 > 1e-3 * size || d1 > 1e-3 * size) return DX_SPLIT_DEGENERATE;
  /* equal ends cut nothing; ends on the closure of one edge leave a walk
   * with no vertex between them (a 2-gon), caught below */
  double span = fmod(s1 - s0 + n, (double)n);
  if (!(span > 0)) return DX_SPLIT_DEGENERATE;
  int ma = walk(px, py, n, s0, q0, s1, q1, ax, ay, DX_MAX_VERTS);
  int mb = walk(px, py, n, s1, q1, s0, q0, bx, by, DX_MAX_VERTS);
  *na = ma < DX_MAX_VERTS ? ma : DX_MAX_VERTS;
  *nb = mb < DX_MAX_VERTS ? mb : DX_MAX_VERTS;
  if (ma > DX_MAX_VERTS || mb > DX_MAX_VERTS) return DX_SPLIT_TOO_MANY_VERTS;
  if (ma < 3 || mb < 3) return DX_SPLIT_DEGENERATE;
  if (min_edge(ax, ay, ma) < 1e-6 * size || min_edge(bx, by, mb) < 1e-6 * size)
    return DX_SPLIT_DEGENERATE;
  double aa, ab, c0, c1, j;
  dx_polygon_props(ax, ay, ma, &aa, &c0, &c1, &j);
  dx_polygon_props(bx, by, mb, &ab, &c0, &c1, &j);
  if (!(aa > 0) || !(ab > 0)) return DX_SPLIT_DEGENERATE;
  if (aa < min_fraction * area || ab < min_fraction * area) return DX_SPLIT_SLIVER;
  return DX_SPLIT_OK;
}

/* ---- the chord closest to a crack path ------------------------------------- */

/* Signed area (m^2) of the polygon (x, y, n), positive counter-clockwise. */
static double signed_area(const double *x, const double *y, int n) {
  double a = 0;
  for (int k = 0; k < n; k++) {
    int k1 = k + 1 == n ? 0 : k + 1;
    a += x[k] * y[k1] - x[k1] * y[k];
  }
  return 0.5 * a;
}

/* Signed area of the part of the simple polygon (x, y, n) left of the line
 * a -> b: one Sutherland-Hodgman pass, which gives the right area for a
 * non-convex polygon too (its pieces may touch along the line: zero-area
 * edges, no error in the sum). */
static double area_left_of(const double *x, const double *y, int n, const double a[2],
                           const double b[2]) {
  double ex = b[0] - a[0], ey = b[1] - a[1], acc = 0, fx = 0, fy = 0, lx = 0, ly = 0;
  int m = 0;
  for (int k = 0; k < n; k++) {
    int k1 = k + 1 == n ? 0 : k + 1;
    double d0 = ex * (y[k] - a[1]) - ey * (x[k] - a[0]);
    double d1 = ex * (y[k1] - a[1]) - ey * (x[k1] - a[0]);
    double out[2][2];
    int no = 0;
    if (d0 >= 0) out[no][0] = x[k], out[no][1] = y[k], no++;
    if ((d0 >= 0) != (d1 >= 0)) {
      double t = d0 / (d0 - d1);
      out[no][0] = x[k] + t * (x[k1] - x[k]), out[no][1] = y[k] + t * (y[k1] - y[k]), no++;
    }
    for (int q = 0; q < no; q++) {
      if (m == 0) fx = out[q][0], fy = out[q][1];
      else acc += lx * out[q][1] - out[q][0] * ly;
      lx = out[q][0], ly = out[q][1];
      m++;
    }
  }
  if (m > 2) acc += lx * fy - fx * ly;
  return 0.5 * acc;
}

/* The point at arc length u (m) along the boundary of (px, py, n) from
 * vertex 0, counter-clockwise (u taken modulo the perimeter). */
static void point_at(const double *px, const double *py, int n, const double *cum, double u,
                     double q[2]) {
  double per = cum[n];
  u = fmod(u, per);
  if (u < 0) u += per;
  int k = 0;
  while (k + 1 < n && cum[k + 1] <= u) k++;
  int k1 = k + 1 == n ? 0 : k + 1;
  double len = cum[k + 1] - cum[k], t = len > 0 ? (u - cum[k]) / len : 0;
  q[0] = px[k] + t * (px[k1] - px[k]);
  q[1] = py[k] + t * (py[k1] - py[k]);
}

double dx_split_misassigned(const double *px, const double *py, int n, const double *x,
                            const double *y, int m, const double q0[2], const double q1[2]) {
  if (m < 2 || n < 3 || n > DX_MAX_VERTS) return NAN;
  double area, cx, cy, polar;
  dx_polygon_props(px, py, n, &area, &cx, &cy, &polar);
  double size = 2 * dx_polygon_radius(px, py, n, cx, cy);
  /* the path's side b: the boundary counter-clockwise from the path's end
   * to its start, then the path's interior points (for a straight path,
   * exactly fragment b of dx_split_polygon, left of start -> end) */
  double s0, s1, e0[2], e1[2], p0[2] = {x[0], y[0]}, p1[2] = {x[m - 1], y[m - 1]};
  locate(px, py, n, p0, 1e-4 * size, &s0, e0);
  locate(px, py, n, p1, 1e-4 * size, &s1, e1);
  int cap = DX_MAX_VERTS + 2 + m;
  double *rx = malloc(2 * (size_t)cap * sizeof *rx);
  if (!rx) return NAN;
  double *ry = rx + cap;
  int nr = walk(px, py, n, s1, p1, s0, p0, rx, ry, DX_MAX_VERTS + 2);
  if (nr > DX_MAX_VERTS + 2) nr = DX_MAX_VERTS + 2;
  for (int k = 1; k + 1 < m; k++) rx[nr] = x[k], ry[nr] = y[k], nr++;
  /* the chord's side b: left of q0 -> q1 */
  double path_b = signed_area(rx, ry, nr);
  double chord_b = area_left_of(px, py, n, q0, q1);
  double both = area_left_of(rx, ry, nr, q0, q1);
  free(rx);
  return fabs(path_b + chord_b - 2 * both);
}

double dx_split_best_chord(const double *px, const double *py, int n, const double *x,
                           const double *y, int m, double q0[2], double q1[2]) {
  double p0[2] = {x[0], y[0]}, p1[2] = {x[m - 1], y[m - 1]};
  q0[0] = p0[0], q0[1] = p0[1], q1[0] = p1[0], q1[1] = p1[1];
  if (m < 2 || n < 3 || n > DX_MAX_VERTS) return NAN;
  double best = dx_split_misassigned(px, py, n, x, y, m, p0, p1);
  if (!(best > 0)) return best; /* a straight path: its own chord */
  double cum[DX_MAX_VERTS + 1];
  cum[0] = 0;
  for (int k = 0; k < n; k++) {
    int k1 = k + 1 == n ? 0 : k + 1;
    cum[k + 1] = cum[k] + hypot(px[k1] - px[k], py[k1] - py[k]);
  }
  double per = cum[n];
  /* arc lengths of the path's ends */
  double u[2];
  for (int e = 0; e < 2; e++) {
    const double *p = e ? p1 : p0;
    double dbest = INFINITY;
    for (int k = 0; k < n; k++) {
      int k1 = k + 1 == n ? 0 : k + 1;
      double ex = px[k1] - px[k], ey = py[k1] - py[k], l2 = ex * ex + ey * ey;
      double t = l2 > 0 ? ((p[0] - px[k]) * ex + (p[1] - py[k]) * ey) / l2 : 0;
      t = t < 0 ? 0 : (t > 1 ? 1 : t);
      double d = hypot(p[0] - px[k] - t * ex, p[1] - py[k] - t * ey);
      if (d < dbest) dbest = d, u[e] = cum[k] + t * (cum[k + 1] - cum[k]);
    }
  }
  /* a coarse scan of end positions within a quarter of the perimeter of
   * the path's ends, then a pattern search from the best: the area is
   * continuous in the ends but not smooth, and has few local minima for
   * the paths XFEM grows (a few straight increments) */
  double bu0 = u[0], bu1 = u[1];
  const int G = 16;
  for (int a = -G; a <= G; a++)
    for (int b = -G; b <= G; b++) {
      double v0 = u[0] + 0.25 * per * a / G, v1 = u[1] + 0.25 * per * b / G, c0[2], c1[2];
      point_at(px, py, n, cum, v0, c0);
      point_at(px, py, n, cum, v1, c1);
      if (hypot(c1[0] - c0[0], c1[1] - c0[1]) < 0.05 * per) continue;
      double f = dx_split_misassigned(px, py, n, x, y, m, c0, c1);
      if (f < best) best = f, bu0 = v0, bu1 = v1;
    }
  for (double step = 0.25 * per / G; step > 1e-7 * per; step *= 0.5) {
    bool moved = true;
    while (moved) {
      moved = false;
      for (int d = 0; d < 4; d++) {
        double v0 = bu0 + (d == 0 ? step : d == 1 ? -step : 0);
        double v1 = bu1 + (d == 2 ? step : d == 3 ? -step : 0), c0[2], c1[2];
        point_at(px, py, n, cum, v0, c0);
        point_at(px, py, n, cum, v1, c1);
        if (hypot(c1[0] - c0[0], c1[1] - c0[1]) < 0.05 * per) continue;
        double f = dx_split_misassigned(px, py, n, x, y, m, c0, c1);
        if (f < best) best = f, bu0 = v0, bu1 = v1, moved = true;
      }
    }
  }
  if (bu0 != u[0] || bu1 != u[1]) {
    point_at(px, py, n, cum, bu0, q0);
    point_at(px, py, n, cum, bu1, q1);
  }
  return best;
}
