/* Fast vs reference: vertex transform, contact forces, force reduction and
 * integration (apart and in one pass), on random inputs, at every SIMD level the CPU has and with 1
 * and 2 threads.  The fast kernels are written to do the reference's
 * arithmetic operation for operation, so the expectation is bitwise
 * equality; the last cases show the comparison does catch a difference. */
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "kernels/kernels.h"

static uint64_t rng = 88172645463325252ull;
static double urand(void) { /* xorshift64*, uniform in [0, 1) */
  rng ^= rng >> 12, rng ^= rng << 25, rng ^= rng >> 27;
  return (double)((rng * 2685821657736338717ull) >> 11) * 0x1.0p-53;
}
static double sym(double a) { return a * (2 * urand() - 1); }

#define NP 20000 /* above DX_OMP_MIN_CHEAP: the threaded paths run */
#define NC 40001 /* not a multiple of any lane count: exercises the tails */
#define RELEASE 3 /* steps over which a held force is released */

typedef struct {
  dx_particles p;
  dx_vertices v;
  dx_contacts c;
  dx_overlap ov;
  double kn[NC], ks[NC], mu[NC], cn[NC];
  int32_t off[NP + 1], cidx[2 * NC];
} fixture;

static double *dalloc(size_t n) { return calloc(n, sizeof(double)); }

