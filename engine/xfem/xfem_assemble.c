/* XFEM assembly: element stiffness on the integration points, the upper
 * triangle into a CHOLMOD matrix, constraints by elimination, and the
 * symbolic/numeric factorization with its caches. */
#include <assert.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/error.h"
#include "base/fault.h"
#include "engine/xfem/xfem.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* The constrained DOFs: either the user's, or three minimal ones for a free
 * body (node a both components, node b the component across a-b). */
static dx_status set_constraints(dx_xfem_body *b, dx_error *err) {
  const dx_xfem_mesh *m = b->mesh;
  /* the old set, to tell whether the standard factor Ls is still K_ss's
   * (the enrichment update rebuilds the constraints at every crack step) */
  int *old = b->dof_fix;
  free(b->fix_val);
  b->fix_val = NULL;
  b->dof_fix = malloc(sizeof(int) * (size_t)b->ndof);
  int nf = b->relief ? 3 : b->nfx;
  b->fix_val = malloc(sizeof(double) * (size_t)(nf > 0 ? nf : 1));
  if (!b->dof_fix || !b->fix_val) {
    free(old);
    b->ls_valid = false;
    return dx_error_set(err, DX_ERR_NOMEM, "xfem constraints: out of memory");
  }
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
    if (b->nfx == 0) {
      free(old);
      b->ls_valid = false;
      return dx_error_set(err, DX_ERR_SCENE,
                          "xfem body: no displacement constraints; give fixes or make it a free "
                          "body (inertia relief)");
    }
    for (int i = 0; i < b->nfx; i++) {
      int d = 2 * b->fx[i].node + b->fx[i].comp;
      b->dof_fix[d] = b->nfix;
      b->fix_val[b->nfix++] = b->fx[i].value;
    }
  }
  /* K_ss depends on which standard DOFs are fixed, not on the values */
  if (!old) b->ls_valid = false;
  for (int d = 0; d < 2 * m->nn && b->ls_valid; d++)
    if ((old[d] >= 0) != (b->dof_fix[d] >= 0)) b->ls_valid = false;
  free(old);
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

/* B^T D B of one point added to the lower block rows of Ke (nl x nl,
 * row-major): with DB's rows A0, A1, A2 interleaved x/y per function, row
 * 2j of Ke gains bx A0 + by A2 and row 2j+1 by A1 + bx A2, over the columns
 * of the functions i <= j.  Contiguous rows: compiled for AVX-512 and
 * AVX+FMA too (chosen at load time). */
__attribute__((target_clones("avx512f", "fma", "default")))
static void point_stiffness(int nf, int nl, double wt, const double *Nx, const double *Ny,
                            const double *A0, const double *A1, const double *A2,
                            double *restrict Ke) {
  for (int j = 0; j < nf; j++) {
    double bx = Nx[j], by = Ny[j];
    double *r0 = Ke + (size_t)(2 * j) * (size_t)nl, *r1 = r0 + nl;
    int nc = 2 * j + 2;
    for (int q = 0; q < nc; q++) {
      r0[q] += wt * (bx * A0[q] + by * A2[q]);
      r1[q] += wt * (by * A1[q] + bx * A2[q]);
    }
  }
}

/* Stiffness of element e (its dofs in ld, nl of them) on its integration
 * points into Ke (nl x nl, row-major).  Returns nl. */
static int element_stiffness(const dx_xfem_body *b, int e, const double D[9], int *dofs,
                             double *N, double *Ke, int *ld) {
  double th = b->mat.thickness;
  double *Nx = N + DX_XFEM_MAXLOC, *Ny = N + 2 * DX_XFEM_MAXLOC;
  double A0[DX_XFEM_MAXLOC], A1[DX_XFEM_MAXLOC], A2[DX_XFEM_MAXLOC];
  int nf = 0;
  dx_xfem_shape_elem se;
  dx_xfem_shape_prep(b, e, &se);
  for (int g = b->gp_ptr[e]; g < b->gp_ptr[e + 1]; g++) {
    const dx_xfem_gp *p = &b->gp[g];
    nf = dx_xfem_shape_eval(b, &se, p->x, p->y, dofs, N, Nx, Ny);
    int nl = 2 * nf;
    if (g == b->gp_ptr[e]) memset(Ke, 0, sizeof(double) * (size_t)nl * (size_t)nl);
    /* DB: function i gives B columns (Nx,0,Ny) for x and (0,Ny,Nx) for y */
    for (int i = 0; i < nf; i++) {
      double ax = Nx[i], ay = Ny[i];
      A0[2 * i] = D[0] * ax + D[2] * ay;
      A1[2 * i] = D[3] * ax + D[5] * ay;
      A2[2 * i] = D[6] * ax + D[8] * ay;
      A0[2 * i + 1] = D[1] * ay + D[2] * ax;
      A1[2 * i + 1] = D[4] * ay + D[5] * ax;
      A2[2 * i + 1] = D[7] * ay + D[8] * ax;
    }
    point_stiffness(nf, nl, p->w * th, Nx, Ny, A0, A1, A2, Ke);
  }
  int nl = 2 * nf;
  /* rows of block j, columns of block i <= j were accumulated (the diagonal
   * 2x2 blocks in full); the upper blocks are their mirror */
  for (int r = 0; r < nl; r++)
    for (int q = 2 * (r / 2 + 1); q < nl; q++) Ke[r * nl + q] = Ke[q * nl + r];
  for (int i = 0; i < nf; i++) {
    ld[2 * i] = dofs[i];
    ld[2 * i + 1] = dofs[i] + 1;
  }
  return nl;
}

static int cmp_int(const void *a, const void *b) {
  int x = *(const int *)a, y = *(const int *)b;
  return (x > y) - (x < y);
}

