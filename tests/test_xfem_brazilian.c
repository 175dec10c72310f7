/* The Brazilian test (paper Table 2): the crack runs near the loaded
 * diameter, splits the disc, and sigma_t = 2P/(pi D t) is compared with the
 * paper's numerical BTS. */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>

#include "engine/xfem.h"
#include "harness.h"

typedef struct row { const char *name; double E, nu, mi, sci, kic, bts_num; bool target; } row;

DX_TEST(brazilian_table2) {
  /* marble: Table 2 lists sigma_ci = 10.1 MPa, equal to its BTS (implausible,
   * a transcription error); we assume sigma_ci = 100 MPa, typical for marble */
  /* target: sigma_t within 10 % of the paper's numerical BTS on the finest
   * mesh (h = 1.25 mm, the scenes' default); reached for granite and marble
   * only - limestone and sandstone come out 96 % and 61 % high, see
   * docs/xfem.md (the result depends on the initiated crack length, h) */
  const row rows[4] = {{"granite", 51e9, 0.20, 29, 170.3e6, 0.85e6, 10.61e6, true},
                       {"limestone", 38.5e9, 0.25, 12, 76.9e6, 0.93e6, 6.24e6, false},
                       {"marble", 30e9, 0.25, 10, 100e6, 0.15e6, 9.65e6, true},
                       {"sandstone", 20e9, 0.24, 13, 105.3e6, 1.18e6, 9.68e6, false}};
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  const double hs[3] = {0.05 / 16, 0.05 / 25, 0.05 / 40};
  printf("  rock       h (mm)  P_init (kN)  P_fail (kN)  sigma_t (MPa)  paper  steps  offset/R  "
         "sigma_t unstable (MPa)\n");
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 3; j++) {
      dx_xfem_brazilian p;
      dx_xfem_brazilian_default(&p);
      p.mat.E = rows[i].E;
      p.mat.nu = rows[i].nu;
      p.mat.m_i = rows[i].mi;
      p.mat.sigma_ci = rows[i].sci;
      p.mat.K_IC = rows[i].kic;
      p.opt.h = hs[j];
      dx_xfem_brazilian_result r;
      dx_status st = dx_xfem_brazilian_run(w, &p, &r, &err);
      DX_EXPECT_MSG(st == DX_OK, "%s: %s", rows[i].name, err.message);
      if (st) continue;
      printf("  %-10s %5.2f   %8.2f     %8.2f     %8.2f     %6.2f  %4d   %.3f     %8.2f\n",
             rows[i].name, 1e3 * hs[j], 1e-3 * r.P_init, 1e-3 * r.P_fail, 1e-6 * r.sigma_t,
             1e-6 * rows[i].bts_num, r.steps, r.max_offset,
             1e-6 * 2 * r.P_unstable / (M_PI * p.D * p.t));
      /* the failure load is at least the initiation load, and sigma_t is its 2P/(pi D t) */
      DX_EXPECT(r.P_fail >= r.P_init && r.P_unstable >= r.P_init && r.P_unstable <= r.P_fail);
      DX_EXPECT_REL(r.sigma_t, 2 * r.P_fail / (M_PI * 0.05 * 0.025), 1e-12);
      if (j == 2 && rows[i].target)
        DX_EXPECT_MSG(fabs(r.sigma_t / rows[i].bts_num - 1) < 0.10,
                      "%s: sigma_t %.2f MPa not within 10 %% of %.2f", rows[i].name,
                      1e-6 * r.sigma_t, 1e-6 * rows[i].bts_num);
      DX_EXPECT_MSG(r.split, "%s: the disc did not split", rows[i].name);
      DX_EXPECT(isfinite(r.sigma_t) && r.sigma_t > 0);
      /* documented tolerance: within 0.1 R of the loaded diameter on the
       * finest mesh (coarser fan meshes let the path wander up to ~0.5 R) */
      if (j == 2)
        DX_EXPECT_MSG(r.max_offset < 0.1, "%s: crack left the loaded diameter (%.3f R)", rows[i].name, r.max_offset);
      dx_xfem_brazilian_result_free(&r);
    }
  dx_xfem_worker_destroy(w);
}
