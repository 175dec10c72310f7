/* The Brazilian test (paper Table 2): the crack runs near the loaded
 * diameter, splits the disc, and sigma_t = 2P/(pi D t) is compared with the
 * paper's numerical BTS.
 *
 * With Hoek-Brown initiation and K_IC propagation the split load depends on
 * the length of the initiated crack (the flaw, 5 mm by default).  Plane
 * elasticity under tractions does not depend on E or nu, so sigma_t / K_IC
 * is the same for every rock whose growth load exceeds its initiation load:
 * granite, limestone and sandstone then cannot all match Table 2 with one
 * flaw length (docs/xfem.md).  The test asserts that invariance, the rows
 * reached at the default flaw, mesh independence, and the flaw lengths at
 * which limestone and sandstone would be reached (documented as tuned). */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "engine/xfem/xfem.h"
#include "harness.h"

typedef struct row { const char *name; double E, nu, mi, sci, kic, bts_num; bool target; } row;

/* marble: Table 2 lists sigma_ci = 10.1 MPa, equal to its BTS (implausible,
 * a transcription error); we assume sigma_ci = 100 MPa, typical for marble */
static const row rows[4] = {{"granite", 51e9, 0.20, 29, 170.3e6, 0.85e6, 10.61e6, true},
                            {"limestone", 38.5e9, 0.25, 12, 76.9e6, 0.93e6, 6.24e6, false},
                            {"marble", 30e9, 0.25, 10, 100e6, 0.15e6, 9.65e6, true},
                            {"sandstone", 20e9, 0.24, 13, 105.3e6, 1.18e6, 9.68e6, false}};

static dx_status run_row(dx_xfem_worker *w, int i, double h, double flaw,
                         dx_xfem_brazilian_result *r, dx_error *err) {
  dx_xfem_brazilian p;
  dx_xfem_brazilian_default(&p);
  p.mat.E = rows[i].E;
  p.mat.nu = rows[i].nu;
  p.mat.m_i = rows[i].mi;
  p.mat.sigma_ci = rows[i].sci;
  p.mat.K_IC = rows[i].kic;
  p.opt.h = h;
  p.opt.init_length = flaw;
  dx_status st = dx_xfem_brazilian_run(w, &p, r, err);
  if (st == DX_OK)
    printf("  %-10s h %.2f mm flaw %5.2f mm  P_init %6.2f kN  P_fail %6.2f kN  sigma_t %6.2f MPa "
           "(paper %5.2f)  P_max %6.2f kN  steps %3d  offset %.3f R\n",
           rows[i].name, 1e3 * h, 1e3 * r->crack0, 1e-3 * r->P_init, 1e-3 * r->P_fail,
           1e-6 * r->sigma_t, 1e-6 * rows[i].bts_num, 1e-3 * r->P_max, r->steps, r->max_offset);
  return st;
}

static const double H_DEFAULT = 0.00125; /* the scenes' mesh size */

DX_TEST(brazilian_table2_default_flaw) {
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  double s_over_k[4] = {0};
  for (int i = 0; i < 4; i++) {
    dx_xfem_brazilian_result r;
    dx_status st = run_row(w, i, H_DEFAULT, DX_XFEM_BRAZILIAN_FLAW, &r, &err);
    DX_EXPECT_MSG(st == DX_OK, "%s: %s", rows[i].name, err.message);
    if (st) continue;
    /* the failure load is at least the initiation load; the default
     * definition is the peak before unstable growth */
    DX_EXPECT(r.P_fail >= r.P_init && r.P_unstable >= r.P_init && r.P_unstable <= r.P_max);
    DX_EXPECT_REL(r.P_fail, r.P_unstable, 1e-15);
    DX_EXPECT_REL(r.sigma_t, 2 * r.P_fail / (M_PI * 0.05 * 0.025), 1e-12);
    DX_EXPECT_REL(r.crack0, DX_XFEM_BRAZILIAN_FLAW, 1e-15);
    DX_EXPECT_MSG(r.split, "%s: the disc did not split", rows[i].name);
    /* documented tolerance: within 0.1 R of the loaded diameter */
    DX_EXPECT_MSG(r.max_offset < 0.1, "%s: crack left the loaded diameter (%.3f R)", rows[i].name,
                  r.max_offset);
    /* Hoek-Brown initiation: the centre of a flattened-platen disc carries
     * about the point-load tension 2P/(pi D t), so P_init is within a few
     * per cent of the Hoek-Brown tensile strength sigma_ci (sqrt(mi^2+4) - mi)/2 */
    double st_hb = rows[i].sci * (sqrt(rows[i].mi * rows[i].mi + 4) - rows[i].mi) / 2;
    DX_EXPECT_REL(2 * r.P_init / (M_PI * 0.05 * 0.025), st_hb, 0.08);
    if (rows[i].target)
      DX_EXPECT_MSG(fabs(r.sigma_t / rows[i].bts_num - 1) < 0.10,
                    "%s: sigma_t %.2f MPa not within 10 %% of %.2f", rows[i].name,
                    1e-6 * r.sigma_t, 1e-6 * rows[i].bts_num);
    else /* growth-controlled and well above the paper: not reached, see docs/xfem.md */
      DX_EXPECT_MSG(r.sigma_t > 1.3 * rows[i].bts_num, "%s: %.2f MPa: docs/xfem.md is out of date",
                    rows[i].name, 1e-6 * r.sigma_t);
    s_over_k[i] = r.P_fail > 1.01 * r.P_init ? r.sigma_t / rows[i].kic : 0;
    dx_xfem_brazilian_result_free(&r);
  }
  /* growth-controlled rows (granite, limestone, sandstone): sigma_t / K_IC is
   * one number (1/sqrt(m)) for the same flaw, whatever E and nu */
  DX_EXPECT(s_over_k[0] > 0 && s_over_k[1] > 0 && s_over_k[3] > 0);
  DX_EXPECT_REL(s_over_k[1], s_over_k[0], 0.02);
  DX_EXPECT_REL(s_over_k[3], s_over_k[0], 0.02);
  /* marble (K_IC 0.15 MPa m^0.5) grows at once: initiation controls */
  DX_EXPECT(s_over_k[2] == 0);
  dx_xfem_worker_destroy(w);
}

