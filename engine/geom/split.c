/* Chord split of a convex polygon (see split.h). */
#include "engine/geom/split.h"

#include <math.h>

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