static void fill(fixture *f) {
  dx_particles *p = &f->p;
  memset(f, 0, sizeof *f);
  p->count = p->capacity = NP;
  double **d[] = {&p->x, &p->y, &p->theta, &p->vx, &p->vy, &p->omega, &p->fx, &p->fy, &p->torque,
                  &p->mass, &p->inertia, &p->inv_mass, &p->inv_inertia, &p->area, &p->radius};
  for (size_t q = 0; q < sizeof d / sizeof d[0]; q++) *d[q] = dalloc(NP);
  p->vert_begin = calloc(NP, 4);
  p->vert_count = calloc(NP, 4);
  p->flags = calloc(NP, 4);
  size_t nv = 0;
  for (int k = 0; k < NP; k++) {
    p->x[k] = sym(50);
    p->y[k] = sym(50);
    p->theta[k] = sym(3.2);
    p->vx[k] = sym(1);
    p->vy[k] = sym(1);
    p->omega[k] = sym(2);
    p->fx[k] = sym(1e4);
    p->fy[k] = k % 17 ? sym(1e4) : 0.0; /* exact zeros: sign(0) path */
    p->torque[k] = sym(1e3);
    p->mass[k] = 100 + 900 * urand();
    p->inertia[k] = p->mass[k] * 0.1;
    p->radius[k] = 0.05 + 0.5 * urand(); /* m: the poly law's depth cap */
    int kin = k % 50 == 0;
    p->inv_mass[k] = kin ? 0 : 1 / p->mass[k];
    p->inv_inertia[k] = kin ? 0 : 1 / p->inertia[k];
    p->vert_begin[k] = (int32_t)nv;
    p->vert_count[k] = 3 + k % 14; /* 3..16: every tail length */
    nv += (size_t)p->vert_count[k];
  }
  f->v.count = f->v.capacity = nv;
  f->v.lx = dalloc(nv), f->v.ly = dalloc(nv), f->v.wx = dalloc(nv), f->v.wy = dalloc(nv);
  for (size_t q = 0; q < nv; q++) f->v.lx[q] = sym(0.5), f->v.ly[q] = sym(0.5);
  dx_contacts *c = &f->c;
  c->count = c->capacity = NC;
  double **cd[] = {&c->nx, &c->ny, &c->px, &c->py, &c->area, &c->chord, &c->fn, &c->ft, &c->l0};
  for (size_t q = 0; q < sizeof cd / sizeof cd[0]; q++) *cd[q] = dalloc(NC);
  c->i = calloc(NC, 4), c->j = calloc(NC, 4), c->slip = calloc(NC, 1), c->age = calloc(NC, 4);
  c->hold = dalloc(NC);
  dx_overlap *o = &f->ov;
  double **od[] = {&o->area, &o->cx, &o->cy, &o->ax, &o->ay, &o->bx, &o->by, &o->chord, &o->nx, &o->ny};
  for (size_t q = 0; q < sizeof od / sizeof od[0]; q++) *od[q] = dalloc(NC);
  for (int k = 0; k < NC; k++) {
    int i = (int)(urand() * NP), j = (int)(urand() * NP);
    if (j == i) j = (i + 1) % NP;
    c->i[k] = i < j ? i : j;
    c->j[k] = i < j ? j : i;
    c->ft[k] = sym(500);
    c->l0[k] = 0.1 + urand();
    c->age[k] = k % 5;
    /* a newborn contact holding part of its force (the release runs over
     * RELEASE = 3 steps of age: ages 3 and 4 are spent and cleared), one in
     * 13 so some vectors have one holding lane among lanes that hold
     * nothing; some hold more than the whole force (fn clamps at 0) */
    c->hold[k] = k % 13 == 0 ? (k % 2 ? 4e3 : 40.0) * urand() : 0.0;
    /* a quarter of the candidates do not overlap; one in 7 of the others is
     * a particle sunk whole into its neighbour (A/L far above the bounding
     * radii: the poly law's depth cap, dx_poly_fn) */
    o->area[k] = k % 4 == 0 ? 0.0 : (k % 7 == 3 ? 0.5 : 1e-4) * urand();
    double a = sym(3.2);
    o->nx[k] = cos(a), o->ny[k] = sin(a);
    o->chord[k] = 0.01 + 0.2 * urand();
    o->cx[k] = p->x[c->i[k]] + sym(0.3), o->cy[k] = p->y[c->i[k]] + sym(0.3);
    o->ax[k] = o->cx[k] + sym(0.1), o->ay[k] = o->cy[k] + sym(0.1);
    o->bx[k] = o->cx[k] + sym(0.1), o->by[k] = o->cy[k] + sym(0.1);
    f->kn[k] = 2e7, f->ks[k] = 1e7 + 1e7 * urand(), f->mu[k] = 0.6 * urand();
    f->cn[k] = k % 3 ? 0.0 : 1e3 * urand();
  }
  /* CSR incidence, contacts ascending per particle */
  memset(f->off, 0, sizeof f->off);
  for (int k = 0; k < NC; k++) f->off[c->i[k] + 1]++, f->off[c->j[k] + 1]++;
  for (int k = 0; k < NP; k++) f->off[k + 1] += f->off[k];
  static int32_t cur[NP];
  memcpy(cur, f->off, sizeof cur);
  for (int k = 0; k < NC; k++) f->cidx[cur[c->i[k]]++] = k, f->cidx[cur[c->j[k]]++] = k;
}

static void release(fixture *f) {
  dx_particles *p = &f->p;
  void *a[] = {p->x, p->y, p->theta, p->vx, p->vy, p->omega, p->fx, p->fy, p->torque, p->mass,
               p->inertia, p->inv_mass, p->inv_inertia, p->area, p->radius, p->vert_begin,
               p->vert_count, p->flags, f->v.lx, f->v.ly, f->v.wx, f->v.wy, f->c.nx, f->c.ny,
               f->c.px, f->c.py, f->c.area, f->c.chord, f->c.fn, f->c.ft,
               f->c.l0, f->c.hold, f->c.i, f->c.j, f->c.slip, f->c.age, f->ov.area, f->ov.cx, f->ov.cy,
               f->ov.ax, f->ov.ay, f->ov.bx, f->ov.by, f->ov.chord, f->ov.nx, f->ov.ny};
  for (size_t q = 0; q < sizeof a / sizeof a[0]; q++) free(a[q]);
}

static void copy_arr(double *dst, const double *src, size_t n) { memcpy(dst, src, n * sizeof(double)); }

