/* XFEM bodies: create, copy, destroy; cracks and loads; polygon helpers. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/xfem/xfem.h"

void dx_xfem_options_default(dx_xfem_options *o) {
  o->h = 0;
  o->q_radius = 2.5;
  o->tip_radius = 0;
  o->small_area = 1e-4;
  o->tip_order = 6;
  o->growth = 1.0;
  o->init_length = 0;
  o->q_crack = 0.5;
}

dx_status dx_xfem_check_input(const dx_xfem_material *m, const dx_xfem_options *o,
                              dx_error *err) {
#define RULE(cond, ...) \
  if (!(cond)) return dx_error_set(err, DX_ERR_SCENE, __VA_ARGS__)
  RULE(m->E > 0 && isfinite(m->E), "xfem: E must be > 0 (Pa), got %g", m->E);
  RULE(m->nu >= 0 && m->nu < 0.5, "xfem: nu must be in [0, 0.5), got %g", m->nu);
  RULE(m->K_IC > 0 && isfinite(m->K_IC), "xfem: K_IC must be > 0 (Pa sqrt(m)), got %g", m->K_IC);
  RULE(m->sigma_ci > 0 && isfinite(m->sigma_ci), "xfem: sigma_ci must be > 0 (Pa), got %g", m->sigma_ci);
  RULE(m->m_i > 0 && isfinite(m->m_i), "xfem: m_i must be > 0, got %g", m->m_i);
  RULE(m->thickness > 0 && isfinite(m->thickness), "xfem: thickness must be > 0 (m), got %g", m->thickness);
  RULE(o->h > 0 && isfinite(o->h), "xfem: mesh size h must be > 0 (m), got %g", o->h);
  RULE(o->q_radius >= 1 && o->q_radius <= 10, "xfem: q_radius must be in [1, 10] element sizes, got %g", o->q_radius);
  RULE(o->tip_radius >= 0 && o->tip_radius <= 10, "xfem: tip_radius must be in [0, 10] element sizes, got %g", o->tip_radius);
  RULE(o->small_area >= 0 && o->small_area < 0.1, "xfem: small_area must be in [0, 0.1), got %g", o->small_area);
  RULE(o->tip_order >= 2 && o->tip_order <= 16, "xfem: tip_order must be in [2, 16], got %d", o->tip_order);
  RULE(o->growth > 0 && o->growth <= 10, "xfem: growth must be in (0, 10] element sizes, got %g", o->growth);
  RULE(o->init_length >= 0 && isfinite(o->init_length), "xfem: init_length must be >= 0 (m), got %g", o->init_length);
  RULE(o->q_crack >= 0 && o->q_crack <= 10, "xfem: q_crack must be in [0, 10], got %g", o->q_crack);
#undef RULE
  return DX_OK;
}

static double poly_size(const dx_xfem_body *b) {
  double s = 0;
  for (int i = 0; i < b->npoly; i++)
    for (int j = i + 1; j < b->npoly; j++) s = fmax(s, hypot(b->px[i] - b->px[j], b->py[i] - b->py[j]));
  return s;
}

double dx_xfem_poly_dist(const dx_xfem_body *b, double x, double y) {
  double d = -INFINITY;
  for (int i = 0; i < b->npoly; i++) {
    int j = (i + 1) % b->npoly;
    double ex = b->px[j] - b->px[i], ey = b->py[j] - b->py[i], l = hypot(ex, ey);
    /* outward normal of a counter-clockwise polygon: (ey, -ex) */
    d = fmax(d, ((x - b->px[i]) * ey - (y - b->py[i]) * ex) / l);
  }
  return d;
}

double dx_xfem_poly_exit(const dx_xfem_body *b, double x0, double y0, double x1, double y1) {
  double tmin = 2;
  for (int i = 0; i < b->npoly; i++) {
    int j = (i + 1) % b->npoly;
    double ex = b->px[j] - b->px[i], ey = b->py[j] - b->py[i], l = hypot(ex, ey);
    double d0 = ((x0 - b->px[i]) * ey - (y0 - b->py[i]) * ex) / l;
    double d1 = ((x1 - b->px[i]) * ey - (y1 - b->py[i]) * ex) / l;
    if (d1 > 0 && d1 > d0) {
      double t = d0 >= 0 ? 0 : -d0 / (d1 - d0);
      if (t < tmin) tmin = t;
    }
  }
  return tmin <= 1 ? tmin : 2;
}