/* Position of row i in the sorted column j of K. */
static inline int find_entry(const int *Kp, const int *Ki, int i, int j) {
  int lo = Kp[j], hi = Kp[j + 1] - 1;
  while (lo <= hi) {
    int mid = (lo + hi) >> 1;
    if (Ki[mid] < i) lo = mid + 1;
    else if (Ki[mid] > i) hi = mid - 1;
    else return mid;
  }
  return -1;
}

/* Mesh caches: node adjacency, the element stiffness of unenriched elements
 * (the same for every crack state), and a fill-reducing node order. */
static dx_status build_mesh_caches(dx_xfem_worker *w, dx_xfem_body *b, const double D[9],
                                   dx_error *err) {
  const dx_xfem_mesh *m = b->mesh;
  int nn = m->nn, ne = m->ne;
  dx_status st = DX_OK;
  int *mark = malloc(sizeof(int) * (size_t)nn);
  b->nadj_ptr = malloc(sizeof(int) * ((size_t)nn + 1));
  b->ke_plain = malloc(sizeof(double) * 36 * (size_t)ne);
  b->node_order = malloc(sizeof(int) * (size_t)nn);
  cholmod_sparse *G = NULL;
  if (!mark || !b->nadj_ptr || !b->ke_plain || !b->node_order) goto nomem;
  for (int i = 0; i < nn; i++) mark[i] = -1;
  b->nadj_ptr[0] = 0;
  size_t tot = 0;
  for (int pass = 0; pass < 2; pass++) {
    for (int i = 0; i < nn; i++) mark[i] = -1;
    size_t k = 0;
    for (int a = 0; a < nn; a++) {
      size_t k0 = k;
      for (int q = m->n2e_ptr[a]; q < m->n2e_ptr[a + 1]; q++)
        for (int v = 0; v < 3; v++) {
          int nb = m->tri[3 * m->n2e[q] + v];
          if (mark[nb] == a) continue;
          mark[nb] = a;
          if (pass) b->nadj[k] = nb;
          k++;
        }
      if (pass) qsort(b->nadj + k0, k - k0, sizeof(int), cmp_int);
      else b->nadj_ptr[a + 1] = (int)k;
    }
    if (!pass) {
      tot = k;
      b->nadj = malloc(sizeof(int) * (tot ? tot : 1));
      if (!b->nadj) goto nomem;
    }
  }
  /* unenriched element stiffness: one integration point, the CST matrix */
  {
    int dofs[DX_XFEM_MAXLOC], ld[DX_XFEM_MAXLOC];
    double N[3 * DX_XFEM_MAXLOC], Ke[DX_XFEM_MAXLOC * DX_XFEM_MAXLOC];
    int *ep = b->enr_ptr;
    b->enr_ptr = NULL; /* shape functions without enrichment */
    for (int e = 0; e < ne; e++) {
      double t[6] = {m->x[m->tri[3 * e]], m->y[m->tri[3 * e]], m->x[m->tri[3 * e + 1]],
                     m->y[m->tri[3 * e + 1]], m->x[m->tri[3 * e + 2]], m->y[m->tri[3 * e + 2]]};
      dx_xfem_gp gp;
      dx_xfem_tri_rule(t, 1, &gp);
      int nf = dx_xfem_shape(b, e, gp.x, gp.y, dofs, N, N + DX_XFEM_MAXLOC, N + 2 * DX_XFEM_MAXLOC);
      (void)nf;
      /* the same arithmetic as element_stiffness with the one point */
      double *Nx = N + DX_XFEM_MAXLOC, *Ny = N + 2 * DX_XFEM_MAXLOC, wt = gp.w * b->mat.thickness;
      memset(Ke, 0, sizeof(double) * 36);
      for (int i = 0; i < 3; i++) {
        double ax = Nx[i], ay = Ny[i];
        double dbx[3] = {D[0] * ax + D[2] * ay, D[3] * ax + D[5] * ay, D[6] * ax + D[8] * ay};
        double dby[3] = {D[1] * ay + D[2] * ax, D[4] * ay + D[5] * ax, D[7] * ay + D[8] * ax};
        for (int j = 0; j < 3; j++) {
          double bx = Nx[j], by = Ny[j];
          Ke[(2 * j) * 6 + 2 * i] += wt * (bx * dbx[0] + by * dbx[2]);
          Ke[(2 * j) * 6 + 2 * i + 1] += wt * (bx * dby[0] + by * dby[2]);
          Ke[(2 * j + 1) * 6 + 2 * i] += wt * (by * dbx[1] + bx * dbx[2]);
          Ke[(2 * j + 1) * 6 + 2 * i + 1] += wt * (by * dby[1] + bx * dby[2]);
        }
      }
      memcpy(b->ke_plain + 36 * (size_t)e, Ke, sizeof(double) * 36);
    }
    (void)ld;
    b->enr_ptr = ep;
  }
  /* the standard block: column j (node j/2) holds the DOFs of the adjacent
   * nodes up to j, already sorted (nadj is sorted, x before y) */
  {
    size_t cap = 4 * tot + 2; /* 2 columns per node, 2 rows per neighbour */
    b->kss_p = malloc(sizeof(int) * (2 * (size_t)nn + 1));
    b->kss_i = malloc(sizeof(int) * cap);
    if (!b->kss_p || !b->kss_i) goto nomem;
    size_t k = 0;
    for (int j = 0; j < 2 * nn; j++) {
      b->kss_p[j] = (int)k;
      int a = j / 2;
      for (int q = b->nadj_ptr[a]; q < b->nadj_ptr[a + 1]; q++)
        for (int d = 0; d < 2; d++)
          if (2 * b->nadj[q] + d <= j) b->kss_i[k++] = 2 * b->nadj[q] + d;
    }
    b->kss_p[2 * nn] = (int)k;
    b->kss_x = calloc(k ? k : 1, sizeof(double));
    if (!b->kss_x) goto nomem;
    for (int e = 0; e < ne; e++) {
      const int *t = m->tri + 3 * e;
      const double *Ke = b->ke_plain + 36 * (size_t)e;
      for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
          int gi = 2 * t[i / 2] + i % 2, gj = 2 * t[j / 2] + j % 2;
          if (gi > gj) continue;
          int pos = find_entry(b->kss_p, b->kss_i, gi, gj);
          assert(pos >= 0);
          b->kss_x[pos] += Ke[i * 6 + j];
        }
    }
  }
  /* node order: AMD on the node graph (symmetric: stype 1 reads the upper
   * half; stype 0 would order the denser A A^T) */
  G = cholmod_allocate_sparse((size_t)nn, (size_t)nn, tot, 1, 1, 1, CHOLMOD_PATTERN, &w->c);
  if (!G) goto nomem;
  memcpy(G->p, b->nadj_ptr, sizeof(int) * ((size_t)nn + 1));
  memcpy(G->i, b->nadj, sizeof(int) * tot);
  if (!cholmod_amd(G, NULL, 0, b->node_order, &w->c)) {
    st = dx_error_set(err, DX_ERR_NUMERIC, "xfem: AMD of the node graph failed (status %d)", w->c.status);
    goto fail;
  }
  cholmod_free_sparse(&G, &w->c);
  free(mark);
  return DX_OK;
