/* XFEM enrichment: which nodes carry the Heaviside and branch enrichments,
 * how cut elements are split into sub-triangles, the quadrature, and the
 * enriched shape functions.
 *
 * Enrichments are shifted (N_i (psi(x) - psi(x_i))), so the standard DOFs
 * stay nodal displacements: constraints and loads at nodes need no special
 * treatment and the blending elements stay conforming. */
#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/xfem/xfem.h"

void dx_xfem_elasticity(const dx_xfem_material *m, double D[9]) {
  double E = m->E, nu = m->nu;
  memset(D, 0, 9 * sizeof(double));
  if (m->plane_strain) {
    double c = E / ((1 + nu) * (1 - 2 * nu));
    D[0] = D[4] = c * (1 - nu);
    D[1] = D[3] = c * nu;
    D[8] = c * (1 - 2 * nu) / 2;
  } else {
    double c = E / (1 - nu * nu);
    D[0] = D[4] = c;
    D[1] = D[3] = c * nu;
    D[8] = c * (1 - nu) / 2;
  }
}

/* ---- crack geometry ------------------------------------------------------ */

dx_xfem_tipframe dx_xfem_tip_frame(const dx_xfem_body *b, int crack, int end) {
  const dx_xfem_crack *k = &b->cracks[crack];
  int a = end ? k->n - 1 : 0, p = end ? k->n - 2 : 1;
  double dx = k->x[a] - k->x[p], dy = k->y[a] - k->y[p], l = hypot(dx, dy);
  dx_xfem_tipframe f = {k->x[a], k->y[a], dx / l, dy / l};
  return f;
}

/* Side of (x, y) relative to crack k: +1 or -1.  The closest point of the
 * polyline decides; at an interior vertex the mean of the two segment
 * normals (a pseudo-normal) keeps the sign continuous off the crack. */
static double crack_side(const dx_xfem_crack *k, double x, double y) {
  /* the closest segment by squared distance: only the order matters, and
   * hypot was most of an enriched assembly's time */
  double best = INFINITY, bt = 0;
  int bs = 0;
  for (int s = 0; s + 1 < k->n; s++) {
    double ax = k->x[s], ay = k->y[s], dx = k->x[s + 1] - ax, dy = k->y[s + 1] - ay;
    double t = ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy);
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    double ex = x - ax - t * dx, ey = y - ay - t * dy, d = ex * ex + ey * ey;
    if (d < best) {
      best = d;
      bs = s;
      bt = t;
    }
  }
  int s = bs;
  double ax = k->x[s], ay = k->y[s], dx = k->x[s + 1] - ax, dy = k->y[s + 1] - ay;
  double l = hypot(dx, dy), nx = -dy / l, ny = dx / l;
  int v = -1; /* interior vertex at the closest point, if any */
  if (bt <= 0 && s > 0) v = s;
  if (bt >= 1 && s + 2 < k->n) v = s + 1;
  if (v >= 0) {
    double px = k->x[v] - k->x[v - 1], py = k->y[v] - k->y[v - 1], pl = hypot(px, py);
    double qx = k->x[v + 1] - k->x[v], qy = k->y[v + 1] - k->y[v], ql = hypot(qx, qy);
    nx = -py / pl - qy / ql;
    ny = px / pl + qx / ql;
  }
  double qx = ax + bt * dx, qy = ay + bt * dy;
  return (x - qx) * nx + (y - qy) * ny >= 0 ? 1 : -1;
}

/* Does segment a-b meet the closed triangle t (with tolerance eps)? */
static bool seg_meets_tri(const double t[6], double ax, double ay, double bx, double by,
                          double eps) {
  /* separating axis: the triangle's edge normals and the segment normal */
  double px[3] = {t[0], t[2], t[4]}, py[3] = {t[1], t[3], t[5]};
  for (int k = 0; k < 4; k++) {
    double nx, ny;
    if (k < 3) {
      int l = (k + 1) % 3;
      nx = py[l] - py[k];
      ny = px[k] - px[l];
    } else {
      nx = by - ay;
      ny = ax - bx;
    }
    double nl = hypot(nx, ny);
    if (nl == 0) continue;
    nx /= nl;
    ny /= nl;
    double tmin = INFINITY, tmax = -INFINITY;
    for (int i = 0; i < 3; i++) {
      double v = px[i] * nx + py[i] * ny;
      tmin = fmin(tmin, v);
      tmax = fmax(tmax, v);
    }
    double s0 = ax * nx + ay * ny, s1 = bx * nx + by * ny;
    if (fmax(s0, s1) < tmin - eps || fmin(s0, s1) > tmax + eps) return false;
  }
  return true;
}

