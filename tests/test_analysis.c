/* engine/analysis/analysis.c: anisotropy fits against contact sets drawn from eqs.
 * 19-21, the contact stress against its rebuild from the anisotropies
 * (eqs. 22-25), friction angles of known tensors, Γ, force classes, line
 * fit, standard deviation, gradation and rotations on data worked by hand;
 * the eq. 25 reading of the force anisotropies and the classes with fixed
 * thresholds on a contact network worked by hand. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/analysis/analysis.h"
#include "harness.h"

#define DEG (M_PI / 180.0)

/* the parameters of eqs. 19-21 */
typedef struct model {
  double a, ta, an, tn, at, tt, f0;
} model;

/* A contact set: normals, forces, branch vectors (malloc'ed, free with
 * set_free). */
typedef struct cset {
  size_t n;
  double *nx, *ny, *fn, *ft, *lx, *ly;
} cset;

static cset set_alloc(size_t n) {
  cset s = {.n = n};
  s.nx = malloc(n * sizeof(double));
  s.ny = malloc(n * sizeof(double));
  s.fn = malloc(n * sizeof(double));
  s.ft = malloc(n * sizeof(double));
  s.lx = malloc(n * sizeof(double));
  s.ly = malloc(n * sizeof(double));
  return s;
}

static void set_free(cset *s) {
  free(s->nx); free(s->ny); free(s->fn); free(s->ft); free(s->lx); free(s->ly);
}

/* Contact k at angle th with forces from eqs. 20-21 and branch l0 n.  Every
 * odd contact is stored the other way round (θ + π, i and j swapped): fn
 * and ft keep their values (see analysis.h), and the fits must not care. */
static void set_contact(cset *s, size_t k, double th, const model *m, double l0) {
  double fn = m->f0 * (1 + m->an * cos(2 * (th - m->tn)));
  double ft = -m->f0 * m->at * sin(2 * (th - m->tt));
  if (k & 1) th += M_PI;
  s->nx[k] = cos(th);
  s->ny[k] = sin(th);
  s->fn[k] = fn;
  s->ft[k] = ft;
  s->lx[k] = l0 * s->nx[k];
  s->ly[k] = l0 * s->ny[k];
}

/* Inverse CDF of E(θ) over one period π of φ = θ - θa:
 * F(φ) = (φ + (a/2) sin 2φ) / π, increasing for a < 1. */
static double inv_cdf(double u, double a) {
  double target = u * M_PI, phi = target;
  for (int it = 0; it < 60; it++) {
    double g = phi + 0.5 * a * sin(2 * phi) - target;
    double dg = 1 + a * cos(2 * phi);
    double step = g / dg;
    phi -= step;
    if (fabs(step) < 1e-15) break;
  }
  return phi;
}

/* Stratified draw: u_k = (k + 1/2)/n through the inverse CDF. */
static cset draw_stratified(size_t n, const model *m, double l0) {
  cset s = set_alloc(n);
  for (size_t k = 0; k < n; k++)
    set_contact(&s, k, m->ta + inv_cdf((k + 0.5) / (double)n, m->a), m, l0);
  return s;
}

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double rng_uniform(void) { /* xorshift64*, [0, 1) */
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return (double)((rng_state * 0x2545f4914f6cdd1dull) >> 11) * 0x1.0p-53;
}

/* Independent draw by rejection from E(θ) on [0, 2π). */
static cset draw_random(size_t n, const model *m, double l0) {
  cset s = set_alloc(n);
  for (size_t k = 0; k < n;) {
    double th = 2 * M_PI * rng_uniform();
    if (rng_uniform() * (1 + m->a) <= 1 + m->a * cos(2 * (th - m->ta))) {
      set_contact(&s, k, th, m, l0);
      k++;
    }
  }
  return s;
}

/* difference of two directions modulo π, in [0, π/2] */
static double dir_diff(double x, double y) {
  double d = fmod(fabs(x - y), M_PI);
  return d > M_PI / 2 ? M_PI - d : d;
}

static void expect_fit(const dx_anisotropy *r, const model *m, double tol, double tol_dir,
                       const char *what) {
  DX_EXPECT_MSG(fabs(r->a - m->a) <= tol, "%s: a %.8f, want %.8f", what, r->a, m->a);
  DX_EXPECT_MSG(fabs(r->an - m->an) <= tol, "%s: an %.8f, want %.8f", what, r->an, m->an);
  DX_EXPECT_MSG(fabs(r->at - m->at) <= tol, "%s: at %.8f, want %.8f", what, r->at, m->at);
  DX_EXPECT_MSG(fabs(r->f0 - m->f0) <= tol * m->f0, "%s: f0 %.8f, want %.8f", what, r->f0, m->f0);
  /* θa is undefined for an isotropic fabric */
  DX_EXPECT_MSG(m->a == 0 || dir_diff(r->theta_a, m->ta) <= tol_dir, "%s: theta_a %.6f deg, want %.6f",
                what, r->theta_a / DEG, m->ta / DEG);
  DX_EXPECT_MSG(dir_diff(r->theta_n, m->tn) <= tol_dir, "%s: theta_n %.6f deg, want %.6f",
                what, r->theta_n / DEG, m->tn / DEG);
  DX_EXPECT_MSG(dir_diff(r->theta_t, m->tt) <= tol_dir, "%s: theta_t %.6f deg, want %.6f",
                what, r->theta_t / DEG, m->tt / DEG);
  DX_EXPECT(r->theta_a >= 0 && r->theta_a < M_PI);
  DX_EXPECT(r->theta_n >= 0 && r->theta_n < M_PI);
  DX_EXPECT(r->theta_t >= 0 && r->theta_t < M_PI);
}