static dx_status body_init(dx_xfem_body *b, const double *px, const double *py, int n,
                           const dx_xfem_material *mat, const dx_xfem_options *opt,
                           dx_error *err) {
  DX_CHECK(dx_xfem_check_input(mat, opt, err));
  b->npoly = n;
  b->px = malloc(sizeof(double) * (size_t)n);
  b->py = malloc(sizeof(double) * (size_t)n);
  if (!b->px || !b->py) return dx_error_set(err, DX_ERR_NOMEM, "xfem body: out of memory");
  memcpy(b->px, px, sizeof(double) * (size_t)n);
  memcpy(b->py, py, sizeof(double) * (size_t)n);
  b->mat = *mat;
  b->opt = *opt;
  b->hold[0] = b->hold[1] = -1;
  return DX_OK;
}

dx_status dx_xfem_body_create(const double *px, const double *py, int n,
                              const dx_xfem_material *mat, const dx_xfem_options *opt,
                              dx_xfem_body **out, dx_error *err) {
  *out = NULL;
  dx_xfem_body *b = calloc(1, sizeof *b);
  if (!b) return dx_error_set(err, DX_ERR_NOMEM, "xfem body: out of memory");
  dx_status st = body_init(b, px, py, n, mat, opt, err);
  if (st == DX_OK) st = dx_xfem_mesh_polygon(px, py, n, opt->h, &b->mesh, err);
  if (st != DX_OK) {
    dx_xfem_body_destroy(b);
    return st;
  }
  *out = b;
  return DX_OK;
}

dx_status dx_xfem_body_create_mesh(const double *px, const double *py, int n, dx_xfem_mesh *mesh,
                                   const dx_xfem_material *mat, const dx_xfem_options *opt,
                                   dx_xfem_body **out, dx_error *err) {
  *out = NULL;
  dx_xfem_body *b = calloc(1, sizeof *b);
  if (!b) {
    dx_xfem_mesh_destroy(mesh);
    return dx_error_set(err, DX_ERR_NOMEM, "xfem body: out of memory");
  }
  b->mesh = mesh;
  dx_status st = body_init(b, px, py, n, mat, opt, err);
  if (st != DX_OK) {
    dx_xfem_body_destroy(b);
    return st;
  }
  *out = b;
  return DX_OK;
}

static void crack_free(dx_xfem_crack *k) {
  free(k->x);
  free(k->y);
  k->x = k->y = NULL;
  k->n = k->cap = 0;
}

void dx_xfem_body_destroy(dx_xfem_body *b) {
  if (!b) return;
  free(b->px);
  free(b->py);
  dx_xfem_mesh_destroy(b->mesh);
  for (int c = 0; c < b->ncrack; c++) crack_free(&b->cracks[c]);
  free(b->cracks);
  free(b->enr_ptr);
  free(b->enr);
  free(b->gp_ptr);
  free(b->gp);
  free(b->elem_cut);
  free(b->pl);
  free(b->tr);
  free(b->fx);
  free(b->dof_fix);
  free(b->fix_val);
  free(b->cpl_i);
  free(b->cpl_j);
  free(b->cpl_v);
  free(b->u);
  free(b->f);
  free(b->ke_plain);
  free(b->kss_p);
  free(b->kss_i);
  free(b->kss_x);
  free(b->nadj_ptr);
  free(b->nadj);
  free(b->node_order);
  free(b->perm);
  free(b->scratch);
  free(b->ls_pinv);
  free(b->sch_rows);
  free(b->sch_pos);
  free(b->sch_Z);
  free(b->sch_S);
  free(b->sch_w);
  free(b->sch_rv);
  /* CHOLMOD objects were made by some worker's common; freeing needs one */
  if (b->K || b->L || b->Ls || b->K_spare) {
    cholmod_common c;
    cholmod_start(&c);
    c.print = 0;
    /* their allocated sizes first (engine/xfem/xfem_assemble.c, take_matrix) */
    if (b->K) {
      b->K->nrow = b->K->ncol = (size_t)(b->K_cap > 0 ? b->K_cap : (int)b->K->ncol);
      cholmod_free_sparse(&b->K, &c);
    }
    if (b->K_spare) {
      b->K_spare->nrow = b->K_spare->ncol = (size_t)b->K_spare_cap;
      cholmod_free_sparse(&b->K_spare, &c);
    }
    if (b->L) cholmod_free_factor(&b->L, &c);
    if (b->Ls) cholmod_free_factor(&b->Ls, &c);
    cholmod_finish(&c);
  }
  free(b);
}

