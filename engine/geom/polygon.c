/* Polygon area, centroid and second moment by the shoelace sums. */
#include "engine/geom/polygon.h"

#include <math.h>

void dx_polygon_props(const double *x, const double *y, int n, double *area, double *cx,
                      double *cy, double *polar) {
  const double ox = x[0], oy = y[0];
  double a = 0, sx = 0, sy = 0, ixx = 0, iyy = 0;
  for (int k = 0; k < n; k++) {
    int m = (k + 1) % n;
    double x0 = x[k] - ox, y0 = y[k] - oy, x1 = x[m] - ox, y1 = y[m] - oy;
    double c = x0 * y1 - x1 * y0;
    a += c;
    sx += (x0 + x1) * c;
    sy += (y0 + y1) * c;
    iyy += (x0 * x0 + x0 * x1 + x1 * x1) * c; /* integral of x^2 */
    ixx += (y0 * y0 + y0 * y1 + y1 * y1) * c; /* integral of y^2 */
  }
  a *= 0.5;
  double gx = sx / (6.0 * a), gy = sy / (6.0 * a);
  /* polar moment about the local origin, then shifted to the centroid */
  double j0 = (ixx + iyy) / 12.0;
  *area = a;
  *cx = gx + ox;
  *cy = gy + oy;
  *polar = j0 - a * (gx * gx + gy * gy);
}

double dx_polygon_radius(const double *x, const double *y, int n, double cx, double cy) {
  double r = 0;
  for (int k = 0; k < n; k++) r = fmax(r, hypot(x[k] - cx, y[k] - cy));
  return r;
}