/* Four directions φ0 + kπ/4 with multiplicities 6, 5, 2, 3 are exactly the
 * density 1 + A cos 2(θ-φ0) + B sin 2(θ-φ0) with A = 1/2, B = 1/4, and the
 * four-point rule integrates every harmonic up to 3 (cos 2mθ, m < 4) that
 * the closed forms involve: the fits are exact. */
static cset constructed_set(double phi0, const model *m, double l0, model *truth) {
  static const int mult[4] = {6, 5, 2, 3};
  cset s = set_alloc(16);
  size_t k = 0;
  for (int d = 0; d < 4; d++)
    for (int r = 0; r < mult[d]; r++, k++) set_contact(&s, k, phi0 + d * M_PI / 4, m, l0);
  *truth = *m;
  truth->a = hypot(0.5, 0.25);
  truth->ta = fmod(phi0 + 0.5 * atan2(0.25, 0.5) + M_PI, M_PI);
  return s;
}

DX_TEST(fit_exact_on_constructed_set) {
  model m = {0, 0, 0.6, 0, 0.15, 20 * DEG, 2500.0}, truth;
  double phi0s[] = {0.0, 33 * DEG, 100 * DEG, 179 * DEG};
  for (int p = 0; p < 4; p++) {
    /* θn 25° off the fabric direction θa = φ0 + 13.28°: non-coaxial, yet
     * coupled enough that <fn> is well away from f0 */
    m.tn = fmod(phi0s[p] + 0.5 * atan2(0.25, 0.5) + 25 * DEG, M_PI);
    cset s = constructed_set(phi0s[p], &m, 0.1, &truth);
    dx_anisotropy r;
    dx_error e = {0};
    DX_EXPECT_INT(dx_anisotropy_fit(s.n, s.nx, s.ny, s.fn, s.ft, &r, &e), DX_OK);
    expect_fit(&r, &truth, 1e-12, 1e-11, "constructed");
    /* The set is built so that <fn> = f0 (1 + a an cos 2(θa-θn)/2) is far
     * from f0: an f0 taken as <fn> fails the 1e-12 check above by far. */
    double coupling = 0.5 * truth.a * truth.an * cos(2 * (truth.ta - truth.tn));
    DX_EXPECT_REL(r.fn_mean, truth.f0 * (1 + coupling), 1e-12);
    DX_EXPECT_MSG(fabs(r.fn_mean - truth.f0) > 0.02 * truth.f0,
                  "the set does not separate f0 from <fn> (%g vs %g)", r.fn_mean, truth.f0);
    set_free(&s);
  }
}

/* What the fits give when f0 is replaced by <fn>: the biased an that the
 * correction avoids (DESIGN §6).  Used to show the check can fail. */
static double an_with_mean_fn(const cset *s) {
  double c2 = 0, s2 = 0, S0 = 0, Sc = 0, Ss = 0;
  for (size_t k = 0; k < s->n; k++) {
    double c = s->nx[k] * s->nx[k] - s->ny[k] * s->ny[k], sn = 2 * s->nx[k] * s->ny[k];
    c2 += c; s2 += sn; S0 += s->fn[k]; Sc += s->fn[k] * c; Ss += s->fn[k] * sn;
  }
  double A = 2 * c2 / s->n, B = 2 * s2 / s->n, f0 = S0 / s->n;
  return hypot(2 * Sc / s->n / f0 - A, 2 * Ss / s->n / f0 - B);
}

DX_TEST(fit_recovers_model_from_large_stratified_sample) {
  /* includes directions near the 0/π wrap and non-coaxial directions */
  model ms[] = {
      {0.30, 60 * DEG, 0.45, 40 * DEG, 0.12, 130 * DEG, 1.0e4},
      {0.55, 178 * DEG, 0.20, 2 * DEG, 0.30, 90 * DEG, 3.0e5},
      {0.10, 90 * DEG, 0.60, 95 * DEG, 0.05, 10 * DEG, 50.0},
      {0.00, 0, 0.25, 135 * DEG, 0.20, 45 * DEG, 1.0},
  };
  for (size_t q = 0; q < sizeof ms / sizeof ms[0]; q++) {
    cset s = draw_stratified(200000, &ms[q], 0.05);
    dx_anisotropy r;
    DX_EXPECT_INT(dx_anisotropy_fit(s.n, s.nx, s.ny, s.fn, s.ft, &r, NULL), DX_OK);
    /* directions are only defined to within tol / amplitude */
    expect_fit(&r, &ms[q], 1e-3, 1e-3 / fmax(0.05, fmin(ms[q].a, fmin(ms[q].an, ms[q].at))),
               "stratified");
    if (q == 0 || q == 1) {
      /* the uncorrected estimate is off by much more than the tolerance */
      double biased = an_with_mean_fn(&s);
      DX_EXPECT_MSG(fabs(biased - ms[q].an) > 1e-2, "model %zu: an with <fn> = %g, true %g", q,
                    biased, ms[q].an);
    }
    /* the eq. 25 reading is that uncorrected estimate, computed here on
     * its own */
    dx_anisotropy r25;
    DX_EXPECT_INT(dx_anisotropy_fit_eq25(s.n, s.nx, s.ny, s.fn, s.ft, &r25, NULL), DX_OK);
    DX_EXPECT_REL(r25.an, an_with_mean_fn(&s), 1e-9);
    set_free(&s);
  }
}

