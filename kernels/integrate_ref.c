/* Reference leapfrog with local non-viscous (Cundall) damping.
 * Per component: a = (F - alpha |F| sign(v)) / m, v += a dt, x += v dt.
 * The damping force opposes the velocity and is a fixed fraction of the
 * out-of-balance force, so it vanishes at equilibrium and does not depend on
 * the velocity magnitude (no viscous drag on free flight with F = 0).
 * Kinematic particles have inv_mass = inv_inertia = 0: a = 0, they keep the
 * prescribed velocity and only move by it. */
#include "integrate_common.h"

void dx_integrate_ref(dx_particles *p, double dt, double alpha) {
  for (size_t k = 0; k < p->count; k++) integrate_one(p, k, dt, alpha);
}
