/* Fracture criteria against hand-computed values: Hoek-Brown (inside, on,
 * outside the envelope, tension cut-off) and the maximum circumferential
 * stress angle and K_eq (eqs. 14-15); one growth step. */
#include <math.h>
#include <stdlib.h>

#include "engine/xfem/xfem.h"
#include "harness.h"

DX_TEST(hoek_brown_hand_values) {
  double sci = 30e6, mi = 25;
  /* uniaxial compression at sigma_ci lies on the envelope */
  DX_EXPECT_NEAR(dx_xfem_hb_ratio(sci, 0, sci, mi), 1.0, 1e-12);
  DX_EXPECT_NEAR(dx_xfem_hb_ratio(0.5 * sci, 0, sci, mi), 0.5, 1e-12);
  /* s3 = 2 MPa: envelope s1 = 2 + 30 sqrt(25*2/30 + 1) = 2 + 30*1.63299 = 50.99 MPa */
  double s1 = 2e6 + 30e6 * sqrt(25.0 * 2 / 30 + 1);
  DX_EXPECT_NEAR(dx_xfem_hb_ratio(s1, 2e6, sci, mi), 1.0, 1e-9);
  DX_EXPECT(dx_xfem_hb_ratio(0.9 * s1, 2e6, sci, mi) < 1);
  DX_EXPECT(dx_xfem_hb_ratio(1.1 * s1, 2e6, sci, mi) > 1);
  /* uniaxial tension T on the envelope: T = sci (sqrt(mi^2 + 4) - mi) / 2 */
  double T = sci * (sqrt(mi * mi + 4) - mi) / 2;
  DX_EXPECT_NEAR(dx_xfem_hb_ratio(0, -T, sci, mi), 1.0, 1e-9);
  /* equal biaxial tension: the cut-off s3 = -sci/mi */
  DX_EXPECT_NEAR(dx_xfem_hb_ratio(-sci / mi, -sci / mi, sci, mi), 1.0, 1e-12);
  DX_EXPECT_NEAR(dx_xfem_hb_ratio(-0.5 * sci / mi, -0.5 * sci / mi, sci, mi), 0.5, 1e-12);
  /* hydrostatic compression never fails */
  DX_EXPECT_NEAR(dx_xfem_hb_ratio(5e6, 5e6, sci, mi), 0.0, 0);
}

DX_TEST(max_circumferential_stress) {
  double a, k;
  dx_xfem_mcs(1.0, 0.0, &a, &k);
  DX_EXPECT_NEAR(a, 0, 1e-15);
  DX_EXPECT_NEAR(k, 1.0, 1e-15);
  /* pure mode II: alpha = -2 atan(1/sqrt 2) = -70.53 deg, K_eq = 2/sqrt(3) K_II */
  dx_xfem_mcs(0.0, 1.0, &a, &k);
  DX_EXPECT_NEAR(a, -2 * atan(1 / sqrt(2.0)), 1e-12);
  DX_EXPECT_NEAR(k, 2 / sqrt(3.0), 1e-12);
  dx_xfem_mcs(0.0, -1.0, &a, &k);
  DX_EXPECT_NEAR(a, 2 * atan(1 / sqrt(2.0)), 1e-12);
  DX_EXPECT_NEAR(k, 2 / sqrt(3.0), 1e-12);
  /* small K_II of either sign: the angle is small and opposes K_II
   * (this caught a sign error in the first version) */
  dx_xfem_mcs(1.0, -0.01, &a, &k);
  DX_EXPECT(a > 0 && a < 0.03);
  DX_EXPECT_NEAR(k, 1.0, 1e-3);
  dx_xfem_mcs(1.0, 0.01, &a, &k);
  DX_EXPECT(a < 0 && a > -0.03);
  /* eq. 14 literally, K_I/K_II = 2 */
  dx_xfem_mcs(2.0, 1.0, &a, &k);
  DX_EXPECT_NEAR(a, 2 * atan(0.25 * (2 - sqrt(4 + 8.0))), 1e-12);
  /* the angle maximizes the hoop stress: d sigma_theta / d theta = 0 there,
   * K_I sin a + K_II (3 cos a - 1) = 0 */
  DX_EXPECT_NEAR(2.0 * sin(a) + 1.0 * (3 * cos(a) - 1), 0, 1e-12);
  /* closed crack: K_eq < 0 */
  dx_xfem_mcs(-1.0, 0.0, &a, &k);
  DX_EXPECT(k < 0);
}