DX_TEST(fit_recovers_model_from_random_sample) {
  /* Independent draws: the estimate of A = 2<cos 2θ> has a standard error
   * of about 2 sqrt(0.5/N) = 1.0e-3 at N = 2e6; allow 4 of them. */
  model m = {0.35, 75 * DEG, 0.40, 50 * DEG, 0.15, 120 * DEG, 1.0e5};
  size_t n = 2000000;
  cset s = draw_random(n, &m, 0.05);
  dx_anisotropy r;
  DX_EXPECT_INT(dx_anisotropy_fit(s.n, s.nx, s.ny, s.fn, s.ft, &r, NULL), DX_OK);
  double se = 2 * sqrt(0.5 / (double)n);
  expect_fit(&r, &m, 4 * se, 4 * se / m.at, "random");
  set_free(&s);
}

DX_TEST(fit_is_invariant_to_contact_orientation) {
  model m = {0.3, 60 * DEG, 0.45, 40 * DEG, 0.12, 130 * DEG, 1.0e4};
  cset s = draw_stratified(1000, &m, 0.05);
  dx_anisotropy r1, r2;
  DX_EXPECT_INT(dx_anisotropy_fit(s.n, s.nx, s.ny, s.fn, s.ft, &r1, NULL), DX_OK);
  /* swapping i and j of every contact: n -> -n, fn and ft unchanged */
  for (size_t k = 0; k < s.n; k++) { s.nx[k] = -s.nx[k]; s.ny[k] = -s.ny[k]; }
  DX_EXPECT_INT(dx_anisotropy_fit(s.n, s.nx, s.ny, s.fn, s.ft, &r2, NULL), DX_OK);
  DX_EXPECT_NEAR(r2.a, r1.a, 1e-14);
  DX_EXPECT_NEAR(r2.an, r1.an, 1e-14);
  DX_EXPECT_NEAR(r2.at, r1.at, 1e-14);
  DX_EXPECT_NEAR(r2.theta_t, r1.theta_t, 1e-12);
  /* but reversing ft (the other tangent convention) turns θt by 90°:
   * the convention matters and is the one of eq. 21 */
  for (size_t k = 0; k < s.n; k++) s.ft[k] = -s.ft[k];
  DX_EXPECT_INT(dx_anisotropy_fit(s.n, s.nx, s.ny, s.fn, s.ft, &r2, NULL), DX_OK);
  DX_EXPECT_NEAR(dir_diff(r2.theta_t, r1.theta_t), M_PI / 2, 1e-9);
  set_free(&s);
}

DX_TEST(tangential_sign_matches_eq21_and_eq24) {
  /* One contact along x (n = (1,0), t = (0,1)), ft = +1 N on j, branch
   * (1 m, 0): f ⊗ l has only the 21 entry, 1 N m; symmetric σ12 = 0.5/A. */
  double nx = 1, ny = 0, fn = 0, ft = 1, lx = 1, ly = 0, skew;
  dx_stress2 s = dx_contact_stress(1, &nx, &ny, &fn, &ft, &lx, &ly, 2.0, &skew);
  DX_EXPECT_NEAR(s.s12, 0.25, 1e-15);
  DX_EXPECT_NEAR(s.s11, 0, 1e-15);
  DX_EXPECT_NEAR(skew, -0.25, 1e-15);
  /* eq. 21 at θ = 0: ft = f0 at sin 2θt > 0 for θt in (0, 90°), and eq. 24
   * then gives σ12 ∝ at sin 2θt > 0: same sign as above.  On a full set
   * with only tangential anisotropy the contact stress and eq. 24 agree. */
  model m = {0.0, 0, 0.0, 0, 0.3, 30 * DEG, 100.0}, truth;
  cset c = constructed_set(0.0, &m, 0.2, &truth);
  dx_anisotropy r;
  DX_EXPECT_INT(dx_anisotropy_fit(c.n, c.nx, c.ny, c.fn, c.ft, &r, NULL), DX_OK);
  DX_EXPECT_NEAR(r.at, 0.3, 1e-12);
  DX_EXPECT_NEAR(r.theta_t, 30 * DEG, 1e-12);
  double area = 1.5;
  dx_stress2 direct = dx_contact_stress(c.n, c.nx, c.ny, c.fn, c.ft, c.lx, c.ly, area, NULL);
  double P = dx_anisotropy_pressure(c.n, area, dx_mean_branch_length(c.n, c.lx, c.ly), r.f0);
  dx_stress2 rebuilt = dx_stress_from_anisotropy(&r, P);
  DX_EXPECT(direct.s12 > 0);
  DX_EXPECT_REL(rebuilt.s12, direct.s12, 1e-12);
  DX_EXPECT_REL(rebuilt.s11, direct.s11, 1e-12);
  DX_EXPECT_REL(rebuilt.s22, direct.s22, 1e-12);
  set_free(&c);
}

static double stress_rel_diff(dx_stress2 a, dx_stress2 b) {
  double d = hypot(hypot(a.s11 - b.s11, a.s22 - b.s22), M_SQRT2 * (a.s12 - b.s12));
  return d / hypot(hypot(b.s11, b.s22), M_SQRT2 * b.s12);
}

static double rebuild_error(const cset *s, double area) {
  dx_anisotropy r;
  if (dx_anisotropy_fit(s->n, s->nx, s->ny, s->fn, s->ft, &r, NULL) != DX_OK) return NAN;
  dx_stress2 direct = dx_contact_stress(s->n, s->nx, s->ny, s->fn, s->ft, s->lx, s->ly, area, NULL);
  double P = dx_anisotropy_pressure(s->n, area, dx_mean_branch_length(s->n, s->lx, s->ly), r.f0);
  return stress_rel_diff(dx_stress_from_anisotropy(&r, P), direct);
}

