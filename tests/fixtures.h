/* Scenes built in code for the physics tests (no JSON needed): a default
 * material and helpers to add rectangles, regular polygons and walls. */
#ifndef DX_TESTS_FIXTURES_H
#define DX_TESTS_FIXTURES_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/input/scene.h"
#include "engine/dem/world.h"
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
  s->overlap_tol = 1e-3;
  s->bodies = calloc(4096, sizeof *s->bodies);
  return s;
}

/* The world of a scene, or NULL after reporting the failure. */
static inline dx_world *fx_world(dx_scene *s) {
  dx_world *w = NULL;
  dx_error e = {0};
  if (dx_world_create(s, &w, &e) != DX_OK) dx_test_fail(__FILE__, __LINE__, "world: %s", e.message);
  return w;
}

/* n steps; 0 after reporting a failed step. */
static inline int fx_step(dx_world *w, int64_t n) {
  dx_error e = {0};
  if (dx_world_step(w, n, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "step: %s", e.message);
    return 0;
  }
  return 1;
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

#endif
