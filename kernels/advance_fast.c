/* One pass over each particle, fast version (kernels.h, stages 5+6): chunk
 * by chunk, the resultants of the chunk's particles (the reduction's body,
 * reduce_common.h), gravity on them, then their leapfrog as lanes
 * (dx_integrate_range, kernels/integrate_fast.c) while their forces are in
 * the core's L1 cache.  A particle's result depends on its own inputs
 * only, so the outputs are bitwise the reference's for any chunk and
 * thread count.  Like the vertex transform (kernels/transform_fast.c),
 * it gives each thread one contiguous block of particles, the two blocks
 * meeting within a chunk of where the transform's meet, so on the thread
 * team a thread mostly moves the particles whose vertices it turns next
 * step (their state stays in its core's cache). */
#include "dispatch.h"
#include "integrate_common.h"
#include "particle_range.h"
#include "reduce_common.h"
#include "team.h"

/* particles per work item: their ~10 state arrays (80 B a particle) stay
 * within L1 between the two halves */
#define CHUNK 256

void DX_FN(dx_reduce_advance_fast)(dx_particles *p, const dx_contacts *c, const dx_incidence *inc,
                                   const dx_advance_params *a);
void DX_FN(dx_reduce_advance_fast)(dx_particles *p, const dx_contacts *c, const dx_incidence *inc,
                                   const dx_advance_params *a) {
  const long np = (long)p->count;
  const dx_advance_params q = *a;
  const long chunk = (long)dx_team_chunk((size_t)np, CHUNK, DX_W);
  const long nchunk = (np + chunk - 1) / chunk;
#pragma omp parallel for schedule(static) if (np > DX_OMP_MIN_PARTICLES)
  for (long ch = 0; ch < nchunk; ch++) {
    const size_t k0 = (size_t)(ch * chunk);
    const size_t k1 = ch * chunk + chunk < np ? (size_t)(ch * chunk + chunk) : (size_t)np;
    for (size_t k = k0; k < k1; k++) {
      reduce_one(p, c, inc, k);
      if (q.gravity) gravity_one(p, k, q.gx, q.gy);
    }
    DX_FN(dx_integrate_range)(p, k0, k1, q.dt, q.alpha);
  }
}

DX_DISPATCH(void, dx_reduce_advance_fast,
            (dx_particles *p, const dx_contacts *c, const dx_incidence *inc,
             const dx_advance_params *a),
            (p, c, inc, a))
