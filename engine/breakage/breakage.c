/* Breakage, job 1 of 4: the state and the fracture stage (breakage.h,
 * docs/breakage.md).  Creation, attach and destroy of dx_breakage_state,
 * its counters, queries and bodies; the stage with its per-particle checks
 * (through paths, the growth and run-out rules) and the force refresh after
 * a break.  The contact loads are in breakage_loads.c, the split in
 * breakage_split.c, the saved state in breakage_save.c.
 *
 * Frames: a particle's XFEM body lives in the particle's body frame (its
 * local vertices, centroid at the origin); contact points and forces are
 * rotated into it at each check.  A fragment keeps its parent's
 * orientation, so its body frame is the parent's shifted to its centroid.
 *
 * Determinism: the checks of one stage touch only their own particle's
 * body and read the world; their results are applied serially in id order
 * (the splits too, so fragment ids follow their parents' ids), so the
 * outcome depends neither on the thread count nor on the slots. */
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "base/fault.h"
#include "engine/breakage/breakage.h"
#include "engine/breakage/breakage_internal.h"
#include "engine/dem/contacts.h"
#include "engine/geom/polygon.h"

#define MAX_TIPS (2 * DX_BREAK_MAX_CRACKS)
/* A flaw is handed to the XFEM solution once it is this many elements long:
 * a one-element crack's SIF is within ~15 % (docs/xfem.md, q radius), a
 * two-element one is resolved by the enriched elements around each tip. */
#define DX_BREAK_RESOLVE 2.0
/* Initiation is looked for this many elements away from the load points. */
#define DX_BREAK_EXCLUDE_LOAD 1.0
/* Hoek-Brown points tried for a flaw in one check (the best first). */
#define DX_BREAK_FLAW_TRIES 4

/* Size (m) of a polygon: twice its circumradius about the centroid (the
 * scale of the through-path tolerance). */
static double poly_size(const double *x, const double *y, int n) {
  double a, cx, cy, j;
  dx_polygon_props(x, y, n, &a, &cx, &cy, &j);
  return 2 * dx_polygon_radius(x, y, n, cx, cy);
}

/* ---- creation ------------------------------------------------------------ */

void dx_breakage_destroy(dx_breakage_state *s) {
  if (!s) return;
  for (int t = 0; t < s->nworkers; t++) dx_xfem_worker_destroy(s->workers ? s->workers[t] : NULL);
  free(s->workers);
  for (size_t b = 0; b < s->nbody; b++) dx_xfem_body_destroy(s->body[b]);
  free(s->body);
  free(s->slot);
  free(s->root);
  free(s->orig_cracked);
  free(s->orig_broken);
  free(s->jobs);
  free(s->events);
  free(s->audit_e), free(s->audit_e_raw), free(s->audit_area), free(s->audit_area_straight);
  free(s->nb_scratch);
  free(s);
}

const dx_break_event *dx_breakage_events(const dx_breakage_state *s, size_t *n) {
  *n = s ? s->nevents : 0;
  return s ? s->events : NULL;
}

