/* The contact law for one contact, shared by the reference and the fast
 * force kernels (kernels/forces_ref.c, and the scalar tail and fallback of
 * kernels/forces_fast.c).  One definition on purpose: the fast kernel's
 * lanes agree with the reference bit for bit only because they follow these
 * expressions operation for operation, so the scalar paths must not drift
 * apart (internal header, static inline: each kernel build inlines it with
 * its own instruction set; -ffp-contract=off keeps the bits).  The law
 * itself is described at the top of kernels/forces_ref.c. */
#ifndef DX_KERNELS_FORCES_COMMON_H
#define DX_KERNELS_FORCES_COMMON_H

#include "kernels.h"

/* Contact k has no overlap: no force, and it loses its history (the
 * tangential spring and the age); the geometry is left as it was. */
static inline void force_none(dx_contacts *c, size_t k) {
  c->area[k] = 0.0;
  c->fn[k] = c->ft[k] = 0.0;
  c->slip[k] = 0;
  c->age[k] = 0;
  if (c->hold) c->hold[k] = 0.0; /* the inherited overlap is gone with the overlap */
}

/* The elastic force fel (N) of contact k less what it still holds: the held
 * force H0 at creation, released linearly over `release` steps of age
 * (H0 (release - a) / release at age a), so a newborn contact starts from
 * the force its parent carried and reaches its own law's over `release`
 * steps.  A spent hold is cleared (the contact goes back to the fast
 * kernel's vector path).  Only called with c->hold[k] > 0. */
static inline double force_held(dx_contacts *c, size_t k, double fel, int32_t release) {
  int32_t a = c->age[k];
  if (a >= release) {
    c->hold[k] = 0.0;
    return fel;
  }
  double h = c->hold[k] * (double)(release - a) / (double)release;
  return fel > h ? fel - h : 0.0;
}

/* The law for contact k, from its overlap geometry ov (area m^2, chord m,
 * unit normal, centroid or chord end points m) and the velocities in p:
 * writes fn (N, >= 0), ft (N, along t = (-ny, nx), capped at mu fn), slip,
 * the application point px, py (m), the area, and ages the contact.
 * `same`: the overlap arrays are the contact arrays (the world's narrow
 * phase writes nx, ny, chord and the centroid straight into them), so the
 * normal, the chord and, for the poly law, the application point are
 * already in place and not stored again; 0 stores everything.  Every load
 * comes before the first store, so aliased arrays give the same bits. */
static inline void force_one(const dx_particles *p, const dx_overlap *ov,
                             const dx_contact_params *cp, dx_contacts *c, size_t k, int same) {
  double A = ov->area[k];
  if (!(A > 0.0)) {
    force_none(c, k);
    return;
  }
  double nx = ov->nx[k], ny = ov->ny[k], L = ov->chord[k];
  int32_t i = c->i[k], j = c->j[k];
  double fel, px, py; /* elastic normal force (N), application point (m) */
  if (cp->law == DX_LAW_POLY) {
    /* A/L: the mean depth (m), capped at the smaller bounding radius */
    double ri = p->radius[i], rj = p->radius[j];
    fel = dx_poly_fn(cp->kn[k], A, L, ri < rj ? ri : rj);
    px = ov->cx[k];
    py = ov->cy[k];
  } else {
    fel = cp->kn[k] * A * L / (c->l0[k] * c->l0[k]);
    px = 0.5 * (ov->ax[k] + ov->bx[k]);
    py = 0.5 * (ov->ay[k] + ov->by[k]);
  }
  if (c->hold && c->hold[k] > 0.0) fel = force_held(c, k, fel, cp->release);
  /* velocity of each body at the contact point: v + omega x r (m/s) */
  double vix = p->vx[i] - p->omega[i] * (py - p->y[i]);
  double viy = p->vy[i] + p->omega[i] * (px - p->x[i]);
  double vjx = p->vx[j] - p->omega[j] * (py - p->y[j]);
  double vjy = p->vy[j] + p->omega[j] * (px - p->x[j]);
  double dvx = vjx - vix, dvy = vjy - viy;
  double vn = dvx * nx + dvy * ny; /* > 0 separating */
  double vt = dvy * nx - dvx * ny; /* along t */
  double fn = cp->cn ? fel - cp->cn[k] * vn : fel;
  if (fn < 0.0) fn = 0.0; /* damping never makes the contact pull */
  double ft = c->ft[k] - cp->ks[k] * vt * cp->dt;
  double lim = cp->mu[k] * fn; /* Coulomb */
  uint8_t slip = 0;
  if (ft > lim) {
    ft = lim;
    slip = 1;
  } else if (ft < -lim) {
    ft = -lim;
    slip = 1;
  }
  if (!same) {
    c->nx[k] = nx;
    c->ny[k] = ny;
    c->chord[k] = L;
  }
  if (!same || cp->law != DX_LAW_POLY) { /* the chord midpoint is never in place */
    c->px[k] = px;
    c->py[k] = py;
  }
  c->area[k] = A;
  c->fn[k] = fn;
  c->ft[k] = ft;
  c->slip[k] = slip;
  c->age[k] += 1;
}

#endif
