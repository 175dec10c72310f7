/* The force sum of one particle, shared by the reference and the fast
 * reductions (kernels/reduce_ref.c, kernels/reduce_fast.c).  One definition
 * on purpose: floating-point addition is not associative, so the two agree
 * bit for bit only because both add a particle's contacts in this order
 * with these expressions (internal header, static inline: each kernel build
 * inlines it with its own instruction set; -ffp-contract=off keeps the
 * bits). */
#ifndef DX_KERNELS_REDUCE_COMMON_H
#define DX_KERNELS_REDUCE_COMMON_H

#include "kernels.h"

/* Sets p->fx, fy (N) and torque (N m, about the centroid) of particle k to
 * the resultant of its contacts cidx[off[k] .. off[k+1]-1], summed in that
 * (increasing) order.  Contact m's force (dx_contact_fx, _fy) acts on j at
 * (px, py) (m); i receives the opposite. */
static inline void reduce_one(dx_particles *p, const dx_contacts *c, const dx_incidence *inc,
                              size_t k) {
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
    tq += (c->px[m] - xk) * sy - (c->py[m] - yk) * sx; /* r x f */
  }
  p->fx[k] = fx;
  p->fy[k] = fy;
  p->torque[k] = tq;
}

#endif
