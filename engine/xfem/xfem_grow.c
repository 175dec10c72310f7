/* Crack initiation (Hoek-Brown at the integration points) and propagation
 * (maximum circumferential tensile stress), through-crack detection. */
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/xfem/xfem.h"

static double seg_dist(double x, double y, double x0, double y0, double x1, double y1) {
  double dx = x1 - x0, dy = y1 - y0, l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((x - x0) * dx + (y - y0) * dy) / l2 : 0;
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return hypot(x - x0 - t * dx, y - y0 - t * dy);
}

/* Within r_load of a load point or traction segment, or within r_crack of
 * a crack (m; 0: no exclusion of that kind). */
static bool excluded(const dx_xfem_body *b, double x, double y, double r_load, double r_crack) {
  /* squared distances: no hypot per load point (stresses and lengths here
   * are far from overflow) */
  const double r2 = r_load * r_load;
  for (int i = 0; r_load > 0 && i < b->npl; i++) {
    double dx = x - b->pl[i].x, dy = y - b->pl[i].y;
    if (dx * dx + dy * dy < r2) return true;
  }
  for (int i = 0; r_load > 0 && i < b->ntr; i++)
    if (seg_dist(x, y, b->tr[i].x0, b->tr[i].y0, b->tr[i].x1, b->tr[i].y1) < r_load) return true;
  for (int c = 0; r_crack > 0 && c < b->ncrack; c++)
    for (int s = 0; s + 1 < b->cracks[c].n; s++)
      if (seg_dist(x, y, b->cracks[c].x[s], b->cracks[c].y[s], b->cracks[c].x[s + 1],
                   b->cracks[c].y[s + 1]) < r_crack)
        return true;
  return false;
}

/* Calls visit(ctx, e, point, ratio, stress) for every integration point not
 * excluded (the Hoek-Brown ratio of the solved stress there) that
 * want(ctx, e, ratio) takes.  The ratio comes first and the exclusion test
 * (distances to every load point and crack segment, the scan's dearest part)
 * only for a point the visitor would take: the same points are visited as
 * when every point is tested, at a fraction of the distances. */
typedef void (*hb_visit_fn)(void *ctx, int e, const dx_xfem_gp *p, double ratio,
                            const double sig[3]);
typedef bool (*hb_want_fn)(const void *ctx, int e, double ratio);

static void hb_scan(const dx_xfem_body *b, double ex_load, double ex_crack, hb_want_fn want,
                    hb_visit_fn visit, void *ctx) {
  const dx_xfem_mesh *m = b->mesh;
  double D[9];
  dx_xfem_elasticity(&b->mat, D);
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    /* an unenriched element (the whole body of an uncracked particle) has
     * constant strain: from its three nodes, no shape-function call */
    bool plain = !b->enr_ptr || (b->enr_ptr[t[0]] == b->enr_ptr[t[0] + 1] &&
                                 b->enr_ptr[t[1]] == b->enr_ptr[t[1] + 1] &&
                                 b->enr_ptr[t[2]] == b->enr_ptr[t[2] + 1]);
    double sp[3] = {0, 0, 0};
    if (plain) {
      double a2 = 2 * m->area[e], ex = 0, ey = 0, gxy = 0;
      for (int a = 0; a < 3; a++) {
        int p = t[(a + 1) % 3], q = t[(a + 2) % 3];
        double bx = (m->y[p] - m->y[q]) / a2, by = (m->x[q] - m->x[p]) / a2;
        double ux = b->u[2 * t[a]], uy = b->u[2 * t[a] + 1];
        ex += bx * ux;
        ey += by * uy;
        gxy += by * ux + bx * uy;
      }
      sp[0] = D[0] * ex + D[1] * ey + D[2] * gxy;
      sp[1] = D[3] * ex + D[4] * ey + D[5] * gxy;
      sp[2] = D[6] * ex + D[7] * ey + D[8] * gxy;
    }
    for (int g = b->gp_ptr[e]; g < b->gp_ptr[e + 1]; g++) {
      const dx_xfem_gp *p = &b->gp[g];
      /* an enriched element's stress costs more than the exclusion test */
      if (!plain && excluded(b, p->x, p->y, ex_load, ex_crack)) continue;
      double sig[3] = {sp[0], sp[1], sp[2]};
      if (!plain) dx_xfem_stress_at(b, e, p->x, p->y, sig);
      /* principal stresses without the angle (only the worst point needs it) */
      /* sqrt, not hypot: stresses are far from overflow and hypot is slow */
      double hd = 0.5 * (sig[0] - sig[1]);
      double mid = 0.5 * (sig[0] + sig[1]), R = sqrt(hd * hd + sig[2] * sig[2]);
      /* compression positive: s1 = -smin (largest compression), s3 = -smax */
      double r = dx_xfem_hb_ratio(-(mid - R), -(mid + R), b->mat.sigma_ci, b->mat.m_i);
      if (!want(ctx, e, r) || (plain && excluded(b, p->x, p->y, ex_load, ex_crack))) continue;
      visit(ctx, e, p, r, sig);
    }
  }
}