nomem:
  st = dx_error_set(err, DX_ERR_NOMEM, "xfem assembly caches: out of memory (%d nodes)", nn);
fail:
  if (G) cholmod_free_sparse(&G, &w->c);
  free(mark);
  free(b->nadj_ptr);
  free(b->nadj);
  free(b->ke_plain);
  free(b->node_order);
  free(b->kss_p);
  free(b->kss_i);
  free(b->kss_x);
  b->nadj_ptr = b->nadj = b->node_order = b->kss_p = b->kss_i = NULL;
  b->ke_plain = b->kss_x = NULL;
  return st;
}

/* The DOFs of node a: its two standard ones, then its enrichments'. */
static int node_dofs(const dx_xfem_body *b, int a, int *out) {
  int n = 0;
  out[n++] = 2 * a;
  out[n++] = 2 * a + 1;
  for (int q = b->enr_ptr[a]; q < b->enr_ptr[a + 1]; q++) {
    int k = b->enr[q].kind == DX_ENR_HEAVISIDE ? 2 : 8;
    for (int j = 0; j < k; j++) out[n++] = b->enr[q].dof + j;
  }
  return n;
}

static int *scratch(dx_xfem_body *b, size_t n) {
  if (n > b->scratch_cap) {
    size_t cap = n + n / 2 + 64;
    int *g = realloc(b->scratch, sizeof(int) * cap);
    if (!g) return NULL;
    b->scratch = g;
    b->scratch_cap = cap;
  }
  return b->scratch;
}

/* K's storage.  The matrix of the step before last (b->K_spare, kept with
 * its allocated size in K_spare_cap) is reused when big enough: a crack
 * step then writes to memory it already owns, not to fresh pages (on the
 * development VM a first touch costs a slow fault, ~130 pages for K at
 * 1270 DOFs).  A new one gets 25 % more columns and entries than asked.
 * The live matrix has nrow = ncol = n; its allocated column count is kept
 * in b->K_cap (restored before freeing, free_matrix). */
static cholmod_sparse *take_matrix(dx_xfem_body *b, int n, size_t nnz, cholmod_common *c) {
  cholmod_sparse *K = b->K_spare;
  if (K && (b->K_spare_cap < n || K->nzmax < nnz)) {
    K->nrow = K->ncol = (size_t)b->K_spare_cap;
    cholmod_free_sparse(&b->K_spare, c);
    K = NULL;
  }
  int cap = n;
  if (K) {
    cap = b->K_spare_cap;
    b->K_spare = NULL;
  } else {
    cap = n + n / 4 + 8;
    K = cholmod_allocate_sparse((size_t)cap, (size_t)cap, nnz + nnz / 4, 1, 1, 1, CHOLMOD_REAL, c);
    if (!K) return NULL;
    if (!b->K_spare && !b->K) {
      /* the body's first assembly: the spare for its first crack step too,
       * touched now (a cracked step needs more entries: half again) */
      cholmod_sparse *S = cholmod_allocate_sparse((size_t)cap, (size_t)cap, nnz + nnz / 2, 1, 1, 1,
                                                  CHOLMOD_REAL, c);
      if (S) {
        memset(S->p, 0, sizeof(int) * ((size_t)cap + 1));
        memset(S->i, 0, sizeof(int) * S->nzmax);
        memset(S->x, 0, sizeof(double) * S->nzmax);
        b->K_spare = S;
        b->K_spare_cap = cap;
      }
    }
  }
  K->nrow = K->ncol = (size_t)n;
  b->K_cap_new = cap;
  return K;
}

/* Frees a matrix made by take_matrix (its allocated size restored first, so
 * that CHOLMOD's memory count stays right). */
static void free_matrix(cholmod_sparse **K, int cap, cholmod_common *c) {
  if (!*K) return;
  (*K)->nrow = (*K)->ncol = (size_t)cap;
  cholmod_free_sparse(K, c);
}

/* Sparsity of K, upper triangle, sorted columns: DOF i and j couple when
 * their nodes share an element.  Constrained DOFs keep their entries (as
 * zeros) so the pattern depends on the enrichment only. */
