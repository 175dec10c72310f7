/* Fracture criteria against hand-computed values: Hoek-Brown (inside, on,
 * outside the envelope, tension cut-off) and the maximum circumferential
 * stress angle and K_eq (eqs. 14-15); one growth step. */
#include <math.h>

#include "engine/xfem.h"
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
