/* Particle breakage in the DEM assembly (DESIGN §4 stage 8, §5;
 * docs/breakage.md): the fracture stage that checks the breakable particles
 * with XFEM every xfem.interval steps, and the split of a particle whose
 * crack runs through into two convex fragments.
 *
 * The state (dx_breakage_state) belongs to the simulation (engine/sim/sim.h), not
 * to the world: it exists only when the scene enables breakage
 * (dx_breakage_attach creates it, dx_breakage_destroy frees it), and every
 * call gets it beside the world it acts on.  Breakage sits above the DEM
 * world and the XFEM solver and calls down into both; neither knows it.
 * Internal header (engine/, tools/, tests/, bench/). */
#ifndef DX_ENGINE_BREAKAGE_H
#define DX_ENGINE_BREAKAGE_H

#include <stdbool.h>
#include <stdint.h>

#include "base/bytes.h"
#include "dexfem/dexfem.h"
#include "engine/dem/world.h"
#include "engine/xfem/xfem.h"

/* A split leaving a fragment below this fraction of the parent's area is
 * refused (and counted): a sliver's mass, hence dt, would collapse. */
#define DX_BREAK_MIN_FRACTION 0.01
/* At most this many cracks per particle (further initiations are not tried). */
#define DX_BREAK_MAX_CRACKS 4

/* Counters since the world was created. */
typedef struct dx_breakage_counters {
  int64_t n_original;   /* non-kinematic particles when breakage was attached */
  int64_t checks;       /* particles checked (solved at least once) */
  int64_t screened;     /* particles skipped by the screen (no loaded contact) */
  int64_t skipped;      /* checks skipped: load vector within xfem.skip_tolerance of the
                           last quiet solve's */
  int64_t failed;       /* particles whose body's stiffness turned singular (a part cut off
                           by its cracks): no longer checked, the run goes on */
  int64_t solves;       /* XFEM solves */
  int64_t factorizations; /* numeric factorizations among them (the rest reuse the factor) */
  int64_t initiations;  /* cracks initiated (Hoek-Brown) */
  int64_t arrested;     /* checks whose sub-element flaw grew and arrested before the mesh
                           could hold it: the particle counts as cracked, no crack is
                           stored, a later check decides again (docs/breakage.md, step 5) */
  int64_t growths;      /* tip increments */
  int64_t junctions;    /* tips stopped on another crack */
  int64_t breaks;       /* particles split */
  int64_t fragments;    /* fragments created (2 per break) */
  int64_t refused;      /* through cracks whose split was refused: the total of the
                           reasons below (each such particle counts in Br %) */
  int64_t refused_sliver;     /* a fragment below DX_BREAK_MIN_FRACTION of the parent's area */
  int64_t refused_min_size;   /* a fragment below half of breakage.min_size (equal-area
                                 diameter) */
  int64_t refused_verts;      /* a fragment with more than DX_MAX_VERTS vertices */
  int64_t refused_degenerate; /* a degenerate chord (dx_split_polygon) */
  int64_t refused_depth;      /* a fragment too deep in a neighbour: always 0 since newborn
                                 contacts hold their inherited force (kept so run.json says so) */
  int64_t carried;      /* cracks of a parent carried into its fragments (other than the
                           one the split followed) */
  int64_t force_refreshes; /* stages that recomputed the contact forces after a break */
  int max_loads;        /* most point loads on one particle in one check */
  double max_conservation_error; /* largest relative error of mass, momentum or angular
                                    momentum over all splits */
} dx_breakage_counters;

typedef struct dx_breakage_state dx_breakage_state;

/* Creates *state on first call (breakage enabled only; *state stays NULL
 * otherwise) and marks the particles of w added since as breakable when
 * larger than breakage.min_size.  On failure *state may hold a partly built
 * state: the caller destroys it. */
dx_status dx_breakage_attach(dx_breakage_state **state, dx_world *w, dx_error *err);
void dx_breakage_destroy(dx_breakage_state *state);

