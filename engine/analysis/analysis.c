/* Micromechanics analysis: see engine/analysis/analysis.h for the conventions and
 * docs/analysis.md for the derivations and their checks. */
#include "engine/analysis/analysis.h"

#include <assert.h>
#include <math.h>
#include <stdbool.h>

#include "base/error.h"

/* Direction of a second-order harmonic (c, s) = r (cos 2θ, sin 2θ), folded
 * into [0, π): contacts and principal axes are unoriented. */
static double half_angle(double s, double c) {
  double th = 0.5 * atan2(s, c);
  if (th < 0) th += M_PI;
  if (th >= M_PI) th -= M_PI;
  return th;
}

/* The contact means the closed forms of eqs. 19-21 use: A = 2<cos 2θ>,
 * B = 2<sin 2θ>, S0 = <fn>, Sc, Ss = <fn cos 2θ>, <fn sin 2θ> (N), Tc, Ts =
 * <ft cos 2θ>, <ft sin 2θ> (N).  Fills out->a and out->θa; the force means
 * are 0 when fn (or ft) is NULL. */
typedef struct harmonics {
  double A, B, S0, Sc, Ss, Tc, Ts;
} harmonics;

static dx_status harmonic_means(size_t n, const double *nx, const double *ny, const double *fn,
                                const double *ft, harmonics *h, dx_anisotropy *out,
                                dx_error *err) {
  if (n == 0)
    return dx_error_set(err, DX_ERR_NUMERIC, "anisotropy fit: no contacts");
  /* cos 2θ = (nx² - ny²)/|n|², sin 2θ = 2 nx ny/|n|²: no trigonometry, and
   * both are even in n, so θ and θ + π give the same terms. */
  double c2 = 0, s2 = 0, S0 = 0, Sc = 0, Ss = 0, Tc = 0, Ts = 0;
  for (size_t k = 0; k < n; k++) {
    double r2 = nx[k] * nx[k] + ny[k] * ny[k];
    if (!(r2 > 0) || !isfinite(r2))
      return dx_error_set(err, DX_ERR_NUMERIC,
                          "anisotropy fit: contact %zu has normal (%g, %g)", k, nx[k], ny[k]);
    double c = (nx[k] * nx[k] - ny[k] * ny[k]) / r2, s = 2 * nx[k] * ny[k] / r2;
    c2 += c;
    s2 += s;
    if (fn) {
      S0 += fn[k];
      Sc += fn[k] * c;
      Ss += fn[k] * s;
      if (ft) {
        Tc += ft[k] * c;
        Ts += ft[k] * s;
      }
    }
  }
  double inv = 1.0 / (double)n;
  *h = (harmonics){.A = 2 * c2 * inv, .B = 2 * s2 * inv, .S0 = S0 * inv, .Sc = Sc * inv,
                   .Ss = Ss * inv, .Tc = Tc * inv, .Ts = Ts * inv};
  out->a = hypot(h->A, h->B);
  out->theta_a = half_angle(h->B, h->A);
  if (fn) out->fn_mean = h->S0;
  return DX_OK;
}

/* an, θn and (with ft) at, θt of eqs. 20-21 for a given f0 (N):
 * Sc = f0 (A + An)/2, Ss = f0 (B + Bn)/2, Tc = f0 at sin 2θt / 2,
 * Ts = -f0 at cos 2θt / 2. */
static void force_harmonics(const harmonics *h, double f0, bool with_ft, dx_anisotropy *out) {
  out->f0 = f0;
  double An = 2 * h->Sc / f0 - h->A, Bn = 2 * h->Ss / f0 - h->B;
  out->an = hypot(An, Bn);
  out->theta_n = half_angle(Bn, An);
  if (with_ft) {
    double At = -2 * h->Ts / f0, Bt = 2 * h->Tc / f0;
    out->at = hypot(At, Bt);
    out->theta_t = half_angle(Bt, At);
  } else {
    out->at = 0;
    out->theta_t = 0;
  }
}

