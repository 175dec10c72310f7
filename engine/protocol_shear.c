/* The direct shear protocol (paper section 4, Fig. 5; docs/direct-shear.md):
 * builds the box of boundary particles and the generated sample, then drives
 * the walls through compaction (servo on the top wall, reduced friction),
 * relaxation (walls fixed until the out-of-balance ratio is small),
 * confinement (servo to sigma_v) and shearing (upper half at constant
 * velocity, servo holding sigma_v).  When a target void ratio is set, the
 * compaction friction is found by bisection over repeated preparations that
 * restart from the generated state.
 *
 * Frame: the inside of the box is x in [0, L], y >= 0 (bottom wall top face
 * at y = 0); the halves meet at y = H/2.  Units SI. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "contacts.h"
#include "error.h"
#include "protocol.h"

/* Wall group ids (high, so they do not collide with scene-defined groups). */
enum { G_LOWER = 101, G_UPPER = 102, G_TOP = 103 };

/* Constants of the protocol (documented in docs/direct-shear.md). */
#define COMPACT_SPEED 0.3      /* top wall speed cap in compaction, box heights per second */
#define SERVO_ALPHA 0.25       /* fraction of the stress error corrected per step by the stiffest (wall-contact) response */
#define STRESS_TOL 0.02        /* relative: compaction/confinement "reached" */
#define HOLD_STEPS 400         /* steps the stress must stay within STRESS_TOL */
#define BALANCE_EVERY 20       /* steps between out-of-balance evaluations */
#define MAX_ATTEMPTS 7         /* preparations (compactions) for the void ratio bisection */
#define PHASE_MAX_STEPS 400000 /* safety cap per preparation phase (reported in info) */
#define SAVE_MAGIC 0x53485231u
enum { PENDING_NONE = 0, PENDING_FULL_FRICTION = 1, PENDING_RESTART = 2 }; /* "SHR1": version of the saved protocol state */

struct dx_protocol {
  /* geometry */
  double L, H, t;           /* inside length, nominal height, wall thickness (m) */
  double gen_h;             /* generation region height (m) */
  double top0;              /* initial y of the top wall's lower face (m) */
  double solid_area;        /* sum of the free particles' areas (m^2) */
  double mean_d;            /* mean equal-area diameter of the free particles (m) */
  double mean_rho;          /* mass-weighted density (kg/m^3 per unit thickness) */
  double mu;                /* particle-particle friction of the scene's generator material */
  int gl, gu, gt;           /* indices of the wall groups in w->groups */
  /* phase state */
  int inited;
  dx_phase phase;
  int attempt;              /* preparation number, 0-based */
  double mu_c;              /* friction used during compaction and relaxation */
  double lo, hi;            /* bisection bracket of mu_c */
  double e_lo, e_hi;        /* void ratios at the bracket ends (NaN = unknown) */
  double e_reached;         /* void ratio at the start of shearing */
  int64_t hold;             /* steps within tolerance */
  int64_t phase_steps;      /* steps in the current phase */
  int64_t phase_step0;      /* w->step at the phase start */
  double balance;           /* last out-of-balance ratio */
  double sigma_v, tau;      /* last measured boundary stresses (Pa) */
  double shear_x0;          /* upper group x displacement at the start of shearing (m) */
  int64_t last_row;         /* index of the last series row during shearing */
  int rld4_done;
  int64_t nbuilds;          /* w->broad_builds after the last mu_c application */
  int64_t pending;          /* action for the start of the next step (PENDING_*): a
                               contact rebuild zeroes the overlap areas, which the
                               output of this step must still see */
  /* the generated state (poses of every particle, walls included), for the
   * restart of a preparation */
  size_t ngen;
  double *gx, *gy, *gth;
  double gdisp[3][2];
  char label[32];
};

/* ---- helpers ------------------------------------------------------------- */

static int group_index(const dx_world *w, uint32_t id) {
  for (int g = 0; g < w->ngroups; g++)
    if (w->groups[g].id == id) return g;
  return -1;
}