DX_TEST(stress_rebuild_equals_contact_stress_for_constant_branch) {
  model m = {0.35, 75 * DEG, 0.40, 50 * DEG, 0.15, 120 * DEG, 1.0e5}, truth;
  cset s = draw_random(100000, &m, 0.05);
  double err1 = rebuild_error(&s, 250.0);
  DX_EXPECT_MSG(err1 < 1e-3, "random set, l = l0 n: rel diff %g", err1);
  set_free(&s);
  cset c = constructed_set(20 * DEG, &m, 0.05, &truth);
  double err2 = rebuild_error(&c, 0.1);
  DX_EXPECT_MSG(err2 < 1e-12, "constructed set: rel diff %g", err2);
  set_free(&c);
  /* With l = l0 n the rebuild is an identity for any forces (docs/
   * analysis.md), so perturbing forces cannot break it; the comparison does
   * fail when one branch length differs from the others. */
  cset d = draw_stratified(1000, &m, 0.05);
  d.lx[0] *= 10;
  d.ly[0] *= 10;
  double err3 = rebuild_error(&d, 1.0);
  DX_EXPECT_MSG(err3 > 1e-3, "one branch x10: rel diff %g should be visible", err3);
  set_free(&d);
}

DX_TEST(stress_rebuild_with_varying_branch_lengths) {
  /* Characterisation reported in docs/analysis.md: how far eqs. 22-25 are
   * from the contact stress when |l| varies or l is not along n. */
  model m = {0.35, 75 * DEG, 0.40, 50 * DEG, 0.15, 120 * DEG, 1.0e5};
  size_t n = 200000;
  cset s = draw_random(n, &m, 0.05);
  double base[2];
  /* (1) |l| uniform in [0.5, 1.5] l0, independent of direction and force */
  for (size_t k = 0; k < n; k++) {
    double f = 0.5 + rng_uniform();
    s.lx[k] = 0.05 * f * s.nx[k];
    s.ly[k] = 0.05 * f * s.ny[k];
  }
  base[0] = rebuild_error(&s, 250.0);
  /* (2) |l| = l0 (1 + 0.3 cos 2(θ - θa)): longer branches along the fabric
   * direction (elongated particles aligned with it) */
  for (size_t k = 0; k < n; k++) {
    double th = atan2(s.ny[k], s.nx[k]);
    double f = 1 + 0.3 * cos(2 * (th - m.ta));
    s.lx[k] = 0.05 * f * s.nx[k];
    s.ly[k] = 0.05 * f * s.ny[k];
  }
  base[1] = rebuild_error(&s, 250.0);
  /* (3) |l| = l0 but l turned off n by a uniform angle in ±20° (angular
   * particles: the centroid line is not the contact normal) */
  for (size_t k = 0; k < n; k++) {
    double th = atan2(s.ny[k], s.nx[k]) + (2 * rng_uniform() - 1) * 20 * DEG;
    s.lx[k] = 0.05 * cos(th);
    s.ly[k] = 0.05 * sin(th);
  }
  double turned = rebuild_error(&s, 250.0);
  fprintf(stderr, "  rebuild rel. error: |l| uniform +-50%% %.2e, |l| ~ 1+0.3cos2(th-tha) %.2e, "
          "l turned +-20 deg %.2e\n", base[0], base[1], turned);
  /* Independent lengths only add sampling noise; lengths correlated with
   * direction change the stress by O(0.3 a) and the rebuild misses it. */
  DX_EXPECT_MSG(base[0] < 5e-3, "independent lengths: %g", base[0]);
  DX_EXPECT_MSG(base[1] > 2e-2, "correlated lengths: %g", base[1]);
  DX_EXPECT_MSG(turned > 1e-3 && turned < 5e-2, "turned branches: %g", turned);
  set_free(&s);
}

DX_TEST(friction_angle_of_known_tensors) {
  /* σ1 = 3, σ2 = 1: sin φ = 2/4 -> 30°, whatever the principal direction */
  for (double al = 0; al < M_PI; al += 0.3) {
    dx_stress2 s = {2 + cos(2 * al), 2 - cos(2 * al), sin(2 * al)};
    DX_EXPECT_NEAR(dx_friction_angle(s), 30 * DEG, 1e-12);
    double s1, s2, d1;
    dx_principal_stress(s, &s1, &s2, &d1);
    DX_EXPECT_NEAR(s1, 3, 1e-12);
    DX_EXPECT_NEAR(s2, 1, 1e-12);
    DX_EXPECT_NEAR(dir_diff(d1, al), 0, 1e-12);
  }
  /* pure shear about a mean p: sin φ = τ / p */
  dx_stress2 sh = {2e6, 2e6, 1e6};
  DX_EXPECT_NEAR(dx_friction_angle(sh), asin(0.5), 1e-12);
  /* a tensile mean stress has no friction angle */
  dx_stress2 t = {-1, -1, 0.1};
  DX_EXPECT(isnan(dx_friction_angle(t)));
}

DX_TEST(micro_friction_angles) {
  /* coaxial directions: eqs. 22-24 + 26 reduce to eq. 27 exactly */
  dx_anisotropy co = {.a = 0.3, .theta_a = 50 * DEG, .an = 0.5, .theta_n = 50 * DEG,
                      .at = 0.2, .theta_t = 50 * DEG, .f0 = 1};
  dx_micro_friction f = dx_micro_friction_angles(&co);
  DX_EXPECT_NEAR(f.rb, asin(0.5 * 1.0 / (1 + 0.5 * 0.15)), 1e-14);
  DX_EXPECT_NEAR(f.rb_simple, asin(0.5), 1e-14);
  DX_EXPECT_NEAR(f.wang, f.rb, 1e-12);
  /* non-coaxial: eq. 26 by hand from eqs. 22-24 with P = 1:
   * a = 0.3 @ 90°, an = 0.5 @ 45°, at = 0.2 @ 45°:
   * coupling 0.5*0.3*0.5*cos(90°) = 0, c = -0.3, s = 0.7,
   * s11 = 1 - 0.15, s22 = 1 + 0.15, s12 = 0.35 -> sin φ = hypot(.15,.35) */
  dx_anisotropy nc = {.a = 0.3, .theta_a = 90 * DEG, .an = 0.5, .theta_n = 45 * DEG,
                      .at = 0.2, .theta_t = 45 * DEG, .f0 = 1};
  f = dx_micro_friction_angles(&nc);
  DX_EXPECT_NEAR(f.wang, asin(hypot(0.15, 0.35)), 1e-12);
  DX_EXPECT(f.wang < f.rb - 0.05);
  /* anisotropies too large for eq. 27 simplified: no real angle */
  dx_anisotropy big = {.a = 0.9, .an = 0.9, .at = 0.5};
  DX_EXPECT(isnan(dx_micro_friction_angles(&big).rb_simple));
}