DX_TEST(brazilian_mesh_independent_and_flaw_dependent) {
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  /* granite: a physical flaw length makes sigma_t nearly mesh independent
   * (one-element flaws gave 10.6 / 29.7 / 11.2 MPa at these h) */
  double s[2];
  const double hs[2] = {0.002, H_DEFAULT};
  for (int j = 0; j < 2; j++) {
    dx_xfem_brazilian_result r;
    DX_EXPECT(run_row(w, 0, hs[j], DX_XFEM_BRAZILIAN_FLAW, &r, &err) == DX_OK);
    s[j] = r.sigma_t;
    dx_xfem_brazilian_result_free(&r);
  }
  DX_EXPECT_REL(s[0], s[1], 0.05);
  /* LEFM: the growth load of a central crack goes like 1/sqrt(length)
   * (times a geometry factor that grows with the length): doubling the
   * flaw lowers sigma_t by about sqrt 2 */
  dx_xfem_brazilian_result r;
  DX_EXPECT(run_row(w, 0, H_DEFAULT, 2 * DX_XFEM_BRAZILIAN_FLAW, &r, &err) == DX_OK);
  double ratio = s[1] / r.sigma_t;
  DX_EXPECT_MSG(ratio > 1.3 && ratio < 1.6, "sigma_t(5 mm) / sigma_t(10 mm) = %.3f", ratio);
  dx_xfem_brazilian_result_free(&r);
  /* the flaw lengths at which the other rows would be reached (tuned, not
   * Table 2 inputs): sandstone 10 mm, limestone 12.5 mm */
  const struct { int row; double flaw; } tuned[2] = {{3, 0.010}, {1, 0.0125}};
  for (int k = 0; k < 2; k++) {
    int i = tuned[k].row;
    DX_EXPECT(run_row(w, i, H_DEFAULT, tuned[k].flaw, &r, &err) == DX_OK);
    DX_EXPECT_MSG(fabs(r.sigma_t / rows[i].bts_num - 1) < 0.10, "%s with a %.1f mm flaw: %.2f MPa",
                  rows[i].name, 1e3 * tuned[k].flaw, 1e-6 * r.sigma_t);
    dx_xfem_brazilian_result_free(&r);
  }
  dx_xfem_worker_destroy(w);
}

DX_TEST(brazilian_failure_definitions) {
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  dx_xfem_brazilian p;
  dx_xfem_brazilian_default(&p);
  p.opt.h = 0.05 / 16;
  p.failure = DX_XFEM_FAIL_MAX;
  dx_xfem_brazilian_result r;
  DX_EXPECT(dx_xfem_brazilian_run(w, &p, &r, &err) == DX_OK);
  DX_EXPECT_REL(r.P_fail, r.P_max, 1e-15);
  DX_EXPECT(r.P_max >= r.P_unstable);
  dx_xfem_brazilian_result_free(&r);
  p.failure = 7;
  DX_EXPECT(dx_xfem_brazilian_run(w, &p, &r, &err) == DX_ERR_SCENE);
  DX_EXPECT(strstr(err.message, "failure") != NULL);
  dx_xfem_worker_destroy(w);
}