static const dx_anisotropy NAN_FIT = {.a = NAN, .theta_a = NAN, .an = NAN, .theta_n = NAN,
                                      .at = NAN, .theta_t = NAN, .f0 = NAN, .fn_mean = NAN};

dx_status dx_anisotropy_fit(size_t n, const double *nx, const double *ny,
                            const double *fn, const double *ft,
                            dx_anisotropy *out, dx_error *err) {
  assert(out && (n == 0 || (nx && ny)));
  *out = NAN_FIT;
  out->n = n;
  harmonics h;
  DX_CHECK(harmonic_means(n, nx, ny, fn, ft, &h, out, err));
  if (!fn) return DX_OK;
  /* <fn> = f0 [1 + a an cos 2(θa - θn)/2] under eqs. 19-20: the fabric and
   * the force harmonics couple, so f0 is not <fn>.  Eliminating an gives
   * f0 (1 - a²/2) = S0 - A Sc - B Ss (DESIGN §6, docs/analysis.md). */
  double den = 1 - 0.5 * (h.A * h.A + h.B * h.B);
  if (!(den > 1e-12))
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "anisotropy fit: fabric anisotropy a = %.6g >= sqrt(2): f0 is "
                        "undefined (contacts almost all in one direction)", out->a);
  double f0 = (h.S0 - h.A * h.Sc - h.B * h.Ss) / den;
  if (!(f0 > 0) || !isfinite(f0))
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "anisotropy fit: f0 = %.6g N is not positive (mean fn %.6g N)", f0, h.S0);
  force_harmonics(&h, f0, ft != NULL, out);
  return DX_OK;
}

dx_status dx_anisotropy_fit_eq25(size_t n, const double *nx, const double *ny,
                                 const double *fn, const double *ft,
                                 dx_anisotropy *out, dx_error *err) {
  assert(out && fn && (n == 0 || (nx && ny)));
  *out = NAN_FIT;
  out->n = n;
  harmonics h;
  DX_CHECK(harmonic_means(n, nx, ny, fn, ft, &h, out, err));
  /* the paper's reading: f0 is the mean contact force itself, so no
   * condition on a (no 1 - a²/2 to divide by) */
  if (!(h.S0 > 0) || !isfinite(h.S0))
    return dx_error_set(err, DX_ERR_NUMERIC, "anisotropy fit (eq. 25): mean fn %.6g N is not positive",
                        h.S0);
  force_harmonics(&h, h.S0, ft != NULL, out);
  return DX_OK;
}

dx_stress2 dx_contact_stress(size_t n, const double *nx, const double *ny,
                             const double *fn, const double *ft,
                             const double *lx, const double *ly, double area,
                             double *skew) {
  assert(area > 0);
  double s11 = 0, s22 = 0, s12 = 0, s21 = 0;
  for (size_t k = 0; k < n; k++) {
    double t = ft ? ft[k] : 0;
    /* f on j: fn n + ft t with t = (-ny, nx) */
    double f1 = fn[k] * nx[k] - t * ny[k];
    double f2 = fn[k] * ny[k] + t * nx[k];
    s11 += f1 * lx[k];
    s22 += f2 * ly[k];
    s12 += f1 * ly[k];
    s21 += f2 * lx[k];
  }
  if (skew) *skew = 0.5 * (s12 - s21) / area;
  return (dx_stress2){s11 / area, s22 / area, 0.5 * (s12 + s21) / area};
}

dx_stress2 dx_particle_stress(size_t n, const double *f1, const double *f2, const double *r1,
                              const double *r2, double area) {
  assert(area > 0);
  double s11 = 0, s22 = 0, s12 = 0;
  for (size_t k = 0; k < n; k++) {
    s11 += f1[k] * r1[k];
    s22 += f2[k] * r2[k];
    s12 += 0.5 * (f1[k] * r2[k] + f2[k] * r1[k]);
  }
  return (dx_stress2){-s11 / area, -s22 / area, -s12 / area};
}

