/* Breakage, job 3 of 4: the split (breakage.h, dx_breakage_split): a
 * particle whose crack runs through becomes two convex fragments cut along
 * the straight chord closest to the crack path, refused (and counted by
 * reason) when a fragment would be a sliver, too small, too many-sided or
 * the chord degenerate.  The fragments inherit the parent's state without
 * a jump: newborn contacts hold the force beyond the parent's contact
 * energy, share its friction, and a bond carries its internal force across
 * the chord, all released over DX_HOLD_RELEASE_STEPS (docs/breakage.md,
 * "Newborn contacts").  The parent's other cracks are carried into the
 * fragments; mass, momentum and angular momentum, the contact energy and the
 * chord's distance from the crack are audited for every split. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/breakage/breakage.h"
#include "engine/breakage/breakage_internal.h"
#include "engine/dem/contacts.h"
#include "engine/geom/polygon.h"
#include "engine/geom/split.h"

/* Equal-area diameter of a polygon (m): the size breakage.min_size uses. */
static double frag_diameter(const double *x, const double *y, int n) {
  double a, cx, cy, j;
  dx_polygon_props(x, y, n, &a, &cx, &cy, &j);
  return eq_diameter(fabs(a));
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

/* ---- newborn contacts: the inherited overlap ------------------------------- */

/* Overlap area A (m^2) and chord L (m) of the world-frame polygon (x, y, n)
 * with particle o at its current world vertices (narrow phase reference). */
/* ... plus the overlap centroid c, the unit normal nrm from the polygon
 * into o, and the chord midpoint mid (m). */
static double overlap_full(const dx_world *w, const double *x, const double *y, int n, int32_t o,
                           double *L, double c[2], double nrm[2], double mid[2]) {
  double fx[2 * DX_MAX_VERTS], fy[2 * DX_MAX_VERTS];
  int32_t ob = w->p.vert_begin[o], on = w->p.vert_count[o];
  for (int v = 0; v < n; v++) fx[v] = x[v], fy[v] = y[v];
  for (int v = 0; v < on; v++) fx[n + v] = w->v.wx[ob + v], fy[n + v] = w->v.wy[ob + v];
  int32_t beg[2] = {0, n}, cnt[2] = {n, on}, i0 = 0, j0 = 1;
  dx_polys polys = {fx, fy, beg, cnt};
  double A = 0, ax = 0, ay = 0, bx = 0, by = 0;
  *L = 0;
  dx_overlap ov = {&A, &c[0], &c[1], &ax, &ay, &bx, &by, L, &nrm[0], &nrm[1]};
  dx_narrow_ref(&polys, &i0, &j0, 1, &ov);
  mid[0] = 0.5 * (ax + bx), mid[1] = 0.5 * (ay + by);
  return A;
}

static double overlap_with(const dx_world *w, const double *x, const double *y, int n, int32_t o,
                           double *L) {
  double c[2], nrm[2], mid[2];
  return overlap_full(w, x, y, n, o, L, c, nrm, mid);
}


/* The elastic normal force (N) of contact m at overlap A, chord L: the
 * force kernel's law (kernels/forces_common.h) without damping and hold. */
static double elastic_fn(const dx_world *w, size_t m, double A, double L) {
  if (!(A > 0) || !(L > 0)) return 0;
  if (w->scene->law == DX_LAW_POLY) {
    double ri = w->p.radius[w->c.i[m]], rj = w->p.radius[w->c.j[m]];
    return dx_poly_fn(w->c_kn[m], A, L, ri < rj ? ri : rj);
  }
  return w->c_kn[m] * A * L / (w->c.l0[m] * w->c.l0[m]);
}

/* The force contact m holds back now (N), as the kernel will take it. */
static double held_now(const dx_world *w, size_t m) {
  if (!w->c.hold || !(w->c.hold[m] > 0)) return 0;
  int32_t a = w->c.age[m], n = DX_HOLD_RELEASE_STEPS;
  return a >= n ? 0 : w->c.hold[m] * (double)(n - a) / (double)n;
}

/* World-frame vertices of particle k's polygon at its pose. */
static void world_poly(const dx_world *w, int32_t k, double *x, double *y) {
  const dx_particles *p = &w->p;
  double cs = cos(p->theta[k]), sn = sin(p->theta[k]);
  for (int32_t q = 0; q < p->vert_count[k]; q++) {
    double lx = w->v.lx[p->vert_begin[k] + q], ly = w->v.ly[p->vert_begin[k] + q];
    x[q] = p->x[k] + cs * lx - sn * ly;
    y[q] = p->y[k] + sn * lx + cs * ly;
  }
}

/* Elastic energy sum fn^2 / (2 kn) (J per unit thickness) of one neighbour
 * o against the parent (ep) and against the two fragments (ef, and with
 * the holds set: eh). */
typedef struct nb_energy {
  int32_t o;
  double ep, ef, eh;
  double ftp, fsum; /* the parent's tangential force with o (N), the fragments' normal forces */
} nb_energy;

static nb_energy *nb_find(nb_energy *nb, int *n, int32_t o) {
  for (int q = 0; q < *n; q++)
    if (nb[q].o == o) return &nb[q];
  nb[*n] = (nb_energy){o, 0, 0, 0, 0, 0};
  return &nb[(*n)++];
}

/* Before the split: the parent k's elastic energy with each neighbour, from
 * the overlaps at the current poses (every candidate: an earlier split of
 * the stage zeroed the stored areas) less what its contacts still hold.
 * nb has room for k's contacts plus the fragments' (the caller's). */
static void parent_energy(const dx_world *w, int32_t k, nb_energy *nb, int *n) {
  double x[DX_MAX_VERTS], y[DX_MAX_VERTS];
  world_poly(w, k, x, y);
  for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
    int32_t m = w->inc_idx[q], o = w->c.i[m] == k ? w->c.j[m] : w->c.i[m];
    double L, A = overlap_with(w, x, y, w->p.vert_count[k], o, &L);
    double f = fmax(elastic_fn(w, (size_t)m, A, L) - held_now(w, (size_t)m), 0);
    nb_energy *e = nb_find(nb, n, o);
    e->ep += 0.5 * f * f / w->c_kn[m];
    e->ftp = w->c.ft[m];
  }
}