DX_TEST(participation_number) {
  double eq[1000];
  for (int k = 0; k < 1000; k++) eq[k] = 42.0;
  DX_EXPECT_NEAR(dx_participation_number(1000, eq), 1.0, 1e-12);
  /* one force dominates: Γ -> 1/N */
  eq[0] = 1e9;
  DX_EXPECT_REL(dx_participation_number(1000, eq), 1.0 / 1000, 1e-4);
  double one[4] = {5, 0, 0, 0};
  DX_EXPECT_NEAR(dx_participation_number(4, one), 0.25, 1e-15);
  double f3[3] = {1, 2, 3}; /* (Σf)² / (N Σf²) = 36 / 42 */
  DX_EXPECT_NEAR(dx_participation_number(3, f3), 36.0 / 42.0, 1e-15);
  DX_EXPECT(isnan(dx_participation_number(0, f3)));
  double z[2] = {0, 0};
  DX_EXPECT(isnan(dx_participation_number(2, z)));
}

DX_TEST(force_classes) {
  double fn[6] = {1, 1, 1, 1, 10, 2.5}; /* mean 16.5/6 = 2.75 */
  size_t cnt[3];
  uint8_t cls[6];
  DX_EXPECT_NEAR(dx_force_classes(6, fn, cnt, cls), 2.75, 1e-15);
  DX_EXPECT_INT(cnt[DX_CLASS_WEAK], 5);
  DX_EXPECT_INT(cnt[DX_CLASS_MEDIUM], 0);
  DX_EXPECT_INT(cnt[DX_CLASS_STRONG], 1);
  DX_EXPECT_INT(cls[4], DX_CLASS_STRONG);
  DX_EXPECT_INT(cls[5], DX_CLASS_WEAK);
  /* the bounds themselves are medium: fn = <fn> and fn = 2<fn> */
  double b[4] = {0, 1, 2, 1}; /* mean 1 */
  dx_force_classes(4, b, cnt, cls);
  DX_EXPECT_INT(cls[0], DX_CLASS_WEAK);
  DX_EXPECT_INT(cls[1], DX_CLASS_MEDIUM);
  DX_EXPECT_INT(cls[2], DX_CLASS_MEDIUM);
  DX_EXPECT_INT(cnt[1], 3);
}

/* The section 5 statistics beside the existing ones, on four contacts
 * worked by hand (θ from the normals; k1 is stored the other way round and
 * k2's normal is not unit length: only the direction counts):
 *
 *   k  normal   θ    cos2θ sin2θ  fn  ft
 *   0  ( 1, 0)   0°    1     0    6    1
 *   1  (-2, 0) 180°    1     0    2   -1
 *   2  ( 1, 1)  45°    0     1    4    2
 *   3  ( 0, 1)  90°   -1     0    1    0
 *
 * A = 2<cos2θ> = 2(1/4) = 0.5, B = 2<sin2θ> = 0.5, a = √0.5, θa = 22.5°.
 * S0 = <fn> = 13/4 = 3.25 N, Sc = <fn cos2θ> = 7/4, Ss = <fn sin2θ> = 1,
 * Tc = <ft cos2θ> = 0, Ts = <ft sin2θ> = 1/2.
 * eq. 25 reading, f0 = <fn> = 13/4:
 *   An = 2 Sc/f0 - A = 14/13 - 1/2 = 15/26, Bn = 2 Ss/f0 - B = 8/13 - 1/2 = 3/26,
 *   an = √234/26 = 0.58835, θn = ½ atan2(3, 15) = 5.6550°;
 *   at cos2θt = -2 Ts/f0 = -4/13, at sin2θt = 2 Tc/f0 = 0: at = 4/13, θt = 90°.
 * fit (eqs. 19-20 solved for f0): f0 = (S0 - A Sc - B Ss)/(1 - a²/2)
 *   = (3.25 - 0.875 - 0.5)/0.75 = 2.5 N, An = 1.4 - 0.5 = 0.9, Bn = 0.8 - 0.5 = 0.3,
 *   an = √0.9 = 0.94868, at = 1/2.5 = 0.4: the two readings differ by far here. */
static const double H_NX[4] = {1, -2, 1, 0}, H_NY[4] = {0, 0, 1, 1};
static const double H_FN[4] = {6, 2, 4, 1}, H_FT[4] = {1, -1, 2, 0};

