/* Scenes built in code for the physics tests (no JSON needed): a default
 * material and helpers to add rectangles, regular polygons and walls. */
#ifndef DX_TESTS_FIXTURES_H
#define DX_TESTS_FIXTURES_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/input/scene.h"
#include "engine/dem/world.h"
#include "engine/sim/sim.h"
#include "harness.h"

static inline dx_scene *fx_scene(void) {
  dx_scene *s = calloc(1, sizeof *s);
  s->nmaterials = 1;
  dx_material *m = &s->materials[0];
  strcpy(m->name, "rock");
  m->density = 2500, m->kn = 2e7, m->ks = 2e7, m->mu = 0.6, m->mu_wall = 0.4;
  m->damping = 0.0, m->viscous = 0.0;
  m->young = 20e9, m->poisson = 0.2, m->sigma_ci = 30e6, m->m_i = 25, m->k_ic = 0.2e6;
  s->dt_safety = 0.1;
  s->thickness = 1.0;
  s->law = DX_LAW_POLY;
  s->contact_cache = true; /* contact.cache's default */
  s->ghost_margin = DX_SCENE_GHOST_MARGIN;
  s->overlap_tol = 1e-3;
  s->bodies = calloc(4096, sizeof *s->bodies);
  return s;
}

/* Tests read and poke the world's arrays, so the fixtures hand out the world
 * of a simulation (engine/sim/sim.h: the world plus the scene's protocol and
 * breakage state, as `dexfem run` steps it) and find the simulation again
 * from the world: fx_sim_of(w).  A test file keeps at most FX_MAX_SIMS alive. */
#define FX_MAX_SIMS 64
static dx_sim *fx_sims_[FX_MAX_SIMS];

static inline dx_sim *fx_sim_of(const dx_world *w) {
  for (int k = 0; k < FX_MAX_SIMS; k++)
    if (fx_sims_[k] && fx_sims_[k]->w == w) return fx_sims_[k];
  dx_test_fail(__FILE__, __LINE__, "world %p has no simulation", (const void *)w);
  return NULL;
}

/* dx_sim_create, handing out the world; the status as dx_sim_create's. */
static inline dx_status fx_sim_create(const dx_scene *s, dx_world **w, dx_error *e) {
  dx_sim *sim = NULL;
  *w = NULL;
  dx_status st = dx_sim_create(s, &sim, e);
  if (st != DX_OK) return st;
  for (int k = 0; k < FX_MAX_SIMS; k++)
    if (!fx_sims_[k]) {
      fx_sims_[k] = sim;
      *w = sim->w;
      return DX_OK;
    }
  dx_sim_destroy(sim);
  dx_test_fail(__FILE__, __LINE__, "more than %d simulations alive", FX_MAX_SIMS);
  return DX_ERR_INTERNAL;
}

/* The world of a scene's simulation, or NULL after reporting the failure. */
static inline dx_world *fx_world(dx_scene *s) {
  dx_world *w = NULL;
  dx_error e = {0};
  if (fx_sim_create(s, &w, &e) != DX_OK) dx_test_fail(__FILE__, __LINE__, "world: %s", e.message);
  return w;
}

/* Destroys w's simulation (or w alone, for a world made by dx_world_create). */
static inline void fx_destroy(dx_world *w) {
  if (!w) return;
  for (int k = 0; k < FX_MAX_SIMS; k++)
    if (fx_sims_[k] && fx_sims_[k]->w == w) {
      dx_sim_destroy(fx_sims_[k]);
      fx_sims_[k] = NULL;
      return;
    }
  dx_world_destroy(w);
}

/* n simulation steps; 0 after reporting a failed step. */
static inline int fx_step(dx_world *w, int64_t n) {
  dx_error e = {0};
  dx_sim *sim = fx_sim_of(w);
  for (int64_t k = 0; sim && k < n; k++)
    if (dx_sim_step_once(sim, NULL, &e) != DX_OK) {
      dx_test_fail(__FILE__, __LINE__, "step: %s", e.message);
      return 0;
    }
  return sim != NULL;
}

static inline void fx_scene_free(dx_scene *s) {
  if (!s) return;
  free(s->bodies);
  free(s);
}