/* Number of indices where a and b differ bitwise. */
static size_t ndiff(const double *a, const double *b, size_t n) {
  size_t d = 0;
  for (size_t k = 0; k < n; k++) {
    int df = memcmp(a + k, b + k, sizeof(double)) != 0;
    if (df && d == 0 && getenv("DX_TEST_VERBOSE")) fprintf(stderr, "  first diff at %zu: %.17g vs %.17g\n", k, a[k], b[k]);
    d += df;
  }
  return d;
}

/* Both contact laws, reference on a and fast on b (the tangential history
 * put back after each), and the number of differing contact outputs. */
static size_t forces_diff(fixture *a, fixture *b) {
  size_t d = 0;
  for (int law = 0; law < 2; law++) {
    dx_contact_params ca = {(dx_contact_law)law, 1e-4, a->kn, a->ks, a->mu, a->cn, RELEASE};
    dx_contact_params cb = {(dx_contact_law)law, 1e-4, b->kn, b->ks, b->mu, b->cn, RELEASE};
    static double ft0[NC], h0[NC];
    static int32_t age0[NC];
    copy_arr(ft0, a->c.ft, NC);
    copy_arr(h0, a->c.hold, NC);
    memcpy(age0, a->c.age, sizeof age0);
    dx_forces_ref(&a->p, &a->ov, &ca, &a->c);
    dx_forces_fast(&b->p, &b->ov, &cb, &b->c);
    d += ndiff(a->c.fn, b->c.fn, NC) + ndiff(a->c.ft, b->c.ft, NC) + ndiff(a->c.px, b->c.px, NC) +
         ndiff(a->c.py, b->c.py, NC) + ndiff(a->c.nx, b->c.nx, NC) + ndiff(a->c.ny, b->c.ny, NC) +
         ndiff(a->c.chord, b->c.chord, NC) + ndiff(a->c.area, b->c.area, NC) +
         ndiff(a->c.hold, b->c.hold, NC);
    for (int k = 0; k < NC; k++) d += a->c.slip[k] != b->c.slip[k] || a->c.age[k] != b->c.age[k];
    /* the history (and the holds and ages the law updates) as before, for
     * the next law */
    copy_arr(a->c.ft, ft0, NC), copy_arr(b->c.ft, ft0, NC);
    copy_arr(a->c.hold, h0, NC), copy_arr(b->c.hold, h0, NC);
    memcpy(a->c.age, age0, sizeof age0), memcpy(b->c.age, age0, sizeof age0);
  }
  return d;
}

/* Runs the four kernels fast at (level, threads) on f's inputs and the
 * reference on a copy, and returns the number of differing output values. */