DX_TEST(eq25_fit_on_a_network_worked_by_hand) {
  dx_anisotropy r, fit;
  dx_error e = {0};
  DX_EXPECT_INT(dx_anisotropy_fit_eq25(4, H_NX, H_NY, H_FN, H_FT, &r, &e), DX_OK);
  DX_EXPECT_NEAR(r.a, sqrt(0.5), 1e-15);
  DX_EXPECT_NEAR(r.theta_a, 22.5 * DEG, 1e-15);
  DX_EXPECT_NEAR(r.fn_mean, 3.25, 1e-15);
  DX_EXPECT_NEAR(r.f0, 3.25, 1e-15);
  DX_EXPECT_NEAR(r.an, sqrt(234.0) / 26, 1e-15);
  DX_EXPECT_NEAR(r.theta_n, 0.5 * atan2(3, 15), 1e-15);
  DX_EXPECT_NEAR(r.at, 4.0 / 13, 1e-15);
  DX_EXPECT_NEAR(r.theta_t, 90 * DEG, 1e-15);
  DX_EXPECT_INT(dx_anisotropy_fit(4, H_NX, H_NY, H_FN, H_FT, &fit, &e), DX_OK);
  DX_EXPECT_NEAR(fit.f0, 2.5, 1e-14);
  DX_EXPECT_NEAR(fit.an, sqrt(0.9), 1e-14);
  DX_EXPECT_NEAR(fit.at, 0.4, 1e-14);
  /* same fabric and θt; at scales by f0 / <fn> */
  DX_EXPECT_NEAR(fit.a, r.a, 0);
  DX_EXPECT_NEAR(fit.theta_t, r.theta_t, 1e-15);
  DX_EXPECT_NEAR(r.at, fit.at * fit.f0 / r.f0, 1e-15);
  /* eqs. 22-25 with unit branches along n and area 1 (N l0 / 2A = 2): the
   * contact stress is 2 (S0 + Sc - Ts, S0 - Sc + Ts, Ss + Tc) = (9, 4, 2);
   * the fit rebuilds it, the eq. 25 values add 2 (A Sc + B Ss - a² S0/2)
   * = 2 (0.875 + 0.5 - 0.8125) = 1.125 to s11 and s22 */
  double ux[4] = {1, -1, M_SQRT1_2, 0}, uy[4] = {0, 0, M_SQRT1_2, 1};
  dx_stress2 sc = dx_contact_stress(4, ux, uy, H_FN, H_FT, ux, uy, 1.0, NULL);
  DX_EXPECT_NEAR(sc.s11, 9, 1e-14);
  DX_EXPECT_NEAR(sc.s22, 4, 1e-14);
  DX_EXPECT_NEAR(sc.s12, 2, 1e-14);
  dx_stress2 sf = dx_stress_from_anisotropy(&fit, dx_anisotropy_pressure(4, 1.0, 1.0, fit.f0));
  DX_EXPECT_NEAR(sf.s11, 9, 1e-13);
  DX_EXPECT_NEAR(sf.s22, 4, 1e-13);
  DX_EXPECT_NEAR(sf.s12, 2, 1e-13);
  dx_stress2 s25 = dx_stress_from_anisotropy(&r, dx_anisotropy_pressure(4, 1.0, 1.0, r.f0));
  DX_EXPECT_NEAR(s25.s11, 9 + 1.125, 1e-13);
  DX_EXPECT_NEAR(s25.s22, 4 + 1.125, 1e-13);
  DX_EXPECT_NEAR(s25.s12, 2, 1e-13);
  /* no a < √2 condition: all contacts horizontal (a = 2) still has an
   * eq. 25 reading; no compression has none */
  double nx[3] = {1, -1, 1}, ny[3] = {0, 0, 0}, fn[3] = {1, 2, 3}, z[3] = {0, 0, 0};
  DX_EXPECT_INT(dx_anisotropy_fit_eq25(3, nx, ny, fn, NULL, &r, &e), DX_OK);
  /* <fn> = 2, Sc = 2: An = 2·2/2 - 2 = 0 */
  DX_EXPECT_NEAR(r.an, 0, 1e-15);
  DX_EXPECT_NEAR(r.at, 0, 0);
  DX_EXPECT_INT(dx_anisotropy_fit_eq25(3, nx, ny, z, NULL, &r, &e), DX_ERR_NUMERIC);
  DX_EXPECT(isnan(r.an) && !isnan(r.a));
  DX_EXPECT(strstr(e.message, "eq. 25") != NULL);
  DX_EXPECT_INT(dx_anisotropy_fit_eq25(0, NULL, NULL, fn, NULL, &r, &e), DX_ERR_NUMERIC);
}

/* The fixed-threshold classes on the same network: with <fn>_0 = 2 N
 * (chosen, not the set's 3.25 N), strong fn > 4, weak fn < 2: 6 strong,
 * 2 and 4 medium (the bounds), 1 weak; Σ fn = 13: shares 6/13, 6/13, 1/13.
 * The moving thresholds of dx_force_classes (<fn> = 3.25: strong > 6.5,
 * weak < 3.25) give 0 strong, 2 medium (6, 4), 2 weak (2, 1). */
