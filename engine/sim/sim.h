/* The simulation: a world with what acts on it from above, the loading
 * protocol (the shear box) and the breakage state, each owned here and
 * called through its own interface around the bare DEM step.  This is what
 * `dexfem run` steps and what a library user creates (dx_sim_create):
 * both get the same trajectory.  Internal header; the public face is in
 * include/dexfem/dexfem.h. */
#ifndef DX_ENGINE_SIM_H
#define DX_ENGINE_SIM_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#include "dexfem/dexfem.h"
#include "engine/breakage/breakage.h"
#include "engine/dem/world.h"
#include "base/comm.h"
#include "engine/par/dist.h"
#include "engine/protocol/protocol.h"

struct dx_sim {
  const dx_scene *scene;   /* not owned */
  dx_world *w;             /* owned */
  dx_protocol *protocol;   /* owned; NULL: a free run (no shear box) */
  dx_breakage_state *bk;         /* owned; NULL: breakage off */
  /* false while a protocol prepares the sample: the paper's BD and BE tests
   * share one confined state, so particles may break only while shearing */
  bool fracture_armed;
  dx_proto_info info;      /* what the protocol measured in the last step */
  /* Counts the calls that may reallocate the world's arrays (each step,
   * a checkpoint read): a view made at another generation is stale
   * (dx_sim_generation).  Starts at 1, so a zeroed view is never current. */
  uint64_t generation;
  /* A stop request (dx_sim_request_stop): set from any thread or a signal
   * handler, used up by the stepping loop that sees it (dx_sim_take_stop). */
  atomic_int stop;
  /* The row callback (dx_sim_set_row_callback) and the step of the last row
   * it was given (-1: none), so a free run's start row is given once. */
  dx_row_fn row_fn;
  void *row_user;
  int64_t row_step;
  double *row;             /* dx_series_ncolumns() values: the row handed to row_fn */
  /* The world-frame crack lines of dx_sim_cracks, computed once per
   * generation (cracks_generation; 0: none). */
  dx_crack_lines cracks;
  uint64_t cracks_generation;
  /* <fn>_0 (N per m of thickness), the mean normal force of the particle
   * contacts in the reference state of the fixed force classes of
   * series.csv (docs/analysis.md): the rld-0 state of a shear test (the
   * confined checkpoint's), or a free run's first step whose contacts carry
   * a force.  NaN until then; saved in checkpoints (section SIMS). */
  double fn_mean0;
  /* Over MPI ranks (dx_sim_create_ranks): w is this rank's share of the
   * distributed world (owned by dist), and view is the whole state on rank
   * 0 (dx_sim_whole); NULL for one world. */
  dx_dist *dist;
  struct dx_sim *view;
};

/* dx_sim_create (public header) creates the world of the scene, the
 * protocol when the scene has a shear box (it adds the walls and the sample)
 * and the breakage state when the scene enables breakage. */
/* One step: the protocol's wall velocities, the bare world step, the
 * fracture stage when due (armed, every breakage.interval steps), the
 * finiteness check, then the protocol's measurements.  info (may be NULL)
 * gets the protocol's report; without a protocol it is zeroed but for
 * phase = DX_PHASE_FREE. */
dx_status dx_sim_step_once(dx_sim *sim, dx_proto_info *info, dx_error *err);
/* After the world's particles were replaced (a checkpoint was read): the
 * protocol's phase decides whether fracture is armed. */
void dx_sim_rearm(dx_sim *sim);
/* The simulation of scene over the ranks of c, every rank calling it alike
 * (docs/scale-out.md): each builds the whole simulation as one process
 * would, the protocol takes its first step's start (its generated state is
 * the whole sample), then the world is split (dx_dist_create_from); rank 0
 * keeps a second whole world for the gathers.  With breakage every rank
 * keeps the first whole world, the breakage state on it, for the fracture
 * stage (dx_sim_step_once: gathered, staged, laid out again).  One rank:
 * dx_sim_create.  Collective. */
dx_status dx_sim_create_ranks(const dx_scene *scene, const dx_comm *c, dx_sim **out, dx_error *err);
/* A checkpoint read into a simulation over ranks: every rank reads it into
 * a whole simulation of sim's scene (dx_checkpoint_read, the file's checks
 * included), which is then split keeping its contact list and rebuild
 * reference (dx_dist_create_from, keep), and replaces sim's world, protocol
 * state and fn_mean0: the run goes on as it would on one rank.  Collective. */
dx_status dx_sim_read_ranks(dx_sim *sim, const char *path, dx_error *err);
/* The whole state as a simulation to write from (rows, snapshots,
 * checkpoints, the hash): sim itself for one world; over ranks, on rank 0 a
 * view (the gathered world, sim's protocol, its fn_mean0 and info), valid
 * until the next step, and NULL on the others.  Collective. */
/* Over ranks with breakage: each rank's copies of the XFEM bodies of the
 * particles it owns current (a snapshot's crack piece; the bodies live on
 * their checkers, docs/scale-out.md "Breakage"); collective, a no-op
 * otherwise. */
dx_status dx_sim_sync_bodies(dx_sim *sim, dx_error *err);
dx_status dx_sim_whole(dx_sim *sim, dx_sim **view, dx_error *err);
/* <fn> of the touching particle contacts of the whole world (N; NaN with
 * none): dx_row_fn_mean, over the ranks for a distributed simulation, with
 * the same bits.  Collective. */
dx_status dx_sim_fn_mean(const dx_sim *sim, double *fn, dx_error *err);

/* Test only: moves the particle of slot perm[k] to slot k, for every k, in
 * the world (dx_world_permute_slots), the protocol and the breakage state:
 * a run must not depend on it (docs/architecture.md, "Order and
 * determinism"; tests/test_determinism.c). */
dx_status dx_sim_permute_slots(dx_sim *sim, const int32_t *perm, dx_error *err);
/* Whether a stop was requested; a request seen is used up. */
bool dx_sim_take_stop(dx_sim *sim);

/* A free run (no protocol): its length in steps (time.steps, or
 * time.duration over the current dt rounded up) and whether step k of a
 * run of total steps ends with a series row (every output.interval steps,
 * 1000 by default, and the last). */
int64_t dx_sim_free_steps(const dx_sim *sim);
bool dx_sim_free_row_due(const dx_sim *sim, int64_t k, int64_t total);

/* The series row of the current state (engine/sim/sim_row.c): the
 * protocol's last measurements (none in a free run: the particles'
 * bounding box is the area), the breakage totals and dx_row_compute. */
dx_status dx_sim_row_compute(const dx_sim *sim, double *values, dx_error *err);
/* Hands a row to the row callback, if any, and records its step. */
void dx_sim_row_notify(dx_sim *sim, const double *values);

#endif