static dx_status add_wall(dx_world *w, double x0, double y0, double x1, double y1, uint32_t group,
                          dx_motion motion, int material, int index, dx_error *err) {
  dx_scene_body b;
  memset(&b, 0, sizeof b);
  b.nverts = 4;
  double xs[4] = {x0, x1, x1, x0}, ys[4] = {y0, y0, y1, y1};
  memcpy(b.vx, xs, sizeof xs);
  memcpy(b.vy, ys, sizeof ys);
  b.kinematic = true;
  b.motion = motion;
  b.group = group;
  b.material = material;
  return dx_world_add_scene_body(w, &b, index, err);
}

/* Lower face of the top wall (m): its particles' minimum vertex y. */
static double top_y(const dx_protocol *p, const dx_world *w) {
  return p->top0 + w->groups[p->gt].disp[1];
}

/* Void ratio from the pore area: box area L h minus the area the particles
 * really cover inside it, i.e. their areas less every overlap (between
 * particles, counted twice in the sum of areas, and with the walls, which
 * lies outside the box).  With Table 3's soft contacts the overlaps hold
 * over 10 % of the solid area at 2 MPa, so the nominal (L h - sum A) / sum A
 * would understate the pores (docs/direct-shear.md). */
static double void_ratio(const dx_protocol *p, const dx_world *w) {
  double ov = 0;
  for (size_t k = 0; k < w->c.count; k++)
    if (w->c.area[k] > 0) ov += w->c.area[k];
  double solid = p->solid_area - ov;
  return (p->L * top_y(p, w) - solid) / solid;
}

static double nominal_void_ratio(const dx_protocol *p, const dx_world *w) {
  return (p->L * top_y(p, w) - p->solid_area) / p->solid_area;
}

/* mean |resultant| on free particles / mean |contact force| over touching
 * contacts: 0 in static equilibrium. */
static double out_of_balance(const dx_world *w) {
  const dx_particles *q = &w->p;
  double fr = 0, fc = 0;
  size_t nr = 0, nc = 0;
  for (size_t k = 0; k < q->count; k++) {
    if (q->flags[k] & DX_PF_KINEMATIC) continue;
    fr += hypot(q->fx[k], q->fy[k]);
    nr++;
  }
  for (size_t k = 0; k < w->c.count; k++) {
    if (!(w->c.area[k] > 0)) continue;
    fc += hypot(w->c.fx[k], w->c.fy[k]);
    nc++;
  }
  if (nr == 0 || nc == 0) return INFINITY;
  return (fr / (double)nr) / (fc / (double)nc);
}

/* Touching contacts between a free particle and a wall of group gid. */
static int wall_contacts(const dx_world *w, uint32_t gid) {
  int n = 0;
  for (size_t k = 0; k < w->c.count; k++) {
    if (!(w->c.area[k] > 0)) continue;
    int32_t i = w->c.i[k], j = w->c.j[k];
    n += ((w->p.flags[i] & DX_PF_KINEMATIC) && (uint32_t)w->p.group[i] == gid) ||
         ((w->p.flags[j] & DX_PF_KINEMATIC) && (uint32_t)w->p.group[j] == gid);
  }
  return n;
}

/* Scales the particle-particle friction of the current contacts to mu_c
 * (wall friction mu' is kept). */
static void apply_mu(dx_protocol *p, dx_world *w) {
  for (size_t k = 0; k < w->c.count; k++) {
    int32_t i = w->c.i[k], j = w->c.j[k];
    if ((w->p.flags[i] | w->p.flags[j]) & DX_PF_KINEMATIC) continue;
    w->c_mu[k] = p->mu_c;
  }
  p->nbuilds = w->broad_builds;
}

/* Rebuilds the contact list now (after a fresh vertex transform, as the
 * pipeline would) so that the reduced friction applies from the first step
 * a new contact exists. */
static dx_status refresh_contacts(dx_protocol *p, dx_world *w, bool reduced, dx_error *err) {
  if (w->use_ref)
    dx_transform_ref(&w->p, &w->v);
  else
    dx_transform_fast(&w->p, &w->v);
  DX_CHECK(dx_contacts_rebuild(w, err));
  if (reduced) apply_mu(p, w);
  p->nbuilds = w->broad_builds;
  return DX_OK;
}

static void set_phase(dx_protocol *p, const dx_world *w, dx_phase ph) {
  p->phase = ph;
  p->hold = 0;
  p->phase_steps = 0;
  p->phase_step0 = w->step;
}

