/* The body-to-world map of one vertex, shared by the reference and the
 * fast transforms (kernels/transform_ref.c, and the scalar tail and
 * fallback of kernels/transform_fast.c).  One definition on purpose: the
 * fast kernel's lanes agree with the reference bit for bit only because
 * they evaluate this expression in this order, so the scalar paths must not
 * drift apart (internal header, static inline: each kernel build inlines it
 * with its own instruction set; -ffp-contract=off keeps the bits). */
#ifndef DX_KERNELS_TRANSFORM_COMMON_H
#define DX_KERNELS_TRANSFORM_COMMON_H

#include "kernels.h"

/* World position of vertex q of a particle at centroid (x, y) (m) turned
 * by theta, c = cos(theta), s = sin(theta): w = x + R(theta) l, the body
 * frame offset l (m) rotated first, then added to the centroid. */
static inline void transform_vertex(dx_vertices *v, int32_t q, double x, double y, double c,
                                    double s) {
  v->wx[q] = x + (c * v->lx[q] - s * v->ly[q]);
  v->wy[q] = y + (s * v->lx[q] + c * v->ly[q]);
}

#endif
