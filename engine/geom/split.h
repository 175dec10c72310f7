/* Splitting a convex polygon along a straight chord into two convex
 * fragments (DESIGN §5): the geometry only, no world state.  Internal
 * header (engine/, tests/). */
#ifndef DX_ENGINE_SPLIT_H
#define DX_ENGINE_SPLIT_H

#include "kernels/soa.h"

/* Outcome of a split attempt. */
typedef enum dx_split_result {
  DX_SPLIT_OK = 0,
  DX_SPLIT_DEGENERATE,    /* chord ends off the boundary, on one edge, or a fragment
                             with an edge shorter than 1e-6 of the size */
  DX_SPLIT_SLIVER,        /* a fragment below min_fraction of the parent's area */
  DX_SPLIT_TOO_MANY_VERTS /* a fragment with more than DX_MAX_VERTS vertices */
} dx_split_result;

/* Human-readable name of a result ("ok", "degenerate", "sliver", "too many vertices"). */
const char *dx_split_result_name(dx_split_result r);

/* Splits the convex counter-clockwise polygon (px, py, n) along the chord
 * p0-p1, whose ends must lie on the boundary within 1e-3 of the polygon's
 * size.  An end within 1e-4 of the size of a vertex is snapped to that
 * vertex; otherwise it is projected onto its edge, so both fragments are
 * convex and together they are exactly the parent (every vertex of the
 * parent lies in exactly one fragment, the two chord points in both).
 * Fragment a runs counter-clockwise from p0 to p1, fragment b from p1 to
 * p0; each gets up to DX_MAX_VERTS vertices (arrays of that size).  A
 * fragment whose area is below min_fraction of the parent's is a sliver:
 * refused (the outputs are still written, for the caller's message). */
dx_split_result dx_split_polygon(const double *px, const double *py, int n, const double p0[2],
                                 const double p1[2], double min_fraction, double *ax, double *ay,
                                 int *na, double *bx, double *by, int *nb);

/* Area (m^2) of the convex ccw polygon P (px, py, n) that the straight
 * chord q0 -> q1 and the polyline (x, y, m) put on different sides; the
 * polyline runs from a boundary point to another through P (a crack path),
 * the chord's ends lie on the boundary.  For the chord between the path's
 * own ends it is the area between path and chord.  NAN for m < 2. */
double dx_split_misassigned(const double *px, const double *py, int n, const double *x,
                            const double *y, int m, const double q0[2], const double q1[2]);

/* The straight chord (ends q0, q1 on P's boundary) that minimises
 * dx_split_misassigned for the path (x, y, m): a scan of end positions
 * within a quarter of the perimeter of the path's ends, refined by a
 * pattern search; never worse than the path's own chord, which it returns
 * for a straight path.  Returns the area (m^2). */
double dx_split_best_chord(const double *px, const double *py, int n, const double *x,
                           const double *y, int m, double q0[2], double q1[2]);

#endif