DX_TEST(principal_stresses) {
  double s[3] = {3e6, -1e6, 2e6}, mx, mn, ang;
  dx_xfem_principal(s, &mx, &mn, &ang);
  DX_EXPECT_NEAR(mx, 1e6 + sqrt(8.0) * 1e6, 1e-6);
  DX_EXPECT_NEAR(mn, 1e6 - sqrt(8.0) * 1e6, 1e-6);
  /* the traction on the plane normal to ang is mx along ang */
  double c = cos(ang), si = sin(ang);
  DX_EXPECT_NEAR(s[0] * c + s[2] * si, mx * c, 1e-6);
  DX_EXPECT_NEAR(s[2] * c + s[1] * si, mx * si, 1e-6);
}

/* The assembly keeps caches (standard block, unenriched element stiffness,
 * pattern, node ordering).  After growth steps its K must equal a dense
 * assembly done here from the shape functions and integration points
 * alone; the same comparison must fail for a body whose K is stale. */
static double dense_k_error(dx_xfem_body *b, const dx_xfem_body *ref) {
  /* ref: the body whose integration points and shape functions define K */
  int n = ref->ndof;
  double *Kd = calloc((size_t)n * (size_t)n, sizeof(double));
  double D[9];
  dx_xfem_elasticity(&ref->mat, D);
  int dofs[DX_XFEM_MAXLOC];
  double N[DX_XFEM_MAXLOC], Nx[DX_XFEM_MAXLOC], Ny[DX_XFEM_MAXLOC];
  for (int e = 0; e < ref->mesh->ne; e++)
    for (int g = ref->gp_ptr[e]; g < ref->gp_ptr[e + 1]; g++) {
      const dx_xfem_gp *p = &ref->gp[g];
      int nf = dx_xfem_shape(ref, e, p->x, p->y, dofs, N, Nx, Ny);
      double w = p->w * ref->mat.thickness;
      for (int i = 0; i < nf; i++)
        for (int j = 0; j < nf; j++) {
          /* B_i = [[Nx,0],[0,Ny],[Ny,Nx]]; K_ij = B_i^T D B_j */
          double Bi[3][2] = {{Nx[i], 0}, {0, Ny[i]}, {Ny[i], Nx[i]}};
          double Bj[3][2] = {{Nx[j], 0}, {0, Ny[j]}, {Ny[j], Nx[j]}};
          for (int a = 0; a < 2; a++)
            for (int c = 0; c < 2; c++) {
              double v = 0;
              for (int r = 0; r < 3; r++)
                for (int s = 0; s < 3; s++) v += Bi[r][a] * D[3 * r + s] * Bj[s][c];
              Kd[(size_t)(dofs[i] + a) * (size_t)n + (size_t)(dofs[j] + c)] += w * v;
            }
        }
    }
  /* compare the free-free upper triangle; K of b is CSC upper */
  const cholmod_sparse *K = b->K;
  const int *Kp = K->p, *Ki = K->i;
  const double *Kx = K->x;
  double worst = 0, scale = 0;
  for (int j = 0; j < n; j++)
    for (int i = 0; i <= j; i++) scale = fmax(scale, fabs(Kd[(size_t)i * (size_t)n + (size_t)j]));
  double *Ks = calloc((size_t)n * (size_t)n, sizeof(double));
  for (int j = 0; j < n && j < (int)K->ncol; j++)
    for (int p = Kp[j]; p < Kp[j + 1]; p++) Ks[(size_t)Ki[p] * (size_t)n + (size_t)j] = Kx[p];
  for (int j = 0; j < n; j++)
    for (int i = 0; i <= j; i++) {
      if (b->dof_fix[i] >= 0 || b->dof_fix[j] >= 0) continue;
      worst = fmax(worst, fabs(Ks[(size_t)i * (size_t)n + (size_t)j] -
                               Kd[(size_t)i * (size_t)n + (size_t)j]));
    }
  free(Kd);
  free(Ks);
  return worst / scale;
}

