/* The particle generator: `shapes` random convex angular base polygons,
 * sizes drawn so that the MASS distribution follows the gradation curve, and
 * a non-overlapping random placement inside a rectangular region (paper
 * section 4: ~1000 particles of 20 shapes).  docs/generator.md explains the
 * choices (size definition, mass -> number conversion, placement).
 *
 * Size: a particle's "size" d is the diameter of the circle of equal area,
 * d = sqrt(4 A / pi) (m).  The gradation's sizes are read the same way, so
 * the mass of a particle is exactly rho t pi d^2 / 4 and "percent passing by
 * mass at size s" is the mass share of the particles with d <= s. */
#ifndef DX_ENGINE_GENERATE_H
#define DX_ENGINE_GENERATE_H

#include <stdint.h>

#include "dexfem/dexfem.h"
#include "engine/input/scene.h"

/* Most vertices of one generated polygon (the scene allows 3..12). */
#define DX_GEN_MAX_VERTS 12

/* What dx_generate produces.  Particles are stored largest first (the
 * placement order).  Polygon k has the world-frame vertices
 * vx[begin[k] .. begin[k] + nverts[k] - 1] (counter-clockwise); it is the
 * base shape shape[k] scaled by size[k], rotated by theta[k] and moved to its
 * centroid (x[k], y[k]). */
typedef struct dx_gen_result {
  int64_t n;               /* particles */
  int64_t *begin;          /* n + 1 offsets into vx, vy */
  int32_t *nverts;         /* n, in [min_verts, max_verts] */
  double *vx, *vy;         /* begin[n] vertices, world frame (m) */
  double *x, *y;           /* centroid (m) */
  double *theta;           /* orientation of the base shape (rad) */
  int32_t *shape;          /* base shape index in [0, nshapes) */
  double *size;            /* equal-area diameter (m) */
  /* base shapes: unit size (equal-area diameter 1, area pi/4), centroid at
   * the origin, counter-clockwise */
  int nshapes;
  int32_t *shape_begin;    /* nshapes + 1 offsets into shape_vx, shape_vy */
  double *shape_vx, *shape_vy;
  double solid_area;       /* sum of the particle areas (m^2) */
  double solid_fraction;   /* solid_area / region area */
} dx_gen_result;

/* Generates g->count particles.  Validates g (status DX_ERR_SCENE with a
 * message naming the generator key); fails with DX_ERR_SCENE, naming count,
 * region and the solid fraction needed, when the region cannot hold them.
 * Deterministic: the same g (seed included) gives bitwise the same result.
 * *out is overwritten; free it with dx_gen_result_free (also on failure). */
dx_status dx_generate(const dx_generator *g, dx_gen_result *out, dx_error *err);
/* Frees the arrays and zeroes *r; r may be NULL. */
void dx_gen_result_free(dx_gen_result *r);

/* The requested curve: percent passing by mass at size d (m), interpolated
 * linearly in log(size) between the gradation points, 100 at and above the
 * last size, 0 below the first (the mass share the first point says passes
 * it is generated at exactly the first size: the curve says no more). */
double dx_gen_curve_passing(const dx_generator *g, double d);
/* The realized curve: percent (by mass, i.e. by area) of the generated
 * particles with size <= d. */
double dx_gen_result_passing(const dx_gen_result *r, double d);

#endif
