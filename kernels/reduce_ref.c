/* Reference force reduction: each particle sums the forces of its contacts
 * in increasing contact order (the CSR incidence fixes the order, so the sum
 * is the same for any thread count).  The force on j is (fx, fy) at (px, py),
 * derived from fn, ft and the normal (dx_contact_fx); i receives the
 * opposite. */
#include "kernels.h"

void dx_reduce_ref(dx_particles *p, const dx_contacts *c, const dx_incidence *inc) {
  for (size_t k = 0; k < p->count; k++) {
    double fx = 0.0, fy = 0.0, tq = 0.0;
    for (int32_t q = inc->off[k]; q < inc->off[k + 1]; q++) {
      int32_t m = inc->cidx[q];
      double sx = dx_contact_fx(c, (size_t)m), sy = dx_contact_fy(c, (size_t)m);
      if (c->i[m] == (int32_t)k) {
        sx = -sx;
        sy = -sy;
      }
      fx += sx;
      fy += sy;
      tq += (c->px[m] - p->x[k]) * sy - (c->py[m] - p->y[k]) * sx;
    }
    p->fx[k] = fx;
    p->fy[k] = fy;
    p->torque[k] = tq;
  }
}
