/* Particle breakage in the DEM assembly: the fracture stage and the split
 * into fragments (breakage.h, docs/breakage.md).
 *
 * Frames: a particle's XFEM body lives in the particle's body frame (its
 * local vertices, centroid at the origin); contact points and forces are
 * rotated into it at each check.  A fragment keeps its parent's
 * orientation, so its body frame is the parent's shifted to its centroid.
 *
 * Determinism: the checks of one stage touch only their own particle's
 * body and read the world; their results are applied serially in particle
 * order, so the outcome does not depend on the thread count. */
#include "engine/breakage/breakage.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "engine/dem/contacts.h"
#include "base/error.h"
#include "engine/geom/polygon.h"
#include "engine/geom/split.h"

#define MAX_TIPS (2 * DX_BREAK_MAX_CRACKS)

typedef struct job {
  int32_t k;
  dx_status st;
  dx_error err;
  bool screened, checked, through;
  double p0[2], p1[2];
  int nloads, solves, factors, inits, growths, junctions;
} job;

struct dx_breakage_state {
  int nworkers;
  dx_xfem_worker **workers;
  dx_xfem_body **body;     /* slots, indexed by dx_particles.crack */
  size_t nbody, body_cap;
  size_t known;            /* particles seen by attach */
  int32_t next_id;
  int32_t *root;           /* per particle index: the original particle's index, -1 for walls */
  size_t root_cap;
  uint8_t *orig_cracked, *orig_broken; /* per original index */
  size_t norig;
  job *jobs;
  size_t jobs_cap;
  dx_breakage_counters ctr;
};

/* ---- small helpers ------------------------------------------------------- */

static double eq_diameter(double area) { return 2.0 * sqrt(area / M_PI); }

static double poly_size(const double *x, const double *y, int n) {
  double a, cx, cy, j;
  dx_polygon_props(x, y, n, &a, &cx, &cy, &j);
  return 2 * dx_polygon_radius(x, y, n, cx, cy);
}

/* Equal-area diameter of a polygon (m): the size breakage.min_size uses. */
static double frag_diameter(const double *x, const double *y, int n) {
  double a, cx, cy, j;
  dx_polygon_props(x, y, n, &a, &cx, &cy, &j);
  return eq_diameter(fabs(a));
}

static dx_status grow_bytes(void **p, size_t *cap, size_t need, size_t elem, dx_error *err) {
  if (need <= *cap) return DX_OK;
  size_t c = *cap ? *cap : 16;
  while (c < need) c *= 2;
  void *q = realloc(*p, c * elem);
  if (!q) return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory (%zu entries)", c);
  memset((char *)q + *cap * elem, 0, (c - *cap) * elem);
  *p = q;
  *cap = c;
  return DX_OK;
}

/* The world's reference-pose arrays are sized to the particle count at
 * dx_world_finish; fragments appended later need room there too. */
static dx_status grow_refs(dx_world *w, size_t n, dx_error *err) {
  double **arr[3] = {&w->x_ref, &w->y_ref, &w->th_ref};
  for (int a = 0; a < 3; a++) {
    double *q = aligned_alloc(64, ((n + 1) * sizeof(double) + 63) & ~(size_t)63);
    if (!q) return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory (reference poses)");
    if (*arr[a]) memcpy(q, *arr[a], (n - 1) * sizeof(double));
    free(*arr[a]);
    *arr[a] = q;
  }
  return DX_OK;
}

static void material_of(const dx_world *w, int32_t k, dx_xfem_material *m) {
  const dx_material *s = &w->scene->materials[w->p.material[k]];
  *m = (dx_xfem_material){.E = s->young, .nu = s->poisson, .K_IC = s->k_ic,
                          .sigma_ci = s->sigma_ci, .m_i = s->m_i,
                          .thickness = w->scene->thickness, .plane_strain = false};
}

/* The XFEM body of particle k from its local vertices: element size
 * xfem.mesh_size times the equivalent diameter; a free body (inertia
 * relief and three minimal constraints, kept across load cases so the
 * factor is reused). */
static dx_status make_body(const dx_world *w, int32_t k, dx_xfem_body **out, dx_error *err) {
  int32_t b = w->p.vert_begin[k], n = w->p.vert_count[k];
  dx_xfem_material m;
  material_of(w, k, &m);
  dx_xfem_options o;
  dx_xfem_options_default(&o);
  o.h = w->scene->breakage.mesh_size * eq_diameter(w->p.area[k]);
  dx_status st = dx_xfem_body_create(w->v.lx + b, w->v.ly + b, n, &m, &o, out, err);
  if (st != DX_OK) {
    dx_error_prefix(err, "particle %d: xfem body", w->p.id[k]);
    return st;
  }
  dx_xfem_body_free(*out, -1, -1);
  return DX_OK;
}

/* A free slot index for particle k's body. */
static dx_status new_slot(dx_breakage_state *s, int32_t *slot, dx_error *err) {
  DX_CHECK(grow_bytes((void **)&s->body, &s->body_cap, s->nbody + 1, sizeof *s->body, err));
  s->body[s->nbody] = NULL;
  *slot = (int32_t)s->nbody++;
  return DX_OK;
}

/* ---- creation ------------------------------------------------------------ */

void dx_breakage_destroy(dx_breakage_state *s) {
  if (!s) return;
  for (int t = 0; t < s->nworkers; t++) dx_xfem_worker_destroy(s->workers ? s->workers[t] : NULL);
  free(s->workers);
  for (size_t b = 0; b < s->nbody; b++) dx_xfem_body_destroy(s->body[b]);
  free(s->body);
  free(s->root);
  free(s->orig_cracked);
  free(s->orig_broken);
  free(s->jobs);
  free(s);
}

dx_status dx_breakage_attach(dx_breakage_state **sp, dx_world *w, dx_error *err) {
  const dx_scene *sc = w->scene;
  if (!sc->breakage.enabled) return DX_OK;
  dx_breakage_state *s = *sp;
  if (!s) {
    s = calloc(1, sizeof *s);
    if (!s) return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory");
    *sp = s;
    s->nworkers = sc->threads > 0 ? sc->threads : omp_get_max_threads();
    if (s->nworkers < 1) s->nworkers = 1;
    s->workers = calloc((size_t)s->nworkers, sizeof *s->workers);
    if (!s->workers) return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory");
    for (int t = 0; t < s->nworkers; t++) DX_CHECK(dx_xfem_worker_create(&s->workers[t], err));
  }
  dx_particles *p = &w->p;
  DX_CHECK(grow_bytes((void **)&s->root, &s->root_cap, p->count + 1, sizeof *s->root, err));
  size_t norig_cap = s->norig;
  DX_CHECK(grow_bytes((void **)&s->orig_cracked, &norig_cap, p->count + 1, 1, err));
  norig_cap = s->norig;
  DX_CHECK(grow_bytes((void **)&s->orig_broken, &norig_cap, p->count + 1, 1, err));
  s->norig = norig_cap;
  for (size_t k = s->known; k < p->count; k++) {
    if (p->id[k] >= s->next_id) s->next_id = p->id[k] + 1;
    if (p->flags[k] & DX_PF_KINEMATIC) {
      s->root[k] = -1;
      continue;
    }
    s->root[k] = (int32_t)k;
    s->ctr.n_original++;
    if (eq_diameter(p->area[k]) > sc->breakage.min_size) p->flags[k] |= DX_PF_BREAKABLE;
  }
  s->known = p->count;
  return DX_OK;
}

const dx_breakage_counters *dx_breakage_counters_get(const dx_breakage_state *s) {
  return s ? &s->ctr : NULL;
}

dx_xfem_body *dx_breakage_body(dx_breakage_state *s, dx_world *w, int32_t k, dx_error *err) {
  if (!s || !(w->p.flags[k] & DX_PF_BREAKABLE)) return NULL;
  if (w->p.crack[k] < 0) {
    int32_t slot;
    if (new_slot(s, &slot, err) != DX_OK) return NULL;
    w->p.crack[k] = slot;
  }
  dx_xfem_body **b = &s->body[w->p.crack[k]];
  if (!*b && make_body(w, k, b, err) != DX_OK) return NULL;
  return *b;
}

/* ---- through paths ------------------------------------------------------- */

static double seg_dist(double x, double y, double x0, double y0, double x1, double y1) {
  double dx = x1 - x0, dy = y1 - y0, l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((x - x0) * dx + (y - y0) * dy) / l2 : 0;
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return hypot(x - x0 - t * dx, y - y0 - t * dy);
}

static double crack_dist(const dx_xfem_crack *c, double x, double y) {
  double d = INFINITY;
  for (int s = 0; s + 1 < c->n; s++)
    d = fmin(d, seg_dist(x, y, c->x[s], c->y[s], c->x[s + 1], c->y[s + 1]));
  return d;
}

