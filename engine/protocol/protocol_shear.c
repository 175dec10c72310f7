/* The direct shear protocol (paper section 4, Fig. 5; docs/direct-shear.md):
 * builds the box of boundary particles and the generated sample, then drives
 * the walls through compaction (hydrostatic: servo on the top wall and on
 * both side walls, which close from a widened box to mechanical stops at
 * x = 0 and x = L; reduced or raised friction),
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

#include "engine/dem/contacts.h"
#include "base/error.h"
#include "engine/protocol/protocol.h"
#include "engine/geom/polygon.h"
#include "engine/par/dist.h"

/* Wall group ids (high, so they do not collide with scene-defined groups).
 * During compaction the side walls form the groups G_LEFT and G_RIGHT (each
 * servo-controlled in x) and G_LOWER holds the bottom alone; at the end of
 * compaction the side walls are regrouped into G_LOWER and G_UPPER. */
enum { G_LOWER = 101, G_UPPER = 102, G_TOP = 103, G_LEFT = 104, G_RIGHT = 105 };
enum { NGROUPS = 5 };
/* the four side walls, in creation order */
enum { W_LL = 0, W_LR = 1, W_UL = 2, W_UR = 3 };

/* Constants of the protocol (documented in docs/direct-shear.md). */
#define COMPACT_SPEED 0.3      /* top wall speed cap in compaction, box heights per second */
#define SERVO_ALPHA 0.25       /* fraction of the stress error corrected per step by the stiffest (wall-contact) response */
#define STRESS_TOL 0.02        /* relative: compaction/confinement "reached" */
#define HOLD_STEPS 400         /* steps the stress must stay within STRESS_TOL */
#define BALANCE_EVERY 20       /* steps between out-of-balance evaluations */
#define MAX_ATTEMPTS 7         /* preparations (compactions) for the void ratio bisection */
#define PHASE_MAX_STEPS 400000 /* safety cap per preparation phase (reported in info) */
#define SIDE_CREEP 0.02        /* side wall closing speed after the hydrostatic target is held, box heights per second */
#define SAVE_MAGIC 0x53485232u /* "SHR2": version 2 of the saved protocol state (hydrostatic compaction) */
#define SAVE_MAGIC_V1 0x53485231u
enum { PENDING_NONE = 0, PENDING_FULL_FRICTION = 1, PENDING_RESTART = 2 };