static size_t compare_all(int level, int threads, double perturb_vx0) {
  static fixture A, B;
  rng = 88172645463325252ull;
  fill(&A);
  rng = 88172645463325252ull;
  fill(&B);
  if (perturb_vx0 != 0) B.p.vx[1] = nextafter(B.p.vx[1], INFINITY); /* one ulp */
  dx_simd_set((dx_simd_level)level, NULL);
  omp_set_num_threads(threads);
  size_t d = 0;
  dx_transform_ref(&A.p, &A.v);
  dx_transform_fast(&B.p, &B.v);
  d += ndiff(A.v.wx, B.v.wx, A.v.count) + ndiff(A.v.wy, B.v.wy, A.v.count);
  if (getenv("DX_TEST_VERBOSE")) fprintf(stderr, "transform %zu\n", d);
  d += forces_diff(&A, &B);
  /* The world's layout: the narrow phase writes into the contact arrays, so
   * the overlap arrays are the contact arrays and the fast kernel skips
   * storing what is already there.  Same comparison on that layout. */
  fixture *both[2] = {&A, &B};
  dx_overlap keep[2] = {A.ov, B.ov};
  for (int f = 0; f < 2; f++) {
    fixture *x = both[f];
    copy_arr(x->c.area, x->ov.area, NC), copy_arr(x->c.nx, x->ov.nx, NC);
    copy_arr(x->c.ny, x->ov.ny, NC), copy_arr(x->c.chord, x->ov.chord, NC);
    copy_arr(x->c.px, x->ov.cx, NC), copy_arr(x->c.py, x->ov.cy, NC);
    x->ov.area = x->c.area, x->ov.nx = x->c.nx, x->ov.ny = x->c.ny, x->ov.chord = x->c.chord;
    x->ov.cx = x->c.px, x->ov.cy = x->c.py;
  }
  for (int law = 0; law < 2; law++) {
    dx_contact_params ca = {(dx_contact_law)law, 1e-4, A.kn, A.ks, A.mu, A.cn, RELEASE};
    dx_contact_params cb = {(dx_contact_law)law, 1e-4, B.kn, B.ks, B.mu, B.cn, RELEASE};
    static double ft0[NC], h0[NC];
    static int32_t age0[NC];
    copy_arr(ft0, A.c.ft, NC);
    copy_arr(h0, A.c.hold, NC);
    memcpy(age0, A.c.age, sizeof age0);
    dx_forces_ref(&A.p, &A.ov, &ca, &A.c);
    dx_forces_fast(&B.p, &B.ov, &cb, &B.c);
    d += ndiff(A.c.fn, B.c.fn, NC) + ndiff(A.c.ft, B.c.ft, NC) + ndiff(A.c.px, B.c.px, NC) +
         ndiff(A.c.py, B.c.py, NC) + ndiff(A.c.nx, B.c.nx, NC) + ndiff(A.c.ny, B.c.ny, NC) +
         ndiff(A.c.chord, B.c.chord, NC) + ndiff(A.c.area, B.c.area, NC) +
         ndiff(A.c.hold, B.c.hold, NC);
    for (int k = 0; k < NC; k++) d += A.c.slip[k] != B.c.slip[k] || A.c.age[k] != B.c.age[k];
    copy_arr(A.c.ft, ft0, NC), copy_arr(B.c.ft, ft0, NC);
    copy_arr(A.c.hold, h0, NC), copy_arr(B.c.hold, h0, NC);
    memcpy(A.c.age, age0, sizeof age0), memcpy(B.c.age, age0, sizeof age0);
  }
  A.ov = keep[0], B.ov = keep[1];
  if (getenv("DX_TEST_VERBOSE")) fprintf(stderr, "forces %zu\n", d);
  dx_incidence ia = {A.off, A.cidx}, ib = {B.off, B.cidx};
  dx_reduce_ref(&A.p, &A.c, &ia);
  dx_reduce_fast(&B.p, &B.c, &ib);
  d += ndiff(A.p.fx, B.p.fx, NP) + ndiff(A.p.fy, B.p.fy, NP) + ndiff(A.p.torque, B.p.torque, NP);
  if (getenv("DX_TEST_VERBOSE")) fprintf(stderr, "reduce %zu\n", d);
  dx_integrate_ref(&A.p, 1e-4, 0.7);
  dx_integrate_fast(&B.p, 1e-4, 0.7);
  d += ndiff(A.p.x, B.p.x, NP) + ndiff(A.p.vx, B.p.vx, NP) + ndiff(A.p.vy, B.p.vy, NP) + ndiff(A.p.theta, B.p.theta, NP) +
       ndiff(A.p.omega, B.p.omega, NP);
  release(&A);
  release(&B);
  return d;
}

DX_TEST(fast_equals_reference_bitwise_all_levels_and_threads) {
  for (int level = DX_SIMD_NONE; level <= (int)dx_simd_best(); level++)
    for (int threads = 1; threads <= 2; threads++) {
      size_t d = compare_all(level, threads, 0.0);
      DX_EXPECT_MSG(d == 0, "simd %s, %d threads: %zu values differ", dx_simd_name((dx_simd_level)level),
                    threads, d);
    }
  dx_simd_set(DX_SIMD_AUTO, NULL);
}