DX_TEST(cached_assembly_equals_dense_assembly) {
  double px[6], py[6];
  for (int i = 0; i < 6; i++) {
    px[i] = 0.3 * cos(2 * M_PI * i / 6 + 0.1);
    py[i] = 0.3 * sin(2 * M_PI * i / 6 + 0.1);
  }
  dx_xfem_material mat = {.E = 20e9, .nu = 0.2, .K_IC = 0.2e6, .sigma_ci = 30e6, .m_i = 25,
                          .thickness = 0.5};
  dx_xfem_options o;
  dx_xfem_options_default(&o);
  o.h = 0.07;
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  dx_xfem_body *b;
  DX_EXPECT(dx_xfem_body_create(px, py, 6, &mat, &o, &b, &err) == DX_OK);
  dx_xfem_body_free(b, -1, -1);
  DX_EXPECT(dx_xfem_body_point_load(b, 0.25, 0.0, -1e5, 0, &err) == DX_OK);
  DX_EXPECT(dx_xfem_body_point_load(b, -0.25, 0.05, 1e5, 0, &err) == DX_OK);
  DX_EXPECT(dx_xfem_solve(w, b, &err) == DX_OK);
  DX_EXPECT(dense_k_error(b, b) < 1e-12); /* uncracked */
  double cx[2] = {-0.06, 0.05}, cy[2] = {0.013, -0.021};
  DX_EXPECT(dx_xfem_body_add_crack(b, cx, cy, 2, &err) == DX_OK);
  dx_xfem_body *stale = NULL;
  for (int step = 0; step < 3; step++) {
    DX_EXPECT(dx_xfem_solve(w, b, &err) == DX_OK);
    double e = dense_k_error(b, b);
    DX_EXPECT_MSG(e < 1e-12, "step %d: relative K error %.3g (%d DOFs)", step, e, b->ndof);
    dx_xfem_tip tips[4];
    int nt = dx_xfem_sif(b, tips, 4), grown;
    DX_EXPECT(nt == 2);
    DX_EXPECT(dx_xfem_grow(b, tips, nt, 1e30, &grown, &err) == DX_OK && grown == 2);
  }
  /* the comparison sees a wrong cache: spoil one standard entry (+1 %) of
   * the cached block and reassemble */
  DX_EXPECT(dx_xfem_solve(w, b, &err) == DX_OK);
  DX_EXPECT(dense_k_error(b, b) < 1e-12);
  int j = b->mesh->nn; /* a column in the middle, its diagonal */
  b->kss_x[b->kss_p[j + 1] - 1] *= 1.01;
  DX_EXPECT(dx_xfem_assemble(w, b, &err) == DX_OK);
  if (b->dof_fix[j] < 0) DX_EXPECT(dense_k_error(b, b) > 1e-4);
  /* a copy builds its caches afresh and matches */
  DX_EXPECT(dx_xfem_body_copy(b, &stale, &err) == DX_OK);
  DX_EXPECT(dx_xfem_solve(w, stale, &err) == DX_OK);
  DX_EXPECT(dense_k_error(stale, stale) < 1e-12);
  dx_xfem_body_destroy(stale);
  dx_xfem_body_destroy(b);
  dx_xfem_worker_destroy(w);
}

/* ---- the Schur-complement factorization against the plain one ------------ */

/* Largest |u_a - u_b| over the DOFs, relative to max |u_a|. */
static double u_diff(const dx_xfem_body *a, const dx_xfem_body *b) {
  double d = 0, s = 0;
  for (int i = 0; i < a->ndof; i++) {
    d = fmax(d, fabs(a->u[i] - b->u[i]));
    s = fmax(s, fabs(a->u[i]));
  }
  return d / s;
}

/* Largest SIF difference over the tips, relative to the largest |K|. */
static double sif_diff(const dx_xfem_body *a, const dx_xfem_body *b, int *ntips) {
  dx_xfem_tip ta[16], tb[16];
  int na = dx_xfem_sif(a, ta, 16), nb = dx_xfem_sif(b, tb, 16);
  *ntips = na == nb ? na : -1;
  double d = 0, s = 0;
  for (int i = 0; i < na && i < nb; i++) {
    d = fmax(d, fmax(fabs(ta[i].K_I - tb[i].K_I), fabs(ta[i].K_II - tb[i].K_II)));
    s = fmax(s, fmax(fabs(ta[i].K_I), fabs(ta[i].K_II)));
  }
  return s > 0 ? d / s : 1;
}

/* Irregular convex 9-gon of radius ~0.3 m (the benchmark's particle shape). */
static void polygon9(int k, double *x, double *y) {
  for (int i = 0; i < 9; i++) {
    double a = 2 * M_PI * (i + 0.125 * sin(1.7 * k + 2.3 * i)) / 9 + 0.37 * k;
    double r = 0.3 * (1 + 0.05 * cos(3.1 * k + 1.3 * i));
    x[i] = r * cos(a);
    y[i] = r * sin(a);
  }
}