static cholmod_sparse *build_pattern(dx_xfem_body *b, cholmod_common *c) {
  const dx_xfem_mesh *m = b->mesh;
  int nn = m->nn, n = b->ndof;
  int maxd = 2;
  for (int a = 0; a < nn; a++) {
    int d = 2;
    for (int q = b->enr_ptr[a]; q < b->enr_ptr[a + 1]; q++)
      d += b->enr[q].kind == DX_ENR_HEAVISIDE ? 2 : 8;
    if (d > maxd) maxd = d;
  }
  /* per node: the number of DOFs of its neighbourhood */
  int *nd = scratch(b, (size_t)nn + (size_t)n + (size_t)maxd * 2);
  if (!nd) return NULL;
  int *owner = nd + nn, *tmp = owner + n;
  size_t nnz = 0;
  for (int a = 0; a < nn; a++) {
    int k = node_dofs(b, a, tmp);
    for (int j = 0; j < k; j++) owner[tmp[j]] = a;
  }
  for (int a = 0; a < nn; a++) {
    int s = 0;
    for (int q = b->nadj_ptr[a]; q < b->nadj_ptr[a + 1]; q++) {
      int nb = b->nadj[q];
      s += 2;
      for (int r = b->enr_ptr[nb]; r < b->enr_ptr[nb + 1]; r++)
        s += b->enr[r].kind == DX_ENR_HEAVISIDE ? 2 : 8;
    }
    nd[a] = s;
  }
  for (int j = 0; j < n; j++) nnz += (size_t)nd[owner[j]]; /* an upper bound */
  cholmod_sparse *K = take_matrix(b, n, nnz, c);
  if (!K) return NULL;
  int *Kp = K->p, *Ki = K->i;
  /* the standard columns come first and hold standard rows only: cached */
  memcpy(Kp, b->kss_p, sizeof(int) * (2 * (size_t)nn + 1));
  memcpy(Ki, b->kss_i, sizeof(int) * (size_t)b->kss_p[2 * nn]);
  size_t k = (size_t)b->kss_p[2 * nn];
  for (int j = 2 * nn; j < n; j++) {
    Kp[j] = (int)k;
    int a = owner[j];
    size_t k0 = k;
    for (int q = b->nadj_ptr[a]; q < b->nadj_ptr[a + 1]; q++) {
      int cnt = node_dofs(b, b->nadj[q], tmp);
      for (int t = 0; t < cnt; t++)
        if (tmp[t] <= j) Ki[k++] = tmp[t];
    }
    /* short lists: insertion sort */
    for (size_t x = k0 + 1; x < k; x++) {
      int v = Ki[x];
      size_t y = x;
      while (y > k0 && Ki[y - 1] > v) { Ki[y] = Ki[y - 1]; y--; }
      Ki[y] = v;
    }
  }
  Kp[n] = (int)k;
  return K;
}

/* The plain path: CHOLMOD factors the whole K.  Symbolic analysis only when
 * the pattern changed; the ordering is the cached node order (no AMD per
 * crack step), a node's DOFs together. */
static dx_status factor_plain(dx_xfem_worker *w, dx_xfem_body *b, cholmod_sparse *K,
                              bool new_pattern, dx_error *err) {
  cholmod_common *c = &w->c;
  const dx_xfem_mesh *m = b->mesh;
  double t1 = now_s();
  if (!b->L || new_pattern) {
    if (b->L) cholmod_free_factor(&b->L, c);
    if (b->ndof > b->perm_cap) {
      int *g = realloc(b->perm, sizeof(int) * (size_t)b->ndof);
      if (!g) return dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: out of memory");
      b->perm = g;
      b->perm_cap = b->ndof;
    }
    int np = 0;
    for (int q = 0; q < m->nn; q++) np += node_dofs(b, b->node_order[q], b->perm + np);
    assert(np == b->ndof);
    int nm = c->nmethods, ord = c->method[0].ordering;
    c->nmethods = 1;
    c->method[0].ordering = CHOLMOD_GIVEN;
    b->L = cholmod_analyze_p(K, b->perm, NULL, 0, c);
    c->nmethods = nm;
    c->method[0].ordering = ord;
    if (!b->L) return dx_error_set(err, DX_ERR_NUMERIC, "xfem: CHOLMOD analysis failed (status %d)", c->status);
    b->n_analyze++;
  }
  double t2 = now_s();
  b->t_analyze = t2 - t1;
  if (!cholmod_factorize(K, b->L, c) || c->status == CHOLMOD_NOT_POSDEF)
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "xfem: stiffness matrix is not positive definite (%d DOFs, CHOLMOD status %d, "
                        "column %zu): a part of the body is unconstrained or cut off by a crack",
                        b->ndof, c->status, (size_t)b->L->minor);
  b->n_factor++;
  b->t_factor = now_s() - t2;
  b->schur = false;
  return DX_OK;
}

/* The standard factor Ls of K_ss (the first 2nn columns of K, which hold
 * standard rows only), in the node order.  Its pattern is the mesh's, so the
 * symbolic analysis is done once per body. */
