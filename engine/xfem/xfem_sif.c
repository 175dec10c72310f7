/* Stress intensity factors by the interaction integral, domain form
 * (paper eqs. 5-13; Moës, Dolbow & Belytschko 1999):
 *   I = int_A [s_ij u^aux_i,1 + s^aux_ij u_i,1 - s_ij e^aux_ij delta_1j] q,j dA
 * in local tip coordinates (x1 along the crack, out of it), q = 1 at nodes
 * within r_q of the tip and 0 elsewhere, so only the ring of elements with
 * mixed q contributes.  K = E'/2 I with the unit mode I or mode II
 * auxiliary field, E' = E (plane stress) or E/(1-nu^2) (plane strain).
 *
 * The auxiliary displacements are the Williams/Westergaard near-tip fields.
 * The paper's eq. 13 has a typo: mode I u2 carries sin(th/2)[kappa - cos th]
 * (= sin(th/2)[kappa + 1 - 2 cos^2(th/2)]), not [kappa - sin th]. */
#include <math.h>
#include <stdlib.h>

#include "engine/xfem/xfem.h"

void dx_xfem_aux_fields(double r, double th, double kI, double kII, double mu, double kappa,
                        double sig[3], double du[2][2], double u[2]) {
  double s2 = sin(th / 2), c2 = cos(th / 2), s32 = sin(1.5 * th), c32 = cos(1.5 * th);
  double st = sin(th), ct = cos(th);
  double a = 1 / sqrt(2 * M_PI * r);
  sig[0] = a * (kI * c2 * (1 - s2 * s32) - kII * s2 * (2 + c2 * c32));
  sig[1] = a * (kI * c2 * (1 + s2 * s32) + kII * s2 * c2 * c32);
  sig[2] = a * (kI * s2 * c2 * c32 + kII * c2 * (1 - s2 * s32));
  /* u_i = (1/2mu) sqrt(r/2pi) g_i(th) */
  double g1 = kI * c2 * (kappa - ct) + kII * s2 * (kappa + 2 + ct);
  double g2 = kI * s2 * (kappa - ct) - kII * c2 * (kappa - 2 + ct);
  double g1p = kI * (-0.5 * s2 * (kappa - ct) + c2 * st) + kII * (0.5 * c2 * (kappa + 2 + ct) - s2 * st);
  double g2p = kI * (0.5 * c2 * (kappa - ct) + s2 * st) + kII * (0.5 * s2 * (kappa - 2 + ct) + c2 * st);
  double f = 1 / (2 * mu * sqrt(2 * M_PI)), sr = sqrt(r);
  u[0] = f * sr * g1;
  u[1] = f * sr * g2;
  /* d/dr = f g / (2 sqrt r), (1/r) d/dth = f g' / sqrt r */
  double r1 = f * g1 / (2 * sr), t1 = f * g1p / sr, r2 = f * g2 / (2 * sr), t2 = f * g2p / sr;
  du[0][0] = ct * r1 - st * t1;
  du[0][1] = st * r1 + ct * t1;
  du[1][0] = ct * r2 - st * t2;
  du[1][1] = st * r2 + ct * t2;
}

