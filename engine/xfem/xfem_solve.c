/* XFEM solve: workers (one cholmod_common each), the load vector with
 * inertia relief, the cached factor, and field evaluation. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/error.h"
#include "engine/xfem/xfem.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

dx_status dx_xfem_worker_create(dx_xfem_worker **out, dx_error *err) {
  *out = NULL;
  /* whole cache lines of its own: the workers of a batch are made one after
   * the other and each thread writes its common on every solve */
  size_t sz = (sizeof(dx_xfem_worker) + 127) / 64 * 64;
  dx_xfem_worker *w = aligned_alloc(64, sz);
  if (!w) return dx_error_set(err, DX_ERR_NOMEM, "xfem worker: out of memory");
  memset(w, 0, sz);
  if (!cholmod_start(&w->c)) {
    free(w);
    return dx_error_set(err, DX_ERR_INTERNAL, "xfem worker: cholmod_start failed");
  }
  /* the library never prints; simplicial LDL' with AMD alone is the fastest
   * choice at particle sizes (tens to thousands of DOFs) */
  w->c.print = 0;
  w->c.error_handler = NULL;
  w->c.supernodal = CHOLMOD_SIMPLICIAL;
  w->c.nmethods = 1;
  w->c.method[0].ordering = CHOLMOD_AMD;
  w->c.postorder = 1;
  *out = w;
  return DX_OK;
}

void dx_xfem_worker_destroy(dx_xfem_worker *w) {
  if (!w) return;
  if (w->B) cholmod_free_dense(&w->B, &w->c);
  if (w->X) cholmod_free_dense(&w->X, &w->c);
  if (w->Y) cholmod_free_dense(&w->Y, &w->c);
  if (w->E) cholmod_free_dense(&w->E, &w->c);
  free(w->lv);
  cholmod_finish(&w->c);
  free(w);
}

/* Adds a point force at (x, y) to f through all shape functions there. */
static void add_point(const dx_xfem_body *b, double x, double y, double fx, double fy, double *f) {
  double bary[3];
  int e = dx_xfem_mesh_locate(b->mesh, x, y, DX_XFEM_LOCATE_TOL, bary);
  if (e < 0) return;
  int dofs[DX_XFEM_MAXLOC];
  double N[DX_XFEM_MAXLOC], Nx[DX_XFEM_MAXLOC], Ny[DX_XFEM_MAXLOC];
  int nf = dx_xfem_shape(b, e, x, y, dofs, N, Nx, Ny);
  for (int k = 0; k < nf; k++) {
    f[dofs[k]] += N[k] * fx;
    f[dofs[k] + 1] += N[k] * fy;
  }
}

static double seg_dist(double x, double y, double x0, double y0, double x1, double y1) {
  double dx = x1 - x0, dy = y1 - y0, t = ((x - x0) * dx + (y - y0) * dy) / (dx * dx + dy * dy);
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return hypot(x - x0 - t * dx, y - y0 - t * dy);
}

/* Traction on the mesh boundary edges lying on the segment: 3-point Gauss
 * per edge. */
static void add_traction(const dx_xfem_body *b, const dx_xfem_traction *t, double *f) {
  const dx_xfem_mesh *m = b->mesh;
  double len = hypot(t->x1 - t->x0, t->y1 - t->y0), tol = 1e-7 * len;
  static const double gx[3] = {0.1127016653792583, 0.5, 0.8872983346207417};
  static const double gw[3] = {5.0 / 18, 8.0 / 18, 5.0 / 18};
  int dofs[DX_XFEM_MAXLOC];
  double N[DX_XFEM_MAXLOC], Nx[DX_XFEM_MAXLOC], Ny[DX_XFEM_MAXLOC];
  for (int e = 0; e < m->ne; e++)
    for (int a = 0; a < 3; a++) {
      int p = m->tri[3 * e + a], q = m->tri[3 * e + (a + 1) % 3];
      if (seg_dist(m->x[p], m->y[p], t->x0, t->y0, t->x1, t->y1) > tol ||
          seg_dist(m->x[q], m->y[q], t->x0, t->y0, t->x1, t->y1) > tol)
        continue;
      double el = hypot(m->x[q] - m->x[p], m->y[q] - m->y[p]);
      for (int g = 0; g < 3; g++) {
        double x = m->x[p] + gx[g] * (m->x[q] - m->x[p]), y = m->y[p] + gx[g] * (m->y[q] - m->y[p]);
        double wt = gw[g] * el * b->mat.thickness;
        int nf = dx_xfem_shape(b, e, x, y, dofs, N, Nx, Ny);
        for (int k = 0; k < nf; k++) {
          f[dofs[k]] += N[k] * t->tx * wt;
          f[dofs[k] + 1] += N[k] * t->ty * wt;
        }
      }
    }
}

