/* Geometry the reference and fast narrow phases share (kernels/narrow_ref.c,
 * kernels/narrow_fast.c).  One definition on purpose: the fast kernel's
 * results agree with the reference's to rounding only because it computes
 * side values and the overlap's area and centroid with these very
 * expressions (internal header, static inline: each kernel build inlines
 * it with its own instruction set; -ffp-contract=off keeps the bits). */
#ifndef DX_KERNELS_NARROW_COMMON_H
#define DX_KERNELS_NARROW_COMMON_H

#include <math.h>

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

/* ---- The two-crossing overlap of kernels/narrow_fast.c (its step 4),
 * shared with the memory's reference (kernels/narrow_cached_ref.c) so that
 * both compute it with the very same operations. */

/* The point where i's edge p -> q crosses j's edge line a -> a + e, by the
 * clip's formula t = s_p / (s_p - s_q) (local coordinates, m). */
static inline void cross_point(double ax, double ay, double ex, double ey, double px, double py,
                               double qx, double qy, double *x, double *y) {
  const double sp = side_of(ax, ay, ex, ey, px, py);
  const double sq = side_of(ax, ay, ex, ey, qx, qy);
  const double t = sp / (sp - sq);
  *x = px + t * (qx - px);
  *y = py + t * (qy - py);
}

/* The lanes of an 8-lane sum added in the fast kernels' one fixed tree. */
static inline double tree8(const double *l) {
  return ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]));
}

/* The end of the two-crossing case: r = the lane sums over the two runs of
 * the fan from E (r[0] twice the area, m^2; r[1], r[2] the first moments
 * times 6, m^3; r[3] an L1 bound of the overlap's perimeter, m), then the
 * two pieces at X (i's vertex aX -> X and X -> j's vertex bX + 1, each
 * times hi or hj, exactly 1 or 0 as its run is empty or not).  Writes pair
 * k and returns 1, or returns 0 when the reference must decide (an area
 * near its noise threshold, a zero chord). */
static inline int finish_two_crossings(const double r[4], double Ex, double Ey, double Xx,
                                       double Xy, double iax, double iay, double jbx, double jby,
                                       double hi, double hj, double ox, double oy,
                                       dx_overlap *out, size_t k) {
  double a2, sx, sy;
  {
    const double ux = iax - Ex, uy = iay - Ey, wx = Xx - Ex, wy = Xy - Ey;
    const double c = (ux * wy - wx * uy) * hi;
    a2 = r[0] + c;
    sx = r[1] + (ux + wx) * c;
    sy = r[2] + (uy + wy) * c;
  }
  {
    const double ux = Xx - Ex, uy = Xy - Ey, wx = jbx - Ex, wy = jby - Ey;
    const double c = (ux * wy - wx * uy) * hj;
    a2 += c;
    sx += (ux + wx) * c;
    sy += (uy + wy) * c;
  }
  /* The reference drops an overlap of area <= 1e-12 w h (w, h: its bounding
   * box) as rounding noise.  w h <= ((w + h) / 2)^2 <= per^2 / 16, so above
   * 1e-12 per^2 / 16 the reference keeps it too; at or below, the
   * reference decides (a sliver 1e-12 of its length thin, or less). */
  if (!(a2 > 0.125e-12 * (r[3] * r[3]))) return 0;
  const double dx = Ex - Xx, dy = Ey - Xy;
  const double L = sqrt(dx * dx + dy * dy);
  if (!(L > 0)) return 0;
  /* two divisions rather than four: the divider, not the adders, is the
   * scarce unit here (with the two of t, and the square root) */
  const double inv3a = 1 / (3 * a2), invL = 1 / L;
  write_overlap(out, k, ox, oy, 0.5 * a2, Ex + sx * inv3a, Ey + sy * inv3a, Xx, Xy, Ex, Ey, L,
                -dy * invL, dx * invL);
  return 1;
}

/* The runs of the two-crossing overlap as lane masks: Ri = i's vertices
 * (aE, aX], Rj = j's vertices (bX, bE] (cyclic), no branch (which way a run
 * wraps is a coin toss from pair to pair). */
static inline void two_crossing_runs(int aE, int bE, int aX, int bX, int ni, int nj,
                                     unsigned *Ri, unsigned *Rj) {
  const unsigned fulli = (1u << ni) - 1u, fullj = (1u << nj) - 1u;
  const unsigned di = ((2u << aX) - 1u) ^ ((2u << aE) - 1u);
  const unsigned dj = ((2u << bE) - 1u) ^ ((2u << bX) - 1u);
  *Ri = di ^ (fulli & (0u - (unsigned)(aX < aE)));
  *Rj = dj ^ (fullj & (0u - (unsigned)(bE < bX)));
}

#endif