void dx_xfem_sif_tip(const dx_xfem_body *b, int crack, int end, double r_q, double *K_I,
                     double *K_II) {
  const dx_xfem_mesh *m = b->mesh;
  dx_xfem_tipframe fr = dx_xfem_tip_frame(b, crack, end);
  double E = b->mat.E, nu = b->mat.nu, mu = E / (2 * (1 + nu));
  double kappa = b->mat.plane_strain ? 3 - 4 * nu : (3 - nu) / (1 + nu);
  double Ep = b->mat.plane_strain ? E / (1 - nu * nu) : E;
  double D[9];
  dx_xfem_elasticity(&b->mat, D);
  double II[2] = {0, 0};
  double (*tris)[6] = malloc(sizeof(double[6]) * 256);
  int *tflag = malloc(sizeof(int) * 256);
  dx_xfem_gp *gp = malloc(sizeof(dx_xfem_gp) * 256);
  if (!tris || !tflag || !gp) {
    free(tris); free(tflag); free(gp);
    *K_I = *K_II = NAN;
    return;
  }
  int dofs[DX_XFEM_MAXLOC];
  double N[DX_XFEM_MAXLOC], Nx[DX_XFEM_MAXLOC], Ny[DX_XFEM_MAXLOC];
  double c = fr.c, s = fr.s;
  dx_xfem_shape_elem sp;
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    double q[3];
    int nin = 0;
    for (int a = 0; a < 3; a++) {
      q[a] = hypot(m->x[t[a]] - fr.x, m->y[t[a]] - fr.y) <= r_q ? 1 : 0;
      nin += (int)q[a];
    }
    if (nin == 0 || nin == 3) continue;
    /* grad q from the linear shape functions (constant on the element) */
    double a2 = 2 * m->area[e];
    double x0 = m->x[t[0]], y0 = m->y[t[0]], x1 = m->x[t[1]], y1 = m->y[t[1]];
    double x2 = m->x[t[2]], y2 = m->y[t[2]];
    double qx = (q[0] * (y1 - y2) + q[1] * (y2 - y0) + q[2] * (y0 - y1)) / a2;
    double qy = (q[0] * (x2 - x1) + q[1] * (x0 - x2) + q[2] * (x1 - x0)) / a2;
    double q1 = c * qx + s * qy, q2 = -s * qx + c * qy;
    int nt = dx_xfem_partition(b, e, tris, tflag, 256);
    /* the element's enrichment data once, not at every point (the same
     * values as dx_xfem_shape's) */
    dx_xfem_shape_prep(b, e, &sp);
    for (int i = 0; i < nt; i++) {
      int ng = dx_xfem_tri_rule(tris[i], tflag[i] ? b->opt.tip_order : 4, gp);
      for (int g = 0; g < ng; g++) {
        int nf = dx_xfem_shape_eval(b, &sp, gp[g].x, gp[g].y, dofs, N, Nx, Ny);
        double G[2][2] = {{0, 0}, {0, 0}};
        for (int k = 0; k < nf; k++) {
          double ux = b->u[dofs[k]], uy = b->u[dofs[k] + 1];
          G[0][0] += Nx[k] * ux;
          G[0][1] += Ny[k] * ux;
          G[1][0] += Nx[k] * uy;
          G[1][1] += Ny[k] * uy;
        }
        double ex = G[0][0], ey = G[1][1], gxy = G[0][1] + G[1][0];
        double sx = D[0] * ex + D[1] * ey + D[2] * gxy;
        double sy = D[3] * ex + D[4] * ey + D[5] * gxy;
        double sxy = D[6] * ex + D[7] * ey + D[8] * gxy;
        /* to local: R = [[c, s], [-s, c]]; A_loc = R A R^T */
        double S11 = c * c * sx + 2 * c * s * sxy + s * s * sy;
        double S22 = s * s * sx - 2 * c * s * sxy + c * c * sy;
        double S12 = -c * s * sx + (c * c - s * s) * sxy + c * s * sy;
        double L[2][2]; /* local displacement gradient */
        double R[2][2] = {{c, s}, {-s, c}};
        for (int ii = 0; ii < 2; ii++)
          for (int jj = 0; jj < 2; jj++) {
            double v = 0;
            for (int k = 0; k < 2; k++)
              for (int l = 0; l < 2; l++) v += R[ii][k] * G[k][l] * R[jj][l];
            L[ii][jj] = v;
          }
        double dx = gp[g].x - fr.x, dy = gp[g].y - fr.y;
        double lx = c * dx + s * dy, ly = -s * dx + c * dy;
        double r = hypot(lx, ly), th = atan2(ly, lx);
        if (r <= 0) continue;
        for (int mode = 0; mode < 2; mode++) {
          double sa[3], da[2][2], ua[2];
          dx_xfem_aux_fields(r, th, mode == 0, mode == 1, mu, kappa, sa, da, ua);
          double ea11 = da[0][0], ea22 = da[1][1], ea12 = 0.5 * (da[0][1] + da[1][0]);
          double W = S11 * ea11 + S22 * ea22 + 2 * S12 * ea12;
          /* j = 1 and j = 2 terms of [s_ij ua_i,1 + sa_ij u_i,1 - W delta_1j] q,j */
          double t1 = S11 * da[0][0] + S12 * da[1][0] + sa[0] * L[0][0] + sa[2] * L[1][0] - W;
          double t2 = S12 * da[0][0] + S22 * da[1][0] + sa[2] * L[0][0] + sa[1] * L[1][0];
          II[mode] += (t1 * q1 + t2 * q2) * gp[g].w;
        }
      }
    }
  }
  free(tris);
  free(tflag);
  free(gp);
  *K_I = 0.5 * Ep * II[0];
  *K_II = 0.5 * Ep * II[1];
}

double dx_xfem_q_radius(const dx_xfem_body *b, int crack) {
  double r = b->opt.q_radius * b->opt.h;
  const dx_xfem_crack *k = &b->cracks[crack];
  if (b->opt.q_crack > 0 && k->tip[0] && k->tip[1]) {
    /* a q disc larger than the crack holds the other tip: the ring then no
     * longer crosses the crack and the integral is not this tip's K */
    double L = 0;
    for (int i = 0; i + 1 < k->n; i++) L += hypot(k->x[i + 1] - k->x[i], k->y[i + 1] - k->y[i]);
    r = fmin(r, b->opt.q_crack * L);
  }
  return r;
}

int dx_xfem_sif(const dx_xfem_body *b, dx_xfem_tip *tips, int cap) {
  int n = 0;
  for (int k = 0; k < b->ncrack; k++)
    for (int end = 0; end < 2; end++) {
      if (!b->cracks[k].tip[end] || n >= cap) continue;
      dx_xfem_tipframe f = dx_xfem_tip_frame(b, k, end);
      dx_xfem_tip *t = &tips[n++];
      t->crack = k;
      t->end = end;
      t->x = f.x;
      t->y = f.y;
      t->dir = atan2(f.s, f.c);
      dx_xfem_sif_tip(b, k, end, dx_xfem_q_radius(b, k), &t->K_I, &t->K_II);
      dx_xfem_mcs(t->K_I, t->K_II, &t->angle, &t->K_eq);
    }
  return n;
}
