/* The chunk body of the fast integrator, per compiled variant (DX_FN): the
 * leapfrog of particles k0 .. k1 - 1, SIMD across them (kernels/
 * integrate_fast.c).  Its own kernel loops it over chunks; the one pass
 * over each particle (kernels/advance_fast.c) runs it on each chunk after
 * the chunk's resultants.  Internal. */
#ifndef DX_KERNELS_PARTICLE_RANGE_H
#define DX_KERNELS_PARTICLE_RANGE_H

#include "kernels.h"
#include "simd.h"

void DX_FN(dx_integrate_range)(dx_particles *p, size_t k0, size_t k1, double dt, double alpha);

#endif
