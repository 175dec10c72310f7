/* The distributed world (docs/scale-out.md): the DEM world of a scene
 * split over the ranks of a communicator by recursive coordinate bisection
 * (decomp.h).  Internal header.
 *
 * Each rank holds a dx_world of the particles it owns (centroid in its
 * part) and ghost copies (DX_PF_GHOST) of other ranks' particles whose
 * skin-inflated boxes reach its own, and of every wall; its slots are in id
 * order.  Its contact
 * list holds every candidate pair with at least one owned particle: first
 * the contacts it computes (the pair's lower id is its own: the owner rule),
 * then those another rank computes and sends each step.  Each particle's
 * resultant sums its contacts in partner-id order, the walls' group forces
 * are summed in wall-id order over the ranks, and every global decision (a
 * rebuild, dt) is a MIN or MAX: so a run gives bitwise the serial world's
 * trajectory on any rank count (dx_dist_hash = dx_world_hash).
 *
 * The ghosts are chosen with boxes contact.ghost_margin skins wider than
 * the contact boxes.  A contact rebuild (when any particle on any rank moved
 * half the skin) at which no particle moved farther than that margin since
 * the ghosts were chosen is a light one: the slots, owners and ghosts stay,
 * and the local contact rebuild and the plan's contact lists are all it
 * does.  Otherwise particles migrate to the owner of their centroid's part,
 * with the contact history they carry; the ghosts are sent again; the decomposition
 * is rebuilt from the particles' cost counts (1 + candidate contacts + the
 * XFEM weight of dx_dist_set_xfem_dofs) when
 * its imbalance passes DX_DIST_REBALANCE and grew by DX_DIST_REGROW since
 * it was built.
 *
 * dx_dist_create makes it for a scene without a shear box or breakage (the
 * bare DEM step: walls with prescribed velocities, gravity, damping, both
 * contact laws); the simulation over ranks (engine/sim/sim.h,
 * dx_sim_create_ranks) makes it for every scene, its protocol measuring the
 * whole world through the helpers below and its fracture stage running on
 * every rank's whole world (dx_dist_set_whole_all). */
#ifndef DX_ENGINE_PAR_DIST_H
#define DX_ENGINE_PAR_DIST_H

#include <stdbool.h>
#include <stdint.h>

#include "base/comm.h"
#include "engine/dem/world.h"
#include "engine/input/scene.h"

/* the decomposition is rebuilt at a contact rebuild when the heaviest part
 * carries more than this times the mean cost */
#define DX_DIST_REBALANCE 1.10
/* ... and has grown by this factor since the decomposition was built */
#define DX_DIST_REGROW 1.05
/* A breakable particle's XFEM checks in the cost counts: DOFs x this /
 * xfem.interval, in units of one candidate contact's step.  Measured
 * (docs/scale-out.md, "Decomposition"): a check costs the fracture stage
 * about this many contact-steps per DOF of its body. */
#define DX_DIST_DOF_COST 17.0

typedef struct dx_dist dx_dist;

/* Counters of one rank (dx_dist_stats). */
typedef struct dx_dist_stats {
  int64_t owned, ghosts;        /* particles now */
  int64_t contacts, computed;   /* contacts in the local list, of them computed here */
  int64_t rebuilds, rebalances; /* contact rebuilds, decompositions built */
  int64_t light_rebuilds;       /* of the rebuilds, those without migration or new ghosts */
  int64_t migrated;             /* particles this rank sent to another owner, in all */
  int64_t step_bytes;           /* bytes sent per step (ghost poses and contact results) now */
  int64_t rebuild_bytes;        /* bytes sent by rebuilds, in all */
  double comm_s;                /* wall seconds in exchanges and reductions */
  double imbalance;             /* of the decomposition at the last rebuild */
} dx_dist_stats;

/* Every rank of c loads the same scene; this builds the whole world on each
 * (the serial creation, initial-overlap check included), decomposes it into
 * dx_comm_size(c) parts and keeps this rank's share.  Collective.
 * DX_ERR_UNSUPPORTED for a scene with a shear box or breakage. */
dx_status dx_dist_create(const dx_comm *c, const dx_scene *scene, dx_dist **out, dx_error *err);
/* The same from a finished whole world w that every rank made alike (a
 * simulation's, its protocol's walls and sample in it); d takes w, and
 * destroys it on failure.  keep: w was read from a checkpoint, whose contact
 * list and rebuild reference poses the split keeps (each rank the contacts
 * of its particles, the ghosts by their boxes at those poses), so the run
 * goes on as the one world would; otherwise the split rebuilds the
 * contacts, which finds the list the whole world holds after a rebuild.  Collective. */
dx_status dx_dist_create_from(const dx_comm *c, dx_world *w, int keep, dx_dist **out,
                              dx_error *err);
/* Rank 0's whole world for dx_dist_gather (a world of the scene as created,
 * whose state the gathers overwrite); d takes it (the other ranks' is
 * destroyed).  Without one, the first gather creates it (dx_world_create:
 * scenes without a protocol). */
void dx_dist_set_whole(dx_dist *d, dx_world *whole);
/* Every rank's whole world (breakage across ranks): d takes it on every
 * rank, and each gather writes the state into it; the fracture stage runs
 * on it, then dx_dist_layout_from_whole lays the shares out from it again
 * (its contacts, holds, bonds and dt kept).  dx_dist_whole gives it. */