/* After the split and its contact rebuild: each fragment contact's elastic
 * force fel at the current poses; per neighbour o, when the fragments'
 * energy ef exceeds the parent's ep, each of their contacts with o holds
 * (1 - s) fel with s = sqrt(ep / ef), so that they start with the parent's
 * energy (a fragment's overlap is the part of the parent's overlap on its
 * side of the chord, but A/L of a small piece can be far deeper than the
 * parent's: the energy that launched fragments).  The kernel releases the
 * hold over DX_HOLD_RELEASE_STEPS steps.  The parent's tangential force
 * with o is shared among the fragments' contacts with o in proportion to
 * their normal forces (the pair order of a fragment's contact may differ
 * from the parent's, but the scalar ft keeps the force on o: n and t turn
 * over together), each capped by Coulomb: friction is not lost at the
 * split. */
static void set_holds(dx_world *w, const int32_t frag[2], nb_energy *nb, int *n) {
  double x[DX_MAX_VERTS], y[DX_MAX_VERTS];
  for (int pass = 0; pass < 3; pass++)
    for (int f = 0; f < 2; f++) {
      int32_t k = frag[f];
      world_poly(w, k, x, y);
      for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
        int32_t m = w->inc_idx[q], o = w->c.i[m] == k ? w->c.j[m] : w->c.i[m];
        /* the sibling pair is counted once, from fragment a */
        if (f == 1 && o == frag[0]) continue;
        double L, A = overlap_with(w, x, y, w->p.vert_count[k], o, &L);
        double fel = elastic_fn(w, (size_t)m, A, L), kn = w->c_kn[m];
        nb_energy *e = nb_find(nb, n, o);
        if (pass == 0) {
          e->ef += 0.5 * fel * fel / kn;
          continue;
        }
        double sc = e->ef > e->ep ? sqrt(e->ep / e->ef) : 1.0;
        double h = sc < 1.0 ? (1.0 - sc) * fel : 0.0;
        if (!w->c.hold) h = 0;
        if (pass == 1) {
          if (w->c.hold) w->c.hold[m] = h;
          e->eh += 0.5 * (fel - h) * (fel - h) / kn;
          e->fsum += fel - h;
          continue;
        }
        double ft = e->fsum > 0 ? e->ftp * (fel - h) / e->fsum : 0.0, lim = w->c_mu[m] * (fel - h);
        w->c.ft[m] = ft > lim ? lim : (ft < -lim ? -lim : ft);
      }
    }
}

/* ---- newborn fragments: the parent's internal force across the chord ------- */