DX_TEST(force_classes_with_fixed_thresholds) {
  size_t cnt[3];
  double share[3];
  uint8_t cls[4];
  dx_error e = {0};
  DX_EXPECT_INT(dx_force_classes_fixed(4, H_FN, 2.0, cnt, share, cls, &e), DX_OK);
  DX_EXPECT_INT(cnt[DX_CLASS_STRONG], 1);
  DX_EXPECT_INT(cnt[DX_CLASS_MEDIUM], 2);
  DX_EXPECT_INT(cnt[DX_CLASS_WEAK], 1);
  DX_EXPECT_INT(cls[0], DX_CLASS_STRONG);
  DX_EXPECT_INT(cls[1], DX_CLASS_MEDIUM);
  DX_EXPECT_INT(cls[2], DX_CLASS_MEDIUM);
  DX_EXPECT_INT(cls[3], DX_CLASS_WEAK);
  DX_EXPECT_NEAR(share[DX_CLASS_STRONG], 6.0 / 13, 1e-15);
  DX_EXPECT_NEAR(share[DX_CLASS_MEDIUM], 6.0 / 13, 1e-15);
  DX_EXPECT_NEAR(share[DX_CLASS_WEAK], 1.0 / 13, 1e-15);
  DX_EXPECT_NEAR(dx_force_classes(4, H_FN, cnt, NULL), 3.25, 1e-15);
  DX_EXPECT_INT(cnt[DX_CLASS_STRONG], 0);
  DX_EXPECT_INT(cnt[DX_CLASS_MEDIUM], 2);
  DX_EXPECT_INT(cnt[DX_CLASS_WEAK], 2);
  /* the reference equal to the set's own mean gives dx_force_classes' counts */
  size_t c2[3];
  DX_EXPECT_INT(dx_force_classes_fixed(4, H_FN, 3.25, c2, NULL, NULL, &e), DX_OK);
  for (int k = 0; k < 3; k++) DX_EXPECT_INT(c2[k], cnt[k]);
  /* no reference: an error, nothing counted */
  DX_EXPECT_INT(dx_force_classes_fixed(4, H_FN, NAN, cnt, share, NULL, &e), DX_ERR_NUMERIC);
  DX_EXPECT(cnt[0] == 0 && cnt[1] == 0 && cnt[2] == 0 && isnan(share[2]));
  DX_EXPECT_INT(dx_force_classes_fixed(4, H_FN, 0.0, cnt, NULL, NULL, &e), DX_ERR_NUMERIC);
  /* no force at all: counted, shares undefined */
  double z[2] = {0, 0};
  DX_EXPECT_INT(dx_force_classes_fixed(2, z, 1.0, cnt, share, NULL, &e), DX_OK);
  DX_EXPECT_INT(cnt[DX_CLASS_WEAK], 2);
  DX_EXPECT(isnan(share[0]));
}

DX_TEST(line_fit_and_stddev) {
  double x[4] = {0, 1, 2, 3}, y[4] = {0, 1, 1, 3};
  dx_line l;
  DX_EXPECT_INT(dx_line_fit(4, x, y, &l, NULL), DX_OK);
  /* by hand: sxx = 5, sxy = 4.5, syy = 4.75, SSE = 0.7 */
  DX_EXPECT_NEAR(l.slope, 0.9, 1e-14);
  DX_EXPECT_NEAR(l.intercept, -0.1, 1e-14);
  DX_EXPECT_NEAR(l.r2, 1 - 0.7 / 4.75, 1e-14);
  /* exact line far from the origin (a displacement profile in m) */
  double h[5], u[5];
  for (int k = 0; k < 5; k++) { h[k] = 1000 + 0.5 * k; u[k] = -3e-3 * h[k] + 7.0; }
  DX_EXPECT_INT(dx_line_fit(5, h, u, &l, NULL), DX_OK);
  DX_EXPECT_NEAR(l.slope, -3e-3, 1e-12);
  DX_EXPECT_NEAR(l.intercept, 7.0, 1e-9);
  DX_EXPECT_NEAR(l.r2, 1.0, 1e-12);
  dx_error e = {0};
  double same[3] = {2, 2, 2};
  DX_EXPECT_INT(dx_line_fit(3, same, y, &l, &e), DX_ERR_NUMERIC);
  DX_EXPECT(isnan(l.slope));
  DX_EXPECT_INT(dx_line_fit(1, x, y, &l, &e), DX_ERR_NUMERIC);
  double d[8] = {2, 4, 4, 4, 5, 5, 7, 9};
  DX_EXPECT_NEAR(dx_mean(8, d), 5.0, 1e-15);
  DX_EXPECT_NEAR(dx_stddev(8, d), 2.0, 1e-15);
  DX_EXPECT(isnan(dx_stddev(0, d)));
}

DX_TEST(gradation_curve) {
  double size[4] = {0.1, 0.2, 0.3, 0.4}, mass[4] = {1, 2, 3, 4};
  double sieve[5] = {0.05, 0.1, 0.25, 0.4, 1.0}, pass[5];
  DX_EXPECT_INT(dx_gradation(4, size, mass, 5, sieve, pass, NULL), DX_OK);
  double want[5] = {0, 10, 30, 100, 100};
  for (int k = 0; k < 5; k++) DX_EXPECT_NEAR(pass[k], want[k], 1e-12);
  /* a particle that breaks into two halves of half its size shifts the
   * curve left: more passes at the half size */
  double size2[5] = {0.1, 0.2, 0.3, 0.2, 0.2}, mass2[5] = {1, 2, 3, 2, 2};
  double s2[1] = {0.25}, p2[1];
  DX_EXPECT_INT(dx_gradation(5, size2, mass2, 1, s2, p2, NULL), DX_OK);
  DX_EXPECT_NEAR(p2[0], 70, 1e-12);
  dx_error e = {0};
  double zero[4] = {0, 0, 0, 0}, neg[4] = {1, -1, 1, 1};
  DX_EXPECT_INT(dx_gradation(4, size, zero, 5, sieve, pass, &e), DX_ERR_NUMERIC);
  DX_EXPECT_INT(dx_gradation(4, size, neg, 5, sieve, pass, &e), DX_ERR_NUMERIC);
  DX_EXPECT_NEAR(dx_equal_area_diameter(M_PI * 0.25 * 0.25), 0.5, 1e-15);
}

DX_TEST(rotations) {
  double rot[3] = {0.1, -0.3, 0.2};
  DX_EXPECT_NEAR(dx_mean_abs_rotation(3, rot), 0.2, 1e-15);
  int32_t ci[2] = {0, 1}, cj[2] = {1, 2};
  DX_EXPECT_NEAR(dx_mean_contact_relative_rotation(2, ci, cj, rot), 0.45, 1e-15);
  DX_EXPECT(isnan(dx_mean_abs_rotation(0, rot)));
}