/* Keeps the longer of the chord found so far and p-q (the longest chord
 * separates the most: a crack that also chipped a corner must not hide
 * the one that runs across). */
static void keep_longest(double *best, double p0[2], double p1[2], const double *p, const double *q) {
  double l = hypot(q[0] - p[0], q[1] - p[1]);
  if (l <= *best) return;
  *best = l;
  p0[0] = p[0], p0[1] = p[1], p1[0] = q[0], p1[1] = q[1];
}

bool dx_breakage_through_chord(const dx_xfem_body *b, double p0[2], double p1[2]) {
  double best = 0, a0[2], a1[2];
  double size = poly_size(b->px, b->py, b->npoly), tol = 1e-6 * size;
  /* no tips is not enough: an end stopped on another crack is no tip either */
  for (int c = 0; c < b->ncrack; c++)
    if (dx_xfem_through(b, c, a0, a1) && fabs(dx_xfem_poly_dist(b, a0[0], a0[1])) <= tol &&
        fabs(dx_xfem_poly_dist(b, a1[0], a1[1])) <= tol)
      keep_longest(&best, p0, p1, a0, a1);
  /* crack A: one end on the boundary, the other (not a tip) on crack B;
   * B reaches the boundary: the path A's end -> junction -> B's end
   * separates the body */
  for (int a = 0; a < b->ncrack; a++) {
    const dx_xfem_crack *A = &b->cracks[a];
    if (A->tip[0] || A->tip[1]) continue;
    for (int e = 0; e < 2; e++) {
      int ib = e ? A->n - 1 : 0, ij = e ? 0 : A->n - 1; /* boundary end, junction end */
      if (fabs(dx_xfem_poly_dist(b, A->x[ib], A->y[ib])) > tol) continue;
      for (int c = 0; c < b->ncrack; c++) {
        const dx_xfem_crack *B = &b->cracks[c];
        if (c == a || crack_dist(B, A->x[ij], A->y[ij]) > tol) continue;
        for (int f = 0; f < 2; f++) {
          int q = f ? B->n - 1 : 0;
          if (B->tip[f] || fabs(dx_xfem_poly_dist(b, B->x[q], B->y[q])) > tol) continue;
          keep_longest(&best, p0, p1, (double[]){A->x[ib], A->y[ib]}, (double[]){B->x[q], B->y[q]});
        }
      }
    }
  }
  return best > 0;
}

/* ---- one particle's check (runs in parallel) ----------------------------- */

/* True when (x, y) lies within r of a crack segment; (nx, ny) gets the
 * segment's unit normal. */
static bool near_crack(const dx_xfem_body *b, double x, double y, double r, double *nx,
                       double *ny) {
  for (int c = 0; c < b->ncrack; c++) {
    const dx_xfem_crack *k = &b->cracks[c];
    for (int q = 0; q + 1 < k->n; q++) {
      double ex = k->x[q + 1] - k->x[q], ey = k->y[q + 1] - k->y[q], l = hypot(ex, ey);
      if (!(l > 0) || seg_dist(x, y, k->x[q], k->y[q], k->x[q + 1], k->y[q + 1]) >= r) continue;
      *nx = -ey / l, *ny = ex / l;
      return true;
    }
  }
  return false;
}

/* ---- contact loads on the particle's boundary ------------------------------
 *
 * A contact's force acts at the overlap centroid, which lies inside both
 * particles (deep inside when the overlap is deep).  Applied there as a point
 * load it is Kelvin's interior load: tension of order F/(2 pi r) behind it,
 * above the Hoek-Brown tensile cut-off of Table 3 at the forces of a 2 MPa
 * assembly.  The physical load is a pressure on the particle's surface where
 * the neighbour presses it, so the force is spread over the part of the
 * particle's boundary that lies inside the neighbour: point loads at the
 * midpoints of pieces of at most h of that boundary (a uniform pressure,
 * lumped), all parallel to the contact force, with weights tilted so that
 * their resultant and moment about the centroid equal those of the force at
 * the overlap centroid (dx_breakage_lump). */

/* Pose (x, y, theta) of particle k from its world vertices: the frame in
 * which the contact points and forces of the last narrow phase were found
 * (the stage runs after integration, before the next vertex transform). */
static void world_pose(const dx_world *w, int32_t k, double *x0, double *y0, double *th) {
  int32_t vb = w->p.vert_begin[k], n = w->p.vert_count[k];
  const double *lx = w->v.lx + vb, *ly = w->v.ly + vb, *wx = w->v.wx + vb, *wy = w->v.wy + vb;
  double lmx = 0, lmy = 0, wmx = 0, wmy = 0;
  for (int q = 0; q < n; q++) lmx += lx[q], lmy += ly[q], wmx += wx[q], wmy += wy[q];
  lmx /= n, lmy /= n, wmx /= n, wmy /= n;
  double sc = 0, ss = 0; /* sum of dot and cross of (l - lm) and (w - wm) */
  for (int q = 0; q < n; q++) {
    double ax = lx[q] - lmx, ay = ly[q] - lmy, bx = wx[q] - wmx, by = wy[q] - wmy;
    sc += ax * bx + ay * by;
    ss += ax * by - ay * bx;
  }
  *th = atan2(ss, sc);
  double cs = cos(*th), sn = sin(*th);
  *x0 = wmx - (cs * lmx - sn * lmy);
  *y0 = wmy - (sn * lmx + cs * lmy);
}

/* Pieces of the boundary of the convex ccw polygon (px, py, n) inside the
 * convex ccw polygon (qx, qy, m) (Cyrus-Beck clipping of each edge): piece
 * r runs from (ax[r], ay[r]) to (bx[r], by[r]).  Returns the count. */
static int boundary_inside(const double *px, const double *py, int n, const double *qx,
                           const double *qy, int m, double *ax, double *ay, double *bx,
                           double *by) {
  int np = 0;
  for (int e = 0; e < n; e++) {
    double x0 = px[e], y0 = py[e], x1 = px[(e + 1) % n], y1 = py[(e + 1) % n];
    double t0 = 0, t1 = 1;
    for (int f = 0; f < m && t0 < t1; f++) {
      double ex = qx[(f + 1) % m] - qx[f], ey = qy[(f + 1) % m] - qy[f];
      /* inside: cross(e, p - q_f) >= 0, linear in t along the edge */
      double s0 = ex * (y0 - qy[f]) - ey * (x0 - qx[f]);
      double s1 = ex * (y1 - qy[f]) - ey * (x1 - qx[f]);
      if (s0 < 0 && s1 < 0) t1 = -1;
      else if (s0 < 0) t0 = fmax(t0, s0 / (s0 - s1));
      else if (s1 < 0) t1 = fmin(t1, s0 / (s0 - s1));
    }
    if (!(t1 > t0)) continue;
    ax[np] = x0 + t0 * (x1 - x0), ay[np] = y0 + t0 * (y1 - y0);
    bx[np] = x0 + t1 * (x1 - x0), by[np] = y0 + t1 * (y1 - y0);
    np++;
  }
  return np;
}

/* Weights w[i] >= 0, sum 1, of the points (x[i], y[i]) such that the
 * weighted mean lies on the line through c along the unit vector u:
 * sum w s = 0 with s the signed offset cross(u, x - c).  The base weights
 * w0 (a uniform pressure) are tilted exponentially, w0 exp(beta s), beta
 * found by Newton on the monotone mean offset, then the last rounding is
 * removed by an exact linear correction.  False when the points do not
 * straddle the line (no such weights). */
static bool tilt_weights(const double *x, const double *y, const double *w0, int n, double cx,
                         double cy, double ux, double uy, double *w) {
  double s[DX_BREAK_MAX_LUMP], smin = INFINITY, smax = -INFINITY;
  for (int i = 0; i < n; i++) {
    s[i] = ux * (y[i] - cy) - uy * (x[i] - cx);
    smin = fmin(smin, s[i]), smax = fmax(smax, s[i]);
  }
  double scale = fmax(smax, -smin);
  if (!(smin < 0 && smax > 0) || !(scale > 0)) return false;
  for (int i = 0; i < n; i++) s[i] /= scale;
  /* mean offset g(beta) = <s>, g' = <s^2> - <s>^2 >= 0 under the tilted weights */
  double beta = 0, lo = -600, hi = 600; /* |s| <= 1: exp stays finite */
  for (int it = 0; it < 100; it++) {
    double sw = 0, sws = 0, swss = 0;
    for (int i = 0; i < n; i++) {
      double e = w0[i] * exp(beta * s[i]);
      sw += e, sws += e * s[i], swss += e * s[i] * s[i];
    }
    double g = sws / sw, v = swss / sw - g * g;
    if (g > 0) hi = beta;
    else lo = beta;
    if (fabs(g) < 1e-15) break;
    double nb = v > 0 ? beta - g / v : 0.5 * (lo + hi);
    beta = (nb > lo && nb < hi) ? nb : 0.5 * (lo + hi);
  }
  double sw = 0;
  for (int i = 0; i < n; i++) sw += (w[i] = w0[i] * exp(beta * s[i]));
  for (int i = 0; i < n; i++) w[i] /= sw;
  /* exact correction: w (1 + a (s - g)) keeps the sum and zeroes the mean */
  double g = 0, v = 0;
  for (int i = 0; i < n; i++) g += w[i] * s[i];
  for (int i = 0; i < n; i++) v += w[i] * (s[i] - g) * (s[i] - g);
  if (v > 0) {
    double a = -g / v;
    for (int i = 0; i < n; i++) w[i] *= 1 + a * (s[i] - g);
  }
  for (int i = 0; i < n; i++)
    if (!(w[i] >= 0)) return false;
  return true;
}

