/* Hard scenes stay stable: assemblies that stress the contact geometry and
 * the time step (many-sided polygons beside triangles, slivers, sizes
 * 1:1000, vertex-on-vertex and parallel-edge contacts, a fragment wedged
 * between two closing walls) run a bounded number of steps with no NaN and
 * without making energy: at every step the kinetic energy stays below the
 * initial energy plus the work the walls did (plus the potential energy
 * lost, with gravity), with 1 % slack.  A very fast particle stops the run
 * with the tunnelling message, and a particle placed inside another is
 * refused at load with a message that says so. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "engine/dem/world.h"
#include "engine/input/scene.h"
#include "fixtures.h"
#include "harness.h"

typedef struct energy {
  double ke0, pe0, work;  /* initial kinetic and potential energy, wall work so far */
  double scale;           /* largest |term| seen: the 1 % slack is of it */
  double worst;           /* largest ke - (ke0 + pe0 - pe + work), J/m */
} energy;

static double kinetic(const dx_world *w) {
  double e = 0;
  for (size_t k = 0; k < w->p.count; k++) {
    if (w->p.flags[k] & DX_PF_KINEMATIC) continue;
    e += 0.5 * w->p.mass[k] * (w->p.vx[k] * w->p.vx[k] + w->p.vy[k] * w->p.vy[k]) +
         0.5 * w->p.inertia[k] * w->p.omega[k] * w->p.omega[k];
  }
  return e;
}

/* -m g.x summed: the potential energy of gravity (0 without it) */
static double potential(const dx_world *w) {
  double e = 0;
  for (size_t k = 0; k < w->p.count; k++)
    if (!(w->p.flags[k] & DX_PF_KINEMATIC))
      e -= w->p.mass[k] * (w->gravity[0] * w->p.x[k] + w->gravity[1] * w->p.y[k]);
  return e;
}

static int finite_state(const dx_world *w) {
  for (size_t k = 0; k < w->p.count; k++)
    if (!isfinite(w->p.x[k]) || !isfinite(w->p.y[k]) || !isfinite(w->p.vx[k]) ||
        !isfinite(w->p.vy[k]) || !isfinite(w->p.omega[k]) || !isfinite(w->p.theta[k]))
      return 0;
  return 1;
}

/* Runs n steps of w checking the energy bound after each; returns the
 * balance for the caller's extra checks. */
static energy run_checked(dx_world *w, int64_t n, const char *what) {
  energy e = {kinetic(w), potential(w), 0, 0, -INFINITY};
  e.scale = e.ke0;
  for (int64_t s = 0; s < n; s++) {
    if (!fx_step(w, 1)) {
      dx_test_fail(__FILE__, __LINE__, "%s: step %lld failed", what, (long long)s);
      break;
    }
    /* the walls' work on the particles this step: the particles push the
     * group with force[], so the group pushes them with -force[] */
    for (int g = 0; g < w->ngroups; g++)
      e.work -= (w->groups[g].force[0] * w->groups[g].vel[0] + w->groups[g].force[1] * w->groups[g].vel[1]) * w->dt;
    if (!finite_state(w)) {
      dx_test_fail(__FILE__, __LINE__, "%s: non-finite state at step %lld", what, (long long)s);
      break;
    }
    double ke = kinetic(w), pe = potential(w);
    double avail = e.ke0 + e.pe0 - pe + e.work;
    e.scale = fmax(e.scale, fmax(fabs(e.pe0 - pe), fmax(fabs(e.work), ke)));
    e.worst = fmax(e.worst, ke - avail);
    if (ke > avail + 0.01 * e.scale + 1e-300) {
      dx_test_fail(__FILE__, __LINE__,
                   "%s: step %lld: kinetic energy %.6g J/m above the available %.6g J/m "
                   "(initial %.6g, potential lost %.6g, wall work %.6g)",
                   what, (long long)s, ke, avail, e.ke0, e.pe0 - pe, e.work);
      break;
    }
  }
  printf("  %s: %lld steps, dt %.3g s, worst excess %.3g of scale %.3g J/m\n", what, (long long)n, w->dt,
         e.worst, e.scale);
  return e;
}

/* The world of s runs n checked steps; s is freed. */
static void run_scene(dx_scene *s, int64_t n, const char *what) {
  dx_world *w = fx_world(s);
  if (w) run_checked(w, n, what);
  fx_destroy(w);
  fx_scene_free(s);
}

