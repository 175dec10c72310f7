/* One pass over each particle, scalar reference (kernels.h, stages 5+6):
 * particle by particle, the reduction's body (reduce_common.h), gravity
 * and the leapfrog's body (integrate_common.h), in the order the stages
 * run them apart, so the bits are theirs.  Also gravity alone, for the
 * step whose stages stay apart (fragment bonds in between). */
#include "integrate_common.h"
#include "reduce_common.h"

void dx_gravity_ref(dx_particles *p, double gx, double gy) {
  for (size_t k = 0; k < p->count; k++) gravity_one(p, k, gx, gy);
}

void dx_reduce_advance_ref(dx_particles *p, const dx_contacts *c, const dx_incidence *inc,
                           const dx_advance_params *a) {
  for (size_t k = 0; k < p->count; k++) {
    reduce_one(p, c, inc, k);
    if (a->gravity) gravity_one(p, k, a->gx, a->gy);
    integrate_one(p, k, a->dt, a->alpha);
  }
}