DX_TEST(comparison_detects_a_one_ulp_input_difference) {
  /* particle 1 velocity differs by 1 ulp in the fast run's input: its
   * contacts, forces and position must come out different, and the
   * comparison must see it */
  size_t d = compare_all((int)dx_simd_best(), 2, 1e-16);
  DX_EXPECT_MSG(d > 0, "a perturbed input went unnoticed");
  dx_simd_set(DX_SIMD_AUTO, NULL);
}

/* The one pass over each particle (kernels.h, 5+6) against the stages
 * apart, with gravity on and off, at every level and with 1 and 2 threads:
 * the reference stages on A, the fused reference on B and the fused fast
 * kernel on C.  `perturb`: one contact's normal force one ulp larger in C
 * (the comparison must see it). */
static size_t advance_diff(int level, int threads, int gravity, int perturb) {
  static fixture A, B, C;
  fixture *f[3] = {&A, &B, &C};
  for (int q = 0; q < 3; q++) {
    rng = 88172645463325252ull;
    fill(f[q]);
    for (int k = 0; k < NP; k++)
      if (f[q]->p.inv_mass[k] == 0) f[q]->p.flags[k] = DX_PF_KINEMATIC;
    dx_contact_params cp = {DX_LAW_POLY, 1e-4, f[q]->kn, f[q]->ks, f[q]->mu, f[q]->cn, RELEASE};
    dx_forces_ref(&f[q]->p, &f[q]->ov, &cp, &f[q]->c);
  }
  if (perturb) C.c.fn[7] = nextafter(C.c.fn[7], INFINITY);
  dx_simd_set((dx_simd_level)level, NULL);
  omp_set_num_threads(threads);
  const double dt = 1e-4, alpha = 0.7, gx = 0.3, gy = -9.81;
  dx_incidence ia = {A.off, A.cidx}, ib = {B.off, B.cidx}, ic = {C.off, C.cidx};
  dx_reduce_ref(&A.p, &A.c, &ia);
  if (gravity) dx_gravity_ref(&A.p, gx, gy);
  dx_integrate_ref(&A.p, dt, alpha);
  dx_advance_params a = {dt, alpha, gravity, gx, gy};
  dx_reduce_advance_ref(&B.p, &B.c, &ib, &a);
  dx_reduce_advance_fast(&C.p, &C.c, &ic, &a);
  size_t d = 0;
  for (int q = 1; q < 3; q++) {
    const dx_particles *x = &A.p, *y = &f[q]->p;
    d += ndiff(x->fx, y->fx, NP) + ndiff(x->fy, y->fy, NP) + ndiff(x->torque, y->torque, NP) +
         ndiff(x->vx, y->vx, NP) + ndiff(x->vy, y->vy, NP) + ndiff(x->omega, y->omega, NP) +
         ndiff(x->x, y->x, NP) + ndiff(x->y, y->y, NP) + ndiff(x->theta, y->theta, NP);
  }
  for (int q = 0; q < 3; q++) release(f[q]);
  dx_simd_set(DX_SIMD_AUTO, NULL);
  return d;
}

DX_TEST(one_pass_over_each_particle_equals_the_stages_apart) {
  for (int level = DX_SIMD_NONE; level <= (int)dx_simd_best(); level++)
    for (int threads = 1; threads <= 2; threads++)
      for (int g = 0; g < 2; g++) {
        size_t d = advance_diff(level, threads, g, 0);
        DX_EXPECT_MSG(d == 0, "simd %s, %d threads, gravity %d: %zu values differ",
                      dx_simd_name((dx_simd_level)level), threads, g, d);
      }
  /* made to differ: one contact's force one ulp off reaches its
   * particles' sums (the sums may round part of it away) */
  size_t d = advance_diff((int)dx_simd_best(), 2, 1, 1);
  DX_EXPECT_MSG(d > 0, "a one-ulp force difference went unnoticed");
}