void dx_dist_set_whole_all(dx_dist *d, dx_world *whole);
dx_world *dx_dist_whole(dx_dist *d);
dx_status dx_dist_layout_from_whole(dx_dist *d, dx_error *err);
/* Rank 0's whole world, handed over (NULL elsewhere or when none). */
dx_world *dx_dist_take_whole(dx_dist *d);
void dx_dist_destroy(dx_dist *d);
/* n steps of the whole world (collective).  A rank's failure (an unstable
 * state) reaches every rank within 256 steps: all return DX_ERR_NUMERIC
 * with the failing rank's message. */
dx_status dx_dist_step(dx_dist *d, int64_t n, dx_error *err);
/* The XFEM part of the cost counts (breakage over ranks): particle id[q]'s
 * body has dofs[q] degrees of freedom and is checked every `interval`
 * steps, so it weighs ceil(dofs[q] DX_DIST_DOF_COST / interval) in the
 * next decomposition; every other particle's weight is 0 from now.  The
 * same arrays on every rank (a fracture stage's shared results), so the
 * counts stay deterministic.  Not collective. */
dx_status dx_dist_set_xfem_dofs(dx_dist *d, const int32_t *id, const int32_t *dofs, size_t n,
                                int interval, dx_error *err);
/* The XFEM weight a particle of this id carries now (0: none). */
int64_t dx_dist_xfem_weight(const dx_dist *d, int32_t id);
/* The rank whose part of the decomposition holds the point (x, y) (m): the
 * owner a particle with that centroid gets when the shares are laid out
 * (dx_dist_layout_from_whole) or at the next rebuild's migration. */
int dx_dist_owner_of(const dx_dist *d, double x, double y);
/* The communicator d runs over. */
const dx_comm *dx_dist_comm(const dx_dist *d);
/* This rank's world (owned and ghost particles). */
dx_world *dx_dist_local(dx_dist *d);
/* The state hash of the whole world, equal to dx_world_hash of the same
 * state in one world; every rank gets it.  Collective. */
dx_status dx_dist_hash(dx_dist *d, uint64_t *hash, dx_error *err);
/* The whole world's state gathered onto rank 0: *full is a world of every
 * particle (slots in id order) and every contact, owned by d and valid until
 * the next step; NULL on the other ranks.  Collective. */
dx_status dx_dist_gather(dx_dist *d, dx_world **full, dx_error *err);
void dx_dist_stats_get(const dx_dist *d, dx_dist_stats *st);
/* Contacts 0 .. dx_dist_computed(d) - 1 of the local world are this rank's
 * own (each contact of the whole world is one rank's own). */
size_t dx_dist_computed(const dx_dist *d);
/* ---- for code that runs on a whole world (d NULL) or on one rank's share:
 * the same call gives the whole world's answer either way, bit for bit
 * (the protocol's measurements, engine/protocol/) */

/* Whether slot k of the world is this rank's own (always, for d NULL). */
bool dx_dist_owns(const dx_dist *d, size_t k);
/* Contacts 0 .. n-1 of the world w are this rank's own (all, for d NULL). */
size_t dx_dist_own_contacts(const dx_dist *d, const dx_world *w);
/* The sum of every rank's terms v[0 .. n-1] (each keyed: key[q], unique
 * over the ranks), added one by one from 0 in ascending key order: a
 * terms' order the one-world loops follow (ids, (lower id, higher id)).
 * With d NULL the terms are added in the order given (the caller's loop is
 * already in key order).  Collective. */
dx_status dx_dist_sum_ordered(const dx_dist *d, const uint64_t *key, const double *v, size_t n,
                              double *sum, dx_error *err);
/* The terms of a contact (of a particle): true and *v when slot k's
 * contact (particle) counts.  dx_dist_sum_contacts adds the terms of every
 * rank's own contacts from 0 in (lower id, higher id) order, and
 * dx_dist_sum_particles those of every owned particle in id order: the
 * one-world loops over the contact list and over w->order, bit for bit; *n
 * (may be NULL) counts the terms over the ranks.  Collective. */
typedef bool (*dx_dist_term)(const dx_world *w, size_t k, double *v);
dx_status dx_dist_sum_contacts(const dx_dist *d, const dx_world *w, dx_dist_term term, double *sum,
                               int64_t *n, dx_error *err);
dx_status dx_dist_sum_particles(const dx_dist *d, const dx_world *w, dx_dist_term term, double *sum,
                                int64_t *n, dx_error *err);
/* v[0 .. n-1] summed over the ranks in place (exact); OR of a flag. */
dx_status dx_dist_sum_i64(const dx_dist *d, int64_t *v, int n, dx_error *err);
dx_status dx_dist_any(const dx_dist *d, int *flag, dx_error *err);
/* The contact rebuild now, after a fresh vertex transform (dx_contacts_rebuild
 * for d NULL; the distributed rebuild, migration included, otherwise).
 * Collective. */
dx_status dx_dist_rebuild_now(dx_dist *d, dx_world *w, dx_error *err);

/* Every rank learns whether one failed (mine: this rank's status): DX_OK
 * when none did; otherwise the lowest failing rank's status and message
 * (prefixed "rank R" on the others) on every rank.  Collective: the way a
 * rank's error stops the others instead of leaving them waiting. */
dx_status dx_dist_agree(const dx_comm *c, dx_status mine, dx_error *err);

#endif
