/* One pass over each contact, fast version (kernels.h, stages 3+4): the
 * narrow phase with its memory and the contact law, chunk by chunk.  A
 * chunk's overlaps (area, normal, chord, centroid: 48 bytes a contact,
 * written into the contact arrays) are read back by the law while they are
 * still in the core's L1 cache, and the contact's other arrays (i, j, ft,
 * the parameters) are brought in once for both; the two-pass step wrote
 * them out to memory over all contacts and read them back in a second
 * sweep.  The chunk bodies are the stages' own (kernels/contact_range.h),
 * each contact's result depends on nothing but its own inputs, and the
 * force kernel's lanes equal its scalar body, so the outputs are bitwise
 * those of the two passes for any chunk size and thread count. */
#include <stddef.h>

#include "contact_range.h"
#include "dispatch.h"

/* contacts per OpenMP work item: 256 contacts' overlap (12 KiB) and law
 * inputs stay within a 32-48 KiB L1 data cache */
#define CHUNK 256
/* as the narrow phase's threshold (kernels/narrow_fast.c, OMP_MIN): it is
 * the larger part of the work */
#define OMP_MIN 2048

size_t DX_FN(dx_contact_pass_fast)(const dx_polys *polys, const dx_particles *p,
                                   dx_narrow_key *key, dx_overlap *ov,
                                   const dx_contact_params *cp, dx_contacts *c);
size_t DX_FN(dx_contact_pass_fast)(const dx_polys *polys, const dx_particles *p,
                                   dx_narrow_key *key, dx_overlap *ov,
                                   const dx_contact_params *cp, dx_contacts *c) {
  const size_t n = c->count;
  const ptrdiff_t nchunk = (ptrdiff_t)((n + CHUNK - 1) / CHUNK);
  const int same = overlap_in_contacts(ov, c);
  size_t hits = 0;
#pragma omp parallel for schedule(static) reduction(+ : hits) if (n >= OMP_MIN)
  for (ptrdiff_t ch = 0; ch < nchunk; ch++) {
    const size_t k0 = (size_t)ch * CHUNK, k1 = k0 + CHUNK < n ? k0 + CHUNK : n;
    hits += DX_FN(dx_narrow_cached_range)(polys, c->i, c->j, k0, k1, key, ov);
    DX_FN(dx_forces_range)(p, ov, cp, c, k0, k1, same);
  }
  return hits;
}

DX_DISPATCH(size_t, dx_contact_pass_fast,
            (const dx_polys *polys, const dx_particles *p, dx_narrow_key *key, dx_overlap *ov,
             const dx_contact_params *cp, dx_contacts *c),
            (polys, p, key, ov, cp, c))