typedef struct worst_ctx {
  dx_xfem_hb_point *out;
  double sig[3];
} worst_ctx;

static bool want_worst(const void *ctx, int e, double r) {
  (void)e;
  return r > ((const worst_ctx *)ctx)->out->ratio;
}

static void visit_worst(void *ctx, int e, const dx_xfem_gp *p, double r, const double sig[3]) {
  worst_ctx *c = ctx;
  *c->out = (dx_xfem_hb_point){e, p->x, p->y, r, 0};
  memcpy(c->sig, sig, sizeof c->sig);
}

dx_status dx_xfem_hb_worst(const dx_xfem_body *b, double exclude, dx_xfem_hb_point *out,
                           dx_error *err) {
  if (!b->solved) return dx_error_set(err, DX_ERR_INTERNAL, "xfem Hoek-Brown check before a solve");
  out->elem = -1;
  out->ratio = -1;
  worst_ctx c = {out, {0, 0, 0}};
  hb_scan(b, exclude, exclude, want_worst, visit_worst, &c);
  if (out->elem >= 0) {
    double smax, smin;
    dx_xfem_principal(c.sig, &smax, &smin, &out->tension_angle);
  }
  return DX_OK;
}

/* The best point of each element at or above min_ratio (per element: its
 * worst point), kept in an array over the elements. */
typedef struct top_ctx {
  double min_ratio;
  dx_xfem_hb_point *best; /* per element, ratio -1 when none */
  double (*sig)[3];
} top_ctx;

static bool want_top(const void *ctx, int e, double r) {
  const top_ctx *c = ctx;
  return r >= c->min_ratio && r > c->best[e].ratio;
}

static void visit_top(void *ctx, int e, const dx_xfem_gp *p, double r, const double sig[3]) {
  top_ctx *c = ctx;
  c->best[e] = (dx_xfem_hb_point){e, p->x, p->y, r, 0};
  memcpy(c->sig[e], sig, sizeof c->sig[e]);
}

int dx_xfem_hb_top(const dx_xfem_body *b, double ex_load, double ex_crack, double min_ratio,
                   double apart, dx_xfem_hb_point *out, int cap) {
  if (!b->solved || cap <= 0) return 0;
  int ne = b->mesh->ne, n = 0;
  dx_xfem_hb_point *best = malloc((size_t)ne * sizeof *best);
  double(*sig)[3] = malloc((size_t)ne * sizeof *sig);
  if (!best || !sig) {
    /* out of memory: the single worst point still is a candidate */
    free(best), free(sig);
    dx_xfem_hb_point w;
    if (dx_xfem_hb_worst(b, fmax(ex_load, ex_crack), &w, NULL) == DX_OK && w.elem >= 0 &&
        w.ratio >= min_ratio)
      out[n++] = w;
    return n;
  }
  for (int e = 0; e < ne; e++) best[e].ratio = -1;
  top_ctx c = {min_ratio, best, sig};
  hb_scan(b, ex_load, ex_crack, want_top, visit_top, &c);
  /* selection of the cap best, each apart from the ones taken (cap is a
   * handful: repeated scans are cheaper than a sort of the elements) */
  while (n < cap) {
    int k = -1;
    for (int e = 0; e < ne; e++) {
      if (best[e].ratio < 0 || (k >= 0 && !(best[e].ratio > best[k].ratio))) continue;
      bool near = false;
      for (int i = 0; i < n && !near; i++)
        near = hypot(best[e].x - out[i].x, best[e].y - out[i].y) < apart;
      if (near) best[e].ratio = -1;
      else k = e;
    }
    if (k < 0) break;
    double smax, smin;
    out[n] = best[k];
    dx_xfem_principal(sig[k], &smax, &smin, &out[n].tension_angle);
    n++;
    best[k].ratio = -1;
  }
  free(best), free(sig);
  return n;
}

