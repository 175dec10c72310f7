/* Geometry the reference and fast narrow phases share (kernels/narrow_ref.c,
 * kernels/narrow_fast.c).  One definition on purpose: the fast kernel's
 * results agree with the reference's to rounding only because it computes
 * side values and the overlap's area and centroid with these very
 * expressions (internal header, static inline: each kernel build inlines
 * it with its own instruction set; -ffp-contract=off keeps the bits). */
#ifndef DX_KERNELS_NARROW_COMMON_H
#define DX_KERNELS_NARROW_COMMON_H

#include "kernels.h"

/* Side of p relative to the directed line a -> a + e: > 0 left (inside). */
static inline double side_of(double ax, double ay, double ex, double ey, double px, double py) {
  return ex * (py - ay) - ey * (px - ax);
}

/* Pair k has no overlap: every output zero. */
static inline void write_zero(dx_overlap *out, size_t k) {
  out->area[k] = out->cx[k] = out->cy[k] = 0;
  if (out->ax) out->ax[k] = out->ay[k] = out->bx[k] = out->by[k] = 0;
  out->chord[k] = out->nx[k] = out->ny[k] = 0;
}

/* Writes the overlap of pair k, computed in coordinates relative to
 * (ox, oy) (m): area (m^2), centroid c, chord a -> b of length L, unit
 * normal n.  The chord end points only where the output has them. */
static inline void write_overlap(dx_overlap *out, size_t k, double ox, double oy, double area,
                                 double cx, double cy, double ax, double ay, double bx,
                                 double by, double L, double nx, double ny) {
  out->area[k] = area;
  out->cx[k] = cx + ox;
  out->cy[k] = cy + oy;
  if (out->ax) { /* optional: only the energy law uses the end points */
    out->ax[k] = ax + ox;
    out->ay[k] = ay + oy;
    out->bx[k] = bx + ox;
    out->by[k] = by + oy;
  }
  out->chord[k] = L;
  out->nx[k] = nx;
  out->ny[k] = ny;
}

/* Area and centroid of the convex polygon (x, y), m vertices, by the fan
 * from vertex 0 (relative coordinates: no cancellation far from the
 * origin).  Returns 0 for a degenerate polygon (area not positive, or below
 * 1e-12 of its bounding box: a sliver of rounding); else 1 with *area (m^2)
 * and the centroid (*cx, *cy) (m). */
static inline int fan_area_centroid(const double *x, const double *y, int m, double *area,
                                    double *cx, double *cy) {
  double x0 = x[0], y0 = y[0];
  double a2 = 0, sx = 0, sy = 0;
  double minx = x0, maxx = x0, miny = y0, maxy = y0;
  for (int v = 1; v + 1 < m; v++) {
    double ux = x[v] - x0, uy = y[v] - y0;
    double wx = x[v + 1] - x0, wy = y[v + 1] - y0;
    double c = ux * wy - wx * uy;
    a2 += c;
    sx += (ux + wx) * c;
    sy += (uy + wy) * c;
  }
  for (int v = 1; v < m; v++) { /* not fmin/fmax: those are libm calls here */
    double px = x[v], py = y[v];
    minx = px < minx ? px : minx;
    maxx = px > maxx ? px : maxx;
    miny = py < miny ? py : miny;
    maxy = py > maxy ? py : maxy;
  }
  double a = 0.5 * a2;
  if (!(a > 0) || !(a > 1e-12 * (maxx - minx) * (maxy - miny))) return 0;
  *area = a;
  *cx = x0 + sx / (3 * a2);
  *cy = y0 + sy / (3 * a2);
  return 1;
}

#endif
