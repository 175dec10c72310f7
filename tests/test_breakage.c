/* Particle breakage in the assembly: the chord split (exact partition,
 * convexity, conservation of mass, momentum and angular momentum), a disc
 * squeezed between two walls that cracks and splits near its loaded
 * diameter, breakage off allocating nothing and leaving the state alone,
 * thread-count independence, and the hard cases (many contacts, a crack
 * through a contact point, two cracks meeting, fragments at the minimum
 * size, a break against a wall, a refused sliver). */
#include <omp.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "engine/breakage/breakage.h"
#include "engine/xfem/xfem.h"
#include "engine/dem/contacts.h"
#include "engine/geom/polygon.h"
#include "engine/geom/split.h"
#include "engine/dem/world.h"
#include "fixtures.h"
#include "harness.h"



static int stage(dx_world *w) {
  dx_error e = {0};
  if (dx_breakage_stage(fx_sim_of(w)->bk, w, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "stage: %s", e.message);
    return 0;
  }
  return 1;
}

/* deterministic pseudo-random numbers in [0, 1) */
static double rnd(uint64_t *s) {
  *s = *s * 6364136223846793005ull + 1442695040888963407ull;
  return (double)(*s >> 11) * 0x1p-53;
}

/* A random convex polygon: n points at sorted random angles on an ellipse. */
static int random_convex(uint64_t *seed, double *x, double *y) {
  int n = 3 + (int)(rnd(seed) * 10);
  double a = 0.02 + 0.3 * rnd(seed), b = a * (0.3 + 0.7 * rnd(seed)), rot = 6.3 * rnd(seed);
  double ang[16];
  for (int k = 0; k < n; k++) ang[k] = 2 * M_PI * rnd(seed);
  for (int i = 1; i < n; i++) /* insertion sort */
    for (int j = i; j > 0 && ang[j] < ang[j - 1]; j--) {
      double t = ang[j];
      ang[j] = ang[j - 1], ang[j - 1] = t;
    }
  for (int k = 0; k < n; k++) {
    double u = a * cos(ang[k]), v = b * sin(ang[k]);
    x[k] = cos(rot) * u - sin(rot) * v;
    y[k] = sin(rot) * u + cos(rot) * v;
  }
  return n;
}

/* A point on the boundary: edge e at parameter t (t = 0: the vertex). */
static void boundary_point(const double *x, const double *y, int n, int e, double t, double p[2]) {
  int e1 = (e + 1) % n;
  p[0] = x[e] + t * (x[e1] - x[e]);
  p[1] = y[e] + t * (y[e1] - y[e]);
}

static double min_cross(const double *x, const double *y, int n) {
  double m = INFINITY;
  for (int k = 0; k < n; k++) {
    int a = (k + 1) % n, b = (k + 2) % n;
    m = fmin(m, (x[a] - x[k]) * (y[b] - y[a]) - (y[a] - y[k]) * (x[b] - x[a]));
  }
  return m;
}

DX_TEST(split_partitions_random_convex_polygons_exactly) {
  uint64_t seed = 12345;
  int ok = 0, trials = 2000;
  for (int t = 0; t < trials; t++) {
    double x[16], y[16], p0[2], p1[2];
    int n = random_convex(&seed, x, y);
    double A, cx, cy, J;
    dx_polygon_props(x, y, n, &A, &cx, &cy, &J);
    if (!(A > 0)) continue;
    int e0 = (int)(rnd(&seed) * n), e1 = (int)(rnd(&seed) * n);
    boundary_point(x, y, n, e0, rnd(&seed) < 0.2 ? 0 : rnd(&seed), p0);
    boundary_point(x, y, n, e1, rnd(&seed) < 0.2 ? 0 : rnd(&seed), p1);
    double ax[DX_MAX_VERTS], ay[DX_MAX_VERTS], bx[DX_MAX_VERTS], by[DX_MAX_VERTS];
    int na, nb;
    if (dx_split_polygon(x, y, n, p0, p1, 0, ax, ay, &na, bx, by, &nb) != DX_SPLIT_OK) continue;
    ok++;
    double Aa, cax, cay, Ja, Ab, cbx, cby, Jb;
    dx_polygon_props(ax, ay, na, &Aa, &cax, &cay, &Ja);
    dx_polygon_props(bx, by, nb, &Ab, &cbx, &cby, &Jb);
    double L = 2 * dx_polygon_radius(x, y, n, cx, cy);
    /* convex and counter-clockwise, each vertex count n_a + n_b = n + 4 - (snapped ends) */
    DX_EXPECT(min_cross(ax, ay, na) > -1e-12 * L * L);
    DX_EXPECT(min_cross(bx, by, nb) > -1e-12 * L * L);
    DX_EXPECT(na + nb <= n + 4 && na + nb >= n + 2);
    /* area, first and second moments add up to the parent's */
    DX_EXPECT_REL(Aa + Ab, A, 1e-12);
    DX_EXPECT_NEAR(Aa * cax + Ab * cbx, A * cx, 1e-12 * A * L);
    DX_EXPECT_NEAR(Aa * cay + Ab * cby, A * cy, 1e-12 * A * L);
    double Jsum = Ja + Aa * ((cax - cx) * (cax - cx) + (cay - cy) * (cay - cy)) + Jb +
                  Ab * ((cbx - cx) * (cbx - cx) + (cby - cy) * (cby - cy));
    DX_EXPECT_REL(Jsum, J, 1e-10);
    if (t == 0 || dx_test_failures()) continue;
    /* the check can fail: a fragment that lost its last vertex (the chord
     * end) no longer partitions the parent */
    double Ad, c0, c1, Jd;
    dx_polygon_props(ax, ay, na - 1 >= 3 ? na - 1 : na, &Ad, &c0, &c1, &Jd);
    if (na > 3) DX_EXPECT(fabs(Ad + Ab - A) > 1e-9 * A);
  }
  /* most random chords are valid cuts (the rest: both ends on one edge) */
  DX_EXPECT_MSG(ok > trials / 2, "only %d of %d random chords split", ok, trials);
}

DX_TEST(split_refuses_degenerate_sliver_and_too_many_vertices) {
  double x[32], y[32], ax[DX_MAX_VERTS], ay[DX_MAX_VERTS], bx[DX_MAX_VERTS], by[DX_MAX_VERTS];
  int na, nb;
  for (int k = 0; k < 32; k++) x[k] = cos(2 * M_PI * k / 32), y[k] = sin(2 * M_PI * k / 32);
  double p0[2], p1[2];
  /* mid edge 0 to mid edge 1: a triangle and a 33-gon */
  boundary_point(x, y, 32, 0, 0.5, p0);
  boundary_point(x, y, 32, 1, 0.5, p1);
  DX_EXPECT_INT(dx_split_polygon(x, y, 32, p0, p1, 0, ax, ay, &na, bx, by, &nb),
                DX_SPLIT_TOO_MANY_VERTS);
  /* vertex 0 to vertex 16 of the 32-gon: 17 + 17 vertices, fine */
  DX_EXPECT_INT(dx_split_polygon(x, y, 32, (double[]){x[0], y[0]}, (double[]){x[16], y[16]}, 0.01,
                                 ax, ay, &na, bx, by, &nb), DX_SPLIT_OK);
  DX_EXPECT_INT(na, 17);
  DX_EXPECT_INT(nb, 17);
  /* square: both ends on one edge; an end off the boundary; a corner sliver */
  double sx[4] = {0, 1, 1, 0}, sy[4] = {0, 0, 1, 1};
  DX_EXPECT_INT(dx_split_polygon(sx, sy, 4, (double[]){0.2, 0}, (double[]){0.7, 0}, 0, ax, ay, &na,
                                 bx, by, &nb), DX_SPLIT_DEGENERATE);
  DX_EXPECT_INT(dx_split_polygon(sx, sy, 4, (double[]){0.5, 0.5}, (double[]){0.5, 1}, 0, ax, ay, &na,
                                 bx, by, &nb), DX_SPLIT_DEGENERATE);
  DX_EXPECT_INT(dx_split_polygon(sx, sy, 4, (double[]){0.95, 0}, (double[]){1, 0.05}, 0.01, ax, ay,
                                 &na, bx, by, &nb), DX_SPLIT_SLIVER);
  /* the same corner cut is accepted below the fraction */
  DX_EXPECT_INT(dx_split_polygon(sx, sy, 4, (double[]){0.95, 0}, (double[]){1, 0.05}, 0.001, ax, ay,
                                 &na, bx, by, &nb), DX_SPLIT_OK);
  DX_EXPECT_INT(na, 3);
  DX_EXPECT_INT(nb, 5);
}

/* ---- world helpers -------------------------------------------------------- */

typedef struct totals { double m, px, py, L; } totals;

static totals totals_of(const dx_world *w) {
  totals t = {0};
  const dx_particles *p = &w->p;
  for (size_t k = 0; k < p->count; k++) {
    if (p->flags[k] & DX_PF_KINEMATIC) continue;
    t.m += p->mass[k];
    t.px += p->mass[k] * p->vx[k];
    t.py += p->mass[k] * p->vy[k];
    t.L += p->mass[k] * (p->x[k] * p->vy[k] - p->y[k] * p->vx[k]) + p->inertia[k] * p->omega[k];
  }
  return t;
}

static dx_scene *break_scene(void) { return fx_break_scene(true); }

/* Overlap area of particles a and b now (narrow phase reference). */
static double overlap_area(const dx_world *w, int32_t a, int32_t b, double *chord) {
  double area = 0, cx, cy, ax, ay, bx, by, L = 0, nx, ny;
  dx_overlap ov = {&area, &cx, &cy, &ax, &ay, &bx, &by, &L, &nx, &ny};
  dx_polys polys = {w->v.wx, w->v.wy, w->p.vert_begin, w->p.vert_count};
  int32_t i = a < b ? a : b, j = a < b ? b : a;
  dx_narrow_ref(&polys, &i, &j, 1, &ov);
  if (chord) *chord = L;
  return area;
}

DX_TEST(split_in_world_conserves_mass_momentum_angular_momentum) {
  uint64_t seed = 777;
  int done_count = 0;
  double worst = 0;
  for (int t = 0; t < 200; t++) {
    dx_scene *s = break_scene();
    double x[16], y[16];
    int n = random_convex(&seed, x, y);
    dx_scene_body *b = &s->bodies[s->nbodies++];
    memset(b, 0, sizeof *b);
    b->nverts = n;
    double ox = 10 * rnd(&seed) - 5, oy = 10 * rnd(&seed) - 5;
    for (int k = 0; k < n; k++) b->vx[k] = x[k] + ox, b->vy[k] = y[k] + oy;
    b->vel[0] = 4 * rnd(&seed) - 2, b->vel[1] = 4 * rnd(&seed) - 2, b->vel[2] = 40 * rnd(&seed) - 20;
    dx_world *w = fx_world(s);
    if (!w) {
      fx_scene_free(s);
      continue;
    }
    w->p.theta[0] = 6.3 * rnd(&seed);
    dx_transform_ref(&w->p, &w->v);
    int32_t vb = w->p.vert_begin[0], nv = w->p.vert_count[0];
    double p0[2], p1[2];
    boundary_point(w->v.lx + vb, w->v.ly + vb, nv, (int)(rnd(&seed) * nv), 0.1 + 0.8 * rnd(&seed), p0);
    boundary_point(w->v.lx + vb, w->v.ly + vb, nv, (int)(rnd(&seed) * nv), 0.1 + 0.8 * rnd(&seed), p1);
    totals t0 = totals_of(w);
    int32_t id0 = w->p.id[0];
    double cx0 = w->p.x[0], cy0 = w->p.y[0];
    bool done = false;
    dx_error e = {0};
    DX_EXPECT(dx_breakage_split(fx_sim_of(w)->bk, w, 0, p0, p1, &done, &e) == DX_OK);
    size_t nev = 0;
    const dx_break_event *ev = dx_breakage_events(fx_sim_of(w)->bk, &nev);
    DX_EXPECT_INT((int)nev, done ? 1 : 0);
    if (done && nev == 1) {
      /* the event breaks.csv logs: the parent, its fragments, where, how long */
      DX_EXPECT_INT(ev->particle, id0);
      DX_EXPECT(ev->fragment[0] == w->p.id[0] && ev->fragment[1] == w->p.id[1]);
      DX_EXPECT(ev->x == cx0 && ev->y == cy0 && ev->step == w->step);
      DX_EXPECT_REL(ev->crack_length, hypot(p1[0] - p0[0], p1[1] - p0[1]), 1e-15);
    }
    dx_breakage_events_clear(fx_sim_of(w)->bk);
    if (done) {
      done_count++;
      totals t1 = totals_of(w);
      double vs = fabs(b->vel[0]) + fabs(b->vel[1]) + fabs(b->vel[2]) * w->p.radius[0];
      DX_EXPECT_INT(w->p.count, 2);
      DX_EXPECT_REL(t1.m, t0.m, 1e-12);
      DX_EXPECT_NEAR(t1.px, t0.px, 1e-12 * t0.m * vs);
      DX_EXPECT_NEAR(t1.py, t0.py, 1e-12 * t0.m * vs);
      DX_EXPECT_REL(t1.L, t0.L, 1e-12);
      worst = fmax(worst, fabs(t1.L - t0.L) / fabs(t0.L));
      for (int f = 0; f < 2; f++) {
        DX_EXPECT(w->p.flags[f] & DX_PF_FRAGMENT);
        DX_EXPECT_INT(w->p.parent[f], id0);
        DX_EXPECT(w->p.id[f] != id0);
        DX_EXPECT_REL(w->p.omega[f], b->vel[2], 1e-15);
      }
      DX_EXPECT(w->p.id[0] != w->p.id[1]);
      /* fragments touch along the chord but do not overlap: the contact
       * law's normal range (mean depth A/L) is zero to rounding */
      double L, A = overlap_area(w, 0, 1, &L);
      DX_EXPECT(A <= 1e-12 * (w->p.area[0] + w->p.area[1]));
      /* they are contact candidates at once */
      bool cand = false;
      for (size_t c = 0; c < w->c.count; c++) cand |= w->c.i[c] == 0 && w->c.j[c] == 1;
      DX_EXPECT(cand);
      /* made to differ: fragments moving with v only (no omega x r) would
       * break the angular momentum by far more than the tolerance */
      double Lwrong = 0;
      for (int f = 0; f < 2; f++)
        Lwrong += w->p.mass[f] * (w->p.x[f] * b->vel[1] - w->p.y[f] * b->vel[0]) +
                  w->p.inertia[f] * b->vel[2];
      if (fabs(b->vel[2]) > 1) DX_EXPECT(fabs(Lwrong - t0.L) > 1e-9 * fabs(t0.L));
    }
    fx_destroy(w);
    fx_scene_free(s);
  }
  printf("  %d splits, worst angular momentum error %.3g\n", done_count, worst);
  DX_EXPECT(done_count > 100);
}

