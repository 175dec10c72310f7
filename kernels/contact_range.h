/* The chunk bodies of two stages, per compiled variant (DX_FN): the narrow
 * phase with its memory (kernels/narrow_fast.c) and the contact law
 * (kernels/forces_fast.c), each run on contacts k0 .. k1 - 1.  Their own
 * kernels loop them over chunks; the one pass over each contact
 * (kernels/contact_fast.c) runs both on each chunk in turn.  Internal. */
#ifndef DX_KERNELS_CONTACT_RANGE_H
#define DX_KERNELS_CONTACT_RANGE_H

#include "kernels.h"
#include "simd.h"

/* Returns the pairs whose key hit. */
size_t DX_FN(dx_narrow_cached_range)(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                                     size_t k0, size_t k1, dx_narrow_key *key, dx_overlap *out);
/* `same`: overlap_in_contacts(ov, c). */
void DX_FN(dx_forces_range)(const dx_particles *p, const dx_overlap *ov,
                            const dx_contact_params *cp, dx_contacts *c, size_t k0, size_t k1,
                            int same);

/* The overlap arrays are the contact arrays (the world's narrow phase
 * writes area, normal, chord and centroid in place): the law then need not
 * store them again (kernels/forces_common.h, force_one). */
static inline int overlap_in_contacts(const dx_overlap *ov, const dx_contacts *c) {
  return ov->nx == c->nx && ov->ny == c->ny && ov->chord == c->chord && ov->cx == c->px &&
         ov->cy == c->py;
}

#endif