/* Regular n-gon of circumradius r centred at (x, y), first vertex at angle a0. */
static inline dx_scene_body *fx_ngon(dx_scene *s, int n, double r, double x, double y, double a0) {
  dx_scene_body *b = &s->bodies[s->nbodies++];
  memset(b, 0, sizeof *b);
  b->nverts = n;
  for (int k = 0; k < n; k++) {
    double a = a0 + 2 * M_PI * k / n;
    b->vx[k] = x + r * cos(a);
    b->vy[k] = y + r * sin(a);
  }
  return b;
}

/* Axis-aligned rectangle [x0, x1] x [y0, y1]. */
static inline dx_scene_body *fx_rect(dx_scene *s, double x0, double y0, double x1, double y1) {
  dx_scene_body *b = &s->bodies[s->nbodies++];
  memset(b, 0, sizeof *b);
  b->nverts = 4;
  double xs[4] = {x0, x1, x1, x0}, ys[4] = {y0, y0, y1, y1};
  memcpy(b->vx, xs, sizeof xs);
  memcpy(b->vy, ys, sizeof ys);
  return b;
}

static inline dx_scene_body *fx_wall(dx_scene *s, double x0, double y0, double x1, double y1,
                                     uint32_t group) {
  dx_scene_body *b = fx_rect(s, x0, y0, x1, y1);
  b->kinematic = true;
  b->motion = DX_MOTION_FIXED;
  b->group = group;
  return b;
}

/* An empty scene for breakage tests: stiff contacts (1e10 N/m), damping
 * 0.7, checks every 10 steps on a 0.1 mesh, any size breakable, one thread
 * (tests/test_breakage.c, test_checkpoint.c, test_api.c). */
static inline dx_scene *fx_break_scene(bool breakage) {
  dx_scene *s = fx_scene();
  s->materials[0].kn = s->materials[0].ks = 1e10;
  s->materials[0].damping = 0.7;
  s->breakage.enabled = breakage;
  s->breakage.interval = 10;
  s->breakage.mesh_size = 0.1;
  s->breakage.growth_length = 0.1; /* the scene default (fx_scene has no reader) */
  s->breakage.flaw_length = 0;     /* 2 l of the rock */
  s->breakage.min_size = 0;
  s->threads = 1;
  return s;
}

/* Three 16-gon discs (R = 5 cm) squeezed between two walls closing at
 * 2 cm/s: with breakage they crack within a few hundred steps and split
 * soon after. */
static inline dx_scene *fx_squeeze(bool breakage) {
  dx_scene *s = fx_break_scene(breakage);
  const double R = 0.05, c = R * cos(M_PI / 16);
  for (int d = 0; d < 3; d++) fx_ngon(s, 16, R, 0.12 * d, 0, M_PI / 16);
  dx_scene_body *top = fx_wall(s, -0.1, c + 1e-6, 0.34, c + 0.05, 1);
  dx_scene_body *bot = fx_wall(s, -0.1, -c - 0.05, 0.34, -c - 1e-6, 2);
  top->motion = bot->motion = DX_MOTION_VELOCITY;
  top->vel[1] = -0.01;
  bot->vel[1] = 0.01;
  return s;
}

/* ~600 mixed polygons dropped in a box under gravity: many contacts form,
 * slide and break within the run (test_determinism, test_dist). */
static inline dx_scene *fx_assembly(void) {
  dx_scene *s = fx_scene();
  s->gravity[1] = -9.81;
  s->materials[0].damping = 0.3;
  s->materials[0].viscous = 0.1;
  fx_wall(s, -1, -1, 15.5, 0, 1);
  fx_wall(s, -1, 0, 0, 30, 2);
  fx_wall(s, 14.5, 0, 15.5, 30, 3);
  uint64_t r = 7;
  for (int i = 0; i < 30; i++)
    for (int j = 0; j < 20; j++) {
      r = r * 6364136223846793005ull + 1442695040888963407ull;
      double u = (double)(r >> 11) * 0x1.0p-53;
      dx_scene_body *b = fx_ngon(s, 3 + (int)(u * 6), 0.25 + 0.1 * u, 0.5 + 0.7 * j, 0.4 + 0.7 * i, 6 * u);
      b->vel[0] = u - 0.5;
    }
  return s;
}

#endif