/* breakage.mass_floor_size = D: a fragment of equal-area diameter d < D
 * weighs what a disc of diameter D does (density scaled by (D/d)^2, its
 * inertia by the same factor), a larger one keeps its material's mass, dt
 * follows the scaled mass, and the audit still finds the physical momenta
 * conserved, also when the parent was scaled itself.  A 10 cm square
 * moving and spinning is cut at x = 2 cm (7 and 3 cm wide), then its
 * 3 cm piece across (6 and 4 cm tall). */
DX_TEST(mass_floor_scales_light_fragments_only) {
  const double D = 0.09, rho = 2500, a = 0.1;
  dx_scene *s = break_scene();
  s->breakage.mass_floor_size = D;
  s->materials[0].density = rho;
  dx_scene_body *b = fx_ngon(s, 4, a / sqrt(2.0), 0, 0, M_PI / 4);
  b->vel[0] = 0.3, b->vel[1] = -0.2, b->vel[2] = 5;
  dx_world *w = fx_world(s);
  DX_EXPECT(w != NULL);
  if (!w) {
    fx_scene_free(s);
    return;
  }
  dx_breakage_state *bk = fx_sim_of(w)->bk;
  const dx_particles *p = &w->p;
  double P0[2] = {rho * p->area[0] * p->vx[0], rho * p->area[0] * p->vy[0]};
  bool done = false;
  dx_error e = {0};
  DX_EXPECT(dx_breakage_split(bk, w, 0, (double[]){0.02, -0.05}, (double[]){0.02, 0.05}, &done, &e) == DX_OK);
  DX_EXPECT(done && p->count == 2);
  if (!done || p->count != 2) goto out;
  int32_t big = p->area[0] > p->area[1] ? 0 : 1, small = 1 - big;
  DX_EXPECT_REL(p->area[big], 0.007, 1e-12);
  DX_EXPECT_REL(p->area[small], 0.003, 1e-12);
  /* the 7 cm piece (d = 9.4 cm > D) keeps its mass; the 3 cm one (d = 6.2
   * cm) weighs rho pi D^2 / 4, its inertia scaled alike (I / m that of the
   * shape: (w^2 + h^2) / 12 about the centroid) */
  DX_EXPECT_REL(p->mass[big], rho * 0.007, 1e-14);
  DX_EXPECT_REL(p->mass[small], rho * M_PI * D * D / 4, 1e-12);
  DX_EXPECT_REL(p->inertia[small] / p->mass[small], (0.03 * 0.03 + 0.1 * 0.1) / 12, 1e-12);
  DX_EXPECT_REL(p->inv_mass[small] * p->mass[small], 1, 1e-15);
  DX_EXPECT_REL(p->inv_inertia[small] * p->inertia[small], 1, 1e-15);
  int64_t nsc = 0;
  double added = 0;
  dx_breakage_mass_scaling(w, &nsc, &added);
  DX_EXPECT_INT((int)nsc, 1);
  DX_EXPECT_REL(added, (M_PI * D * D / 4 - 0.003) / 0.01, 1e-12);
  /* dt follows the lightest (scaled) mass: (D / d) times the unscaled dt */
  double kmax = fmax(s->materials[0].kn, s->materials[0].ks);
  DX_EXPECT_REL(w->dt, s->dt_safety * sqrt(rho * M_PI * D * D / 4 / kmax), 1e-14);
  DX_EXPECT(w->dt > 1.4 * s->dt_safety * sqrt(rho * 0.003 / kmax));
  /* the physical momentum is the parent's; the scaled one is not (made to
   * differ: an audit on the scaled masses would fail) */
  double P1[2] = {0, 0}, Ps[2] = {0, 0};
  for (int f = 0; f < 2; f++) {
    P1[0] += rho * p->area[f] * p->vx[f], P1[1] += rho * p->area[f] * p->vy[f];
    Ps[0] += p->mass[f] * p->vx[f], Ps[1] += p->mass[f] * p->vy[f];
  }
  double Pn = hypot(P0[0], P0[1]);
  DX_EXPECT_NEAR(P1[0], P0[0], 1e-12 * Pn);
  DX_EXPECT_NEAR(P1[1], P0[1], 1e-12 * Pn);
  DX_EXPECT(hypot(Ps[0] - P0[0], Ps[1] - P0[1]) > 0.1 * Pn);
  /* the scaled piece splits again: both halves scaled, the audit (physical
   * momenta of a scaled parent) still at rounding */
  double Pp[2] = {rho * p->area[small] * p->vx[small], rho * p->area[small] * p->vy[small]};
  DX_EXPECT(dx_breakage_split(bk, w, small, (double[]){-0.015, 0.01}, (double[]){0.015, 0.01}, &done, &e) == DX_OK);
  DX_EXPECT(done && p->count == 3);
  if (!done || p->count != 3) goto out;
  double P2[2] = {0, 0};
  for (int32_t q = 0; q < 3; q++) {
    if (q == big) continue;
    DX_EXPECT_REL(p->mass[q], rho * M_PI * D * D / 4, 1e-12);
    P2[0] += rho * p->area[q] * p->vx[q], P2[1] += rho * p->area[q] * p->vy[q];
  }
  DX_EXPECT_NEAR(P2[0], Pp[0], 1e-12 * Pn);
  DX_EXPECT_NEAR(P2[1], Pp[1], 1e-12 * Pn);
  DX_EXPECT(dx_breakage_counters_get(bk)->max_conservation_error < 1e-12);
  dx_breakage_mass_scaling(w, &nsc, &added);
  DX_EXPECT_INT((int)nsc, 2);
out:
  fx_destroy(w);
  fx_scene_free(s);
}

/* A 16-gon disc (R = 5 cm, edges centred at the top and the bottom)
 * between two walls closing at 2 cm/s. */
static dx_scene *squeeze_scene(double x0, int ndisc) {
  dx_scene *s = break_scene();
  const double R = 0.05, c = R * cos(M_PI / 16);
  for (int d = 0; d < ndisc; d++) fx_ngon(s, 16, R, x0 + 0.12 * d, 0, M_PI / 16);
  double xa = x0 - 0.1, xb = x0 + 0.12 * (ndisc - 1) + 0.1;
  dx_scene_body *top = fx_wall(s, xa, c + 1e-6, xb, c + 0.05, 1);
  dx_scene_body *bot = fx_wall(s, xa, -c - 0.05, xb, -c - 1e-6, 2);
  top->motion = bot->motion = DX_MOTION_VELOCITY;
  top->vel[1] = -0.01;
  bot->vel[1] = 0.01;
  return s;
}

static bool wall_contact(const dx_world *w, int32_t k) {
  for (size_t c = 0; c < w->c.count; c++) {
    int32_t o = w->c.i[c] == k ? w->c.j[c] : (w->c.j[c] == k ? w->c.i[c] : -1);
    if (o >= 0 && (w->p.flags[o] & DX_PF_KINEMATIC) && w->c.area[c] > 0) return true;
  }
  return false;
}

/* Steps until the first break (or max steps); returns the steps done. */
static int64_t run_to_break(dx_world *w, int64_t max) {
  int64_t n = 0;
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  while (n < max && c->breaks == 0) {
    if (!fx_step(w, 10)) break;
    n += 10;
  }
  return n;
}

