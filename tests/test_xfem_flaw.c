/* The sub-element flaw (engine/xfem/xfem_flaw.c): the rock's length, the
 * weight-function SIFs against their closed forms, and the flaw's fate
 * (grows or not, arrest) at the K_IC threshold.  Units SI. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "engine/xfem/xfem.h"
#include "harness.h"

/* Table 3's rock */
static dx_xfem_material rock(void) {
  return (dx_xfem_material){.E = 20e9, .nu = 0.2, .K_IC = 0.2e6, .sigma_ci = 30e6, .m_i = 25,
                            .thickness = 1, .plane_strain = false};
}

static dx_xfem_worker *W_;
static dx_xfem_worker *worker(void) {
  if (!W_) {
    dx_error err;
    dx_xfem_worker_create(&W_, &err);
  }
  return W_;
}

/* A free W x W square (fan mesh, element size h), solved under a uniform
 * tension sy on top and bottom plus a bending traction tx = g y on the
 * sides (one piece per boundary element edge, each at its mid value: a
 * traction acts on the element edges lying on its segment). */
static dx_xfem_body *square(double W, double h, double sy, double g) {
  dx_error err = {0};
  double px[4] = {-W / 2, W / 2, W / 2, -W / 2}, py[4] = {-W / 2, -W / 2, W / 2, W / 2};
  dx_xfem_material m = rock();
  dx_xfem_options o;
  dx_xfem_options_default(&o);
  o.h = h;
  dx_xfem_body *b = NULL;
  dx_status st = dx_xfem_body_create(px, py, 4, &m, &o, &b, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  if (st) return NULL;
  if (sy != 0) {
    dx_xfem_body_traction(b, -W / 2, W / 2, W / 2, W / 2, 0, sy, &err);
    dx_xfem_body_traction(b, -W / 2, -W / 2, W / 2, -W / 2, 0, -sy, &err);
  }
  int n = (int)ceil(W / h - 1e-9); /* the fan mesh's pieces of an edge */
  if (g != 0)
    for (int i = 0; i < n; i++) {
      double y0 = -W / 2 + W * i / n, y1 = -W / 2 + W * (i + 1) / n, t = g * 0.5 * (y0 + y1);
      dx_xfem_body_traction(b, W / 2, y0, W / 2, y1, t, 0, &err);
      dx_xfem_body_traction(b, -W / 2, y0, -W / 2, y1, -t, 0, &err);
    }
  dx_xfem_body_free(b, -1, -1);
  st = dx_xfem_solve(worker(), b, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  return b;
}

DX_TEST(rock_length_of_table_3) {
  dx_xfem_material m = rock();
  /* (1/pi) (0.2 MPa m^0.5 / (30 MPa / 25))^2 = (1/pi) (1/6)^2 m */
  double l = dx_xfem_rock_length(&m);
  printf("  l = %.4f mm\n", 1e3 * l);
  DX_EXPECT_REL(l, 1.0 / (36 * M_PI), 1e-14);
  DX_EXPECT_NEAR(l, 8.84e-3, 0.01e-3);
  /* the defining property: a centre crack of half length l is critical
   * under the tensile cut-off */
  DX_EXPECT_REL(m.sigma_ci / m.m_i * sqrt(M_PI * l), m.K_IC, 1e-14);
}

DX_TEST(weight_function_sif_uniform_and_linear_fields) {
  /* uniform tension: K = sigma sqrt(pi a) at both ends, exact (the CST
   * stress of a uniform state is uniform) */
  dx_xfem_body *b = square(1, 0.05, 1e6, 0);
  if (!b) return;
  dx_xfem_flaw f = {.cx = 0.1, .cy = -0.05, .ux = 1, .uy = 0, .s0 = -0.02, .s1 = 0.03};
  double KI[2], KII[2];
  dx_xfem_flaw_sif_at(b, &f, KI, KII);
  double K0 = 1e6 * sqrt(M_PI * 0.025);
  printf("  uniform: K_I %.6g %.6g (closed form %.6g), K_II %.3g %.3g\n", KI[0], KI[1], K0,
         KII[0], KII[1]);
  DX_EXPECT_REL(KI[0], K0, 1e-9);
  DX_EXPECT_REL(KI[1], K0, 1e-9);
  DX_EXPECT(fabs(KII[0]) < 1e-9 * K0 && fabs(KII[1]) < 1e-9 * K0);
  dx_xfem_body_destroy(b);
  /* bending: sigma_xx = g y; a vertical flaw centred at y = c with half
   * length a: K = sqrt(pi a) (g c +- g a / 2) at the upper / lower end */
  const double g = 2e6, c = 0.15, a = 0.1;
  b = square(1, 0.02, 0, g);
  if (!b) return;
  f = (dx_xfem_flaw){.cx = 0.05, .cy = c, .ux = 0, .uy = 1, .s0 = -a, .s1 = a};
  dx_xfem_flaw_sif_at(b, &f, KI, KII);
  double Kup = sqrt(M_PI * a) * g * (c + a / 2), Klo = sqrt(M_PI * a) * g * (c - a / 2);
  printf("  bending: K_I lower %.5g (%.5g), upper %.5g (%.5g)\n", KI[0], Klo, KI[1], Kup);
  DX_EXPECT_REL(KI[1], Kup, 0.02);
  DX_EXPECT_REL(KI[0], Klo, 0.03);
  /* made to differ: the mean tension over the flaw (no weight function)
   * would give both ends g c sqrt(pi a), 20 % and 33 % off */
  DX_EXPECT(fabs(g * c * sqrt(M_PI * a) - Kup) > 0.1 * Kup);
  dx_xfem_body_destroy(b);
}

DX_TEST(flaw_of_the_rock_length_runs_at_the_tensile_strength) {
  /* unit uniform tension; the flaw's fate at scale = (1 +- 2 %) sigma_t:
   * a 2 l flaw has K = sigma sqrt(pi l), critical at sigma_t exactly */
  dx_xfem_body *b = square(1, 0.05, 1, 0);
  if (!b) return;
  dx_xfem_material m = rock();
  double l = dx_xfem_rock_length(&m), st = m.sigma_ci / m.m_i, h = b->opt.h;
  dx_xfem_hb_point p = {0, 0.013, -0.021, 1, M_PI / 2}; /* tension along y: flaw along x */
  dx_error err = {0};
  dx_xfem_flaw f;
  DX_EXPECT(dx_xfem_flaw_grow(b, &p, 2 * l, 0.5 * l, 2 * h, 1.02 * st, &f, &err) == DX_OK);
  printf("  1.02 sigma_t: fate %d after %d steps, %.4g..%.4g m, K_eq0 %.5g\n", f.fate, f.steps,
         f.s0, f.s1, f.K_eq0);
  DX_EXPECT_REL(f.K_eq0, 1.02 * m.K_IC, 1e-9);
  DX_EXPECT_INT(f.fate, DX_FLAW_RESOLVED);
  DX_EXPECT(f.s1 - f.s0 >= 2 * h);
  /* both tips grew alike (a uniform field): a centred crack along x */
  DX_EXPECT_NEAR(f.s0 + f.s1, 0, 1e-12);
  DX_EXPECT_NEAR(f.uy, 0, 1e-12);
  DX_EXPECT(dx_xfem_flaw_grow(b, &p, 2 * l, 0.5 * l, 2 * h, 0.98 * st, &f, &err) == DX_OK);
  DX_EXPECT_INT(f.fate, DX_FLAW_ARREST);
  DX_EXPECT_INT(f.steps, 0);
  DX_EXPECT_REL(f.K_eq0, 0.98 * m.K_IC, 1e-9);
  /* a flaw cut by the boundary (here to 1.2 l) is an edge crack at once,
   * handed to the XFEM (the weight function has no free surface) when it
   * runs by the edge-crack factor: 1.122 sigma sqrt(0.6 pi l) >= K_IC, i.e.
   * sigma >= 1.151 sigma_t */
  dx_xfem_hb_point q = {0, 0.5 - 0.2 * l, 0, 1, M_PI / 2};
  DX_EXPECT(dx_xfem_flaw_grow(b, &q, 2 * l, 0.5 * l, 2 * h, 1.13 * st, &f, &err) == DX_OK);
  DX_EXPECT_INT(f.fate, DX_FLAW_ARREST);
  DX_EXPECT_INT(f.steps, 0);
  DX_EXPECT(dx_xfem_flaw_grow(b, &q, 2 * l, 0.5 * l, 2 * h, 1.17 * st, &f, &err) == DX_OK);
  DX_EXPECT_INT(f.fate, DX_FLAW_EDGE);
  DX_EXPECT(f.on[0] != f.on[1]);
  DX_EXPECT(dx_xfem_flaw_add(b, &f, &err) == DX_OK);
  DX_EXPECT_INT(b->ncrack, 1);
  DX_EXPECT(b->cracks[0].tip[0] == !f.on[0] && b->cracks[0].tip[1] == !f.on[1]);
  dx_xfem_body_destroy(b);
}

DX_TEST(flaw_growth_in_bending_follows_the_closed_form) {
  /* bending, sigma_xx = g y, a vertical flaw centred at y0 > 0: both tips
   * grow until the flaw is as long as the distance from its centre to the
   * top edge (0.15 m; then the free surface matters and it is handed to the
   * XFEM: fate RESOLVED).  Reference: the same steps with the closed-form K
   * of the linear field (test above). */
  const double g = 4e6, W = 1;
  dx_xfem_body *b = square(W, 0.01, 0, g);
  if (!b) return;
  dx_xfem_material m = rock();
  double l = dx_xfem_rock_length(&m), y0 = 0.35, step = 0.25 * l, len = 2 * l;
  dx_xfem_hb_point p = {0, 0.02, y0, 1, 0}; /* tension along x: flaw along y */
  dx_error err = {0};
  dx_xfem_flaw f;
  /* resolve length beyond the body: growth ends at the free-surface rule */
  DX_EXPECT(dx_xfem_flaw_grow(b, &p, len, step, 2 * W, 1, &f, &err) == DX_OK);
  double s0 = -l, s1 = l, top = W / 2 - y0;
  bool on1 = false;
  for (int it = 0; it < 10000 && !on1 && s1 - s0 < top; it++) {
    double c = y0 + 0.5 * (s0 + s1), a = 0.5 * (s1 - s0);
    double klo = sqrt(M_PI * a) * g * (c - a / 2), kup = sqrt(M_PI * a) * g * (c + a / 2);
    if (klo < m.K_IC && kup < m.K_IC) break;
    if (klo >= m.K_IC) s0 -= step;
    if (kup >= m.K_IC) s1 += step, on1 = s1 >= top, s1 = on1 ? top : s1;
  }
  printf("  flaw %.2f mm at y %.3f m: lower end %.4f m (reference %.4f), upper %.4f (%.4f), "
         "fate %d\n", 1e3 * len, y0, y0 + f.s0, y0 + s0, y0 + f.s1, y0 + s1, f.fate);
  DX_EXPECT_INT(f.fate, DX_FLAW_RESOLVED);
  DX_EXPECT(!f.on[1] && !f.on[0]);
  DX_EXPECT(f.steps > 4);
  DX_EXPECT_NEAR(f.s0, s0, 2 * step + 1e-12);
  DX_EXPECT_NEAR(f.s1, s1, 2 * step + 1e-12);
  dx_xfem_body_destroy(b);
}

DX_TEST(flaw_arrests_where_splitting_forces_no_longer_drive_it) {
  /* Two point forces F pulling apart at (0, +-delta) inside a large free
   * square: the tension across y = 0 carries F over a width of some delta,
   * so a flaw along x grows while K_eq >= K_IC and stops.  Closed form for
   * a >> delta: the crack opened by a pair of forces at its centre,
   * K = F / sqrt(pi a), arrest at a = (F / K_IC)^2 / pi (50 mm here).
   * Independent of the weight function: the arrested flaw put into the
   * XFEM body (h = 5 mm: 20 elements long) has K_eq just below K_IC. */
  const double W = 0.6, h = 0.005, delta = 0.01, a_arr = 0.05;
  dx_xfem_material m = rock();
  const double F = m.K_IC * sqrt(M_PI * a_arr);
  dx_error err = {0};
  double px[4] = {-W / 2, W / 2, W / 2, -W / 2}, py[4] = {-W / 2, -W / 2, W / 2, W / 2};
  dx_xfem_options o;
  dx_xfem_options_default(&o);
  o.h = h;
  dx_xfem_body *b = NULL;
  DX_EXPECT(dx_xfem_body_create(px, py, 4, &m, &o, &b, &err) == DX_OK);
  if (!b) return;
  DX_EXPECT(dx_xfem_body_point_load(b, 0, delta, 0, F, &err) == DX_OK);
  DX_EXPECT(dx_xfem_body_point_load(b, 0, -delta, 0, -F, &err) == DX_OK);
  dx_xfem_body_free(b, -1, -1);
  DX_EXPECT(dx_xfem_solve(worker(), b, &err) == DX_OK);
  double l = dx_xfem_rock_length(&m);
  dx_xfem_hb_point p = {0, 0, 0, 1, M_PI / 2}; /* tension along y: flaw along x */
  dx_xfem_flaw f;
  DX_EXPECT(dx_xfem_flaw_grow(b, &p, 2 * l, 0.25 * l, W, 1, &f, &err) == DX_OK);
  double a = 0.5 * (f.s1 - f.s0);
  printf("  splitting pair F %.4g N: flaw arrested %d after %d steps, a = %.2f mm (closed form "
         "%.2f mm), K_eq %.4g %.4g\n", F, f.fate == DX_FLAW_ARREST, f.steps, 1e3 * a,
         1e3 * a_arr, f.K_eq[0], f.K_eq[1]);
  DX_EXPECT_INT(f.fate, DX_FLAW_ARREST);
  DX_EXPECT(f.K_eq0 > 2 * m.K_IC); /* it had to grow */
  DX_EXPECT(f.K_eq[0] < m.K_IC && f.K_eq[1] < m.K_IC);
  DX_EXPECT_NEAR(f.s0 + f.s1, 0, 1e-9); /* symmetric */
  DX_EXPECT_REL(a, a_arr, 0.1);
  /* the resolved crack of that extent */
  DX_EXPECT(dx_xfem_flaw_add(b, &f, &err) == DX_OK);
  DX_EXPECT(dx_xfem_solve(worker(), b, &err) == DX_OK);
  dx_xfem_tip tips[2];
  int nt = dx_xfem_sif(b, tips, 2);
  DX_EXPECT_INT(nt, 2);
  printf("  resolved crack %.1f mm (%.0f h): XFEM K_eq %.4g, %.4g Pa m^0.5\n",
         1e3 * (f.s1 - f.s0), (f.s1 - f.s0) / h, tips[0].K_eq, tips[nt > 1].K_eq);
  for (int i = 0; i < nt; i++) DX_EXPECT_NEAR(tips[i].K_eq, m.K_IC, 0.1 * m.K_IC);
  dx_xfem_body_destroy(b);
}

DX_TEST(zz_cleanup) {
  dx_xfem_worker_destroy(W_);
  W_ = NULL;
  DX_EXPECT(1);
}
