/* Fast leapfrog with local damping: SIMD across particles, OpenMP across
 * chunks; lane arithmetic identical to integrate_ref.c.  The chunk body
 * (dx_integrate_range) is also the second half of the one pass over each
 * particle (kernels/advance_fast.c). */
#include "dispatch.h"
#include "integrate_common.h"
#include "particle_range.h"

void DX_FN(dx_integrate_fast)(dx_particles *p, double dt, double alpha);

#if DX_W > 1
/* damping() of integrate_common.h as lanes: alpha |f| sign(v), |f| by
 * selecting 0 - f (exactly -f) where f < 0, the sign by two selects */
static inline dx_wd damp(dx_wd f, dx_wd v, dx_wd alpha) {
  const dx_wd zero = dx_set1(0.0), one = dx_set1(1.0), mone = dx_set1(-1.0);
  dx_wd af = dx_select(dx_lt(f, zero), dx_sub(zero, f), f);
  dx_wd s = dx_select(dx_gt(v, zero), one, dx_select(dx_lt(v, zero), mone, zero));
  return dx_mul(dx_mul(alpha, af), s);
}
#endif

#define CHUNK 2048

void DX_FN(dx_integrate_range)(dx_particles *p, size_t k, size_t end, double dt, double alpha) {
#if DX_W > 1
  const dx_wd wdt = dx_set1(dt), wal = dx_set1(alpha);
  for (; k + DX_W <= end; k += DX_W) {
    dx_wd vx = dx_load(p->vx + k), vy = dx_load(p->vy + k), om = dx_load(p->omega + k);
    dx_wd fx = dx_load(p->fx + k), fy = dx_load(p->fy + k), tq = dx_load(p->torque + k);
    dx_wd im = dx_load(p->inv_mass + k), ii = dx_load(p->inv_inertia + k);
    dx_wd ax = dx_mul(dx_sub(fx, damp(fx, vx, wal)), im);
    dx_wd ay = dx_mul(dx_sub(fy, damp(fy, vy, wal)), im);
    dx_wd aw = dx_mul(dx_sub(tq, damp(tq, om, wal)), ii);
    vx = dx_add(vx, dx_mul(ax, wdt));
    vy = dx_add(vy, dx_mul(ay, wdt));
    om = dx_add(om, dx_mul(aw, wdt));
    dx_store(p->vx + k, vx);
    dx_store(p->vy + k, vy);
    dx_store(p->omega + k, om);
    dx_store(p->x + k, dx_add(dx_load(p->x + k), dx_mul(vx, wdt)));
    dx_store(p->y + k, dx_add(dx_load(p->y + k), dx_mul(vy, wdt)));
    dx_store(p->theta + k, dx_add(dx_load(p->theta + k), dx_mul(om, wdt)));
  }
#endif
  /* the tail of a range, and the whole of the scalar variant: the
   * reference's body (integrate_common.h) */
  for (; k < end; k++) integrate_one(p, k, dt, alpha);
}

void DX_FN(dx_integrate_fast)(dx_particles *p, double dt, double alpha) {
  const long n = (long)p->count, nchunks = (n + CHUNK - 1) / CHUNK;
#pragma omp parallel for schedule(static) if (n >= DX_OMP_MIN_CHEAP)
  for (long ch = 0; ch < nchunks; ch++) {
    size_t k = (size_t)ch * CHUNK, end = k + CHUNK < (size_t)n ? k + CHUNK : (size_t)n;
    DX_FN(dx_integrate_range)(p, k, end, dt, alpha);
  }
}

DX_DISPATCH(void, dx_integrate_fast, (dx_particles *p, double dt, double alpha), (p, dt, alpha))