static void elem_coords(const dx_xfem_mesh *m, int e, double t[6]) {
  for (int k = 0; k < 3; k++) {
    t[2 * k] = m->x[m->tri[3 * e + k]];
    t[2 * k + 1] = m->y[m->tri[3 * e + k]];
  }
}

static double elem_size(const double t[6]) {
  return fmax(fmax(hypot(t[2] - t[0], t[3] - t[1]), hypot(t[4] - t[2], t[5] - t[3])),
              hypot(t[0] - t[4], t[1] - t[5]));
}

/* The bounding boxes first: most elements lie far from a crack, and the
 * separating-axis test costs four hypot.  The margin (1e-3 of the element
 * size, 1e7 times eps) keeps the answer that of seg_meets_tri: for boxes that
 * far apart every edge-normal axis separates by more than eps unless the
 * triangle has an angle within 1e-5 degrees of 0 or 180. */
static bool seg_near_box(const double t[6], double ax, double ay, double bx, double by,
                         double size) {
  double g = 1e-3 * size;
  double tx0 = (t[0] < t[2] ? (t[0] < t[4] ? t[0] : t[4]) : (t[2] < t[4] ? t[2] : t[4])) - g;
  double tx1 = (t[0] > t[2] ? (t[0] > t[4] ? t[0] : t[4]) : (t[2] > t[4] ? t[2] : t[4])) + g;
  double ty0 = (t[1] < t[3] ? (t[1] < t[5] ? t[1] : t[5]) : (t[3] < t[5] ? t[3] : t[5])) - g;
  double ty1 = (t[1] > t[3] ? (t[1] > t[5] ? t[1] : t[5]) : (t[3] > t[5] ? t[3] : t[5])) + g;
  return !((ax < tx0 && bx < tx0) || (ax > tx1 && bx > tx1) || (ay < ty0 && by < ty0) ||
           (ay > ty1 && by > ty1));
}

static bool crack_meets_elem(const dx_xfem_crack *k, const double t[6], double size, double eps) {
  for (int s = 0; s + 1 < k->n; s++)
    if (seg_near_box(t, k->x[s], k->y[s], k->x[s + 1], k->y[s + 1], size) &&
        seg_meets_tri(t, k->x[s], k->y[s], k->x[s + 1], k->y[s + 1], eps))
      return true;
  return false;
}

static bool point_in_tri(const double t[6], double x, double y, double tol) {
  double a2 = (t[2] - t[0]) * (t[5] - t[1]) - (t[4] - t[0]) * (t[3] - t[1]);
  double l0 = ((t[2] - x) * (t[5] - y) - (t[4] - x) * (t[3] - y)) / a2;
  double l1 = ((t[4] - x) * (t[1] - y) - (t[0] - x) * (t[5] - y)) / a2;
  double l2 = 1 - l0 - l1;
  return l0 >= -tol && l1 >= -tol && l2 >= -tol;
}

/* ---- partition of an element along the cracks ---------------------------- */

#define MAXV 24
#define MAXP 64
typedef struct poly { int n; double x[MAXV], y[MAXV]; } poly;

static double poly_area(const poly *p) {
  double a = 0;
  for (int i = 0; i < p->n; i++) {
    int j = (i + 1) % p->n;
    a += p->x[i] * p->y[j] - p->x[j] * p->y[i];
  }
  return 0.5 * a;
}