int dx_breakage_lump(const double *px, const double *py, int n, const double *qx,
                     const double *qy, int m, double cx, double cy, double fx, double fy,
                     double h, double *lx, double *ly, double *lw) {
  double ax[DX_MAX_VERTS], ay[DX_MAX_VERTS], bx[DX_MAX_VERTS], by[DX_MAX_VERTS];
  int np = boundary_inside(px, py, n, qx, qy, m, ax, ay, bx, by);
  double f = hypot(fx, fy);
  if (!(f > 0)) return 0;
  double ux = fx / f, uy = fy / f;
  int nl = 0;
  double w0[DX_BREAK_MAX_LUMP];
  double total = 0;
  for (int r = 0; r < np; r++) total += hypot(bx[r] - ax[r], by[r] - ay[r]);
  /* pieces of at most h (a point load on a boundary edge goes to that
   * edge's two nodes, so finer pieces add cost, not resolution), at least
   * two per contact; at most DX_BREAK_MAX_LUMP points in all (a long
   * contact gets longer pieces) */
  double piece = fmax(h, total / (DX_BREAK_MAX_LUMP - np));
  for (int r = 0; r < np && total > 0; r++) {
    double len = hypot(bx[r] - ax[r], by[r] - ay[r]);
    int ns = (int)ceil(len / piece);
    if (np == 1 && ns < 2) ns = 2;
    if (ns < 1) ns = 1;
    for (int q = 0; q < ns && nl < DX_BREAK_MAX_LUMP; q++) {
      double t = (q + 0.5) / ns;
      lx[nl] = ax[r] + t * (bx[r] - ax[r]);
      ly[nl] = ay[r] + t * (by[r] - ay[r]);
      w0[nl++] = len / ns;
    }
  }
  if (nl >= 2 && tilt_weights(lx, ly, w0, nl, cx, cy, ux, uy, lw)) return nl;
  /* no boundary inside the neighbour (it lies inside this particle, or
   * rounding), or the line of action misses it: one point where the line
   * of action leaves the particle on the neighbour's side (-u: the force
   * on this particle points away from the neighbour) */
  double best = INFINITY, hx = 0, hy = 0, tol = 1e-9 * (fabs(px[0] - cx) + fabs(py[0] - cy));
  int hit = -1;
  for (int e = 0; e < n; e++) {
    /* c - t u = p_e + s e_e: t = -cross(r, e)/cross(u, e), s = cross(r, u)/cross(u, e),
     * r = p_e - c; the smallest t >= 0 is where the ray leaves P (c inside) */
    double ex = px[(e + 1) % n] - px[e], ey = py[(e + 1) % n] - py[e];
    double rx = px[e] - cx, ry = py[e] - cy, den = ux * ey - uy * ex;
    if (fabs(den) < 1e-300) continue;
    double t = -(rx * ey - ry * ex) / den, sp = (rx * uy - ry * ux) / den;
    if (sp < -1e-12 || sp > 1 + 1e-12 || t < -tol || t >= best) continue;
    best = t, hit = e;
    sp = fmin(1, fmax(0, sp));
    hx = px[e] + sp * ex, hy = py[e] + sp * ey;
  }
  if (hit < 0) return 0;
  lx[0] = hx, ly[0] = hy, lw[0] = 1;
  return 1;
}

/* Sets the body's loads from particle k's contacts: each contact's force
 * (on k) lumped onto k's boundary inside the neighbour (dx_breakage_lump),
 * in k's body frame at the pose of the narrow phase that found it.  A load
 * point on a crack (within h/20) is shared by both faces: half to each side
 * along the boundary (one point on the crack line would load one face only,
 * as the Heaviside sign there is arbitrary, and open the crack in shear). */
dx_status dx_breakage_set_loads(const dx_world *w, int32_t k, dx_xfem_body *b, int *nloads,
                                dx_error *err) {
  const dx_particles *p = &w->p;
  const dx_contacts *c = &w->c;
  double x0, y0, th;
  world_pose(w, k, &x0, &y0, &th);
  double cs = cos(th), sn = sin(th), size = 2 * p->radius[k];
  dx_xfem_body_clear_forces(b);
  *nloads = 0;
  double qx[DX_MAX_VERTS], qy[DX_MAX_VERTS];
  double lx[DX_BREAK_MAX_LUMP], ly[DX_BREAK_MAX_LUMP], lw[DX_BREAK_MAX_LUMP];
  for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
    int32_t m = w->inc_idx[q], o = c->i[m] == k ? c->j[m] : c->i[m];
    if (!(c->area[m] > 0)) continue;
    double sgn = c->j[m] == k ? 1.0 : -1.0;
    double fx = sgn * dx_contact_fx(c, (size_t)m), fy = sgn * dx_contact_fy(c, (size_t)m);
    double dx = c->px[m] - x0, dy = c->py[m] - y0;
    double bcx = cs * dx + sn * dy, bcy = -sn * dx + cs * dy;
    double lfx = cs * fx + sn * fy, lfy = -sn * fx + cs * fy;
    int32_t ob = p->vert_begin[o], on = p->vert_count[o];
    for (int v = 0; v < on; v++) {
      double ex = w->v.wx[ob + v] - x0, ey = w->v.wy[ob + v] - y0;
      qx[v] = cs * ex + sn * ey, qy[v] = -sn * ex + cs * ey;
    }
    int nl = dx_breakage_lump(b->px, b->py, b->npoly, qx, qy, on, bcx, bcy, lfx, lfy, b->opt.h,
                              lx, ly, lw);
    if (nl == 0) continue; /* zero force */
    for (int i = 0; i < nl; i++) {
      double nx, ny, off = 0.05 * b->opt.h;
      double px_ = lx[i], py_ = ly[i];
      if (near_crack(b, px_, py_, off, &nx, &ny)) {
        /* the boundary tangent at the point: the polygon edge it lies on */
        double tx = 0, ty = 0, bestd = INFINITY;
        for (int e = 0; e < b->npoly; e++) {
          int e1 = (e + 1) % b->npoly;
          double d = seg_dist(px_, py_, b->px[e], b->py[e], b->px[e1], b->py[e1]);
          if (d < bestd) {
            double l = hypot(b->px[e1] - b->px[e], b->py[e1] - b->py[e]);
            bestd = d, tx = (b->px[e1] - b->px[e]) / l, ty = (b->py[e1] - b->py[e]) / l;
          }
        }
        double tn = fmax(fabs(tx * nx + ty * ny), 0.1), del = off / tn;
        for (int side = -1; side <= 1; side += 2) {
          double sx = px_ + side * del * tx, sy = py_ + side * del * ty;
          if (dx_xfem_poly_dist(b, sx, sy) > 1e-7 * size) sx = px_, sy = py_;
          DX_CHECK(dx_xfem_body_point_load(b, sx, sy, 0.5 * lw[i] * lfx, 0.5 * lw[i] * lfy, err));
        }
      } else {
        DX_CHECK(dx_xfem_body_point_load(b, px_, py_, lw[i] * lfx, lw[i] * lfy, err));
      }
    }
    (*nloads)++;
  }
  return DX_OK;
}

/* Where the last increment of crack `ci` at `end` crosses another crack,
 * the tip stops there (two cracks meeting). */