/* Several cracked bodies, each solved twice, by the plain CHOLMOD
 * factorization of K and by the Schur complement on the standard factor,
 * then grown two steps (the Schur path reuses its standard factor): the
 * displacements and SIFs agree to 1e-10.  Bodies: free (inertia relief)
 * and fixed; one interior crack, an edge crack, two cracks; tip and radius
 * branch enrichment. */
DX_TEST(schur_factor_equals_plain_factor) {
  dx_xfem_material mat = {.E = 20e9, .nu = 0.2, .K_IC = 0.2e6, .sigma_ci = 30e6, .m_i = 25,
                          .thickness = 1};
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  int nschur = 0;
  for (int cs = 0; cs < 5; cs++) {
    double px[9], py[9];
    polygon9(cs, px, py);
    dx_xfem_options o;
    dx_xfem_options_default(&o);
    o.h = cs == 4 ? 0.06 : 0.035;
    if (cs == 3) o.tip_radius = 2;
    dx_xfem_body *a = NULL, *b = NULL;
    DX_EXPECT(dx_xfem_body_create(px, py, 9, &mat, &o, &a, &err) == DX_OK);
    if (cs == 2) { /* held at two far nodes instead of inertia relief */
      DX_EXPECT(dx_xfem_body_fix(a, px[0], py[0], 0, 0, &err) == DX_OK);
      DX_EXPECT(dx_xfem_body_fix(a, px[0], py[0], 1, 0, &err) == DX_OK);
      DX_EXPECT(dx_xfem_body_fix(a, px[4], py[4], 1, 1e-6, &err) == DX_OK);
    } else {
      dx_xfem_body_free(a, -1, -1);
    }
    for (int c = 0; c < 3; c++) {
      int v = (3 * c + cs) % 9, u = (v + 1) % 9;
      double x = 0.5 * (px[v] + px[u]), y = 0.5 * (py[v] + py[u]), r = hypot(x, y);
      DX_EXPECT(dx_xfem_body_point_load(a, x, y, -1e5 * x / r, -1e5 * (1 + 0.2 * c) * y / r, &err) == DX_OK);
    }
    double c1x[2] = {-0.08, 0.07}, c1y[2] = {0.01, -0.02};
    double c2x[2] = {0.5, 0.1}, c2y[2] = {0.03, 0.05}; /* from outside: an edge crack */
    double c3x[2] = {-0.05, 0.0}, c3y[2] = {0.12, 0.2};
    if (cs == 1) DX_EXPECT(dx_xfem_body_add_crack(a, c2x, c2y, 2, &err) == DX_OK);
    else DX_EXPECT(dx_xfem_body_add_crack(a, c1x, c1y, 2, &err) == DX_OK);
    if (cs == 4) DX_EXPECT(dx_xfem_body_add_crack(a, c3x, c3y, 2, &err) == DX_OK);
    DX_EXPECT(dx_xfem_body_copy(a, &b, &err) == DX_OK);
    a->plain_factor = true;
    for (int step = 0; step < 3; step++) {
      long fa = a->n_factor, fb = b->n_factor;
      DX_EXPECT(dx_xfem_solve(w, a, &err) == DX_OK);
      DX_EXPECT(dx_xfem_solve(w, b, &err) == DX_OK);
      DX_EXPECT_INT(a->ndof, b->ndof);
      /* the Schur path is taken while it costs fewer flops than about 4
       * factorizations of K_ss (the interior and edge crack here; radius
       * enrichment and two cracks on the coarse mesh fall back) */
      DX_EXPECT(!a->schur);
      if (cs <= 1 || (cs == 2 && step == 0))
        DX_EXPECT_MSG(b->schur && b->sch_ne == b->ndof - 2 * b->mesh->nn && b->sch_ne > 0,
                      "case %d step %d: the Schur path was not taken (%d enriched DOFs of %d)", cs,
                      step, b->ndof - 2 * b->mesh->nn, b->ndof);
      nschur += b->schur;
      DX_EXPECT_INT(a->n_factor, fa + 1);
      DX_EXPECT_INT(b->n_factor, fb + 1);
      int nt = 0;
      double du = u_diff(a, b), dk = sif_diff(a, b, &nt);
      DX_EXPECT_MSG(du < 1e-10 && dk < 1e-10 && nt > 0,
                    "case %d step %d (%d DOFs, %d enriched, %d tips): rel. u diff %.3g, SIF diff %.3g",
                    cs, step, a->ndof, b->sch_ne, nt, du, dk);
      /* grow both alike: the tips of the plain solution */
      dx_xfem_tip t[16];
      int n = dx_xfem_sif(a, t, 16), ga, gb;
      DX_EXPECT(dx_xfem_grow(a, t, n, 1e30, &ga, &err) == DX_OK);
      DX_EXPECT(dx_xfem_grow(b, t, n, 1e30, &gb, &err) == DX_OK);
      DX_EXPECT(ga == gb);
      if (ga == 0) break;
    }
    dx_xfem_body_destroy(a);
    dx_xfem_body_destroy(b);
  }
  DX_EXPECT(nschur >= 6);
  dx_xfem_worker_destroy(w);
}