/* Keeps the part of p with sign*(d) >= 0, d = (x - o).n */
static void clip_half(const poly *p, double ox, double oy, double nx, double ny, double sign,
                      double eps, poly *out) {
  out->n = 0;
  for (int i = 0; i < p->n; i++) {
    int j = (i + 1) % p->n;
    double di = sign * ((p->x[i] - ox) * nx + (p->y[i] - oy) * ny);
    double dj = sign * ((p->x[j] - ox) * nx + (p->y[j] - oy) * ny);
    if (di >= -eps && out->n < MAXV) {
      out->x[out->n] = p->x[i];
      out->y[out->n++] = p->y[i];
    }
    if (((di > eps && dj < -eps) || (di < -eps && dj > eps)) && out->n < MAXV) {
      double t = di / (di - dj);
      out->x[out->n] = p->x[i] + t * (p->x[j] - p->x[i]);
      out->y[out->n++] = p->y[i] + t * (p->y[j] - p->y[i]);
    }
  }
}

typedef struct cutline { double ox, oy, nx, ny; } cutline;

int dx_xfem_partition(const dx_xfem_body *b, int e, double (*tris)[6], int *tipflag, int cap) {
  double t[6];
  elem_coords(b->mesh, e, t);
  double size = elem_size(t), eps = 1e-10 * size;
  double atri = b->mesh->area[e];
  cutline lines[64];
  int nl = 0;
  double tips[16][2];
  int ntip = 0;
  for (int c = 0; c < b->ncrack; c++) {
    const dx_xfem_crack *k = &b->cracks[c];
    for (int s = 0; s + 1 < k->n && nl < 60; s++)
      if (seg_near_box(t, k->x[s], k->y[s], k->x[s + 1], k->y[s + 1], size) &&
          seg_meets_tri(t, k->x[s], k->y[s], k->x[s + 1], k->y[s + 1], eps)) {
        double dx = k->x[s + 1] - k->x[s], dy = k->y[s + 1] - k->y[s], l = hypot(dx, dy);
        lines[nl++] = (cutline){k->x[s], k->y[s], -dy / l, dx / l};
      }
    /* near a tip: the branch functions jump along the backward extension of
     * the last segment, and are singular at the tip, so split there too */
    for (int end = 0; end < 2; end++) {
      if (!k->tip[end] || nl >= 62) continue;
      dx_xfem_tipframe f = dx_xfem_tip_frame(b, c, end);
      double reach = (b->opt.tip_radius + 2) * b->opt.h + 2 * size;
      double cx = (t[0] + t[2] + t[4]) / 3, cy = (t[1] + t[3] + t[5]) / 3;
      if (hypot(cx - f.x, cy - f.y) > reach) continue;
      lines[nl++] = (cutline){f.x, f.y, -f.s, f.c};
      if (point_in_tri(t, f.x, f.y, 1e-9) && ntip < 16) {
        lines[nl++] = (cutline){f.x, f.y, f.c, f.s};
        tips[ntip][0] = f.x;
        tips[ntip++][1] = f.y;
      }
    }
  }
  poly *P = malloc(sizeof(poly) * 2 * MAXP);
  if (!P) return 0;
  poly *Q = P + MAXP;
  int np = 1;
  P[0].n = 3;
  for (int k = 0; k < 3; k++) {
    P[0].x[k] = t[2 * k];
    P[0].y[k] = t[2 * k + 1];
  }
  for (int l = 0; l < nl; l++) {
    int nq = 0;
    for (int i = 0; i < np; i++)
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        if (nq >= MAXP) break;
        clip_half(&P[i], lines[l].ox, lines[l].oy, lines[l].nx, lines[l].ny, sgn, eps, &Q[nq]);
        if (Q[nq].n >= 3 && poly_area(&Q[nq]) > 1e-12 * atri) nq++;
      }
    memcpy(P, Q, sizeof(poly) * (size_t)nq);
    np = nq;
  }
  int nt = 0;
  for (int i = 0; i < np && nt < cap; i++) {
    poly *p = &P[i];
    int start = 0, flag = 0;
    for (int v = 0; v < p->n && !flag; v++)
      for (int k = 0; k < ntip; k++)
        if (hypot(p->x[v] - tips[k][0], p->y[v] - tips[k][1]) <= 1e-8 * size) {
          start = v;
          flag = 1;
        }
    for (int v = 1; v + 1 < p->n && nt < cap; v++) {
      int i0 = start, i1 = (start + v) % p->n, i2 = (start + v + 1) % p->n;
      double *o = tris[nt];
      o[0] = p->x[i0]; o[1] = p->y[i0];
      o[2] = p->x[i1]; o[3] = p->y[i1];
      o[4] = p->x[i2]; o[5] = p->y[i2];
      double a = 0.5 * ((o[2] - o[0]) * (o[5] - o[1]) - (o[4] - o[0]) * (o[3] - o[1]));
      if (a <= 1e-14 * atri) continue;
      tipflag[nt++] = flag;
    }
  }
  free(P);
  return nt;
}

