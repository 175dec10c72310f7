/* XFEM assembly: element stiffness on the integration points, the upper
 * triangle into a CHOLMOD matrix, constraints by elimination, and the
 * symbolic/numeric factorization with its caches. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "engine/error.h"
#include "engine/xfem.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* The constrained DOFs: either the user's, or three minimal ones for a free
 * body (node a both components, node b the component across a-b). */
static dx_status set_constraints(dx_xfem_body *b, dx_error *err) {
  const dx_xfem_mesh *m = b->mesh;
  free(b->dof_fix);
  free(b->fix_val);
  b->fix_val = NULL;
  b->dof_fix = malloc(sizeof(int) * (size_t)b->ndof);
  int nf = b->relief ? 3 : b->nfx;
  b->fix_val = malloc(sizeof(double) * (size_t)(nf > 0 ? nf : 1));
  if (!b->dof_fix || !b->fix_val) return dx_error_set(err, DX_ERR_NOMEM, "xfem constraints: out of memory");
  for (int i = 0; i < b->ndof; i++) b->dof_fix[i] = -1;
  b->nfix = 0;
  if (b->relief) {
    int a = b->hold[0], c = b->hold[1];
    if (a < 0 || a >= m->nn) {
      a = 0;
      for (int i = 1; i < m->nn; i++)
        if (m->x[i] < m->x[a] || (m->x[i] == m->x[a] && m->y[i] < m->y[a])) a = i;
    }
    if (c < 0 || c >= m->nn || c == a) {
      double bd = -1;
      for (int i = 0; i < m->nn; i++) {
        double d = hypot(m->x[i] - m->x[a], m->y[i] - m->y[a]);
        if (d > bd) { bd = d; c = i; }
      }
    }
    double dx = m->x[c] - m->x[a], dy = m->y[c] - m->y[a];
    int comp = fabs(dx) >= fabs(dy) ? 1 : 0;
    b->dof_fix[2 * a] = b->nfix; b->fix_val[b->nfix++] = 0;
    b->dof_fix[2 * a + 1] = b->nfix; b->fix_val[b->nfix++] = 0;
    b->dof_fix[2 * c + comp] = b->nfix; b->fix_val[b->nfix++] = 0;
  } else {
    if (b->nfx == 0)
      return dx_error_set(err, DX_ERR_SCENE,
                          "xfem body: no displacement constraints; give fixes or make it a free "
                          "body (inertia relief)");
    for (int i = 0; i < b->nfx; i++) {
      int d = 2 * b->fx[i].node + b->fx[i].comp;
      b->dof_fix[d] = b->nfix;
      b->fix_val[b->nfix++] = b->fx[i].value;
    }
  }
  b->bc_valid = true;
  return DX_OK;
}

static bool same_pattern(const cholmod_sparse *A, const cholmod_sparse *B) {
  if (!A || !B || A->nrow != B->nrow) return false;
  const int *ap = A->p, *bp = B->p;
  size_t n = A->ncol;
  if (memcmp(ap, bp, sizeof(int) * (n + 1))) return false;
  return !memcmp(A->i, B->i, sizeof(int) * (size_t)ap[n]);
}

