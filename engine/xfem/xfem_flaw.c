/* The sub-element flaw (docs/breakage.md, "One check"; docs/xfem.md,
 * "Initiation"): the rock's characteristic length, and the fate of a flaw
 * that is shorter than the elements resolve, decided analytically from the
 * solved stress along its line, until it is long enough to be handed to the
 * XFEM solution.
 *
 * Why: a crack that starts one element long makes the break load scale like
 * K_IC / sqrt(h) (a mesh-sized flaw).  The rock itself sets a length,
 * l = (1/pi) (K_IC / sigma_t)^2: a centre crack of half length l under the
 * uniform tension sigma_t has K = sigma_t sqrt(pi l) = K_IC.  So the flaw
 * that Hoek-Brown opens is 2 l long by default: under pure tension at the
 * cut-off it is just critical, and whether it runs depends on how the
 * tension varies over its length (the line method of the theory of critical
 * distances, written as a weight-function SIF).
 *
 * The SIF of a straight crack from s0 to s1 on a line, in the stress field
 * of the body without it (superposition: the crack faces carry minus that
 * traction), by the weight function of a centre crack in an infinite plate:
 * with c = (s0 + s1)/2, a = (s1 - s0)/2 and s = c + a sin(phi),
 *   K(s1) = sqrt(a/pi) * int_{-pi/2}^{pi/2} t(s) (1 + sin phi) dphi,
 *   K(s0) = sqrt(a/pi) * int_{-pi/2}^{pi/2} t(s) (1 - sin phi) dphi,
 * t the normal traction (mode I) or the shear traction (mode II) on the
 * line.  Uniform t gives t sqrt(pi a); t = g (s - c) gives +-g a sqrt(pi a)/2.
 * Free surfaces and other cracks are not in the weight function: a flaw
 * whose tip reaches the boundary, or that is long enough to be resolved, is
 * handed to the XFEM solution, which has them. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/xfem/xfem.h"

double dx_xfem_rock_length(const dx_xfem_material *m) {
  /* the Hoek-Brown tensile cut-off sigma_ci/m_i (the tension at which
   * dx_xfem_hb_ratio reaches 1 in uniaxial tension); Table 3: 30 MPa / 25
   * = 1.2 MPa, K_IC 0.2 MPa m^0.5: l = 8.84 mm */
  double st = m->sigma_ci / m->m_i;
  return (m->K_IC / st) * (m->K_IC / st) / M_PI;
}

/* The stress of the solved body sampled along the flaw's line (normal and
 * shear traction on it, Pa) at nsamp points from t_lo to t_hi (m from the
 * initiation point), linearly interpolated between them. */
typedef struct line_field {
  double t_lo, t_hi, dt;
  int n;
  double *tn, *ts;
} line_field;

static double lf_at(const line_field *f, const double *v, double s) {
  double u = (s - f->t_lo) / f->dt;
  if (u <= 0) return v[0];
  if (u >= f->n - 1) return v[f->n - 1];
  int i = (int)u;
  double w = u - i;
  return (1 - w) * v[i] + w * v[i + 1];
}

static void flaw_sif(const line_field *f, double s0, double s1, double K_I[2], double K_II[2]) {
  /* composite midpoint rule in phi, points at most half a sample apart
   * along the line (a field peaked over a few samples, as beside a load,
   * needs them: 16 Gauss points missed 17 % of K for the splitting pair
   * of tests/test_xfem_flaw.c) */
  double c = 0.5 * (s0 + s1), a = 0.5 * (s1 - s0);
  int n = (int)ceil(2 * M_PI * a / f->dt);
  n = n < 32 ? 32 : (n > 4096 ? 4096 : n);
  double dphi = M_PI / n, q = sqrt(a / M_PI) * dphi;
  K_I[0] = K_I[1] = K_II[0] = K_II[1] = 0;
  for (int g = 0; g < n; g++) {
    double sp = sin(-0.5 * M_PI + (g + 0.5) * dphi), s = c + a * sp;
    double tn = lf_at(f, f->tn, s), ts = lf_at(f, f->ts, s);
    K_I[1] += q * tn * (1 + sp);
    K_I[0] += q * tn * (1 - sp);
    K_II[1] += q * ts * (1 + sp);
    K_II[0] += q * ts * (1 - sp);
  }
}