/* Gauss-Legendre on [0, 1] by Newton on P_n. */
static void gauss01(int n, double *x, double *w) {
  for (int i = 0; i < n; i++) {
    double z = cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1;
    for (int it = 0; it < 100; it++) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; k++) {
        double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) { p1 = z; p0 = 1; }
      dp = n * (z * p1 - p0) / (z * z - 1);
      double dz = p1 / dp;
      z -= dz;
      if (fabs(dz) < 1e-15) break;
    }
    x[i] = 0.5 * (1 - z);
    w[i] = 1.0 / ((1 - z * z) * dp * dp);
  }
}

int dx_xfem_tri_rule(const double t[6], int n, dx_xfem_gp *out) {
  if (n <= 1) {
    double a = 0.5 * ((t[2] - t[0]) * (t[5] - t[1]) - (t[4] - t[0]) * (t[3] - t[1]));
    out[0] = (dx_xfem_gp){(t[0] + t[2] + t[4]) / 3, (t[1] + t[3] + t[5]) / 3, a};
    return 1;
  }
  if (n > 16) n = 16;
  /* the 1D rules once per thread (the Newton iteration is deterministic, so
   * every thread's table is the same) */
  static _Thread_local double gq_x[17][16], gq_w[17][16];
  static _Thread_local unsigned gq_done;
  if (!(gq_done & (1u << n))) {
    gauss01(n, gq_x[n], gq_w[n]);
    gq_done |= 1u << n;
  }
  const double *gx = gq_x[n], *gw = gq_w[n];
  double a2 = (t[2] - t[0]) * (t[5] - t[1]) - (t[4] - t[0]) * (t[3] - t[1]);
  int k = 0;
  /* collapsed square: p = v0 + xi ((1-eta)(v1-v0) + eta (v2-v0)), J = a2 * xi */
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double xi = gx[i], eta = gx[j];
      out[k].x = t[0] + xi * ((1 - eta) * (t[2] - t[0]) + eta * (t[4] - t[0]));
      out[k].y = t[1] + xi * ((1 - eta) * (t[3] - t[1]) + eta * (t[5] - t[1]));
      out[k].w = gw[i] * gw[j] * a2 * xi;
      k++;
    }
  return k;
}

/* ---- enrichment functions -------------------------------------------------- */

/* Branch functions F1..F4 and their global gradients at (x, y). */
static void branch(const dx_xfem_tipframe *f, double x, double y, double F[4], double Fx[4],
                   double Fy[4]) {
  double dx = x - f->x, dy = y - f->y;
  double x1 = f->c * dx + f->s * dy, x2 = -f->s * dx + f->c * dy;
  double r = hypot(x1, x2);
  if (r < 1e-300) {
    for (int k = 0; k < 4; k++) F[k] = Fx[k] = Fy[k] = 0;
    return;
  }
  /* half-angle identities instead of atan2 and sin/cos (the hot path of the
   * assembly): th = atan2(x2, x1) in (-pi, pi], cos(th/2) >= 0 and sin(th/2)
   * takes the sign of x2 (of -0 too, like atan2); r +- x1 without
   * cancellation */
  double sr = sqrt(r), rp, rm;
  if (x1 >= 0) {
    rp = r + x1;
    rm = x2 * x2 / rp;
  } else {
    rm = r - x1;
    rp = x2 * x2 / rm;
  }
  double c2 = sqrt(rp / (2 * r)), s2 = copysign(sqrt(rm / (2 * r)), x2);
  double st = x2 / r, ct = x1 / r;
  F[0] = sr * s2;
  F[1] = sr * c2;
  F[2] = sr * s2 * st;
  F[3] = sr * c2 * st;
  /* dF/dr and (1/r) dF/dtheta */
  double Fr[4] = {s2 / (2 * sr), c2 / (2 * sr), s2 * st / (2 * sr), c2 * st / (2 * sr)};
  double Ft[4] = {c2 / (2 * sr), -s2 / (2 * sr), (0.5 * c2 * st + s2 * ct) / sr,
                  (-0.5 * s2 * st + c2 * ct) / sr};
  for (int k = 0; k < 4; k++) {
    double d1 = ct * Fr[k] - st * Ft[k], d2 = st * Fr[k] + ct * Ft[k]; /* local */
    Fx[k] = f->c * d1 - f->s * d2;
    Fy[k] = f->s * d1 + f->c * d2;
  }
}