static dx_status factor_standard(dx_xfem_worker *w, dx_xfem_body *b, const cholmod_sparse *K,
                                 double *t_an, double *t_fa, dx_error *err) {
  cholmod_common *c = &w->c;
  const dx_xfem_mesh *m = b->mesh;
  int ns = 2 * m->nn;
  double t0 = now_s();
  cholmod_sparse Kss = *K; /* a view: the leading block, same arrays */
  Kss.nrow = Kss.ncol = (size_t)ns;
  Kss.nzmax = (size_t)((const int *)K->p)[ns];
  if (!b->Ls) {
    if (!b->ls_pinv) {
      b->ls_pinv = malloc(sizeof(int) * (size_t)ns);
      b->sch_rows = malloc(sizeof(int) * (size_t)ns);
      b->sch_pos = malloc(sizeof(int) * (size_t)ns);
      if (!b->ls_pinv || !b->sch_rows || !b->sch_pos)
        return dx_error_set(err, DX_ERR_NOMEM, "xfem standard factor: out of memory (%d DOFs)", ns);
      for (int k = 0; k < ns; k++) b->sch_pos[k] = -1;
      b->sch_nr = 0;
    }
    int *perm = b->ls_pinv; /* as scratch: the order given, then overwritten */
    for (int q = 0; q < m->nn; q++) {
      perm[2 * q] = 2 * b->node_order[q];
      perm[2 * q + 1] = 2 * b->node_order[q] + 1;
    }
    int nm = c->nmethods, ord = c->method[0].ordering;
    c->nmethods = 1;
    c->method[0].ordering = CHOLMOD_GIVEN;
    b->Ls = cholmod_analyze_p(&Kss, perm, NULL, 0, c);
    c->nmethods = nm;
    c->method[0].ordering = ord;
    if (!b->Ls)
      return dx_error_set(err, DX_ERR_NUMERIC, "xfem: CHOLMOD analysis of the standard block failed (status %d)",
                          c->status);
  }
  double t1 = now_s();
  b->ls_valid = false;
  if (!cholmod_factorize(&Kss, b->Ls, c) || c->status == CHOLMOD_NOT_POSDEF)
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "xfem: standard stiffness block is not positive definite (%d DOFs, CHOLMOD "
                        "status %d, column %zu): the body is not held by its constraints",
                        ns, c->status, (size_t)b->Ls->minor);
  /* the solves below read the simplicial LDL' directly */
  assert(!b->Ls->is_super && !b->Ls->is_ll && b->Ls->xtype == CHOLMOD_REAL);
  const int *P = b->Ls->Perm;
  for (int k = 0; k < ns; k++) b->ls_pinv[P[k]] = k;
  b->ls_valid = true;
  *t_an += t1 - t0;
  *t_fa += now_s() - t1;
  return DX_OK;
}

/* Grows a double buffer (contents not kept) to twice what is asked,
 * and touches all of it now: the crack steps that follow then find their
 * pages mapped (a first touch is a slow fault on the development VM). */
static double *grow_doubles(double **p, size_t *cap, size_t n) {
  if (n > *cap) {
    free(*p);
    *cap = 2 * n + 16;
    *p = calloc(*cap, sizeof(double));
    if (!*p) *cap = 0;
    else memset(*p, 0, sizeof(double) * *cap); /* calloc may hand out untouched zero pages */
  }
  return *p;
}

/* Forward solve L Z = P K_se on the reach, row by row ("pull"): row t of
 * Z (ld doubles, zero outside columns lo[t]..hi[t]) loses l z_s for each
 * earlier row s of the reach with L(t, s) = l (sources ri[rp[t]..rp[t+1]),
 * ascending, values rv), accumulated in registers a chunk of 32 (or 8)
 * columns at a time; a row's range is the union of its sources' ranges.
 * The hot loop of a crack step: compiled for AVX-512 and AVX+FMA too
 * (chosen at load time). */
__attribute__((target_clones("avx512f", "fma", "default")))
static void schur_forward(int nr, int ld, const int *rp, const int *ri, const double *rv, int *lo,
                          int *hi, double *restrict Z) {
  for (int t = 0; t < nr; t++) {
    for (int e = rp[t]; e < rp[t + 1]; e++) {
      int s = ri[e];
      if (hi[s] < lo[s]) continue;
      if (lo[s] < lo[t]) lo[t] = lo[s];
      if (hi[s] > hi[t]) hi[t] = hi[s];
    }
    if (hi[t] < lo[t]) continue;
    double *zt = Z + (size_t)t * (size_t)ld;
    int c = lo[t] & ~7;
    for (; c <= hi[t] && c + 32 <= ld; c += 32) {
      double acc[32];
      for (int j = 0; j < 32; j++) acc[j] = zt[c + j];
      for (int e = rp[t]; e < rp[t + 1]; e++) {
        int s = ri[e];
        if (hi[s] < c || lo[s] > c + 31) continue;
        const double *zs = Z + (size_t)s * (size_t)ld + c;
        double l = rv[e];
        for (int j = 0; j < 32; j++) acc[j] -= l * zs[j];
      }
      for (int j = 0; j < 32; j++) zt[c + j] = acc[j];
    }
    for (; c <= hi[t]; c += 8) {
      double acc[8];
      for (int j = 0; j < 8; j++) acc[j] = zt[c + j];
      for (int e = rp[t]; e < rp[t + 1]; e++) {
        int s = ri[e];
        if (hi[s] < c || lo[s] > c + 7) continue;
        const double *zs = Z + (size_t)s * (size_t)ld + c;
        double l = rv[e];
        for (int j = 0; j < 8; j++) acc[j] -= l * zs[j];
      }
      for (int j = 0; j < 8; j++) zt[c + j] = acc[j];
    }
  }
}

/* S -= Z' D^-1 Z on S's lower triangle (ne x ne, row-major), in tiles of 4
 * rows by 32 (or 8) columns summed in registers over the rows of Z (dinv:
 * 1/d per row; rows whose range misses the tile are skipped). */
