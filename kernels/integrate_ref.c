/* Reference leapfrog with local non-viscous (Cundall) damping.
 * Per component: a = (F - alpha |F| sign(v)) / m, v += a dt, x += v dt.
 * The damping force opposes the velocity and is a fixed fraction of the
 * out-of-balance force, so it vanishes at equilibrium and does not depend on
 * the velocity magnitude (no viscous drag on free flight with F = 0).
 * Kinematic particles have inv_mass = inv_inertia = 0: a = 0, they keep the
 * prescribed velocity and only move by it. */
#include "kernels.h"

static double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

void dx_integrate_ref(dx_particles *p, double dt, double alpha) {
  for (size_t k = 0; k < p->count; k++) {
    double ax = (p->fx[k] - alpha * (p->fx[k] < 0 ? -p->fx[k] : p->fx[k]) * sgn(p->vx[k])) * p->inv_mass[k];
    double ay = (p->fy[k] - alpha * (p->fy[k] < 0 ? -p->fy[k] : p->fy[k]) * sgn(p->vy[k])) * p->inv_mass[k];
    double aw = (p->torque[k] - alpha * (p->torque[k] < 0 ? -p->torque[k] : p->torque[k]) * sgn(p->omega[k])) *
                p->inv_inertia[k];
    p->vx[k] += ax * dt;
    p->vy[k] += ay * dt;
    p->omega[k] += aw * dt;
    p->x[k] += p->vx[k] * dt;
    p->y[k] += p->vy[k] * dt;
    p->theta[k] += p->omega[k] * dt;
  }
}