DX_TEST(diametral_squeeze_cracks_and_splits_near_loaded_diameter) {
  dx_scene *s = squeeze_scene(0, 1);
  dx_world *w = fx_world(s);
  int32_t disc = 0;
  double A0 = w->p.area[disc], R = 0.05;
  totals t0 = totals_of(w);
  int64_t n = run_to_break(w, 20000);
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  printf("  broke after %lld steps (dt %.3g s), %lld solves, %lld factorizations, %lld "
         "initiations, %lld growths, top wall force %.4g N\n",
         (long long)n, w->dt, (long long)c->solves, (long long)c->factorizations,
         (long long)c->initiations, (long long)c->growths, w->groups[0].force[1]);
  DX_EXPECT_INT(c->breaks, 1);
  DX_EXPECT(c->initiations >= 1);
  DX_EXPECT_INT(w->p.count, 4);
  int32_t fb = 3; /* appended after the two walls */
  DX_EXPECT(w->p.flags[disc] & DX_PF_FRAGMENT);
  DX_EXPECT(w->p.flags[fb] & DX_PF_FRAGMENT);
  /* the split follows the loaded (vertical) diameter: two near-halves
   * whose centroids sit about 4R/(3 pi) left and right of the axis */
  double xs[2] = {w->p.x[disc], w->p.x[fb]}, as[2] = {w->p.area[disc], w->p.area[fb]};
  for (int f = 0; f < 2; f++) {
    DX_EXPECT_NEAR(as[f] / A0, 0.5, 0.1);
    DX_EXPECT_NEAR(fabs(xs[f]), 4 * R / (3 * M_PI), 0.4 * 4 * R / (3 * M_PI));
  }
  DX_EXPECT(xs[0] * xs[1] < 0);
  /* conservation at the break (audited by the split) and of mass overall */
  DX_EXPECT(c->max_conservation_error <= 1e-12);
  DX_EXPECT_REL(totals_of(w).m, t0.m, 1e-12);
  double cr, br;
  int64_t nf;
  dx_breakage_stats(fx_sim_of(w)->bk, w, &cr, &br, &nf);
  DX_EXPECT_NEAR(cr, 100, 1e-12);
  DX_EXPECT_NEAR(br, 100, 1e-12);
  DX_EXPECT_INT(nf, 2);
  /* dt follows the lighter fragments: sqrt(m/k) smaller by about sqrt 2 */
  DX_EXPECT_REL(w->dt, s->dt_safety * sqrt(fmin(w->p.mass[disc], w->p.mass[fb]) / 1e10), 1e-12);
  /* the break happened against the walls: both fragments touch them at
   * once, and the next steps stay finite */
  DX_EXPECT(fx_step(w, 1));
  DX_EXPECT(wall_contact(w, disc) && wall_contact(w, fb));
  DX_EXPECT(fx_step(w, 200));
  for (size_t k = 0; k < w->p.count; k++) DX_EXPECT(isfinite(w->p.x[k]) && isfinite(w->p.vy[k]));
  /* the fragments do not interpenetrate beyond rounding after the break */
  double L, Aab = overlap_area(w, disc, fb, &L);
  DX_EXPECT(Aab <= 1e-3 * A0);
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(breakage_off_allocates_nothing_and_leaves_the_state_alone) {
  uint64_t h[2];
  for (int on = 0; on < 2; on++) {
    dx_scene *s = squeeze_scene(0, 2);
    s->breakage.enabled = on;
    /* on: a material that cannot fail, so the stage runs and changes nothing */
    s->materials[0].sigma_ci = 1e15, s->materials[0].k_ic = 1e15;
    dx_world *w = fx_world(s);
    if (!on) {
      DX_EXPECT(fx_sim_of(w)->bk == NULL);
      DX_EXPECT(dx_breakage_counters_get(fx_sim_of(w)->bk) == NULL);
      double cr = 1, br = 1;
      int64_t nf = 1;
      dx_breakage_stats(fx_sim_of(w)->bk, w, &cr, &br, &nf);
      DX_EXPECT(cr == 0 && br == 0 && nf == 0);
      for (size_t k = 0; k < w->p.count; k++) DX_EXPECT(!(w->p.flags[k] & DX_PF_BREAKABLE));
    }
    fx_step(w, 400);
    if (on) {
      DX_EXPECT(fx_sim_of(w)->bk != NULL);
      DX_EXPECT(dx_breakage_counters_get(fx_sim_of(w)->bk)->checks > 0);
      DX_EXPECT_INT(dx_breakage_counters_get(fx_sim_of(w)->bk)->initiations, 0);
    }
    h[on] = dx_world_hash(w);
    fx_destroy(w);
    fx_scene_free(s);
  }
  DX_EXPECT(h[0] == h[1]);
}

/* A tip stops where its increment crosses a crack (a crack face is a free
 * surface): on another crack it ends at the crossing and is no tip; on its
 * own earlier path it is held halfway to the crossing, still a tip, and may
 * not grow (closing the loop would cut off an island).  A hook whose last
 * segment runs back across its first (either end), the same hook stopping
 * short (nothing to cut), the same path as two cracks (the other crack). */
/* Table 3's rock and the options of a body with elements of h (m). */
static void table3_body_setup(dx_xfem_material *m, dx_xfem_options *o, double h) {
  *m = (dx_xfem_material){.E = 20e9, .nu = 0.2, .K_IC = 0.2e6, .sigma_ci = 30e6, .m_i = 25,
                          .thickness = 1};
  dx_xfem_options_default(o);
  o->h = h;
}

DX_TEST(a_tip_stops_on_its_own_crack_and_on_another) {
  double x[4] = {-0.1, 0.1, 0.1, -0.1}, y[4] = {-0.1, -0.1, 0.1, 0.1};
  dx_xfem_material m;
  dx_xfem_options o;
  table3_body_setup(&m, &o, 0.04);
  dx_error e = {0};
  for (int variant = 0; variant < 4; variant++) {
    dx_xfem_body *b = NULL;
    DX_EXPECT(dx_xfem_body_create(x, y, 4, &m, &o, &b, &e) == DX_OK);
    /* the hook: right, up, left, then down across its first segment at (0, 0)
     * (variant 1 stops 1 cm above it; variant 2 has the tip at vertex 0, the
     * path reversed; variant 3 has the first segment as a second crack) */
    double hx[5] = {-0.05, 0.05, 0.05, 0.0, 0.0}, hy[5] = {0.0, 0.0, 0.03, 0.03, -0.02};
    if (variant == 1) hy[4] = 0.01;
    if (variant == 2)
      for (int i = 0; i < 2; i++) {
        double t = hx[i]; hx[i] = hx[4 - i]; hx[4 - i] = t;
        t = hy[i]; hy[i] = hy[4 - i]; hy[4 - i] = t;
      }
    int ci = 0, end = variant == 2 ? 0 : 1;
    if (variant == 3) {
      DX_EXPECT(dx_xfem_body_add_crack(b, hx, hy, 2, &e) == DX_OK);
      DX_EXPECT(dx_xfem_body_add_crack(b, hx + 1, hy + 1, 4, &e) == DX_OK);
      ci = 1;
    } else {
      DX_EXPECT(dx_xfem_body_add_crack(b, hx, hy, 5, &e) == DX_OK);
    }
    dx_xfem_crack *k = &b->cracks[ci];
    int a = end ? k->n - 1 : 0;
    DX_EXPECT(k->tip[end]);
    bool cut = dx_breakage_clip_at_crossing(b, ci, end);
    printf("  variant %d: cut %d, tip end at (%.4f, %.4f), still a tip %d, held %d\n", variant,
           cut, k->x[a], k->y[a], k->tip[end], k->held[end]);
    if (variant == 1) {
      DX_EXPECT(!cut);
      DX_EXPECT(k->tip[end] && !k->held[end]);
      DX_EXPECT_NEAR(k->y[a], 0.01, 1e-15);
    } else if (variant == 3) {
      DX_EXPECT(cut);
      DX_EXPECT(!k->tip[end] && !k->held[end]);
      DX_EXPECT_NEAR(k->x[a], 0.0, 1e-12);
      DX_EXPECT_NEAR(k->y[a], 0.0, 1e-12);
    } else {
      DX_EXPECT(cut);
      DX_EXPECT(k->tip[end] && k->held[end]);
      DX_EXPECT_NEAR(k->x[a], 0.0, 1e-12);
      DX_EXPECT_NEAR(k->y[a], 0.015, 1e-12);
      /* held: a growth step with K_eq far above K_IC leaves it where it is */
      dx_xfem_tip t = {.crack = ci, .end = end, .x = k->x[a], .y = k->y[a], .K_eq = 10 * m.K_IC,
                       .angle = 0, .dir = -M_PI / 2};
      int grown = -1, n0 = k->n;
      DX_EXPECT(dx_xfem_grow(b, &t, 1, 1.0, &grown, &e) == DX_OK);
      DX_EXPECT_INT(grown, 0);
      DX_EXPECT_INT(k->n, n0);
    }
    dx_xfem_body_destroy(b);
  }
}

DX_TEST(screen_skips_only_unloaded_particles) {
  /* an unloaded body has zero stress: the screen's skip is exact */
  double x[4] = {-0.05, 0.05, 0.05, -0.05}, y[4] = {-0.05, -0.05, 0.05, 0.05};
  dx_xfem_material m;
  dx_xfem_options o;
  table3_body_setup(&m, &o, 0.02);
  dx_xfem_body *b = NULL;
  dx_xfem_worker *wk = NULL;
  dx_error e = {0};
  DX_EXPECT(dx_xfem_worker_create(&wk, &e) == DX_OK);
  DX_EXPECT(dx_xfem_body_create(x, y, 4, &m, &o, &b, &e) == DX_OK);
  dx_xfem_body_free(b, -1, -1);
  DX_EXPECT(dx_xfem_solve(wk, b, &e) == DX_OK);
  dx_xfem_hb_point hp;
  DX_EXPECT(dx_xfem_hb_worst(b, 0, &hp, &e) == DX_OK);
  DX_EXPECT_NEAR(hp.ratio, 0, 1e-300);
  dx_xfem_body_destroy(b);
  dx_xfem_worker_destroy(wk);
  /* in a world: a free particle far from the walls is screened, the
   * loaded disc is solved */
  dx_scene *s = squeeze_scene(0, 1);
  fx_ngon(s, 6, 0.03, 1.0, 0.5, 0);
  dx_world *w = fx_world(s);
  fx_step(w, 100);
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  DX_EXPECT(c->screened >= 1);
  DX_EXPECT(c->checks >= 1);
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(same_hash_with_one_and_two_threads) {
  uint64_t h[2];
  int64_t breaks[2], solves[2];
  for (int t = 0; t < 2; t++) {
    omp_set_num_threads(t + 1);
    dx_scene *s = squeeze_scene(0, 3);
    s->threads = t + 1;
    /* the discs (0.099 m) break, their halves (0.07 m) do not */
    s->breakage.min_size = 0.08;
    dx_world *w = fx_world(s);
    fx_step(w, 1500);
    const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
    h[t] = dx_world_hash(w);
    breaks[t] = c->breaks, solves[t] = c->solves;
    fx_destroy(w);
    fx_scene_free(s);
  }
  omp_set_num_threads(2);
  printf("  breaks %lld / %lld, solves %lld / %lld\n", (long long)breaks[0], (long long)breaks[1],
         (long long)solves[0], (long long)solves[1]);
  DX_EXPECT(breaks[0] >= 2);
  DX_EXPECT_INT(breaks[0], breaks[1]);
  DX_EXPECT_INT(solves[0], solves[1]);
  DX_EXPECT(h[0] == h[1]);
}

/* ---- hard cases ------------------------------------------------------------- */

DX_TEST(hard_many_contacts_at_once) {
  /* an octagon pressed by eight wall blocks moving in along the normals
   * of its edges */
  dx_scene *s = break_scene();
  const double R = 0.05, c = R * cos(M_PI / 8);
  fx_ngon(s, 8, R, 0, 0, M_PI / 8);
  for (int e = 0; e < 8; e++) {
    double a = M_PI / 4 * e + M_PI / 4, nx = cos(a), ny = sin(a), tx = -ny, ty = nx;
    dx_scene_body *b = &s->bodies[s->nbodies++];
    memset(b, 0, sizeof *b);
    b->nverts = 4;
    /* counter-clockwise in the right-handed (n, t) frame */
    double u[4] = {c + 1e-6, c + 1e-6, c + 0.03, c + 0.03}, v[4] = {0.01, -0.01, -0.01, 0.01};
    for (int q = 0; q < 4; q++) {
      b->vx[q] = u[q] * nx + v[q] * tx;
      b->vy[q] = u[q] * ny + v[q] * ty;
    }
    b->kinematic = true;
    b->motion = DX_MOTION_VELOCITY;
    b->group = (uint32_t)(e + 1);
    b->vel[0] = -0.01 * nx, b->vel[1] = -0.01 * ny;
  }
  dx_world *w = fx_world(s);
  totals t0 = totals_of(w);
  /* phase 1: equal all-round compression; Hoek-Brown is never met away
   * from the contacts (sigma_1 = sigma_3 lies inside the envelope) */
  fx_step(w, 1000);
  const dx_breakage_counters *k = dx_breakage_counters_get(fx_sim_of(w)->bk);
  DX_EXPECT_INT(k->max_loads, 8);
  DX_EXPECT(k->checks > 0);
  DX_EXPECT_INT(k->initiations, 0);
  /* phase 2: the six oblique and side blocks stop, the top and bottom
   * ones go on: a diametral load under lateral confinement */
  for (int g = 0; g < 8; g++)
    if (g != 1 && g != 5) w->groups[g].vel[0] = w->groups[g].vel[1] = 0;
  run_to_break(w, 6000);
  printf("  max loads %d, checks %lld, initiations %lld, breaks %lld, top force %.4g N\n",
         k->max_loads, (long long)k->checks, (long long)k->initiations, (long long)k->breaks,
         w->groups[1].force[1]);
  DX_EXPECT_INT(k->max_loads, 8);
  DX_EXPECT(k->initiations >= 1);
  DX_EXPECT(k->max_conservation_error <= 1e-12);
  DX_EXPECT(fx_step(w, 100));
  for (size_t q = 0; q < w->p.count; q++) DX_EXPECT(isfinite(w->p.x[q]) && isfinite(w->p.omega[q]));
  DX_EXPECT_REL(totals_of(w).m, t0.m, 1e-12);
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(hard_crack_through_a_contact_point) {
  /* the disc squeezed below its cracking load, a crack preset from the
   * bottom edge along the loaded diameter, through the bottom contact
   * point, to the centre.  The problem is symmetric about the crack, so
   * K_II must vanish: the contact force must press both faces */
  dx_scene *s = squeeze_scene(0, 1);
  s->breakage.interval = INT64_MAX / 2; /* checks by hand */
  dx_world *w = fx_world(s);
  int64_t n = 0;
  while (n < 20000 && w->groups[0].force[1] < 1.0e5) fx_step(w, 10), n += 10;
  double cpx = NAN, cpy = NAN;
  for (size_t c = 0; c < w->c.count; c++)
    if (w->c.i[c] == 0 && w->c.j[c] == 2 && w->c.area[c] > 0) cpx = w->c.px[c], cpy = w->c.py[c];
  DX_EXPECT(isfinite(cpx));
  double th = w->p.theta[0], dx = cpx - w->p.x[0], dy = cpy - w->p.y[0];
  double bx = cos(th) * dx + sin(th) * dy, by = -sin(th) * dx + cos(th) * dy;
  dx_error e = {0};
  dx_xfem_body *b = dx_breakage_body(fx_sim_of(w)->bk, w, 0, &e);
  DX_EXPECT(b != NULL);
  double kx[2] = {bx, bx}, ky[2] = {by - 0.01, 0.001};
  DX_EXPECT(dx_xfem_body_add_crack(b, kx, ky, 2, &e) == DX_OK);
  dx_xfem_worker *wk = NULL;
  DX_EXPECT(dx_xfem_worker_create(&wk, &e) == DX_OK);
  int nl = 0;
  DX_EXPECT(dx_breakage_set_loads(w, 0, b, &nl, &e) == DX_OK);
  DX_EXPECT_INT(nl, 2);
  /* each contact is spread over the disc's boundary inside the wall,
   * symmetric about the crack line x = bx; no load point lies on the
   * crack (a point within h/20 of it would be split into a pair, one on
   * each face) */
  int left = 0, right = 0, near = 0;
  for (int i = 0; i < b->npl; i++) {
    if (b->pl[i].y > 0) continue;
    left += b->pl[i].x < bx, right += b->pl[i].x > bx;
    near += fabs(b->pl[i].x - bx) < 0.01 * b->opt.h;
  }
  DX_EXPECT_INT(left, right);
  DX_EXPECT(left >= 2);
  DX_EXPECT(near % 2 == 0);
  DX_EXPECT(dx_xfem_solve(wk, b, &e) == DX_OK);
  dx_xfem_tip t[2];
  DX_EXPECT_INT(dx_xfem_sif(b, t, 2), 1);
  printf("  force %.4g N: K_I %.4g, K_II %.4g Pa m^0.5\n", w->groups[0].force[1], t[0].K_I, t[0].K_II);
  DX_EXPECT(isfinite(t[0].K_I) && fabs(t[0].K_I) > 1e4);
  DX_EXPECT(fabs(t[0].K_II) < 1e-3 * fabs(t[0].K_I));
  /* made to differ: the whole bottom force at the contact point, on one
   * face, opens the crack in shear */
  dx_xfem_pload top[DX_BREAK_MAX_LUMP];
  int ntop = 0;
  double F = 0, Ftop = 0;
  for (int i = 0; i < b->npl; i++) {
    F += b->pl[i].fy;
    if (b->pl[i].y > 0 && ntop < DX_BREAK_MAX_LUMP) top[ntop++] = b->pl[i], Ftop += b->pl[i].fy;
  }
  dx_xfem_body_clear_forces(b);
  for (int i = 0; i < ntop; i++) dx_xfem_body_point_load(b, top[i].x, top[i].y, top[i].fx, top[i].fy, &e);
  dx_xfem_body_point_load(b, bx, by, 0, F - Ftop, &e);
  DX_EXPECT(dx_xfem_solve(wk, b, &e) == DX_OK);
  dx_xfem_sif(b, t, 2);
  DX_EXPECT(fabs(t[0].K_II) > 1e-2 * fabs(t[0].K_I));
  dx_xfem_worker_destroy(wk);
  /* the stage handles it: no error, finite state, mass kept */
  totals t0 = totals_of(w);
  for (int k = 0; k < 5; k++) stage(w), fx_step(w, 10);
  for (size_t q = 0; q < w->p.count; q++) DX_EXPECT(isfinite(w->p.x[q]) && isfinite(w->p.vx[q]));
  DX_EXPECT_REL(totals_of(w).m, t0.m, 1e-12);
  DX_EXPECT(dx_breakage_counters_get(fx_sim_of(w)->bk)->max_conservation_error <= 1e-12);
  fx_destroy(w);
  fx_scene_free(s);
}

/* A 10 cm square particle at the origin, breakage on, no walls. */
static dx_world *square_world(dx_scene **sp, double min_size) {
  dx_scene *s = break_scene();
  s->breakage.min_size = min_size;
  fx_rect(s, -0.05, -0.05, 0.05, 0.05);
  *sp = s;
  return fx_world(s);
}

DX_TEST(hard_two_cracks_meeting) {
  dx_scene *s;
  dx_world *w = square_world(&s, 0);
  dx_error e = {0};
  dx_xfem_body *b = dx_breakage_body(fx_sim_of(w)->bk, w, 0, &e);
  /* crack B from the top edge down past the junction to a tip; crack A
   * from the left edge to a point on B */
  double Bx[2] = {0, 0}, By[2] = {0.06, -0.02}, Ax[2] = {-0.06, 0}, Ay[2] = {0.01, 0.01};
  DX_EXPECT(dx_xfem_body_add_crack(b, Bx, By, 2, &e) == DX_OK);
  DX_EXPECT(dx_xfem_body_add_crack(b, Ax, Ay, 2, &e) == DX_OK);
  double p0[2], p1[2];
  /* while A's end is a tip, nothing separates */
  DX_EXPECT(!dx_breakage_through_chord(b, p0, p1));
  b->cracks[1].tip[1] = false; /* A's end stops on B (as a crossing does in growth) */
  b->enr_valid = false;
  DX_EXPECT(dx_breakage_through_chord(b, p0, p1));
  DX_EXPECT_NEAR(p0[0], -0.05, 1e-12);
  DX_EXPECT_NEAR(p0[1], 0.01, 1e-12);
  DX_EXPECT_NEAR(p1[0], 0, 1e-12);
  DX_EXPECT_NEAR(p1[1], 0.05, 1e-12);
  /* the path (-0.05, 0.01)-(0, 0.01)-(0, 0.05) cuts off the corner
   * rectangle of 0.05 x 0.04 = 0.002 m^2; the entry-exit chord would cut
   * the triangle of half that, putting 0.001 m^2 on the wrong side.  The
   * stage cuts along the chord closest to the path: a piece nearer the
   * rectangle's area (dx_split_best_chord; the value is checked in
   * best_chord_puts_least_area_on_the_wrong_side) */
  w->p.vx[0] = 0.3, w->p.omega[0] = 2;
  totals t0 = totals_of(w);
  stage(w);
  DX_EXPECT_INT(w->p.count, 2);
  double small = fmin(w->p.area[0], w->p.area[1]);
  DX_EXPECT(fabs(small - 0.002) < 0.5 * 0.001);
  DX_EXPECT_REL(w->p.area[0] + w->p.area[1], 0.01, 1e-12);
  totals t1 = totals_of(w);
  DX_EXPECT_REL(t1.m, t0.m, 1e-12);
  DX_EXPECT_REL(t1.px, t0.px, 1e-12);
  DX_EXPECT_REL(t1.L, t0.L, 1e-12);
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(hard_fragments_at_the_minimum_size) {
  /* a preset through crack halves the square: fragments of 0.005 m^2,
   * equivalent diameter 2 sqrt(0.005 / pi) = 0.0798 m */
  double dfrag = 2 * sqrt(0.005 / M_PI);
  for (int above = 0; above < 2; above++) {
    dx_scene *s;
    dx_world *w = square_world(&s, above ? dfrag * (1 - 1e-6) : dfrag * (1 + 1e-6));
    dx_error e = {0};
    dx_xfem_body *b = dx_breakage_body(fx_sim_of(w)->bk, w, 0, &e);
    double kx[3] = {0, 0, 0}, ky[3] = {-0.06, 0, 0.06};
    DX_EXPECT(dx_xfem_body_add_crack(b, kx, ky, 3, &e) == DX_OK);
    stage(w);
    DX_EXPECT_INT(w->p.count, 2);
    for (int f = 0; f < 2; f++) {
      DX_EXPECT_REL(w->p.area[f], 0.005, 1e-12);
      DX_EXPECT_INT((w->p.flags[f] & DX_PF_BREAKABLE) != 0, above);
      DX_EXPECT_INT(w->p.crack[f] >= 0, above);
      DX_EXPECT_INT(dx_breakage_body(fx_sim_of(w)->bk, w, f, &e) != NULL, above);
    }
    /* an unbreakable fragment is never checked again */
    int64_t checks = dx_breakage_counters_get(fx_sim_of(w)->bk)->checks + dx_breakage_counters_get(fx_sim_of(w)->bk)->screened;
    stage(w);
    int64_t after = dx_breakage_counters_get(fx_sim_of(w)->bk)->checks + dx_breakage_counters_get(fx_sim_of(w)->bk)->screened;
    DX_EXPECT_INT(after - checks, above ? 2 : 0);
    fx_destroy(w);
    fx_scene_free(s);
  }
}

DX_TEST(hard_refused_sliver_is_counted) {
  dx_scene *s;
  dx_world *w = square_world(&s, 0);
  dx_error e = {0};
  dx_xfem_body *b = dx_breakage_body(fx_sim_of(w)->bk, w, 0, &e);
  /* a corner cut of 5 mm legs: 1.25e-5 m^2, 0.125 % of the square */
  double kx[3] = {-0.046, -0.0485, -0.051}, ky[3] = {0.051, 0.0485, 0.046};
  DX_EXPECT(dx_xfem_body_add_crack(b, kx, ky, 3, &e) == DX_OK);
  double m0 = totals_of(w).m;
  stage(w);
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  DX_EXPECT_INT(c->refused, 1);
  DX_EXPECT_INT(c->breaks, 0);
  DX_EXPECT_INT(w->p.count, 1);
  DX_EXPECT(totals_of(w).m == m0);
  DX_EXPECT(w->p.flags[0] & DX_PF_CRACKED);
  DX_EXPECT(!(w->p.flags[0] & DX_PF_BREAKABLE));
  /* counted once, not at every later check */
  stage(w);
  DX_EXPECT_INT(c->refused, 1);
  /* the crack stays listed for the VTK writer, in world coordinates */
  dx_crack_lines l;
  DX_EXPECT(dx_breakage_crack_lines(fx_sim_of(w)->bk, w, &l, &e) == DX_OK);
  DX_EXPECT_INT(l.nlines, 1);
  if (l.nlines == 1) {
    DX_EXPECT_INT(l.offset[1], 3);
    /* clipped to the boundary, still on the line y = x + 0.097 */
    DX_EXPECT_NEAR(l.y[0] - l.x[0], 0.097, 1e-9);
    DX_EXPECT_NEAR(l.y[2] - l.x[2], 0.097, 1e-9);
  }
  double cr, br;
  int64_t nf;
  dx_breakage_stats(fx_sim_of(w)->bk, w, &cr, &br, &nf);
  DX_EXPECT_NEAR(cr, 100, 1e-12);
  /* the crack ran through: broken in Br %, though the particle stays whole */
  DX_EXPECT_NEAR(br, 100, 1e-12);
  DX_EXPECT_INT(c->refused_sliver, 1);
  dx_crack_lines_free(&l);
  fx_destroy(w);
  fx_scene_free(s);
}

/* ---- contact loads on the boundary (dx_breakage_lump) --------------------- */

/* Signed distance of (x, y) to the boundary of a convex ccw polygon (< 0 inside). */
static double poly_sdist(const double *x, const double *y, int n, double px, double py) {
  double out = -INFINITY;
  for (int e = 0; e < n; e++) {
    int f = (e + 1) % n;
    double ex = x[f] - x[e], ey = y[f] - y[e], l = hypot(ex, ey);
    out = fmax(out, (ex * (y[e] - py) - ey * (x[e] - px)) / l);
  }
  return out;
}

DX_TEST(lumped_contact_load_keeps_resultant_and_moment) {
  /* random convex pairs overlapping, the force at the overlap centroid
   * along the contact normal with friction: the lumped loads lie on P's
   * boundary inside Q and have P's contact force and its moment (about
   * P's centroid) to 1e-12 */
  uint64_t seed = 4242;
  int cases = 0, spread = 0;
  double worst_f = 0, worst_m = 0, untilted_m = 0;
  for (int it = 0; it < 400; it++) {
    double px[DX_MAX_VERTS], py[DX_MAX_VERTS], qx[DX_MAX_VERTS], qy[DX_MAX_VERTS];
    int n = random_convex(&seed, px, py), m = random_convex(&seed, qx, qy);
    double a, cx, cy, J;
    dx_polygon_props(px, py, n, &a, &cx, &cy, &J);
    for (int v = 0; v < n; v++) px[v] -= cx, py[v] -= cy;
    /* Q shifted so that the pair overlaps by a fraction of its size */
    double rp = 0, rq = 0;
    for (int v = 0; v < n; v++) rp = fmax(rp, hypot(px[v], py[v]));
    for (int v = 0; v < m; v++) rq = fmax(rq, hypot(qx[v], qy[v]));
    double ang = 2 * M_PI * rnd(&seed), d = (0.4 + 0.6 * rnd(&seed)) * (rp + rq);
    for (int v = 0; v < m; v++) qx[v] += d * cos(ang), qy[v] += d * sin(ang);
    double xs[2 * DX_MAX_VERTS], ys[2 * DX_MAX_VERTS];
    memcpy(xs, px, n * sizeof *px), memcpy(ys, py, n * sizeof *py);
    memcpy(xs + n, qx, m * sizeof *qx), memcpy(ys + n, qy, m * sizeof *qy);
    int32_t beg[2] = {0, n}, cnt[2] = {n, m}, i0 = 0, j0 = 1;
    dx_polys polys = {xs, ys, beg, cnt};
    double A = 0, ocx, ocy, L = 0, nx, ny;
    dx_overlap ov = {&A, &ocx, &ocy, NULL, NULL, NULL, NULL, &L, &nx, &ny};
    dx_narrow_ref(&polys, &i0, &j0, 1, &ov);
    if (!(A > 0)) continue;
    cases++;
    /* force on P: -n (away from Q) plus a tangential part up to 0.6 of it */
    double fn = 1e6 * (0.5 + rnd(&seed)), ft = 0.6 * fn * (2 * rnd(&seed) - 1);
    double fx = -fn * nx - ft * ny, fy = -fn * ny + ft * nx;
    double lx[DX_BREAK_MAX_LUMP], ly[DX_BREAK_MAX_LUMP], lw[DX_BREAK_MAX_LUMP];
    double h = 0.1 * rp;
    int nl = dx_breakage_lump(px, py, n, qx, qy, m, ocx, ocy, fx, fy, h, lx, ly, lw);
    DX_EXPECT(nl >= 1 && nl <= DX_BREAK_MAX_LUMP);
    spread += nl > 1;
    double sw = 0, rx = 0, ry = 0, mo = 0, mo0 = 0, w0 = 0;
    for (int i = 0; i < nl; i++) {
      DX_EXPECT(lw[i] >= 0);
      DX_EXPECT(fabs(poly_sdist(px, py, n, lx[i], ly[i])) < 1e-12);
      if (nl > 1) DX_EXPECT(poly_sdist(qx, qy, m, lx[i], ly[i]) < 1e-12);
      sw += lw[i];
      rx += lw[i] * fx, ry += lw[i] * fy;
      mo += lw[i] * (lx[i] * fy - ly[i] * fx);
    }
    /* the same points with equal weights: the moment the tilt corrects */
    for (int i = 0; i < nl; i++) w0 += 1.0 / nl, mo0 += (lx[i] * fy - ly[i] * fx) / nl;
    double M = ocx * fy - ocy * fx, f = hypot(fx, fy), R = 0;
    for (int v = 0; v < n; v++) R = fmax(R, hypot(px[v], py[v]));
    DX_EXPECT_NEAR(sw, 1, 1e-12);
    worst_f = fmax(worst_f, hypot(rx - fx, ry - fy) / f);
    worst_m = fmax(worst_m, fabs(mo - M) / (f * R));
    if (nl > 2) untilted_m = fmax(untilted_m, fabs(mo0 - M) / (f * R));
  }
  printf("  %d overlapping pairs, %d spread over several points; worst resultant error %.2g, "
         "moment error %.2g (equal weights: %.2g)\n", cases, spread, worst_f, worst_m, untilted_m);
  DX_EXPECT(cases > 100);
  DX_EXPECT(spread > cases / 2);
  DX_EXPECT(worst_f <= 1e-12);
  DX_EXPECT(worst_m <= 1e-12);
  /* made to differ: equal weights on the same points miss the moment */
  DX_EXPECT(untilted_m > 1e-3);
}

/* A 32-gon disc (R = 5 cm, an edge centred at the top and bottom) pressed
 * by two fixed walls that overlap it by `depth` (m) each: one step gives
 * the contact forces (walls do not move, the disc barely does). */
static dx_world *pressed_disc(dx_scene **sp, double depth) {
  dx_scene *s = break_scene();
  s->materials[0].kn = s->materials[0].ks = 2e7;
  s->overlap_tol = 1; /* the overlap is the load */
  s->breakage.interval = INT64_MAX / 2;
  s->breakage.mesh_size = 0.05;
  const double R = 0.05, c = R * cos(M_PI / 32);
  fx_ngon(s, 32, R, 0, 0, M_PI / 32);
  fx_wall(s, -0.1, c - depth, 0.1, c + 0.05, 1);
  fx_wall(s, -0.1, -c - 0.05, 0.1, -c + depth, 2);
  *sp = s;
  dx_world *w = fx_world(s);
  fx_step(w, 1);
  return w;
}

/* Largest principal tension (Pa) over the integration points of b farther
 * than r from every point load. */
static double max_tension_away(const dx_xfem_body *b, double r) {
  double best = -INFINITY;
  for (int e = 0; e < b->mesh->ne; e++)
    for (int g = b->gp_ptr[e]; g < b->gp_ptr[e + 1]; g++) {
      const dx_xfem_gp *p = &b->gp[g];
      bool near = false;
      for (int i = 0; i < b->npl && !near; i++) near = hypot(p->x - b->pl[i].x, p->y - b->pl[i].y) < r;
      if (near) continue;
      double sig[3], smax, smin, ang;
      dx_xfem_stress_at(b, e, p->x, p->y, sig);
      dx_xfem_principal(sig, &smax, &smin, &ang);
      best = fmax(best, smax);
    }
  return best;
}

DX_TEST(boundary_contact_loads_give_the_brazilian_centre_stress) {
  /* overlaps of 3 % of the diameter on each side (Table 3 stiffness sees
   * 7 % on average): F = kn A/L ~ 6e4 N per wall */
  dx_scene *s;
  dx_world *w = pressed_disc(&s, 0.003);
  dx_error e = {0};
  dx_xfem_body *b = dx_breakage_body(fx_sim_of(w)->bk, w, 0, &e);
  dx_xfem_worker *wk = NULL;
  DX_EXPECT(dx_xfem_worker_create(&wk, &e) == DX_OK);
  int nl = 0;
  DX_EXPECT(dx_breakage_set_loads(w, 0, b, &nl, &e) == DX_OK);
  DX_EXPECT_INT(nl, 2);
  /* the loads carry the two contact forces: resultant and moment (the
   * disc did not turn; body frame = world frame up to its tiny motion) */
  double F = 0, rx = 0, ry = 0, mo = 0, cfx = 0, cfy = 0, cm = 0;
  for (size_t c = 0; c < w->c.count; c++) {
    if (!(w->c.area[c] > 0)) continue;
    double sg = w->c.j[c] == 0 ? 1 : -1;
    F = fmax(F, w->c.fn[c]);
    cfx += sg * dx_contact_fx(&w->c, c), cfy += sg * dx_contact_fy(&w->c, c);
    cm += (w->c.px[c] - w->x_ref[0]) * sg * dx_contact_fy(&w->c, c) - (w->c.py[c] - w->y_ref[0]) * sg * dx_contact_fx(&w->c, c);
  }
  for (int i = 0; i < b->npl; i++) {
    rx += b->pl[i].fx, ry += b->pl[i].fy;
    mo += b->pl[i].x * b->pl[i].fy - b->pl[i].y * b->pl[i].fx;
    /* on the disc's boundary */
    DX_EXPECT(fabs(dx_xfem_poly_dist(b, b->pl[i].x, b->pl[i].y)) < 1e-12);
  }
  DX_EXPECT_NEAR(rx, cfx, 1e-12 * F);
  DX_EXPECT_NEAR(ry, cfy, 1e-12 * F);
  DX_EXPECT_NEAR(mo, cm, 1e-12 * F * 0.05);
  DX_EXPECT(dx_xfem_solve(wk, b, &e) == DX_OK);
  /* the Brazilian solution at the centre for a load spread over arcs of
   * 2 alpha (Hondros): sigma_x = 2F/(pi D t) (sin 2a - a)/a tension,
   * sigma_y = -2F/(pi D t) (sin 2a + a)/a; a from the contact chord
   * (2 R sin a), D between the loaded faces */
  double chord = 0;
  for (size_t c = 0; c < w->c.count; c++) chord = fmax(chord, w->c.chord[c]);
  double al = asin(0.5 * chord / 0.05);
  double D = 2 * 0.05 * cos(M_PI / 32), s0 = 2 * F / (M_PI * D * s->thickness);
  double st = s0 * (sin(2 * al) - al) / al, sc = s0 * (sin(2 * al) + al) / al;
  double bary[3], sig[3];
  int el = dx_xfem_mesh_locate(b->mesh, 1e-4, 1e-4, 1e-6, bary);
  DX_EXPECT(el >= 0);
  dx_xfem_stress_at(b, el, 1e-4, 1e-4, sig);
  double tb = max_tension_away(b, 0.2 * 0.05);
  /* where Hoek-Brown is worst with and without the stage's exclusion
   * around loads (max(1.5 h, 0.4 R)) */
  dx_xfem_hb_point h0, h1;
  DX_EXPECT(dx_xfem_hb_worst(b, 0, &h0, &e) == DX_OK);
  DX_EXPECT(dx_xfem_hb_worst(b, fmax(1.5 * b->opt.h, 0.4 * w->p.radius[0]), &h1, &e) == DX_OK);
  printf("  Hoek-Brown worst: no exclusion (%.4g, %.4g) ratio/F %.4g; stage exclusion (%.4g, %.4g) "
         "ratio/F %.4g per N\n", h0.x, h0.y, h0.ratio / F, h1.x, h1.y, h1.ratio / F);
  /* the same forces as interior point loads at the overlap centroids */
  dx_xfem_body_clear_forces(b);
  for (size_t c = 0; c < w->c.count; c++) {
    if (!(w->c.area[c] > 0)) continue;
    double sg = w->c.j[c] == 0 ? 1 : -1;
    DX_EXPECT(dx_xfem_body_point_load(b, w->c.px[c] - w->x_ref[0], w->c.py[c] - w->y_ref[0],
                                      sg * dx_contact_fx(&w->c, c), sg * dx_contact_fy(&w->c, c), &e) == DX_OK);
  }
  DX_EXPECT(dx_xfem_solve(wk, b, &e) == DX_OK);
  double ti = max_tension_away(b, 0.2 * 0.05), sigi[3];
  dx_xfem_hb_point hi;
  DX_EXPECT(dx_xfem_hb_worst(b, 0, &hi, &e) == DX_OK);
  double di = INFINITY;
  for (int i = 0; i < b->npl; i++) di = fmin(di, hypot(hi.x - b->pl[i].x, hi.y - b->pl[i].y));
  printf("  interior loads: Hoek-Brown worst without exclusion at (%.4g, %.4g), %.3g h from a "
         "load, ratio/F %.4g per N\n", hi.x, hi.y, di / b->opt.h, hi.ratio / F);
  dx_xfem_stress_at(b, el, 1e-4, 1e-4, sigi);
  printf("  F %.4g N, loaded arc %.1f deg; centre sigma_x %.4g / %.4g, sigma_y %.4g / %.4g "
         "(boundary loads / Hondros); interior loads: centre sigma_x %.4g; largest tension beyond "
         "R/5 of the loads: boundary %.4g, interior %.4g Pa\n", F, 2 * al * 180 / M_PI, sig[0], st,
         sig[1], -sc, sigi[0], tb, ti);
  DX_EXPECT_NEAR(sig[0], st, 0.08 * st);
  DX_EXPECT_NEAR(sig[1], -sc, 0.08 * sc);
  /* boundary loads: the centre's tension is the largest away from the
   * loads (Brazilian); interior loads put more tension behind them */
  DX_EXPECT(tb <= 1.1 * st);
  DX_EXPECT(ti > 1.3 * tb);
  dx_xfem_worker_destroy(wk);
  fx_destroy(w);
  fx_scene_free(s);
}

/* ---- a fragment born deep in a neighbour --------------------------------------- */

DX_TEST(deep_fragment_after_an_earlier_split_is_accepted_and_not_launched) {
  /* Found in the paper-size BE run with Table 3 stiffness: a 0.1 m fragment
   * was created wholly inside a neighbour, poked out through a corner,
   * where the chord L -> 0 makes kn A/L ~ 1e8 N, and left at 1000 m/s.  Such
   * splits were refused (DX_BREAK_MAX_DEPTH); now the fragment's contacts
   * hold the force they inherit beyond the parent's energy and release it
   * over DX_HOLD_RELEASE_STEPS.  Square A is split first (its contact
   * rebuild zeroes the stored areas: the hold must not need them), then
   * square B along a chord that leaves a strip wholly inside the wall
   * pressing B. */
  dx_scene *s = break_scene();
  s->materials[0].kn = s->materials[0].ks = 2e7;
  s->overlap_tol = 1;
  s->breakage.interval = INT64_MAX / 2;
  fx_rect(s, -0.05, -0.05, 0.05, 0.05);                   /* A */
  fx_rect(s, 0.95, -0.05, 1.05, 0.05);                    /* B */
  fx_wall(s, 1.03, -0.2, 1.3, 0.2, 1);                    /* presses B by 2 cm */
  dx_world *w = fx_world(s);
  fx_step(w, 1);
  (w->use_ref ? dx_transform_ref : dx_transform_fast)(&w->p, &w->v);
  dx_error e = {0};
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  bool done = false;
  double a0[2] = {0, -0.05}, a1[2] = {0, 0.05};
  DX_EXPECT(dx_breakage_split(fx_sim_of(w)->bk, w, 0, a0, a1, &done, &e) == DX_OK);
  DX_EXPECT(done);
  int32_t kB = 1, kwall = -1;
  for (size_t k = 0; k < w->p.count; k++) {
    if (w->p.id[k] == 1) kB = (int32_t)k;
    if (w->p.flags[k] & DX_PF_KINEMATIC) kwall = (int32_t)k;
  }
  /* B's force from the wall before: kn A / L with A = 0.02 x 0.1 m, L = 0.1 m */
  double Lb, Ab = overlap_area(w, kB, kwall, &Lb);
  double fb = 2e7 * Ab / Lb;
  DX_EXPECT_REL(fb, 2e7 * 0.02, 0.02); /* B moved in the first step */
  /* B's strip x in [0.035, 0.05] (body frame) lies wholly in the wall:
   * mean depth A/L = 0.015 m, 0.34 of its equivalent diameter 0.044 m */
  double b0[2] = {0.035, -0.05}, b1[2] = {0.035, 0.05};
  DX_EXPECT(dx_breakage_split(fx_sim_of(w)->bk, w, kB, b0, b1, &done, &e) == DX_OK);
  DX_EXPECT(done);
  DX_EXPECT_INT(c->refused, 0);
  DX_EXPECT_INT(c->refused_depth, 0);
  DX_EXPECT_INT(w->p.count, 5); /* A's two fragments, B's two, the wall */
  /* the two pieces of B start with at most the energy B had with the wall:
   * E_after = min(E_raw, E_before) (here the pieces' own law gives less,
   * 2480 J against 3920 J: nothing is held; the test
   * split_along_a_contact_holds_the_excess_energy has a case that holds) */
  double e_after = 0, e_raw = 0;
  for (size_t m = 0; m < w->c.count; m++) {
    if (w->c.i[m] != kwall && w->c.j[m] != kwall) continue;
    double L, A = overlap_area(w, w->c.i[m], w->c.j[m], &L);
    if (!(A > 0)) continue;
    double fel = w->c_kn[m] * A / L;
    e_raw += 0.5 * fel * fel / w->c_kn[m];
    e_after += 0.5 * (fel - w->c.hold[m]) * (fel - w->c.hold[m]) / w->c_kn[m];
  }
  double e_before = 0.5 * fb * fb / 2e7;
  printf("  wall contact energy of B: %.4g J before, %.4g after with the holds, %.4g without\n",
         e_before, e_after, e_raw);
  DX_EXPECT_REL(e_after, fmin(e_raw, e_before), 1e-9);
  /* and the run goes on: no particle moves by more than a small fraction
   * of its size per step (the launch moved 1.3 sizes in one step), through
   * the release and after it */
  double worst = 0;
  for (int n = 0; n < 2 * DX_HOLD_RELEASE_STEPS + 200; n++) {
    fx_step(w, 1);
    for (size_t k = 0; k < w->p.count; k++)
      if (!(w->p.flags[k] & DX_PF_KINEMATIC))
        worst = fmax(worst, hypot(w->p.vx[k], w->p.vy[k]) * w->dt / w->p.radius[k]);
  }
  printf("  largest step over bounding radius in %d steps after the splits: %.3g\n",
         2 * DX_HOLD_RELEASE_STEPS + 200, worst);
  DX_EXPECT(worst < 0.05);
  /* the holds are spent */
  for (size_t m = 0; m < w->c.count; m++) DX_EXPECT(w->c.hold[m] == 0.0);
  fx_destroy(w);
  fx_scene_free(s);
}

/* ---- the small breakable assembly (scenes/direct-shear-small-be.json) -------- */

#include "engine/sim/checkpoint.h"
#include "engine/protocol/protocol.h"

static dx_scene *be_scene(bool on, int threads) {
  char thr[32];
  snprintf(thr, sizeof thr, "threads=%d", threads);
  const char *ov[2] = {on ? "breakage.enabled=true" : "breakage.enabled=false", thr};
  dx_scene *s = NULL;
  dx_error e = {0};
  if (dx_scene_load("scenes/direct-shear-small-be.json", ov, 2, &s, &e) != DX_OK)
    dx_test_fail(__FILE__, __LINE__, "scene: %s", e.message);
  return s;
}

/* Deepest mean overlap depth A/L of particle k with any neighbour, over its
 * equivalent diameter (narrow phase reference on the current vertices). */
static double depth_ratio(const dx_world *w, int32_t k) {
  double worst = 0;
  for (size_t c = 0; c < w->c.count; c++) {
    if (w->c.i[c] != k && w->c.j[c] != k) continue;
    double L, A = overlap_area(w, w->c.i[c], w->c.j[c], &L);
    if (A > 0 && L > 0) worst = fmax(worst, A / L / (2 * sqrt(w->p.area[k] / M_PI)));
  }
  return worst;
}

typedef struct shear_seg {
  uint64_t hash;
  int64_t breaks, refused, initiations, checks, steps;
  double cr, br, worst_cons, worst_depth, parent_depth, worst_step;
  int nonfinite;
  size_t count;
} shear_seg;

/* Shears w for n protocol steps, auditing every break: conservation (the
 * split's own audit and the totals of the whole assembly, which change only
 * through the contact forces of the step), finiteness, and how deep the new
 * fragments sit in their neighbours. */
static void shear_steps(dx_world *w, int64_t n, shear_seg *r) {
  dx_error e = {0};
  dx_proto_info in;
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  int32_t max_id = 0;
  for (size_t k = 0; k < w->p.count; k++) max_id = w->p.id[k] > max_id ? w->p.id[k] : max_id;
  for (int64_t s = 0; s < n; s++) {
    int64_t b0 = c->breaks;
    if (dx_sim_step_once(fx_sim_of(w), &in, &e) != DX_OK) {
      dx_test_fail(__FILE__, __LINE__, "shear step: %s", e.message);
      return;
    }
    r->steps++;
    /* the launch a deep fragment suffered: step length over bounding radius */
    for (size_t k = 0; k < w->p.count; k++)
      if (!(w->p.flags[k] & DX_PF_KINEMATIC))
        r->worst_step = fmax(r->worst_step, hypot(w->p.vx[k], w->p.vy[k]) * w->dt / w->p.radius[k]);
    if (c->breaks == b0) continue;
    r->worst_cons = fmax(r->worst_cons, c->max_conservation_error);
    for (size_t k = 0; k < w->p.count; k++) {
      if (!isfinite(w->p.x[k] + w->p.y[k] + w->p.vx[k] + w->p.vy[k] + w->p.omega[k] + w->p.fx[k]))
        r->nonfinite++;
      if (w->p.id[k] > max_id) r->worst_depth = fmax(r->worst_depth, depth_ratio(w, (int32_t)k));
    }
    for (size_t k = 0; k < w->p.count; k++) max_id = w->p.id[k] > max_id ? w->p.id[k] : max_id;
    if (in.finished) break;
  }
  r->hash = dx_world_hash(w);
  r->breaks = c->breaks, r->refused = c->refused, r->initiations = c->initiations;
  r->checks = c->checks;
  r->count = w->p.count;
  int64_t nf;
  dx_breakage_stats(fx_sim_of(w)->bk, w, &r->cr, &r->br, &nf);
}

DX_TEST(small_breakable_shear) {
  /* the BD confined state (breakage off), as the BE test starts from it */
  dx_scene *sbd = be_scene(false, 2);
  dx_world *bd = fx_world(sbd);
  dx_error e = {0};
  dx_proto_info in;
  int64_t prep = 0;
  for (; prep < 3000000; prep++) {
    if (dx_sim_step_once(fx_sim_of(bd), &in, &e) != DX_OK) {
      dx_test_fail(__FILE__, __LINE__, "preparation: %s", e.message);
      break;
    }
    if (in.checkpoint_due) break;
  }
  char path[256], path2[256];
  snprintf(path, sizeof path, "/tmp/dx-break-small-%d.dxc", (int)getpid());
  snprintf(path2, sizeof path2, "/tmp/dx-break-small-mid-%d.dxc", (int)getpid());
  DX_EXPECT(dx_checkpoint_write(fx_sim_of(bd), path, &e) == DX_OK);
  printf("  confined after %lld steps, %zu particles\n", (long long)prep, bd->p.count);
  fx_destroy(bd);
  dx_scene_destroy(sbd);

  /* BE from the confined state, 2 threads and 1 thread */
  const int64_t N1 = 2500, N2 = 1000;
  shear_seg seg[2];
  memset(seg, 0, sizeof seg);
  uint64_t h_mid = 0;
  for (int t = 0; t < 2; t++) {
    int threads = 2 - t;
    omp_set_num_threads(threads);
    dx_scene *s = be_scene(true, threads);
    dx_world *w = fx_world(s);
    DX_EXPECT(dx_checkpoint_read(fx_sim_of(w), path, &e) == DX_OK);
    double m0 = totals_of(w).m;
    shear_steps(w, N1, &seg[t]);
    if (t == 0) {
      /* mid-shear checkpoint with cracks: a fresh world continues the same */
      DX_EXPECT(dx_checkpoint_write(fx_sim_of(w), path2, &e) == DX_OK);
      h_mid = dx_world_hash(w);
    }
    shear_steps(w, N2, &seg[t]);
    DX_EXPECT_REL(totals_of(w).m, m0, 1e-12);
    printf("  %d thread(s): %lld steps, %lld checks, %lld initiations, %lld breaks, %lld refused, "
           "Cr %.1f %%, Br %.1f %%, %zu particles, worst conservation %.2g, deepest new fragment "
           "%.3f of its size, largest step %.3g of a bounding radius\n",
           threads, (long long)seg[t].steps, (long long)seg[t].checks,
           (long long)seg[t].initiations, (long long)seg[t].breaks, (long long)seg[t].refused,
           seg[t].cr, seg[t].br, seg[t].count, seg[t].worst_cons, seg[t].worst_depth,
           seg[t].worst_step);
    fx_destroy(w);
    dx_scene_destroy(s);
  }
  omp_set_num_threads(2);
  /* particles crack and break */
  DX_EXPECT(seg[0].initiations >= 1);
  DX_EXPECT(seg[0].breaks >= 1);
  DX_EXPECT(seg[0].cr > seg[0].br && seg[0].br > 0);
  /* every break conserved mass and momenta, nothing went non-finite, and
   * no new fragment sat deeper than the refusal limit in a neighbour */
  DX_EXPECT(seg[0].worst_cons <= 1e-12);
  DX_EXPECT_INT(seg[0].nonfinite, 0);
  /* no split is refused for depth any more: a fragment born deep in a
   * neighbour holds the force it inherits beyond its parent's and takes it
   * up over DX_HOLD_RELEASE_STEPS; nothing is launched (a launch moved
   * 1.3 bounding radii in one step) */
  DX_EXPECT(seg[0].worst_step < 0.05);
  /* the thread count does not change the state */
  DX_EXPECT(seg[0].hash == seg[1].hash);
  DX_EXPECT_INT(seg[0].breaks, seg[1].breaks);

  /* the mid-shear round trip */
  dx_scene *s = be_scene(true, 2);
  dx_world *w = fx_world(s);
  DX_EXPECT(dx_checkpoint_read(fx_sim_of(w), path2, &e) == DX_OK);
  DX_EXPECT(dx_world_hash(w) == h_mid);
  shear_seg rt;
  memset(&rt, 0, sizeof rt);
  shear_steps(w, N2, &rt);
  DX_EXPECT(rt.hash == seg[0].hash);
  DX_EXPECT_INT(rt.breaks, seg[0].breaks);
  fx_destroy(w);
  dx_scene_destroy(s);
  unlink(path);
  unlink(path2);
}

DX_TEST(forces_of_the_break_step_are_those_of_the_new_contacts) {
  /* after the step of a break, the contact forces are those at the current
   * poses (as the next step's narrow phase finds them), not the zeros the
   * contact rebuild leaves: both fragments are pushed by both walls */
  dx_scene *s = squeeze_scene(0, 1);
  dx_world *w = fx_world(s);
  run_to_break(w, 20000);
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  DX_EXPECT_INT(c->breaks, 1);
  DX_EXPECT(c->force_refreshes >= 1);
  int loaded[2] = {0, 0};
  double sum_fn = 0;
  for (size_t q = 0; q < w->c.count; q++) {
    int32_t i = w->c.i[q], j = w->c.j[q];
    sum_fn += w->c.fn[q];
    /* independent: the overlap of the pair now, and the law fn = kn A / L
     * less the whole hold of a contact born in this step (age 0) */
    double L, A = overlap_area(w, i, j, &L);
    double hold = w->c.age[q] == 0 ? w->c.hold[q] : 0;
    if (A > 0) DX_EXPECT_REL(w->c.fn[q], fmax(w->c_kn[q] * A / L - hold, 0), 1e-9);
    bool wall = (w->p.flags[i] | w->p.flags[j]) & DX_PF_KINEMATIC;
    if (wall && w->c.fn[q] > 0) {
      if (i == 0 || j == 0) loaded[0] = 1;
      if (i == 3 || j == 3) loaded[1] = 1;
    }
  }
  DX_EXPECT(sum_fn > 0);
  DX_EXPECT(loaded[0] && loaded[1]);
  /* the resultant on each fragment is the sum of its contact forces and of
   * the bond between the two fragments (the parent's internal force across
   * the chord, whole at the split: equal and opposite) */
  DX_EXPECT_INT(w->nbonds, 1);
  for (int f = 0; f < 2; f++) {
    int32_t k = f ? 3 : 0;
    double fy = 0;
    for (size_t q = 0; q < w->c.count; q++)
      if (w->c.i[q] == k) fy -= dx_contact_fy(&w->c, q);
      else if (w->c.j[q] == k) fy += dx_contact_fy(&w->c, q);
    for (size_t q = 0; q < w->nbonds; q++) {
      double r = (DX_HOLD_RELEASE_STEPS - w->bonds[q].age) / (double)DX_HOLD_RELEASE_STEPS;
      if (w->bonds[q].b == k) fy += r * w->bonds[q].fy;
      if (w->bonds[q].a == k) fy -= r * w->bonds[q].fy;
    }
    DX_EXPECT_NEAR(w->p.fy[k], fy, 1e-9 * fabs(fy) + 1e-9);
  }
  fx_destroy(w);
  fx_scene_free(s);
}

#include "engine/sim/run.h"

/* Fragments reuse and append vertex blocks, so a world after splits has
 * particles whose blocks are out of order with gaps: the ParaView writer
 * must still give valid polygons (offsets are connectivity counts, not
 * vertex indices).  Checked by the independent XML reader. */
DX_TEST(snapshot_after_splits_is_valid_vtk) {
  if (access("/usr/bin/python3", X_OK) != 0) {
    fprintf(stderr, "  (no /usr/bin/python3: skipped)\n");
    return;
  }
  dx_scene *s = break_scene();
  uint64_t seed = 99;
  for (int q = 0; q < 3; q++) {
    double x[16], y[16];
    int n = random_convex(&seed, x, y);
    dx_scene_body *b = &s->bodies[s->nbodies++];
    memset(b, 0, sizeof *b);
    b->nverts = n;
    for (int k = 0; k < n; k++) b->vx[k] = x[k] + 3.0 * q, b->vy[k] = y[k];
  }
  dx_world *w = fx_world(s);
  DX_EXPECT(w != NULL);
  if (!w) {
    fx_scene_free(s);
    return;
  }
  dx_error e = {0};
  int splits = 0;
  for (int32_t k = 0; k < 3; k++) {
    int32_t vb = w->p.vert_begin[k], nv = w->p.vert_count[k];
    double p0[2], p1[2];
    boundary_point(w->v.lx + vb, w->v.ly + vb, nv, 0, 0.5, p0);
    boundary_point(w->v.lx + vb, w->v.ly + vb, nv, nv / 2, 0.5, p1);
    bool done = false;
    DX_EXPECT(dx_breakage_split(fx_sim_of(w)->bk, w, k, p0, p1, &done, &e) == DX_OK);
    splits += done;
  }
  DX_EXPECT_MSG(splits >= 2, "only %d splits", splits);
  dx_transform_ref(&w->p, &w->v);
  char dir[128], cmd[512];
  snprintf(dir, sizeof dir, "/tmp/dexfem-test-vtk-%d", (int)getpid());
  DX_EXPECT_MSG(dx_vtk_snapshot(w, fx_sim_of(w)->bk, dir, 0, &e) == DX_OK, "%s", e.message);
  snprintf(cmd, sizeof cmd, "/usr/bin/python3 tools/plot/check_vtk.py %s/snapshots/particles_0.vtp", dir);
  DX_EXPECT_MSG(system(cmd) == 0, "check_vtk.py rejects the snapshot after splits");
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  if (system(cmd) != 0) fprintf(stderr, "  could not remove %s\n", dir);
  fx_destroy(w);
  fx_scene_free(s);
}

/* ---- newborn contacts, refusals by reason, the split audits (issue 11) ----- */

/* Elastic energy sum fn^2 / (2 kn) (J per unit thickness) of particle k's
 * contacts now, by the poly law from the overlaps at the current world
 * vertices, each less the force it holds (as the kernel takes it at age a). */
static double contact_energy(const dx_world *w, int32_t k, bool with_hold) {
  double e = 0;
  for (size_t m = 0; m < w->c.count; m++) {
    if (w->c.i[m] != k && w->c.j[m] != k) continue;
    double L, A = overlap_area(w, w->c.i[m], w->c.j[m], &L);
    if (!(A > 0)) continue;
    double f = w->c_kn[m] * A / L, h = 0;
    if (with_hold && w->c.age[m] < DX_HOLD_RELEASE_STEPS)
      h = w->c.hold[m] * (DX_HOLD_RELEASE_STEPS - w->c.age[m]) / (double)DX_HOLD_RELEASE_STEPS;
    f = fmax(f - h, 0);
    e += 0.5 * f * f / w->c_kn[m];
  }
  return e;
}

DX_TEST(split_along_a_contact_holds_the_excess_energy) {
  /* A 0.1 m square pressed 1 mm deep by a wall on each side (x), split along
   * the load line (y = 0.01).  By the poly law each half pushes each wall
   * with kn d, as the whole square did: the fragments' energy with each
   * wall is twice the parent's.  Each fragment contact holds (1 - 1/sqrt 2)
   * of its force, so they start with the parent's energy, and release the
   * hold over DX_HOLD_RELEASE_STEPS. */
  dx_scene *s = break_scene();
  s->materials[0].kn = s->materials[0].ks = 2e7;
  s->overlap_tol = 1;
  s->breakage.interval = INT64_MAX / 2;
  const double d = 1e-3;
  fx_rect(s, -0.05, -0.05, 0.05, 0.05);
  fx_wall(s, -0.2, -0.2, -0.05 + d, 0.2, 1);
  fx_wall(s, 0.05 - d, -0.2, 0.2, 0.2, 2);
  dx_world *w = fx_world(s);
  dx_transform_ref(&w->p, &w->v);
  dx_breakage_state *bk = fx_sim_of(w)->bk;
  double e0 = contact_energy(w, 0, false);
  DX_EXPECT_REL(e0, 2 * 0.5 * (2e7 * d) * (2e7 * d) / 2e7, 1e-9);
  bool done = false;
  dx_error e = {0};
  double p0[2] = {0.05, 0.01}, p1[2] = {-0.05, 0.01};
  DX_EXPECT(dx_breakage_split(bk, w, 0, p0, p1, &done, &e) == DX_OK);
  DX_EXPECT(done);
  int32_t frag[2] = {0, 3};
  double e1 = 0, e1raw = 0;
  int held = 0;
  for (int f = 0; f < 2; f++) {
    e1 += contact_energy(w, frag[f], true);
    e1raw += contact_energy(w, frag[f], false);
    for (size_t m = 0; m < w->c.count; m++) {
      if (w->c.i[m] != frag[f] && w->c.j[m] != frag[f]) continue;
      double L, A = overlap_area(w, w->c.i[m], w->c.j[m], &L);
      if (!(A > 0)) continue;
      DX_EXPECT_REL(w->c.hold[m], (1 - 1 / sqrt(2.0)) * 2e7 * d, 1e-9);
      held++;
    }
  }
  DX_EXPECT_INT(held, 4);
  DX_EXPECT_REL(e1raw, 2 * e0, 1e-9);
  DX_EXPECT_REL(e1, e0, 1e-9);
  /* the split's own audit says the same */
  dx_split_stats st;
  DX_EXPECT(dx_breakage_split_stats(bk, &st, &e) == DX_OK);
  DX_EXPECT_INT(st.n_energy, 1);
  DX_EXPECT_NEAR(st.energy_mean, 0, 1e-9);
  DX_EXPECT_REL(st.energy_raw_mean, 1.0, 1e-9);
  DX_EXPECT_REL(st.energy_p99, st.energy_mean, 1e-12);
  /* the first step takes the whole hold, the release is linear in age, and
   * after it every contact has its own law's force and no record left */
  fx_step(w, 1);
  for (size_t m = 0; m < w->c.count; m++)
    if (w->c.fn[m] > 0) DX_EXPECT_REL(w->c.fn[m], 2e7 * w->c.area[m] / w->c.chord[m] / sqrt(2.0), 1e-6);
  fx_step(w, DX_HOLD_RELEASE_STEPS / 2 - 1);
  for (size_t m = 0; m < w->c.count; m++)
    if (w->c.fn[m] > 0) {
      double fel = 2e7 * w->c.area[m] / w->c.chord[m];
      double h = w->c.hold[m] * (DX_HOLD_RELEASE_STEPS - (w->c.age[m] - 1)) / (double)DX_HOLD_RELEASE_STEPS;
      DX_EXPECT_REL(w->c.fn[m], fel - h, 1e-9);
    }
  fx_step(w, DX_HOLD_RELEASE_STEPS + 2);
  for (size_t m = 0; m < w->c.count; m++) {
    DX_EXPECT(w->c.hold[m] == 0.0);
    if (w->c.fn[m] > 0) DX_EXPECT_REL(w->c.fn[m], 2e7 * w->c.area[m] / w->c.chord[m], 1e-9);
  }
  fx_destroy(w);
  fx_scene_free(s);
}

DX_TEST(refused_splits_are_counted_by_reason_and_as_broken) {
  /* a sliver (below 1 % of the area), a fragment below half of min_size, a
   * degenerate chord (both ends on one edge): three refusals, three
   * reasons, each original counted broken (Br %) though it stays whole */
  dx_scene *s = break_scene();
  s->breakage.interval = INT64_MAX / 2;
  s->breakage.min_size = 0.05; /* squares of 0.1 m: breakable (0.113 m) */
  fx_rect(s, -0.05, -0.05, 0.05, 0.05);
  fx_rect(s, 0.95, -0.05, 1.05, 0.05);
  fx_rect(s, 1.95, -0.05, 2.05, 0.05);
  fx_rect(s, 2.95, -0.05, 3.05, 0.05);
  dx_world *w = fx_world(s);
  dx_transform_ref(&w->p, &w->v);
  dx_breakage_state *bk = fx_sim_of(w)->bk;
  const dx_breakage_counters *c = dx_breakage_counters_get(bk);
  dx_error e = {0};
  bool done = true;
  /* 0: a strip 0.5 mm wide (0.5 % of the area) */
  DX_EXPECT(dx_breakage_split(bk, w, 0, (double[]){0.0495, -0.05}, (double[]){0.0495, 0.05}, &done, &e) == DX_OK);
  DX_EXPECT(!done);
  /* 1: a strip 1.8 mm wide: 1.8 % of the area (no sliver), but its
   * equal-area diameter 0.015 m is below half of min_size (0.025 m) */
  DX_EXPECT(dx_breakage_split(bk, w, 1, (double[]){0.0482, -0.05}, (double[]){0.0482, 0.05}, &done, &e) == DX_OK);
  DX_EXPECT(!done);
  /* 2: both ends on the bottom edge */
  DX_EXPECT(dx_breakage_split(bk, w, 2, (double[]){-0.02, -0.05}, (double[]){0.02, -0.05}, &done, &e) == DX_OK);
  DX_EXPECT(!done);
  DX_EXPECT_INT(c->refused, 3);
  DX_EXPECT_INT(c->refused_sliver, 1);
  DX_EXPECT_INT(c->refused_min_size, 1);
  DX_EXPECT_INT(c->refused_degenerate, 1);
  DX_EXPECT_INT(c->refused_verts, 0);
  DX_EXPECT_INT(c->refused_depth, 0);
  DX_EXPECT_INT(c->breaks, 0);
  DX_EXPECT_INT(w->p.count, 4);
  double cr, br;
  int64_t nf;
  dx_breakage_stats(bk, w, &cr, &br, &nf);
  DX_EXPECT_REL(br, 75.0, 1e-12); /* 3 of the 4 originals */
  DX_EXPECT_REL(cr, 75.0, 1e-12);
  DX_EXPECT_INT(nf, 0);
  /* a refused particle is checked no more */
  for (int k = 0; k < 3; k++) DX_EXPECT(!(w->p.flags[k] & DX_PF_BREAKABLE));
  DX_EXPECT(w->p.flags[3] & DX_PF_BREAKABLE);
  fx_destroy(w);
  fx_scene_free(s);
}

/* Kinetic energy (J per unit thickness) of the non-kinematic particles. */
static double kinetic(const dx_world *w) {
  double k = 0;
  for (size_t q = 0; q < w->p.count; q++)
    if (!(w->p.flags[q] & DX_PF_KINEMATIC))
      k += 0.5 * w->p.mass[q] * (w->p.vx[q] * w->p.vx[q] + w->p.vy[q] * w->p.vy[q]) +
           0.5 * w->p.inertia[q] * w->p.omega[q] * w->p.omega[q];
  return k;
}

/* A 3 x 2 block of 0.1 m squares pressed 1 mm by four walls, settled; then
 * square `k` split along the chord p0-p1 (body frame).  Returns the largest
 * kinetic energy over the next `steps` steps in excess of the same world
 * continued without the split, over the parent's contact energy; `hold`
 * false clears the holds right after the split (what the release saves). */
static double split_kinetic_excess(int32_t k, const double p0[2], const double p1[2], int steps,
                                   bool hold, double *parent_energy) {
  dx_world *w[2];
  dx_scene *s[2];
  for (int v = 0; v < 2; v++) {
    s[v] = break_scene();
    s[v]->materials[0].kn = s[v]->materials[0].ks = 2e7;
    s[v]->overlap_tol = 1;
    s[v]->breakage.interval = INT64_MAX / 2;
    const double d = 1e-3;
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 2; j++) fx_rect(s[v], 0.1 * i, 0.1 * j, 0.1 * i + 0.1, 0.1 * j + 0.1);
    fx_wall(s[v], -0.2, -0.2, d, 0.4, 1);
    fx_wall(s[v], 0.3 - d, -0.2, 0.5, 0.4, 2);
    fx_wall(s[v], -0.2, -0.2, 0.5, d, 3);
    fx_wall(s[v], -0.2, 0.2 - d, 0.5, 0.4, 4);
    w[v] = fx_world(s[v]);
    fx_step(w[v], 2000); /* settles (damping 0.7): the same state in both */
    dx_transform_ref(&w[v]->p, &w[v]->v);
  }
  *parent_energy = contact_energy(w[0], k, false);
  bool done = false;
  dx_error e = {0};
  DX_EXPECT(dx_breakage_split(fx_sim_of(w[0])->bk, w[0], k, p0, p1, &done, &e) == DX_OK);
  DX_EXPECT(done);
  if (!hold)
    for (size_t m = 0; m < w[0]->c.count; m++) w[0]->c.hold[m] = 0;
  double worst = 0;
  for (int n = 0; n < steps; n++) {
    fx_step(w[0], 1);
    fx_step(w[1], 1);
    worst = fmax(worst, kinetic(w[0]) - kinetic(w[1]));
  }
  for (int v = 0; v < 2; v++) fx_destroy(w[v]), fx_scene_free(s[v]);
  return worst / *parent_energy;
}

DX_TEST(split_injects_little_kinetic_energy) {
  /* The energy audit of issue 11: the fragments' kinetic energy over the
   * 100 steps after a split, against the same block continued without the
   * split, as a fraction of the parent's contact energy (target 1 %).
   * Splits of a confined square along its load lines and across them. */
  const struct { int32_t k; double p0[2], p1[2]; } cut[] = {
      {0, {0.02, -0.05}, {-0.01, 0.05}},   /* corner square, top to bottom, oblique */
      {2, {-0.05, 0.005}, {0.05, -0.01}},  /* middle square, left to right */
      {4, {-0.05, 0.03}, {0.03, 0.05}},    /* a corner piece */
  };
  double worst = 0, worst_raw = 0;
  double worst_long = 0;
  for (size_t q = 0; q < sizeof cut / sizeof cut[0]; q++) {
    double ep, eh = split_kinetic_excess(cut[q].k, cut[q].p0, cut[q].p1, 100, true, &ep);
    double er = split_kinetic_excess(cut[q].k, cut[q].p0, cut[q].p1, 100, false, &ep);
    double el = split_kinetic_excess(cut[q].k, cut[q].p0, cut[q].p1, 3 * DX_HOLD_RELEASE_STEPS, true, &ep);
    printf("  cut %zu: parent contact energy %.4g J; kinetic excess over 100 steps %.3g %% with "
           "the holds, %.3g %% without; over %d steps %.3g %%\n", q, ep, 100 * eh, 100 * er,
           3 * DX_HOLD_RELEASE_STEPS, 100 * el);
    worst = fmax(worst, eh), worst_raw = fmax(worst_raw, er), worst_long = fmax(worst_long, el);
  }
  /* Measured with the holds, the bond and the parent's friction carried:
   * 0.61, 0.34, 0.86 % (the same over 300 steps: the peak comes early);
   * without the holds 2.2, 1.2, 2.0 %.  Before the bond and the friction
   * 4.6, 7.9, 3.1 % (docs/breakage.md, "The energy a split injects"). */
  DX_EXPECT(worst < 0.01);
  DX_EXPECT(worst_long < 0.01);
  DX_EXPECT(worst <= worst_raw);
}

/* The scene of the checkpoint test below, built twice (the writer's and
 * the reader's): a square pressed between two walls, another one apart,
 * soft contacts, no checks of its own. */
static dx_scene *hold_scene(void) {
  dx_scene *s = break_scene();
  s->materials[0].kn = s->materials[0].ks = 2e7;
  s->overlap_tol = 1;
  s->breakage.interval = INT64_MAX / 2;
  fx_rect(s, -0.05, -0.05, 0.05, 0.05);
  fx_wall(s, -0.2, -0.2, -0.049, 0.2, 1);
  fx_wall(s, 0.049, -0.2, 0.2, 0.2, 2);
  fx_rect(s, 0.95, -0.05, 1.05, 0.05);
  return s;
}

DX_TEST(checkpoint_keeps_holds_refusal_reasons_and_audits) {
  /* the wall-pressed square of split_along_a_contact_holds_the_excess_energy,
   * split along its load line (4 holding contacts, a bond, one audit), plus
   * a refused sliver; 10 steps on, a checkpoint; a fresh world read from it
   * has the same holds, bond, reasons and audits, and continues to the same
   * hash */
  char path[128];
  snprintf(path, sizeof path, "/tmp/dx-break-hold-%d.dxc", (int)getpid());
  dx_scene *s = hold_scene();
  dx_world *w = fx_world(s);
  dx_transform_ref(&w->p, &w->v);
  dx_breakage_state *bk = fx_sim_of(w)->bk;
  dx_error e = {0};
  bool done = false;
  DX_EXPECT(dx_breakage_split(bk, w, 0, (double[]){0.05, 0.01}, (double[]){-0.05, 0.01}, &done, &e) == DX_OK);
  DX_EXPECT(done);
  DX_EXPECT(dx_breakage_split(bk, w, 3, (double[]){0.0495, -0.05}, (double[]){0.0495, 0.05}, &done, &e) == DX_OK);
  DX_EXPECT(!done);
  fx_step(w, 10);
  int held = 0;
  for (size_t m = 0; m < w->c.count; m++) held += w->c.hold[m] > 0;
  DX_EXPECT_INT(held, 4);
  DX_EXPECT(dx_checkpoint_write(fx_sim_of(w), path, &e) == DX_OK);
  dx_scene *s2 = hold_scene();
  dx_world *w2 = fx_world(s2);
  DX_EXPECT_MSG(dx_checkpoint_read(fx_sim_of(w2), path, &e) == DX_OK, "%s", e.message);
  DX_EXPECT_INT(w2->c.count, w->c.count);
  for (size_t m = 0; m < w->c.count && m < w2->c.count; m++) DX_EXPECT(w2->c.hold[m] == w->c.hold[m]);
  /* the fragments' bond, 10 steps into its release */
  DX_EXPECT_INT(w->nbonds, 1);
  DX_EXPECT_INT(w2->nbonds, 1);
  if (w->nbonds == 1 && w2->nbonds == 1)
    DX_EXPECT(w2->bonds[0].age == 10 && w2->bonds[0].fx == w->bonds[0].fx &&
              w2->bonds[0].m == w->bonds[0].m && w2->bonds[0].b == w->bonds[0].b);
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w2)->bk);
  DX_EXPECT_INT(c->refused, 1);
  DX_EXPECT_INT(c->refused_sliver, 1);
  dx_split_stats a, b;
  DX_EXPECT(dx_breakage_split_stats(bk, &a, &e) == DX_OK);
  DX_EXPECT(dx_breakage_split_stats(fx_sim_of(w2)->bk, &b, &e) == DX_OK);
  DX_EXPECT_INT(b.n_energy, 1);
  DX_EXPECT(b.energy_raw_mean == a.energy_raw_mean && b.energy_mean == a.energy_mean);
  fx_step(w, DX_HOLD_RELEASE_STEPS);
  fx_step(w2, DX_HOLD_RELEASE_STEPS);
  DX_EXPECT(dx_world_hash(w) == dx_world_hash(w2));
  unlink(path);
  fx_destroy(w);
  fx_destroy(w2);
  fx_scene_free(s);
  fx_scene_free(s2);
}

DX_TEST(best_chord_puts_least_area_on_the_wrong_side) {
  /* the unit square; an L-shaped path (0, 0.5)-(0.5, 0.5)-(0.5, 1) cuts off
   * the corner square [0, 0.5] x [0.5, 1] (0.25) */
  double px[4] = {0, 1, 1, 0}, py[4] = {0, 0, 1, 1};
  double lx[3] = {0, 0.5, 0.5}, ly[3] = {0.5, 0.5, 1};
  /* a straight path and its own chord: nothing on the wrong side */
  double sx[2] = {0, 1}, sy[2] = {0.5, 0.5};
  DX_EXPECT_NEAR(dx_split_misassigned(px, py, 4, sx, sy, 2, (double[]){0, 0.5}, (double[]){1, 0.5}), 0, 1e-15);
  /* the L's entry-exit chord: the triangle of legs 0.5 between it and the L */
  DX_EXPECT_REL(dx_split_misassigned(px, py, 4, lx, ly, 3, (double[]){0, 0.5}, (double[]){0.5, 1}),
                0.125, 1e-12);
  /* the midline y = 0.5: the other half of the top, 0.25 */
  DX_EXPECT_REL(dx_split_misassigned(px, py, 4, lx, ly, 3, (double[]){0, 0.5}, (double[]){1, 0.5}),
                0.25, 1e-12);
  /* the chords y = x + b, 0 < b < 0.5, from (0, b) to (1 - b, 1): by hand
   * the corner square's triangle below the line (b^2 / 2) and the two
   * triangles above it outside the corner square (2 (0.5 - b)^2 / 2) are
   * on the wrong side: b^2 / 2 + (0.5 - b)^2, least at b = 1/3: 1/12 */
  for (int q = 1; q < 50; q++) {
    double b = 0.5 * q / 50.0;
    double f = dx_split_misassigned(px, py, 4, lx, ly, 3, (double[]){0, b}, (double[]){1 - b, 1});
    DX_EXPECT_REL(f, 0.5 * b * b + (0.5 - b) * (0.5 - b), 1e-9);
  }
  double q0[2], q1[2];
  double best = dx_split_best_chord(px, py, 4, lx, ly, 3, q0, q1);
  printf("  L path: entry-exit chord 0.125, best chord %.6g (ends (%.4f, %.4f), (%.4f, %.4f))\n",
         best, q0[0], q0[1], q1[0], q1[1]);
  DX_EXPECT_REL(best, 1.0 / 12.0, 1e-6);
  DX_EXPECT_REL(dx_split_misassigned(px, py, 4, lx, ly, 3, q0, q1), best, 1e-12);
  DX_EXPECT_NEAR(q0[0], 0, 1e-5);
  DX_EXPECT_NEAR(q0[1], 1.0 / 3.0, 1e-5);
  DX_EXPECT_NEAR(q1[0], 2.0 / 3.0, 1e-5);
  DX_EXPECT_NEAR(q1[1], 1, 1e-5);
  /* a straight path: its own chord comes back */
  DX_EXPECT_NEAR(dx_split_best_chord(px, py, 4, sx, sy, 2, q0, q1), 0, 1e-15);
  DX_EXPECT(q0[0] == 0 && q0[1] == 0.5 && q1[0] == 1 && q1[1] == 0.5);
}

DX_TEST(bond_keeps_newborn_fragments_moving_as_the_rigid_parent) {
  /* the settled block of split_kinetic_excess, damping off after settling:
   * one step after the oblique split of the corner square, the two
   * fragments still move as one rigid body (same spin, relative velocity of
   * their centroids omega x (c_b - c_a)) with the bond; without it they
   * separate at once */
  double spin_gap[2], slip[2];
  for (int v = 0; v < 2; v++) {
    dx_scene *s = break_scene();
    s->materials[0].kn = s->materials[0].ks = 2e7;
    s->overlap_tol = 1;
    s->breakage.interval = INT64_MAX / 2;
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 2; j++) fx_rect(s, 0.1 * i, 0.1 * j, 0.1 * i + 0.1, 0.1 * j + 0.1);
    fx_wall(s, -0.2, -0.2, 1e-3, 0.4, 1);
    fx_wall(s, 0.3 - 1e-3, -0.2, 0.5, 0.4, 2);
    fx_wall(s, -0.2, -0.2, 0.5, 1e-3, 3);
    fx_wall(s, -0.2, 0.2 - 1e-3, 0.5, 0.4, 4);
    dx_world *w = fx_world(s);
    fx_step(w, 2000);
    w->alpha = 0;
    dx_transform_ref(&w->p, &w->v);
    bool done = false;
    dx_error e = {0};
    DX_EXPECT(dx_breakage_split(fx_sim_of(w)->bk, w, 0, (double[]){0.02, -0.05}, (double[]){-0.01, 0.05},
                                &done, &e) == DX_OK);
    DX_EXPECT(done);
    DX_EXPECT_INT(w->nbonds, 1);
    if (v == 1) w->nbonds = 0;
    int32_t a = 0, b = (int32_t)w->p.count - 1;
    double om0 = w->p.omega[a];
    fx_step(w, 1);
    const dx_particles *p = &w->p;
    spin_gap[v] = fabs(p->omega[a] - p->omega[b]) + 1e-300;
    double om = 0.5 * (p->omega[a] + p->omega[b]);
    double rvx = p->vx[b] - p->vx[a] + om * (p->y[b] - p->y[a]);
    double rvy = p->vy[b] - p->vy[a] - om * (p->x[b] - p->x[a]);
    slip[v] = hypot(rvx, rvy);
    printf("  %s: spin gap %.3g rad/s (spin %.3g), relative velocity %.3g m/s\n",
           v ? "without the bond" : "with the bond", spin_gap[v], om0, slip[v]);
    fx_destroy(w);
    fx_scene_free(s);
  }
  DX_EXPECT(spin_gap[0] < 1e-3 * spin_gap[1]);
  DX_EXPECT(slip[0] < 1e-3 * slip[1]);
}