/* A box of four fixed walls [x0, x1] x [y0, y1] (inside), 0.05 m thick. */
static void box(dx_scene *s, double x0, double y0, double x1, double y1) {
  const double t = 0.05;
  fx_wall(s, x0 - t, y0 - t, x1 + t, y0, 0);
  fx_wall(s, x0 - t, y1, x1 + t, y1 + t, 0);
  fx_wall(s, x0 - t, y0, x0, y1, 0);
  fx_wall(s, x1, y0, x1 + t, y1, 0);
}

DX_TEST(polygons_of_32_vertices_beside_triangles) {
  dx_scene *s = fx_scene();
  s->gravity[1] = -9.81;
  box(s, 0, 0, 0.6, 0.6);
  for (int k = 0; k < 3; k++) {
    dx_scene_body *b = fx_ngon(s, 32, 0.06, 0.1 + 0.2 * k, 0.08, 0.01 * k);
    b->vel[0] = 0.5 - 0.4 * k;
    dx_scene_body *t = fx_ngon(s, 3, 0.05, 0.1 + 0.2 * k, 0.25, 0.3 * k);
    t->vel[1] = -0.5, t->vel[2] = 3;
  }
  run_scene(s, 4000, "32-gons and triangles");
}

/* Most of it at once: rows of 32-gons, triangles, slivers and 12-gons
 * 2 cm apart, thrown at each other at 2 m/s in a box under gravity, with
 * breakage on (the slivers set dt: 3000 steps are 17 ms). */
DX_TEST(mixed_assembly_with_breakage) {
  dx_scene *s = fx_break_scene(true);
  s->materials[0].kn = s->materials[0].ks = 2e7;
  s->materials[0].damping = 0;
  s->gravity[1] = -9.81;
  box(s, 0, 0, 1.0, 0.8);
  for (int r = 0; r < 4; r++)
    for (int c = 0; c < 5; c++) {
      double x = 0.1 + 0.2 * c, y = 0.1 + 0.18 * r;
      dx_scene_body *b;
      switch ((r + c) % 4) {
      case 0: b = fx_ngon(s, 32, 0.08, x, y, 0.1 * c); break;
      case 1: b = fx_ngon(s, 3, 0.08, x, y, 0.2 * r); break;
      case 2: b = fx_rect(s, x - 0.08, y, x + 0.08, y + 1.6e-4); break;
      default: b = fx_ngon(s, 12, 0.08, x, y, 0); break;
      }
      b->vel[0] = c % 2 ? 1 : -1;
      b->vel[1] = r % 2 ? -2 : 2;
    }
  run_scene(s, 3000, "mixed assembly");
}

DX_TEST(slivers_of_aspect_ratio_one_to_a_thousand) {
  dx_scene *s = fx_scene();
  s->gravity[1] = -9.81;
  box(s, 0, 0, 0.3, 0.3);
  /* 0.1 m x 0.1 mm, one flat on the floor, one across it, one standing */
  fx_rect(s, 0.05, 0.0, 0.15, 1e-4);
  dx_scene_body *b = fx_rect(s, 0.1, 0.002, 0.2, 0.0021);
  b->vel[1] = -0.2, b->vel[2] = 1;
  fx_rect(s, 0.25, 0.0005, 0.2501, 0.1005);
  run_scene(s, 6000, "slivers");
}

DX_TEST(sizes_one_to_a_thousand) {
  dx_scene *s = fx_scene();
  s->gravity[1] = -9.81;
  box(s, 0, 0, 2.5, 2);
  fx_rect(s, 0.5, 0.0, 1.5, 1.0);                 /* 1 m block on the floor */
  dx_scene_body *g = fx_ngon(s, 6, 5e-4, 1.0, 1.0011, 0); /* 1 mm grain dropped on it */
  g->vel[1] = -0.05;
  dx_scene_body *g2 = fx_rect(s, 1.6, 0.0, 1.601, 0.001); /* and one beside it on the floor */
  g2->vel[0] = -0.01;
  run_scene(s, 3000, "sizes 1:1000");
}