/* Contact force and torque about its centroid (N, N m) on fragment k at the
 * current poses, as the force kernel will take it at age 0: the elastic
 * force less the hold, the tangential force carried from the parent
 * (set_holds), no damping; plus gravity. */
static void fragment_load(const dx_world *w, int32_t k, double F[2], double *T) {
  double x[DX_MAX_VERTS], y[DX_MAX_VERTS];
  world_poly(w, k, x, y);
  F[0] = F[1] = *T = 0;
  for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
    int32_t m = w->inc_idx[q], o = w->c.i[m] == k ? w->c.j[m] : w->c.i[m];
    double L, c[2], nrm[2], mid[2];
    double A = overlap_full(w, x, y, w->p.vert_count[k], o, &L, c, nrm, mid);
    double fel = elastic_fn(w, (size_t)m, A, L);
    double h = w->c.hold && w->c.age[m] == 0 ? w->c.hold[m] : 0;
    double fn = fel > h ? fel - h : 0;
    if (!(fn > 0)) continue;
    const double *pt = w->scene->law == DX_LAW_POLY ? c : mid;
    /* nrm points from k into o; the pair's n from i to j, t = (-ny, nx),
     * and (fn n + ft t) acts on j */
    double sg = w->c.i[m] == k ? 1.0 : -1.0, nx = sg * nrm[0], ny = sg * nrm[1], ft = w->c.ft[m];
    double fx = -sg * (fn * nx - ft * ny), fy = -sg * (fn * ny + ft * nx);
    F[0] += fx, F[1] += fy;
    *T += (pt[0] - w->p.x[k]) * fy - (pt[1] - w->p.y[k]) * fx;
  }
  if (w->has_gravity) F[0] += w->p.mass[k] * w->gravity[0], F[1] += w->p.mass[k] * w->gravity[1];
}

/* The bond that keeps the two fragments moving as the rigid parent would at
 * birth: with the loads each fragment carries now, the parent (mass M,
 * inertia Ip about its centroid C, spin om) accelerates by a = F / M, alpha
 * = T / Ip; fragment a's centroid then accelerates by a + alpha x r - om^2 r
 * (r = c_a - C), which takes the internal force F_int = m_a (that) - F_a
 * and the couple I_a alpha - T_a - (X - c_a) x F_int at the chord midpoint
 * X.  The bond carries minus those on b (so plus on a), released over
 * DX_HOLD_RELEASE_STEPS: the parent's internal forces go as the newborn
 * contacts' inherited forces come, instead of at once. */
static dx_bond bond_of_split(const dx_world *w, const int32_t f[2], const double C[2], double M,
                             double Ip, double om, const double X[2]) {
  const dx_particles *p = &w->p;
  double F[2][2], T[2];
  for (int q = 0; q < 2; q++) fragment_load(w, f[q], F[q], &T[q]);
  double Ft[2] = {F[0][0] + F[1][0], F[0][1] + F[1][1]}, Tt = 0;
  for (int q = 0; q < 2; q++)
    Tt += T[q] + (p->x[f[q]] - C[0]) * F[q][1] - (p->y[f[q]] - C[1]) * F[q][0];
  double al = Tt / Ip, rx = p->x[f[0]] - C[0], ry = p->y[f[0]] - C[1];
  double aax = Ft[0] / M - al * ry - om * om * rx, aay = Ft[1] / M + al * rx - om * om * ry;
  double ma = p->mass[f[0]], Ia = p->inertia[f[0]];
  double fix = ma * aax - F[0][0], fiy = ma * aay - F[0][1];
  double Ma = Ia * al - T[0] - ((X[0] - p->x[f[0]]) * fiy - (X[1] - p->y[f[0]]) * fix);
  dx_bond b = {f[0], f[1], 0, -fix, -fiy, -Ma, X[0], X[1], p->id[f[0]], p->id[f[1]]};
  return b;
}

/* ---- how far the chord is from the crack ------------------------------------ */

/* The crack path the split follows in body b (the chord's ends are copies
 * of crack ends): one crack from p0 to p1, or a crack from p0 ending on a
 * second crack that reaches p1 (a junction: the path runs from the
 * junction along the second crack to p1).  *x (malloc'd, *y inside it,
 * *m points, body frame) from p0 to p1; *m = 0 when no such path is found
 * or memory runs out (the audit then skips the split). */