static bool clip_at_crossing(dx_xfem_body *b, int ci, int end) {
  dx_xfem_crack *k = &b->cracks[ci];
  if (k->n < 2) return false;
  int a = end ? k->n - 1 : 0, a0 = end ? k->n - 2 : 1;
  double x0 = k->x[a0], y0 = k->y[a0], ux = k->x[a] - x0, uy = k->y[a] - y0;
  double best = 2;
  for (int c = 0; c < b->ncrack; c++) {
    if (c == ci) continue;
    const dx_xfem_crack *o = &b->cracks[c];
    for (int s = 0; s + 1 < o->n; s++) {
      double vx = o->x[s + 1] - o->x[s], vy = o->y[s + 1] - o->y[s];
      double den = ux * vy - uy * vx;
      if (fabs(den) < 1e-300) continue;
      double wx = o->x[s] - x0, wy = o->y[s] - y0;
      double t = (wx * vy - wy * vx) / den, u = (wx * uy - wy * ux) / den;
      if (t > 1e-9 && t <= 1 && u >= 0 && u <= 1 && t < best) best = t;
    }
  }
  if (best > 1) return false;
  k->x[a] = x0 + best * ux;
  k->y[a] = y0 + best * uy;
  k->tip[end] = false;
  b->enr_valid = false;
  return true;
}

/* A tip within max(h, R/2) of a loaded point is run straight to the
 * boundary: the compression under a contact arrests a LEFM tip, but the
 * particle is split (the Brazilian test's rule, engine/xfem/xfem_brazilian.c).
 * The loads lie on the boundary where a neighbour presses (not at the
 * overlap centroid inside), so the strip is measured from the surface: in
 * a disc squeezed by two walls the tip stops at K_I < 0 about 0.45 R from
 * the loaded face (test diametral_squeeze...). */
static void run_out_near_loads(dx_xfem_body *b, double R) {
  double lim = fmax(b->opt.h, 0.5 * R);
  for (int c = 0; c < b->ncrack; c++)
    for (int end = 0; end < 2; end++) {
      dx_xfem_crack *k = &b->cracks[c];
      if (!k->tip[end]) continue;
      int a = end ? k->n - 1 : 0;
      bool near = false;
      for (int i = 0; i < b->npl && !near; i++)
        near = hypot(k->x[a] - b->pl[i].x, k->y[a] - b->pl[i].y) < lim;
      if (!near) continue;
      dx_xfem_tipframe f = dx_xfem_tip_frame(b, c, end);
      double te = dx_xfem_poly_exit(b, f.x, f.y, f.x + 4 * R * f.c, f.y + 4 * R * f.s);
      if (te > 1) continue;
      k->x[a] = f.x + te * 4 * R * f.c;
      k->y[a] = f.y + te * 4 * R * f.s;
      k->tip[end] = false;
      b->enr_valid = false;
    }
}

static dx_status solve(dx_xfem_worker *wk, dx_xfem_body *b, job *j, dx_error *err) {
  long nf = b->n_factor;
  DX_CHECK(dx_xfem_solve(wk, b, err));
  j->solves++;
  j->factors += (int)(b->n_factor - nf);
  return DX_OK;
}

static dx_status check_one(const dx_world *w, dx_xfem_body *b, dx_xfem_worker *wk, job *j,
                           dx_error *err) {
  int32_t k = j->k;
  if (dx_breakage_through_chord(b, j->p0, j->p1)) {
    j->through = true;
    return DX_OK;
  }
  DX_CHECK(dx_breakage_set_loads(w, k, b, &j->nloads, err));
  /* screen: no loaded contact means zero load, hence zero stress and no
   * criterion met (linear elasticity): exact, not an approximation */
  if (j->nloads == 0) {
    j->screened = true;
    return DX_OK;
  }
  j->checked = true;
  DX_CHECK(solve(wk, b, j, err));
  double h = b->opt.h, R = w->p.radius[k];
  if (b->ncrack < DX_BREAK_MAX_CRACKS) {
    dx_xfem_hb_point hp;
    /* the elements under a load carry its discretized concentration:
     * initiation is looked for beyond max(1.5 h, 0.4 R) of the load points
     * and of existing cracks.  With the loads on the boundary a fine mesh
     * no longer needs it (test boundary_contact_loads_give_the_brazilian_
     * centre_stress: the worst point is the centre with or without it), but
     * the assembly's coarse meshes do: with 0.5 h instead, the small BE
     * scene cracks 67.5 % and breaks 51.5 % of its particles in 2 % RLD
     * (33.0 % and 17.0 % with it; docs/breakage.md) */
    DX_CHECK(dx_xfem_hb_worst(b, fmax(1.5 * h, 0.4 * R), &hp, err));
    if (hp.elem >= 0 && hp.ratio >= 1) {
      /* a one-element crack that cannot fit (a thin fragment: both ends
       * outside) is refused by the solver; the particle is then too thin to
       * hold a crack at this mesh size, and no crack starts */
      dx_status st = dx_xfem_initiate(b, &hp, err);
      if (st == DX_OK) j->inits++;
      else if (st != DX_ERR_GEOMETRY) return st;
    }
  }
  int max_steps = (int)ceil(4 * R / (b->opt.growth * h)) + 4;
  dx_xfem_tip tips[MAX_TIPS];
  for (int step = 0; step < max_steps && dx_xfem_tip_count(b) > 0; step++) {
    DX_CHECK(solve(wk, b, j, err));
    int nt = dx_xfem_sif(b, tips, MAX_TIPS);
    int grown = 0;
    DX_CHECK(dx_xfem_grow(b, tips, nt, 1.0, &grown, err));
    if (!grown) break;
    j->growths += grown;
    for (int i = 0; i < nt; i++)
      if (tips[i].K_eq >= b->mat.K_IC && clip_at_crossing(b, tips[i].crack, tips[i].end))
        j->junctions++;
    run_out_near_loads(b, R);
    if (dx_breakage_through_chord(b, j->p0, j->p1)) {
      j->through = true;
      break;
    }
  }
  return DX_OK;
}


/* ---- secondary cracks carried into the fragments --------------------------- */

/* True when crack c has an end at p (the chord's ends are copies of crack
 * ends, so such a crack is part of the path the split follows). */
static bool crack_ends_at(const dx_xfem_crack *c, const double p[2], double tol) {
  return hypot(c->x[0] - p[0], c->y[0] - p[1]) <= tol ||
         hypot(c->x[c->n - 1] - p[0], c->y[c->n - 1] - p[1]) <= tol;
}

/* One run of a carried crack (parent frame) into fragment body fb. */
static dx_status add_piece(dx_xfem_body *fb, double *xs, double *ys, int n, double cx, double cy,
                           double minlen, int *added, dx_error *err) {
  double len = 0;
  for (int r = 0; r + 1 < n; r++) len += hypot(xs[r + 1] - xs[r], ys[r + 1] - ys[r]);
  if (n < 2 || !(len > minlen) || fb->ncrack >= DX_BREAK_MAX_CRACKS) return DX_OK;
  /* a crossing next to a vertex would leave a segment too short for the
   * solver: such points merge */
  int m = 0;
  for (int r = 0; r < n; r++) {
    if (m && hypot(xs[r] - cx - xs[m - 1], ys[r] - cy - ys[m - 1]) <= 1e-3 * minlen) {
      if (r == n - 1) xs[m - 1] = xs[r] - cx, ys[m - 1] = ys[r] - cy; /* keep the cut end */
      continue;
    }
    xs[m] = xs[r] - cx, ys[m] = ys[r] - cy;
    m++;
  }
  if (m < 2) return DX_OK;
  /* the piece was a valid crack of the parent; a geometry refusal here
   * (an interior vertex within rounding of the chord) only drops the piece */
  dx_status st = dx_xfem_body_add_crack(fb, xs, ys, m, err);
  if (st == DX_ERR_GEOMETRY) return DX_OK;
  DX_CHECK(st);
  (*added)++;
  return DX_OK;
}

/* Adds to fragment body fb (centroid (cx, cy) in the parent's body frame)
 * the parts of the parent's crack ck on the fragment's side of the chord
 * line a-b (side: +1 left of a->b).  Each run of the polyline that stays on
 * that side becomes one crack; an end cut by the chord lies on the
 * fragment's boundary and is no tip.  Pieces shorter than a tenth of an
 * element are dropped (they cannot be enriched).  *added counts cracks. */