void dx_breakage_events_clear(dx_breakage_state *s) {
  if (s) s->nevents = 0;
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

dx_status dx_breakage_permute_slots(dx_breakage_state *s, const int32_t *perm, size_t n,
                                    dx_error *err) {
  if (!s || n == 0) return DX_OK;
  /* attach saw the world once, at creation (known then); splits keep root
   * for every slot they append */
  if (s->root_cap < n)
    return dx_error_set(err, DX_ERR_ARGUMENT, "breakage: roots for %zu particles, %zu permuted",
                        s->root_cap, n);
  int32_t *t = malloc(n * sizeof *t);
  if (!t) return dx_error_set(err, DX_ERR_NOMEM, "breakage: out of memory");
  dx_gather_slots(s->root, sizeof *s->root, perm, n, t);
  free(t);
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

/* ---- one particle's check (runs in parallel): growth and run-out rules ---- */

/* Where the last increment of crack `ci` at `end` crosses a crack, the tip
 * stops: on another crack it ends there (two cracks meeting, no longer a
 * tip); on its own earlier path it is held halfway to the crossing, still a
 * tip, never to grow again (held[]): ending on its own path would close a
 * loop round an island that nothing holds (a singular stiffness; the chip it
 * would free is not modelled).  The crack's faces are free surfaces, so no
 * tip runs across one.  Without the second case a tip under a mixed-mode
 * load that turns at every increment curled round inside the particle,
 * check after check: a crack of 5 000 vertices in a 30 cm fragment was
 * found taking 92 % of a run's time. */
bool dx_breakage_clip_at_crossing(dx_xfem_body *b, int ci, int end) {
  dx_xfem_crack *k = &b->cracks[ci];
  if (k->n < 2) return false;
  int a = end ? k->n - 1 : 0, a0 = end ? k->n - 2 : 1;
  double x0 = k->x[a0], y0 = k->y[a0], ux = k->x[a] - x0, uy = k->y[a] - y0;
  /* the crack's own segments that can be crossed: not the new one and not
   * the one sharing its start vertex */
  int own_lo = end ? 0 : 2, own_hi = end ? k->n - 3 : k->n - 1; /* segments [lo, hi) */
  double best = 2;
  bool own = false;
  for (int c = 0; c < b->ncrack; c++) {
    const dx_xfem_crack *o = &b->cracks[c];
    for (int s = 0; s + 1 < o->n; s++) {
      if (c == ci && (s < own_lo || s >= own_hi)) continue;
      double vx = o->x[s + 1] - o->x[s], vy = o->y[s + 1] - o->y[s];
      double den = ux * vy - uy * vx;
      if (fabs(den) < 1e-300) continue;
      double wx = o->x[s] - x0, wy = o->y[s] - y0;
      double t = (wx * vy - wy * vx) / den, u = (wx * uy - wy * ux) / den;
      if (t > 1e-9 && t <= 1 && u >= 0 && u <= 1 && t < best) best = t, own = c == ci;
    }
  }
  if (best > 1) return false;
  if (own) {
    k->x[a] = x0 + 0.5 * best * ux;
    k->y[a] = y0 + 0.5 * best * uy;
    k->held[end] = true;
  } else {
    k->x[a] = x0 + best * ux;
    k->y[a] = y0 + best * uy;
    k->tip[end] = false;
  }
  b->enr_valid = false;
  return true;
}

/* A tip that is closed (K_I < 0) within R/2 of a load point is run
 * straight to the boundary.  Such a tip sits in the compressed zone under a
 * contact: LEFM has no opening mode there, so it can never advance, but the
 * particle is split through that zone by the wedge the crack faces press
 * into it (the Brazilian disc splits from platen to platen; the rule of
 * engine/xfem/xfem_brazilian.c), which the linear model does not resolve.
 * A tip that stops with K_I >= 0 (the driving force fell below K_IC: an
 * arrest) stays where it is, however near a load.  R/2 is measured from
 * the loads on the surface: in a disc squeezed by two walls the diametral
 * crack's tips close about 0.45 R from the loaded faces (test
 * diametral_squeeze...).  Returns the number of tips run out. */
static int run_out_closed_tips(dx_xfem_body *b, const dx_xfem_tip *tips, int nt, double R) {
  double lim = 0.5 * R;
  int n = 0;
  for (int i = 0; i < nt; i++) {
    if (!(tips[i].K_I < 0) || tips[i].K_eq >= b->mat.K_IC) continue;
    int c = tips[i].crack, end = tips[i].end;
    dx_xfem_crack *k = &b->cracks[c];
    if (!k->tip[end]) continue;
    int a = end ? k->n - 1 : 0;
    bool near = false;
    for (int q = 0; q < b->npl && !near; q++)
      near = hypot(k->x[a] - b->pl[q].x, k->y[a] - b->pl[q].y) < lim;
    if (!near) continue;
    dx_xfem_tipframe f = dx_xfem_tip_frame(b, c, end);
    double te = dx_xfem_poly_exit(b, f.x, f.y, f.x + 4 * R * f.c, f.y + 4 * R * f.s);
    if (te > 1) continue;
    k->x[a] = f.x + te * 4 * R * f.c;
    k->y[a] = f.y + te * 4 * R * f.s;
    k->tip[end] = false;
    b->enr_valid = false;
    n++;
  }
  return n;
}

static dx_status solve(dx_xfem_worker *wk, dx_xfem_body *b, dx_bk_job *j, dx_error *err) {
  long nf = b->n_factor;
  DX_CHECK(dx_xfem_solve(wk, b, err));
  j->solves++;
  j->factors += (int)(b->n_factor - nf);
  return DX_OK;
}

/* Initiation (docs/breakage.md, step 5): a flaw of the rock's length opens
 * at a point where Hoek-Brown is met, and its fate is decided by fracture
 * mechanics.  The candidates are the points of largest Hoek-Brown ratio >= 1
 * (at most DX_BREAK_FLAW_TRIES, a flaw length apart), farther than one
 * element from the load points and the cracks: there the stress is that of
 * the discretized load (a point load's element) or of the crack's own tip
 * field, not the body's; the strip shrinks with h.  For each in turn:
 *  - the flaw's K_eq < K_IC at its initial length: it does not run (an
 *    intrinsic flaw of the rock, not a crack): the next candidate;
 *  - it grows and arrests before it is two elements long: the particle is
 *    cracked, but the flaw is too short for the mesh and is not added (a
 *    later check decides again under the loads of then);
 *  - it reaches two elements (or the boundary): it becomes a crack of the
 *    body, and the XFEM growth below takes it on. */
static dx_status initiate(dx_xfem_body *b, const dx_breakage *bs, dx_bk_job *j, dx_error *err) {
  double h = b->opt.h;
  double flaw = bs->flaw_length > 0 ? bs->flaw_length : 2 * dx_xfem_rock_length(&b->mat);
  double resolve = fmax(DX_BREAK_RESOLVE * h, flaw);
  dx_xfem_hb_point cand[DX_BREAK_FLAW_TRIES];
  int nc = dx_xfem_hb_top(b, DX_BREAK_EXCLUDE_LOAD * h, h, 1.0, flaw, cand,
                          DX_BREAK_FLAW_TRIES);
  for (int c = 0; c < nc; c++) {
    dx_xfem_flaw f;
    /* analytic steps of a quarter flaw: the arrest length to 2 mm at Table 3 */
    DX_CHECK(dx_xfem_flaw_grow(b, &cand[c], flaw, 0.25 * flaw, resolve, 1.0, &f, err));
    if (f.fate == DX_FLAW_ARREST && f.steps == 0) continue;
    if (f.fate == DX_FLAW_ARREST) {
      j->flawed = true;
      return DX_OK;
    }
    /* a crack that cannot be placed (a thin fragment) is refused by the
     * solver; the particle is then too thin to hold it at this mesh size */
    dx_status st = dx_xfem_flaw_add(b, &f, err);
    if (st == DX_OK) j->inits++;
    else if (st != DX_ERR_GEOMETRY) return st;
    return DX_OK;
  }
  return DX_OK;
}

static dx_status check_one(const dx_world *w, dx_xfem_body *b, dx_xfem_worker *wk, dx_bk_job *j,
                           dx_error *err) {
  int32_t k = j->k;
  /* the crash tests' error point: a singular body (the stage's way out) */
  if (dx_fault_fails("xfem-check"))
    return dx_error_set(err, DX_ERR_NUMERIC, "xfem: injected failure (DX_FAULT xfem-check)");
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
  const dx_breakage *bs = &w->scene->breakage;
  /* the skip (docs/breakage.md, step 3): the solution is linear in the load
   * vector, so a check whose vector is within skip_tolerance of the last
   * solve's, when that solve changed nothing, would find the same stresses
   * and SIFs to that fraction.  Under a growing proportional load a crack is
   * then found at most skip_tolerance late in load. */
  const double *f = NULL;
  if (b->enr_valid && bs->skip_tolerance > 0) {
    DX_CHECK(dx_xfem_worker_loads(wk, b, &f, err));
    if (b->quiet && dx_xfem_load_change(b, f) <= bs->skip_tolerance) {
      j->skipped = true;
      return DX_OK;
    }
  }
  b->quiet = false;
  j->checked = true;
  long nf = b->n_factor;
  DX_CHECK(dx_xfem_solve_loads(wk, b, f, err));
  j->solves++;
  j->factors += (int)(b->n_factor - nf);
  double h = b->opt.h, R = w->p.radius[k], d = eq_diameter(w->p.area[k]);
  /* the growth increment is a fraction of the particle, not of the mesh */
  b->opt.growth = bs->growth_length * d / h;
  if (b->ncrack < DX_BREAK_MAX_CRACKS) DX_CHECK(initiate(b, bs, j, err));
  int max_steps = (int)ceil(4 * R / (b->opt.growth * h)) + 4;
  dx_xfem_tip tips[MAX_TIPS];
  for (int step = 0; step < max_steps && dx_xfem_tip_count(b) > 0; step++) {
    DX_CHECK(solve(wk, b, j, err));
    int nt = dx_xfem_sif(b, tips, MAX_TIPS);
    int grown = 0;
    DX_CHECK(dx_xfem_grow(b, tips, nt, 1.0, &grown, err));
    /* tips that did not grow: closed ones near a load run out */
    int ran = run_out_closed_tips(b, tips, nt, R);
    if (!grown && !ran) break;
    j->growths += grown;
    j->runouts += ran;
    for (int i = 0; i < nt; i++)
      if (tips[i].K_eq >= b->mat.K_IC && dx_breakage_clip_at_crossing(b, tips[i].crack, tips[i].end))
        j->junctions++;
    if (dx_breakage_through_chord(b, j->p0, j->p1)) {
      j->through = true;
      break;
    }
  }
  /* nothing changed in the body (no crack added, grown or run out): the
   * next check under nearly the same loads may be skipped */
  b->quiet = !j->inits && !j->growths && !j->runouts && !j->junctions && !j->through;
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
  dx_contact_params cp = dx_world_contact_params(w);
  (ref ? dx_forces_ref : dx_forces_fast)(&w->p, &w->ov, &cp, &w->c);
  dx_incidence inc = {w->inc_off, w->inc_idx};
  (ref ? dx_reduce_ref : dx_reduce_fast)(&w->p, &w->c, &inc);
  dx_world_bond_forces(w);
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

/* The stage's jobs: every breakable free particle, in id order (their
 * results, body slots and splits, hence the fragments' ids, are applied in
 * it, whatever the slots), each with a body slot. */
dx_status dx_bk_jobs(dx_breakage_state *s, dx_world *w, size_t *njobs, dx_error *err) {
  dx_particles *p = &w->p;
  size_t nj = 0;
  *njobs = 0;
  for (size_t k = 0; k < p->count; k++)
    if ((p->flags[k] & DX_PF_BREAKABLE) && !(p->flags[k] & DX_PF_KINEMATIC)) nj++;
  if (!nj) return DX_OK;
  DX_CHECK(grow_bytes((void **)&s->jobs, &s->jobs_cap, nj, sizeof *s->jobs, err));
  DX_CHECK(dx_world_sort_ids(w, err));
  nj = 0;
  for (size_t r = 0; r < p->count; r++) {
    const size_t k = (size_t)w->order[r];
    if (!(p->flags[k] & DX_PF_BREAKABLE) || (p->flags[k] & DX_PF_KINEMATIC)) continue;
    if (p->crack[k] < 0) DX_CHECK(new_slot(s, &p->crack[k], err)); /* body made in the loop */
    memset(&s->jobs[nj], 0, sizeof s->jobs[nj]);
    s->jobs[nj++].k = (int32_t)k;
  }
  *njobs = nj;
  return DX_OK;
}

/* The checks of jobs 0 .. nj-1 (those with mine[q] set; all for mine
 * NULL), in parallel: each touches only its particle's body. */
void dx_bk_check(dx_breakage_state *s, const dx_world *w, size_t nj, const uint8_t *mine) {
  dx_bk_job *jobs = s->jobs;
#pragma omp parallel for schedule(dynamic, 1) num_threads(s->nworkers)
  for (size_t q = 0; q < nj; q++) {
    if (mine && !mine[q]) continue;
    dx_bk_job *j = &jobs[q];
    const int32_t slot = w->p.crack[j->k];
    dx_xfem_body **b = &s->body[slot];
    j->st = DX_OK;
    if (!*b) j->st = make_body(w, j->k, b, &j->err);
    if (j->st == DX_OK) j->st = check_one(w, *b, s->workers[omp_get_thread_num()], j, &j->err);
    if (j->st == DX_OK) j->has_cracks = (*b)->ncrack > 0;
    /* the decomposition's XFEM weight over ranks (dx_dist_set_xfem_dofs):
     * the enriched count once the enrichment is built, the nodes' before */
    j->ndof = !*b ? 0 : (*b)->enr_valid ? (*b)->ndof : (*b)->mesh ? 2 * (*b)->mesh->nn : 0;
    /* a body rebuilt on this rank (breakage_ranks.c) factors at its first
     * solve where the original would have reused its factor */
    if (j->solves && s->slot[slot].owed) {
      j->factors -= j->factors > 0;
      s->slot[slot].owed = 0;
    }
  }
}

/* The jobs' results applied serially, in id order: counters, failed
 * checks, cracked flags, then the splits. */
dx_status dx_bk_apply(dx_breakage_state *s, dx_world *w, size_t nj, dx_error *err) {
  dx_particles *p = &w->p;
  dx_bk_job *jobs = s->jobs;
  for (size_t q = 0; q < nj; q++) {
    dx_bk_job *j = &jobs[q];
    if ((j->st == DX_ERR_NUMERIC || j->st == DX_ERR_UNSUPPORTED) && p->crack[j->k] >= 0) {
      /* the cracked body's stiffness is singular (its cracks cut a part
       * off, an island or a sliver the enrichment cannot hold): the piece
       * would have to come off, which a two-fragment split cannot do.  The
       * particle keeps what it has counted (cracked) and is no longer
       * checked; the run goes on, and run.json counts it (failed_checks).
       * Other numerical failures of one particle's XFEM check (a tip
       * without a finite kink angle) take the same way out, and so does
       * an element that more cracks cross than its local arrays hold
       * (DX_XFEM_MAXLOC DOFs, DX_ERR_UNSUPPORTED: the README's job stopped
       * on one at 0.18 % RLD, 3 cracks meeting in one element) */
      dx_xfem_body_destroy(s->body[p->crack[j->k]]);
      s->body[p->crack[j->k]] = NULL;
      p->flags[j->k] &= ~(uint32_t)DX_PF_BREAKABLE;
      p->flags[j->k] |= DX_PF_CRACKED;
      s->orig_cracked[s->root[j->k]] = 1;
      j->through = false;
      s->ctr.failed++;
      continue;
    }
    if (j->st != DX_OK) {
      if (err) *err = j->err;
      dx_error_prefix(err, "fracture check of particle %d at step %lld", p->id[j->k],
                      (long long)w->step);
      return j->st;
    }
    s->ctr.checks += j->checked;
    s->ctr.screened += j->screened;
    s->ctr.skipped += j->skipped;
    s->ctr.solves += j->solves;
    s->ctr.factorizations += j->factors;
    s->ctr.initiations += j->inits;
    s->ctr.arrested += j->flawed;
    s->ctr.growths += j->growths;
    s->ctr.junctions += j->junctions;
    if (j->nloads > s->ctr.max_loads) s->ctr.max_loads = j->nloads;
    if (j->has_cracks || j->flawed) {
      p->flags[j->k] |= DX_PF_CRACKED;
      s->orig_cracked[s->root[j->k]] = 1;
    }
  }
  /* splits last: they append particles and move p->crack slots, which the
   * loop above no longer needs; job indices below count are untouched */
  bool broke = false, any = false;
  for (size_t q = 0; q < nj; q++) any |= jobs[q].through;
  /* the world vertices still hold the poses from before this step's
   * integration: the split's overlaps (parent and fragment energies, holds) need the current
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

dx_status dx_breakage_stage(dx_breakage_state *s, dx_world *w, dx_error *err) {
  if (!s) return DX_OK;
  s->nevents = 0; /* the last stage's, drained or not */
  size_t nj;
  DX_CHECK(dx_bk_jobs(s, w, &nj, err));
  if (!nj) return DX_OK;
  dx_bk_check(s, w, nj, NULL);
  return dx_bk_apply(s, w, nj, err);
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
