/* The geometry rules for a user-given convex polygon (see polygon_check.h). */
#include "engine/geom/polygon_check.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>

#include "kernels/soa.h"

static const double TWO_PI = 6.283185307179586;

dx_status dx_polygon_check(int n, const double *x, const double *y, double *ox, double *oy,
                           char *why, size_t nwhy) {
  if (n < 3) {
    snprintf(why, nwhy, "a polygon needs at least 3 vertices, got %d", n);
    return DX_ERR_GEOMETRY;
  }
  if (n > DX_MAX_VERTS) {
    snprintf(why, nwhy, "too many vertices: %d (at most %d)", n, DX_MAX_VERTS);
    return DX_ERR_GEOMETRY;
  }
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (int i = 0; i < n; i++) {
    if (!isfinite(x[i]) || !isfinite(y[i])) {
      snprintf(why, nwhy, "vertex %d is not finite (%g, %g)", i, x[i], y[i]);
      return DX_ERR_GEOMETRY;
    }
    xmin = fmin(xmin, x[i]);
    xmax = fmax(xmax, x[i]);
    ymin = fmin(ymin, y[i]);
    ymax = fmax(ymax, y[i]);
  }
  double diag = hypot(xmax - xmin, ymax - ymin);
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++)
      if (hypot(x[j] - x[i], y[j] - y[i]) <= DX_POLY_COINCIDE * diag) {
        snprintf(why, nwhy, "repeated vertex (vertices %d and %d coincide at (%g, %g))", i, j,
                 x[i], y[i]);
        return DX_ERR_GEOMETRY;
      }
  /* shoelace relative to vertex 0 so far-away coordinates keep their digits */
  double a2 = 0;
  for (int i = 1; i + 1 < n; i++)
    a2 += (x[i] - x[0]) * (y[i + 1] - y[0]) - (x[i + 1] - x[0]) * (y[i] - y[0]);
  if (!(fabs(0.5 * a2) > DX_POLY_AREA * diag * diag)) {
    snprintf(why, nwhy, "degenerate: zero area (%g m^2 for a bounding box diagonal of %g m)",
             fabs(0.5 * a2), diag);
    return DX_ERR_GEOMETRY;
  }
  bool reversed = a2 < 0;
  for (int i = 0; i < n; i++) {
    int s = reversed ? n - 1 - i : i;
    ox[i] = x[s];
    oy[i] = y[s];
  }
  /* Every turn of the CCW boundary must be strictly to the left, and all
   * turns together exactly one turn: a star (pentagram) turns left at every
   * vertex but twice around. */
  double turning = 0;
  for (int i = 0; i < n; i++) {
    int p = (i + n - 1) % n, q = (i + 1) % n;
    double ex1 = ox[i] - ox[p], ey1 = oy[i] - oy[p];
    double ex2 = ox[q] - ox[i], ey2 = oy[q] - oy[i];
    double cr = ex1 * ey2 - ey1 * ex2, dot = ex1 * ex2 + ey1 * ey2;
    double len = hypot(ex1, ey1) * hypot(ex2, ey2);
    int orig = reversed ? n - 1 - i : i;
    if (fabs(cr) <= DX_POLY_COLLINEAR * len) {
      if (dot > 0)
        snprintf(why, nwhy, "vertex %d is collinear with its neighbours (remove it)", orig);
      else
        snprintf(why, nwhy, "not convex (the boundary folds back at vertex %d)", orig);
      return DX_ERR_GEOMETRY;
    }
    if (cr < 0) {
      snprintf(why, nwhy, "not convex (turn at vertex %d is clockwise)", orig);
      return DX_ERR_GEOMETRY;
    }
    turning += atan2(cr, dot);
  }
  if (fabs(turning - TWO_PI) > 1e-6) {
    snprintf(why, nwhy, "self-intersecting (the boundary winds %.0f times around)",
             turning / TWO_PI);
    return DX_ERR_GEOMETRY;
  }
  return DX_OK;
}
