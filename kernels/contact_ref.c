/* One pass over each contact, scalar reference (kernels.h, stages 3+4):
 * contact by contact, the narrow phase with its memory
 * (dx_narrow_cached_ref on that pair) and at once the law's body
 * (kernels/forces_common.h, force_one), so the overlap goes from one to the
 * other without a sweep over the other contacts in between. */
#include "forces_common.h"
#include "kernels.h"

size_t dx_contact_pass_ref(const dx_polys *polys, const dx_particles *p, dx_narrow_key *key,
                           dx_overlap *ov, const dx_contact_params *cp, dx_contacts *c) {
  size_t hits = 0;
  const int ends = ov->ax != NULL;
  for (size_t k = 0; k < c->count; k++) {
    dx_overlap o = {ov->area + k, ov->cx + k, ov->cy + k, ends ? ov->ax + k : NULL,
                    ends ? ov->ay + k : NULL, ends ? ov->bx + k : NULL, ends ? ov->by + k : NULL,
                    ov->chord + k, ov->nx + k, ov->ny + k};
    hits += dx_narrow_cached_ref(polys, c->i + k, c->j + k, 1, key + k, &o);
    force_one(p, ov, cp, c, k, 0);
  }
  return hits;
}
