/* Candidate pairs and persistent contact history. */
#include "engine/dem/contacts.h"

#include <math.h>
#include <stdlib.h>
#ifdef __GLIBC__
#include <malloc.h> /* malloc_trim */
#endif
#include <string.h>

#include "base/error.h"
#include "base/grow.h"


#define GROW(field, old, cap) ok &= dx_grow_aligned((void **)&(field), sizeof *(field), old, cap)

dx_status dx_contacts_reserve(dx_world *w, size_t need, dx_error *err) {
  dx_contacts *c = &w->c;
  if (need <= c->capacity) return DX_OK;
  size_t cap = dx_next_cap(c->capacity, need), n = c->count;
  int ok = 1;
  GROW(c->i, n, cap); GROW(c->j, n, cap); GROW(c->nx, n, cap); GROW(c->ny, n, cap);
  GROW(c->px, n, cap); GROW(c->py, n, cap); GROW(c->area, n, cap); GROW(c->chord, n, cap);
  GROW(c->fn, n, cap); GROW(c->ft, n, cap);
  GROW(c->slip, n, cap); GROW(c->age, n, cap);
  /* arrays only some scenes need: the energy law's l0 and chord end points,
   * the viscous damping coefficient */
  const int energy = w->scene->law == DX_LAW_ENERGY;
  int viscous = 0;
  for (int m = 0; m < w->scene->nmaterials; m++) viscous |= w->scene->materials[m].viscous > 0;
  if (energy) GROW(c->l0, n, cap);
  /* the held force of contacts born overlapping: only splits set it */
  if (w->scene->breakage.enabled) GROW(c->hold, n, cap);
  /* the narrow phase's memory: 2 bytes a candidate */
  if (w->scene->contact_cache) GROW(c->nkey, n, cap);
  /* The narrow phase writes area, normal, chord and centroid straight into
   * the contact arrays (the force kernel reads each slot before it writes
   * the same slot, and writes back the same values or, for the energy law,
   * the chord midpoint over the centroid): 48 bytes a candidate saved.  Only
   * the chord end points need arrays of their own; their contents need not
   * survive a step. */
  dx_overlap *o = &w->ov;
  if (energy) {
    GROW(o->ax, 0, cap); GROW(o->ay, 0, cap); GROW(o->bx, 0, cap); GROW(o->by, 0, cap);
  }
  GROW(w->c_kn, n, cap); GROW(w->c_ks, n, cap); GROW(w->c_mu, n, cap);
  if (viscous) GROW(w->c_cn, n, cap);
  if (!ok) return dx_error_set(err, DX_ERR_NOMEM, "out of memory growing contacts to %zu", cap);
  o->area = c->area, o->nx = c->nx, o->ny = c->ny, o->chord = c->chord;
  o->cx = c->px, o->cy = c->py;
  c->capacity = cap;
  return DX_OK;
}


/* particles from which the Embree broad phase is used */
#define DX_BROAD_EMBREE_MIN 3000
/* from this many particles on, memory freed by a rebuild goes back to the
 * system at once (as the broad phase's TRIM_MIN_BOXES) */
#define DX_TRIM_MIN_PARTICLES 262144
/* particles (or contacts) from which the rebuild's loops and the staleness
 * scan run on the OpenMP team: below it, waking the team costs more */
#define DX_OMP_MIN_ENGINE 16384

static int grow_d(double **a, size_t n) {
  free(*a);
  *a = aligned_alloc(64, ((n * sizeof(double)) + 63) & ~(size_t)63);
  return *a != NULL;
}

dx_status dx_contacts_reserve_slots(dx_world *w, size_t n, dx_error *err) {
  if (n <= w->inc_cap && w->bminx) return DX_OK;
  /* contents not kept: the rebuild (or the caller) writes them all */
  int ok = grow_d(&w->bminx, n + 1) & grow_d(&w->bminy, n + 1) & grow_d(&w->bmaxx, n + 1) &
           grow_d(&w->bmaxy, n + 1) & grow_d(&w->bx0, n + 1) & grow_d(&w->by0, n + 1) &
           grow_d(&w->bth0, n + 1);
  free(w->bskip);
  w->bskip = malloc(n + 1);
  free(w->inc_off);
  w->inc_off = malloc((n + 2) * sizeof(int32_t));
  if (!ok || !w->bskip || !w->inc_off)
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (broad phase boxes, %zu particles)", n);
  w->inc_cap = n;
  return DX_OK;
}