__attribute__((target_clones("avx512f", "fma", "default")))
static void schur_syrk(int nr, int ne, int ld, const int *lo, const int *hi, const double *dinv,
                       const double *restrict Z, double *restrict S) {
  for (int a0 = 0; a0 < ne; a0 += 4) {
    for (int q0 = 0; q0 <= a0 + 3 && q0 < ne; ) {
      int w = q0 + 32 <= ld ? 32 : 8;
      double acc[4][32];
      for (int i = 0; i < 4; i++)
        for (int j = 0; j < 32; j++) acc[i][j] = 0;
      for (int t = 0; t < nr; t++) {
        if (hi[t] < a0 || lo[t] > a0 + 3 || hi[t] < q0 || lo[t] > q0 + w - 1) continue;
        const double *zt = Z + (size_t)t * (size_t)ld;
        if (w == 32) {
          for (int i = 0; i < 4; i++) {
            double za = zt[a0 + i] * dinv[t];
            for (int j = 0; j < 32; j++) acc[i][j] += za * zt[q0 + j];
          }
        } else {
          for (int i = 0; i < 4; i++) {
            double za = zt[a0 + i] * dinv[t];
            for (int j = 0; j < 8; j++) acc[i][j] += za * zt[q0 + j];
          }
        }
      }
      for (int i = 0; i < 4 && a0 + i < ne; i++) {
        double *Sa = S + (size_t)(a0 + i) * (size_t)ne;
        for (int j = 0; j < w && q0 + j <= a0 + i; j++) Sa[q0 + j] -= acc[i][j];
      }
      q0 += w;
    }
  }
}

/* Right-looking Cholesky of the n x n lower triangle of S (row-major), in
 * place: after column j is scaled, row i > j loses S_ij times the column
 * (copied to col so that the update is a contiguous axpy).  Returns -1, or
 * the column whose pivot fell to <= 1e-13 of its original diagonal (S not
 * positive definite; the pivot is left in S_jj). */
__attribute__((target_clones("avx512f", "fma", "default")))
static int dense_cholesky(double *restrict S, int n, double *restrict col) {
  for (int j = 0; j < n; j++) col[j] = S[(size_t)j * (size_t)n + (size_t)j]; /* originals */
  double *d0 = col + n;
  for (int j = 0; j < n; j++) d0[j] = col[j];
  for (int j = 0; j < n; j++) {
    double *Sj = S + (size_t)j * (size_t)n, d = Sj[j];
    if (!(d > 1e-13 * fabs(d0[j]))) return j;
    d = sqrt(d);
    Sj[j] = d;
    for (int i = j + 1; i < n; i++) {
      double *Si = S + (size_t)i * (size_t)n;
      Si[j] /= d;
      col[i] = Si[j];
    }
    for (int i = j + 1; i < n; i++) {
      double *Si = S + (size_t)i * (size_t)n, l = col[i];
      for (int q = j + 1; q <= i; q++) Si[q] -= l * col[q];
    }
  }
  return -1;
}

/* The Schur path.  With K_ss = P' L D L' P (Ls) and Z = L^-1 P K_se, the
 * enriched DOFs see S = K_ee - Z' D^-1 Z.  Z is nonzero only on the rows of
 * Ls reachable from K_se's rows in the elimination tree (their ancestors),
 * a small set for the few enriched nodes of a crack: Z is kept dense on
 * those rows (the forward solve is then n_e-wide axpys), S dense and
 * Cholesky-factored.  *fits = false (and nothing done but Ls) when this
 * would cost more flops than factoring K_ss afresh, or too much memory;
 * the caller then takes the plain path. */