/* ---- convergence of the break load with the mesh (docs/breakage.md) ------
 *
 * The disc between platens (squeeze_scene) at xfem.mesh_size 0.2, 0.1, 0.05
 * and 0.025 (h = 20, 10, 5, 2.5 mm against the rock's l = 8.8 mm): the top
 * wall force when the disc first counts as cracked and when a through crack
 * forms.  Independent
 * expectation: the Brazilian closed form, sigma_t = 2F/(pi D t) at the
 * centre with sigma_y = -3 sigma_t (point loads), broken when Hoek-Brown is
 * met there (the 2 l flaw under that uniform tension runs: K = K_IC at
 * sigma_t).  The walls press the 16-gon's flat edges (a loaded arc of
 * 2 alpha = 22.5 deg): Hondros' centre stresses are sigma_x = (2F/(pi D t))
 * (sin 2a - a)/a and sigma_y = -(2F/(pi D t)) (sin 2a + a)/a, 0.949 and
 * -2.949 times the point-load values. */
static double squeeze_break_force_skip(double mesh, double skip, double *f_crack, int64_t *steps,
                                       int64_t *skipped) {
  dx_scene *s = squeeze_scene(0, 1);
  s->breakage.mesh_size = mesh;
  s->breakage.skip_tolerance = skip;
  s->breakage.interval = 2; /* the load rises ~0.4 % between checks */
  dx_world *w = fx_world(s);
  const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
  double fb = NAN;
  *f_crack = NAN;
  int64_t n = 0;
  /* a through crack whose split is refused (docs/breakage.md, "The split")
   * broke the disc too: the load is that of the through crack */
  while (n < 20000 && c->breaks + c->refused == 0) {
    double f = fabs(w->groups[0].force[1]);
    if (!fx_step(w, 2)) break;
    n += 2;
    /* the force the check saw: the one before the stage's step */
    if (isnan(*f_crack) && (w->p.flags[0] & DX_PF_CRACKED)) *f_crack = f;
    if (c->breaks + c->refused) fb = f;
  }
  *steps = n;
  *skipped = c->skipped;
  printf("  [mesh %.2f: %lld checks, %lld skipped, %lld initiations, %lld growths, %lld breaks, "
         "%lld refused]\n", mesh, (long long)c->checks, (long long)c->skipped,
         (long long)c->initiations, (long long)c->growths, (long long)c->breaks,
         (long long)c->refused);
  fx_destroy(w);
  fx_scene_free(s);
  return fb;
}