static void crack_path(const dx_xfem_body *b, const double p0[2], const double p1[2], double tol,
                       double **xo, double **yo, int *mo) {
  *xo = *yo = NULL, *mo = 0;
  int c0 = -1, c1 = -1;
  for (int c = 0; c < b->ncrack; c++) {
    const dx_xfem_crack *ck = &b->cracks[c];
    if (c0 < 0 && crack_ends_at(ck, p0, tol)) c0 = c;
    else if (c1 < 0 && crack_ends_at(ck, p1, tol)) c1 = c;
  }
  if (c0 >= 0 && c1 < 0 && crack_ends_at(&b->cracks[c0], p1, tol)) c1 = c0;
  if (c0 < 0 || c1 < 0) return;
  const dx_xfem_crack *a = &b->cracks[c0], *z = &b->cracks[c1];
  int na = a->n, nz = z->n;
  double *x = malloc(2 * ((size_t)na + (size_t)nz + 1) * sizeof *x);
  if (!x) return;
  double *y = x + na + nz + 1;
  int m = 0;
  bool a_fwd = hypot(a->x[0] - p0[0], a->y[0] - p0[1]) <= tol;
  for (int q = 0; q < na; q++) {
    int r = a_fwd ? q : na - 1 - q;
    x[m] = a->x[r], y[m] = a->y[r], m++;
  }
  if (c1 != c0) {
    /* from the junction (a's far end) along z to its end at p1 */
    double jx = x[m - 1], jy = y[m - 1], best = INFINITY;
    int seg = 0;
    for (int q = 0; q + 1 < nz; q++) {
      double d = seg_dist(jx, jy, z->x[q], z->y[q], z->x[q + 1], z->y[q + 1]);
      if (d < best) best = d, seg = q;
    }
    bool z_fwd = hypot(z->x[nz - 1] - p1[0], z->y[nz - 1] - p1[1]) <= tol;
    if (z_fwd)
      for (int q = seg + 1; q < nz; q++) x[m] = z->x[q], y[m] = z->y[q], m++;
    else
      for (int q = seg; q >= 0; q--) x[m] = z->x[q], y[m] = z->y[q], m++;
  }
  *xo = x, *yo = y, *mo = m;
}

/* The geometry of a split along q0-q1 and its refusal reason: r from
 * dx_split_polygon, *below_min for a fragment below half of
 * breakage.min_size (an absolute floor besides the relative one: without it
 * a sliver of a small particle sets dt, which follows the lightest
 * particle, and the run slows by orders of magnitude; the paper gives no
 * minimum, so it is a scene key). */
static dx_split_result try_split(const dx_world *w, int32_t k, const double q0[2],
                                 const double q1[2], double *ax, double *ay, int *na, double *bx,
                                 double *by, int *nb, bool *below_min) {
  int32_t vb = w->p.vert_begin[k], n = w->p.vert_count[k];
  dx_split_result r = dx_split_polygon(w->v.lx + vb, w->v.ly + vb, n, q0, q1,
                                       DX_BREAK_MIN_FRACTION, ax, ay, na, bx, by, nb);
  double ms = w->scene->breakage.min_size;
  *below_min = r == DX_SPLIT_OK && ms > 0 &&
               (frag_diameter(ax, ay, *na) < 0.5 * ms || frag_diameter(bx, by, *nb) < 0.5 * ms);
  return r;
}

/* Appends v to the grown array *a (n entries, capacity *cap). */
static dx_status push_audit(double **a, size_t *n, size_t *cap, double v, dx_error *err) {
  DX_CHECK(grow_bytes((void **)a, cap, *n + 1, sizeof **a, err));
  (*a)[(*n)++] = v;
  return DX_OK;
}

/* Density scaling of a light fragment (breakage.mass_floor_size = D > 0):
 * a fragment of equal-area diameter d < D gets its density multiplied by
 * (D / d)^2, its mass and inertia alike, so it weighs what a disc of
 * diameter D does and dt (which follows the lightest particle, sqrt(m/k))
 * stops shrinking with the fragments.  Its shape, contacts and stiffness
 * are untouched; only its inertia, and its weight under gravity, grow.
 * The split's velocities are the rigid parent's field, so the physical
 * (unscaled) momenta are the ones conserved: the audit counts them before
 * this runs. */
static double floor_factor(double D, double area) {
  const double d = eq_diameter(area);
  return D > 0 && d < D ? (D / d) * (D / d) : 1;
}