dx_status dx_xfem_crack_reserve(dx_xfem_crack *k, int n) {
  if (n <= k->cap) return DX_OK;
  int cap = 2 * k->cap + 4 > n ? 2 * k->cap + 4 : n; /* geometric: growth appends */
  if (cap < 8) cap = 8;
  double *gx = realloc(k->x, sizeof(double) * (size_t)cap);
  if (gx) k->x = gx;
  double *gy = realloc(k->y, sizeof(double) * (size_t)cap);
  if (gy) k->y = gy;
  if (!gx || !gy) return DX_ERR_NOMEM;
  k->cap = cap;
  return DX_OK;
}

static dx_status crack_set(dx_xfem_crack *k, const double *x, const double *y, int n) {
  if (dx_xfem_crack_reserve(k, n) != DX_OK) return DX_ERR_NOMEM;
  memcpy(k->x, x, sizeof(double) * (size_t)n);
  memcpy(k->y, y, sizeof(double) * (size_t)n);
  k->n = n;
  return DX_OK;
}

dx_status dx_xfem_body_add_crack(dx_xfem_body *b, const double *x, const double *y, int n,
                                 dx_error *err) {
  if (n < 2) return dx_error_set(err, DX_ERR_GEOMETRY, "xfem crack %d: needs 2 or more points, got %d", b->ncrack, n);
  double size = poly_size(b), tol = 1e-9 * size;
  for (int i = 0; i < n; i++)
    if (!isfinite(x[i]) || !isfinite(y[i]))
      return dx_error_set(err, DX_ERR_GEOMETRY, "xfem crack %d: point %d is not finite", b->ncrack, i);
  for (int i = 0; i + 1 < n; i++)
    if (hypot(x[i + 1] - x[i], y[i + 1] - y[i]) <= 1e-6 * size)
      return dx_error_set(err, DX_ERR_GEOMETRY, "xfem crack %d: segment %d has zero length", b->ncrack, i);
  for (int i = 1; i + 1 < n; i++)
    if (dx_xfem_poly_dist(b, x[i], y[i]) > -tol)
      return dx_error_set(err, DX_ERR_GEOMETRY,
                          "xfem crack %d: interior point %d (%g, %g) is not inside the body",
                          b->ncrack, i, x[i], y[i]);
  if (b->ncrack == b->crack_cap) {
    int cap = b->crack_cap ? 2 * b->crack_cap : 4;
    dx_xfem_crack *g = realloc(b->cracks, sizeof(dx_xfem_crack) * (size_t)cap);
    if (!g) return dx_error_set(err, DX_ERR_NOMEM, "xfem crack: out of memory");
    memset(g + b->crack_cap, 0, sizeof(dx_xfem_crack) * (size_t)(cap - b->crack_cap));
    b->cracks = g;
    b->crack_cap = cap;
  }
  dx_xfem_crack *k = &b->cracks[b->ncrack];
  if (crack_set(k, x, y, n) != DX_OK) {
    /* slot ncrack is not counted yet, so dx_xfem_body_destroy would not free
     * the half that dx_xfem_crack_reserve did get (a leak: test alloc) */
    crack_free(k);
    return dx_error_set(err, DX_ERR_NOMEM, "xfem crack: out of memory");
  }
  k->held[0] = k->held[1] = false; /* the slot may be a cleared crack's */
  /* ends outside (or on) the boundary are clipped to it and are not tips */
  for (int end = 0; end < 2; end++) {
    int a = end ? n - 1 : 0, p = end ? n - 2 : 1;
    double d = dx_xfem_poly_dist(b, k->x[a], k->y[a]);
    k->tip[end] = d < -tol;
    if (d >= -tol) {
      if (dx_xfem_poly_dist(b, k->x[p], k->y[p]) > -tol) {
        crack_free(k);
        return dx_error_set(err, DX_ERR_GEOMETRY, "xfem crack %d lies outside the body", b->ncrack);
      }
      double t = dx_xfem_poly_exit(b, k->x[p], k->y[p], k->x[a], k->y[a]);
      if (t <= 1) {
        k->x[a] = k->x[p] + t * (k->x[a] - k->x[p]);
        k->y[a] = k->y[p] + t * (k->y[a] - k->y[p]);
      }
    }
  }
  b->ncrack++;
  b->enr_valid = false;
  return DX_OK;
}

