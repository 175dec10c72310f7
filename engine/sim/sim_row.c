/* The series row of a simulation's current state (sim.h): what the run
 * driver writes to series.csv and what the row callback and
 * dx_sim_series_row hand out, computed in one place so they are equal. */
#include <math.h>

#include "base/error.h"
#include "engine/output/run_row.h"
#include "engine/sim/sim.h"

/* Assembly area when there is no box: the bounding box of the particles (m^2). */
static double free_area(const dx_world *w) {
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (size_t k = 0; k < w->p.count; k++) {
    if (w->p.flags[k] & DX_PF_KINEMATIC) continue;
    int32_t b = w->p.vert_begin[k];
    for (int32_t q = b; q < b + w->p.vert_count[k]; q++) {
      x0 = fmin(x0, w->v.wx[q]), x1 = fmax(x1, w->v.wx[q]);
      y0 = fmin(y0, w->v.wy[q]), y1 = fmax(y1, w->v.wy[q]);
    }
  }
  return x1 > x0 ? (x1 - x0) * (y1 - y0) : 0;
}

dx_status dx_sim_row_compute(const dx_sim *s, double *values, dx_error *err) {
  dx_row_context ctx = {0};
  if (s->protocol) {
    const dx_proto_info *info = &s->info;
    ctx.phase = (int)info->phase, ctx.rld = info->rld, ctx.tau = info->tau;
    ctx.sigma_v = info->sigma_v, ctx.servo_error = info->servo_error;
    ctx.inertial_number = info->inertial_number;
    ctx.top_wall_dy = info->top_dy;
    ctx.area = info->box_length * info->box_height;
    /* a third of the current height centred on the shear plane y = H / 2
     * (the gap between the halves; docs/output-format.md) */
    const double yp = 0.5 * s->scene->shear.height, hb = info->box_height / 6;
    ctx.band_y0 = yp - hb, ctx.band_y1 = yp + hb;
    ctx.band_area = ctx.area / 3;
    dx_proto_stats ps;
    dx_protocol_stats(s->protocol, s->w, &ps);
    ctx.void_ratio = ps.void_ratio;
  } else {
    ctx.void_ratio = NAN;
    ctx.phase = DX_PHASE_FREE;
    ctx.tau = ctx.sigma_v = ctx.servo_error = ctx.inertial_number = NAN;
    ctx.top_wall_dy = NAN;
    ctx.area = free_area(s->w);
  }
  int64_t nfrag = 0;
  dx_breakage_stats(s->bk, s->w, &ctx.cracked_pct, &ctx.broken_pct, &nfrag);
  ctx.n_fragments = (double)nfrag;
  ctx.fn_mean0 = s->fn_mean0;
  return dx_row_compute(s->w, &ctx, values, err);
}

void dx_sim_row_notify(dx_sim *s, const double *values) {
  s->row_step = s->w->step;
  if (s->row_fn) s->row_fn(s->row_user, s, values, dx_series_ncolumns());
}