static bool scale_light_fragment(dx_particles *p, int32_t q, double D) {
  const double f = floor_factor(D, p->area[q]);
  if (f == 1) return false;
  p->mass[q] *= f;
  p->inertia[q] *= f;
  p->inv_mass[q] = 1.0 / p->mass[q];
  p->inv_inertia[q] = 1.0 / p->inertia[q];
  return true;
}

void dx_breakage_mass_scaling(const dx_world *w, int64_t *n, double *added) {
  const dx_particles *p = &w->p;
  double extra = 0, total = 0;
  *n = 0;
  for (size_t k = 0; k < p->count; k++) {
    if (p->flags[k] & DX_PF_KINEMATIC) continue;
    double m = w->scene->materials[p->material[k]].density * p->area[k];
    total += m;
    if (p->mass[k] > m * (1 + 1e-12)) (*n)++, extra += p->mass[k] - m;
  }
  *added = total > 0 ? extra / total : 0;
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
  /* The chord: the straight cut closest to the crack path (least area put
   * on the wrong side; the path's own ends are entry and exit, but XFEM
   * paths kink: between them and the path lay 6 % of the parent's area on
   * average in the small BE scene, docs/breakage.md), or the entry-exit
   * chord when that cut is refused. */
  double q0[2] = {p0[0], p0[1]}, q1[2] = {p1[0], p1[1]};
  double a_straight = -1, a_used = -1;
  {
    const dx_xfem_body *pb = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    double *cx = NULL, *cy = NULL;
    int cm = 0;
    if (pb) crack_path(pb, p0, p1, 1e-9 * 2 * p->radius[k] + 1e-300, &cx, &cy, &cm);
    if (cm >= 2) {
      a_straight = dx_split_misassigned(w->v.lx + vb, w->v.ly + vb, n, cx, cy, cm, p0, p1);
      a_used = dx_split_best_chord(w->v.lx + vb, w->v.ly + vb, n, cx, cy, cm, q0, q1);
      if (!(a_used >= 0)) q0[0] = p0[0], q0[1] = p0[1], q1[0] = p1[0], q1[1] = p1[1], a_used = a_straight;
    }
    free(cx);
  }
  bool below_min;
  dx_split_result r = try_split(w, k, q0, q1, ax, ay, &na, bx, by, &nb, &below_min);
  if ((r != DX_SPLIT_OK || below_min) && (q0[0] != p0[0] || q0[1] != p0[1] || q1[0] != p1[0] || q1[1] != p1[1])) {
    q0[0] = p0[0], q0[1] = p0[1], q1[0] = p1[0], q1[1] = p1[1], a_used = a_straight;
    r = try_split(w, k, q0, q1, ax, ay, &na, bx, by, &nb, &below_min);
  }
  if (r != DX_SPLIT_OK || below_min) {
    /* refused: the particle keeps its through crack but is checked no
     * more (its body would have a loose piece); counted once, by reason.
     * The crack did run through, so the original counts as broken (Br %)
     * as well as cracked, though the particle stays whole in the DEM. */
    s->ctr.refused++;
    if (below_min) s->ctr.refused_min_size++;
    else if (r == DX_SPLIT_SLIVER) s->ctr.refused_sliver++;
    else if (r == DX_SPLIT_TOO_MANY_VERTS) s->ctr.refused_verts++;
    else s->ctr.refused_degenerate++;
    p->flags[k] &= ~(uint32_t)DX_PF_BREAKABLE;
    p->flags[k] |= DX_PF_CRACKED;
    if (s->root[k] >= 0) s->orig_broken[s->root[k]] = 1, s->orig_cracked[s->root[k]] = 1;
    return DX_OK;
  }
  /* the parent's elastic energy with each neighbour, before anything moves
   * (nb: one entry per neighbour of the parent and of the fragments) */
  int nnb = 0;
  DX_CHECK(grow_bytes(&s->nb_scratch, &s->nb_cap, (size_t)(w->inc_off[k + 1] - w->inc_off[k]),
                      sizeof(nb_energy), err));
  parent_energy(w, k, (nb_energy *)s->nb_scratch, &nnb);
  const double parent_area = p->area[k];
  const dx_scene *sc = w->scene;
  const dx_material *mat = &sc->materials[p->material[k]];
  const double th = p->theta[k], cs = cos(th), sn = sin(th);
  const double x = p->x[k], y = p->y[k], vx = p->vx[k], vy = p->vy[k], om = p->omega[k];
  const double M = p->mass[k], I = p->inertia[k];
  const int32_t pid = p->id[k], root = s->root[k], material = p->material[k];
  const double dxr = x - w->x_ref[k], dyr = y - w->y_ref[k], dthr = th - w->th_ref[k];
  totals before = {0}, after = {0};
  {
    /* the audit counts physical momenta: a parent that was density-scaled
     * itself enters with its unscaled mass (scaling keeps I / m) */
    double Mp = M, Ip = I;
    if ((p->flags[k] & DX_PF_FRAGMENT) && floor_factor(sc->breakage.mass_floor_size, parent_area) != 1)
      Mp = mat->density * parent_area, Ip = I * (Mp / M);
    add_totals(&before, Mp, Ip, x, y, vx, vy, om);
  }

  /* fragment b: appended (dx_world_add_polygon takes the body-frame
   * polygon, so its local vertices are b minus its centroid) */
  DX_CHECK(dx_world_reserve(w, p->count + 1, w->v.count + (size_t)(na + nb), 0, err));
  int32_t kb;
  DX_CHECK(dx_world_add_polygon(w, bx, by, nb, mat, material, DX_PF_FRAGMENT, &kb, err));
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
  p->mass[k] = mat->density * area_a; /* per unit thickness, as every mass */
  p->inertia[k] = mat->density * polar_a;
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
  bool scaled = false;
  for (int f = 0; f < 2; f++) scaled |= scale_light_fragment(p, frag[f], sc->breakage.mass_floor_size);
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
  DX_CHECK(grow_bytes((void **)&s->events, &s->events_cap, s->nevents + 1, sizeof *s->events, err));
  s->events[s->nevents++] = (dx_break_event){w->step, w->t, pid, {p->id[k], p->id[kb]}, x, y,
                                             hypot(q1[0] - q0[0], q1[1] - q0[1])};

  /* bookkeeping audit: relative to the natural scales of each quantity */
  double vs = fabs(vx) + fabs(vy) + fabs(om) * p->radius[k] + 1e-300;
  double Ls = M * (fabs(x) + fabs(y)) * vs + I * fabs(om) + 1e-300;
  double e = fmax(fabs(after.m - before.m) / M,
                  fmax(hypot(after.px - before.px, after.py - before.py) / (M * vs),
                       fabs(after.L - before.L) / Ls));
  if (e > s->ctr.max_conservation_error) s->ctr.max_conservation_error = e;

  /* the parent's contacts are the fragments' new ones: ages start afresh
   * (the holds release from the split), and so does the tangential history
   * (set_holds shares the parent's among the fragments' contacts) */
  for (size_t c = 0; c < w->c.count; c++)
    if (w->c.i[c] == k || w->c.j[c] == k) w->c.ft[c] = 0, w->c.age[c] = 0;
  DX_CHECK(dx_contacts_rebuild(w, err));
  dx_world_update_dt(w);

  /* newborn contacts hold what exceeds the parent's energy, per neighbour;
   * the audit compares the particle's contact energy before and after */
  DX_CHECK(grow_bytes(&s->nb_scratch, &s->nb_cap,
                      (size_t)nnb + (size_t)(w->inc_off[k + 1] - w->inc_off[k]) +
                          (size_t)(w->inc_off[kb + 1] - w->inc_off[kb]),
                      sizeof(nb_energy), err));
  nb_energy *nbe = s->nb_scratch;
  set_holds(w, frag, nbe, &nnb);
  /* the parent's internal force across the chord, released by a bond;
   * a bond of the parent (it was a fragment itself) no longer applies */
  {
    size_t mb = 0;
    for (size_t q = 0; q < w->nbonds; q++)
      if (w->bonds[q].a != k && w->bonds[q].b != k) w->bonds[mb++] = w->bonds[q];
    w->nbonds = mb;
    double C[2] = {x, y}, X[2] = {x + cs * 0.5 * (ca[0] + cb[0]) - sn * 0.5 * (ca[1] + cb[1]),
                                  y + sn * 0.5 * (ca[0] + cb[0]) + cs * 0.5 * (ca[1] + cb[1])};
    double Mb = M, Ib = I;
    if (scaled) {
      /* the rigid parent the bond holds together is the scaled pair: its
       * mass, centroid and inertia from the fragments' scaled ones */
      double ma = p->mass[k], mb = p->mass[kb];
      Mb = ma + mb;
      C[0] = (ma * p->x[k] + mb * p->x[kb]) / Mb, C[1] = (ma * p->y[k] + mb * p->y[kb]) / Mb;
      Ib = 0;
      for (int f = 0; f < 2; f++) {
        int32_t q = frag[f];
        double rx = p->x[q] - C[0], ry = p->y[q] - C[1];
        Ib += p->inertia[q] + p->mass[q] * (rx * rx + ry * ry);
      }
    }
    dx_bond bd = bond_of_split(w, frag, C, Mb, Ib, om, X);
    DX_CHECK(dx_world_add_bond(w, &bd, err));
  }
  double e0 = 0, e1 = 0, e1raw = 0;
  for (int q = 0; q < nnb; q++) e0 += nbe[q].ep, e1 += nbe[q].eh, e1raw += nbe[q].ef;
  if (e0 > 0) {
    DX_CHECK(push_audit(&s->audit_e, &s->naudit_e, &s->audit_e_cap, (e1 - e0) / e0, err));
    size_t nraw = s->naudit_e - 1;
    DX_CHECK(push_audit(&s->audit_e_raw, &nraw, &s->audit_e_raw_cap, (e1raw - e0) / e0, err));
  }
  /* the area between the chord and the crack path, over the parent's: the
   * chord cut along, and the entry-exit chord */
  if (a_used >= 0 && a_straight >= 0) {
    DX_CHECK(push_audit(&s->audit_area, &s->naudit_area, &s->audit_area_cap, a_used / parent_area, err));
    size_t ns = s->naudit_area - 1;
    DX_CHECK(push_audit(&s->audit_area_straight, &ns, &s->audit_area_straight_cap,
                        a_straight / parent_area, err));
  }
  *done = true;
  return DX_OK;
}

