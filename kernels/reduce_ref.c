/* Reference force reduction: each particle sums the forces of its contacts
 * in increasing contact order (the CSR incidence fixes the order, so the sum
 * is the same for any thread count).  The force on j is (fx, fy) at (px, py),
 * derived from fn, ft and the normal (dx_contact_fx); i receives the
 * opposite. */
#include "reduce_common.h"

void dx_reduce_ref(dx_particles *p, const dx_contacts *c, const dx_incidence *inc) {
  for (size_t k = 0; k < p->count; k++) reduce_one(p, c, inc, k);
}