/* Boxes of the world-frame vertices inflated by skin/2 on each side: two
 * particles that each move less than skin/2 cannot meet unseen. */
static dx_status make_boxes(dx_world *w, dx_error *err) {
  size_t n = w->p.count;
  DX_CHECK(dx_contacts_reserve_slots(w, n, err));
  const double h = 0.5 * w->skin;
  /* each particle's box on its own: the same values for any thread count.
   * The boxes are indexed by rank (position in the id order), so the broad
   * phase's pairs come out sorted by id; the rebuild reference (bx0, ...)
   * stays per slot */
  const int32_t *rank = w->rank;
#pragma omp parallel for schedule(static, 4096) if (n >= DX_OMP_MIN_ENGINE)
  for (size_t k = 0; k < n; k++) {
    const int32_t r = rank[k];
    int32_t b = w->p.vert_begin[k], m = w->p.vert_count[k];
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int32_t q = b; q < b + m; q++) {
      x0 = fmin(x0, w->v.wx[q]);
      x1 = fmax(x1, w->v.wx[q]);
      y0 = fmin(y0, w->v.wy[q]);
      y1 = fmax(y1, w->v.wy[q]);
    }
    w->bminx[r] = x0 - h;
    w->bminy[r] = y0 - h;
    w->bmaxx[r] = x1 + h;
    w->bmaxy[r] = y1 + h;
    w->bskip[r] = (w->p.flags[k] & DX_PF_KINEMATIC) != 0;
    w->bx0[k] = w->p.x[k];
    w->by0[k] = w->p.y[k];
    w->bth0[k] = w->p.theta[k];
  }
  return DX_OK;
}

bool dx_contacts_moved(const dx_world *w, const double *x0, const double *y0, const double *th0,
                       double lim) {
  const dx_particles *p = &w->p;
  const size_t n = p->count;
  /* runs every step over every particle: on a large world a serial scan
   * (hypot is ~20 ns) would be a tenth of a 2-thread step.  The answer is
   * an OR, the same for any split of the range. */
  int moved = 0;
#pragma omp parallel for schedule(static, 4096) reduction(| : moved) if (n >= DX_OMP_MIN_ENGINE)
  for (size_t k = 0; k < n; k++) {
    const double dx = p->x[k] - x0[k], dy = p->y[k] - y0[k];
    const double r = p->radius[k] * fabs(p->theta[k] - th0[k]);
    /* hypot(dx, dy) <= |dx| + |dy|: below the limit by more than a few
     * ulps (hypot's error is under one), the exact test could not say
     * "moved" either, and hypot (~20 ns) is not needed */
    if ((fabs(dx) + fabs(dy) + r) * (1 + 0x1p-48) <= lim) continue;
    moved |= hypot(dx, dy) + r > lim;
  }
  return moved != 0;
}

bool dx_contacts_stale(const dx_world *w) {
  return dx_contacts_moved(w, w->bx0, w->by0, w->bth0, 0.5 * w->skin);
}

/* Contact parameters of a pair from the two materials: the arithmetic mean
 * of the stiffnesses (equal materials: the material's own value, as in
 * Table 3), mu' against a wall, and the viscous coefficient 2 beta
 * sqrt(m_eff kn).  The scene's kn and ks are per unit out-of-plane thickness
 * (docs/scene-format.md), as the world's masses and forces are: the
 * thickness never enters the dynamics. */
/* 2 beta sqrt(m_eff kn) of contact k between materials a and b (a wall's
 * side takes the particle's material: the caller's a, b). */
static double viscous_coef(const dx_world *w, size_t k, const dx_material *a, const dx_material *b,
                           double kn) {
  int32_t i = w->c.i[k], j = w->c.j[k];
  int wi = (w->p.flags[i] & DX_PF_KINEMATIC) != 0, wj = (w->p.flags[j] & DX_PF_KINEMATIC) != 0;
  double beta = 0.5 * (a->viscous + b->viscous);
  double mi = w->p.mass[i], mj = w->p.mass[j];
  double meff = wi ? mj : (wj ? mi : mi * mj / (mi + mj));
  return beta > 0 ? 2.0 * beta * sqrt(meff * kn) : 0.0;
}

/* The two materials of contact k: against a wall the particle's own
 * material decides. */