static dx_status factor_schur(dx_xfem_worker *w, dx_xfem_body *b, cholmod_sparse *K,
                              bool new_pattern, bool *fits, dx_error *err) {
  const dx_xfem_mesh *m = b->mesh;
  int ns = 2 * m->nn, ne = b->ndof - ns;
  double t_an = 0, t_fa = 0;
  bool analyzed = !b->Ls;
  *fits = false;
  /* many enriched DOFs (long or many cracks, radius enrichment): the dense
   * blocks would not pay, so do not make Ls just to find that out */
  if (ne > 256 || 10 * ne > ns) return DX_OK;
  if (!b->ls_valid || !b->Ls) DX_CHECK(factor_standard(w, b, K, &t_an, &t_fa, err));
  double t0 = now_s();
  const cholmod_factor *Ls = b->Ls;
  const int *Lp = Ls->p, *Li = Ls->i, *Lnz = Ls->nz, *pinv = b->ls_pinv;
  const double *Lx = Ls->x;
  const int *Kp = K->p, *Ki = K->i;
  const double *Kx = K->x;
  int *pos = b->sch_pos, *rows = b->sch_rows;
  /* the reach: every row of K_se and its etree ancestors (the parent of
   * column k is its smallest off-diagonal row) */
  for (int t = 0; t < b->sch_nr; t++) pos[rows[t]] = -1;
  for (int j = ns; j < b->ndof; j++)
    for (int p = Kp[j]; p < Kp[j + 1] && Ki[p] < ns; p++) {
      if (b->dof_fix[Ki[p]] >= 0) continue; /* a zero: the fixed DOF's coupling is in K_fc */
      int k = pinv[Ki[p]];
      while (k >= 0 && pos[k] < 0) {
        pos[k] = 0;
        int par = -1;
        for (int q = Lp[k] + 1; q < Lp[k] + Lnz[k]; q++)
          if (par < 0 || Li[q] < par) par = Li[q];
        k = par;
      }
    }
  int nr = 0;
  double zflops = 0, lflops = 0;
  for (int k = 0; k < ns; k++) {
    lflops += (double)Lnz[k] * Lnz[k];
    if (pos[k] < 0) continue;
    pos[k] = nr;
    rows[nr++] = k;
    zflops += 2.0 * ne * (Lnz[k] - 1);
  }
  b->sch_nr = nr;
  double t1 = now_s();
  t_an += t1 - t0;
  /* cost against a factorization of K_ss alone (a lower bound of the plain
   * path's); memory at most 32 MiB for Z */
  double flops = zflops + (double)nr * ne * ne + (double)ne * ne * ne / 3;
  if (ne > 0 && (flops > 4 * lflops || (double)nr * ne > 4.0 * 1024 * 1024)) return DX_OK;
  *fits = true;
  int ld = (ne + 7) & ~7; /* Z's row stride: whole 8-double chunks */
  if (!grow_doubles(&b->sch_Z, &b->sch_zcap, (size_t)nr * (size_t)ld + 1) ||
      !grow_doubles(&b->sch_S, &b->sch_scap, (size_t)ne * (size_t)ne + 1) ||
      !grow_doubles(&b->sch_w, &b->sch_wcap, (size_t)ns + 2 * (size_t)ne))
    return dx_error_set(err, DX_ERR_NOMEM, "xfem Schur complement: out of memory (%d enriched DOFs, %d rows)",
                        ne, nr);
  double *Z = b->sch_Z, *S = b->sch_S;
  memset(Z, 0, sizeof(double) * (size_t)nr * (size_t)ld);
  memset(S, 0, sizeof(double) * (size_t)ne * (size_t)ne);
  /* K_se into Z (rows permuted into Ls's order), K_ee into S's lower triangle */
  for (int j = ns; j < b->ndof; j++)
    for (int p = Kp[j]; p < Kp[j + 1]; p++) {
      int i = Ki[p];
      if (i >= ns) S[(size_t)(j - ns) * (size_t)ne + (size_t)(i - ns)] = Kx[p];
      else if (b->dof_fix[i] < 0) Z[(size_t)pos[pinv[i]] * (size_t)ld + (size_t)(j - ns)] = Kx[p];
    }
  /* the rows of L restricted to the reach (sources ascending), from its
   * columns; the columns of Z that may be nonzero on each row, as a range
   * set by K_se (widened in schur_forward) */
  size_t nent = 0;
  for (int t = 0; t < nr; t++) nent += (size_t)(Lnz[rows[t]] - 1);
  int *lo = scratch(b, 4 * (size_t)nr + 2 + nent);
  if (!lo || !grow_doubles(&b->sch_rv, &b->sch_rvcap, nent + (size_t)nr + 1))
    return dx_error_set(err, DX_ERR_NOMEM, "xfem Schur complement: out of memory");
  int *hi = lo + nr, *rp = hi + nr, *fill = rp + nr + 1, *ri = fill + nr;
  double *rv = b->sch_rv, *dinv = rv + nent;
  for (int t = 0; t <= nr; t++) rp[t] = 0;
  for (int t = 0; t < nr; t++) {
    int k = rows[t];
    for (int q = Lp[k] + 1; q < Lp[k] + Lnz[k]; q++) rp[pos[Li[q]] + 1]++;
    dinv[t] = 1 / Lx[Lp[k]];
  }
  for (int t = 0; t < nr; t++) {
    rp[t + 1] += rp[t];
    fill[t] = rp[t];
  }
  for (int t = 0; t < nr; t++) {
    int k = rows[t];
    for (int q = Lp[k] + 1; q < Lp[k] + Lnz[k]; q++) {
      int e = fill[pos[Li[q]]]++;
      ri[e] = t;
      rv[e] = Lx[q];
    }
  }
  for (int t = 0; t < nr; t++) {
    lo[t] = ne;
    hi[t] = -1;
  }
  for (int j = ns; j < b->ndof; j++)
    for (int p = Kp[j]; p < Kp[j + 1] && Ki[p] < ns; p++) {
      if (b->dof_fix[Ki[p]] >= 0) continue;
      int t = pos[pinv[Ki[p]]];
      if (j - ns < lo[t]) lo[t] = j - ns;
      if (j - ns > hi[t]) hi[t] = j - ns;
    }
  schur_forward(nr, ld, rp, ri, rv, lo, hi, Z);
  schur_syrk(nr, ne, ld, lo, hi, dinv, Z, S);
  /* dense Cholesky of S (lower, row-major) */
  double *col = b->sch_w + ns; /* 2 ne of work: a column of S, the original diagonal */
  int bad = dense_cholesky(S, ne, col);
  if (bad >= 0)
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "xfem: stiffness matrix is not positive definite (%d DOFs, Schur pivot of "
                        "enriched DOF %d is %g): a part of the body is unconstrained or cut off by "
                        "a crack", b->ndof, ns + bad, S[(size_t)bad * (size_t)ne + (size_t)bad]);
  t_fa += now_s() - t1;
  b->sch_ne = ne;
  b->sch_ld = ld;
  b->schur = true;
  /* a plain factor would now be of another pattern than b->K's */
  if (b->L) cholmod_free_factor(&b->L, &w->c);
  if (analyzed || new_pattern) b->n_analyze++;
  b->n_factor++;
  b->t_analyze = t_an;
  b->t_factor = t_fa;
  return DX_OK;
}

