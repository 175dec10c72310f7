/* Validation of user-given polygons (scene particles and walls). */
#ifndef DX_ENGINE_POLYGON_CHECK_H
#define DX_ENGINE_POLYGON_CHECK_H

#include <stddef.h>

#include "dexfem/dexfem.h"

/* Relative tolerances of the rules, with D the diagonal of the polygon's
 * bounding box: two vertices closer than DX_POLY_COINCIDE * D coincide; an
 * area below DX_POLY_AREA * D^2 is zero; a vertex whose turn has
 * |sin(angle)| below DX_POLY_COLLINEAR is collinear with its neighbours. */
#define DX_POLY_COINCIDE 1e-12
#define DX_POLY_AREA 1e-12
#define DX_POLY_COLLINEAR 1e-9

/* Checks the polygon (x[i], y[i]), i < n, against the geometry rules of
 * docs/scene-format.md: 3..DX_MAX_VERTS vertices, all finite, none repeated,
 * nonzero area, strictly convex (collinear vertices are rejected, not
 * removed), a simple boundary (total turning exactly one turn).  On success
 * writes the polygon in counter-clockwise order to ox, oy (room for
 * DX_MAX_VERTS each; the same vertices, reversed if it was clockwise) and
 * returns DX_OK.  Otherwise returns DX_ERR_GEOMETRY and writes the broken
 * rule to why, e.g. "not convex (turn at vertex 2 is clockwise)"; vertex
 * numbers are 0-based indices into the input. */
dx_status dx_polygon_check(int n, const double *x, const double *y, double *ox, double *oy,
                           char *why, size_t nwhy);

#endif