static dx_status carry_crack(dx_xfem_body *fb, double cx, double cy, const dx_xfem_crack *ck,
                             const double a[2], const double b[2], double side, int *added,
                             dx_error *err) {
  double ex = b[0] - a[0], ey = b[1] - a[1];
  /* a run holds at most every vertex plus two crossings */
  double *xs = malloc(2 * ((size_t)ck->n + 2) * sizeof *xs), *ys = xs + ck->n + 2;
  if (!xs) return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory (carried crack)");
  dx_status st = DX_OK;
  int n = 0;
  double minlen = 0.1 * fb->opt.h;
  for (int q = 0; q < ck->n; q++) {
    double d = side * (ex * (ck->y[q] - a[1]) - ey * (ck->x[q] - a[0]));
    double dprev = q ? side * (ex * (ck->y[q - 1] - a[1]) - ey * (ck->x[q - 1] - a[0])) : d;
    bool in = d > 0, was_in = dprev > 0;
    if (q && in != was_in) {
      /* the segment crosses the chord line: its crossing ends or starts a run */
      double t = dprev / (dprev - d);
      double ix = ck->x[q - 1] + t * (ck->x[q] - ck->x[q - 1]);
      double iy = ck->y[q - 1] + t * (ck->y[q] - ck->y[q - 1]);
      xs[n] = ix, ys[n] = iy, n++;
      if (was_in) {
        double len = 0;
        for (int r = 0; r + 1 < n; r++) len += hypot(xs[r + 1] - xs[r], ys[r + 1] - ys[r]);
        st = add_piece(fb, xs, ys, n, cx, cy, minlen, added, err);
        if (st != DX_OK) break;
        n = 0;
      }
    }
    if (in) xs[n] = ck->x[q], ys[n] = ck->y[q], n++;
  }
  if (st == DX_OK) st = add_piece(fb, xs, ys, n, cx, cy, minlen, added, err);
  free(xs);
  return st;
}

/* ---- the split -------------------------------------------------------------- */

typedef struct totals { double m, px, py, L; } totals;

/* Refusal beyond the split geometry: a fragment that would sit deeper in
 * one of the parent's neighbours than DX_BREAK_MAX_DEPTH of its own size.
 * The parent's overlap stays where it was, so a small fragment cut off at a
 * contact can lie almost wholly inside the neighbour; the contact law then
 * launches it (its energy, about kn depth^2 / 2, goes into a small mass):
 * with depth comparable to its size it moves farther than its size in one
 * step, the instability the run driver stops on. */
#define DX_SPLIT_OVERLAP ((dx_split_result)100)
static bool too_deep(const dx_world *w, int32_t k, const double *ax, const double *ay, int na,
                     const double *bx, const double *by, int nb) {
  const dx_particles *p = &w->p;
  double cs = cos(p->theta[k]), sn = sin(p->theta[k]);
  double fx[2 * DX_MAX_VERTS], fy[2 * DX_MAX_VERTS];
  for (int f = 0; f < 2; f++) {
    const double *x = f ? bx : ax, *y = f ? by : ay;
    int n = f ? nb : na;
    double area, cx, cy, J;
    dx_polygon_props(x, y, n, &area, &cx, &cy, &J);
    double lim = DX_BREAK_MAX_DEPTH * eq_diameter(area);
    for (int q = 0; q < n; q++) {
      fx[q] = p->x[k] + cs * x[q] - sn * y[q];
      fy[q] = p->y[k] + sn * x[q] + cs * y[q];
    }
    for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
      /* every candidate, whatever its stored area: a split earlier in the
       * same stage rebuilt the contact list, which zeroes the stored areas
       * and forces until the next narrow phase (the overlap is computed here) */
      int32_t m = w->inc_idx[q], o = w->c.i[m] == k ? w->c.j[m] : w->c.i[m];
      int32_t ob = p->vert_begin[o], on = p->vert_count[o];
      for (int v = 0; v < on; v++) fx[n + v] = w->v.wx[ob + v], fy[n + v] = w->v.wy[ob + v];
      int32_t beg[2] = {0, n}, cnt[2] = {n, on}, i0 = 0, j0 = 1;
      dx_polys polys = {fx, fy, beg, cnt};
      double A = 0, ocx, ocy, L = 0, onx, ony;
      dx_overlap ov = {&A, &ocx, &ocy, NULL, NULL, NULL, NULL, &L, &onx, &ony};
      dx_narrow_ref(&polys, &i0, &j0, 1, &ov);
      if (A > 0 && L > 0 && A / L > lim) return true;
    }
  }
  return false;
}

static void add_totals(totals *t, double m, double I, double x, double y, double vx, double vy,
                       double om) {
  t->m += m;
  t->px += m * vx;
  t->py += m * vy;
  t->L += m * (x * vy - y * vx) + I * om;
}