/* The fracture stage: loads from the current contact forces, XFEM checks
 * of the due particles in parallel (one worker per thread), then the
 * results in particle order: crack flags, splits, a contact rebuild and
 * dt when something broke.  The pipeline calls it every interval steps. */
dx_status dx_breakage_stage(dx_breakage_state *s, dx_world *w, dx_error *err);

/* Splits particle k along the chord p0-p1 (body frame of k, both on its
 * boundary).  *done = false (and the refusal counted) when the geometry
 * is refused; the world is unchanged then except for k's flags. */
dx_status dx_breakage_split(dx_breakage_state *s, dx_world *w, int32_t k, const double p0[2], const double p1[2],
                            bool *done, dx_error *err);

/* Cr %, Br % of the original particles (an original counts as cracked
 * once it or a fragment of it has cracked, broken once it has split), and
 * the number of fragments now in the world.  All zero without breakage
 * (s NULL). */
void dx_breakage_stats(const dx_breakage_state *s, const dx_world *w, double *cracked_pct,
                       double *broken_pct, int64_t *n_fragments);
/* NULL without breakage (s NULL). */
const dx_breakage_counters *dx_breakage_counters_get(const dx_breakage_state *s);

/* One split, as the run driver logs it (breaks.csv): the step and time it
 * happened at (s), the parent's id and its two fragments' ids, the
 * parent's centroid (m) and the length of the chord it split along (m). */
typedef struct dx_break_event {
  int64_t step;
  double time;
  int32_t particle, fragment[2];
  double x, y, crack_length;
} dx_break_event;
/* Per-split audits since the breakage state was created (not saved in
 * checkpoints: a resumed run's cover the splits of its own invocation):
 *  - energy: e = (E_after - E_before) / E_before, with E = sum over the
 *    particle's contacts of fn^2 / (2 kn) (J per unit thickness), E_before
 *    the parent's, E_after the fragments' right after the split with the
 *    held forces in place; e_raw the same without them (what the hold takes
 *    out).  Splits whose parent carried no elastic energy are not counted.
 *  - area: the area of the parent that the straight chord cut along and the
 *    crack path put on different sides, over the parent's area (for the
 *    entry-exit chord: the area between it and the path); `straight`: the
 *    same for the entry-exit chord. */
typedef struct dx_split_stats {
  size_t n_energy;
  double energy_mean, energy_p99, energy_max;          /* of e */
  double energy_raw_mean, energy_raw_p99, energy_raw_max; /* of e_raw */
  size_t n_area;
  double area_mean, area_p95, area_max, area_share_above_1pct; /* of the fraction; share in [0, 1] */
  double straight_mean, straight_p95, straight_max, straight_share_above_1pct;
} dx_split_stats;
/* Zeros without breakage (s NULL).  Sorts copies (O(n log n)); not for every step. */
dx_status dx_breakage_split_stats(const dx_breakage_state *s, dx_split_stats *out, dx_error *err);

/* Density scaling now (breakage.mass_floor_size): *n fragments carry more
 * than their material's mass, and *added is the mass they were given, as a
 * fraction of the physical mass of every particle that is not kinematic. */
void dx_breakage_mass_scaling(const dx_world *w, int64_t *n, double *added);

/* Refusals by reason and the per-split audits in checkpoints (section SPLT,
 * optional, engine/sim/checkpoint.c): save appends them (nothing without
 * breakage); load, after dx_breakage_load, puts them back (a file without
 * the section leaves them zero). */
void dx_breakage_split_save(const dx_breakage_state *s, dx_bytes_writer *b);
dx_status dx_breakage_split_load(dx_breakage_state *s, const void *data, size_t len,
                                 dx_error *err);

/* The splits of the last fracture stage (the list is emptied when a stage
 * starts, so it never grows past one stage's breaks): *n of them, valid
 * until the next step.  NULL, 0 without breakage. */
