/* Fracture criteria: maximum circumferential tensile stress (propagation,
 * paper eqs. 14-15) and Hoek-Brown for intact rock (initiation). */
#include <math.h>

#include "engine/xfem/xfem.h"

void dx_xfem_mcs(double K_I, double K_II, double *alpha, double *K_eq) {
  /* eq. 14, alpha = 2 atan[(K_I/K_II - sign(K_II) sqrt((K_I/K_II)^2 + 8)) / 4],
   * equals 2 atan[(K_I - sqrt(K_I^2 + 8 K_II^2)) / (4 K_II)]; for K_I >= 0 the
   * rationalized form -2 K_II / (K_I + sqrt(...)) avoids the cancellation
   * and the division by a vanishing K_II */
  double a = 0, root = sqrt(K_I * K_I + 8 * K_II * K_II);
  if (K_I >= 0) {
    if (root > 0) a = 2 * atan(-2 * K_II / (K_I + root));
  } else if (K_II != 0) {
    a = 2 * atan((K_I - root) / (4 * K_II));
  }
  double ch = cos(a / 2);
  *alpha = a;
  *K_eq = K_I * ch * ch * ch - 1.5 * K_II * ch * sin(a); /* eq. 15 */
}

double dx_xfem_hb_ratio(double s1, double s3, double sci, double mi) {
  /* Scale the state by lambda until it meets s1 = s3 + sci sqrt(mi s3/sci + 1):
   * lambda^2 (s1-s3)^2 = sci^2 + mi sci lambda s3, positive root.  The
   * tensile cut-off s3 = -sci/mi is where the envelope closes (s1 = s3); it
   * is checked separately so that equal biaxial tension is covered. */
  double A = (s1 - s3) * (s1 - s3), B = mi * sci * s3, C = sci * sci;
  double r = 0;
  if (A > 0) {
    double lam = (B + sqrt(B * B + 4 * A * C)) / (2 * A);
    r = 1 / lam;
  }
  if (s3 < 0 && -s3 * mi / sci > r) r = -s3 * mi / sci;
  return r;
}

void dx_xfem_principal(const double s[3], double *s_max, double *s_min, double *angle) {
  double m = 0.5 * (s[0] + s[1]), d = 0.5 * (s[0] - s[1]), R = hypot(d, s[2]);
  *s_max = m + R;
  *s_min = m - R;
  *angle = 0.5 * atan2(2 * s[2], s[0] - s[1]);
}