dx_status dx_breakage_split(dx_breakage_state *s, dx_world *w, int32_t k, const double p0[2], const double p1[2],
                            bool *done, dx_error *err) {
  *done = false;
  if (!s) return dx_error_set(err, DX_ERR_INTERNAL, "breakage split without breakage state");
  dx_particles *p = &w->p;
  int32_t vb = p->vert_begin[k], n = p->vert_count[k];
  double ax[DX_MAX_VERTS], ay[DX_MAX_VERTS], bx[DX_MAX_VERTS], by[DX_MAX_VERTS];
  int na, nb;
  dx_split_result r = dx_split_polygon(w->v.lx + vb, w->v.ly + vb, n, p0, p1, DX_BREAK_MIN_FRACTION,
                                       ax, ay, &na, bx, by, &nb);
  if (r == DX_SPLIT_OK && too_deep(w, k, ax, ay, na, bx, by, nb)) r = DX_SPLIT_OVERLAP;
  /* An absolute floor besides the relative one: no fragment smaller than
   * half of breakage.min_size.  Without it a sliver of a small particle
   * sets dt (it follows the lightest particle) and the run slows by orders
   * of magnitude; the paper gives no minimum, so it is a scene key. */
  if (r == DX_SPLIT_OK && w->scene->breakage.min_size > 0 &&
      (frag_diameter(ax, ay, na) < 0.5 * w->scene->breakage.min_size ||
       frag_diameter(bx, by, nb) < 0.5 * w->scene->breakage.min_size))
    r = DX_SPLIT_SLIVER;
  if (r != DX_SPLIT_OK) {
    /* refused: the particle keeps its through crack but is checked no
     * more (its body would have a loose piece); counted once */
    s->ctr.refused++;
    p->flags[k] &= ~(uint32_t)DX_PF_BREAKABLE;
    p->flags[k] |= DX_PF_CRACKED;
    return DX_OK;
  }
  const dx_scene *sc = w->scene;
  const dx_material *mat = &sc->materials[p->material[k]];
  const double th = p->theta[k], cs = cos(th), sn = sin(th);
  const double x = p->x[k], y = p->y[k], vx = p->vx[k], vy = p->vy[k], om = p->omega[k];
  const double M = p->mass[k], I = p->inertia[k];
  const int32_t pid = p->id[k], root = s->root[k], material = p->material[k];
  const double dxr = x - w->x_ref[k], dyr = y - w->y_ref[k], dthr = th - w->th_ref[k];
  totals before = {0}, after = {0};
  add_totals(&before, M, I, x, y, vx, vy, om);

  /* fragment b: appended (dx_world_add_polygon takes the body-frame
   * polygon, so its local vertices are b minus its centroid) */
  DX_CHECK(dx_world_reserve(w, p->count + 1, w->v.count + (size_t)(na + nb), 0, err));
  int32_t kb;
  DX_CHECK(dx_world_add_polygon(w, bx, by, nb, mat, material, DX_PF_FRAGMENT, sc->thickness, &kb,
                                err));
  DX_CHECK(grow_refs(w, p->count, err));
  DX_CHECK(grow_bytes((void **)&s->root, &s->root_cap, p->count + 1, sizeof *s->root, err));

  /* fragment a: in the parent's slot (its vertex block reused when it
   * fits, else a new block at the end) */
  double area_a, cax, cay, polar_a;
  dx_polygon_props(ax, ay, na, &area_a, &cax, &cay, &polar_a);
  if (na > p->vert_count[k]) {
    p->vert_begin[k] = (int32_t)w->v.count;
    w->v.count += (size_t)na;
  }
  p->vert_count[k] = na;
  for (int q = 0; q < na; q++) {
    w->v.lx[p->vert_begin[k] + q] = ax[q] - cax;
    w->v.ly[p->vert_begin[k] + q] = ay[q] - cay;
  }
  p->area[k] = area_a;
  p->mass[k] = mat->density * area_a * sc->thickness;
  p->inertia[k] = mat->density * polar_a * sc->thickness;
  p->inv_mass[k] = 1.0 / p->mass[k];
  p->inv_inertia[k] = 1.0 / p->inertia[k];
  p->radius[k] = dx_polygon_radius(w->v.lx + p->vert_begin[k], w->v.ly + p->vert_begin[k], na, 0, 0);
  double cbx = p->x[kb], cby = p->y[kb]; /* body-frame centroid of b (add_polygon) */

  /* poses and the rigid velocity field of the parent: v + omega x r */
  int32_t frag[2] = {k, kb};
  double cfx[2] = {cax, cbx}, cfy[2] = {cay, cby};
  for (int f = 0; f < 2; f++) {
    int32_t q = frag[f];
    double rx = cs * cfx[f] - sn * cfy[f], ry = sn * cfx[f] + cs * cfy[f];
    p->x[q] = x + rx;
    p->y[q] = y + ry;
    p->theta[q] = th;
    p->vx[q] = vx - om * ry;
    p->vy[q] = vy + om * rx;
    p->omega[q] = om;
    p->fx[q] = p->fy[q] = p->torque[q] = 0;
    p->id[q] = s->next_id++;
    p->parent[q] = pid;
    p->group[q] = 0;
    p->material[q] = material;
    bool breakable = eq_diameter(p->area[q]) > sc->breakage.min_size;
    p->flags[q] = DX_PF_FRAGMENT | (breakable ? DX_PF_BREAKABLE : 0u);
    s->root[q] = root;
    w->x_ref[q] = p->x[q] - dxr;
    w->y_ref[q] = p->y[q] - dyr;
    w->th_ref[q] = th - dthr;
    for (int32_t v = p->vert_begin[q]; v < p->vert_begin[q] + p->vert_count[q]; v++) {
      w->v.wx[v] = p->x[q] + cs * w->v.lx[v] - sn * w->v.ly[v];
      w->v.wy[v] = p->y[q] + sn * w->v.lx[v] + cs * w->v.ly[v];
    }
    add_totals(&after, p->mass[q], p->inertia[q], p->x[q], p->y[q], p->vx[q], p->vy[q], om);
  }
  /* the crack the split follows is spent; the parent's other cracks are
   * carried into the fragments they lie in (clipped at the chord), so a
   * fragment keeps its damage.  Fragments large enough get their own
   * body; the parent's body goes once its cracks are copied. */
  int32_t slot = p->crack[k];
  dx_xfem_body *old = slot >= 0 ? s->body[slot] : NULL;
  if (slot >= 0) s->body[slot] = NULL;
  p->crack[k] = p->crack[kb] = -1;
  /* the fragments' shared chord edge, as dx_split_polygon placed it:
   * a runs p0' .. p1', b runs p1' .. p0' */
  const double ca[2] = {ax[0], ay[0]}, cb[2] = {ax[na - 1], ay[na - 1]};
  double ptol = 1e-9 * 2 * p->radius[k] + 1e-300;
  dx_status st = DX_OK;
  for (int f = 0; f < 2 && st == DX_OK; f++) {
    int32_t q = frag[f];
    if (!(p->flags[q] & DX_PF_BREAKABLE)) continue;
    if (f == 0 && slot >= 0) p->crack[q] = slot;
    else if ((st = new_slot(s, &p->crack[q], err)) != DX_OK) break;
    dx_xfem_body **fb = &s->body[p->crack[q]];
    if ((st = make_body(w, q, fb, err)) != DX_OK) break;
    int added = 0;
    for (int c = 0; old && c < old->ncrack && st == DX_OK; c++) {
      const dx_xfem_crack *ck = &old->cracks[c];
      if (crack_ends_at(ck, p0, ptol) || crack_ends_at(ck, p1, ptol)) continue;
      /* a flaw just initiated (not grown past its first element) is not
       * carried: it says only that the parent's stress met Hoek-Brown there,
       * which the fragment's own check finds again if its stress does; a
       * one-element crack of the parent's mesh is several elements of a
       * smaller fragment's and would run through it at once */
      double clen = 0;
      for (int v = 0; v + 1 < ck->n; v++)
        clen += hypot(ck->x[v + 1] - ck->x[v], ck->y[v + 1] - ck->y[v]);
      if (clen <= 1.5 * old->opt.h) continue;
      /* fragment a lies left of p1'->p0' (its closing edge), b left of p0'->p1' */
      st = carry_crack(*fb, cfx[f], cfy[f], ck, ca, cb, f == 0 ? -1.0 : 1.0, &added, err);
    }
    if (added) p->flags[q] |= DX_PF_CRACKED;
    s->ctr.carried += added;
  }
  dx_xfem_body_destroy(old);
  if (st != DX_OK) {
    dx_error_prefix(err, "split of particle %d", pid);
    return st;
  }
  s->orig_broken[root] = 1;
  s->orig_cracked[root] = 1;
  s->ctr.breaks++;
  s->ctr.fragments += 2;

  /* bookkeeping audit: relative to the natural scales of each quantity */
  double vs = fabs(vx) + fabs(vy) + fabs(om) * p->radius[k] + 1e-300;
  double Ls = M * (fabs(x) + fabs(y)) * vs + I * fabs(om) + 1e-300;
  double e = fmax(fabs(after.m - before.m) / M,
                  fmax(hypot(after.px - before.px, after.py - before.py) / (M * vs),
                       fabs(after.L - before.L) / Ls));
  if (e > s->ctr.max_conservation_error) s->ctr.max_conservation_error = e;

  /* the parent's tangential history is not the fragments': start afresh */
  for (size_t c = 0; c < w->c.count; c++)
    if (w->c.i[c] == k || w->c.j[c] == k) w->c.ft[c] = 0, w->c.age[c] = 0;
  DX_CHECK(dx_contacts_rebuild(w, err));
  dx_world_update_dt(w);
  *done = true;
  return DX_OK;
}

/* ---- forces after a break ---------------------------------------------------- */

/* The contact rebuild of a split zeroes every contact force, and the world
 * vertices of the other particles still hold the poses from before this
 * step's integration; whatever reads forces between this stage and the
 * next narrow phase (series rows, the stress tensor, a checkpoint) would
 * see a world without contact forces.  So: vertices, overlaps, forces and
 * resultants for the current poses, as the next step's first stages will
 * compute them.  The tangential history and contact ages are put back, so
 * the next step starts from exactly the state it would have without this
 * (the trajectory does not change; only what is read in between does). */
static dx_status refresh_forces(dx_breakage_state *s, dx_world *w, dx_error *err) {
  const size_t nc = w->c.count;
  double *ft = malloc((nc + 1) * sizeof *ft);
  int32_t *age = malloc((nc + 1) * sizeof *age);
  if (!ft || !age) {
    free(ft), free(age);
    return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory (%zu contacts)", nc);
  }
  if (nc) memcpy(ft, w->c.ft, nc * sizeof *ft), memcpy(age, w->c.age, nc * sizeof *age);
  const int ref = w->use_ref;
  (ref ? dx_transform_ref : dx_transform_fast)(&w->p, &w->v);
  dx_polys polys = {w->v.wx, w->v.wy, w->p.vert_begin, w->p.vert_count};
  (ref ? dx_narrow_ref : dx_narrow_fast)(&polys, w->c.i, w->c.j, nc, &w->ov);
  dx_contact_params cp = {w->scene->law, w->dt, w->c_kn, w->c_ks, w->c_mu, w->c_cn};
  (ref ? dx_forces_ref : dx_forces_fast)(&w->p, &w->ov, &cp, &w->c);
  dx_incidence inc = {w->inc_off, w->inc_idx};
  (ref ? dx_reduce_ref : dx_reduce_fast)(&w->p, &w->c, &inc);
  if (w->has_gravity)
    for (size_t k = 0; k < w->p.count; k++)
      if (!(w->p.flags[k] & DX_PF_KINEMATIC)) {
        w->p.fx[k] += w->p.mass[k] * w->gravity[0];
        w->p.fy[k] += w->p.mass[k] * w->gravity[1];
      }
  if (nc) memcpy(w->c.ft, ft, nc * sizeof *ft), memcpy(w->c.age, age, nc * sizeof *age);
  free(ft), free(age);
  s->ctr.force_refreshes++;
  return DX_OK;
}

/* ---- the stage ------------------------------------------------------------- */

