/* XFEM stress intensity factors against analytical solutions: Irwin's
 * central crack (paper Table 1), the inclined crack in a large plate,
 * invariance, symmetry, linearity, q-radius independence, inertia relief,
 * factor caching, and the auxiliary fields themselves. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/xfem/xfem.h"
#include "harness.h"

static dx_xfem_material rock(void) {
  dx_xfem_material m = {.E = 20e9, .nu = 0.2, .K_IC = 0.2e6, .sigma_ci = 30e6, .m_i = 25,
                        .thickness = 1, .plane_strain = false};
  return m;
}

/* A W x H plate centred at the origin on a uniform nx x ny grid, rotated by
 * ang and moved by (tx, ty); a crack from (-a, yc) to (a, yc) (local
 * coordinates) rotated by beta; uniform tension sigma on top and bottom;
 * free body (inertia relief). */
typedef struct plate_case {
  double W, H, a, beta, yc, sigma, ang, tx, ty, tip_radius, q_radius;
  int nx, ny;
  int hold_a, hold_b;
} plate_case;

static void rot(double ang, double tx, double ty, double x, double y, double *ox, double *oy) {
  *ox = cos(ang) * x - sin(ang) * y + tx;
  *oy = sin(ang) * x + cos(ang) * y + ty;
}