/* Every check solved (xfem.skip_tolerance 0): the break load of the model
 * itself, which the convergence below is about. */
static double squeeze_break_force(double mesh, double *f_crack, int64_t *steps) {
  int64_t sk;
  return squeeze_break_force_skip(mesh, 0, f_crack, steps, &sk);
}

/* The skip (docs/breakage.md, step 3) under a load that grows nearly in
 * proportion (the disc between closing platens): a check is skipped while
 * the load vector stays within the tolerance of the last solved one, so the
 * break is found at most that fraction later in load, plus the rise of one
 * check interval (~0.4 %), and never earlier; and most checks are skipped. */
DX_TEST(skip_defers_a_break_by_at_most_its_tolerance_in_load) {
  const double tol = 0.05;
  double fc0, fc1;
  int64_t n0, n1, sk0, sk1;
  double f0 = squeeze_break_force_skip(0.1, 0, &fc0, &n0, &sk0);
  double f1 = squeeze_break_force_skip(0.1, tol, &fc1, &n1, &sk1);
  printf("  break force %.6g N solved every check, %.6g N skipping within %.0f %% (%+.2f %%); "
         "%lld checks skipped\n", f0, f1, 100 * tol, 100 * (f1 / f0 - 1), (long long)sk1);
  DX_EXPECT(isfinite(f0) && isfinite(f1));
  DX_EXPECT_INT(sk0, 0);
  DX_EXPECT(sk1 > 0);
  DX_EXPECT(f1 >= f0 * (1 - 1e-9));
  DX_EXPECT(f1 <= f0 * (1 + tol + 0.005));
}