const dx_break_event *dx_breakage_events(const dx_breakage_state *s, size_t *n);
/* Empties the list (a driver that has written them). */
void dx_breakage_events_clear(dx_breakage_state *s);
/* The XFEM body of particle k (NULL if it has none yet); tests preset cracks. */
dx_xfem_body *dx_breakage_body(dx_breakage_state *s, dx_world *w, int32_t k, dx_error *err);

/* Sets body b's point loads from particle k's current contact forces: each
 * force on k lumped onto k's boundary inside the neighbour with the force's
 * resultant and moment (dx_breakage_lump), in k's body frame; a load on a
 * crack is shared by its two faces.  *nloads = contacts that carry a force. */
dx_status dx_breakage_set_loads(const dx_world *w, int32_t k, dx_xfem_body *b, int *nloads,
                                dx_error *err);

/* Most points one contact's force is lumped onto. */
#define DX_BREAK_MAX_LUMP 24

/* Lumps a contact force (fx, fy), acting at (cx, cy) inside the convex ccw
 * polygon P (px, py, n), onto the part of P's boundary inside the convex
 * ccw neighbour Q (qx, qy, m): points (lx, ly) on that boundary, pieces of
 * at most h, with weights lw >= 0 summing to 1, so that the forces
 * lw[i] (fx, fy) at the points have the resultant (fx, fy) and the moment
 * of (fx, fy) at (cx, cy) about any point.  When no such spread exists (no
 * boundary of P inside Q, or the line of action misses it) one point:
 * where the line of action leaves P on Q's side.  Returns the number of
 * points (at most DX_BREAK_MAX_LUMP; 0 for a zero force). */
int dx_breakage_lump(const double *px, const double *py, int n, const double *qx,
                     const double *qy, int m, double cx, double cy, double fx, double fy,
                     double h, double *lx, double *ly, double *lw);

/* ---- over MPI ranks (breakage_ranks.c, docs/scale-out.md "Breakage") ----
 *
 * The state lives on every rank's copy of the whole world (gathered before
 * each stage: dx_dist_set_whole_all), but each particle's check runs on one
 * rank, its checker: the owner of the part of the decomposition its
 * centroid lies in at the stage (the rank that owns it once the shares are
 * laid out again).  Its XFEM body (cracks, factor, skip memory) lives
 * there; when the checker changes, the body's record moves to the new
 * one.  The results of every check travel to every rank, with the
 * bodies of the particles whose crack ran through, so every rank applies
 * the same results and splits in id order: fragment ids, counters and the
 * state are the one-world ones. */
typedef struct dx_dist dx_dist;
/* The fracture stage of dx_breakage_stage over the ranks of d, on w, the
 * whole world (the same on every rank); it hands d its checks' DOF counts
 * for the decomposition's cost counts (dx_dist_set_xfem_dofs).  Collective. */
dx_status dx_breakage_stage_ranks(dx_breakage_state *s, dx_world *w, dx_dist *d,
                                  dx_error *err);
/* On each rank, a current copy of the body of every particle it owns in w
 * (its share) that another rank checks, from that checker (the crack lines
 * of a snapshot's piece).  The checkers do not change.  Collective; no-op
 * without breakage. */
dx_status dx_breakage_sync_owners(dx_breakage_state *s, dx_world *w, const dx_dist *d,
                                  dx_error *err);
/* Whether rank `rank` holds particle k's current body: its checker's, or,
 * for a body current everywhere, rank 0 (each body is then one rank's: the
 * crack pieces of a snapshot). */
bool dx_breakage_holds(const dx_breakage_state *s, const dx_world *w, size_t k, int rank);
/* This rank's share of the fracture stages over ranks (run.json ranks.each):
 * the jobs it checked, their solves and their bodies' DOFs (summed over
 * the checks: the work the decomposition weighs), the bodies it received
 * from another checker and sent to one, and those it sent to rank 0 for
 * the outputs. */