/* Restores the generated state for a new preparation with friction mu_c. */
static dx_status restart_preparation(dx_protocol *p, dx_world *w, dx_error *err) {
  dx_particles *q = &w->p;
  if (q->count != p->ngen)
    return dx_error_set(err, DX_ERR_INTERNAL, "shear protocol: %zu particles, generated %zu",
                        q->count, p->ngen);
  memcpy(q->x, p->gx, p->ngen * sizeof(double));
  memcpy(q->y, p->gy, p->ngen * sizeof(double));
  memcpy(q->theta, p->gth, p->ngen * sizeof(double));
  memset(q->vx, 0, p->ngen * sizeof(double));
  memset(q->vy, 0, p->ngen * sizeof(double));
  memset(q->omega, 0, p->ngen * sizeof(double));
  int gi[3] = {p->gl, p->gu, p->gt};
  for (int g = 0; g < 3; g++) {
    w->groups[gi[g]].disp[0] = p->gdisp[g][0];
    w->groups[gi[g]].disp[1] = p->gdisp[g][1];
    w->groups[gi[g]].vel[0] = w->groups[gi[g]].vel[1] = 0;
  }
  w->c.count = 0; /* no contact history survives a restart */
  DX_CHECK(refresh_contacts(p, w, true, err));
  set_phase(p, w, DX_PHASE_COMPACTION);
  return DX_OK;
}

/* Next compaction friction after a preparation reached e with mu_c: e grows
 * with friction.  The bracket [lo, hi] starts as [0, mu]; the ends are tried
 * first (full friction is the cheapest outcome when it already fits), then
 * linear interpolation kept inside the middle 80 % of the bracket. */
static double next_mu(dx_protocol *p, double e, double target) {
  if (e > target) {
    p->hi = p->mu_c;
    p->e_hi = e;
  } else {
    p->lo = p->mu_c;
    p->e_lo = e;
  }
  if (isnan(p->e_lo)) return p->lo;
  if (isnan(p->e_hi)) return p->hi;
  double f = (target - p->e_lo) / (p->e_hi - p->e_lo);
  if (!isfinite(f)) f = 0.5;
  f = fmin(0.9, fmax(0.1, f));
  return p->lo + f * (p->hi - p->lo);
}

/* ---- creation -------------------------------------------------------------- */

