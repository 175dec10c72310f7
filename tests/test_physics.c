/* DEM physics against analytical answers: free flight, spin, head-on
 * collision, energy conservation of the energy law, sliding on an incline,
 * a column at rest carrying its weight. */
#include <stdio.h>

#include "engine/dem/contacts.h"
#include "engine/dem/world.h"
#include "fixtures.h"
#include "harness.h"



DX_TEST(free_flight_under_gravity) {
  dx_scene *s = fx_scene();
  s->gravity[1] = -9.81;
  s->dt = 1e-3;
  dx_scene_body *b = fx_ngon(s, 5, 0.3, 0, 0, 0.1);
  b->vel[0] = 2.0, b->vel[1] = 5.0;
  dx_world *w = fx_world(s);
  double x0 = w->p.x[0], y0 = w->p.y[0];
  int n = 1000;
  fx_step(w, n);
  /* leapfrog with constant acceleration: x_n = x0 + v0 n dt + g dt^2 n(n+1)/2,
   * which tends to x0 + v0 t + g t^2 / 2 as dt -> 0 */
  double t = n * 1e-3;
  DX_EXPECT_REL(w->p.x[0], x0 + 2.0 * t, 1e-12);
  DX_EXPECT_REL(w->p.y[0] - y0, 5.0 * t - 9.81 * 1e-6 * n * (n + 1) / 2.0, 1e-12);
  DX_EXPECT_NEAR(w->p.y[0] - y0, 5.0 * t - 0.5 * 9.81 * t * t, 9.81 * t * 1e-3);
  DX_EXPECT_REL(w->p.vy[0], 5.0 - 9.81 * t, 1e-12);
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(spin_without_contact) {
  dx_scene *s = fx_scene();
  s->dt = 1e-3;
  dx_scene_body *b = fx_ngon(s, 6, 0.4, 3, 4, 0);
  b->vel[2] = 1.5;
  dx_world *w = fx_world(s);
  fx_step(w, 2000);
  DX_EXPECT_REL(w->p.theta[0], 1.5 * 2.0, 1e-12);
  DX_EXPECT_REL(w->p.omega[0], 1.5, 1e-15);
  DX_EXPECT_NEAR(w->p.x[0], 3.0, 1e-12);
  fx_destroy(w);
  fx_scene_free(s);
}

static double momentum_x(const dx_world *w) {
  double m = 0;
  for (size_t k = 0; k < w->p.count; k++) m += w->p.mass[k] * w->p.vx[k];
  return m;
}

DX_TEST(head_on_collision_of_two_equal_particles) {
  for (int law = 0; law < 2; law++) {
    dx_scene *s = fx_scene();
    s->law = (dx_contact_law)law;
    s->materials[0].mu = 0;
    dx_scene_body *a = fx_rect(s, -1.0, -0.25, -0.5, 0.25);
    dx_scene_body *b = fx_rect(s, 0.5, -0.25, 1.0, 0.25);
    a->vel[0] = 1.0, b->vel[0] = -1.0;
    dx_world *w = fx_world(s);
    double m = w->p.mass[0];
    int64_t n = (int64_t)(2.0 / w->dt);
    double pmax = 0;
    for (int64_t k = 0; k < n; k += 100) {
      fx_step(w, 100);
      pmax = fmax(pmax, fabs(momentum_x(w)));
    }
    /* symmetric, frictionless, undamped: momentum stays zero to rounding and
     * the velocities are exchanged (elastic) */
    DX_EXPECT_NEAR(pmax, 0.0, 1e-12 * m);
    DX_EXPECT_NEAR(w->p.vx[0], -1.0, 0.02);
    DX_EXPECT_NEAR(w->p.vx[1], 1.0, 0.02);
    DX_EXPECT_NEAR(w->p.vy[0], 0.0, 1e-9);
    fx_destroy(w);
    fx_scene_free(s);
  }
}

/* Energy at the synchronous time of the last force evaluation: positions
 * x_n gave the contact areas, v_n = v_(n+1/2) - a_n dt / 2. */
static double total_energy(const dx_world *w, double *elastic) {
  const dx_particles *p = &w->p;
  double ke = 0, el = 0;
  for (size_t k = 0; k < p->count; k++) {
    if (p->flags[k] & DX_PF_KINEMATIC) continue;
    double vx = p->vx[k] - 0.5 * w->dt * p->fx[k] * p->inv_mass[k];
    double vy = p->vy[k] - 0.5 * w->dt * p->fy[k] * p->inv_mass[k];
    double om = p->omega[k] - 0.5 * w->dt * p->torque[k] * p->inv_inertia[k];
    ke += 0.5 * p->mass[k] * (vx * vx + vy * vy) + 0.5 * p->inertia[k] * om * om;
  }
  for (size_t k = 0; k < w->c.count; k++) {
    double A = w->c.area[k];
    if (!(A > 0)) continue;
    if (w->scene->law == DX_LAW_ENERGY)
      el += w->c_kn[k] * A * A / (2 * w->c.l0[k] * w->c.l0[k]);
    else /* poly has no exact potential: 1/2 fn depth with depth = A/L */
      el += 0.5 * w->c_kn[k] * A * A / (w->c.chord[k] * w->c.chord[k]);
  }
  *elastic = el;
  return ke + el;
}

static dx_scene *bouncing_box(dx_contact_law law) {
  dx_scene *s = fx_scene();
  s->law = law;
  s->materials[0].mu = s->materials[0].mu_wall = 0;
  fx_wall(s, -0.5, -0.5, 4.5, 0, 0);
  fx_wall(s, -0.5, 4, 4.5, 4.5, 0);
  fx_wall(s, -0.5, 0, 0, 4, 0);
  fx_wall(s, 4, 0, 4.5, 4, 0);
  uint64_t r = 12345;
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      r = r * 6364136223846793005ull + 1442695040888963407ull;
      double u = (double)(r >> 11) * 0x1.0p-53;
      dx_scene_body *b = fx_ngon(s, 4 + (i + j) % 4, 0.27, 0.35 + 0.66 * i, 0.35 + 0.66 * j, u * 6);
      b->vel[0] = 2 * u - 1;
      b->vel[1] = 1 - 2 * fabs(u - 0.5);
      b->vel[2] = u - 0.5;
    }
  return s;
}