typedef struct dx_breakage_rank_stats {
  int64_t jobs, solves, dofs, bodies_in, bodies_out, bodies_to_owners;
} dx_breakage_rank_stats;
void dx_breakage_rank_stats_get(const dx_breakage_state *s, dx_breakage_rank_stats *out);

/* Crack polylines in world coordinates (for the VTK writer). */
typedef struct dx_crack_lines {
  size_t nlines, npoints;
  size_t *offset;       /* nlines + 1: line l is points offset[l] .. offset[l+1] */
  int32_t *particle;    /* per line: the particle's id */
  double *x, *y;        /* m */
} dx_crack_lines;
dx_status dx_breakage_crack_lines(const dx_breakage_state *s, const dx_world *w, dx_crack_lines *out,
                                  dx_error *err);
void dx_crack_lines_free(dx_crack_lines *l);

/* Crack state in checkpoints (engine/sim/checkpoint.c, section "XFEM"): the
 * cracks of every cracked particle (polylines, tips), body slots, the
 * original-particle bookkeeping behind Cr % and Br %, ids and counters.
 * dx_breakage_save appends them to out (nothing without breakage; an
 * allocation failure is out's sticky nomem flag). */
void dx_breakage_save(const dx_breakage_state *s, const dx_world *w, dx_bytes_writer *out);
/* Over ranks (a checkpoint's manifest and parts, engine/sim/checkpoint.c):
 * the state above with the particles in the order order[0 .. count-1]
 * (id order) and no bodies; each rank's part carries the bodies it holds
 * (dx_breakage_holds) with some state (cracks or a skip memory), by
 * particle id, which dx_breakage_take_held installs after dx_breakage_load. */
void dx_breakage_save_shared(const dx_breakage_state *s, const dx_world *w, const int32_t *order,
                             dx_bytes_writer *out);
void dx_breakage_put_held(const dx_breakage_state *s, const dx_world *w, int rank,
                          dx_bytes_writer *out);
dx_status dx_breakage_take_held(dx_breakage_state *s, dx_world *w, const void *data, size_t len,
                                dx_error *err);
/* Checks a saved state against the checkpoint's particle count and body
 * slots (crack[]) without changing anything. */
dx_status dx_breakage_check_saved(const void *data, size_t len, size_t np, const int32_t *crack,
                                  dx_error *err);
/* After the checkpoint's particles are in w: replaces w's breakage state
 * with the saved one, bodies with cracks rebuilt (no-op without breakage). */
dx_status dx_breakage_load(dx_breakage_state *s, dx_world *w, const void *data, size_t len,
                           dx_error *err);
/* After a checkpoint without crack state (written with breakage off) is in
 * w: forgets body slots and breakable flags of the loaded particles, and
 * with breakage on starts afresh: every loaded non-kinematic particle is an
 * original, breakable by breakage.min_size, intact. */
/* Test only (dx_sim_permute_slots): the slots permuted as in
 * dx_world_permute_slots (slot k holds what slot perm[k] held), n
 * particles; the per-slot state follows. */
dx_status dx_breakage_permute_slots(dx_breakage_state *s, const int32_t *perm, size_t n,
                                    dx_error *err);
dx_status dx_breakage_restart(dx_breakage_state **s, dx_world *w, dx_error *err);

/* Where the last increment of crack ci at end (0: vertex 0, 1: the last)
 * crosses a crack of the body, another or its own earlier path, the tip is
 * moved to the crossing and stops (no longer a tip).  True when it did. */
bool dx_breakage_clip_at_crossing(dx_xfem_body *b, int ci, int end);

/* Through path of a body's cracks: a crack from boundary to boundary, or a
 * crack from the boundary ending on another crack that reaches the
 * boundary (two cracks meeting).  Writes the chord ends (body frame). */
bool dx_breakage_through_chord(const dx_xfem_body *b, double p0[2], double p1[2]);

#endif