dx_status dx_protocol_create(dx_world *w, const dx_scene *scene, dx_protocol **out, dx_error *err) {
  *out = NULL;
  const dx_shear *sh = &scene->shear;
  if (!sh->enabled) return dx_error_set(err, DX_ERR_SCENE, "shear_box: not enabled");
  if (!scene->gen.enabled || scene->gen.ngrad < 1)
    return dx_error_set(err, DX_ERR_SCENE,
                        "shear_box.enabled needs generator.enabled with a gradation (the protocol "
                        "generates the sample inside the box)");
  if (sh->gap >= 0.5 * sh->height)
    return dx_error_set(err, DX_ERR_SCENE, "shear_box.gap: %g m must be below half the height %g m",
                        sh->gap, 0.5 * sh->height);
  dx_protocol *p = calloc(1, sizeof *p);
  if (!p) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (shear protocol)");
  p->L = sh->length;
  p->H = sh->height;
  p->t = sh->wall_thickness;
  p->gen_h = 2.0 * sh->height;
  /* a hair above the generation region: no particle touches it at first */
  p->top0 = p->gen_h + 1e-3 * p->H;
  const int mat = scene->gen.material;
  const double L = p->L, H = p->H, t = p->t, half = 0.5 * H, g2 = 0.5 * sh->gap;
  /* the end walls over which the other half slides are thick enough to
   * cover the whole lateral travel: the box never opens */
  const double ext = sh->rld_end * L + t;
  const double ytop = p->top0 + t;
  dx_status st;
  int wi = 0;
  DX_GOTO(add_wall(w, -ext, -t, L + ext, 0, G_LOWER, DX_MOTION_FIXED, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, -t, 0, 0, half - g2, G_LOWER, DX_MOTION_FIXED, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, L, 0, L + ext, half - g2, G_LOWER, DX_MOTION_FIXED, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, -ext, half + g2, 0, ytop, G_UPPER, DX_MOTION_FIXED, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, L, half + g2, L + t, ytop, G_UPPER, DX_MOTION_FIXED, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, -t, p->top0, L + t, p->top0 + t, G_TOP, DX_MOTION_SERVO, mat, wi++, err), fail);
  for (size_t k = 0; k < w->p.count; k++)
    if ((uint32_t)w->p.group[k] == G_UPPER || (uint32_t)w->p.group[k] == G_TOP)
      w->p.flags[k] |= DX_PF_UPPER;
  dx_generator g = scene->gen;
  g.region[0] = 0;
  g.region[1] = 0;
  g.region[2] = L;
  g.region[3] = p->gen_h;
  size_t first = w->p.count;
  DX_GOTO(dx_world_add_generated(w, &g, err), fail);
  double area = 0, dsum = 0;
  size_t n = 0;
  for (size_t k = first; k < w->p.count; k++) {
    area += w->p.area[k];
    dsum += sqrt(4 * w->p.area[k] / M_PI);
    n++;
  }
  if (n == 0) {
    st = dx_error_set(err, DX_ERR_SCENE, "shear_box: the generator made no particle");
    goto fail;
  }
  p->solid_area = area;
  p->mean_d = dsum / (double)n;
  p->mean_rho = scene->materials[mat].density;
  p->mu = scene->materials[mat].mu;
  p->gl = group_index(w, G_LOWER);
  p->gu = group_index(w, G_UPPER);
  p->gt = group_index(w, G_TOP);
  if (p->gl < 0 || p->gu < 0 || p->gt < 0) {
    st = dx_error_set(err, DX_ERR_INTERNAL, "shear protocol: wall groups missing");
    goto fail;
  }
  p->phase = DX_PHASE_GENERATION;
  *out = p;
  return DX_OK;
fail:
  dx_protocol_destroy(p);
  return st;
}

void dx_protocol_destroy(dx_protocol *p) {
  if (!p) return;
  free(p->gx);
  free(p->gy);
  free(p->gth);
  free(p);
}

/* First step after dx_world_finish: remember the generated state. */
static dx_status lazy_init(dx_protocol *p, dx_world *w, dx_error *err) {
  size_t n = w->p.count;
  p->ngen = n;
  p->gx = malloc((n + 1) * sizeof(double));
  p->gy = malloc((n + 1) * sizeof(double));
  p->gth = malloc((n + 1) * sizeof(double));
  if (!p->gx || !p->gy || !p->gth)
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (shear protocol, %zu particles)", n);
  memcpy(p->gx, w->p.x, n * sizeof(double));
  memcpy(p->gy, w->p.y, n * sizeof(double));
  memcpy(p->gth, w->p.theta, n * sizeof(double));
  int gi[3] = {p->gl, p->gu, p->gt};
  for (int g = 0; g < 3; g++) {
    p->gdisp[g][0] = w->groups[gi[g]].disp[0];
    p->gdisp[g][1] = w->groups[gi[g]].disp[1];
  }
  p->lo = 0;
  p->hi = p->mu;
  p->e_lo = p->e_hi = NAN;
  p->mu_c = p->mu;
  p->attempt = 0;
  p->e_reached = NAN;
  p->inited = 1;
  set_phase(p, w, DX_PHASE_COMPACTION);
  return refresh_contacts(p, w, true, err);
}

/* ---- stepping ------------------------------------------------------------- */

/* Velocity of the servo-controlled top wall (m/s, + up) for a target stress:
 * v = gain (sigma - target), gain = ALPHA L / (kn N dt): a wall moving by
 * v dt changes the stress on its N contacts by about kn N v dt / L, so one
 * step corrects at most ALPHA of the error even for the stiffest response. */
static double servo_velocity(const dx_protocol *p, const dx_world *w, double target, double vmax) {
  int nc = wall_contacts(w, G_TOP);
  const dx_material *m = &w->scene->materials[w->scene->gen.material];
  double gain = SERVO_ALPHA * p->L / (m->kn * (nc > 1 ? nc : 1) * w->dt);
  double v = gain * (p->sigma_v - target);
  return fmax(-vmax, fmin(vmax, v));
}