/* Inertia relief: the resultant F and moment M (about the centroid) of the
 * applied load accelerate the free body rigidly; the d'Alembert body force
 * -(F/A + (M/J) z x r) per unit area (density and thickness cancel) balances
 * them exactly, so the three holding constraints carry no reaction. */
static void inertia_relief(const dx_xfem_body *b, double *f) {
  const dx_xfem_mesh *m = b->mesh;
  double Fx = 0, Fy = 0, A = 0, cx = 0, cy = 0;
  for (int i = 0; i < m->nn; i++) {
    Fx += f[2 * i];
    Fy += f[2 * i + 1];
  }
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    A += m->area[e];
    cx += m->area[e] * (m->x[t[0]] + m->x[t[1]] + m->x[t[2]]) / 3;
    cy += m->area[e] * (m->y[t[0]] + m->y[t[1]] + m->y[t[2]]) / 3;
  }
  cx /= A;
  cy /= A;
  double M = 0, J = 0;
  for (int i = 0; i < m->nn; i++) M += (m->x[i] - cx) * f[2 * i + 1] - (m->y[i] - cy) * f[2 * i];
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    /* edge-midpoint rule: exact for quadratics */
    for (int k = 0; k < 3; k++) {
      int p = t[k], q = t[(k + 1) % 3];
      double rx = 0.5 * (m->x[p] + m->x[q]) - cx, ry = 0.5 * (m->y[p] + m->y[q]) - cy;
      J += m->area[e] / 3 * (rx * rx + ry * ry);
    }
  }
  double ax = Fx / A, ay = Fy / A, al = J > 0 ? M / J : 0;
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    for (int k = 0; k < 3; k++) {
      int p = t[k], q = t[(k + 1) % 3];
      double px = 0.5 * (m->x[p] + m->x[q]), py = 0.5 * (m->y[p] + m->y[q]);
      double bx = -(ax - al * (py - cy)), by = -(ay + al * (px - cx));
      double w = m->area[e] / 3;
      /* at an edge midpoint the two end nodes have N = 1/2, the third 0 */
      f[2 * p] += 0.5 * w * bx;
      f[2 * p + 1] += 0.5 * w * by;
      f[2 * q] += 0.5 * w * bx;
      f[2 * q + 1] += 0.5 * w * by;
    }
  }
}

/* K u = r with the Schur factor (engine/xfem/xfem_assemble.c, factor_schur):
 * K = [P'L 0; Z'D^-1 I] [D 0; 0 S] [L'P D^-1 Z; 0 I], so a forward solve
 * with L, the Z' product into the enriched right-hand side, the dense solve
 * with S's Cholesky factor, the Z product back and a backward solve. */
static void schur_solve(dx_xfem_body *b, const double *r, double *u) {
  const cholmod_factor *Ls = b->Ls;
  const int *Lp = Ls->p, *Li = Ls->i, *Lnz = Ls->nz, *P = Ls->Perm, *rows = b->sch_rows;
  const double *Lx = Ls->x, *Z = b->sch_Z, *S = b->sch_S;
  int ns = (int)Ls->n, ne = b->sch_ne, nr = b->sch_nr, ld = b->sch_ld;
  double *x = b->sch_w, *xe = x + ns, *ue = xe + ne;
  for (int k = 0; k < ns; k++) x[k] = r[P[k]];
  for (int k = 0; k < ns; k++) {
    double v = x[k];
    if (v == 0) continue;
    for (int q = Lp[k] + 1; q < Lp[k] + Lnz[k]; q++) x[Li[q]] -= Lx[q] * v;
  }
  for (int a = 0; a < ne; a++) xe[a] = r[ns + a];
  for (int t = 0; t < nr; t++) {
    int k = rows[t];
    double s = x[k] / Lx[Lp[k]];
    const double *zk = Z + (size_t)t * (size_t)ld;
    for (int a = 0; a < ne; a++) xe[a] -= zk[a] * s;
  }
  for (int k = 0; k < ns; k++) x[k] /= Lx[Lp[k]];
  /* S = C C': C y = xe, C' ue = y */
  for (int i = 0; i < ne; i++) {
    const double *Si = S + (size_t)i * (size_t)ne;
    double s = xe[i];
    for (int q = 0; q < i; q++) s -= Si[q] * ue[q];
    ue[i] = s / Si[i];
  }
  for (int i = ne - 1; i >= 0; i--) {
    double s = ue[i] / S[(size_t)i * (size_t)ne + (size_t)i];
    ue[i] = s;
    for (int q = 0; q < i; q++) ue[q] -= S[(size_t)i * (size_t)ne + (size_t)q] * s;
  }
  for (int t = 0; t < nr; t++) {
    int k = rows[t];
    const double *zk = Z + (size_t)t * (size_t)ld;
    double s = 0;
    for (int a = 0; a < ne; a++) s += zk[a] * ue[a];
    x[k] -= s / Lx[Lp[k]];
  }
  for (int k = ns - 1; k >= 0; k--) {
    double v = x[k];
    for (int q = Lp[k] + 1; q < Lp[k] + Lnz[k]; q++) v -= Lx[q] * x[Li[q]];
    x[k] = v;
  }
  for (int k = 0; k < ns; k++) u[P[k]] = x[k];
  for (int a = 0; a < ne; a++) u[ns + a] = ue[a];
}