void dx_xfem_body_clear_cracks(dx_xfem_body *b) {
  for (int c = 0; c < b->ncrack; c++) crack_free(&b->cracks[c]);
  b->ncrack = 0;
  b->enr_valid = false;
}

int dx_xfem_tip_count(const dx_xfem_body *b) {
  int n = 0;
  for (int c = 0; c < b->ncrack; c++) n += b->cracks[c].tip[0] + b->cracks[c].tip[1];
  return n;
}

dx_status dx_xfem_body_copy(const dx_xfem_body *b, dx_xfem_body **out, dx_error *err) {
  *out = NULL;
  dx_xfem_mesh *m;
  DX_CHECK(dx_xfem_mesh_copy(b->mesh, &m, err));
  dx_xfem_body *c;
  DX_CHECK(dx_xfem_body_create_mesh(b->px, b->py, b->npoly, m, &b->mat, &b->opt, &c, err));
  dx_status st = DX_OK;
  for (int k = 0; k < b->ncrack && st == DX_OK; k++) {
    const dx_xfem_crack *s = &b->cracks[k];
    if (c->ncrack == c->crack_cap) {
      int cap = c->crack_cap ? 2 * c->crack_cap : 4;
      dx_xfem_crack *g = realloc(c->cracks, sizeof(dx_xfem_crack) * (size_t)cap);
      if (!g) { st = DX_ERR_NOMEM; break; }
      memset(g + c->crack_cap, 0, sizeof(dx_xfem_crack) * (size_t)(cap - c->crack_cap));
      c->cracks = g;
      c->crack_cap = cap;
    }
    dx_xfem_crack *d = &c->cracks[c->ncrack];
    st = crack_set(d, s->x, s->y, s->n);
    d->tip[0] = s->tip[0];
    d->tip[1] = s->tip[1];
    d->held[0] = s->held[0];
    d->held[1] = s->held[1];
    c->ncrack++;
  }
  for (int i = 0; i < b->npl && st == DX_OK; i++)
    st = dx_xfem_body_point_load(c, b->pl[i].x, b->pl[i].y, b->pl[i].fx, b->pl[i].fy, err);
  for (int i = 0; i < b->ntr && st == DX_OK; i++)
    st = dx_xfem_body_traction(c, b->tr[i].x0, b->tr[i].y0, b->tr[i].x1, b->tr[i].y1, b->tr[i].tx,
                               b->tr[i].ty, err);
  for (int i = 0; i < b->nfx && st == DX_OK; i++)
    st = dx_xfem_body_fix(c, b->mesh->x[b->fx[i].node], b->mesh->y[b->fx[i].node], b->fx[i].comp,
                          b->fx[i].value, err);
  c->relief = b->relief;
  c->hold[0] = b->hold[0];
  c->hold[1] = b->hold[1];
  if (st != DX_OK) {
    dx_xfem_body_destroy(c);
    return st == DX_ERR_NOMEM ? dx_error_set(err, st, "xfem body copy: out of memory") : st;
  }
  *out = c;
  return DX_OK;
}

