/* The public embedding API, the simulation's control: stepping and running
 * (the same dx_sim_step_once sequence as the run driver, engine/sim/run.c),
 * the stop request, the state, the series and checkpoints.  Every entry
 * point checks its object arguments: a NULL is DX_ERR_ARGUMENT, not a
 * crash inside the engine. */
#include <math.h>
#include <string.h>

#include "base/error.h"
#include "engine/output/output.h"
#include "engine/sim/checkpoint.h"
#include "engine/sim/sim.h"

int dx_api_version(void) { return DX_API_VERSION; }

/* The public names of the particle flags are the engine's. */
_Static_assert(DX_PARTICLE_WALL == DX_PF_KINEMATIC && DX_PARTICLE_SERVO == DX_PF_SERVO &&
                   DX_PARTICLE_BREAKABLE == DX_PF_BREAKABLE && DX_PARTICLE_CRACKED == DX_PF_CRACKED &&
                   DX_PARTICLE_FRAGMENT == DX_PF_FRAGMENT && DX_PARTICLE_UPPER == DX_PF_UPPER,
               "public particle flags differ from the engine's");

static dx_status null_sim(const char *fn, dx_error *err) {
  return dx_error_set(err, DX_ERR_ARGUMENT, "%s: the simulation is NULL", fn);
}

/* The row of the step just made, when one is due, to the row callback.
 * Without a callback nothing is computed (a row costs a pass over the
 * contacts); the step is still recorded as a row step. */
static dx_status emit_row(dx_sim *s, dx_error *err) {
  if (s->row_fn) DX_CHECK(dx_sim_row_compute(s, s->row, err));
  dx_sim_row_notify(s, s->row);
  return DX_OK;
}

/* A free run's rows start with one of the initial state, as series.csv's. */
static dx_status start_row(dx_sim *s, dx_error *err) {
  if (!s->protocol && s->w->step == 0 && s->row_step != 0) DX_CHECK(emit_row(s, err));
  return DX_OK;
}

/* Whether the run to until_rld (< 0: to the end) is over, before a step. */
static bool run_done(const dx_sim *s, double until_rld, int64_t free_total) {
  if (!s->protocol) return s->w->step >= free_total;
  const dx_proto_info *in = &s->info;
  return in->finished || (until_rld >= 0 && in->phase == DX_PHASE_SHEARING && in->rld >= until_rld);
}

/* Up to n steps (n < 0: until run_done), with the rows and the stop
 * request checked at each: the loop behind dx_sim_step and dx_sim_run. */
static dx_status advance(dx_sim *s, int64_t n, double until_rld, dx_error *err) {
  int64_t free_total = s->protocol ? 0 : dx_sim_free_steps(s);
  DX_CHECK(start_row(s, err));
  for (int64_t k = 0; n < 0 || k < n; k++) {
    if (n < 0 && run_done(s, until_rld, free_total)) break;
    if (dx_sim_take_stop(s))
      return dx_error_set(err, DX_ERR_INTERRUPTED, "stopped on request at step %lld",
                          (long long)s->w->step);
    DX_CHECK(dx_sim_step_once(s, NULL, err));
    bool due = s->protocol ? s->info.row_due : dx_sim_free_row_due(s, s->w->step, free_total);
    if (due) DX_CHECK(emit_row(s, err));
  }
  return DX_OK;
}

dx_status dx_sim_step(dx_sim *sim, int64_t n, dx_error *err) {
  if (!sim) return null_sim("dx_sim_step", err);
  if (n < 0) return dx_error_set(err, DX_ERR_ARGUMENT, "dx_sim_step: negative step count %lld", (long long)n);
  return advance(sim, n, DX_RLD_END, err);
}

dx_status dx_sim_run(dx_sim *sim, double until_rld, dx_error *err) {
  if (!sim) return null_sim("dx_sim_run", err);
  if (isnan(until_rld)) return dx_error_set(err, DX_ERR_ARGUMENT, "dx_sim_run: the RLD is NaN");
  if (!sim->protocol && until_rld >= 0)
    return dx_error_set(err, DX_ERR_UNSUPPORTED,
                        "dx_sim_run: scene '%s' has no shear box, so no RLD to run to (%g): run it "
                        "to its end (DX_RLD_END) or step it",
                        sim->scene->name, until_rld);
  return advance(sim, -1, until_rld, err);
}

void dx_sim_request_stop(dx_sim *sim) {
  if (sim) atomic_store_explicit(&sim->stop, 1, memory_order_relaxed);
}

uint64_t dx_sim_generation(const dx_sim *sim) { return sim ? sim->generation : 0; }

const dx_world *dx_sim_world(const dx_sim *sim) { return sim ? sim->w : NULL; }

void dx_sim_get_state(const dx_sim *sim, dx_sim_state *out) {
  memset(out, 0, sizeof *out);
  if (!sim) return;
  const dx_world *w = sim->w;
  const dx_proto_info *in = &sim->info;
  out->step = w->step;
  out->time = w->t, out->dt = w->dt;
  out->phase = in->phase;
  out->rld = in->rld, out->tau = in->tau, out->sigma_v = in->sigma_v;
  out->box_length = in->box_length, out->box_height = in->box_height;
  out->finished = sim->protocol ? in->finished : w->step >= dx_sim_free_steps(sim);
  out->generation = sim->generation;
  out->particles = w->p.count;
  out->contacts = w->c.count;
}

void dx_sim_set_row_callback(dx_sim *sim, dx_row_fn fn, void *user) {
  if (!sim) return;
  sim->row_fn = fn;
  sim->row_user = user;
}

const char *dx_series_column(int k) {
  return k >= 0 && k < dx_series_ncolumns() ? dx_series_columns[k] : NULL;
}

dx_status dx_sim_series_row(const dx_sim *sim, double *values, size_t n, dx_error *err) {
  if (!sim) return null_sim("dx_sim_series_row", err);
  if (!values || n < (size_t)dx_series_ncolumns())
    return dx_error_set(err, DX_ERR_ARGUMENT, "dx_sim_series_row: room for %zu values, the row has %d",
                        values ? n : 0, dx_series_ncolumns());
  return dx_sim_row_compute(sim, values, err);
}

dx_status dx_sim_checkpoint(const dx_sim *sim, const char *path, dx_error *err) {
  if (!sim) return null_sim("dx_sim_checkpoint", err);
  if (!path) return dx_error_set(err, DX_ERR_ARGUMENT, "dx_sim_checkpoint: the path is NULL");
  return dx_checkpoint_write(sim, path, err);
}

dx_status dx_sim_restore(dx_sim *sim, const char *path, dx_error *err) {
  if (!sim) return null_sim("dx_sim_restore", err);
  if (!path) return dx_error_set(err, DX_ERR_ARGUMENT, "dx_sim_restore: the path is NULL");
  dx_status st = dx_checkpoint_read(sim, path, err);
  /* a refused file changed nothing (every check runs first), but a read
   * that failed part way may have replaced arrays: stale either way */
  sim->generation++;
  if (st == DX_OK) {
    /* the last step's report belongs to the state replaced: it must not end
     * a run (finished) or give the RLD; the next step reports afresh, as
     * after the driver's resume into a new simulation */
    memset(&sim->info, 0, sizeof sim->info);
    sim->info.phase = sim->protocol ? dx_protocol_phase(sim->protocol) : DX_PHASE_FREE;
  }
  return st;
}