DX_TEST(forces_obey_the_laws) {
  /* one contact: the numbers of the poly and energy laws by hand */
  static fixture F;
  rng = 1;
  fill(&F);
  F.c.count = 1;
  F.c.i[0] = 1, F.c.j[0] = 2;
  F.p.vx[1] = F.p.vy[1] = F.p.omega[1] = F.p.vx[2] = F.p.vy[2] = F.p.omega[2] = 0;
  F.ov.area[0] = 1e-4, F.ov.chord[0] = 0.2, F.ov.nx[0] = 1, F.ov.ny[0] = 0;
  F.c.ft[0] = 0, F.c.l0[0] = 0.4, F.kn[0] = 2e7, F.cn[0] = 0, F.c.hold[0] = 0;
  dx_contact_params cp = {DX_LAW_POLY, 1e-4, F.kn, F.ks, F.mu, F.cn, RELEASE};
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.fn[0], 2e7 * 1e-4 / 0.2, 1e-15);
  DX_EXPECT_REL(dx_contact_fx(&F.c, 0), 1e4, 1e-15);
  cp.law = DX_LAW_ENERGY;
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.fn[0], 2e7 * 1e-4 * 0.2 / (0.4 * 0.4), 1e-15);
  /* a particle sunk whole: A/L = 50 m, capped at the smaller bounding radius */
  F.p.radius[1] = 0.3, F.p.radius[2] = 0.05;
  F.ov.area[0] = 1e-2, F.ov.chord[0] = 2e-4;
  cp.law = DX_LAW_POLY;
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.fn[0], 2e7 * 0.05, 1e-15);
  dx_forces_fast(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.fn[0], 2e7 * 0.05, 1e-15);
  F.ov.area[0] = 1e-4, F.ov.chord[0] = 0.2;
  cp.law = DX_LAW_ENERGY;
  /* tangential slip: j moves along t = (0, 1) at 1 m/s for dt: ft = -ks dt,
   * capped at mu fn */
  F.p.vy[2] = 1.0;
  F.ks[0] = 1e7, F.mu[0] = 0.5;
  cp.law = DX_LAW_POLY;
  F.c.ft[0] = 0;
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.ft[0], -1e7 * 1e-4, 1e-15);
  DX_EXPECT_INT(F.c.slip[0], 0);
  F.ks[0] = 1e9;
  F.c.ft[0] = 0;
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.ft[0], -0.5 * 1e4, 1e-15);
  DX_EXPECT_INT(F.c.slip[0], 1);
  /* a held force: 4000 N held, released over RELEASE = 3 steps of age;
   * fel = 1e4 N (kn A / L above, no motion) */
  F.p.vy[2] = 0;
  F.c.ft[0] = 0;
  F.c.hold[0] = 4000.0, F.c.age[0] = 1;
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.fn[0], 1e4 - 4000.0 * 2.0 / 3.0, 1e-15);
  DX_EXPECT_INT(F.c.age[0], 2);
  DX_EXPECT(F.c.hold[0] == 4000.0); /* the record stays until spent */
  F.c.hold[0] = 3e4, F.c.age[0] = 0; /* more than the force: no pull */
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT(F.c.fn[0] == 0.0);
  F.c.age[0] = RELEASE; /* spent: the law's force, and the record cleared */
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT_REL(F.c.fn[0], 1e4, 1e-15);
  DX_EXPECT(F.c.hold[0] == 0.0);
  F.c.hold[0] = 500.0, F.c.age[0] = 0;
  F.ov.area[0] = 0; /* the overlap is gone: so is the inherited part */
  dx_forces_ref(&F.p, &F.ov, &cp, &F.c);
  DX_EXPECT(F.c.fn[0] == 0.0 && F.c.hold[0] == 0.0);
  release(&F);
}