dx_status dx_xfem_assemble(dx_xfem_worker *w, dx_xfem_body *b, dx_error *err) {
  cholmod_common *c = &w->c;
  dx_status st = DX_OK;
  double t0 = now_s();
  DX_CHECK(dx_xfem_update_enrichment(b, err));
  b->t_enrich = now_s() - t0;
  if (!b->bc_valid || !b->dof_fix) DX_CHECK(set_constraints(b, err));
  const dx_xfem_mesh *m = b->mesh;
  double D[9];
  dx_xfem_elasticity(&b->mat, D);
  b->diag_scale = b->mat.E * b->mat.thickness;
  if (!b->ke_plain) DX_CHECK(build_mesh_caches(w, b, D, err));
  for (int e = 0; e < m->ne; e++) {
    int nloc = 6;
    for (int a = 0; a < 3; a++) {
      int nd = m->tri[3 * e + a];
      for (int q = b->enr_ptr[nd]; q < b->enr_ptr[nd + 1]; q++)
        nloc += b->enr[q].kind == DX_ENR_HEAVISIDE ? 2 : 8;
    }
    /* DX_FAULT xfem-dofs: a test's stand-in for the overflow, which needs
     * three or more cracks through one element */
    if (nloc > DX_XFEM_MAXLOC || (e == 0 && dx_fault_fails("xfem-dofs")))
      return dx_error_set(err, DX_ERR_UNSUPPORTED,
                          "xfem assembly: element %d carries %d DOFs (more than %d): too many cracks "
                          "meet there", e, nloc, DX_XFEM_MAXLOC);
  }
  cholmod_sparse *K = build_pattern(b, c);
  if (!K) return dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: sparse matrix (%d DOFs)", b->ndof);
  const int *Kp = K->p, *Ki = K->i;
  double *Kx = K->x;
  int ns = 2 * m->nn, nss = b->kss_p[ns];
  memcpy(Kx, b->kss_x, sizeof(double) * (size_t)nss);
  memset(Kx + nss, 0, sizeof(double) * (size_t)(Kp[b->ndof] - nss));
  b->ncpl = 0;
#define ADD_CPL(gi_, fj_, v_)                                                    \
  do {                                                                         \
    if (b->ncpl == b->cpl_cap) {                                               \
      int cap = b->cpl_cap ? 2 * b->cpl_cap : 256;                             \
      int *gi2 = realloc(b->cpl_i, sizeof(int) * (size_t)cap);                 \
      if (gi2) b->cpl_i = gi2;                                                 \
      int *gj2 = realloc(b->cpl_j, sizeof(int) * (size_t)cap);                 \
      if (gj2) b->cpl_j = gj2;                                                 \
      double *gv = realloc(b->cpl_v, sizeof(double) * (size_t)cap);            \
      if (gv) b->cpl_v = gv;                                                   \
      if (!gi2 || !gj2 || !gv) {                                               \
        st = dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: out of memory");   \
        goto done;                                                             \
      }                                                                        \
      b->cpl_cap = cap;                                                        \
    }                                                                          \
    b->cpl_i[b->ncpl] = (gi_);                                                 \
    b->cpl_j[b->ncpl] = (fj_);                                                 \
    b->cpl_v[b->ncpl++] = (v_);                                                \
  } while (0)
  /* constraints in the cached standard block: the coupling of a fixed DOF
   * moves to the right-hand side (K_fc), its row and column are cleared */
  for (int j = 0; j < ns; j++)
    for (int p = Kp[j]; p < Kp[j + 1]; p++) {
      int i = Ki[p], fi = b->dof_fix[i], fj = b->dof_fix[j];
      if (fi < 0 && fj < 0) continue;
      if (i != j) {
        if (fi < 0 && Kx[p] != 0) ADD_CPL(i, fj, Kx[p]);
        else if (fj < 0 && Kx[p] != 0) ADD_CPL(j, fi, Kx[p]);
      }
      Kx[p] = 0;
    }
  int dofs[DX_XFEM_MAXLOC], ldl[DX_XFEM_MAXLOC];
  double N[3 * DX_XFEM_MAXLOC], Kel[DX_XFEM_MAXLOC * DX_XFEM_MAXLOC];
  /* enriched elements: only the entries with an enriched DOF (the standard
   * block is in the cache); unenriched elements add nothing new */
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    if (b->enr_ptr[t[0]] == b->enr_ptr[t[0] + 1] && b->enr_ptr[t[1]] == b->enr_ptr[t[1] + 1] &&
        b->enr_ptr[t[2]] == b->enr_ptr[t[2] + 1])
      continue;
    int nl = element_stiffness(b, e, D, dofs, N, Kel, ldl);
    for (int i = 0; i < nl; i++) {
      int gi = ldl[i], fi = b->dof_fix[gi];
      if (fi >= 0) continue;
      for (int j = 0; j < nl; j++) {
        int gj = ldl[j], fj = b->dof_fix[gj];
        if (gi < ns && gj < ns) continue;
        double v = Kel[i * nl + j];
        if (fj < 0) {
          if (gi > gj) continue; /* the upper triangle; each pair once per element */
          int pos = find_entry(Kp, Ki, gi, gj);
          assert(pos >= 0);
          Kx[pos] += v;
        } else if (v != 0) {
          ADD_CPL(gi, fj, v);
        }
      }
    }
  }
#undef ADD_CPL
  /* eliminated DOFs: a scaled identity row and column */
  for (int d = 0; d < b->ndof; d++)
    if (b->dof_fix[d] >= 0) {
      assert(Ki[Kp[d + 1] - 1] == d); /* the diagonal ends its column */
      Kx[Kp[d + 1] - 1] = b->diag_scale;
    }
  double t1 = now_s();
  b->t_assemble = t1 - t0;
  bool new_pattern = !same_pattern(K, b->K);
  bool fits = false;
  if (!b->plain_factor) {
    st = factor_schur(w, b, K, new_pattern, &fits, err);
    if (st != DX_OK) goto done;
  }
  if (!fits) {
    st = factor_plain(w, b, K, new_pattern, err);
    if (st != DX_OK) goto done;
  }
  /* the old matrix becomes the spare of the next step */
  free_matrix(&b->K_spare, b->K_spare_cap, c);
  b->K_spare = b->K;
  b->K_spare_cap = b->K_cap;
  b->K = K;
  b->K_cap = b->K_cap_new;
  K = NULL;
  b->factor_valid = true;
done:
  if (K) { /* back to the spare: it is the bigger */
    free_matrix(&b->K_spare, b->K_spare_cap, c);
    b->K_spare = K;
    b->K_spare_cap = b->K_cap_new;
  }
  if (st != DX_OK) b->factor_valid = false;
  return st;
}