double dx_anisotropy_pressure(size_t n_contacts, double area, double l0, double f0) {
  assert(area > 0);
  return 0.5 * ((double)n_contacts / area) * l0 * f0;
}

double dx_mean_branch_length(size_t n, const double *lx, const double *ly) {
  if (n == 0) return 0;
  double s = 0;
  for (size_t k = 0; k < n; k++) s += hypot(lx[k], ly[k]);
  return s / (double)n;
}

dx_stress2 dx_stress_from_anisotropy(const dx_anisotropy *an, double P) {
  double coupling = 0.5 * an->a * an->an * cos(2 * (an->theta_a - an->theta_n));
  double c = an->a * cos(2 * an->theta_a) + an->an * cos(2 * an->theta_n) +
             an->at * cos(2 * an->theta_t);
  double s = an->a * sin(2 * an->theta_a) + an->an * sin(2 * an->theta_n) +
             an->at * sin(2 * an->theta_t);
  return (dx_stress2){P * (1 + coupling + 0.5 * c), P * (1 + coupling - 0.5 * c), P * 0.5 * s};
}

void dx_principal_stress(dx_stress2 s, double *s1, double *s2, double *dir1) {
  double m = 0.5 * (s.s11 + s.s22);
  double r = hypot(0.5 * (s.s11 - s.s22), s.s12);
  if (s1) *s1 = m + r;
  if (s2) *s2 = m - r;
  /* tan 2α = 2 s12 / (s11 - s22) for the major axis */
  if (dir1) *dir1 = half_angle(2 * s.s12, s.s11 - s.s22);
}

/* asin of a ratio that must lie in [0, 1] to be a friction angle */
static double asin_or_nan(double num, double den) {
  if (!(den > 0)) return NAN;
  double x = num / den;
  if (!(x <= 1.0)) return NAN;
  return asin(x);
}

double dx_friction_angle(dx_stress2 s) {
  double r = hypot(0.5 * (s.s11 - s.s22), s.s12);
  return asin_or_nan(r, 0.5 * (s.s11 + s.s22));
}

dx_micro_friction dx_micro_friction_angles(const dx_anisotropy *an) {
  dx_micro_friction m;
  m.wang = dx_friction_angle(dx_stress_from_anisotropy(an, 1.0));
  double sum = 0.5 * (an->a + an->an + an->at);
  m.rb = asin_or_nan(sum, 1 + 0.5 * an->a * an->an);
  m.rb_simple = asin_or_nan(sum, 1.0);
  return m;
}

double dx_participation_number(size_t n, const double *f) {
  if (n == 0) return NAN;
  double sum = 0, sum2 = 0;
  for (size_t k = 0; k < n; k++) {
    sum += f[k];
    sum2 += f[k] * f[k];
  }
  if (!(sum > 0)) return NAN;
  /* Σ q² = Σ f² / (Σ f)² */
  return (sum * sum) / ((double)n * sum2);
}

/* strong fn > 2 ref, weak fn < ref, medium otherwise (ref in N); share
 * (may be NULL) the fraction of Σ fn per class */
static void classify(size_t n, const double *fn, double ref, size_t counts[3], double share[3],
                     uint8_t *cls) {
  double sum[3] = {0, 0, 0};
  for (size_t k = 0; k < n; k++) {
    int c = fn[k] > 2 * ref ? DX_CLASS_STRONG : fn[k] < ref ? DX_CLASS_WEAK : DX_CLASS_MEDIUM;
    counts[c]++;
    sum[c] += fn[k];
    if (cls) cls[k] = (uint8_t)c;
  }
  if (!share) return;
  double total = sum[0] + sum[1] + sum[2];
  for (int c = 0; c < 3; c++) share[c] = total > 0 ? sum[c] / total : NAN;
}