/* ---- loads ---------------------------------------------------------------- */

#define GROW(arr, n, cap)                                               \
  do {                                                                  \
    if ((n) == (cap)) {                                                 \
      int nc = (cap) ? 2 * (cap) : 8;                                   \
      void *g = realloc((arr), sizeof(*(arr)) * (size_t)nc);            \
      if (!g) return dx_error_set(err, DX_ERR_NOMEM, "xfem loads: out of memory"); \
      (arr) = g;                                                        \
      (cap) = nc;                                                       \
    }                                                                   \
  } while (0)

void dx_xfem_body_clear_loads(dx_xfem_body *b) {
  b->npl = b->ntr = 0;
  if (b->nfx || b->relief) b->bc_valid = false;
  b->nfx = 0;
  b->relief = false;
  b->solved = false;
}

void dx_xfem_body_clear_forces(dx_xfem_body *b) {
  b->npl = b->ntr = 0;
  b->solved = false;
}

dx_status dx_xfem_body_point_load(dx_xfem_body *b, double x, double y, double fx, double fy,
                                  dx_error *err) {
  if (!isfinite(x) || !isfinite(y) || !isfinite(fx) || !isfinite(fy))
    return dx_error_set(err, DX_ERR_SCENE, "xfem point load %d: not finite", b->npl);
  if (dx_xfem_poly_dist(b, x, y) > 1e-6 * poly_size(b))
    return dx_error_set(err, DX_ERR_GEOMETRY, "xfem point load %d at (%g, %g) is outside the body", b->npl, x, y);
  GROW(b->pl, b->npl, b->pl_cap);
  b->pl[b->npl++] = (dx_xfem_pload){x, y, fx, fy};
  b->solved = false;
  return DX_OK;
}

dx_status dx_xfem_body_traction(dx_xfem_body *b, double x0, double y0, double x1, double y1,
                                double tx, double ty, dx_error *err) {
  if (!isfinite(x0 + y0 + x1 + y1 + tx + ty))
    return dx_error_set(err, DX_ERR_SCENE, "xfem traction %d: not finite", b->ntr);
  if (hypot(x1 - x0, y1 - y0) <= 0)
    return dx_error_set(err, DX_ERR_GEOMETRY, "xfem traction %d: zero-length segment", b->ntr);
  GROW(b->tr, b->ntr, b->tr_cap);
  b->tr[b->ntr++] = (dx_xfem_traction){x0, y0, x1, y1, tx, ty};
  b->solved = false;
  return DX_OK;
}

dx_status dx_xfem_body_fix(dx_xfem_body *b, double x, double y, int comp, double value,
                           dx_error *err) {
  if (comp != 0 && comp != 1)
    return dx_error_set(err, DX_ERR_SCENE, "xfem fix %d: component must be 0 (x) or 1 (y), got %d", b->nfx, comp);
  if (!isfinite(value)) return dx_error_set(err, DX_ERR_SCENE, "xfem fix %d: value not finite", b->nfx);
  int best = -1;
  double bd = INFINITY;
  for (int i = 0; i < b->mesh->nn; i++) {
    double d = hypot(b->mesh->x[i] - x, b->mesh->y[i] - y);
    if (d < bd) { bd = d; best = i; }
  }
  for (int i = 0; i < b->nfx; i++)
    if (b->fx[i].node == best && b->fx[i].comp == comp) {
      b->fx[i].value = value;
      b->solved = false;
      return DX_OK;
    }
  GROW(b->fx, b->nfx, b->fx_cap);
  b->fx[b->nfx++] = (dx_xfem_fixed){best, comp, value};
  b->bc_valid = false;
  b->solved = false;
  return DX_OK;
}

void dx_xfem_body_free(dx_xfem_body *b, int node_a, int node_b) {
  if (!b->relief || b->hold[0] != node_a || b->hold[1] != node_b) b->bc_valid = false;
  b->relief = true;
  b->hold[0] = node_a;
  b->hold[1] = node_b;
  b->solved = false;
}
