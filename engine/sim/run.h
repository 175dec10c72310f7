/* The run driver: a scene from start to results folder.  The library
 * reports progress through a callback and never prints. */
#ifndef DX_ENGINE_RUN_H
#define DX_ENGINE_RUN_H

#include <stdbool.h>

#include "engine/dem/world.h"
#include "engine/output/output.h"
#include "engine/sim/sim.h"

/* The driver's public face (include/dexfem/dexfem.h): dx_progress,
 * dx_run_options, dx_run_summary, dx_sim_run_results (the driver on a
 * simulation the caller made) and dx_run_scene (dx_sim_create,
 * dx_sim_run_results, dx_sim_destroy), both defined in engine/sim/run.c. */

/* The driver's earlier name, kept for its callers in the engine's tests. */
static inline dx_status dx_run(const dx_scene *scene, const dx_run_options *opt,
                               dx_run_summary *sum, dx_error *err) {
  return dx_run_scene(scene, opt, sum, err);
}

#endif