/* ---- the audits ------------------------------------------------------------- */

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Mean, nearest-rank q-quantile and maximum of v[0 .. n-1] (sorted in place). */
static void summarize(double *v, size_t n, double q, double *mean, double *quant, double *max) {
  *mean = *quant = *max = 0;
  if (!n) return;
  double sum = 0;
  for (size_t k = 0; k < n; k++) sum += v[k];
  qsort(v, n, sizeof *v, cmp_double);
  size_t r = (size_t)ceil(q * (double)n);
  *mean = sum / (double)n;
  *quant = v[(r ? r : 1) - 1];
  *max = v[n - 1];
}

dx_status dx_breakage_split_stats(const dx_breakage_state *s, dx_split_stats *out, dx_error *err) {
  memset(out, 0, sizeof *out);
  if (!s) return DX_OK;
  size_t n = s->naudit_e > s->naudit_area ? s->naudit_e : s->naudit_area;
  double *tmp = malloc((n + 1) * sizeof *tmp);
  if (!tmp) return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory (split audits)");
  out->n_energy = s->naudit_e;
  if (s->naudit_e) {
    memcpy(tmp, s->audit_e, s->naudit_e * sizeof *tmp);
    summarize(tmp, s->naudit_e, 0.99, &out->energy_mean, &out->energy_p99, &out->energy_max);
    memcpy(tmp, s->audit_e_raw, s->naudit_e * sizeof *tmp);
    summarize(tmp, s->naudit_e, 0.99, &out->energy_raw_mean, &out->energy_raw_p99,
              &out->energy_raw_max);
  }
  out->n_area = s->naudit_area;
  if (s->naudit_area) {
    size_t above = 0;
    for (size_t k = 0; k < s->naudit_area; k++) above += s->audit_area[k] > 0.01;
    memcpy(tmp, s->audit_area, s->naudit_area * sizeof *tmp);
    summarize(tmp, s->naudit_area, 0.95, &out->area_mean, &out->area_p95, &out->area_max);
    out->area_share_above_1pct = (double)above / (double)s->naudit_area;
    above = 0;
    for (size_t k = 0; k < s->naudit_area; k++) above += s->audit_area_straight[k] > 0.01;
    memcpy(tmp, s->audit_area_straight, s->naudit_area * sizeof *tmp);
    summarize(tmp, s->naudit_area, 0.95, &out->straight_mean, &out->straight_p95,
              &out->straight_max);
    out->straight_share_above_1pct = (double)above / (double)s->naudit_area;
  }
  free(tmp);
  return DX_OK;
}