void dx_xfem_flaw_sif_at(const dx_xfem_body *b, const dx_xfem_flaw *fl, double K_I[2],
                         double K_II[2]) {
  /* a small direct version (tests): the field sampled on the flaw itself */
  enum { NS = 65 };
  double tn[NS], ts[NS];
  line_field f = {fl->s0, fl->s1, (fl->s1 - fl->s0) / (NS - 1), NS, tn, ts};
  double nx = -fl->uy, ny = fl->ux;
  for (int i = 0; i < NS; i++) {
    double s = f.t_lo + i * f.dt, x = fl->cx + s * fl->ux, y = fl->cy + s * fl->uy;
    double bary[3], sig[3] = {0, 0, 0};
    int e = dx_xfem_mesh_locate(b->mesh, x, y, DX_XFEM_LOCATE_TOL, bary);
    if (e >= 0) dx_xfem_stress_at(b, e, x, y, sig);
    double tx = sig[0] * nx + sig[2] * ny, ty = sig[2] * nx + sig[1] * ny;
    tn[i] = tx * nx + ty * ny;
    ts[i] = tx * fl->ux + ty * fl->uy;
  }
  flaw_sif(&f, fl->s0, fl->s1, K_I, K_II);
}

dx_status dx_xfem_flaw_grow(const dx_xfem_body *b, const dx_xfem_hb_point *p, double length,
                            double step, double resolve, double scale, dx_xfem_flaw *out,
                            dx_error *err) {
  if (!b->solved) return dx_error_set(err, DX_ERR_INTERNAL, "xfem flaw before a solve");
  if (!(length > 0) || !(step > 0) || !(resolve >= length))
    return dx_error_set(err, DX_ERR_INTERNAL,
                        "xfem flaw: length %g, step %g, resolve %g (m) must be > 0, > 0, >= length",
                        length, step, resolve);
  memset(out, 0, sizeof *out);
  /* along the flaw: normal to the largest tension (it opens against it) */
  double d = p->tension_angle + M_PI / 2;
  out->cx = p->x, out->cy = p->y, out->ux = cos(d), out->uy = sin(d);
  /* where the line leaves the body on either side */
  double size = 0;
  for (int i = 0; i < b->npoly; i++) size = fmax(size, hypot(b->px[i] - p->x, b->py[i] - p->y));
  double reach = 2 * size + resolve;
  double te1 = dx_xfem_poly_exit(b, p->x, p->y, p->x + reach * out->ux, p->y + reach * out->uy);
  double te0 = dx_xfem_poly_exit(b, p->x, p->y, p->x - reach * out->ux, p->y - reach * out->uy);
  double t_hi = te1 <= 1 ? te1 * reach : reach, t_lo = te0 <= 1 ? -te0 * reach : -reach;
  /* samples: at least 4 per element and 8 per flaw length over the chord,
   * at most 512 (the chord of a particle is some 10 elements at the
   * assembly's mesh sizes) */
  double ds = fmin(0.25 * b->opt.h, 0.125 * length);
  int n = (int)ceil((t_hi - t_lo) / ds) + 1;
  if (n < 17) n = 17;
  if (n > 512) n = 512;
  double *buf = malloc(2 * (size_t)n * sizeof *buf);
  if (!buf) return dx_error_set(err, DX_ERR_NOMEM, "xfem flaw: out of memory");
  line_field f = {t_lo, t_hi, (t_hi - t_lo) / (n - 1), n, buf, buf + n};
  double nx = -out->uy, ny = out->ux;
  for (int i = 0; i < n; i++) {
    /* the ends nudged inside by a millionth of the chord, so they locate */
    double s = t_lo + i * f.dt;
    if (i == 0) s += 1e-6 * (t_hi - t_lo);
    if (i == n - 1) s -= 1e-6 * (t_hi - t_lo);
    double x = p->x + s * out->ux, y = p->y + s * out->uy, bary[3], sig[3] = {0, 0, 0};
    int e = dx_xfem_mesh_locate(b->mesh, x, y, DX_XFEM_LOCATE_TOL, bary);
    if (e >= 0) dx_xfem_stress_at(b, e, x, y, sig);
    double tx = sig[0] * nx + sig[2] * ny, ty = sig[2] * nx + sig[1] * ny;
    f.tn[i] = scale * (tx * nx + ty * ny);
    f.ts[i] = scale * (tx * out->ux + ty * out->uy);
  }
  double s0 = -0.5 * length, s1 = 0.5 * length;
  bool on0 = s0 <= t_lo, on1 = s1 >= t_hi; /* an end on (beyond) the boundary */
  if (on0) s0 = t_lo;
  if (on1) s1 = t_hi;
  const double kic = b->mat.K_IC;
  /* the weight function has no free surface: it holds while the flaw is
   * short against its distance to the boundary; a flaw as long as that
   * distance is handed to the XFEM too */
  double reach_free = -dx_xfem_poly_dist(b, p->x, p->y);
  /* growth: each tip with K_eq >= K_IC moves out by `step` along the line
   * (a sub-element flaw grows straight; its kinks are the XFEM's business
   * once it is resolved), until none does (arrest), a tip reaches the
   * boundary (edge crack: the weight function has no free surface), or it
   * is `resolve` long or as long as the distance from its centre to the
   * boundary */
  for (int it = 0;; it++) {
    double KI[2], KII[2], a, Keq[2];
    flaw_sif(&f, s0, s1, KI, KII);
    for (int e = 0; e < 2; e++) dx_xfem_mcs(KI[e], KII[e], &a, &Keq[e]);
    out->K_eq[0] = Keq[0], out->K_eq[1] = Keq[1];
    if (it == 0) out->K_eq0 = fmax(Keq[0], Keq[1]);
    if (on0 || on1) {
      /* a flaw cut by the boundary at once is an edge crack: it runs when
       * the edge-crack factor 1.12 times its K reaches K_IC (the surface
       * opens it more than the weight function, which has no surface) */
      out->fate = it == 0 && fmax(Keq[0], Keq[1]) * 1.122 < kic ? DX_FLAW_ARREST : DX_FLAW_EDGE;
      break;
    }
    bool g0 = Keq[0] >= kic, g1 = Keq[1] >= kic;
    /* a flaw that grew to the resolve length is the XFEM's, arrested or
     * not; one that starts that long (h below the flaw) only if it runs */
    bool resolved = s1 - s0 >= resolve || s1 - s0 >= reach_free;
    if (resolved && (it > 0 || g0 || g1)) {
      out->fate = DX_FLAW_RESOLVED;
      break;
    }
    if (!g0 && !g1) {
      out->fate = DX_FLAW_ARREST;
      break;
    }
    out->steps++;
    if (g0) s0 -= step, on0 = s0 <= t_lo, s0 = on0 ? t_lo : s0;
    if (g1) s1 += step, on1 = s1 >= t_hi, s1 = on1 ? t_hi : s1;
    if (on0 && on1) { /* through: both ends on the boundary */
      out->fate = DX_FLAW_EDGE;
      break;
    }
  }
  free(buf);
  out->s0 = s0, out->s1 = s1;
  out->on[0] = on0, out->on[1] = on1;
  return DX_OK;
}

dx_status dx_xfem_flaw_add(dx_xfem_body *b, const dx_xfem_flaw *f, dx_error *err) {
  /* an end on the boundary is pushed a hair outside, so that the crack
   * clips it to the boundary and it is no tip */
  double e0 = f->on[0] ? 1e-3 * b->opt.h : 0, e1 = f->on[1] ? 1e-3 * b->opt.h : 0;
  double x[2] = {f->cx + (f->s0 - e0) * f->ux, f->cx + (f->s1 + e1) * f->ux};
  double y[2] = {f->cy + (f->s0 - e0) * f->uy, f->cy + (f->s1 + e1) * f->uy};
  return dx_xfem_body_add_crack(b, x, y, 2, err);
}