DX_TEST(squeezed_disc_break_load_converges_with_the_mesh) {
  const double R = 0.05, D = 2 * R * cos(M_PI / 16), t = 1; /* across the loaded flats */
  /* the Hoek-Brown tension at the Brazilian centre: ratio(3 s, -s) = 1 */
  double lo = 0, hi = 30e6;
  for (int i = 0; i < 200; i++) {
    double m = 0.5 * (lo + hi);
    *(dx_xfem_hb_ratio(3 * m, -m, 30e6, 25) < 1 ? &lo : &hi) = m;
  }
  double s_hb = lo, F_point = M_PI * D * t * s_hb / 2;
  const double al = M_PI / 16, fx = (sin(2 * al) - al) / al, fy = (sin(2 * al) + al) / al;
  lo = 0, hi = 30e6;
  for (int i = 0; i < 200; i++) {
    double m = 0.5 * (lo + hi);
    *(dx_xfem_hb_ratio(fy * m, -fx * m, 30e6, 25) < 1 ? &lo : &hi) = m;
  }
  double F_hondros = M_PI * D * t * lo / 2;
  const double mesh[4] = {0.2, 0.1, 0.05, 0.025};
  double fb[4], fc[4];
  for (int i = 0; i < 4; i++) {
    int64_t n;
    fb[i] = squeeze_break_force(mesh[i], &fc[i], &n);
    printf("  mesh %.3f (h %.1f mm): cracked at F %.4g N, broke at %.4g N after %lld steps "
           "(%.3f of Hondros' %.4g N; point loads %.4g N)\n",
           mesh[i], 1e3 * mesh[i] * 2 * sqrt(16 * R * R * sin(M_PI / 8) / 2 / M_PI), fc[i],
           fb[i], (long long)n, fb[i] / F_hondros, F_hondros, F_point);
    DX_EXPECT(isfinite(fb[i]));
    DX_EXPECT_REL(fb[i], F_hondros, 0.1);
  }
  DX_EXPECT_REL(fb[3], F_hondros, 0.06);
  /* converging: the two finest within 5 %, and closer than the two coarsest */
  DX_EXPECT_REL(fb[3], fb[2], 0.05);
  DX_EXPECT(fabs(fb[3] - fb[2]) <= fabs(fb[1] - fb[0]) + 0.01 * fb[3]);
}