static void energy_drift(dx_contact_law law, double *drift, int *hits) {
  dx_scene *s = bouncing_box(law);
  dx_world *w = fx_world(s);
  double el;
  fx_step(w, 1);
  double e0 = total_energy(w, &el), emax = e0, emin = e0;
  int contact_steps = 0;
  for (int k = 0; k < 100000; k++) {
    fx_step(w, 1);
    double e = total_energy(w, &el);
    emax = fmax(emax, e);
    emin = fmin(emin, e);
    contact_steps += el > 0;
  }
  *drift = fmax(emax - e0, e0 - emin) / e0;
  *hits = contact_steps;
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(energy_law_conserves_energy_poly_law_drift_reported) {
  double de, dp;
  int he, hp;
  energy_drift(DX_LAW_ENERGY, &de, &he);
  energy_drift(DX_LAW_POLY, &dp, &hp);
  fprintf(stderr, "  energy drift over 1e5 steps, 36 particles: energy law %.3g %%, poly law %.3g %%"
          " (steps with contacts: %d, %d)\n", 100 * de, 100 * dp, he, hp);
  DX_EXPECT_MSG(he > 50000, "the assembly is not dense: contacts in only %d steps", he);
  DX_EXPECT_MSG(de < 0.005, "energy law drift %.3g %% >= 0.5 %%", 100 * de);
}

/* A 1 x 0.5 m block on a floor, gravity tilted by theta: the same as a plane
 * inclined at theta. */
static double incline(double theta_deg, double *final_speed, double *disp) {
  dx_scene *s = fx_scene();
  double th = theta_deg * M_PI / 180, g = 9.81;
  s->gravity[0] = g * sin(th);
  s->gravity[1] = -g * cos(th);
  s->materials[0].mu_wall = 0.4;
  s->materials[0].viscous = 0.5; /* damps the normal bounce only */
  s->overlap_tol = 0.01;         /* the block starts at its equilibrium depth */
  fx_wall(s, -50, -1, 50, 0, 0);
  double m = 2500 * 0.2, depth = m * g * cos(th) / 2e7; /* fn = kn A / L = kn depth */
  fx_rect(s, 0, -depth, 1, 0.2 - depth);
  dx_world *w = fx_world(s);
  /* the acceleration from the velocity over the second half second, after
   * the start-up transient of the tangential spring */
  fx_step(w, (int64_t)(0.5 / w->dt));
  double v0 = w->p.vx[1], t0 = w->t, x0 = w->p.x[1];
  fx_step(w, (int64_t)(0.5 / w->dt));
  double a = (w->p.vx[1] - v0) / (w->t - t0);
  *final_speed = w->p.vx[1];
  *disp = w->p.x[1] - x0;
  fx_destroy(w);
  fx_scene_free(s);
  return a;
}

DX_TEST(block_on_incline_sticks_or_slides) {
  double v, d;
  incline(15, &v, &d);
  /* tan 15 deg = 0.27 < 0.4: stays put; the undamped tangential spring
   * oscillates with amplitude m g sin(theta) / ks ~ 6e-5 m */
  fprintf(stderr, "  15 deg: displacement %.3g m over 0.5 s, speed %.3g m/s\n", d, v);
  DX_EXPECT_NEAR(d, 0.0, 2e-4);
  double th = 35 * M_PI / 180;
  double a = incline(35, &v, &d);
  fprintf(stderr, "  35 deg: a = %.5g m/s^2, expected %.5g\n", a, 9.81 * (sin(th) - 0.4 * cos(th)));
  DX_EXPECT_REL(a, 9.81 * (sin(th) - 0.4 * cos(th)), 0.01);
}

DX_TEST(column_at_rest_carries_its_weight) {
  dx_scene *s = fx_scene();
  s->gravity[1] = -9.81;
  s->materials[0].damping = 0.7;
  fx_wall(s, -2, -1, 2, 0, 7); /* floor, group 7 */
  double wsum = 0;
  for (int k = 0; k < 5; k++) {
    fx_rect(s, -0.25, 0.5 * k + 0.001 * k, 0.25, 0.5 * (k + 1) + 0.001 * k);
    wsum += 2500 * 0.25 * 9.81;
  }
  dx_world *w = fx_world(s);
  fx_step(w, (int64_t)(3.0 / w->dt));
  double fy = 0;
  for (int g = 0; g < w->ngroups; g++)
    if (w->groups[g].id == 7) fy = w->groups[g].force[1];
  /* the floor receives the column's weight, pushing down */
  DX_EXPECT_REL(-fy, wsum, 1e-3);
  double ke = 0;
  for (size_t k = 1; k < w->p.count; k++) ke += 0.5 * w->p.mass[k] * (w->p.vx[k] * w->p.vx[k] + w->p.vy[k] * w->p.vy[k]);
  DX_EXPECT_NEAR(ke, 0.0, 1e-6 * wsum);
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(initial_overlap_is_reported_or_resolved) {
  dx_scene *s = fx_scene();
  fx_rect(s, 0, 0, 1, 1);
  fx_rect(s, 0.9, 0.2, 1.9, 1.2); /* 10 % of the area overlaps */
  dx_world *w = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(fx_sim_create(s, &w, &e), DX_ERR_GEOMETRY);
  /* both named by their place in the scene's particle list, the scene named
   * first (a scene built in code has no path) */
  DX_EXPECT_MSG(strstr(e.message, "scene: particles[0] and particles[1] overlap") == e.message,
                "message: %s", e.message);
  DX_EXPECT(w == NULL);
  s->resolve_overlaps = true;
  DX_EXPECT_INT(fx_sim_create(s, &w, &e), DX_OK);
  if (w) {
    /* pushed apart along x, the overlap now within the tolerance */
    DX_EXPECT(w->p.x[1] - w->p.x[0] > 0.999 - 1e-3);
    fx_destroy(w);
  }
  fx_scene_free(s);
}
