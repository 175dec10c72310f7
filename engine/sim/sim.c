/* The simulation object: creation order and the step around the world
 * (sim.h). */
#include "engine/sim/sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/fault.h"
#include "base/error.h"
#include "base/profile.h"
#include "engine/output/run_row.h"
#include "engine/output/output.h"

/* dx_sim_request_stop stores from signal handlers: only a lock-free atomic
 * is async-signal-safe. */
_Static_assert(ATOMIC_INT_LOCK_FREE == 2, "atomic_int must be lock-free");

void dx_sim_rearm(dx_sim *s) {
  /* without a protocol, breakage acts from the first step; a protocol arms
   * it when shearing starts */
  s->fracture_armed = !s->protocol || dx_protocol_phase(s->protocol) >= DX_PHASE_SHEARING;
}

dx_status dx_sim_create(const dx_scene *scene, dx_sim **out, dx_error *err) {
  *out = NULL;
  dx_sim *s = calloc(1, sizeof *s);
  if (!s) return dx_error_set(err, DX_ERR_NOMEM, "out of memory creating the simulation");
  s->scene = scene;
  s->info.phase = DX_PHASE_FREE;
  s->generation = 1;
  atomic_init(&s->stop, 0);
  s->row_step = -1;
  s->fn_mean0 = NAN;
  dx_status st;
  s->row = calloc((size_t)dx_series_ncolumns(), sizeof *s->row);
  if (!s->row) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory creating the simulation");
    goto fail;
  }
  DX_GOTO(dx_world_begin(scene, &s->w, err), fail);
  if (scene->shear.enabled) DX_GOTO(dx_protocol_create(s->w, scene, &s->protocol, err), fail);
  DX_GOTO(dx_world_finish(s->w, err), fail);
  /* breakage state only when the scene enables it (nothing otherwise) */
  DX_GOTO(dx_breakage_attach(&s->bk, s->w, err), fail);
  dx_sim_rearm(s);
  *out = s;
  return DX_OK;
fail:
  dx_sim_destroy(s);
  return st;
}

void dx_sim_destroy(dx_sim *s) {
  if (!s) return;
  dx_breakage_destroy(s->bk);
  dx_protocol_destroy(s->protocol);
  /* a distributed world owns this rank's share (s->w) and rank 0's whole
   * world (the view's) */
  if (s->dist) dx_dist_destroy(s->dist);
  else dx_world_destroy(s->w);
  free(s->view);
  dx_crack_lines_free(&s->cracks);
  free(s->row);
  free(s);
}

bool dx_sim_take_stop(dx_sim *s) {
  /* a plain load first: the exchange (a locked instruction) only when set */
  if (!atomic_load_explicit(&s->stop, memory_order_relaxed)) return false;
  return atomic_exchange_explicit(&s->stop, 0, memory_order_relaxed) != 0;
}

int64_t dx_sim_free_steps(const dx_sim *s) {
  const dx_scene *sc = s->scene;
  return sc->steps > 0 ? sc->steps : (int64_t)ceil(sc->duration / s->w->dt);
}

bool dx_sim_free_row_due(const dx_sim *s, int64_t k, int64_t total) {
  int64_t every = s->scene->output.interval > 0 ? s->scene->output.interval : 1000;
  return k % every == 0 || k == total;
}

dx_status dx_sim_permute_slots(dx_sim *s, const int32_t *perm, dx_error *err) {
  const size_t n = s->w->p.count;
  DX_CHECK(dx_world_permute_slots(s->w, perm, err));
  int32_t *inv = malloc((n + 1) * sizeof *inv);
  if (!inv) return dx_error_set(err, DX_ERR_NOMEM, "out of memory permuting %zu slots", n);
  for (size_t k = 0; k < n; k++) inv[perm[k]] = (int32_t)k;
  dx_status st = s->protocol ? dx_protocol_permute_slots(s->protocol, perm, inv, n, err) : DX_OK;
  if (st == DX_OK) st = dx_breakage_permute_slots(s->bk, perm, n, err);
  free(inv);
  s->generation++;
  return st;
}

dx_status dx_sim_step_once(dx_sim *s, dx_proto_info *info, dx_error *err) {
  dx_world *w = s->w;
  /* any step may rebuild the contacts or split a particle: views made
   * before it are stale from here on */
  s->generation++;
  if (s->protocol) {
    DX_CHECK(dx_protocol_begin_step(s->protocol, w, err));
    /* the phase of this step (also right after a checkpoint was read) */
    dx_sim_rearm(s);
  }
  if (s->dist) DX_CHECK(dx_dist_step(s->dist, 1, err)); /* its finiteness check agreed over the ranks */
  else DX_CHECK(dx_world_step_once(w, err));
  /* fracture checks (docs/breakage.md): only when breakage is on */
  if (s->bk && s->fracture_armed && w->step % s->scene->breakage.interval == 0) {
    if (s->dist) {
      /* over ranks: the stage runs on every rank's whole world, gathered
       * now (the same on every rank), each check on its particle's checker
       * with the results shared, and the shares are laid out from it again
       * (docs/scale-out.md, "Breakage") */
      DX_TIMED(&w->prof, "fracture", {
        dx_world *f = NULL;
        DX_CHECK(dx_dist_gather(s->dist, &f, err));
        dx_fault_point("fracture");
        DX_CHECK(dx_breakage_stage_ranks(s->bk, dx_dist_whole(s->dist), s->dist, err));
        DX_CHECK(dx_dist_layout_from_whole(s->dist, err));
      });
    } else {
      DX_TIMED(&w->prof, "fracture", {
        dx_fault_point("fracture");
        DX_CHECK(dx_breakage_stage(s->bk, w, err));
      });
    }
  }
  if (!s->dist) DX_CHECK(dx_world_check_finite(w, err));
  if (s->protocol) {
    DX_CHECK(dx_protocol_end_step(s->protocol, w, &s->info, err));
    /* the rld-0 state: the sample confined, shearing starts next step */
    if (s->info.checkpoint_due) DX_CHECK(dx_sim_fn_mean(s, &s->fn_mean0, err));
  } else {
    memset(&s->info, 0, sizeof s->info);
    s->info.phase = DX_PHASE_FREE;
    if (isnan(s->fn_mean0)) {
      double f;
      DX_CHECK(dx_sim_fn_mean(s, &f, err));
      if (f > 0) s->fn_mean0 = f;
    }
  }
  if (info) *info = s->info;
  return DX_OK;
}

/* ---- over MPI ranks ------------------------------------------------------------ */

static bool touching_particle_fn(const dx_world *w, size_t k, double *v) {
  *v = w->c.fn[k];
  return dx_row_particle_contact(&w->p, &w->c, k);
}

dx_status dx_sim_fn_mean(const dx_sim *s, double *fn, dx_error *err) {
  if (!s->dist) {
    *fn = dx_row_fn_mean(s->w);
    return DX_OK;
  }
  /* dx_row_fn_mean's terms in its contact order, over the ranks */
  double sum = 0;
  int64_t n = 0;
  DX_CHECK(dx_dist_sum_contacts(s->dist, s->w, touching_particle_fn, &sum, &n, err));
  *fn = n ? sum / (double)n : NAN;
  return DX_OK;
}