static void pair_materials(const dx_world *w, size_t k, const dx_material **a, const dx_material **b) {
  const dx_scene *s = w->scene;
  int32_t i = w->c.i[k], j = w->c.j[k];
  *a = &s->materials[w->p.material[i]], *b = &s->materials[w->p.material[j]];
  if (w->p.flags[i] & DX_PF_KINEMATIC) *a = *b;
  if (w->p.flags[j] & DX_PF_KINEMATIC) *b = *a;
}

void dx_contacts_refresh_dissipation(dx_world *w) {
  w->alpha = w->scene->nmaterials > 0 ? w->scene->materials[0].damping : 0.0;
  if (!w->c_cn) return;
  for (size_t k = 0; k < w->c.count; k++) {
    const dx_material *a, *b;
    pair_materials(w, k, &a, &b);
    w->c_cn[k] = viscous_coef(w, k, a, b, w->c_kn[k]);
  }
}

static void pair_params(dx_world *w, size_t k) {
  int32_t i = w->c.i[k], j = w->c.j[k];
  const dx_material *a, *b;
  pair_materials(w, k, &a, &b);
  int wi = (w->p.flags[i] & DX_PF_KINEMATIC) != 0, wj = (w->p.flags[j] & DX_PF_KINEMATIC) != 0;
  double kn = 0.5 * (a->kn + b->kn), ks = 0.5 * (a->ks + b->ks);
  w->c_kn[k] = kn;
  w->c_ks[k] = ks;
  w->c_mu[k] = (wi || wj) ? (wi ? b->mu_wall : a->mu_wall) : fmin(a->mu, b->mu);
  if (w->c_cn) w->c_cn[k] = viscous_coef(w, k, a, b, kn);
  /* energy law reference length: the smaller bounding radius, fixed for the
   * pair's lifetime so W(A) is a true potential */
  double ri = wi ? INFINITY : w->p.radius[i], rj = wj ? INFINITY : w->p.radius[j];
  if (w->c.l0) w->c.l0[k] = fmin(ri, rj);
}

/* The merge key of old contact a: its particles' ranks (positions in the
 * id order), lower first; *flip when the old i is now the higher. */
static inline uint64_t old_key(const dx_world *w, size_t a, bool *flip) {
  return dx_world_pair_key(w, w->c.i[a], w->c.j[a], flip);
}

/* A world with ghosts (one rank's share, engine/par/dist.c): the
 * candidates (and their old contacts src) reordered as the distributed
 * step wants them, each group in key order: the pairs whose lower id is
 * not a ghost (this rank computes them), then those whose lower id is a
 * ghost and higher id is not (another rank computes them and sends the
 * result); pairs of two ghosts are dropped.  scratch: room for 2 nn
 * int32.  Returns the candidates kept; a world without ghosts keeps all,
 * in key order. */
static size_t own_first(dx_world *w, int32_t *src, int32_t *scratch, size_t nn) {
  const int32_t *ord = w->order;
  const uint32_t *fl = w->p.flags;
  int32_t *ci = w->cand.i, *cj = w->cand.j;
  /* one world (no ghost): nothing to do, found by a scan of the particles
   * rather than of the candidates (3 a particle in a dense packing) */
  uint32_t any = 0;
  for (size_t k = 0; k < w->p.count; k++) any |= fl[k];
  if (!(any & DX_PF_GHOST)) return nn;
  size_t n1 = 0, n2 = 0;
  for (size_t k = 0; k < nn; k++)
    if (fl[ord[ci[k]]] & DX_PF_GHOST) {
      if (fl[ord[cj[k]]] & DX_PF_GHOST) n2++;
      else n1++;
    }
  if (!n1 && !n2) return nn;
  const size_t n0 = nn - n1 - n2;
  /* destination of candidate k: own ones from 0, the others from n0; src
   * first, while the pairs still read as they were */
  int32_t *a = scratch, *b = scratch + nn;
  for (int pass = 0; pass < 2; pass++) {
    size_t o0 = 0, o1 = n0;
    for (size_t k = 0; k < nn; k++) {
      const uint32_t gi = fl[ord[ci[k]]] & DX_PF_GHOST;
      if (gi && (fl[ord[cj[k]]] & DX_PF_GHOST)) continue;
      const size_t d = gi ? o1++ : o0++;
      if (pass == 0) a[d] = src[k];
      else a[d] = ci[k], b[d] = cj[k];
    }
    if (pass == 0) memcpy(src, a, (n0 + n1) * sizeof *a);
    else memcpy(ci, a, (n0 + n1) * sizeof *a), memcpy(cj, b, (n0 + n1) * sizeof *b);
  }
  return n0 + n1;
}

