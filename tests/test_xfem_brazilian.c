/* The Brazilian test (paper Table 2): the crack runs near the loaded
 * diameter, splits the disc, and sigma_t = 2P/(pi D t) is compared with the
 * paper's numerical BTS. */
#include <math.h>
#include <stdio.h>

#include "engine/xfem.h"
#include "harness.h"

typedef struct row { const char *name; double E, nu, mi, sci, kic, bts_num; } row;

DX_TEST(brazilian_table2) {
  /* marble: Table 2 lists sigma_ci = 10.1 MPa, equal to its BTS (implausible,
   * a transcription error); we assume sigma_ci = 100 MPa, typical for marble */
  const row rows[4] = {{"granite", 51e9, 0.20, 29, 170.3e6, 0.85e6, 10.61e6},
                       {"limestone", 38.5e9, 0.25, 12, 76.9e6, 0.93e6, 6.24e6},
                       {"marble", 30e9, 0.25, 10, 100e6, 0.15e6, 9.65e6},
                       {"sandstone", 20e9, 0.24, 13, 105.3e6, 1.18e6, 9.68e6}};
  dx_xfem_worker *w;
  dx_error err;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  const double hs[3] = {0.05 / 16, 0.05 / 25, 0.05 / 40};
  printf("  rock       h (mm)  P_init (kN)  P_fail (kN)  sigma_t (MPa)  paper  steps  offset/R\n");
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
      printf("  %-10s %5.2f   %8.2f     %8.2f     %8.2f     %6.2f  %4d   %.3f\n", rows[i].name,
             1e3 * hs[j], 1e-3 * r.P_init, 1e-3 * r.P_fail, 1e-6 * r.sigma_t,
             1e-6 * rows[i].bts_num, r.steps, r.max_offset);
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