/* ---- the split's own saved state ---------------------------------------------
 * Checkpoint section SPLT (optional; engine/sim/checkpoint.c).  Layout (host
 * byte order), version 1: u32 version, u32 reserved; 5 x i64 refusals by
 * reason (sliver, min_size, verts, degenerate, depth); u64 n, then n f64 of
 * the energy audit and n of the audit without holds; u64 m, m f64 of the
 * chord-area audit and m of the entry-exit chord's.  Version 2 appends i64
 * arrested (the checks whose sub-element flaw arrested; a version 1 file
 * reads 0).  A file without it (older, or written before any split)
 * leaves them zero. */
#define SPLIT_SAVE_VERSION 2u

void dx_breakage_split_save(const dx_breakage_state *s, dx_bytes_writer *b) {
  if (!s) return;
  dx_bytes_put_u32(b, SPLIT_SAVE_VERSION);
  dx_bytes_put_u32(b, 0);
  const int64_t r[5] = {s->ctr.refused_sliver, s->ctr.refused_min_size, s->ctr.refused_verts,
                        s->ctr.refused_degenerate, s->ctr.refused_depth};
  for (int k = 0; k < 5; k++) dx_bytes_put_i64(b, r[k]);
  dx_bytes_put_u64(b, s->naudit_e);
  if (s->naudit_e) {
    DX_BYTES_PUT_ARRAY(b, s->audit_e, s->naudit_e);
    DX_BYTES_PUT_ARRAY(b, s->audit_e_raw, s->naudit_e);
  }
  dx_bytes_put_u64(b, s->naudit_area);
  if (s->naudit_area) {
    DX_BYTES_PUT_ARRAY(b, s->audit_area, s->naudit_area);
    DX_BYTES_PUT_ARRAY(b, s->audit_area_straight, s->naudit_area);
  }
  dx_bytes_put_i64(b, s->ctr.arrested);
}