dx_status dx_xfem_initiate(dx_xfem_body *b, const dx_xfem_hb_point *p, dx_error *err) {
  /* the crack opens against the largest tension: its line is normal to it */
  double len = b->opt.init_length > 0 ? b->opt.init_length : b->opt.h;
  double d = p->tension_angle + M_PI / 2, hl = 0.5 * len;
  double x[2] = {p->x - hl * cos(d), p->x + hl * cos(d)};
  double y[2] = {p->y - hl * sin(d), p->y + hl * sin(d)};
  return dx_xfem_body_add_crack(b, x, y, 2, err);
}

static dx_status crack_append(dx_xfem_crack *k, int end, double x, double y) {
  if (dx_xfem_crack_reserve(k, k->n + 1) != DX_OK) return DX_ERR_NOMEM;
  if (end == 1) {
    k->x[k->n] = x;
    k->y[k->n] = y;
  } else {
    memmove(k->x + 1, k->x, sizeof(double) * (size_t)k->n);
    memmove(k->y + 1, k->y, sizeof(double) * (size_t)k->n);
    k->x[0] = x;
    k->y[0] = y;
  }
  k->n++;
  return DX_OK;
}

dx_status dx_xfem_grow(dx_xfem_body *b, const dx_xfem_tip *tips, int n, double scale, int *grown,
                       dx_error *err) {
  *grown = 0;
  double da = b->opt.growth * b->opt.h;
  for (int i = 0; i < n; i++) {
    const dx_xfem_tip *t = &tips[i];
    if (!(t->K_eq * scale >= b->mat.K_IC)) continue;
    if (b->cracks[t->crack].held[t->end]) continue;
    if (!isfinite(t->angle))
      return dx_error_set(err, DX_ERR_NUMERIC, "xfem grow: crack %d tip %d has no finite angle", t->crack, t->end);
    dx_xfem_crack *k = &b->cracks[t->crack];
    double d = t->dir + t->angle, dx = cos(d), dy = sin(d);
    /* a tip that would stop within half an increment of the boundary runs to it */
    double reach = 1.5 * da;
    double te = dx_xfem_poly_exit(b, t->x, t->y, t->x + reach * dx, t->y + reach * dy);
    double len = te <= 1 ? te * reach : da;
    if (crack_append(k, t->end, t->x + len * dx, t->y + len * dy) != DX_OK)
      return dx_error_set(err, DX_ERR_NOMEM, "xfem grow: out of memory");
    if (te <= 1) k->tip[t->end] = false;
    (*grown)++;
  }
  if (*grown) b->enr_valid = false;
  return DX_OK;
}

bool dx_xfem_through(const dx_xfem_body *b, int c, double p0[2], double p1[2]) {
  const dx_xfem_crack *k = &b->cracks[c];
  if (k->tip[0] || k->tip[1]) return false;
  p0[0] = k->x[0];
  p0[1] = k->y[0];
  p1[0] = k->x[k->n - 1];
  p1[1] = k->y[k->n - 1];
  return true;
}

/* ---- a SIF run with optional growth ---------------------------------------- */

#include <time.h>

static double clock_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void dx_xfem_run_free(dx_xfem_run *r) {
  if (!r) return;
  free(r->tip_ptr);
  free(r->tips);
  free(r->scale);
  free(r->ndof);
  memset(r, 0, sizeof *r);
}