static dx_xfem_body *make_plate(const plate_case *pc, const double *xs, int nxs, const double *ys,
                                int nys) {
  dx_error err = {0};
  double *gx = NULL, *gy = NULL;
  if (!xs) {
    gx = malloc(sizeof(double) * (size_t)(pc->nx + 1));
    gy = malloc(sizeof(double) * (size_t)(pc->ny + 1));
    for (int i = 0; i <= pc->nx; i++) gx[i] = -pc->W / 2 + pc->W * i / pc->nx;
    for (int j = 0; j <= pc->ny; j++) gy[j] = -pc->H / 2 + pc->H * j / pc->ny;
    xs = gx;
    ys = gy;
    nxs = pc->nx + 1;
    nys = pc->ny + 1;
  }
  dx_xfem_mesh *m = NULL;
  dx_status st = dx_xfem_mesh_grid(xs, nxs, ys, nys, &m, &err);
  free(gx);
  free(gy);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  if (st) return NULL;
  dx_xfem_mesh_transform(m, pc->ang, pc->tx, pc->ty);
  double lx[4] = {-pc->W / 2, pc->W / 2, pc->W / 2, -pc->W / 2};
  double ly[4] = {-pc->H / 2, -pc->H / 2, pc->H / 2, pc->H / 2};
  double px[4], py[4];
  for (int k = 0; k < 4; k++) rot(pc->ang, pc->tx, pc->ty, lx[k], ly[k], &px[k], &py[k]);
  dx_xfem_material mat = rock();
  dx_xfem_options opt;
  dx_xfem_options_default(&opt);
  opt.h = pc->W / pc->nx;
  if (xs != gx) opt.h = fmin(xs[nxs / 2 + 1] - xs[nxs / 2], ys[nys / 2 + 1] - ys[nys / 2]);
  opt.tip_radius = pc->tip_radius;
  if (pc->q_radius > 0) opt.q_radius = pc->q_radius;
  dx_xfem_body *b = NULL;
  st = dx_xfem_body_create_mesh(px, py, 4, m, &mat, &opt, &b, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  if (st) return NULL;
  double cx[2], cy[2];
  for (int k = 0; k < 2; k++) {
    double s = k ? 1 : -1;
    double x = s * pc->a * cos(pc->beta), y = pc->yc + s * pc->a * sin(pc->beta);
    rot(pc->ang, pc->tx, pc->ty, x, y, &cx[k], &cy[k]);
  }
  if (pc->a > 0) {
    st = dx_xfem_body_add_crack(b, cx, cy, 2, &err);
    DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  }
  /* tension on top (p3 -> p2) and bottom (p0 -> p1): direction of the local y axis */
  double ny_x = -sin(pc->ang), ny_y = cos(pc->ang);
  dx_xfem_body_traction(b, px[3], py[3], px[2], py[2], pc->sigma * ny_x, pc->sigma * ny_y, &err);
  dx_xfem_body_traction(b, px[0], py[0], px[1], py[1], -pc->sigma * ny_x, -pc->sigma * ny_y, &err);
  dx_xfem_body_free(b, pc->hold_a, pc->hold_b);
  return b;
}

static dx_xfem_worker *W_;
static dx_xfem_worker *worker(void) {
  if (!W_) {
    dx_error err;
    dx_xfem_worker_create(&W_, &err);
  }
  return W_;
}

/* K_I, K_II at the right tip (end 1) */
static int solve_tips(dx_xfem_body *b, dx_xfem_tip *tips) {
  dx_error err = {0};
  dx_status st = dx_xfem_solve(worker(), b, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  if (st) return 0;
  return dx_xfem_sif(b, tips, 8);
}

static plate_case center_case(double a_over_w, int nx) {
  plate_case pc = {.W = 1, .H = 2, .a = a_over_w, .beta = 0, .yc = 0, .sigma = 1e6, .ang = 0,
                   .tx = 0, .ty = 0, .tip_radius = 0, .q_radius = 0, .nx = nx, .ny = 2 * nx + 1,
                   .hold_a = -1, .hold_b = -1};
  return pc;
}

static double center_kbar(double a_over_w, int nx, double tip_radius, double *kii) {
  plate_case pc = center_case(a_over_w, nx);
  pc.tip_radius = tip_radius;
  dx_xfem_body *b = make_plate(&pc, NULL, 0, NULL, 0);
  if (!b) return NAN;
  dx_xfem_tip tips[8];
  int n = solve_tips(b, tips);
  DX_EXPECT_INT(n, 2);
  double k = 0;
  for (int i = 0; i < n; i++) k += tips[i].K_I / n;
  if (kii) *kii = fmax(fabs(tips[0].K_II), fabs(tips[n > 1].K_II));
  dx_xfem_body_destroy(b);
  return k / (pc.sigma * sqrt(M_PI * pc.a));
}

DX_TEST(aux_fields_are_consistent) {
  /* the auxiliary strain from the displacement gradient must equal the
   * compliance times the auxiliary stress (this catches the eq. 13 typo) */
  double E = 20e9, nu = 0.2, mu = E / (2 * (1 + nu));
  for (int ps = 0; ps < 2; ps++) {
    double kappa = ps ? 3 - 4 * nu : (3 - nu) / (1 + nu);
    double Ee = ps ? E / (1 - nu * nu) : E, nue = ps ? nu / (1 - nu) : nu;
    for (int mode = 0; mode < 2; mode++)
      for (double th = -3.0; th <= 3.01; th += 0.5) {
        double s[3], du[2][2], u[2];
        dx_xfem_aux_fields(0.01, th, mode == 0, mode == 1, mu, kappa, s, du, u);
        double e11 = (s[0] - nue * s[1]) / Ee, e22 = (s[1] - nue * s[0]) / Ee, e12 = s[2] / (2 * mu);
        double scale = fabs(s[0]) + fabs(s[1]) + fabs(s[2]);
        DX_EXPECT_NEAR(du[0][0], e11, 1e-9 * scale / mu);
        DX_EXPECT_NEAR(du[1][1], e22, 1e-9 * scale / mu);
        DX_EXPECT_NEAR(0.5 * (du[0][1] + du[1][0]), e12, 1e-9 * scale / mu);
        /* and the paper's literal eq. 13 for mode I u2 differs */
        if (mode == 0 && fabs(sin(th)) > 0.3) {
          double lit = 1 / (2 * mu) * sqrt(0.01 / (2 * M_PI)) * sin(th / 2) * (kappa - sin(th));
          DX_EXPECT(fabs(lit - u[1]) > 1e-3 * fabs(u[1]));
        }
      }
  }
}

DX_TEST(irwin_central_crack_table1) {
  /* paper Table 1: K/(s sqrt(pi a)) = sqrt(sec(pi a / W)) */
  const double aw[2] = {0.25, 1.0 / 6};
  const int nx[3] = {21, 41, 81};
  printf("  central crack, W = 1, H = 2, tip-element enrichment / radius 2h\n");
  printf("  a/W     h       Kbar(tip el.)  err%%    Kbar(r=2h)  err%%   exact\n");
  for (int i = 0; i < 2; i++) {
    double exact = sqrt(1 / cos(M_PI * aw[i]));
    double prev = INFINITY, prev2 = INFINITY;
    for (int j = 0; j < 3; j++) {
      double kii;
      double k0 = center_kbar(aw[i], nx[j], 0, &kii);
      double k2 = center_kbar(aw[i], nx[j], 2, NULL);
      double e0 = 100 * fabs(k0 - exact) / exact, e2 = 100 * fabs(k2 - exact) / exact;
      printf("  %.4f  %.4f  %.4f        %5.2f   %.4f      %5.2f  %.4f\n", aw[i], 1.0 / nx[j], k0, e0,
             k2, e2, exact);
      DX_EXPECT(isfinite(k0) && isfinite(k2));
      /* the odd row count leaves the middle row unmirrored: K_II small, not 0 */
      DX_EXPECT_MSG(kii < 5e-3 * k0 * 1e6 * sqrt(M_PI * aw[i]), "symmetric load: K_II = %g", kii);
      if (j > 0) {
        DX_EXPECT_MSG(e2 < prev2 + 0.05, "radius enrichment: error %.3f%% did not shrink from %.3f%%", e2, prev2);
      }
      prev = e0;
      prev2 = e2;
    }
    DX_EXPECT_MSG(prev < 2.0, "fine mesh (tip element) error %.2f%% >= 2%%", prev);
    DX_EXPECT_MSG(prev2 < 2.0, "fine mesh (radius) error %.2f%% >= 2%%", prev2);
  }
}

static void tip_pair(dx_xfem_body *b, double K[4]) {
  dx_xfem_tip t[8];
  int n = solve_tips(b, t);
  DX_EXPECT_INT(n, 2);
  for (int i = 0; i < 2 && i < n; i++) {
    K[2 * i] = t[i].K_I;
    K[2 * i + 1] = t[i].K_II;
  }
}

DX_TEST(rotation_translation_invariance) {
  plate_case pc = center_case(0.2, 31);
  pc.beta = 0.4; /* inclined: K_II != 0 */
  pc.tip_radius = 2;
  double K0[4], K1[4];
  dx_xfem_body *b = make_plate(&pc, NULL, 0, NULL, 0);
  tip_pair(b, K0);
  dx_xfem_body_destroy(b);
  pc.ang = 0.7;
  pc.tx = 3.0;
  pc.ty = -2.0;
  b = make_plate(&pc, NULL, 0, NULL, 0);
  tip_pair(b, K1);
  dx_xfem_body_destroy(b);
  double scale = fabs(K0[0]);
  DX_EXPECT(fabs(K0[1]) > 0.1 * scale);
  for (int i = 0; i < 4; i++) DX_EXPECT_NEAR(K1[i], K0[i], 1e-6 * scale);
  /* the comparison can fail: a different inclination gives different K */
  pc.beta = 0.45;
  b = make_plate(&pc, NULL, 0, NULL, 0);
  tip_pair(b, K1);
  dx_xfem_body_destroy(b);
  DX_EXPECT(fabs(K1[1] - K0[1]) > 1e-3 * scale);
}

DX_TEST(symmetric_mesh_and_load_give_zero_mode_two) {
  /* even cell counts: the mesh is mirror-symmetric about the crack line
   * (the crack runs along element edges, a hard case too) */
  plate_case pc = center_case(0.25, 40);
  pc.ny = 80;
  pc.a = 0.25 + 0.5 / 40 * 0.37; /* tips inside elements */
  dx_xfem_body *b = make_plate(&pc, NULL, 0, NULL, 0);
  double K[4];
  tip_pair(b, K);
  dx_xfem_body_destroy(b);
  DX_EXPECT(K[0] > 0);
  /* not exactly 0: the collapsed Gauss rules of blending elements are not
   * mirror images of each other, a quadrature error of ~3e-4 K_I */
  DX_EXPECT_NEAR(K[1], 0, 1e-3 * K[0]);
  DX_EXPECT_NEAR(K[3], 0, 1e-3 * K[0]);
  DX_EXPECT_NEAR(K[2], K[0], 1e-3 * K[0]);
  double exact = sqrt(1 / cos(M_PI * pc.a)) * 1e6 * sqrt(M_PI * pc.a);
  DX_EXPECT_REL(K[0], exact, 0.03);
}

DX_TEST(linear_in_load) {
  plate_case pc = center_case(0.2, 31);
  pc.beta = 0.3;
  double K0[4], K1[4];
  dx_xfem_body *b = make_plate(&pc, NULL, 0, NULL, 0);
  tip_pair(b, K0);
  dx_xfem_body_destroy(b);
  pc.sigma *= 3.7;
  b = make_plate(&pc, NULL, 0, NULL, 0);
  tip_pair(b, K1);
  dx_xfem_body_destroy(b);
  for (int i = 0; i < 4; i++) DX_EXPECT_NEAR(K1[i], 3.7 * K0[i], 1e-8 * fabs(K1[0]));
}

DX_TEST(q_radius_independence) {
  /* documented range: r_q = 2.5 .. 4 h (outside the radius-2h enrichment and
   * its blending ring), K_I within 1 % of each other */
  const double rq[6] = {1.5, 2.0, 2.5, 3.0, 3.5, 4.0};
  printf("  q radius / h : Kbar tip-element enr. | radius-2h enr. (a/W = 1/4, h = W/41)\n");
  for (int e = 0; e < 2; e++) {
    double k[6];
    for (int i = 0; i < 6; i++) {
      plate_case pc = center_case(0.25, 41);
      pc.q_radius = rq[i];
      pc.tip_radius = e ? 2 : 0;
      dx_xfem_body *b = make_plate(&pc, NULL, 0, NULL, 0);
      double K[4];
      tip_pair(b, K);
      dx_xfem_body_destroy(b);
      k[i] = K[0] / (1e6 * sqrt(M_PI * 0.25));
      printf("  %s %.1f : %.4f\n", e ? "radius" : "tip-el", rq[i], k[i]);
    }
    for (int i = 2; i < 6; i++) DX_EXPECT_REL(k[i], k[3], 0.01);
  }
}

DX_TEST(inclined_crack_infinite_plate) {
  /* a small crack (a/W = 0.05) in a large plate, graded mesh:
   * K_I = s sqrt(pi a) cos^2 b, K_II = s sqrt(pi a) sin b cos b */
  double a = 0.05;
  static double xs[400];
  int n = dx_xfem_graded_lines(-0.5, 0.5, 0.0013, 1.6 * a, a / 12, 1.15, 0.05, xs, 400);
  DX_EXPECT(n > 10);
  const double betas[3] = {M_PI / 6, M_PI / 4, M_PI / 3};
  for (int i = 0; i < 3; i++) {
    plate_case pc = {.W = 1, .H = 1, .a = a, .beta = betas[i], .sigma = 1e6, .tip_radius = 2,
                     .hold_a = -1, .hold_b = -1, .nx = n - 1, .ny = n - 1};
    dx_xfem_body *b = make_plate(&pc, xs, n, xs, n);
    double K[4];
    tip_pair(b, K);
    dx_xfem_body_destroy(b);
    double k0 = 1e6 * sqrt(M_PI * a), c = cos(betas[i]), s = sin(betas[i]);
    printf("  beta %4.1f deg: K_I/K0 %.4f (exact %.4f), K_II/K0 %.4f (exact %.4f)\n",
           betas[i] * 180 / M_PI, K[0] / k0, c * c, K[1] / k0, s * c);
    for (int t = 0; t < 2; t++) {
      DX_EXPECT_REL(K[2 * t], k0 * c * c, 0.03);
      DX_EXPECT_REL(K[2 * t + 1], k0 * s * c, 0.03);
    }
  }
}

/* an octagon loaded by four almost balanced point forces, with a crack */
static dx_xfem_body *octagon(int ha, int hb) {
  double px[8], py[8];
  for (int k = 0; k < 8; k++) {
    px[k] = 0.3 * cos(2 * M_PI * k / 8 + 0.1);
    py[k] = 0.3 * sin(2 * M_PI * k / 8 + 0.1);
  }
  dx_xfem_material mat = rock();
  dx_xfem_options opt;
  dx_xfem_options_default(&opt);
  opt.h = 0.03;
  dx_xfem_body *b;
  dx_error err;
  DX_EXPECT(dx_xfem_body_create(px, py, 8, &mat, &opt, &b, &err) == DX_OK);
  double cx[2] = {-0.08, 0.07}, cy[2] = {-0.01, 0.03};
  DX_EXPECT(dx_xfem_body_add_crack(b, cx, cy, 2, &err) == DX_OK);
  /* the contact points on the boundary (edge midpoints), forces inward, not balanced */
  for (int k = 0; k < 8; k += 2) {
    double mx = 0.5 * (px[k] + px[(k + 1) % 8]), my = 0.5 * (py[k] + py[(k + 1) % 8]);
    double f = 1e5 * (1 + 0.1 * k);
    dx_xfem_body_point_load(b, mx, my, -f * mx / 0.3 + 2e3 * k, -f * my / 0.3, &err);
  }
  dx_xfem_body_free(b, ha, hb);
  return b;
}

DX_TEST(inertia_relief_independent_of_held_nodes) {
  double K[3][4];
  int holds[3][2] = {{-1, -1}, {5, 17}, {40, 3}};
  double sig[3][3];
  for (int i = 0; i < 3; i++) {
    dx_xfem_body *b = octagon(holds[i][0], holds[i][1]);
    tip_pair(b, K[i]);
    dx_xfem_stress_at(b, 7, b->mesh->x[b->mesh->tri[21]] * 0.99, b->mesh->y[b->mesh->tri[21]] * 0.99, sig[i]);
    dx_xfem_body_destroy(b);
  }
  DX_EXPECT(fabs(K[0][0]) > 1e3);
  for (int i = 1; i < 3; i++) {
    for (int j = 0; j < 4; j++) DX_EXPECT_NEAR(K[i][j], K[0][j], 1e-7 * fabs(K[0][0]));
    for (int j = 0; j < 3; j++) DX_EXPECT_NEAR(sig[i][j], sig[0][j], 1e-7 * (fabs(sig[0][0]) + fabs(sig[0][1])));
  }
}

DX_TEST(factor_is_cached) {
  dx_xfem_body *b = octagon(-1, -1);
  double K0[4], K1[4];
  tip_pair(b, K0);
  DX_EXPECT_INT(b->n_factor, 1);
  DX_EXPECT_INT(b->n_analyze, 1);
  /* the same loads again: the solution stands, no solve at all */
  dx_error err;
  tip_pair(b, K1);
  for (int i = 0; i < 4; i++) DX_EXPECT(K1[i] == K0[i]);
  DX_EXPECT_INT(b->n_solve, 1);
  /* the same loads marked changed: a solve on the cached factor, same K */
  b->solved = false;
  tip_pair(b, K1);
  for (int i = 0; i < 4; i++) DX_EXPECT_NEAR(K1[i], K0[i], 1e-12 * fabs(K0[0]));
  DX_EXPECT_INT(b->n_solve, 2);
  /* a new load on the same body: no new factorization */
  for (int i = 0; i < b->npl; i++) { b->pl[i].fx *= 2; b->pl[i].fy *= 2; }
  b->solved = false;
  tip_pair(b, K1);
  for (int i = 0; i < 4; i++) DX_EXPECT_NEAR(K1[i], 2 * K0[i], 1e-9 * fabs(K0[0]));
  DX_EXPECT_INT(b->n_factor, 1);
  DX_EXPECT_INT(b->n_solve, 3);
  /* the load vector is linear in the loads: doubled, it moved by exactly 1
   * relative to the last solve's (a quarter of it back: 0.75) */
  {
    dx_xfem_worker *wk;
    DX_EXPECT(dx_xfem_worker_create(&wk, &err) == DX_OK);
    const double *f;
    DX_EXPECT(dx_xfem_worker_loads(wk, b, &f, &err) == DX_OK);
    DX_EXPECT_NEAR(dx_xfem_load_change(b, f), 0.0, 1e-15);
    for (int i = 0; i < b->npl; i++) { b->pl[i].fx *= 0.25; b->pl[i].fy *= 0.25; }
    DX_EXPECT(dx_xfem_worker_loads(wk, b, &f, &err) == DX_OK);
    DX_EXPECT_NEAR(dx_xfem_load_change(b, f), 0.75, 1e-14);
    for (int i = 0; i < b->npl; i++) { b->pl[i].fx *= 4; b->pl[i].fy *= 4; }
    dx_xfem_worker_destroy(wk);
  }
  /* a crack change invalidates the factor (and the pattern, so the analysis) */
  double cx[2] = {0.1, 0.15}, cy[2] = {-0.15, -0.1};
  DX_EXPECT(dx_xfem_body_add_crack(b, cx, cy, 2, &err) == DX_OK);
  dx_xfem_tip t[8];
  DX_EXPECT_INT(solve_tips(b, t), 4);
  DX_EXPECT_INT(b->n_factor, 2);
  DX_EXPECT_INT(b->n_analyze, 2);
  dx_xfem_body_destroy(b);
}

DX_TEST(zz_cleanup) {
  dx_xfem_worker_destroy(W_);
  W_ = NULL;
  DX_EXPECT(1);
}