/* Two squares (side 0.2 m) meeting corner to corner, then edge to edge. */
DX_TEST(vertex_on_vertex_and_parallel_edges) {
  for (int edge = 0; edge < 2; edge++) {
    dx_scene *s = fx_scene();
    s->materials[0].mu = 0.3;
    double r = 0.1 * sqrt(2.0), a0 = edge ? M_PI / 4 : 0;
    /* corner: diamonds tip to tip on the x axis; edge: squares face to face */
    double gap = edge ? 0.1 + 1e-4 : r + 1e-4;
    dx_scene_body *a = fx_ngon(s, 4, r, -gap, 0, a0);
    dx_scene_body *b = fx_ngon(s, 4, r, gap, 0, a0);
    a->vel[0] = 0.5, b->vel[0] = -0.5;
    dx_world *w = fx_world(s);
    if (w) {
      run_checked(w, 3000, edge ? "parallel edges" : "vertex on vertex");
      /* they bounced: moving apart, no longer overlapping */
      DX_EXPECT(w->p.vx[0] < 0 && w->p.vx[1] > 0);
    }
    fx_destroy(w);
    fx_scene_free(s);
  }
}

/* A fragment (a triangle cut from a disc) between two walls that close on
 * it; with breakage on, as the squeeze fixture of test_breakage. */
DX_TEST(fragment_wedged_between_two_walls) {
  dx_scene *s = fx_break_scene(true);
  const double h = 0.04;
  dx_scene_body *f = &s->bodies[s->nbodies++];
  memset(f, 0, sizeof *f);
  f->nverts = 3;
  double xs[3] = {-0.05, 0.05, 0.01}, ys[3] = {-h, -h, h};
  memcpy(f->vx, xs, sizeof xs), memcpy(f->vy, ys, sizeof ys);
  dx_scene_body *top = fx_wall(s, -0.2, h + 1e-6, 0.2, h + 0.05, 1);
  dx_scene_body *bot = fx_wall(s, -0.2, -h - 0.05, 0.2, -h - 1e-6, 2);
  top->motion = bot->motion = DX_MOTION_VELOCITY;
  top->vel[1] = -0.01, bot->vel[1] = 0.01;
  dx_world *w = fx_world(s);
  if (w) {
    energy e = run_checked(w, 1500, "wedged fragment");
    /* the walls did squeeze it: the bound was not met by doing nothing */
    DX_EXPECT_MSG(e.work > 0, "wall work %g J/m", e.work);
  }
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(a_very_fast_particle_stops_the_run_with_the_tunnelling_message) {
  dx_scene *s = fx_scene();
  fx_ngon(s, 5, 0.01, 0, 0, 0);
  dx_scene_body *b = fx_ngon(s, 5, 0.01, 1, 0, 0);
  b->vel[0] = 1e6;
  dx_world *w = fx_world(s);
  if (w) {
    dx_error e = {0};
    dx_status st = dx_sim_step(fx_sim_of(w), 1000, &e);
    DX_EXPECT_INT(st, DX_ERR_NUMERIC);
    DX_EXPECT_MSG(strstr(e.message, "moved") && strstr(e.message, "more than its size"), "message: %s",
                  e.message);
  }
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(a_particle_inside_another_is_refused_at_load) {
  /* with and without initial_overlap.resolve: there is no direction to push
   * a triangle out of the square around it (the boundaries do not cross) */
  for (int resolve = 0; resolve < 2; resolve++) {
    char text[1024];
    snprintf(text, sizeof text,
             "{ \"materials\": [ { \"name\": \"rock\", \"density\": 2500, \"kn\": 2e7, \"ks\": 2e7, \"mu\": 0.6 } ],\n"
             "  \"initial_overlap\": { \"resolve\": %s },\n"
             "  \"particles\": [ { \"vertices\": [[0, 0], [1, 0], [1, 1], [0, 1]] },\n"
             "                 { \"vertices\": [[0.4, 0.4], [0.6, 0.4], [0.5, 0.6]] } ] }\n",
             resolve ? "true" : "false");
    dx_scene *s = NULL;
    dx_error e = {0};
    DX_EXPECT_INT(dx_scene_parse("scene.json", text, NULL, 0, &s, &e), DX_OK);
    if (!s) continue;
    dx_sim *sim = NULL;
    dx_status st = dx_sim_create(s, &sim, &e);
    DX_EXPECT_INT(st, DX_ERR_GEOMETRY);
    DX_EXPECT_MSG(strstr(e.message, "particles[1] lies inside particles[0]"), "message: %s", e.message);
    dx_sim_destroy(sim);
    dx_scene_destroy(s);
  }
}
