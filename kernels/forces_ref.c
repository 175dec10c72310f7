/* Reference contact law, one contact at a time.
 *
 * Normal force (N, >= 0, pushes j along n):
 *   poly:   fn = kn A / L            at the overlap centroid (A/L is the mean depth,
 *                                    capped at the smaller bounding radius: dx_poly_fn)
 *   energy: fn = kn A L / l0^2       at the chord midpoint; the potential
 *           W(A) = kn A^2 / (2 l0^2) and dA/dx_j = -L n make it conservative
 * plus optional viscous damping -cn vn (vn = relative normal velocity,
 * positive when separating), never making fn negative.
 * Tangential: incremental spring ft -= ks vt dt along t = (-ny, nx), capped
 * at mu fn (Coulomb); in 2D the scalar ft needs no rotation when the contact
 * frame turns.  A pair without overlap has no force and loses its history. */
#include "forces_common.h"

void dx_forces_ref(const dx_particles *p, const dx_overlap *ov,
                   const dx_contact_params *cp, dx_contacts *c) {
  /* the per-contact body is forces_common.h's, shared with the fast kernel */
  for (size_t k = 0; k < c->count; k++) force_one(p, ov, cp, c, k, 0);
}
