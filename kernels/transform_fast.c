/* Fast: body-frame vertices to world frame.  OpenMP across particles, SIMD
 * across the vertices of a particle (the vertices past the last full vector
 * in one masked vector).  Same arithmetic as the reference, so bitwise
 * equal. */
#include <math.h>

#include "dispatch.h"
#include "transform_common.h"

void DX_FN(dx_transform_fast)(const dx_particles *p, dx_vertices *v);

void DX_FN(dx_transform_fast)(const dx_particles *p, dx_vertices *v) {
  const long np = (long)p->count;
#pragma omp parallel for schedule(static) if (np > DX_OMP_MIN_PARTICLES)
  for (long k = 0; k < np; k++) {
    const double c = cos(p->theta[k]), s = sin(p->theta[k]);
    const double x = p->x[k], y = p->y[k];
    const int32_t b = p->vert_begin[k], n = p->vert_count[k];
    int32_t q = b;
#if DX_W > 1
    const dx_wd wc = dx_set1(c), ws = dx_set1(s), wx0 = dx_set1(x), wy0 = dx_set1(y);
    for (; q + DX_W <= b + n; q += DX_W) {
      dx_wd lx = dx_load(v->lx + q), ly = dx_load(v->ly + q);
      dx_store(v->wx + q, dx_add(wx0, dx_sub(dx_mul(wc, lx), dx_mul(ws, ly))));
      dx_store(v->wy + q, dx_add(wy0, dx_add(dx_mul(ws, lx), dx_mul(wc, ly))));
    }
    /* the vertices past the last full vector in one masked vector: most
     * particles have fewer vertices than AVX-512's 8 lanes (a hexagon was
     * six scalar tails) */
    if (q < b + n) {
      const int r = b + n - q;
      dx_wd lx = dx_load_n(v->lx + q, r), ly = dx_load_n(v->ly + q, r);
      dx_store_n(v->wx + q, dx_add(wx0, dx_sub(dx_mul(wc, lx), dx_mul(ws, ly))), r);
      dx_store_n(v->wy + q, dx_add(wy0, dx_add(dx_mul(ws, lx), dx_mul(wc, ly))), r);
      q = b + n;
    }
#endif
    /* all the vertices in the scalar variant: the reference's body
     * (transform_common.h) */
    for (; q < b + n; q++) transform_vertex(v, q, x, y, c, s);
  }
}

DX_DISPATCH(void, dx_transform_fast, (const dx_particles *p, dx_vertices *v), (p, v))