struct dx_protocol {
  /* geometry */
  double L, H, t;           /* inside length, nominal height, wall thickness (m) */
  double gen_h;             /* generation region height (m) */
  double top0;              /* initial y of the top wall's lower face (m) */
  double solid_area;        /* sum of the free particles' areas (m^2) */
  double mean_d;            /* mean equal-area diameter of the free particles (m) */
  double mean_rho;          /* density of the sample's material (kg/m^3) */
  double mu;                /* particle-particle friction of the scene's generator material */
  double dL;                /* side wall travel in compaction: (widening - 1) L / 2 (m) */
  double mu_max;            /* upper end of the compaction friction search */
  double mu_start;          /* friction of the first preparation (mu unless the scene names one) */
  int gl, gu, gt, gleft, gright; /* indices of the wall groups in w->groups */
  int32_t side[4];          /* particle ids of the side walls (W_LL..W_UR), whose slots
                               side_slot finds in any world holding them */
  int32_t top;              /* particle id of the top wall (made at creation: not saved) */
  double face_off[4];       /* inner face x minus particle x of each side wall (m) */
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
  /* hydrostatic compaction (per preparation) */
  int at_stop[2];           /* left, right side wall at its stop */
  int creep;                /* the hydrostatic target was held: the sides now close at SIDE_CREEP */
  int64_t hhold;            /* steps with all three boundary stresses within STRESS_TOL */
  double sigma_h[2];        /* last horizontal stresses, left and right (Pa, compression +) */
  double hyd_len;           /* box length when the hydrostatic target was held (NaN: stops first) */
  double hyd_sum[3];        /* sums of sigma_h left, right, sigma_v over the hold window */
  int64_t hyd_n;
  double hyd_mean[3];       /* their means (Pa) */
  double creep_max;         /* largest sigma_h while creeping to the stops (Pa) */
  double end_stress[3];     /* sigma_h left, right and sigma_v at the end of compaction (Pa) */
  int64_t last_row;         /* index of the last series row during shearing */
  int rld4_done;
  /* re-confining a sample loaded at the start of shearing to a new sigma_v
   * (dx_protocol_reconfine): the confinement then ends in shearing without
   * the void-ratio search (saved: bit 0 of the state's pad word) */
  int reconfine;
  int64_t nbuilds;          /* w->broad_builds after the last mu_c application */
  int64_t pending;          /* action for the start of the next step (PENDING_*): a
                               contact rebuild zeroes the overlap areas, which the
                               output of this step must still see */
  /* the generated state (poses of every particle, walls included), for the
   * restart of a preparation */
  size_t ngen;
  double *gx, *gy, *gth;
  double gdisp[NGROUPS][2];
  char label[32];
  /* the distributed world this protocol's world is a rank's share of
   * (dx_protocol_set_dist), or NULL: the sums and rebuilds below then give
   * the whole world's answer on every rank (engine/par/dist.h) */
  dx_dist *dist;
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

/* The slots of the walls in w (every rank's share holds every wall:
 * engine/par/dist.c). */
static int32_t side_slot(const dx_protocol *p, const dx_world *w, int s) {
  return dx_world_slot_of_id(w, p->side[s]);
}
static int32_t top_slot(const dx_protocol *p, const dx_world *w) {
  return dx_world_slot_of_id(w, p->top);
}

/* Inner face x of a side wall (m), from the wall particle's position. */
static double face_x(const dx_protocol *p, const dx_world *w, int s) {
  return w->p.x[side_slot(p, w, s)] + p->face_off[s];
}

/* Current inside length (m): L once the sides are at their stops. */
static double box_length(const dx_protocol *p, const dx_world *w) {
  return face_x(p, w, W_LR) - face_x(p, w, W_LL);
}

static void group_indices(const dx_protocol *p, int gi[NGROUPS]) {
  gi[0] = p->gl, gi[1] = p->gu, gi[2] = p->gt, gi[3] = p->gleft, gi[4] = p->gright;
}

/* Side walls in the compaction groups (left, right) or the shearing groups
 * (lower, upper halves). */
static void group_sides(const dx_protocol *p, dx_world *w, bool compaction) {
  w->p.group[side_slot(p, w, W_LL)] = compaction ? G_LEFT : G_LOWER;
  w->p.group[side_slot(p, w, W_UL)] = compaction ? G_LEFT : G_UPPER;
  w->p.group[side_slot(p, w, W_LR)] = compaction ? G_RIGHT : G_LOWER;
  w->p.group[side_slot(p, w, W_UR)] = compaction ? G_RIGHT : G_UPPER;
}

/* A group no particle belongs to yet (the upper half during compaction). */
static dx_status ensure_group(dx_world *w, uint32_t id, dx_error *err) {
  for (int g = 0; g < w->ngroups; g++)
    if (w->groups[g].id == id) return DX_OK;
  if (w->ngroups == (int)(sizeof w->groups / sizeof w->groups[0]))
    return dx_error_set(err, DX_ERR_SCENE, "shear_box: too many wall groups (at most %d)",
                        (int)(sizeof w->groups / sizeof w->groups[0]));
  memset(&w->groups[w->ngroups], 0, sizeof w->groups[0]);
  w->groups[w->ngroups++].id = id;
  return DX_OK;
}

/* Void ratio from the pore area: box area L h minus the area the particles
 * really cover inside it, i.e. their areas less every overlap (between
 * particles, counted twice in the sum of areas, and with the walls, which
 * lies outside the box).  With Table 3's soft contacts the overlaps hold
 * over 10 % of the solid area at 2 MPa, so the nominal (L h - sum A) / sum A
 * would understate the pores (docs/direct-shear.md). */
/* The distributed world whose share w is (NULL for a whole world, the
 * gathered one on rank 0 included): the sums below go over the ranks. */
static dx_dist *par_of(const dx_protocol *p, const dx_world *w) {
  return p->dist && dx_dist_local(p->dist) == w ? p->dist : NULL;
}

/* The terms of the whole-world sums below (engine/par/dist.h). */
static bool touching_area(const dx_world *w, size_t k, double *v) {
  *v = w->c.area[k];
  return w->c.area[k] > 0;
}
static bool touching_force(const dx_world *w, size_t k, double *v) {
  *v = hypot(dx_contact_fx(&w->c, k), dx_contact_fy(&w->c, k));
  return w->c.area[k] > 0;
}
static bool free_resultant(const dx_world *w, size_t k, double *v) {
  *v = hypot(w->p.fx[k], w->p.fy[k]);
  return !(w->p.flags[k] & DX_PF_KINEMATIC);
}

static dx_status void_ratio_of(const dx_protocol *p, const dx_world *w, dx_dist *par, double *e,
                               dx_error *err) {
  /* the overlaps of the touching contacts, in key order over the ranks */
  double ov = 0;
  dx_status st = dx_dist_sum_contacts(par, w, touching_area, &ov, NULL, err);
  double solid = p->solid_area - ov;
  *e = (box_length(p, w) * top_y(p, w) - solid) / solid;
  return st;
}

static dx_status void_ratio(const dx_protocol *p, const dx_world *w, double *e, dx_error *err) {
  return void_ratio_of(p, w, par_of(p, w), e, err);
}

static double nominal_void_ratio(const dx_protocol *p, const dx_world *w) {
  return (box_length(p, w) * top_y(p, w) - p->solid_area) / p->solid_area;
}

/* mean |resultant| on free particles / mean |contact force| over touching
 * contacts: 0 in static equilibrium.  Both sums in id order (the contact
 * list is in it), over the ranks. */
static dx_status out_of_balance(const dx_protocol *p, const dx_world *w, double *out, dx_error *err) {
  dx_dist *par = par_of(p, w);
  double fr = 0, fc = 0;
  int64_t nr = 0, nc = 0;
  DX_CHECK(dx_dist_sum_particles(par, w, free_resultant, &fr, &nr, err));
  DX_CHECK(dx_dist_sum_contacts(par, w, touching_force, &fc, &nc, err));
  *out = nr == 0 || nc == 0 ? INFINITY : (fr / (double)nr) / (fc / (double)nc);
  return DX_OK;
}

/* Touching contacts between a free particle and a wall of group gid, over
 * the ranks. */
static dx_status wall_contacts(const dx_protocol *p, const dx_world *w, uint32_t gid, int *out,
                               dx_error *err) {
  dx_dist *par = par_of(p, w);
  int64_t n = 0;
  const size_t nc = dx_dist_own_contacts(par, w);
  const dx_particles *pp = &w->p;
#define IN_GROUP(q) ((pp->flags[q] & DX_PF_KINEMATIC) && (uint32_t)pp->group[q] == gid)
  /* through the walls (w->kin, listed with the id order at every contact
   * rebuild) and their own contacts (the incidence, which every contact
   * list comes with: the force reduction walks it; no incidence, no list
   * yet): a few dozen instead of every candidate pair's two particles,
   * each step.  A contact of two walls of the group counts once, from its
   * lower index. */
  for (size_t r = 0; w->inc_off && r < w->nkin; r++) {
    const size_t k = (size_t)w->kin[r];
    if (!IN_GROUP(k)) continue;
    for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
      const int32_t m = w->inc_idx[q];
      if ((size_t)m >= nc || !(w->c.area[m] > 0)) continue;
      const int32_t o = w->c.i[m] == (int32_t)k ? w->c.j[m] : w->c.i[m];
      n += !(IN_GROUP(o) && (size_t)o < k);
    }
  }
#undef IN_GROUP
  DX_CHECK(dx_dist_sum_i64(par, &n, 1, err));
  *out = (int)n;
  return DX_OK;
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
  DX_CHECK(dx_dist_rebuild_now(par_of(p, w), w, err));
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

static void reset_hydro(dx_protocol *p) {
  p->at_stop[0] = p->at_stop[1] = 0;
  p->creep = 0;
  p->hhold = 0;
  p->hyd_len = NAN;
  p->hyd_sum[0] = p->hyd_sum[1] = p->hyd_sum[2] = 0;
  p->hyd_n = 0;
  p->hyd_mean[0] = p->hyd_mean[1] = p->hyd_mean[2] = NAN;
  p->creep_max = 0;
}

/* Restores the generated state for a new preparation with friction mu_c. */
static dx_status restart_preparation(dx_protocol *p, dx_world *w, dx_error *err) {
  dx_particles *q = &w->p;
  /* a rank's share holds some of the generated particles (each once over
   * the ranks); a whole world, all of them */
  if (!par_of(p, w) && q->count != p->ngen)
    return dx_error_set(err, DX_ERR_INTERNAL, "shear protocol: %zu particles, generated %zu",
                        q->count, p->ngen);
  for (size_t k = 0; k < q->count; k++) {
    const int32_t id = q->id[k];
    if (id < 0 || (size_t)id >= p->ngen)
      return dx_error_set(err, DX_ERR_INTERNAL, "shear protocol: particle %d was not generated", id);
    q->x[k] = p->gx[id], q->y[k] = p->gy[id], q->theta[k] = p->gth[id];
    q->vx[k] = q->vy[k] = q->omega[k] = 0;
  }
  int gi[NGROUPS];
  group_indices(p, gi);
  for (int g = 0; g < NGROUPS; g++) {
    w->groups[gi[g]].disp[0] = p->gdisp[g][0];
    w->groups[gi[g]].disp[1] = p->gdisp[g][1];
    w->groups[gi[g]].vel[0] = w->groups[gi[g]].vel[1] = 0;
  }
  group_sides(p, w, true);
  reset_hydro(p);
  /* the servos read the last measured stresses: as at the first preparation
   * (none measured yet), or the restart's first step would move the walls
   * differently and the sample would depend on the preparations before it */
  p->sigma_v = p->tau = p->balance = 0;
  p->sigma_h[0] = p->sigma_h[1] = 0;
  w->c.count = 0; /* no contact history survives a restart */
  DX_CHECK(refresh_contacts(p, w, true, err));
  set_phase(p, w, DX_PHASE_COMPACTION);
  return DX_OK;
}

/* Next compaction friction after a preparation reached e with mu_c: e grows
 * with friction.  The bracket [lo, hi] starts as [0, mu_max]; the first
 * preparation uses mu_start (mu, the cheapest outcome when it already fits,
 * or the scene's compaction_friction_start, a known answer), the next
 * the bracket end on the side of the target, then linear interpolation kept
 * inside the middle 80 % of the bracket. */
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
  const int mat = scene->gen.material;
  p->mu = scene->materials[mat].mu;
  p->mu_max = sh->compaction_friction_max;
  if (p->mu_max < p->mu) {
    double mu = p->mu, mx = p->mu_max;
    free(p);
    return dx_error_set(err, DX_ERR_SCENE,
                        "shear_box.compaction_friction_max: %g is below the particle friction mu = "
                        "%g of material %d (the search bracket is [0, max] and starts at mu)",
                        mx, mu, mat);
  }
  p->mu_start = sh->compaction_friction_start < 0 ? p->mu : sh->compaction_friction_start;
  if (p->mu_start > p->mu_max) {
    double s0 = p->mu_start, mx = p->mu_max;
    free(p);
    return dx_error_set(err, DX_ERR_SCENE,
                        "shear_box.compaction_friction_start: %g is above compaction_friction_max = %g "
                        "(the search bracket is [0, max])",
                        s0, mx);
  }
  /* The sample is generated in a box widened by W = compaction_widening and
   * with the generation area of a [0, L] x [0, 2H] region (a loose random
   * packing needs about twice the final area): the side walls then close by
   * (W - 1) L / 2 each while the top comes down, and W ~ sqrt(2 H / h_final)
   * makes the two strains alike (docs/direct-shear.md). */
  const double W = sh->compaction_widening;
  p->dL = 0.5 * (W - 1) * p->L;
  p->gen_h = 2.0 * sh->height / W;
  /* a hair above the generation region: no particle touches it at first */
  p->top0 = p->gen_h + 1e-3 * p->H;
  const double L = p->L, H = p->H, t = p->t, half = 0.5 * H, g2 = 0.5 * sh->gap, dL = p->dL;
  /* the end walls over which the other half slides are thick enough to
   * cover the whole lateral travel: the box never opens.  Their width is
   * block_travel L + t whatever rld_end is (up to block_travel): every wall
   * vertex, and so every bit of the walls' contacts, then does not depend
   * on how far the run will shear.  Before, it was rld_end L + t, and a
   * preparation to rld_end 0.001 (the breakage study's) prepared another
   * sample than the same scene to 0.18. */
  const double ext = fmax(sh->block_travel, sh->rld_end) * L + t;
  const double ytop = p->top0 + t;
  dx_status st;
  int wi = 0;
  size_t w0 = w->p.count;
  /* bottom, lower left, lower right, upper left, upper right, top; the
   * bottom and the top span the widened box and the side walls' travel */
  DX_GOTO(add_wall(w, -dL - ext, -t, L + dL + ext, 0, G_LOWER, DX_MOTION_FIXED, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, -dL - t, 0, -dL, half - g2, G_LEFT, DX_MOTION_SERVO, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, L + dL, 0, L + dL + ext, half - g2, G_RIGHT, DX_MOTION_SERVO, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, -dL - ext, half + g2, -dL, ytop, G_LEFT, DX_MOTION_SERVO, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, L + dL, half + g2, L + dL + t, ytop, G_RIGHT, DX_MOTION_SERVO, mat, wi++, err), fail);
  DX_GOTO(add_wall(w, -dL - t, p->top0, L + dL + t, p->top0 + t, G_TOP, DX_MOTION_SERVO, mat, wi++, err), fail);
  if (w->p.count != w0 + 6) {
    st = dx_error_set(err, DX_ERR_INTERNAL, "shear protocol: %zu wall particles, expected 6",
                      w->p.count - w0);
    goto fail;
  }
  /* ids: a particle's id is its slot at creation */
  p->side[W_LL] = w->p.id[w0 + 1], p->side[W_LR] = w->p.id[w0 + 2];
  p->side[W_UL] = w->p.id[w0 + 3], p->side[W_UR] = w->p.id[w0 + 4];
  p->face_off[W_LL] = -dL - w->p.x[w0 + 1];
  p->face_off[W_UL] = -dL - w->p.x[w0 + 3];
  p->face_off[W_LR] = L + dL - w->p.x[w0 + 2];
  p->face_off[W_UR] = L + dL - w->p.x[w0 + 4];
  w->p.flags[w0 + 3] |= DX_PF_UPPER;
  w->p.flags[w0 + 4] |= DX_PF_UPPER;
  w->p.flags[w0 + 5] |= DX_PF_UPPER;
  p->top = w->p.id[w0 + 5];
  DX_GOTO(ensure_group(w, G_UPPER, err), fail);
  dx_generator g = scene->gen;
  g.region[0] = -dL;
  g.region[1] = 0;
  g.region[2] = L + dL;
  g.region[3] = p->gen_h;
  size_t first = w->p.count;
  DX_GOTO(dx_world_add_generated(w, &g, err), fail);
  double area = 0, dsum = 0;
  size_t n = 0;
  /* in slot order, which is id order for particles just generated */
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
  p->gl = group_index(w, G_LOWER);
  p->gu = group_index(w, G_UPPER);
  p->gt = group_index(w, G_TOP);
  p->gleft = group_index(w, G_LEFT);
  p->gright = group_index(w, G_RIGHT);
  reset_hydro(p);
  if (p->gl < 0 || p->gu < 0 || p->gt < 0 || p->gleft < 0 || p->gright < 0) {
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

void dx_protocol_set_dist(dx_protocol *p, dx_dist *d) { p->dist = d; }

void dx_protocol_contacts_rebuilt(dx_protocol *p, dx_world *w) {
  if (p->inited && (p->phase == DX_PHASE_COMPACTION || p->phase == DX_PHASE_RELAXATION)) apply_mu(p, w);
}

dx_status dx_protocol_init(dx_protocol *p, dx_world *w, dx_error *err);

/* First step after dx_world_finish: remember the generated state. */
static dx_status lazy_init(dx_protocol *p, dx_world *w, dx_error *err) {
  size_t n = w->p.count;
  p->ngen = n;
  /* a checkpoint of the state before the first step may have brought poses
   * (a saved phase -1 with ngen > 0, a fuzzer's find): they are replaced */
  free(p->gx), free(p->gy), free(p->gth);
  p->gx = malloc((n + 1) * sizeof(double));
  p->gy = malloc((n + 1) * sizeof(double));
  p->gth = malloc((n + 1) * sizeof(double));
  if (!p->gx || !p->gy || !p->gth)
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (shear protocol, %zu particles)", n);
  /* by id, which a permutation or a rank's share of the world keeps */
  for (size_t k = 0; k < n; k++) {
    const int32_t id = w->p.id[k];
    if (id < 0 || (size_t)id >= n)
      return dx_error_set(err, DX_ERR_INTERNAL, "shear protocol: particle id %d of %zu", id, n);
    p->gx[id] = w->p.x[k], p->gy[id] = w->p.y[k], p->gth[id] = w->p.theta[k];
  }
  int gi[NGROUPS];
  group_indices(p, gi);
  for (int g = 0; g < NGROUPS; g++) {
    p->gdisp[g][0] = w->groups[gi[g]].disp[0];
    p->gdisp[g][1] = w->groups[gi[g]].disp[1];
  }
  p->lo = 0;
  p->hi = p->mu_max;
  p->e_lo = p->e_hi = NAN;
  p->mu_c = p->mu_start;
  p->attempt = 0;
  p->e_reached = NAN;
  p->inited = 1;
  set_phase(p, w, DX_PHASE_COMPACTION);
  return refresh_contacts(p, w, true, err);
}

dx_status dx_protocol_init(dx_protocol *p, dx_world *w, dx_error *err) {
  return p->inited ? DX_OK : lazy_init(p, w, err);
}

/* ---- stepping ------------------------------------------------------------- */

/* Velocity of the servo-controlled top wall (m/s, + up) for a target stress:
 * v = gain (sigma - target), gain = ALPHA L / (kn N dt): a wall moving by
 * v dt changes the force on its N contacts by about kn N v dt (per unit
 * thickness) and the stress by kn N v dt / L, so one step corrects at most
 * ALPHA of the error even for the stiffest response. */
static double servo_velocity(const dx_protocol *p, const dx_world *w, int nc, double target,
                             double vmax) {
  const dx_material *m = &w->scene->materials[w->scene->gen.material];
  double gain = SERVO_ALPHA * box_length(p, w) / (m->kn * (nc > 1 ? nc : 1) * w->dt);
  double v = gain * (p->sigma_v - target);
  return fmax(-vmax, fmin(vmax, v));
}

/* Inward velocity of a side wall in compaction (m/s, + towards the sample):
 * the same servo as the top wall's, over the sample height it loads
 * (sigma_h = |F_x| / h, h = the top wall's lower face), capped at vmax;
 * once the hydrostatic target was held, at least SIDE_CREEP H/s inwards;
 * never past the stop at x = 0 (left) or x = L (right), which it reaches
 * exactly in the last step; never back out of the widened start. */
static double side_velocity(const dx_protocol *p, const dx_world *w, int s, int nc, double target,
                            double vmax) {
  if (p->at_stop[s]) return 0;
  const dx_material *m = &w->scene->materials[w->scene->gen.material];
  double h = top_y(p, w);
  double gain = SERVO_ALPHA * h / (m->kn * (nc > 1 ? nc : 1) * w->dt);
  double v = fmax(-vmax, fmin(vmax, gain * (target - p->sigma_h[s])));
  if (p->creep) v = fmax(v, SIDE_CREEP * p->H);
  /* travelled so far, inwards (m) */
  double moved = s ? -w->groups[p->gright].disp[0] : w->groups[p->gleft].disp[0];
  if (moved + v * w->dt >= p->dL) v = (p->dL - moved) / w->dt;
  if (moved + v * w->dt < 0) v = -moved / w->dt;
  return v;
}

/* After a step that brought a side to its stop: the wall particles and the
 * group displacement are set exactly to the stop, so the box is L long to
 * the last bit (the step moved them by v dt with v chosen for that, up to
 * rounding). */
static void snap_side(dx_protocol *p, dx_world *w, int s) {
  int g = s ? p->gright : p->gleft;
  double moved = s ? -w->groups[g].disp[0] : w->groups[g].disp[0];
  if (moved < p->dL * (1 - 1e-12) && p->dL > 0) return;
  int a = s ? W_LR : W_LL, b = s ? W_UR : W_UL;
  double face = s ? p->L : 0;
  const int32_t ka = side_slot(p, w, a), kb = side_slot(p, w, b);
  w->p.x[ka] = face - p->face_off[a];
  w->p.x[kb] = face - p->face_off[b];
  w->p.vx[ka] = w->p.vx[kb] = 0;
  w->groups[g].disp[0] = s ? -p->dL : p->dL;
  w->groups[g].vel[0] = 0;
  p->at_stop[s] = 1;
}

static double shear_velocity(const dx_protocol *p, const dx_world *w) {
  return w->scene->shear.rld_rate * p->L;
}

dx_phase dx_protocol_phase(const dx_protocol *p) { return p->phase; }

bool dx_protocol_at_shear_start(const dx_protocol *p, const dx_world *w) {
  return p->inited && p->phase == DX_PHASE_SHEARING && w->groups[p->gu].disp[0] == p->shear_x0;
}

void dx_protocol_reconfine(dx_protocol *p, dx_world *w) {
  if (!dx_protocol_at_shear_start(p, w)) return;
  /* back to the confinement: the servo on the new sigma_v and the same
   * hold and balance test as the first one; the shear walls stand still */
  w->groups[p->gt].vel[0] = w->groups[p->gu].vel[0] = 0;
  set_phase(p, w, DX_PHASE_CONFINEMENT);
  p->reconfine = 1;
}

dx_status dx_protocol_begin_step(dx_protocol *p, dx_world *w, dx_error *err) {
  const dx_shear *sh = &w->scene->shear;
  if (!p->inited) DX_CHECK(dx_protocol_init(p, w, err));
  if (p->pending == PENDING_FULL_FRICTION) DX_CHECK(refresh_contacts(p, w, false, err));
  if (p->pending == PENDING_RESTART) DX_CHECK(restart_preparation(p, w, err));
  p->pending = PENDING_NONE;
  dx_wall_group *gu = &w->groups[p->gu], *gt = &w->groups[p->gt];
  const double vsh = shear_velocity(p, w);
  const bool reduced = p->phase == DX_PHASE_COMPACTION || p->phase == DX_PHASE_RELAXATION;
  /* compaction moves the top wall by about H: at most COMPACT_SPEED H per second;
   * the confinement and shearing servo follows dilation at a few times the
   * shear rate */
  const double vmax_c = COMPACT_SPEED * p->H, vmax_s = fmax(2.0 * vsh, 0.01 * p->H);
  dx_wall_group *gleft = &w->groups[p->gleft], *gright = &w->groups[p->gright];
  /* the servos' wall contact counts, over the ranks */
  int nt = 0, nl = 0, nr = 0;
  if (p->phase == DX_PHASE_COMPACTION || p->phase == DX_PHASE_CONFINEMENT || p->phase == DX_PHASE_SHEARING)
    DX_CHECK(wall_contacts(p, w, G_TOP, &nt, err));
  if (p->phase == DX_PHASE_COMPACTION) {
    if (!p->at_stop[0]) DX_CHECK(wall_contacts(p, w, G_LEFT, &nl, err));
    if (!p->at_stop[1]) DX_CHECK(wall_contacts(p, w, G_RIGHT, &nr, err));
  }
  switch (p->phase) {
  case DX_PHASE_COMPACTION:
    gt->vel[1] = servo_velocity(p, w, nt, sh->compaction_stress, vmax_c);
    gleft->vel[0] = side_velocity(p, w, 0, nl, sh->compaction_stress, vmax_c);
    gright->vel[0] = -side_velocity(p, w, 1, nr, sh->compaction_stress, vmax_c);
    break;
  case DX_PHASE_CONFINEMENT:
    gt->vel[1] = servo_velocity(p, w, nt, sh->sigma_v, vmax_s);
    break;
  case DX_PHASE_SHEARING:
    gt->vel[1] = servo_velocity(p, w, nt, sh->sigma_v, vmax_s);
    gt->vel[0] = gu->vel[0] = vsh;
    break;
  default:
    gt->vel[0] = gt->vel[1] = gu->vel[0] = 0;
    gleft->vel[0] = gright->vel[0] = 0;
    break;
  }
  if (reduced) {
    int stale = dx_contacts_stale(w);
    DX_CHECK(dx_dist_any(par_of(p, w), &stale, err));
    if (stale) DX_CHECK(refresh_contacts(p, w, true, err));
  }
  return DX_OK;
}

dx_status dx_protocol_end_step(dx_protocol *p, dx_world *w, dx_proto_info *info, dx_error *err) {
  const dx_shear *sh = &w->scene->shear;
  memset(info, 0, sizeof *info);
  dx_wall_group *gu = &w->groups[p->gu], *gt = &w->groups[p->gt];
  dx_wall_group *gleft = &w->groups[p->gleft], *gright = &w->groups[p->gright];
  const double vsh = shear_velocity(p, w);
  const bool reduced = p->phase == DX_PHASE_COMPACTION || p->phase == DX_PHASE_RELAXATION;
  if (reduced && w->broad_builds != p->nbuilds) apply_mu(p, w);
  p->phase_steps++;

  if (p->phase == DX_PHASE_COMPACTION)
    for (int s = 0; s < 2; s++) snap_side(p, w, s);

  /* measure: stresses over the current inside length and height (the wall
   * forces are per unit thickness, N/m, so F / L is in Pa) */
  const double h = top_y(p, w), len = box_length(p, w);
  p->sigma_v = gt->force[1] / len;
  p->tau = -(gu->force[0] + gt->force[0]) / p->L;
  /* the particles push the left wall in -x, the right one in +x */
  p->sigma_h[0] = -gleft->force[0] / h;
  p->sigma_h[1] = gright->force[0] / h;
  if (p->phase != DX_PHASE_COMPACTION) p->sigma_h[0] = p->sigma_h[1] = NAN;
  double target = p->phase == DX_PHASE_COMPACTION ? sh->compaction_stress : sh->sigma_v;
  double serr = (p->sigma_v - target) / target;
  info->phase = p->phase;
  info->box_length = len;
  info->box_height = h;
  info->sigma_h[0] = p->sigma_h[0];
  info->sigma_h[1] = p->sigma_h[1];
  info->sigma_v = p->sigma_v;
  info->tau = p->tau;
  info->servo_error = serr;
  double rld = p->phase >= DX_PHASE_SHEARING ? (gu->disp[0] - p->shear_x0) / p->L : 0;
  info->rld = rld;
  const int32_t kt = top_slot(p, w);
  info->top_dy = w->p.y[kt] - w->y_ref[kt];

  switch (p->phase) {
  case DX_PHASE_COMPACTION: {
    const double tc = sh->compaction_stress;
    const bool sides_done = p->at_stop[0] && p->at_stop[1];
    /* the hydrostatic target: the servoed walls within STRESS_TOL for
     * HOLD_STEPS while a side is still off its stop (a side at its stop is
     * fixed: its stress is whatever the sample gives, so it does not count,
     * else a side holding the target short of its stop would wait forever) */
    bool hyd = !sides_done && !p->creep && fabs(serr) < STRESS_TOL &&
               (p->at_stop[0] || fabs(p->sigma_h[0] / tc - 1) < STRESS_TOL) &&
               (p->at_stop[1] || fabs(p->sigma_h[1] / tc - 1) < STRESS_TOL);
    if (hyd) {
      p->hhold++;
      p->hyd_sum[0] += p->sigma_h[0], p->hyd_sum[1] += p->sigma_h[1], p->hyd_sum[2] += p->sigma_v;
      p->hyd_n++;
    } else if (!p->creep) {
      p->hhold = 0;
      p->hyd_sum[0] = p->hyd_sum[1] = p->hyd_sum[2] = 0;
      p->hyd_n = 0;
    }
    if (!p->creep && p->hhold >= HOLD_STEPS) {
      p->creep = 1;
      p->hyd_len = len;
      for (int q = 0; q < 3; q++) p->hyd_mean[q] = p->hyd_sum[q] / (double)p->hyd_n;
    }
    if (p->creep && !sides_done)
      p->creep_max = fmax(p->creep_max, fmax(p->sigma_h[0], p->sigma_h[1]));
    p->hold = sides_done && fabs(serr) < STRESS_TOL ? p->hold + 1 : 0;
    info->progress = fmin(1.0, fmax(0.0, p->sigma_v / tc));
    if (p->hold >= HOLD_STEPS || p->phase_steps >= PHASE_MAX_STEPS) {
      gt->vel[1] = 0;
      gleft->vel[0] = gright->vel[0] = 0;
      p->end_stress[0] = p->sigma_h[0], p->end_stress[1] = p->sigma_h[1];
      p->end_stress[2] = p->sigma_v;
      /* the box is L long now (or the safety cap ended it: reported by
       * box_length); the side walls join the lower and upper halves */
      group_sides(p, w, false);
      info->row_due = true;
      set_phase(p, w, DX_PHASE_RELAXATION);
    }
    break;
  }
  case DX_PHASE_RELAXATION:
    if (p->phase_steps % BALANCE_EVERY == 0) DX_CHECK(out_of_balance(p, w, &p->balance, err));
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
    if (p->phase_steps % BALANCE_EVERY == 0) DX_CHECK(out_of_balance(p, w, &p->balance, err));
    info->progress = fmin(1.0, (double)p->hold / HOLD_STEPS);
    bool done = p->hold >= HOLD_STEPS && p->balance < 10 * sh->balance_tol;
    if (!done && p->phase_steps < PHASE_MAX_STEPS) break;
    double e;
    DX_CHECK(void_ratio(p, w, &e, err));
    info->row_due = true;
    double tgt = sh->target_void_ratio;
    /* a re-confinement keeps the sample it was given */
    bool accept = p->reconfine || tgt <= 0 || fabs(e - tgt) <= sh->void_ratio_tol || p->attempt + 1 >= MAX_ATTEMPTS ||
                  (e < tgt && p->mu_c >= p->mu_max) || (e > tgt && p->mu_c <= 0);
    if (!accept) {
      p->mu_c = next_mu(p, e, tgt);
      p->attempt++;
      p->pending = PENDING_RESTART;
      break;
    }
    p->e_reached = e;
    p->reconfine = 0;
    info->snapshot_due = true;
    info->snapshot_label = "rld-0";
    info->checkpoint_due = true;
    p->shear_x0 = gu->disp[0];
    p->last_row = 0;
    p->rld4_done = 0;
    dx_world_mark_reference(w);
    info->top_dy = 0; /* the rld-0 row is the new reference's */
    /* breakage (when on) acts from the start of shearing: the simulation
     * arms it from dx_protocol_phase */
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
  /* on one world (a rank's share gives that share's: the run driver asks
   * the gathered world) */
  double e = NAN;
  if ((p->inited || p->phase == DX_PHASE_GENERATION) && void_ratio_of(p, w, NULL, &e, NULL) != DX_OK)
    e = NAN;
  out->void_ratio = e;
  out->void_ratio_nominal = nominal_void_ratio(p, w);
  out->void_ratio_start = p->e_reached;
  out->compaction_friction = p->mu_c;
  out->attempts = p->attempt + 1;
  out->solid_area = p->solid_area;
  out->mean_size = p->mean_d;
  out->balance = p->balance;
  out->phase_steps = p->phase_steps;
  out->box_length = box_length(p, w);
  out->hydro_length = p->hyd_len;
  for (int q = 0; q < 3; q++) {
    out->hydro_mean[q] = p->hyd_mean[q];
    out->compaction_end[q] = p->end_stress[q];
  }
  out->creep_sigma_h_max = p->creep_max;
}

/* ---- walls of a loaded checkpoint ----------------------------------------------- */

/* Local x extent (m) of side wall k as loaded: false unless it is the
 * unrotated 4-vertex block the protocol builds (a damaged or foreign file:
 * the walls are then left as built). */
static bool wall_extent(const dx_world *w, int32_t k, double *lo, double *hi) {
  if (k < 0 || (size_t)k >= w->p.count || w->p.vert_count[k] != 4 || w->p.theta[k] != 0) return false;
  int32_t b = w->p.vert_begin[k];
  if (b < 0 || (size_t)b + 4 > w->v.count) return false;
  double a = INFINITY, z = -INFINITY;
  for (int q = 0; q < 4; q++) a = fmin(a, w->v.lx[b + q]), z = fmax(z, w->v.lx[b + q]);
  if (!(z > a) || !isfinite(a) || !isfinite(z)) return false;
  *lo = a, *hi = z;
  return true;
}

/* Moves the outer side of end block k (its vertices at local x `outer`) to
 * local x `to` (m), keeping the inner face to the bit: its pose stays a
 * reference point, no longer the centroid, which a kinematic wall never
 * needs (its mass and inertia are not used; its area and bounding radius
 * are updated for the output and the broad phase). */
static void widen_block(dx_world *w, int32_t k, double outer, double to) {
  int32_t b = w->p.vert_begin[k];
  for (int q = 0; q < 4; q++)
    if (w->v.lx[b + q] == outer) {
      w->v.lx[b + q] = to;
      w->v.wx[b + q] = w->p.x[k] + to;
    }
  double area, cx, cy, polar;
  dx_polygon_props(w->v.lx + b, w->v.ly + b, 4, &area, &cx, &cy, &polar);
  const dx_material *m = &w->scene->materials[w->p.material[k]];
  w->p.area[k] = area;
  w->p.mass[k] = m->density * area;
  w->p.inertia[k] = m->density * polar;
  w->p.radius[k] = dx_polygon_radius(w->v.lx + b, w->v.ly + b, 4, 0, 0);
}

void dx_protocol_adopt_walls(dx_protocol *p, dx_world *w) {
  double lo[4], hi[4];
  for (int s = 0; s < 4; s++)
    if (!wall_extent(w, side_slot(p, w, s), &lo[s], &hi[s])) return;
  /* inner faces: the right side of the left walls, the left side of the
   * right ones.  For walls built by this scene these are the offsets
   * dx_protocol_create computed, to the bit (the same subtraction); for
   * end blocks built for another rld_end they differ by half the change in
   * width (a confined checkpoint of rld_end 0.002 sheared to 0.18 on an 18 m
   * box: 1.6 m, and the box measured 16.4 m long) */
  p->face_off[W_LL] = hi[W_LL], p->face_off[W_UL] = hi[W_UL];
  p->face_off[W_LR] = lo[W_LR], p->face_off[W_UR] = lo[W_UR];
  /* the end blocks cover the travel of this scene: rld_end L of lateral
   * displacement plus the wall thickness (dx_protocol_create); a narrower
   * block would open the box at the corners once the upper half has moved
   * by its width.  Wider ones (a smaller rld_end) stay as they are */
  const double need = w->scene->shear.rld_end * p->L + p->t, tol = 1e-9 * p->L;
  if (hi[W_UL] - lo[W_UL] < need - tol) widen_block(w, side_slot(p, w, W_UL), lo[W_UL], hi[W_UL] - need);
  if (hi[W_LR] - lo[W_LR] < need - tol) widen_block(w, side_slot(p, w, W_LR), hi[W_LR], lo[W_LR] + need);
}

/* ---- save / load ---------------------------------------------------------------- */

/* Fixed part of the saved state (host byte order, like the rest of the
 * checkpoint, which records the byte order it was written with). */
typedef struct saved_state {
  uint32_t magic, pad;
  int64_t phase, attempt, hold, phase_steps, phase_step0, last_row, rld4_done, ngen, nbuilds, pending;
  double mu_c, lo, hi, e_lo, e_hi, e_reached, balance, sigma_v, tau, shear_x0;
  double top0, solid_area, mean_d;
  double gdisp[NGROUPS][2];
  /* version 2: hydrostatic compaction */
  int64_t at_stop[2], creep, hhold, hyd_n;
  double dL, mu_max, sigma_h[2], hyd_len, hyd_sum[3], hyd_mean[3], creep_max, end_stress[3];
} saved_state;
/* the layout on disk is the struct's bytes: no padding may creep in */
_Static_assert(sizeof(saved_state) == 432, "saved protocol state is 432 bytes");

void dx_protocol_save(const dx_protocol *p, dx_bytes_writer *out) {
  saved_state s;
  memset(&s, 0, sizeof s);
  s.magic = SAVE_MAGIC;
  s.pad = p->reconfine ? 1u : 0u;
  s.phase = p->inited ? (int64_t)p->phase : -1;
  s.attempt = p->attempt, s.hold = p->hold, s.phase_steps = p->phase_steps;
  s.phase_step0 = p->phase_step0, s.last_row = p->last_row, s.rld4_done = p->rld4_done;
  s.ngen = (int64_t)p->ngen, s.nbuilds = p->nbuilds, s.pending = p->pending;
  s.mu_c = p->mu_c, s.lo = p->lo, s.hi = p->hi, s.e_lo = p->e_lo, s.e_hi = p->e_hi;
  s.e_reached = p->e_reached, s.balance = p->balance, s.sigma_v = p->sigma_v, s.tau = p->tau;
  s.shear_x0 = p->shear_x0, s.top0 = p->top0, s.solid_area = p->solid_area, s.mean_d = p->mean_d;
  memcpy(s.gdisp, p->gdisp, sizeof s.gdisp);
  s.at_stop[0] = p->at_stop[0], s.at_stop[1] = p->at_stop[1];
  s.creep = p->creep, s.hhold = p->hhold, s.hyd_n = p->hyd_n;
  s.dL = p->dL, s.mu_max = p->mu_max, s.hyd_len = p->hyd_len, s.creep_max = p->creep_max;
  memcpy(s.sigma_h, p->sigma_h, sizeof s.sigma_h);
  memcpy(s.hyd_sum, p->hyd_sum, sizeof s.hyd_sum);
  memcpy(s.hyd_mean, p->hyd_mean, sizeof s.hyd_mean);
  memcpy(s.end_stress, p->end_stress, sizeof s.end_stress);
  dx_bytes_put(out, &s, sizeof s);
  DX_BYTES_PUT_ARRAY(out, p->gx, p->ngen);
  DX_BYTES_PUT_ARRAY(out, p->gy, p->ngen);
  DX_BYTES_PUT_ARRAY(out, p->gth, p->ngen);
}

dx_status dx_protocol_load(dx_protocol *p, const void *buf, size_t n, dx_error *err) {
  dx_bytes_reader r = dx_bytes_reader_of(buf, n), peek = r;
  /* the tag first: a version 1 state is shorter than this version's */
  if (dx_bytes_get_u32(&peek) == SAVE_MAGIC_V1)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "protocol state: version 1 (one-sided compaction), this build reads version "
                        "2 (hydrostatic compaction): rerun the preparation");
  saved_state s;
  if (!dx_bytes_get(&r, &s, sizeof s))
    return dx_error_set(err, DX_ERR_CHECKPOINT, "protocol state: %zu bytes, need at least %zu", n,
                        sizeof s);
  if (s.magic != SAVE_MAGIC)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "protocol state: not a shear protocol state (tag 0x%08x, expected 0x%08x)",
                        s.magic, SAVE_MAGIC);
  size_t rest = dx_bytes_remaining(&r);
  if (s.ngen < 0 || (size_t)s.ngen > rest / (3 * sizeof(double)) ||
      rest != 3 * (size_t)s.ngen * sizeof(double))
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "protocol state: %zu bytes do not hold %lld generated poses", n,
                        (long long)s.ngen);
  if (s.phase < -1 || s.phase > DX_PHASE_FREE)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "protocol state: phase %lld out of range",
                        (long long)s.phase);
  if (s.dL != p->dL || s.mu_max != p->mu_max)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "protocol state: side wall travel %g m and friction bracket end %g, the "
                        "scene gives %g m and %g",
                        s.dL, s.mu_max, p->dL, p->mu_max);
  size_t ng = (size_t)s.ngen, bytes = ng * sizeof(double);
  double *gx = malloc(bytes + 8), *gy = malloc(bytes + 8), *gth = malloc(bytes + 8);
  if (!gx || !gy || !gth) {
    free(gx), free(gy), free(gth);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (protocol state)");
  }
  dx_bytes_get(&r, gx, bytes);
  dx_bytes_get(&r, gy, bytes);
  dx_bytes_get(&r, gth, bytes);
  free(p->gx), free(p->gy), free(p->gth);
  p->gx = gx, p->gy = gy, p->gth = gth;
  p->ngen = ng;
  p->inited = s.phase >= 0;
  p->phase = s.phase >= 0 ? (dx_phase)s.phase : DX_PHASE_GENERATION;
  p->attempt = (int)s.attempt, p->hold = s.hold, p->phase_steps = s.phase_steps;
  p->phase_step0 = s.phase_step0, p->last_row = s.last_row, p->rld4_done = (int)s.rld4_done;
  p->reconfine = (int)(s.pad & 1u);
  p->nbuilds = s.nbuilds;
  p->pending = s.pending;
  p->mu_c = s.mu_c, p->lo = s.lo, p->hi = s.hi, p->e_lo = s.e_lo, p->e_hi = s.e_hi;
  p->e_reached = s.e_reached, p->balance = s.balance, p->sigma_v = s.sigma_v, p->tau = s.tau;
  p->shear_x0 = s.shear_x0, p->top0 = s.top0, p->solid_area = s.solid_area, p->mean_d = s.mean_d;
  memcpy(p->gdisp, s.gdisp, sizeof s.gdisp);
  p->at_stop[0] = s.at_stop[0] != 0, p->at_stop[1] = s.at_stop[1] != 0;
  p->creep = s.creep != 0, p->hhold = s.hhold, p->hyd_n = s.hyd_n;
  p->hyd_len = s.hyd_len, p->creep_max = s.creep_max;
  memcpy(p->sigma_h, s.sigma_h, sizeof s.sigma_h);
  memcpy(p->hyd_sum, s.hyd_sum, sizeof s.hyd_sum);
  memcpy(p->hyd_mean, s.hyd_mean, sizeof s.hyd_mean);
  memcpy(p->end_stress, s.end_stress, sizeof s.end_stress);
  return DX_OK;
}

dx_status dx_protocol_permute_slots(dx_protocol *p, const int32_t *perm, const int32_t *new_of_old,
                                    size_t n, dx_error *err) {
  /* the walls are named by id and the generated poses are kept by id:
   * nothing here follows the slots */
  (void)p, (void)perm, (void)new_of_old, (void)n, (void)err;
  return DX_OK;
}