/* ---- a particle loaded at three contacts ---------------------------------
 *
 * An 18-gon disc (R = 5 cm) pressed by three walls closing on its centre at
 * 1 cm/s on the flats at 90, 210 and 330 deg.  By Flamant's solution with the
 * disc's correction (three point forces P: an isotropic tension 3P/(2 pi R t)
 * plus the three radial fields -2P cos(theta)/(pi t r)) the centre is in
 * isotropic compression -3P/(2 pi R t): a three-point-loaded particle has no
 * Brazilian tension, and what it has lies beside the contacts.  The load of
 * the first crack and of the break (if any) against the mesh. */
static dx_scene *three_contact_scene(double mesh) {
  dx_scene *s = break_scene();
  const double R = 0.05, c = R * cos(M_PI / 18), hw = 0.03, th = 0.05;
  s->breakage.mesh_size = mesh;
  s->breakage.interval = 2;
  fx_ngon(s, 18, R, 0, 0, 0); /* edges centred at 10 + 20 k deg */
  for (int g = 0; g < 3; g++) {
    double a = M_PI / 2 + g * 2 * M_PI / 3, ux = cos(a), uy = sin(a), tx = -uy, ty = ux;
    dx_scene_body *b = &s->bodies[s->nbodies++];
    memset(b, 0, sizeof *b);
    b->nverts = 4;
    double d0 = c + 1e-6, d1 = c + th, q[4][2] = {{d0, -hw}, {d1, -hw}, {d1, hw}, {d0, hw}};
    for (int k = 0; k < 4; k++) {
      b->vx[k] = q[k][0] * ux + q[k][1] * tx;
      b->vy[k] = q[k][0] * uy + q[k][1] * ty;
    }
    /* counter-clockwise in the rotated frame: (radial, tangential) is a
     * right-handed pair, so the order stays counter-clockwise */
    b->kinematic = true;
    b->group = (uint32_t)(g + 1);
    b->motion = DX_MOTION_VELOCITY;
    b->vel[0] = -0.01 * ux, b->vel[1] = -0.01 * uy;
  }
  return s;
}