/* The load vector of the current loads into f (n = b->ndof entries). */
static void load_vector(const dx_xfem_body *b, double *f) {
  memset(f, 0, sizeof(double) * (size_t)b->ndof);
  for (int i = 0; i < b->npl; i++) add_point(b, b->pl[i].x, b->pl[i].y, b->pl[i].fx, b->pl[i].fy, f);
  for (int i = 0; i < b->ntr; i++) add_traction(b, &b->tr[i], f);
}

dx_status dx_xfem_worker_loads(dx_xfem_worker *w, const dx_xfem_body *b, const double **f,
                               dx_error *err) {
  *f = NULL;
  if (!b->enr_valid)
    return dx_error_set(err, DX_ERR_INTERNAL, "xfem load vector: the enrichment is out of date");
  if (b->ndof > w->lv_cap) {
    double *g = realloc(w->lv, sizeof(double) * (size_t)b->ndof);
    if (!g) return dx_error_set(err, DX_ERR_NOMEM, "xfem load vector: out of memory (%d DOFs)", b->ndof);
    w->lv = g;
    w->lv_cap = b->ndof;
  }
  load_vector(b, w->lv);
  *f = w->lv;
  return DX_OK;
}

double dx_xfem_load_change(const dx_xfem_body *b, const double *f) {
  if (!b->enr_valid || b->f_n != b->ndof || b->f_n <= 0) return INFINITY;
  double d2 = 0, f2 = 0;
  for (int i = 0; i < b->f_n; i++) {
    double d = f[i] - b->f[i];
    d2 += d * d;
    f2 += b->f[i] * b->f[i];
  }
  return f2 > 0 ? sqrt(d2 / f2) : INFINITY;
}

static dx_status ensure_uf(dx_xfem_body *b, int n, dx_error *err) {
  if (n <= b->uf_cap && b->u && b->f) return DX_OK;
  double *gu = realloc(b->u, sizeof(double) * (size_t)n);
  if (gu) b->u = gu;
  double *gf = realloc(b->f, sizeof(double) * (size_t)n);
  if (gf) b->f = gf;
  if (!gu || !gf) return dx_error_set(err, DX_ERR_NOMEM, "xfem solve: out of memory");
  b->uf_cap = n;
  return DX_OK;
}

dx_status dx_xfem_set_last_loads(dx_xfem_body *b, const double *f, int n, dx_error *err) {
  if (!b->enr_valid || n != b->ndof)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "xfem body: a saved load vector of %d DOFs for a body of %d", n,
                        b->enr_valid ? b->ndof : -1);
  DX_CHECK(ensure_uf(b, n, err));
  memcpy(b->f, f, sizeof(double) * (size_t)n);
  b->f_n = n;
  return DX_OK;
}

dx_status dx_xfem_solve(dx_xfem_worker *w, dx_xfem_body *b, dx_error *err) {
  return dx_xfem_solve_loads(w, b, NULL, err);
}