/* Barycentric coordinates L of (x, y) in CST element e and their
 * derivatives (1/m): the standard shape functions and their gradients. */
static inline void cst_shape(const dx_xfem_mesh *m, int e, double x, double y, double L[3],
                             double Lx[3], double Ly[3]) {
  const int *t = m->tri + 3 * e;
  double x0 = m->x[t[0]], y0 = m->y[t[0]], x1 = m->x[t[1]], y1 = m->y[t[1]];
  double x2 = m->x[t[2]], y2 = m->y[t[2]];
  double a2 = 2 * m->area[e];
  L[0] = ((x1 - x) * (y2 - y) - (x2 - x) * (y1 - y)) / a2;
  L[1] = ((x2 - x) * (y0 - y) - (x0 - x) * (y2 - y)) / a2;
  L[2] = 1 - L[0] - L[1];
  Lx[0] = (y1 - y2) / a2; Ly[0] = (x2 - x1) / a2;
  Lx[1] = (y2 - y0) / a2; Ly[1] = (x0 - x2) / a2;
  Lx[2] = (y0 - y1) / a2; Ly[2] = (x1 - x0) / a2;
}

int dx_xfem_shape(const dx_xfem_body *b, int e, double x, double y, int *dofs, double *N,
                  double *dNx, double *dNy) {
  const dx_xfem_mesh *m = b->mesh;
  const int *t = m->tri + 3 * e;
  double L[3], Lx[3], Ly[3];
  cst_shape(m, e, x, y, L, Lx, Ly);
  int nf = 0;
  int lc = -1, le = -1; /* the tip whose branch values F, Fx, Fy hold at (x, y) */
  double F[4], Fx[4], Fy[4];
  for (int a = 0; a < 3; a++) {
    int node = t[a];
    dofs[nf] = 2 * node;
    N[nf] = L[a];
    dNx[nf] = Lx[a];
    dNy[nf] = Ly[a];
    nf++;
    if (!b->enr_ptr) continue;
    for (int q = b->enr_ptr[node]; q < b->enr_ptr[node + 1]; q++) {
      const dx_xfem_enr *en = &b->enr[q];
      const dx_xfem_crack *k = &b->cracks[en->crack];
      if (en->kind == DX_ENR_HEAVISIDE) {
        double h = crack_side(k, x, y) - crack_side(k, m->x[node], m->y[node]);
        dofs[nf] = en->dof;
        N[nf] = L[a] * h;
        dNx[nf] = Lx[a] * h;
        dNy[nf] = Ly[a] * h;
        nf++;
      } else {
        dx_xfem_tipframe f = dx_xfem_tip_frame(b, en->crack, en->end);
        double Fn[4], dum1[4], dum2[4];
        /* the three nodes of an element share the tip: its values at (x, y) once */
        if (en->crack != lc || en->end != le) {
          branch(&f, x, y, F, Fx, Fy);
          lc = en->crack;
          le = en->end;
        }
        branch(&f, m->x[node], m->y[node], Fn, dum1, dum2);
        for (int j = 0; j < 4; j++) {
          double g = F[j] - Fn[j];
          dofs[nf] = en->dof + 2 * j;
          N[nf] = L[a] * g;
          dNx[nf] = Lx[a] * g + L[a] * Fx[j];
          dNy[nf] = Ly[a] * g + L[a] * Fy[j];
          nf++;
        }
      }
    }
  }
  return nf;
}