dx_status dx_breakage_split_load(dx_breakage_state *s, const void *data, size_t len,
                                 dx_error *err) {
  if (!s) return DX_OK;
  dx_bytes_reader r = dx_bytes_reader_of(data, len);
  uint32_t ver = dx_bytes_get_u32(&r);
  (void)dx_bytes_get_u32(&r);
  if (!r.short_read && ver != SPLIT_SAVE_VERSION && ver != 1)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "split audits: version %u, this build reads version %u",
                        ver, SPLIT_SAVE_VERSION);
  int64_t rv[5];
  for (int k = 0; k < 5; k++) rv[k] = dx_bytes_get_i64(&r);
  uint64_t n = dx_bytes_get_u64(&r);
  const void *e = dx_bytes_take_array(&r, n, sizeof(double));
  const void *eraw = dx_bytes_take_array(&r, n, sizeof(double));
  uint64_t m = dx_bytes_get_u64(&r);
  const void *area = dx_bytes_take_array(&r, m, sizeof(double));
  const void *straight = dx_bytes_take_array(&r, m, sizeof(double));
  int64_t arrested = ver >= 2 ? dx_bytes_get_i64(&r) : 0;
  if (r.short_read || dx_bytes_remaining(&r))
    return dx_error_set(err, DX_ERR_CHECKPOINT, "split audits: section has the wrong size");
  DX_CHECK(grow_bytes((void **)&s->audit_e, &s->audit_e_cap, (size_t)n, sizeof(double), err));
  DX_CHECK(grow_bytes((void **)&s->audit_e_raw, &s->audit_e_raw_cap, (size_t)n, sizeof(double), err));
  DX_CHECK(grow_bytes((void **)&s->audit_area, &s->audit_area_cap, (size_t)m, sizeof(double), err));
  DX_CHECK(grow_bytes((void **)&s->audit_area_straight, &s->audit_area_straight_cap, (size_t)m,
                      sizeof(double), err));
  if (n) memcpy(s->audit_e, e, n * sizeof(double)), memcpy(s->audit_e_raw, eraw, n * sizeof(double));
  if (m) memcpy(s->audit_area, area, m * sizeof(double)), memcpy(s->audit_area_straight, straight, m * sizeof(double));
  s->naudit_e = (size_t)n, s->naudit_area = (size_t)m;
  s->ctr.refused_sliver = rv[0], s->ctr.refused_min_size = rv[1], s->ctr.refused_verts = rv[2];
  s->ctr.refused_degenerate = rv[3], s->ctr.refused_depth = rv[4];
  s->ctr.arrested = arrested;
  return DX_OK;
}