dx_status dx_breakage_stage(dx_breakage_state *s, dx_world *w, dx_error *err) {
  if (!s) return DX_OK;
  dx_particles *p = &w->p;
  size_t nj = 0;
  for (size_t k = 0; k < p->count; k++)
    if ((p->flags[k] & DX_PF_BREAKABLE) && !(p->flags[k] & DX_PF_KINEMATIC)) nj++;
  if (!nj) return DX_OK;
  DX_CHECK(grow_bytes((void **)&s->jobs, &s->jobs_cap, nj, sizeof *s->jobs, err));
  nj = 0;
  for (size_t k = 0; k < p->count; k++) {
    if (!(p->flags[k] & DX_PF_BREAKABLE) || (p->flags[k] & DX_PF_KINEMATIC)) continue;
    if (p->crack[k] < 0) DX_CHECK(new_slot(s, &p->crack[k], err)); /* body made in the loop */
    memset(&s->jobs[nj], 0, sizeof s->jobs[nj]);
    s->jobs[nj++].k = (int32_t)k;
  }
  const dx_world *cw = w;
  job *jobs = s->jobs;
#pragma omp parallel for schedule(dynamic, 1) num_threads(s->nworkers)
  for (size_t q = 0; q < nj; q++) {
    job *j = &jobs[q];
    dx_xfem_body **b = &s->body[cw->p.crack[j->k]];
    j->st = DX_OK;
    if (!*b) j->st = make_body(cw, j->k, b, &j->err);
    if (j->st == DX_OK) j->st = check_one(cw, *b, s->workers[omp_get_thread_num()], j, &j->err);
  }
  /* serially, in particle order */
  for (size_t q = 0; q < nj; q++) {
    job *j = &jobs[q];
    if (j->st != DX_OK) {
      if (err) *err = j->err;
      dx_error_prefix(err, "fracture check of particle %d at step %lld", p->id[j->k],
                      (long long)w->step);
      return j->st;
    }
    s->ctr.checks += j->checked;
    s->ctr.screened += j->screened;
    s->ctr.solves += j->solves;
    s->ctr.factorizations += j->factors;
    s->ctr.initiations += j->inits;
    s->ctr.growths += j->growths;
    s->ctr.junctions += j->junctions;
    if (j->nloads > s->ctr.max_loads) s->ctr.max_loads = j->nloads;
    const dx_xfem_body *b = s->body[p->crack[j->k]];
    if (b->ncrack > 0) {
      p->flags[j->k] |= DX_PF_CRACKED;
      s->orig_cracked[s->root[j->k]] = 1;
    }
  }
  /* splits last: they append particles and move p->crack slots, which the
   * loop above no longer needs; job indices below count are untouched */
  bool broke = false, any = false;
  for (size_t q = 0; q < nj; q++) any |= jobs[q].through;
  /* the world vertices still hold the poses from before this step's
   * integration: the overlap test of a split (too_deep) needs the current
   * ones (the next step's transform computes the same) */
  if (any) (w->use_ref ? dx_transform_ref : dx_transform_fast)(&w->p, &w->v);
  for (size_t q = 0; q < nj; q++) {
    if (!jobs[q].through) continue;
    bool done;
    DX_CHECK(dx_breakage_split(s, w, jobs[q].k, jobs[q].p0, jobs[q].p1, &done, err));
    broke |= done;
  }
  if (broke) DX_CHECK(refresh_forces(s, w, err));
  return DX_OK;
}

/* ---- queries ---------------------------------------------------------------- */

void dx_breakage_stats(const dx_breakage_state *s, const dx_world *w, double *cracked_pct,
                       double *broken_pct, int64_t *n_fragments) {
  double cr = 0, br = 0;
  int64_t nf = 0;
  if (s && s->ctr.n_original > 0) {
    for (size_t r = 0; r < s->norig; r++) cr += s->orig_cracked[r], br += s->orig_broken[r];
    cr *= 100.0 / (double)s->ctr.n_original;
    br *= 100.0 / (double)s->ctr.n_original;
    for (size_t k = 0; k < w->p.count; k++) nf += (w->p.flags[k] & DX_PF_FRAGMENT) != 0;
  }
  if (cracked_pct) *cracked_pct = cr;
  if (broken_pct) *broken_pct = br;
  if (n_fragments) *n_fragments = nf;
}

void dx_crack_lines_free(dx_crack_lines *l) {
  if (!l) return;
  free(l->offset);
  free(l->particle);
  free(l->x);
  free(l->y);
  memset(l, 0, sizeof *l);
}

dx_status dx_breakage_crack_lines(const dx_breakage_state *s, const dx_world *w, dx_crack_lines *out,
                                  dx_error *err) {
  memset(out, 0, sizeof *out);
  if (!s) return DX_OK;
  const dx_particles *p = &w->p;
  size_t nl = 0, np = 0;
  for (size_t k = 0; k < p->count; k++) {
    const dx_xfem_body *b = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    for (int c = 0; b && c < b->ncrack; c++) nl++, np += (size_t)b->cracks[c].n;
  }
  out->offset = malloc((nl + 1) * sizeof *out->offset);
  out->particle = malloc((nl + 1) * sizeof *out->particle);
  out->x = malloc((np + 1) * sizeof *out->x);
  out->y = malloc((np + 1) * sizeof *out->y);
  if (!out->offset || !out->particle || !out->x || !out->y) {
    dx_crack_lines_free(out);
    return dx_error_set(err, DX_ERR_NOMEM, "crack lines: out of memory (%zu points)", np);
  }
  out->offset[0] = 0;
  for (size_t k = 0; k < p->count; k++) {
    const dx_xfem_body *b = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    double cs = cos(p->theta[k]), sn = sin(p->theta[k]);
    for (int c = 0; b && c < b->ncrack; c++) {
      const dx_xfem_crack *ck = &b->cracks[c];
      for (int q = 0; q < ck->n; q++) {
        out->x[out->npoints] = p->x[k] + cs * ck->x[q] - sn * ck->y[q];
        out->y[out->npoints++] = p->y[k] + sn * ck->x[q] + cs * ck->y[q];
      }
      out->particle[out->nlines++] = p->id[k];
      out->offset[out->nlines] = out->npoints;
    }
  }
  return DX_OK;
}

/* ---- checkpoint state ----------------------------------------------------------
 *
 * Layout (host byte order, like the rest of the checkpoint), version 1:
 *   u32 version, u32 reserved; i64 next_id, known;
 *   13 x i64 counters (n_original .. force_refreshes, max_loads), f64 worst error;
 *   u64 norig, u8 orig_cracked[norig], u8 orig_broken[norig];
 *   u64 nroot, i32 root[nroot]; u64 nbody (slots);
 *   u64 nrec, then per body with cracks: i32 particle, i32 slot, i32 ncrack,
 *   i32 reserved; per crack i32 n, u8 tip0, u8 tip1, u16 reserved,
 *   f64 x[n], f64 y[n] (body frame).
 * Intact bodies are not written: the stage makes them again on the next
 * check (a body is a function of its particle's polygon and its cracks). */

#define BK_SAVE_VERSION 1u
#define BK_MAX_CRACK_POINTS 10000 /* the placeholder below spans 2e-6 x this of the size */

typedef struct wbuf { unsigned char *p; size_t n, cap; } wbuf;

static void wput(wbuf *b, const void *data, size_t n) {
  if (b->p && b->n + n <= b->cap) memcpy(b->p + b->n, data, n);
  b->n += n;
}

static void counters_io(dx_breakage_counters *c, int64_t v[14], double *worst, bool out) {
  int64_t *f[13] = {&c->n_original, &c->checks, &c->screened, &c->solves, &c->factorizations,
                    &c->initiations, &c->growths, &c->junctions, &c->breaks, &c->fragments,
                    &c->refused, &c->carried, &c->force_refreshes};
  for (int k = 0; k < 13; k++) {
    if (out) v[k] = *f[k];
    else *f[k] = v[k];
  }
  if (out) v[13] = c->max_loads, *worst = c->max_conservation_error;
  else c->max_loads = (int)v[13], c->max_conservation_error = *worst;
}

size_t dx_breakage_save(const dx_breakage_state *s, const dx_world *w, void *buf, size_t cap) {
  if (!s) return 0;
  const dx_particles *p = &w->p;
  wbuf b = {buf, 0, buf ? cap : 0};
  uint32_t ver[2] = {BK_SAVE_VERSION, 0};
  wput(&b, ver, sizeof ver);
  int64_t ids[2] = {s->next_id, (int64_t)s->known};
  wput(&b, ids, sizeof ids);
  dx_breakage_counters c = s->ctr;
  int64_t cv[14];
  double worst;
  counters_io(&c, cv, &worst, true);
  wput(&b, cv, sizeof cv);
  wput(&b, &worst, sizeof worst);
  uint64_t u = s->norig;
  wput(&b, &u, 8);
  wput(&b, s->orig_cracked, s->norig);
  wput(&b, s->orig_broken, s->norig);
  u = p->count;
  wput(&b, &u, 8);
  wput(&b, s->root, p->count * sizeof *s->root);
  u = s->nbody;
  wput(&b, &u, 8);
  uint64_t nrec = 0;
  for (size_t k = 0; k < p->count; k++) {
    const dx_xfem_body *bd = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    nrec += bd && bd->ncrack > 0;
  }
  wput(&b, &nrec, 8);
  for (size_t k = 0; k < p->count; k++) {
    const dx_xfem_body *bd = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    if (!bd || bd->ncrack == 0) continue;
    int32_t rec[4] = {(int32_t)k, p->crack[k], bd->ncrack, 0};
    wput(&b, rec, sizeof rec);
    for (int q = 0; q < bd->ncrack; q++) {
      const dx_xfem_crack *ck = &bd->cracks[q];
      int32_t n = ck->n;
      uint8_t t[4] = {ck->tip[0], ck->tip[1], 0, 0};
      wput(&b, &n, 4);
      wput(&b, t, 4);
      wput(&b, ck->x, (size_t)n * sizeof(double));
      wput(&b, ck->y, (size_t)n * sizeof(double));
    }
  }
  return b.n;
}

