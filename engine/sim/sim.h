/* The simulation: a world with what acts on it from above, the loading
 * protocol (the shear box) and the breakage state, each owned here and
 * called through its own interface around the bare DEM step.  This is what
 * `dexfem run` steps and what a library user creates (dx_sim_create):
 * both get the same trajectory.  Internal header; the public face is in
 * include/dexfem/dexfem.h. */
#ifndef DX_ENGINE_SIM_H
#define DX_ENGINE_SIM_H

#include <stdbool.h>
#include <stdint.h>

#include "dexfem/dexfem.h"
#include "engine/breakage/breakage.h"
#include "engine/dem/world.h"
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

#endif