double dx_force_classes(size_t n, const double *fn, size_t counts[3], uint8_t *cls) {
  counts[0] = counts[1] = counts[2] = 0;
  if (n == 0) return NAN;
  double mean = dx_mean(n, fn);
  classify(n, fn, mean, counts, NULL, cls);
  return mean;
}

dx_status dx_force_classes_fixed(size_t n, const double *fn, double fn_ref, size_t counts[3],
                                 double share[3], uint8_t *cls, dx_error *err) {
  counts[0] = counts[1] = counts[2] = 0;
  if (share) share[0] = share[1] = share[2] = NAN;
  if (!(fn_ref > 0) || !isfinite(fn_ref))
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "force classes: reference normal force %g N is not positive", fn_ref);
  classify(n, fn, fn_ref, counts, share, cls);
  return DX_OK;
}

dx_status dx_line_fit(size_t n, const double *x, const double *y, dx_line *out,
                      dx_error *err) {
  *out = (dx_line){NAN, NAN, NAN};
  if (n < 2) return dx_error_set(err, DX_ERR_NUMERIC, "line fit: %zu points, need 2", n);
  double mx = dx_mean(n, x), my = dx_mean(n, y);
  /* centred sums: no cancellation for data far from the origin */
  double sxx = 0, sxy = 0, syy = 0;
  for (size_t k = 0; k < n; k++) {
    double dx = x[k] - mx, dy = y[k] - my;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  if (!(sxx > 0))
    return dx_error_set(err, DX_ERR_NUMERIC, "line fit: all %zu x values equal %g", n, mx);
  out->slope = sxy / sxx;
  out->intercept = my - out->slope * mx;
  double sse = 0;
  for (size_t k = 0; k < n; k++) {
    double e = y[k] - (out->slope * x[k] + out->intercept);
    sse += e * e;
  }
  out->r2 = syy > 0 ? 1 - sse / syy : 1.0;
  return DX_OK;
}

double dx_mean(size_t n, const double *x) {
  if (n == 0) return NAN;
  double s = 0;
  for (size_t k = 0; k < n; k++) s += x[k];
  return s / (double)n;
}

double dx_stddev(size_t n, const double *x) {
  if (n == 0) return NAN;
  double m = dx_mean(n, x), s = 0;
  for (size_t k = 0; k < n; k++) s += (x[k] - m) * (x[k] - m);
  return sqrt(s / (double)n);
}

double dx_equal_area_diameter(double area) { return sqrt(4 * area / M_PI); }

dx_status dx_gradation(size_t n, const double *size, const double *mass,
                       size_t nsieve, const double *sieve, double *passing,
                       dx_error *err) {
  double total = 0;
  for (size_t k = 0; k < n; k++) {
    if (!(mass[k] >= 0) || !isfinite(mass[k]))
      return dx_error_set(err, DX_ERR_NUMERIC, "gradation: particle %zu has mass %g kg", k,
                          mass[k]);
    total += mass[k];
  }
  if (!(total > 0))
    return dx_error_set(err, DX_ERR_NUMERIC, "gradation: total mass %g kg of %zu particles",
                        total, n);
  /* O(n · nsieve): a few thousand particles and a few dozen sieves */
  for (size_t s = 0; s < nsieve; s++) {
    double m = 0;
    for (size_t k = 0; k < n; k++)
      if (size[k] <= sieve[s]) m += mass[k];
    passing[s] = 100.0 * m / total;
  }
  return DX_OK;
}

double dx_mean_abs_rotation(size_t n, const double *rot) {
  if (n == 0) return NAN;
  double s = 0;
  for (size_t k = 0; k < n; k++) s += fabs(rot[k]);
  return s / (double)n;
}

double dx_mean_contact_relative_rotation(size_t nc, const int32_t *ci,
                                         const int32_t *cj, const double *rot) {
  if (nc == 0) return NAN;
  double s = 0;
  for (size_t k = 0; k < nc; k++) s += fabs(rot[ci[k]] - rot[cj[k]]);
  return s / (double)nc;
}