DX_TEST(fit_rejects_degenerate_input) {
  dx_anisotropy r;
  dx_error e = {0};
  DX_EXPECT_INT(dx_anisotropy_fit(0, NULL, NULL, NULL, NULL, &r, &e), DX_ERR_NUMERIC);
  /* all contacts horizontal: a = 2, 1 - a²/2 = -1, f0 undefined */
  double nx[3] = {1, -1, 1}, ny[3] = {0, 0, 0}, fn[3] = {1, 2, 3}, ft[3] = {0, 0, 0};
  DX_EXPECT_INT(dx_anisotropy_fit(3, nx, ny, fn, ft, &r, &e), DX_ERR_NUMERIC);
  DX_EXPECT_NEAR(r.a, 2.0, 1e-15);
  DX_EXPECT(isnan(r.f0) && isnan(r.an));
  DX_EXPECT(strstr(e.message, "a = 2") != NULL);
  double bad[3] = {0, 0, 0};
  DX_EXPECT_INT(dx_anisotropy_fit(3, bad, bad, fn, ft, &r, &e), DX_ERR_NUMERIC);
  DX_EXPECT(strstr(e.message, "contact 0") != NULL);
  /* fabric only: no forces, no error */
  double nx2[2] = {1, 0}, ny2[2] = {0, 1};
  DX_EXPECT_INT(dx_anisotropy_fit(2, nx2, ny2, NULL, NULL, &r, &e), DX_OK);
  DX_EXPECT_NEAR(r.a, 0, 1e-15);
}

/* A square of side a (area a²) squeezed along x by two forces F at the
 * midpoints of its faces: σ11 = F a / a² = F / a, nothing else; a force
 * couple along y at the top and bottom faces adds σ12 (symmetrized). */
DX_TEST(particle_stress_of_a_squeezed_square) {
  const double a = 0.4, F = 3e5, T = 1e5;
  double f1[4] = {F, -F, T, -T}, f2[4] = {0, 0, 0, 0};
  double r1[4] = {-a / 2, a / 2, 0, 0}, r2[4] = {0, 0, -a / 2, a / 2};
  dx_stress2 s = dx_particle_stress(2, f1, f2, r1, r2, a * a);
  DX_EXPECT_NEAR(s.s11, F / a, 1e-9 * F / a);
  DX_EXPECT_NEAR(s.s22, 0, 1e-9 * F / a);
  DX_EXPECT_NEAR(s.s12, 0, 1e-9 * F / a);
  /* shear on the bottom and top faces: f = (T, 0) at r = (0, -a/2) and
   * (-T, 0) at (0, a/2): Σ f1 r2 = -T a, so σ12 = -(1/2)(-T a) / a² = T / (2a) */
  s = dx_particle_stress(4, f1, f2, r1, r2, a * a);
  DX_EXPECT_NEAR(s.s11, F / a, 1e-9 * F / a);
  DX_EXPECT_NEAR(s.s12, 0.5 * T / a, 1e-9 * F / a);
}

/* Summed over every particle of a network, the particle form is the branch
 * form of dx_contact_stress (f on i = -f on j, l = x_j - x_i): a random
 * network of 40 particles and 120 contacts at random points, to rounding. */
DX_TEST(particle_stress_over_all_particles_is_the_contact_stress) {
  enum { NP = 40, NC = 120 };
  double px[NP], py[NP];
  for (int k = 0; k < NP; k++) px[k] = 10 * rng_uniform(), py[k] = 5 * rng_uniform();
  double nx[NC], ny[NC], fn[NC], ft[NC], lx[NC], ly[NC];
  double f1[2 * NC], f2[2 * NC], r1[2 * NC], r2[2 * NC];
  for (int c = 0; c < NC; c++) {
    int i = (int)(rng_uniform() * NP), j = (i + 1 + (int)(rng_uniform() * (NP - 1))) % NP;
    double th = 2 * M_PI * rng_uniform();
    nx[c] = cos(th), ny[c] = sin(th);
    fn[c] = 1e5 * (0.1 + rng_uniform()), ft[c] = 4e4 * (rng_uniform() - 0.5);
    lx[c] = px[j] - px[i], ly[c] = py[j] - py[i];
    /* a contact point anywhere (not on the branch): the identity holds */
    double cx = px[i] + rng_uniform() * lx[c] + 0.3 * (rng_uniform() - 0.5);
    double cy = py[i] + rng_uniform() * ly[c] + 0.3 * (rng_uniform() - 0.5);
    double g1 = fn[c] * nx[c] - ft[c] * ny[c], g2 = fn[c] * ny[c] + ft[c] * nx[c];
    f1[2 * c] = -g1, f2[2 * c] = -g2, r1[2 * c] = cx - px[i], r2[2 * c] = cy - py[i];
    f1[2 * c + 1] = g1, f2[2 * c + 1] = g2, r1[2 * c + 1] = cx - px[j], r2[2 * c + 1] = cy - py[j];
  }
  dx_stress2 b = dx_contact_stress(NC, nx, ny, fn, ft, lx, ly, 50.0, NULL);
  dx_stress2 q = dx_particle_stress(2 * NC, f1, f2, r1, r2, 50.0);
  double sc = fabs(b.s11) + fabs(b.s22) + fabs(b.s12);
  DX_EXPECT_NEAR(q.s11, b.s11, 1e-12 * sc);
  DX_EXPECT_NEAR(q.s22, b.s22, 1e-12 * sc);
  DX_EXPECT_NEAR(q.s12, b.s12, 1e-12 * sc);
  /* and a half of the particles is not the whole: the test can fail */
  dx_stress2 h = dx_particle_stress(NC, f1, f2, r1, r2, 50.0);
  DX_EXPECT(fabs(h.s11 - b.s11) > 1e-3 * sc);
}