dx_status dx_contacts_rebuild(dx_world *w, dx_error *err) {
  /* the id order first: the boxes are laid out by it */
  DX_CHECK(dx_world_sort_ids(w, err));
  DX_CHECK(make_boxes(w, err));
  dx_boxes boxes = {w->p.count, w->bminx, w->bminy, w->bmaxx, w->bmaxy, w->bskip};
  /* Embree's collide has a fixed cost near 1 ms; below a few thousand boxes
   * the sort-and-sweep reference is faster (docs/broad-phase.md).  Both
   * give the same sorted set, so the choice cannot change results. */
  if (w->broad && w->p.count >= DX_BROAD_EMBREE_MIN)
    DX_CHECK(dx_broad_find(w->broad, &boxes, &w->cand, err));
  else
    DX_CHECK(dx_broad_ref(&boxes, &w->cand, err));
  w->broad_builds++;

  /* Merge: the candidates are pairs of ranks (ri < rj) sorted by them, that
   * is by (lower id, higher id); the old list is in the same order unless
   * ids changed (a split gives the parent's slot a new id), when it is
   * sorted here.  src[k] is the old contact of candidate k (or -1), then
   * each history field is gathered through one scratch array: 12 bytes a
   * pair at the peak of a rebuild instead of a new copy of every field (the
   * peak memory of a large world is here). */
  size_t nn = w->cand.count, no = w->c.count;
  int32_t *src = malloc((nn + 1) * sizeof(int32_t));
  double *tmp = malloc((nn + 1) * sizeof(double));
  if (!src || !tmp) {
    free(src), free(tmp);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory merging %zu contacts", nn);
  }
  bool sorted = true, flips = false;
  /* descents: where the key order breaks; cut: the last one */
  size_t descents = 0, cut = 0;
  uint64_t prev = 0;
  for (size_t a = 0; a < no; a++) {
    bool f;
    uint64_t key = old_key(w, a, &f);
    flips |= f;
    if (a > 0 && key <= prev) sorted = false, descents++, cut = a;
    prev = key;
  }
  dx_keyed *ol = NULL;
  if (!sorted) {
    ol = malloc((2 * no + 1) * sizeof *ol);
    if (!ol) {
      free(src), free(tmp);
      return dx_error_set(err, DX_ERR_NOMEM, "out of memory merging %zu contacts", nn);
    }
    dx_keyed *kv = descents == 1 ? ol + no : ol;
    for (size_t a = 0; a < no; a++) {
      bool f;
      kv[a].key = old_key(w, a, &f);
      kv[a].k = (int32_t)a;
    }
    if (descents == 1) {
      /* two runs in key order (a distributed world's list: its own contacts,
       * then those another rank computes, engine/par/dist.c): merged in one
       * pass, where a qsort of 1.5 M keys took 0.2 s of a rebuild */
      size_t x = 0, y = cut, o = 0;
      while (x < cut && y < no) ol[o++] = kv[y].key < kv[x].key ? kv[y++] : kv[x++];
      while (x < cut) ol[o++] = kv[x++];
      while (y < no) ol[o++] = kv[y++];
    } else {
      qsort(ol, no, sizeof *ol, dx_keyed_cmp);
    }
  }
  size_t a = 0;
  for (size_t k = 0; k < nn; k++) {
    const uint64_t key = (uint64_t)(uint32_t)w->cand.i[k] << 32 | (uint32_t)w->cand.j[k];
    bool f;
    if (sorted) {
      while (a < no && old_key(w, a, &f) < key) a++;
      src[k] = a < no && old_key(w, a, &f) == key ? (int32_t)a : -1;
    } else {
      while (a < no && ol[a].key < key) a++;
      src[k] = a < no && ol[a].key == key ? ol[a].k : -1;
    }
  }
  free(ol);
  nn = own_first(w, src, (int32_t *)tmp, nn);
  /* growing keeps the old contents, which the gathers below still read */
  dx_status st = dx_contacts_reserve(w, nn, err);
  if (st == DX_OK && nn > 0) { /* memcpy of 0 bytes from NULL is still undefined */
    double *hist[] = {w->c.ft, w->c.nx, w->c.ny, w->c.hold};
    const int par = nn >= DX_OMP_MIN_ENGINE, nhist = w->c.hold ? 4 : 3;
    for (int f = 0; f < nhist; f++) {
#pragma omp parallel for schedule(static, 4096) if (par)
      for (size_t k = 0; k < nn; k++) tmp[k] = src[k] >= 0 ? hist[f][src[k]] : 0.0;
      /* a pair whose lower id is now the old j (a split renamed the old i):
       * its normal points the other way; ft (along t, on j) and the hold
       * keep their values (the force on the new j is minus the old one,
       * and so is t) */
      if (flips && (f == 1 || f == 2))
        for (size_t k = 0; k < nn; k++) {
          bool fl;
          if (src[k] >= 0 && (old_key(w, (size_t)src[k], &fl), fl)) tmp[k] = -tmp[k];
        }
      memcpy(hist[f], tmp, nn * sizeof(double));
    }
    /* ages through the same scratch (int32 fits a double exactly) */
    for (size_t k = 0; k < nn; k++) tmp[k] = src[k] >= 0 ? (double)w->c.age[src[k]] : 0.0;
    for (size_t k = 0; k < nn; k++) w->c.age[k] = (int32_t)tmp[k];
    /* The narrow phase's memory of a pair that persists (matched by its ids),
     * 0 for a new one.  After a split the pair (i, j) may join other
     * polygons than the key was learned on: harmless, the kernel checks
     * every key on the step's geometry before it uses it, and a key that
     * fails costs the full kernel only. */
    if (w->c.nkey) {
      for (size_t k = 0; k < nn; k++) {
        bool fl = false;
        if (flips && src[k] >= 0) old_key(w, (size_t)src[k], &fl);
        /* learned with the roles the other way round: forgotten */
        tmp[k] = src[k] >= 0 && !fl ? (double)w->c.nkey[src[k]] : 0.0;
      }
      for (size_t k = 0; k < nn; k++) w->c.nkey[k] = (uint16_t)tmp[k];
    }
    w->c.count = nn;
    /* ranks back to slots: i is the particle of the lower id */
    const int32_t *ord = w->order;
#pragma omp parallel for schedule(static, 4096) if (par)
    for (size_t k = 0; k < nn; k++) {
      w->c.i[k] = ord[w->cand.i[k]];
      w->c.j[k] = ord[w->cand.j[k]];
    }
    /* per contact, independent: any thread count gives the same arrays */
#pragma omp parallel for schedule(static, 4096) if (par)
    for (size_t k = 0; k < nn; k++) {
      w->c.area[k] = w->c.fn[k] = 0;
      w->c.px[k] = w->c.py[k] = w->c.chord[k] = 0;
      w->c.slip[k] = 0;
      pair_params(w, k);
    }
  }
  free(src), free(tmp);
  /* the contact list now holds the candidates (c.i, c.j as slots): the broad phase's
   * copy is scratch until the next rebuild (8 bytes a pair) */
  dx_pairs_free(&w->cand);
#ifdef __GLIBC__
  /* A large world's rebuild scratch (broad phase, merge) was tens of MB that
   * glibc keeps in its heap once its mmap threshold has adapted: hand the
   * free pages back, so the resident size between rebuilds is the world's
   * (docs/benchmarks.md, memory at 1 M particles).  Rebuilds are rare; the
   * trim costs far less than the rebuild. */
  if (w->p.count >= DX_TRIM_MIN_PARTICLES) malloc_trim(0);
#endif
  if (st != DX_OK) return st;
  w->c.count = nn;
  return dx_world_incidence(w, err);
}

dx_status dx_contacts_select(dx_world *w, const int32_t *sel, size_t n, dx_error *err) {
  dx_contacts *c = &w->c;
  const size_t nc = c->count;
  void *tmp = malloc((nc + 1) * sizeof(double));
  if (!tmp) return dx_error_set(err, DX_ERR_NOMEM, "out of memory selecting %zu contacts", n);
  /* the gather writes the first n entries from sel (n <= nc) */
  dx_contacts_gather(w, sel, n, tmp);
  free(tmp);
  c->count = n;
  return DX_OK;
}