/* Appends one solved state (its tips, scale, DOF count) to r. */
static dx_status run_record(dx_xfem_run *r, const dx_xfem_tip *tips, int nt, double scale,
                            int ndof, dx_error *err) {
  int s = r->nstate, ntot = r->tip_ptr ? r->tip_ptr[s] : 0;
  int *gp = realloc(r->tip_ptr, sizeof(int) * (size_t)(s + 2));
  if (gp) r->tip_ptr = gp;
  dx_xfem_tip *gt = realloc(r->tips, sizeof(dx_xfem_tip) * (size_t)(ntot + nt + 1));
  if (gt) r->tips = gt;
  double *gs = realloc(r->scale, sizeof(double) * (size_t)(s + 1));
  if (gs) r->scale = gs;
  int *gd = realloc(r->ndof, sizeof(int) * (size_t)(s + 1));
  if (gd) r->ndof = gd;
  if (!gp || !gt || !gs || !gd) return dx_error_set(err, DX_ERR_NOMEM, "xfem run: out of memory");
  if (s == 0) r->tip_ptr[0] = 0;
  memcpy(r->tips + ntot, tips, sizeof(dx_xfem_tip) * (size_t)nt);
  r->tip_ptr[s + 1] = ntot + nt;
  r->scale[s] = scale;
  r->ndof[s] = ndof;
  r->nstate++;
  return DX_OK;
}

#define RUN_MAXTIP 64

dx_status dx_xfem_run_sif(dx_xfem_worker *w, dx_xfem_body *b, int max_steps, int load_mode,
                          dx_xfem_run *r, dx_error *err) {
  memset(r, 0, sizeof *r);
  if (dx_xfem_tip_count(b) > RUN_MAXTIP) {
    return dx_error_set(err, DX_ERR_SCENE, "xfem run: %d crack tips, at most %d supported",
                        dx_xfem_tip_count(b), RUN_MAXTIP);
  }
  dx_xfem_tip tips[RUN_MAXTIP];
  dx_status st = DX_OK;
  double t_start = clock_s();
  r->end = max_steps > 0 ? DX_XFEM_END_MAX_STEPS : DX_XFEM_END_NONE;
  for (int step = 0;; step++) {
    DX_GOTO(dx_xfem_solve(w, b, err), fail);
    double t0 = clock_s();
    int nt = dx_xfem_sif(b, tips, RUN_MAXTIP);
    double t_sif = clock_s() - t0;
    if (step == 0) {
      /* the first solve does the analysis and factorization */
      r->t_analyze = b->t_analyze;
      r->t_factor = b->t_factor;
      r->t_solve = b->t_solve;
      r->t_sif = t_sif;
    }
    double kmax = 0;
    for (int i = 0; i < nt; i++) kmax = fmax(kmax, tips[i].K_eq);
    double scale = 1;
    if (load_mode == DX_XFEM_LOAD_CRITICAL && kmax > 0) scale = b->mat.K_IC / kmax;
    DX_GOTO(run_record(r, tips, nt, scale, b->ndof, err), fail);
    if (step >= max_steps) break;
    if (nt == 0) {
      r->end = DX_XFEM_END_NO_TIPS;
      break;
    }
    if (!(kmax > 0)) { /* every tip closed: nothing can grow */
      r->end = DX_XFEM_END_ARREST;
      break;
    }
    /* critical load: the tips within 1e-3 of the largest K_eq grow (a
     * symmetric crack grows at both ends) */
    double gscale = load_mode == DX_XFEM_LOAD_CRITICAL ? scale * (1 + 1e-3) : 1;
    int grown;
    DX_GOTO(dx_xfem_grow(b, tips, nt, gscale, &grown, err), fail);
    if (!grown) {
      r->end = DX_XFEM_END_ARREST;
      break;
    }
    if (dx_xfem_tip_count(b) == 0) {
      /* not solved again: a through crack can leave a piece unconstrained */
      r->end = DX_XFEM_END_THROUGH;
      break;
    }
  }
  r->t_total = clock_s() - t_start;
  return DX_OK;
fail:
  dx_xfem_run_free(r);
  return st;
}
