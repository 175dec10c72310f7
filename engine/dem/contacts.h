/* Persistent contacts: the candidate pairs of the broad phase, with their
 * history (tangential force, age, energy-law length) carried across
 * rebuilds by matching pair keys. */
#ifndef DX_ENGINE_CONTACTS_H
#define DX_ENGINE_CONTACTS_H

#include "engine/dem/world.h"

/* Runs the broad phase on skin-inflated boxes and replaces the contact list
 * by the new candidates, keeping the history of pairs present in both;
 * rebuilds the particle->contact incidence and the per-contact parameters. */
dx_status dx_contacts_rebuild(dx_world *w, dx_error *err);
/* Grows the contact arrays and the per-contact work arrays to need entries
 * (the contents below the current count are kept). */
dx_status dx_contacts_reserve(dx_world *w, size_t need, dx_error *err);
/* The per-slot arrays of the rebuild (boxes, rebuild reference poses
 * bx0/by0/bth0, the incidence offsets) sized for n particles; their
 * contents are not kept when they grow. */
dx_status dx_contacts_reserve_slots(dx_world *w, size_t n, dx_error *err);
/* True when some particle moved (translation + radius x rotation: a bound
 * on its vertices' moves) by more than lim (m) from the poses x0, y0, th0
 * (one per slot). */
bool dx_contacts_moved(const dx_world *w, const double *x0, const double *y0, const double *th0,
                       double lim);
/* dx_contacts_moved by more than half the skin since the last rebuild. */
bool dx_contacts_stale(const dx_world *w);

/* Keeps contacts sel[0 .. n-1] (indices into the list, each at most once)
 * as contacts 0 .. n-1, every per-contact array with them; the incidence is
 * the caller's to rebuild. */
dx_status dx_contacts_select(dx_world *w, const int32_t *sel, size_t n, dx_error *err);

/* The dissipation from the scene: the local damping (w->alpha, material
 * 0's) and every contact's viscous coefficient.  For a state loaded from a
 * file whose scene may differ there (a confined checkpoint sheared under
 * another damping); the same values for a file of the same scene. */
void dx_contacts_refresh_dissipation(dx_world *w);

#endif