/* The same functions as dx_xfem_shape with the per-element work done once:
 * the node values of the enrichment functions and the tip frames do not
 * depend on the point, so an element's quadrature loop (engine/
 * xfem_assemble.c) evaluates them once instead of at every point.  The
 * arithmetic per point is dx_xfem_shape's, so the values are identical. */
void dx_xfem_shape_prep(const dx_xfem_body *b, int e, dx_xfem_shape_elem *p) {
  const dx_xfem_mesh *m = b->mesh;
  const int *t = m->tri + 3 * e;
  p->e = e;
  p->nen = 0;
  for (int a = 0; a < 3; a++) {
    int node = t[a];
    p->first[a] = p->nen;
    for (int q = b->enr_ptr[node]; q < b->enr_ptr[node + 1]; q++) {
      const dx_xfem_enr *en = &b->enr[q];
      struct dx_xfem_shape_enr *d = &p->en[p->nen++];
      assert(p->nen <= DX_XFEM_MAXENR);
      d->kind = en->kind;
      d->crack = en->crack;
      d->end = en->end;
      d->dof = en->dof;
      if (en->kind == DX_ENR_HEAVISIDE) {
        d->hn = crack_side(&b->cracks[en->crack], m->x[node], m->y[node]);
      } else {
        double dum1[4], dum2[4];
        d->f = dx_xfem_tip_frame(b, en->crack, en->end);
        branch(&d->f, m->x[node], m->y[node], d->Fn, dum1, dum2);
      }
    }
  }
  p->first[3] = p->nen;
}

int dx_xfem_shape_eval(const dx_xfem_body *b, const dx_xfem_shape_elem *p, double x, double y,
                       int *dofs, double *N, double *dNx, double *dNy) {
  const dx_xfem_mesh *m = b->mesh;
  int e = p->e;
  const int *t = m->tri + 3 * e;
  double L[3], Lx[3], Ly[3];
  cst_shape(m, e, x, y, L, Lx, Ly);
  int nf = 0;
  int lc = -1, le = -1, hc = -1; /* the tip of F, the crack of hs, at (x, y) */
  double F[4], Fx[4], Fy[4], hs = 0;
  for (int a = 0; a < 3; a++) {
    dofs[nf] = 2 * t[a];
    N[nf] = L[a];
    dNx[nf] = Lx[a];
    dNy[nf] = Ly[a];
    nf++;
    for (int q = p->first[a]; q < p->first[a + 1]; q++) {
      const struct dx_xfem_shape_enr *d = &p->en[q];
      if (d->kind == DX_ENR_HEAVISIDE) {
        if (d->crack != hc) { /* the side of (x, y) once per crack */
          hs = crack_side(&b->cracks[d->crack], x, y);
          hc = d->crack;
        }
        double h = hs - d->hn;
        dofs[nf] = d->dof;
        N[nf] = L[a] * h;
        dNx[nf] = Lx[a] * h;
        dNy[nf] = Ly[a] * h;
        nf++;
      } else {
        if (d->crack != lc || d->end != le) {
          branch(&d->f, x, y, F, Fx, Fy);
          lc = d->crack;
          le = d->end;
        }
        for (int j = 0; j < 4; j++) {
          double g = F[j] - d->Fn[j];
          dofs[nf] = d->dof + 2 * j;
          N[nf] = L[a] * g;
          dNx[nf] = Lx[a] * g + L[a] * Fx[j];
          dNy[nf] = Ly[a] * g + L[a] * Fy[j];
          nf++;
        }
      }
    }
  }
  return nf;
}

/* ---- building the enrichment ---------------------------------------------- */

void dx_xfem_enrichment_counts(const dx_xfem_body *b, int *nh, int *nb) {
  *nh = *nb = 0;
  if (!b->enr_ptr) return;
  for (int q = 0; q < b->enr_ptr[b->mesh->nn]; q++) {
    if (b->enr[q].kind == DX_ENR_HEAVISIDE) (*nh)++;
    else (*nb)++;
  }
}

typedef struct pending { int node, kind, crack, end; } pending;

