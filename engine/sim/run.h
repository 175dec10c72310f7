/* The run driver: a scene from start to results folder.  The library
 * reports progress through a callback and never prints. */
#ifndef DX_ENGINE_RUN_H
#define DX_ENGINE_RUN_H

#include <stdbool.h>

#include "engine/dem/world.h"
#include "engine/output/output.h"

typedef struct dx_progress {
  const char *phase;    /* "compaction", "shearing", "run", ... */
  double rld;           /* shearing only, fraction */
  double fraction;      /* of the whole run, 0..1 (estimate) */
  double steps_per_s;
  double eta_s;         /* estimated seconds left (< 0: unknown) */
  int64_t step;
} dx_progress;

typedef void (*dx_progress_fn)(void *user, const dx_progress *p);

typedef struct dx_run_options {
  const char *out_dir;      /* NULL: scene output.dir, or results/<name> */
  const char *from;         /* checkpoint to start from, or NULL */
  dx_progress_fn progress;  /* may be NULL */
  void *progress_user;
  double progress_interval; /* s of wall time between progress calls (0: every step; < 0: 1 s) */
  const char *command_line; /* recorded in run.json */
  /* Continue an interrupted run in out_dir from its checkpoint-last.dxc:
   * series rows and snapshots after the checkpoint are dropped, the rest
   * kept, and the run goes on as if it had not stopped. */
  bool resume;
  /* Set (to nonzero) by the caller, e.g. from a signal handler, to stop the
   * run cleanly: checkpoint-last.dxc is written and dx_run returns
   * DX_ERR_INTERRUPTED.  May be NULL. */
  volatile int *stop;
} dx_run_options;

typedef struct dx_run_summary {
  char out_dir[1024];
  int64_t steps;
  double wall_s;
  size_t rows, snapshots;
} dx_run_summary;

dx_status dx_run(const dx_scene *scene, const dx_run_options *opt, dx_run_summary *sum,
                 dx_error *err);

#endif