static double group_force(const dx_world *w, uint32_t id) {
  for (int g = 0; g < w->ngroups; g++)
    if (w->groups[g].id == id) return hypot(w->groups[g].force[0], w->groups[g].force[1]);
  return NAN;
}

DX_TEST(three_contact_particle_crack_load_converges_with_the_mesh) {
  /* xfem.mesh_size 0.05 and 0.025 (h = 4.4 and 2.2 mm, below l = 8.8 mm);
   * 0.1 (h 8.7 mm) breaks at 1.22e6 N, 26 % above (docs/breakage.md) */
  const double mesh[2] = {0.05, 0.025};
  double fc[2], fb[2];
  for (int i = 0; i < 2; i++) {
    dx_scene *s = three_contact_scene(mesh[i]);
    s->breakage.interval = 4; /* the load rises ~0.2 % between checks */
    dx_world *w = fx_world(s);
    const dx_breakage_counters *c = dx_breakage_counters_get(fx_sim_of(w)->bk);
    fc[i] = fb[i] = NAN;
    int64_t n = 0;
    while (n < 40000 && c->breaks + c->refused == 0) {
      double f = group_force(w, 1);
      if (!fx_step(w, 4)) break;
      n += 4;
      if (isnan(fc[i]) && (w->p.flags[0] & DX_PF_CRACKED)) fc[i] = f;
      if (c->breaks + c->refused) fb[i] = f;
    }
    printf("  mesh %.3f: cracked at %.4g N, broke at %.4g N after %lld steps (%lld initiations, "
           "%lld growths, %lld breaks, %lld refused)\n",
           mesh[i], fc[i], fb[i], (long long)n, (long long)c->initiations, (long long)c->growths,
           (long long)c->breaks, (long long)c->refused);
    DX_EXPECT(isfinite(fb[i]));
    fx_destroy(w);
    fx_scene_free(s);
  }
  DX_EXPECT_REL(fb[1], fb[0], 0.1);
  /* no Brazilian tension: the same disc split by two walls breaks at
   * Hondros' 1.9e5 N (squeezed_disc...); three contacts take several times
   * that (what tension there is lies beside the contacts, under compression
   * across them) */
  DX_EXPECT(fb[1] > 3 * 1.898e5);
}
