/* Fast contact law: SIMD across contacts (velocities gathered by index),
 * OpenMP across chunks.  The lane arithmetic is the reference's, operation
 * for operation, so results are bitwise equal to forces_ref.c.
 *
 * The world's narrow phase writes its normal, chord and centroid straight
 * into the contact arrays (engine/dem/world.c): then writing them back here
 * would store the values already there, 32-48 bytes a contact of pure
 * memory traffic on a step that is memory-bound on 2 threads.  `same` says
 * the arrays alias; the stores are skipped only then (the energy law's
 * application point, the chord midpoint, is always stored). */
#include "contact_range.h"
#include "dispatch.h"
#include "forces_common.h"

void DX_FN(dx_forces_fast)(const dx_particles *p, const dx_overlap *ov,
                           const dx_contact_params *cp, dx_contacts *c);

#define CHUNK 1024

/* Contacts k .. end - 1: the body of dx_forces_fast's chunks, and of the
 * fused contact pass's (kernels/contact_fast.c).  `same` as below. */
void DX_FN(dx_forces_range)(const dx_particles *p, const dx_overlap *ov,
                            const dx_contact_params *cp, dx_contacts *c, size_t k, size_t end,
                            int same) {
#if DX_W > 1
  const int poly = cp->law == DX_LAW_POLY;
  const dx_wd zero = dx_set1(0.0), half = dx_set1(0.5), wdt = dx_set1(cp->dt);
  for (; k + DX_W <= end; k += DX_W) {
    dx_wd A = dx_load(ov->area + k);
    dx_wm on = dx_gt(A, zero);
    if (!dx_any(on)) {
      for (size_t q = k; q < k + DX_W; q++) force_none(c, q);
      continue;
    }
    /* a lane that holds part of its force (a newborn contact, rare and
     * short-lived): the whole vector takes the reference's body */
    if (c->hold && dx_any(dx_gt(dx_load(c->hold + k), zero))) {
      for (size_t q = k; q < k + DX_W; q++) force_one(p, ov, cp, c, q, same);
      continue;
    }
    dx_wd nx = dx_load(ov->nx + k), ny = dx_load(ov->ny + k), L = dx_load(ov->chord + k);
    dx_wd kn = dx_load(cp->kn + k), fel, px, py;
    const int32_t *ii = c->i + k, *jj = c->j + k;
    if (poly) {
      /* dx_poly_fn: the mean depth capped at the smaller bounding radius */
      dx_wd dmax = dx_min(dx_gather(p->radius, ii), dx_gather(p->radius, jj));
      dx_wm deep = dx_gt(A, dx_mul(L, dmax));
      fel = dx_select(deep, dx_mul(kn, dmax), dx_div(dx_mul(kn, A), L));
      px = dx_load(ov->cx + k);
      py = dx_load(ov->cy + k);
    } else {
      dx_wd l0 = dx_load(c->l0 + k);
      fel = dx_div(dx_mul(dx_mul(kn, A), L), dx_mul(l0, l0));
      px = dx_mul(half, dx_add(dx_load(ov->ax + k), dx_load(ov->bx + k)));
      py = dx_mul(half, dx_add(dx_load(ov->ay + k), dx_load(ov->by + k)));
    }
    dx_wd oi = dx_gather(p->omega, ii), oj = dx_gather(p->omega, jj);
    dx_wd vix = dx_sub(dx_gather(p->vx, ii), dx_mul(oi, dx_sub(py, dx_gather(p->y, ii))));
    dx_wd viy = dx_add(dx_gather(p->vy, ii), dx_mul(oi, dx_sub(px, dx_gather(p->x, ii))));
    dx_wd vjx = dx_sub(dx_gather(p->vx, jj), dx_mul(oj, dx_sub(py, dx_gather(p->y, jj))));
    dx_wd vjy = dx_add(dx_gather(p->vy, jj), dx_mul(oj, dx_sub(px, dx_gather(p->x, jj))));
    dx_wd dvx = dx_sub(vjx, vix), dvy = dx_sub(vjy, viy);
    dx_wd vn = dx_add(dx_mul(dvx, nx), dx_mul(dvy, ny));
    dx_wd vt = dx_sub(dx_mul(dvy, nx), dx_mul(dvx, ny));
    dx_wd fn = cp->cn ? dx_sub(fel, dx_mul(dx_load(cp->cn + k), vn)) : fel;
    fn = dx_select(dx_lt(fn, zero), zero, fn);
    dx_wd ft = dx_sub(dx_load(c->ft + k), dx_mul(dx_mul(dx_load(cp->ks + k), vt), wdt));
    dx_wd lim = dx_mul(dx_load(cp->mu + k), fn);
    dx_wd nlim = dx_mul(dx_set1(-1.0), lim); /* -lim, keeping -0 as the reference does */
    dx_wm hi = dx_gt(ft, lim), lo = dx_lt(ft, nlim);
    ft = dx_select(hi, lim, dx_select(lo, nlim, ft));
    int slipbits = dx_mask_bits(dx_or(hi, lo)), onbits = dx_mask_bits(on);
    /* lanes without overlap are written as the reference does */
    if (!same) {
      dx_store(c->nx + k, dx_select(on, nx, dx_load(c->nx + k)));
      dx_store(c->ny + k, dx_select(on, ny, dx_load(c->ny + k)));
      dx_store(c->chord + k, dx_select(on, L, dx_load(c->chord + k)));
    }
    if (!same || !poly) {
      dx_store(c->px + k, dx_select(on, px, dx_load(c->px + k)));
      dx_store(c->py + k, dx_select(on, py, dx_load(c->py + k)));
    }
    dx_store(c->area + k, dx_select(on, A, zero));
    dx_store(c->fn + k, dx_select(on, fn, zero));
    dx_store(c->ft + k, dx_select(on, ft, zero));
    for (int q = 0; q < DX_W; q++) {
      int lane_on = (onbits >> q) & 1;
      c->slip[k + q] = lane_on ? (uint8_t)((slipbits >> q) & 1) : 0;
      c->age[k + q] = lane_on ? c->age[k + q] + 1 : 0;
    }
  }
#endif
  /* the tail of a chunk, and the whole of the scalar variant: the
   * reference's body (forces_common.h) */
  for (; k < end; k++) force_one(p, ov, cp, c, k, same);
}

void DX_FN(dx_forces_fast)(const dx_particles *p, const dx_overlap *ov,
                           const dx_contact_params *cp, dx_contacts *c) {
  const long n = (long)c->count, nchunks = (n + CHUNK - 1) / CHUNK;
  const int same = overlap_in_contacts(ov, c);
#pragma omp parallel for schedule(static) if (n >= DX_OMP_MIN_CHEAP)
  for (long ch = 0; ch < nchunks; ch++) {
    size_t k = (size_t)ch * CHUNK, end = k + CHUNK < (size_t)n ? k + CHUNK : (size_t)n;
    DX_FN(dx_forces_range)(p, ov, cp, c, k, end, same);
  }
}

DX_DISPATCH(void, dx_forces_fast,
            (const dx_particles *p, const dx_overlap *ov, const dx_contact_params *cp,
             dx_contacts *c),
            (p, ov, cp, c))
