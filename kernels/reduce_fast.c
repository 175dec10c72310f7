/* Fast force reduction: OpenMP across particles.  Each particle's sum runs
 * in the reference's order, so the result is bitwise equal to reduce_ref.c
 * whatever the threads; the gather-heavy inner loop (4..10 contacts) gains
 * nothing from SIMD lanes, so every variant runs the same scalar body. */
#include "dispatch.h"

void DX_FN(dx_reduce_fast)(dx_particles *p, const dx_contacts *c, const dx_incidence *inc);

void DX_FN(dx_reduce_fast)(dx_particles *p, const dx_contacts *c, const dx_incidence *inc) {
  const long np = (long)p->count;
#pragma omp parallel for schedule(static) if (np > 4096)
  for (long k = 0; k < np; k++) {
    double fx = 0.0, fy = 0.0, tq = 0.0;
    const double xk = p->x[k], yk = p->y[k];
    for (int32_t q = inc->off[k]; q < inc->off[k + 1]; q++) {
      int32_t m = inc->cidx[q];
      double sx = dx_contact_fx(c, (size_t)m), sy = dx_contact_fy(c, (size_t)m);
      if (c->i[m] == (int32_t)k) {
        sx = -sx;
        sy = -sy;
      }
      fx += sx;
      fy += sy;
      tq += (c->px[m] - xk) * sy - (c->py[m] - yk) * sx;
    }
    p->fx[k] = fx;
    p->fy[k] = fy;
    p->torque[k] = tq;
  }
}

DX_DISPATCH(void, dx_reduce_fast, (dx_particles *p, const dx_contacts *c, const dx_incidence *inc),
            (p, c, inc))