static int cmp_pending(const void *a, const void *b) {
  const pending *p = a, *q = b;
  if (p->node != q->node) return p->node - q->node;
  if (p->kind != q->kind) return p->kind - q->kind;
  if (p->crack != q->crack) return p->crack - q->crack;
  return p->end - q->end;
}

dx_status dx_xfem_update_enrichment(dx_xfem_body *b, dx_error *err) {
  if (b->enr_valid) return DX_OK;
  const dx_xfem_mesh *m = b->mesh;
  int nn = m->nn, ne = m->ne;
  dx_status st = DX_OK;
  free(b->enr_ptr);
  b->enr_ptr = NULL;
  int *cut = calloc((size_t)ne, sizeof(int));
  unsigned char *branch_mark = calloc((size_t)nn, 1);
  double *ap = malloc(sizeof(double) * (size_t)nn), *am = malloc(sizeof(double) * (size_t)nn);
  int pcap = 64, np = 0;
  pending *pend = malloc(sizeof(pending) * (size_t)pcap);
  double (*tris)[6] = malloc(sizeof(double[6]) * 256);
  int *tflag = malloc(sizeof(int) * 256);
  if (!cut || !branch_mark || !ap || !am || !pend || !tris || !tflag) {
    st = dx_error_set(err, DX_ERR_NOMEM, "xfem enrichment: out of memory");
    goto done;
  }
#define PUSH(nd, kd, ck, ed)                                                     \
  do {                                                                           \
    if (np == pcap) {                                                            \
      pcap *= 2;                                                                 \
      pending *g = realloc(pend, sizeof(pending) * (size_t)pcap);                \
      if (!g) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem enrichment: out of memory"); goto done; } \
      pend = g;                                                                  \
    }                                                                            \
    pend[np++] = (pending){nd, kd, ck, ed};                                      \
  } while (0)

  for (int c = 0; c < b->ncrack; c++) {
    const dx_xfem_crack *k = &b->cracks[c];
    memset(branch_mark, 0, (size_t)nn);
    /* branch: nodes of the elements holding a tip, or within the radius */
    for (int end = 0; end < 2; end++) {
      if (!k->tip[end]) continue;
      dx_xfem_tipframe f = dx_xfem_tip_frame(b, c, end);
      for (int e = 0; e < ne; e++) {
        double t[6];
        elem_coords(m, e, t);
        if (point_in_tri(t, f.x, f.y, 1e-9)) {
          for (int a = 0; a < 3; a++) {
            int nd = m->tri[3 * e + a];
            if (!(branch_mark[nd] & (1 << end))) {
              branch_mark[nd] |= (unsigned char)(1 << end);
              PUSH(nd, DX_ENR_BRANCH, c, end);
            }
          }
        }
      }
      if (b->opt.tip_radius > 0) {
        double R = b->opt.tip_radius * b->opt.h;
        for (int nd = 0; nd < nn; nd++)
          if (!(branch_mark[nd] & (1 << end)) && hypot(m->x[nd] - f.x, m->y[nd] - f.y) <= R) {
            branch_mark[nd] |= (unsigned char)(1 << end);
            PUSH(nd, DX_ENR_BRANCH, c, end);
          }
      }
    }
    /* Heaviside: nodes whose cut elements hold area on both sides of the crack */
    for (int nd = 0; nd < nn; nd++) ap[nd] = am[nd] = 0;
    for (int e = 0; e < ne; e++) {
      double t[6];
      elem_coords(m, e, t);
      double size = elem_size(t);
      if (!crack_meets_elem(k, t, size, 1e-10 * size)) continue;
      cut[e] = 1;
      int nt = dx_xfem_partition(b, e, tris, tflag, 256);
      double pa = 0, ma = 0;
      for (int i = 0; i < nt; i++) {
        double *o = tris[i];
        double a = 0.5 * ((o[2] - o[0]) * (o[5] - o[1]) - (o[4] - o[0]) * (o[3] - o[1]));
        if (crack_side(k, (o[0] + o[2] + o[4]) / 3, (o[1] + o[3] + o[5]) / 3) > 0) pa += a;
        else ma += a;
      }
      for (int a = 0; a < 3; a++) {
        ap[m->tri[3 * e + a]] += pa;
        am[m->tri[3 * e + a]] += ma;
      }
    }
    for (int nd = 0; nd < nn; nd++) {
      if (branch_mark[nd] || ap[nd] == 0 || am[nd] == 0) continue;
      double sup = 0;
      for (int q = m->n2e_ptr[nd]; q < m->n2e_ptr[nd + 1]; q++) sup += m->area[m->n2e[q]];
      /* the small-area rule: a sliver side makes the H column nearly
       * dependent on the standard one (ill-conditioning) */
      if (fmin(ap[nd], am[nd]) < b->opt.small_area * sup) continue;
      PUSH(nd, DX_ENR_HEAVISIDE, c, 0);
    }
  }
  qsort(pend, (size_t)np, sizeof(pending), cmp_pending);
  /* DOFs: standard first, then enrichments node by node */
  b->enr_ptr = calloc((size_t)nn + 1, sizeof(int));
  if (np > b->nenr_cap) {
    dx_xfem_enr *g = realloc(b->enr, sizeof(dx_xfem_enr) * (size_t)np);
    if (!g) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem enrichment: out of memory"); goto done; }
    b->enr = g;
    b->nenr_cap = np;
  }
  if (!b->enr_ptr) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem enrichment: out of memory"); goto done; }
  int dof = 2 * nn;
  for (int q = 0; q < np; q++) {
    b->enr[q] = (dx_xfem_enr){pend[q].kind, pend[q].crack, pend[q].end, dof};
    dof += pend[q].kind == DX_ENR_HEAVISIDE ? 2 : 8;
    b->enr_ptr[pend[q].node + 1]++;
  }
  for (int i = 0; i < nn; i++) b->enr_ptr[i + 1] += b->enr_ptr[i];
  b->ndof = dof;
  /* quadrature: one point for plain and Heaviside-only pieces (the strain is
   * constant there), collapsed Gauss on pieces that carry branch functions */
  free(b->elem_cut);
  b->elem_cut = cut;
  cut = NULL;
  free(b->gp_ptr);
  b->gp_ptr = malloc(sizeof(int) * ((size_t)ne + 1));
  if (!b->gp_ptr) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem enrichment: out of memory"); goto done; }
  int ngp = 0;
  b->gp_ptr[0] = 0;
  for (int e = 0; e < ne; e++) {
    int has_enr = 0, has_branch = 0;
    for (int a = 0; a < 3; a++) {
      int nd = m->tri[3 * e + a];
      for (int q = b->enr_ptr[nd]; q < b->enr_ptr[nd + 1]; q++) {
        has_enr = 1;
        if (b->enr[q].kind == DX_ENR_BRANCH) has_branch = 1;
      }
    }
    dx_xfem_gp loc[256 * 4];
    int nloc = 0;
    if (!has_enr) {
      double t[6];
      elem_coords(m, e, t);
      nloc = dx_xfem_tri_rule(t, 1, loc);
    } else {
      int nt = dx_xfem_partition(b, e, tris, tflag, 256);
      for (int i = 0; i < nt; i++) {
        int n = has_branch ? (tflag[i] ? b->opt.tip_order : 3) : 1;
        if (nloc + n * n > 256 * 4) break;
        nloc += dx_xfem_tri_rule(tris[i], n, loc + nloc);
      }
    }
    if (ngp + nloc > b->ngp_cap) {
      int cap = (ngp + nloc) * 2 + 64;
      dx_xfem_gp *g = realloc(b->gp, sizeof(dx_xfem_gp) * (size_t)cap);
      if (!g) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem quadrature: out of memory"); goto done; }
      b->gp = g;
      b->ngp_cap = cap;
    }
    memcpy(b->gp + ngp, loc, sizeof(dx_xfem_gp) * (size_t)nloc);
    ngp += nloc;
    b->gp_ptr[e + 1] = ngp;
  }
  b->enr_valid = true;
  b->factor_valid = false;
  b->bc_valid = false;
  b->solved = false;
  b->f_n = 0; /* the last solve's load vector was of the old DOFs */
done:
#undef PUSH
  free(cut);
  free(branch_mark);
  free(ap);
  free(am);
  free(pend);
  free(tris);
  free(tflag);
  return st;
}
