/* Micromechanics analysis of a particle assembly (seed paper section 5,
 * DESIGN §6): fabric and force anisotropies, the average stress tensor from
 * contacts and its rebuild from the anisotropies, friction angles, the
 * participation number, contact force classes, and small statistics used by
 * the figures (line fit, standard deviation, gradation curve, rotations).
 *
 * Pure functions on arrays: no I/O, no world, no allocation.  Units SI;
 * angles in radians (the CSV writer converts to degrees).
 *
 * Conventions (shared with docs/output-format.md and docs/analysis.md):
 *  - A contact joins particles i and j.  n = (nx, ny) is the unit normal
 *    pointing from i to j, t = (-ny, nx) the unit tangent (n turned +90°).
 *  - The contact force acting ON j is  f = fn n + ft t  (the force on i is
 *    -f).  fn > 0 is compression (repulsion).  Swapping i and j flips n, t
 *    and f together, so fn and ft do not change: contacts are unoriented
 *    and every quantity here is invariant under θ -> θ + π.
 *  - l is the branch vector from i's centroid to j's centroid (m).
 *  - Stresses are compression-positive (geomechanics): with f on j and l
 *    from i to j, a repulsive contact gives a positive f ⊗ l.
 *  - Contact normal angle θ = atan2(ny, nx).  With ft along t on j, eq. 21
 *    ft(θ) = -f0 at sin 2(θ - θt) and eq. 24 agree (docs/analysis.md). */
#ifndef DX_ENGINE_ANALYSIS_H
#define DX_ENGINE_ANALYSIS_H

#include <stddef.h>
#include <stdint.h>

#include "dexfem/dexfem.h"

/* Second-order Fourier fits of eqs. 19-21 by the discrete closed forms of
 * DESIGN §6.  Directions are in [0, π). */
typedef struct dx_anisotropy {
  size_t n;          /* contacts used */
  double a, theta_a;   /* fabric (contact orientation), eq. 19 */
  double an, theta_n;  /* normal force, eq. 20 */
  double at, theta_t;  /* tangential force, eq. 21 */
  double f0;           /* mean contact force of eq. 20 (N), with the (1 - a²/2) correction */
  double fn_mean;      /* <fn> (N); differs from f0 by the fabric-force coupling */
} dx_anisotropy;

/* Fits a, θa from the normals and, when fn is not NULL, f0, an, θn; when ft
 * is also not NULL, at, θt (otherwise they are 0).  nx, ny need not be
 * normalised (only the direction is used) but must not be zero.
 * Fails with DX_ERR_NUMERIC (fields that cannot be defined set to NaN, a and
 * θa still filled) when n == 0, a normal is zero or non-finite, or
 * 1 - a²/2 <= 1e-12 or f0 <= 0 (contacts almost all in one direction, or
 * no compressive force), with a message naming the value. */
dx_status dx_anisotropy_fit(size_t n, const double *nx, const double *ny,
                            const double *fn, const double *ft,
                            dx_anisotropy *out, dx_error *err);

/* The same fits with f0 = <fn>, the mean normal contact force, as the paper
 * writes f0 in eqs. 20, 21 and 25 ("the average inter-particle contact
 * force"), without the fabric-force coupling correction: An = 2 Sc/<fn> - A,
 * Bn = 2 Ss/<fn> - B, at from -2 Ts/<fn> and 2 Tc/<fn> (docs/analysis.md).
 * a, θa and θt are those of dx_anisotropy_fit; an, θn and at differ (at by
 * the factor f0/<fn>); out->f0 = out->fn_mean = <fn> (N).  The stress of
 * eqs. 22-25 rebuilt from these values is not the contact stress (it is with
 * dx_anisotropy_fit's): series.csv keeps both (an and an_eq25).  fn must not
 * be NULL; ft may be (at = θt = 0).  Fails with DX_ERR_NUMERIC (fields that
 * cannot be defined NaN, a and θa still filled) when n == 0, a normal is zero
 * or non-finite, or <fn> <= 0. */
dx_status dx_anisotropy_fit_eq25(size_t n, const double *nx, const double *ny,
                                 const double *fn, const double *ft,
                                 dx_anisotropy *out, dx_error *err);

/* A 2D symmetric stress tensor (Pa, compression positive). */
typedef struct dx_stress2 {
  double s11, s22, s12;
} dx_stress2;

/* Average stress from contacts, σ = (1/A) Σ f ⊗ l, symmetric part, with
 * f = fn n + ft t the force on j (ft may be NULL: 0) and l the branch vector
 * i -> j; area the assembly area (m², per unit thickness).  Asserts area > 0.
 * The skew part (1/A) Σ (f1 l2 - f2 l1)/2, which vanishes in equilibrium, is
 * written to *skew when skew is not NULL. */
dx_stress2 dx_contact_stress(size_t n, const double *nx, const double *ny,
                             const double *fn, const double *ft,
                             const double *lx, const double *ly, double area,
                             double *skew);

/* Average stress over a region from its particles, σ = -(1/A) Σ f ⊗ r
 * (symmetric part; Pa, compression positive) over entries (particle,
 * contact): f the contact force on the particle, r the contact point less
 * the particle's centroid; area the region's (m², per unit thickness).
 * Summed over every particle of an assembly it is dx_contact_stress of its
 * contacts (f on i is minus f on j).  Asserts area > 0. */