dx_status dx_xfem_assemble(dx_xfem_worker *w, dx_xfem_body *b, dx_error *err) {
  cholmod_common *c = &w->c;
  dx_status st = DX_OK;
  double t0 = now_s();
  DX_CHECK(dx_xfem_update_enrichment(b, err));
  if (!b->bc_valid || !b->dof_fix) DX_CHECK(set_constraints(b, err));
  const dx_xfem_mesh *m = b->mesh;
  double D[9];
  dx_xfem_elasticity(&b->mat, D);
  double th = b->mat.thickness;
  b->diag_scale = b->mat.E * th;
  /* size the triplet */
  size_t nnz = (size_t)b->ndof;
  int *dofs = malloc(sizeof(int) * DX_XFEM_MAXLOC);
  double *N = malloc(sizeof(double) * 3 * DX_XFEM_MAXLOC);
  double *Ke = malloc(sizeof(double) * DX_XFEM_MAXLOC * DX_XFEM_MAXLOC);
  int *ld = malloc(sizeof(int) * DX_XFEM_MAXLOC);
  cholmod_triplet *T = NULL;
  cholmod_sparse *K = NULL;
  if (!dofs || !N || !Ke || !ld) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: out of memory"); goto done; }
  for (int e = 0; e < m->ne; e++) {
    int nloc = 6;
    for (int a = 0; a < 3; a++) {
      int nd = m->tri[3 * e + a];
      for (int q = b->enr_ptr[nd]; q < b->enr_ptr[nd + 1]; q++)
        nloc += b->enr[q].kind == DX_ENR_HEAVISIDE ? 2 : 8;
    }
    if (nloc > DX_XFEM_MAXLOC) {
      st = dx_error_set(err, DX_ERR_UNSUPPORTED,
                        "xfem assembly: element %d carries %d DOFs (more than %d): too many cracks "
                        "meet there", e, nloc, DX_XFEM_MAXLOC);
      goto done;
    }
    nnz += (size_t)nloc * (size_t)(nloc + 1) / 2;
  }
  T = cholmod_allocate_triplet((size_t)b->ndof, (size_t)b->ndof, nnz, 1, CHOLMOD_REAL, c);
  if (!T) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: CHOLMOD triplet (%zu entries)", nnz); goto done; }
  int *Ti = T->i, *Tj = T->j;
  double *Tx = T->x;
  size_t nt = 0;
  b->ncpl = 0;
  double *Nx = N + DX_XFEM_MAXLOC, *Ny = N + 2 * DX_XFEM_MAXLOC;
  for (int e = 0; e < m->ne; e++) {
    int nf = 0;
    for (int g = b->gp_ptr[e]; g < b->gp_ptr[e + 1]; g++) {
      const dx_xfem_gp *p = &b->gp[g];
      nf = dx_xfem_shape(b, e, p->x, p->y, dofs, N, Nx, Ny);
      int nl = 2 * nf;
      if (g == b->gp_ptr[e]) memset(Ke, 0, sizeof(double) * (size_t)nl * (size_t)nl);
      /* B columns: function k gives (Nx,0,Ny) for x and (0,Ny,Nx) for y; DB then B^T(DB) */
      double wt = p->w * th;
      for (int i = 0; i < nf; i++) {
        double ax = Nx[i], ay = Ny[i];
        /* D * B column for dof (i, x) and (i, y) */
        double dbx[3] = {D[0] * ax + D[2] * ay, D[3] * ax + D[5] * ay, D[6] * ax + D[8] * ay};
        double dby[3] = {D[1] * ay + D[2] * ax, D[4] * ay + D[5] * ax, D[7] * ay + D[8] * ax};
        for (int j = 0; j < nf; j++) {
          double bx = Nx[j], by = Ny[j];
          /* B^T for (j, x) = (bx, 0, by), (j, y) = (0, by, bx) */
          Ke[(2 * j) * nl + 2 * i] += wt * (bx * dbx[0] + by * dbx[2]);
          Ke[(2 * j) * nl + 2 * i + 1] += wt * (bx * dby[0] + by * dby[2]);
          Ke[(2 * j + 1) * nl + 2 * i] += wt * (by * dbx[1] + bx * dbx[2]);
          Ke[(2 * j + 1) * nl + 2 * i + 1] += wt * (by * dby[1] + bx * dby[2]);
        }
      }
    }
    int nl = 2 * nf;
    for (int i = 0; i < nf; i++) {
      ld[2 * i] = dofs[i];
      ld[2 * i + 1] = dofs[i] + 1;
    }
    for (int i = 0; i < nl; i++)
      for (int j = 0; j < nl; j++) {
        int gi = ld[i], gj = ld[j];
        double v = Ke[i * nl + j];
        int fi = b->dof_fix[gi], fj = b->dof_fix[gj];
        if (fi < 0 && fj < 0) {
          if (gi <= gj) {
            if (gi == gj && i > j) continue;
            Ti[nt] = gi; Tj[nt] = gj; Tx[nt] = v; nt++;
          }
        } else if (fi < 0 && fj >= 0) {
          if (v == 0) continue;
          if (b->ncpl == b->cpl_cap) {
            int cap = b->cpl_cap ? 2 * b->cpl_cap : 256;
            int *gi2 = realloc(b->cpl_i, sizeof(int) * (size_t)cap);
            if (gi2) b->cpl_i = gi2;
            int *gj2 = realloc(b->cpl_j, sizeof(int) * (size_t)cap);
            if (gj2) b->cpl_j = gj2;
            double *gv = realloc(b->cpl_v, sizeof(double) * (size_t)cap);
            if (gv) b->cpl_v = gv;
            if (!gi2 || !gj2 || !gv) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: out of memory"); goto done; }
            b->cpl_cap = cap;
          }
          b->cpl_i[b->ncpl] = gi;
          b->cpl_j[b->ncpl] = fj;
          b->cpl_v[b->ncpl++] = v;
        }
      }
  }
  for (int d = 0; d < b->ndof; d++)
    if (b->dof_fix[d] >= 0) { Ti[nt] = d; Tj[nt] = d; Tx[nt] = b->diag_scale; nt++; }
  /* the duplicate-i,j loop above skips the lower copy of diagonal pairs only
   * when i > j, which never happens for gi == gj within one function pair */
  T->nnz = nt;
  K = cholmod_triplet_to_sparse(T, nt, c);
  if (!K) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: CHOLMOD sparse (%zu entries)", nt); goto done; }
  double t1 = now_s();
  b->t_assemble = t1 - t0;
  /* symbolic analysis only when the pattern changed */
  if (!b->L || !same_pattern(K, b->K)) {
    if (b->L) cholmod_free_factor(&b->L, c);
    b->L = cholmod_analyze(K, c);
    if (!b->L) { st = dx_error_set(err, DX_ERR_NUMERIC, "xfem: CHOLMOD analysis failed (status %d)", c->status); goto done; }
    b->n_analyze++;
  }
  double t2 = now_s();
  b->t_analyze = t2 - t1;
  if (!cholmod_factorize(K, b->L, c) || c->status == CHOLMOD_NOT_POSDEF) {
    st = dx_error_set(err, DX_ERR_NUMERIC,
                      "xfem: stiffness matrix is not positive definite (%d DOFs, CHOLMOD status %d, "
                      "column %zu): a part of the body is unconstrained or cut off by a crack",
                      b->ndof, c->status, (size_t)b->L->minor);
    b->factor_valid = false;
    goto done;
  }
  b->n_factor++;
  b->t_factor = now_s() - t2;
  if (b->K) cholmod_free_sparse(&b->K, c);
  b->K = K;
  K = NULL;
  b->factor_valid = true;
done:
  if (T) cholmod_free_triplet(&T, c);
  if (K) cholmod_free_sparse(&K, c);
  free(dofs);
  free(N);
  free(Ke);
  free(ld);
  return st;
}
