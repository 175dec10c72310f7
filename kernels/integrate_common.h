/* The leapfrog step of one particle, shared by the reference and the fast
 * integrators (kernels/integrate_ref.c, and the scalar tail and fallback of
 * kernels/integrate_fast.c).  One definition on purpose: the fast kernel's
 * lanes (its damp()) agree with the reference bit for bit only because
 * they follow these expressions operation for operation, so the scalar
 * paths must not drift apart (internal header, static inline: each kernel
 * build inlines it with its own instruction set; -ffp-contract=off keeps
 * the bits).  The scheme is described at the top of
 * kernels/integrate_ref.c. */
#ifndef DX_KERNELS_INTEGRATE_COMMON_H
#define DX_KERNELS_INTEGRATE_COMMON_H

#include "kernels.h"

/* sign(v): 1, -1, or 0 for v = 0 (and NaN) - no damping without motion */
static inline double sign_of(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

/* |f| by a compare, not fabs(): the lanes do the same select, and -0 stays
 * -0 in both */
static inline double abs_of(double f) { return f < 0 ? -f : f; }

/* The local damping force alpha |f| sign(v) (N or N m: the unit of f),
 * opposing the velocity v; alpha is dimensionless. */
static inline double damping(double f, double v, double alpha) {
  return alpha * abs_of(f) * sign_of(v);
}

/* One step dt (s) of particle k: a = (F - damping) / m (inv_mass, 1/kg;
 * for the rotation torque and inv_inertia, 1/(kg m^2)), v += a dt, then
 * x += v dt with the new v.  Kinematic particles have inv_mass =
 * inv_inertia = 0: they keep their velocity and only move by it. */
static inline void integrate_one(dx_particles *p, size_t k, double dt, double alpha) {
  double ax = (p->fx[k] - damping(p->fx[k], p->vx[k], alpha)) * p->inv_mass[k];
  double ay = (p->fy[k] - damping(p->fy[k], p->vy[k], alpha)) * p->inv_mass[k];
  double aw = (p->torque[k] - damping(p->torque[k], p->omega[k], alpha)) * p->inv_inertia[k];
  p->vx[k] += ax * dt;
  p->vy[k] += ay * dt;
  p->omega[k] += aw * dt;
  p->x[k] += p->vx[k] * dt;
  p->y[k] += p->vy[k] * dt;
  p->theta[k] += p->omega[k] * dt;
}

/* Gravity on particle k: m (gx, gy) (N) added to its force, unless it is
 * kinematic (walls move by prescription). */
static inline void gravity_one(dx_particles *p, size_t k, double gx, double gy) {
  if (p->flags[k] & DX_PF_KINEMATIC) return;
  p->fx[k] += p->mass[k] * gx;
  p->fy[k] += p->mass[k] * gy;
}

#endif