static double shear_velocity(const dx_protocol *p, const dx_world *w) {
  return w->scene->shear.rld_rate * p->L;
}

dx_status dx_protocol_step(dx_protocol *p, dx_world *w, dx_proto_info *info, dx_error *err) {
  const dx_shear *sh = &w->scene->shear;
  memset(info, 0, sizeof *info);
  if (!p->inited) DX_CHECK(lazy_init(p, w, err));
  if (p->pending == PENDING_FULL_FRICTION) DX_CHECK(refresh_contacts(p, w, false, err));
  if (p->pending == PENDING_RESTART) DX_CHECK(restart_preparation(p, w, err));
  p->pending = PENDING_NONE;
  /* also right after a checkpoint was read mid-shearing */
  w->fracture_armed = p->phase >= DX_PHASE_SHEARING;
  dx_wall_group *gu = &w->groups[p->gu], *gt = &w->groups[p->gt];
  const double vsh = shear_velocity(p, w);
  const bool reduced = p->phase == DX_PHASE_COMPACTION || p->phase == DX_PHASE_RELAXATION;
  /* compaction moves the top wall by about H: at most COMPACT_SPEED H per second;
   * the confinement and shearing servo follows dilation at a few times the
   * shear rate */
  const double vmax_c = COMPACT_SPEED * p->H, vmax_s = fmax(2.0 * vsh, 0.01 * p->H);
  switch (p->phase) {
  case DX_PHASE_COMPACTION:
    gt->vel[1] = servo_velocity(p, w, sh->compaction_stress, vmax_c);
    break;
  case DX_PHASE_CONFINEMENT:
    gt->vel[1] = servo_velocity(p, w, sh->sigma_v, vmax_s);
    break;
  case DX_PHASE_SHEARING:
    gt->vel[1] = servo_velocity(p, w, sh->sigma_v, vmax_s);
    gt->vel[0] = gu->vel[0] = vsh;
    break;
  default:
    gt->vel[0] = gt->vel[1] = gu->vel[0] = 0;
    break;
  }
  if (reduced && dx_contacts_stale(w)) DX_CHECK(refresh_contacts(p, w, true, err));
  DX_CHECK(dx_world_step_once(w, err));
  if (reduced && w->broad_builds != p->nbuilds) apply_mu(p, w);
  p->phase_steps++;

  /* measure */
  p->sigma_v = gt->force[1] / p->L;
  p->tau = -(gu->force[0] + gt->force[0]) / p->L;
  const double h = top_y(p, w);
  double target = p->phase == DX_PHASE_COMPACTION ? sh->compaction_stress : sh->sigma_v;
  double serr = (p->sigma_v - target) / target;
  info->phase = p->phase;
  info->box_length = p->L;
  info->box_height = h;
  info->sigma_v = p->sigma_v;
  info->tau = p->tau;
  info->servo_error = serr;
  double rld = p->phase >= DX_PHASE_SHEARING ? (gu->disp[0] - p->shear_x0) / p->L : 0;
  info->rld = rld;

  switch (p->phase) {
  case DX_PHASE_COMPACTION:
    p->hold = fabs(serr) < STRESS_TOL ? p->hold + 1 : 0;
    info->progress = fmin(1.0, fmax(0.0, p->sigma_v / sh->compaction_stress));
    if (p->hold >= HOLD_STEPS || p->phase_steps >= PHASE_MAX_STEPS) {
      gt->vel[1] = 0;
      info->row_due = true;
      set_phase(p, w, DX_PHASE_RELAXATION);
    }
    break;
  case DX_PHASE_RELAXATION:
    if (p->phase_steps % BALANCE_EVERY == 0) p->balance = out_of_balance(w);
    info->progress = p->balance > 0 ? fmin(1.0, fmax(0.0, log(p->balance) / log(sh->balance_tol))) : 1;
    if ((p->phase_steps >= HOLD_STEPS && p->phase_steps % BALANCE_EVERY == 0 &&
         p->balance < sh->balance_tol) ||
        p->phase_steps >= PHASE_MAX_STEPS) {
      info->row_due = true;
      info->snapshot_due = true;
      info->snapshot_label = "end-compaction";
      /* full friction from the next step on */
      p->pending = PENDING_FULL_FRICTION;
      set_phase(p, w, DX_PHASE_CONFINEMENT);
    }
    break;
  case DX_PHASE_CONFINEMENT: {
    p->hold = fabs(serr) < STRESS_TOL ? p->hold + 1 : 0;
    if (p->phase_steps % BALANCE_EVERY == 0) p->balance = out_of_balance(w);
    info->progress = fmin(1.0, (double)p->hold / HOLD_STEPS);
    bool done = p->hold >= HOLD_STEPS && p->balance < 10 * sh->balance_tol;
    if (!done && p->phase_steps < PHASE_MAX_STEPS) break;
    double e = void_ratio(p, w);
    info->row_due = true;
    double tgt = sh->target_void_ratio;
    bool accept = tgt <= 0 || fabs(e - tgt) <= sh->void_ratio_tol || p->attempt + 1 >= MAX_ATTEMPTS ||
                  (e < tgt && p->mu_c >= p->mu) || (e > tgt && p->mu_c <= 0);
    if (!accept) {
      p->mu_c = next_mu(p, e, tgt);
      p->attempt++;
      p->pending = PENDING_RESTART;
      break;
    }
    p->e_reached = e;
    info->snapshot_due = true;
    info->snapshot_label = "rld-0";
    info->checkpoint_due = true;
    p->shear_x0 = gu->disp[0];
    p->last_row = 0;
    p->rld4_done = 0;
    dx_world_mark_reference(w);
    w->fracture_armed = true; /* breakage (when on) acts from the start of shearing */
    set_phase(p, w, DX_PHASE_SHEARING);
    break;
  }
  case DX_PHASE_SHEARING: {
    double gdot = vsh / h;
    info->inertial_number = gdot * p->mean_d / sqrt(fmax(p->sigma_v, 1e-300) / p->mean_rho);
    info->progress = fmin(1.0, rld / sh->rld_end);
    int64_t row = (int64_t)floor(rld / sh->output_rld + 1e-9);
    if (row > p->last_row) {
      p->last_row = row;
      info->row_due = true;
    }
    if (!p->rld4_done && sh->rld_end > 0.04 + 1e-12 && rld >= 0.04 - 1e-12) {
      p->rld4_done = 1;
      info->snapshot_due = true;
      info->snapshot_label = "rld-4";
    }
    if (rld >= sh->rld_end - 1e-12) {
      info->row_due = true;
      info->snapshot_due = true;
      snprintf(p->label, sizeof p->label, "rld-%g", 100 * sh->rld_end);
      info->snapshot_label = p->label;
      info->finished = true;
      gt->vel[0] = gt->vel[1] = gu->vel[0] = 0;
      set_phase(p, w, DX_PHASE_FREE);
    }
    break;
  }
  case DX_PHASE_FREE:
    info->finished = true;
    info->progress = 1;
    break;
  default:
    break;
  }
  return DX_OK;
}

