/* Reference contact law, one contact at a time.
 *
 * Normal force (N, >= 0, pushes j along n):
 *   poly:   fn = kn A / L            at the overlap centroid (A/L is the mean depth)
 *   energy: fn = kn A L / l0^2       at the chord midpoint; the potential
 *           W(A) = kn A^2 / (2 l0^2) and dA/dx_j = -L n make it conservative
 * plus optional viscous damping -cn vn (vn = relative normal velocity,
 * positive when separating), never making fn negative.
 * Tangential: incremental spring ft -= ks vt dt along t = (-ny, nx), capped
 * at mu fn (Coulomb); in 2D the scalar ft needs no rotation when the contact
 * frame turns.  A pair without overlap has no force and loses its history. */
#include "kernels.h"

void dx_forces_ref(const dx_particles *p, const dx_overlap *ov,
                   const dx_contact_params *cp, dx_contacts *c) {
  for (size_t k = 0; k < c->count; k++) {
    double A = ov->area[k];
    if (!(A > 0.0)) {
      c->area[k] = 0.0;
      c->fn[k] = c->ft[k] = 0.0;
      c->slip[k] = 0;
      c->age[k] = 0;
      continue;
    }
    double nx = ov->nx[k], ny = ov->ny[k], L = ov->chord[k];
    double fel, px, py;
    if (cp->law == DX_LAW_POLY) {
      fel = cp->kn[k] * A / L;
      px = ov->cx[k];
      py = ov->cy[k];
    } else {
      fel = cp->kn[k] * A * L / (c->l0[k] * c->l0[k]);
      px = 0.5 * (ov->ax[k] + ov->bx[k]);
      py = 0.5 * (ov->ay[k] + ov->by[k]);
    }
    int32_t i = c->i[k], j = c->j[k];
    /* velocity of each body at the contact point: v + omega x r */
    double vix = p->vx[i] - p->omega[i] * (py - p->y[i]);
    double viy = p->vy[i] + p->omega[i] * (px - p->x[i]);
    double vjx = p->vx[j] - p->omega[j] * (py - p->y[j]);
    double vjy = p->vy[j] + p->omega[j] * (px - p->x[j]);
    double dvx = vjx - vix, dvy = vjy - viy;
    double vn = dvx * nx + dvy * ny;
    double vt = dvy * nx - dvx * ny;
    double fn = cp->cn ? fel - cp->cn[k] * vn : fel;
    if (fn < 0.0) fn = 0.0;
    double ft = c->ft[k] - cp->ks[k] * vt * cp->dt;
    double lim = cp->mu[k] * fn;
    uint8_t slip = 0;
    if (ft > lim) {
      ft = lim;
      slip = 1;
    } else if (ft < -lim) {
      ft = -lim;
      slip = 1;
    }
    c->nx[k] = nx;
    c->ny[k] = ny;
    c->px[k] = px;
    c->py[k] = py;
    c->area[k] = A;
    c->chord[k] = L;
    c->fn[k] = fn;
    c->ft[k] = ft;
    c->slip[k] = slip;
    c->age[k] += 1;
  }
}