dx_status dx_xfem_solve_loads(dx_xfem_worker *w, dx_xfem_body *b, const double *fgiven,
                              dx_error *err) {
  cholmod_common *c = &w->c;
  if (!b->enr_valid) b->factor_valid = false;
  if (!b->bc_valid) b->factor_valid = false;
  /* solved, and neither the loads nor the crack changed since: u stands */
  if (b->solved && b->factor_valid) return DX_OK;
  if (!b->factor_valid) DX_CHECK(dx_xfem_assemble(w, b, err));
  double t0 = now_s();
  int n = b->ndof;
  DX_CHECK(ensure_uf(b, n, err));
  /* f keeps the load vector before relief (the last solve's, for
   * dx_xfem_load_change); the relief goes to the right-hand side only */
  double *f = b->f;
  if (fgiven && fgiven != f) memcpy(f, fgiven, sizeof(double) * (size_t)n);
  else if (!fgiven) load_vector(b, f);
  b->f_n = n;
  if (!w->B || w->B->nzmax < (size_t)n) {
    if (w->B) cholmod_free_dense(&w->B, c);
    w->B = cholmod_allocate_dense((size_t)n, 1, (size_t)n + (size_t)n / 2, CHOLMOD_REAL, c);
    if (!w->B) return dx_error_set(err, DX_ERR_NOMEM, "xfem solve: out of memory (%d DOFs)", n);
  }
  cholmod_dense *B = w->B;
  B->nrow = (size_t)n;
  B->d = (size_t)n;
  double *bx = B->x;
  memcpy(bx, f, sizeof(double) * (size_t)n);
  if (b->relief) inertia_relief(b, bx);
  for (int k = 0; k < b->ncpl; k++) bx[b->cpl_i[k]] -= b->cpl_v[k] * b->fix_val[b->cpl_j[k]];
  for (int d = 0; d < n; d++)
    if (b->dof_fix[d] >= 0) bx[d] = b->diag_scale * b->fix_val[b->dof_fix[d]];
  const double *xx;
  if (b->schur && b->sch_ne > 0) {
    schur_solve(b, bx, b->u);
    xx = b->u;
  } else {
    /* solve2 reshapes the worker's X, Y, E in place when they are big enough */
    if (!cholmod_solve2(CHOLMOD_A, b->schur ? b->Ls : b->L, B, NULL, &w->X, NULL, &w->Y, &w->E, c))
      return dx_error_set(err, DX_ERR_NUMERIC, "xfem solve: CHOLMOD solve failed (status %d)", c->status);
    xx = w->X->x;
  }
  for (int d = 0; d < n; d++) {
    if (!isfinite(xx[d]))
      return dx_error_set(err, DX_ERR_NUMERIC, "xfem solve: displacement DOF %d is not finite", d);
    b->u[d] = xx[d];
  }
  b->n_solve++;
  b->t_solve = now_s() - t0;
  b->solved = true;
  return DX_OK;
}

void dx_xfem_displacement_at(const dx_xfem_body *b, int e, double x, double y, double u[2]) {
  int dofs[DX_XFEM_MAXLOC];
  double N[DX_XFEM_MAXLOC], Nx[DX_XFEM_MAXLOC], Ny[DX_XFEM_MAXLOC];
  int nf = dx_xfem_shape(b, e, x, y, dofs, N, Nx, Ny);
  u[0] = u[1] = 0;
  for (int k = 0; k < nf; k++) {
    u[0] += N[k] * b->u[dofs[k]];
    u[1] += N[k] * b->u[dofs[k] + 1];
  }
}

void dx_xfem_stress_at(const dx_xfem_body *b, int e, double x, double y, double sig[3]) {
  int dofs[DX_XFEM_MAXLOC];
  double N[DX_XFEM_MAXLOC], Nx[DX_XFEM_MAXLOC], Ny[DX_XFEM_MAXLOC];
  int nf = dx_xfem_shape(b, e, x, y, dofs, N, Nx, Ny);
  double ex = 0, ey = 0, gxy = 0;
  for (int k = 0; k < nf; k++) {
    double ux = b->u[dofs[k]], uy = b->u[dofs[k] + 1];
    ex += Nx[k] * ux;
    ey += Ny[k] * uy;
    gxy += Ny[k] * ux + Nx[k] * uy;
  }
  double D[9];
  dx_xfem_elasticity(&b->mat, D);
  sig[0] = D[0] * ex + D[1] * ey + D[2] * gxy;
  sig[1] = D[3] * ex + D[4] * ey + D[5] * gxy;
  sig[2] = D[6] * ex + D[7] * ey + D[8] * gxy;
}