/* ---- queries for tests and the documentation --------------------------------- */

void dx_protocol_stats(const dx_protocol *p, const dx_world *w, dx_proto_stats *out) {
  out->void_ratio = p->inited || p->phase == DX_PHASE_GENERATION ? void_ratio(p, w) : NAN;
  out->void_ratio_nominal = nominal_void_ratio(p, w);
  out->void_ratio_start = p->e_reached;
  out->compaction_friction = p->mu_c;
  out->attempts = p->attempt + 1;
  out->solid_area = p->solid_area;
  out->mean_size = p->mean_d;
  out->balance = p->balance;
  out->phase_steps = p->phase_steps;
}

/* ---- save / load ---------------------------------------------------------------- */

/* Fixed part of the saved state (host byte order, like the rest of the
 * checkpoint, which records the byte order it was written with). */
typedef struct saved_state {
  uint32_t magic, pad;
  int64_t phase, attempt, hold, phase_steps, phase_step0, last_row, rld4_done, ngen, nbuilds, pending;
  double mu_c, lo, hi, e_lo, e_hi, e_reached, balance, sigma_v, tau, shear_x0;
  double top0, solid_area, mean_d;
  double gdisp[3][2];
} saved_state;

size_t dx_protocol_save(const dx_protocol *p, void *buf, size_t cap) {
  size_t need = sizeof(saved_state) + 3 * p->ngen * sizeof(double);
  if (!buf || cap < need) return need;
  saved_state s;
  memset(&s, 0, sizeof s);
  s.magic = SAVE_MAGIC;
  s.phase = p->inited ? (int64_t)p->phase : -1;
  s.attempt = p->attempt, s.hold = p->hold, s.phase_steps = p->phase_steps;
  s.phase_step0 = p->phase_step0, s.last_row = p->last_row, s.rld4_done = p->rld4_done;
  s.ngen = (int64_t)p->ngen, s.nbuilds = p->nbuilds, s.pending = p->pending;
  s.mu_c = p->mu_c, s.lo = p->lo, s.hi = p->hi, s.e_lo = p->e_lo, s.e_hi = p->e_hi;
  s.e_reached = p->e_reached, s.balance = p->balance, s.sigma_v = p->sigma_v, s.tau = p->tau;
  s.shear_x0 = p->shear_x0, s.top0 = p->top0, s.solid_area = p->solid_area, s.mean_d = p->mean_d;
  memcpy(s.gdisp, p->gdisp, sizeof s.gdisp);
  unsigned char *b = buf;
  memcpy(b, &s, sizeof s);
  b += sizeof s;
  size_t n = p->ngen * sizeof(double);
  if (n) {
    memcpy(b, p->gx, n);
    memcpy(b + n, p->gy, n);
    memcpy(b + 2 * n, p->gth, n);
  }
  return need;
}

