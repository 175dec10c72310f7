/* XFEM assembly: element stiffness on the integration points, the upper
 * triangle into a CHOLMOD matrix, constraints by elimination, and the
 * symbolic/numeric factorization with its caches. */
#include <assert.h>
#include <math.h>
#include <stdbool.h>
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

/* Stiffness of element e (its dofs in ld, nl of them) on its integration
 * points into Ke (nl x nl, row-major).  Returns nl. */
static int element_stiffness(const dx_xfem_body *b, int e, const double D[9], int *dofs,
                             double *N, double *Ke, int *ld) {
  double th = b->mat.thickness;
  double *Nx = N + DX_XFEM_MAXLOC, *Ny = N + 2 * DX_XFEM_MAXLOC;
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
      double dbx[3] = {D[0] * ax + D[2] * ay, D[3] * ax + D[5] * ay, D[6] * ax + D[8] * ay};
      double dby[3] = {D[1] * ay + D[2] * ax, D[4] * ay + D[5] * ax, D[7] * ay + D[8] * ax};
      /* the blocks j >= i; the others by symmetry below */
      for (int j = i; j < nf; j++) {
        double bx = Nx[j], by = Ny[j];
        Ke[(2 * j) * nl + 2 * i] += wt * (bx * dbx[0] + by * dbx[2]);
        Ke[(2 * j) * nl + 2 * i + 1] += wt * (bx * dby[0] + by * dby[2]);
        Ke[(2 * j + 1) * nl + 2 * i] += wt * (by * dbx[1] + bx * dbx[2]);
        Ke[(2 * j + 1) * nl + 2 * i + 1] += wt * (by * dby[1] + bx * dby[2]);
      }
    }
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
  cholmod_sparse *K = cholmod_allocate_sparse((size_t)n, (size_t)n, nnz, 1, 1, 1, CHOLMOD_REAL, c);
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
    if (nloc > DX_XFEM_MAXLOC)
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
  /* symbolic analysis only when the pattern changed; the ordering is the
   * cached node order (no AMD per crack step), a node's DOFs together */
  if (!b->L || !same_pattern(K, b->K)) {
    if (b->L) cholmod_free_factor(&b->L, c);
    if (b->ndof > b->perm_cap) {
      int *g = realloc(b->perm, sizeof(int) * (size_t)b->ndof);
      if (!g) { st = dx_error_set(err, DX_ERR_NOMEM, "xfem assembly: out of memory"); goto done; }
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
  if (K) cholmod_free_sparse(&K, c);
  return st;
}