dx_stress2 dx_particle_stress(size_t n, const double *f1, const double *f2, const double *r1,
                              const double *r2, double area);

/* P = 0.5 m_v l0 f0 (eq. 25), m_v = n_contacts / area the contact density
 * (1/m²), l0 the mean branch length (m), f0 from the fit (N). */
double dx_anisotropy_pressure(size_t n_contacts, double area, double l0, double f0);

/* Mean branch length ⟨|l|⟩ (m); 0 when n == 0. */
double dx_mean_branch_length(size_t n, const double *lx, const double *ly);

/* Stress rebuilt from the anisotropies, eqs. 22-24, with P from eq. 25. */
dx_stress2 dx_stress_from_anisotropy(const dx_anisotropy *an, double P);

/* Principal stresses s1 >= s2 (Pa) and the direction of s1 (rad, [0, π)). */
void dx_principal_stress(dx_stress2 s, double *s1, double *s2, double *dir1);

/* Mobilised friction angle (rad).  sin φ = (σ1 - σ2) / (σ1 + σ2), eq. 28;
 * eq. 26 is the same expression written with the components.  NaN when the
 * mean stress is not compressive (σ1 + σ2 <= 0). */
double dx_friction_angle(dx_stress2 s);

/* Micro friction angles (rad) from an anisotropy fit:
 *  wang:        eq. 26 applied to the stress of eqs. 22-24 (P cancels),
 *  rb:          eq. 27 exact,  sin φ = 0.5(a+an+at) / (1 + 0.5 a an),
 *  rb_simple:   eq. 27 simplified, sin φ = 0.5(a+an+at).
 * NaN where sin φ would exceed 1 (no real angle: anisotropies too large for
 * the coaxial assumption) or the mean stress is not compressive. */
typedef struct dx_micro_friction {
  double wang, rb, rb_simple;
} dx_micro_friction;
dx_micro_friction dx_micro_friction_angles(const dx_anisotropy *an);

/* Participation number Γ = (N Σ q²)^-1, q_i = f_i / Σ f_j (eq. 18), over the
 * contact force magnitudes f (N, >= 0).  1 for equal forces, 1/N for one
 * non-zero force.  NaN when n == 0 or Σ f == 0. */
double dx_participation_number(size_t n, const double *f);

/* Contact classes by normal force (docs/output-format.md): strong
 * fn > 2⟨fn⟩, weak fn < ⟨fn⟩, medium otherwise.  counts[0] weak, [1] medium,
 * [2] strong; cls (may be NULL) gets 0/1/2 per contact.  Returns ⟨fn⟩. */
enum { DX_CLASS_WEAK = 0, DX_CLASS_MEDIUM = 1, DX_CLASS_STRONG = 2 };
double dx_force_classes(size_t n, const double *fn, size_t counts[3], uint8_t *cls);

/* The same classes against a FIXED reference force fn_ref (N) instead of
 * the set's own mean: strong fn > 2 fn_ref, weak fn < fn_ref, medium
 * otherwise (the bounds are medium).  With fn_ref the <fn> of the start of
 * shearing, the counts of successive states are comparable (the thresholds
 * of dx_force_classes move with <fn>).  share (may be NULL) gets the
 * fraction of Σ fn carried by each class (NaN when Σ fn <= 0); cls as for
 * dx_force_classes.  Fails with DX_ERR_NUMERIC (counts 0, share NaN) when
 * fn_ref is not finite and positive. */
dx_status dx_force_classes_fixed(size_t n, const double *fn, double fn_ref, size_t counts[3],
                                 double share[3], uint8_t *cls, dx_error *err);

/* Least-squares line y = slope x + intercept; r2 the coefficient of
 * determination (1 when y is constant and fitted exactly).  Fails with
 * DX_ERR_NUMERIC when n < 2 or all x are equal. */
typedef struct dx_line {
  double slope, intercept, r2;
} dx_line;
dx_status dx_line_fit(size_t n, const double *x, const double *y, dx_line *out,
                      dx_error *err);

/* Mean and population standard deviation (divide by n, the whole assembly
 * is the population).  NaN when n == 0. */
double dx_mean(size_t n, const double *x);
double dx_stddev(size_t n, const double *x);

/* Diameter of the circle of equal area, sqrt(4 A / π) (m). */
double dx_equal_area_diameter(double area);

/* Gradation curve: for each sieve size sieve[k] (m), passing[k] = percent by
 * mass of the particles with size <= sieve[k].  Sizes and masses per
 * particle (m, kg).  Fails with DX_ERR_NUMERIC when the total mass is not
 * positive or a mass is negative or non-finite. */
dx_status dx_gradation(size_t n, const double *size, const double *mass,
                       size_t nsieve, const double *sieve, double *passing,
                       dx_error *err);

/* Mean relative particle rotation Δθ_ave = ⟨|Δθ_i|⟩ (rad), Δθ the rotation
 * of each particle since a reference state (start of shearing).  NaN when
 * n == 0. */
double dx_mean_abs_rotation(size_t n, const double *rot);

/* Mean rotation of the particles of each contact relative to each other,
 * ⟨|Δθ_i - Δθ_j|⟩ over contacts (rad).  NaN when nc == 0. */
double dx_mean_contact_relative_rotation(size_t nc, const int32_t *ci,
                                         const int32_t *cj, const double *rot);

#endif
