/* Fast force reduction: OpenMP across particles.  Each particle's sum runs
 * in the reference's order, so the result is bitwise equal to reduce_ref.c
 * whatever the threads; the gather-heavy inner loop (4..10 contacts) gains
 * nothing from SIMD lanes, so every variant runs the reference's scalar
 * body (reduce_common.h). */
#include "dispatch.h"
#include "reduce_common.h"

void DX_FN(dx_reduce_fast)(dx_particles *p, const dx_contacts *c, const dx_incidence *inc);

void DX_FN(dx_reduce_fast)(dx_particles *p, const dx_contacts *c, const dx_incidence *inc) {
  const long np = (long)p->count;
#pragma omp parallel for schedule(static) if (np > DX_OMP_MIN_PARTICLES)
  for (long k = 0; k < np; k++) reduce_one(p, c, inc, (size_t)k);
}

DX_DISPATCH(void, dx_reduce_fast, (dx_particles *p, const dx_contacts *c, const dx_incidence *inc),
            (p, c, inc))