/* The comparison above sees a wrong Schur factor: a coupling row of Z
 * spoiled by 1e-4 relative, or the enriched block of K by 1e-6 (a matrix
 * that is not the plain one's), moves the solution by far more than 1e-10. */
DX_TEST(schur_comparison_detects_a_wrong_factor) {
  dx_xfem_material mat = {.E = 20e9, .nu = 0.2, .K_IC = 0.2e6, .sigma_ci = 30e6, .m_i = 25,
                          .thickness = 1};
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  double px[9], py[9];
  polygon9(0, px, py);
  dx_xfem_options o;
  dx_xfem_options_default(&o);
  o.h = 0.035;
  dx_xfem_body *a = NULL, *b = NULL;
  DX_EXPECT(dx_xfem_body_create(px, py, 9, &mat, &o, &a, &err) == DX_OK);
  dx_xfem_body_free(a, -1, -1);
  DX_EXPECT(dx_xfem_body_point_load(a, 0.25, 0.02, -1e5, 0, &err) == DX_OK);
  DX_EXPECT(dx_xfem_body_point_load(a, -0.25, -0.03, 1e5, 2e4, &err) == DX_OK);
  double cx[2] = {-0.08, 0.07}, cy[2] = {0.01, -0.02};
  DX_EXPECT(dx_xfem_body_add_crack(a, cx, cy, 2, &err) == DX_OK);
  DX_EXPECT(dx_xfem_body_copy(a, &b, &err) == DX_OK);
  a->plain_factor = true;
  DX_EXPECT(dx_xfem_solve(w, a, &err) == DX_OK && dx_xfem_solve(w, b, &err) == DX_OK);
  DX_EXPECT(b->schur);
  DX_EXPECT(u_diff(a, b) < 1e-10);
  /* a spoiled row of Z: the largest entry of the last reached row (the
   * root's, which every enriched DOF reaches) */
  int ne = b->sch_ne;
  double *z = b->sch_Z + (size_t)(b->sch_nr - 1) * (size_t)b->sch_ld, keep[DX_XFEM_MAXLOC * 8];
  DX_EXPECT(ne <= (int)(sizeof keep / sizeof keep[0]));
  for (int i = 0; i < ne; i++) {
    keep[i] = z[i];
    z[i] *= 1 + 1e-4;
  }
  b->solved = false;
  DX_EXPECT(dx_xfem_solve(w, b, &err) == DX_OK);
  double bad = u_diff(a, b);
  DX_EXPECT_MSG(bad > 1e-8, "spoiled Z: rel. u diff only %.3g", bad);
  for (int i = 0; i < ne; i++) z[i] = keep[i];
  b->solved = false;
  DX_EXPECT(dx_xfem_solve(w, b, &err) == DX_OK);
  DX_EXPECT(u_diff(a, b) < 1e-10);
  /* a perturbed matrix: the enriched diagonal of the plain body's K spoiled
   * by 1e-6 and refactored in place (a new assembly would rebuild K) */
  int nn2 = 2 * a->mesh->nn;
  cholmod_sparse *K = a->K;
  const int *Kp = K->p;
  double *Kx = K->x;
  for (int j = nn2; j < a->ndof; j++) Kx[Kp[j + 1] - 1] *= 1 + 1e-6;
  DX_EXPECT(cholmod_factorize(K, a->L, &w->c));
  a->solved = false;
  DX_EXPECT(dx_xfem_solve(w, a, &err) == DX_OK);
  bad = u_diff(a, b);
  DX_EXPECT_MSG(bad > 1e-9, "perturbed K_ee: rel. u diff only %.3g", bad);
  dx_xfem_body_destroy(a);
  dx_xfem_body_destroy(b);
  dx_xfem_worker_destroy(w);
}