typedef struct rbuf { const unsigned char *p; size_t n, at; bool bad; } rbuf;

static const void *rtake(rbuf *r, uint64_t bytes) {
  if (r->bad || bytes > r->n - r->at) {
    r->bad = true;
    return NULL;
  }
  const void *q = r->p + r->at;
  r->at += (size_t)bytes;
  return q;
}

static void rget(rbuf *r, void *dst, size_t bytes) {
  const void *q = rtake(r, bytes);
  if (q) memcpy(dst, q, bytes);
  else memset(dst, 0, bytes);
}

/* One pass over a saved state: checks everything against the particle
 * count np and the particles' body slots (crack[], as in the checkpoint),
 * and when w is given, rebuilds the state into it. */
static dx_status parse_state(const unsigned char *data, size_t len, size_t np,
                             const int32_t *crack, dx_breakage_state *s, dx_world *w, dx_error *err) {
  rbuf r = {data, len, 0, false};
  uint32_t ver[2];
  rget(&r, ver, sizeof ver);
  if (r.bad) return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: truncated header");
  if (ver[0] != BK_SAVE_VERSION)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "crack state: version %u, this build reads version %u", ver[0],
                        BK_SAVE_VERSION);
  int64_t ids[2], cv[14];
  double worst;
  rget(&r, ids, sizeof ids);
  rget(&r, cv, sizeof cv);
  rget(&r, &worst, sizeof worst);
  uint64_t norig = 0, nroot = 0, nbody = 0, nrec = 0;
  rget(&r, &norig, 8);
  const uint8_t *oc = rtake(&r, norig), *ob = rtake(&r, norig);
  rget(&r, &nroot, 8);
  const unsigned char *rootp = nroot <= len / 4 ? rtake(&r, nroot * 4) : (r.bad = true, NULL);
  rget(&r, &nbody, 8);
  rget(&r, &nrec, 8);
  if (r.bad) return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: truncated");
  if (nroot != np)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "crack state: %llu particles, the checkpoint has %zu",
                        (unsigned long long)nroot, np);
  /* norig and nbody are capacities (grown geometrically) */
  if (norig > 4 * (uint64_t)np + 64 || nbody > (uint64_t)INT32_MAX || nrec > np || ids[1] < 0 ||
      (uint64_t)ids[1] > np)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: counts out of range");
  for (size_t k = 0; k < np; k++) {
    int32_t rt;
    memcpy(&rt, rootp + 4 * k, 4);
    if (rt < -1 || (rt >= 0 && (uint64_t)rt >= norig))
      return dx_error_set(err, DX_ERR_CHECKPOINT,
                          "crack state: particle %zu names original %d of %llu", k, rt,
                          (unsigned long long)norig);
    if (crack[k] < -1 || (crack[k] >= 0 && (uint64_t)crack[k] >= nbody))
      return dx_error_set(err, DX_ERR_CHECKPOINT,
                          "crack state: particle %zu has body slot %d of %llu", k, crack[k],
                          (unsigned long long)nbody);
  }
  if (s) {
    /* the new state replaces the old one entirely */
    for (size_t q = 0; q < s->nbody; q++) dx_xfem_body_destroy(s->body[q]);
    s->nbody = 0;
    DX_CHECK(grow_bytes((void **)&s->body, &s->body_cap, (size_t)nbody + 1, sizeof *s->body, err));
    memset(s->body, 0, s->body_cap * sizeof *s->body);
    s->nbody = (size_t)nbody;
    DX_CHECK(grow_bytes((void **)&s->root, &s->root_cap, np + 1, sizeof *s->root, err));
    memcpy(s->root, rootp, np * 4);
    free(s->orig_cracked), free(s->orig_broken);
    s->orig_cracked = calloc(norig + 1, 1);
    s->orig_broken = calloc(norig + 1, 1);
    if (!s->orig_cracked || !s->orig_broken)
      return dx_error_set(err, DX_ERR_NOMEM, "crack state: out of memory");
    memcpy(s->orig_cracked, oc, norig), memcpy(s->orig_broken, ob, norig);
    s->norig = (size_t)norig;
    s->next_id = (int32_t)ids[0];
    s->known = (size_t)ids[1];
    counters_io(&s->ctr, cv, &worst, false);
  }
  for (uint64_t q = 0; q < nrec; q++) {
    int32_t rec[4];
    rget(&r, rec, sizeof rec);
    if (r.bad) return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: truncated at body %llu", (unsigned long long)q);
    int32_t k = rec[0], slot = rec[1], ncrack = rec[2];
    if (k < 0 || (size_t)k >= np || slot < 0 || crack[k] != slot || ncrack < 1 || ncrack > 64)
      return dx_error_set(err, DX_ERR_CHECKPOINT,
                          "crack state: body %llu (particle %d, slot %d, %d cracks) does not match "
                          "the particles", (unsigned long long)q, k, slot, ncrack);
    dx_xfem_body *bd = NULL;
    if (s) {
      if (s->body[slot])
        return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: slot %d written twice", slot);
      DX_CHECK(make_body(w, k, &s->body[slot], err));
      bd = s->body[slot];
    }
    for (int32_t c = 0; c < ncrack; c++) {
      int32_t n;
      uint8_t t[4];
      rget(&r, &n, 4);
      rget(&r, t, 4);
      if (r.bad || n < 2 || n > BK_MAX_CRACK_POINTS)
        return dx_error_set(err, DX_ERR_CHECKPOINT,
                            "crack state: particle %d crack %d: bad point count %d", k, c, n);
      const double *xs = rtake(&r, (uint64_t)n * 8), *ys = rtake(&r, (uint64_t)n * 8);
      if (r.bad)
        return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: particle %d crack %d truncated", k, c);
      if (!bd) continue;
      /* the saved polyline was valid in this very body; it is installed
       * as saved (bit for bit, tips included), so the continuation is the
       * one the writer would have run.  A placeholder polyline near the
       * centroid, which always passes the solver's checks, reserves the
       * crack's storage. */
      double size = 2 * w->p.radius[k];
      double *px = malloc(2 * (size_t)n * sizeof *px);
      if (!px) return dx_error_set(err, DX_ERR_NOMEM, "crack state: out of memory");
      for (int32_t i = 0; i < n; i++) px[i] = 2e-6 * size * i, px[n + i] = 0;
      dx_status st = dx_xfem_body_add_crack(bd, px, px + n, n, err);
      free(px);
      if (st != DX_OK) {
        dx_error_prefix(err, "crack state: particle %d crack %d", w->p.id[k], c);
        return st;
      }
      dx_xfem_crack *ck = &bd->cracks[bd->ncrack - 1];
      memcpy(ck->x, xs, (size_t)n * 8);
      memcpy(ck->y, ys, (size_t)n * 8);
      ck->n = n;
      ck->tip[0] = t[0] != 0, ck->tip[1] = t[1] != 0;
      bd->enr_valid = false;
    }
  }
  if (r.at != r.n) return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: bytes after the last body");
  return DX_OK;
}

dx_status dx_breakage_check_saved(const void *data, size_t len, size_t np, const int32_t *crack,
                                  dx_error *err) {
  return parse_state(data, len, np, crack, NULL, NULL, err);
}

dx_status dx_breakage_load(dx_breakage_state *s, dx_world *w, const void *data, size_t len,
                           dx_error *err) {
  if (!s) return DX_OK;
  return parse_state(data, len, w->p.count, w->p.crack, s, w, err);
}

dx_status dx_breakage_restart(dx_breakage_state **sp, dx_world *w, dx_error *err) {
  dx_breakage_state *s = *sp;
  dx_particles *p = &w->p;
  for (size_t k = 0; k < p->count; k++) {
    p->crack[k] = -1;
    p->flags[k] &= ~(uint32_t)DX_PF_BREAKABLE;
  }
  if (!s) return DX_OK;
  for (size_t q = 0; q < s->nbody; q++) dx_xfem_body_destroy(s->body[q]);
  s->nbody = 0;
  free(s->orig_cracked), free(s->orig_broken);
  s->orig_cracked = s->orig_broken = NULL;
  s->norig = 0;
  s->known = 0;
  s->next_id = 0;
  memset(&s->ctr, 0, sizeof s->ctr);
  /* every particle of the loaded state is an original of this run */
  return dx_breakage_attach(sp, w, err);
}