dx_status dx_protocol_load(dx_protocol *p, const void *buf, size_t n, dx_error *err) {
  saved_state s;
  if (n < sizeof s)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "protocol state: %zu bytes, need at least %zu", n,
                        sizeof s);
  memcpy(&s, buf, sizeof s);
  if (s.magic != SAVE_MAGIC)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "protocol state: not a shear protocol state (tag 0x%08x, expected 0x%08x)",
                        s.magic, SAVE_MAGIC);
  if (s.ngen < 0 || (size_t)s.ngen > (n - sizeof s) / (3 * sizeof(double)) ||
      n != sizeof s + 3 * (size_t)s.ngen * sizeof(double))
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "protocol state: %zu bytes do not hold %lld generated poses", n,
                        (long long)s.ngen);
  if (s.phase < -1 || s.phase > DX_PHASE_FREE)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "protocol state: phase %lld out of range",
                        (long long)s.phase);
  size_t ng = (size_t)s.ngen, bytes = ng * sizeof(double);
  double *gx = malloc(bytes + 8), *gy = malloc(bytes + 8), *gth = malloc(bytes + 8);
  if (!gx || !gy || !gth) {
    free(gx), free(gy), free(gth);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (protocol state)");
  }
  const unsigned char *b = (const unsigned char *)buf + sizeof s;
  memcpy(gx, b, bytes);
  memcpy(gy, b + bytes, bytes);
  memcpy(gth, b + 2 * bytes, bytes);
  free(p->gx), free(p->gy), free(p->gth);
  p->gx = gx, p->gy = gy, p->gth = gth;
  p->ngen = ng;
  p->inited = s.phase >= 0;
  p->phase = s.phase >= 0 ? (dx_phase)s.phase : DX_PHASE_GENERATION;
  p->attempt = (int)s.attempt, p->hold = s.hold, p->phase_steps = s.phase_steps;
  p->phase_step0 = s.phase_step0, p->last_row = s.last_row, p->rld4_done = (int)s.rld4_done;
  p->nbuilds = s.nbuilds;
  p->pending = s.pending;
  p->mu_c = s.mu_c, p->lo = s.lo, p->hi = s.hi, p->e_lo = s.e_lo, p->e_hi = s.e_hi;
  p->e_reached = s.e_reached, p->balance = s.balance, p->sigma_v = s.sigma_v, p->tau = s.tau;
  p->shear_x0 = s.shear_x0, p->top0 = s.top0, p->solid_area = s.solid_area, p->mean_d = s.mean_d;
  memcpy(p->gdisp, s.gdisp, sizeof s.gdisp);
  return DX_OK;
}
