/* The distributed world (dist.h, docs/scale-out.md): ownership, ghosts,
 * migration and the per-step exchanges around the world's step parts.
 *
 * The records: a particle travels (migration, ghost creation, the gather)
 * as a prec header and its body-frame vertices; a contact's history
 * travels as an hrec (what dx_contacts_rebuild carries by key); a
 * contact's per-step result as CREC_N doubles.  All are copied as bytes
 * (host byte order: the ranks of one job run one build). */
#include "engine/par/dist.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/bytes.h"
#include "base/error.h"
#include "engine/dem/contacts.h"
#include "engine/par/decomp.h"
#include "kernels/broad.h"

/* ---- records ---------------------------------------------------------------- */

enum { PS_X, PS_Y, PS_TH, PS_VX, PS_VY, PS_OM, PS_FX, PS_FY, PS_TQ, PS_M, PS_I, PS_IM, PS_II,
       PS_A, PS_R, PS_XR, PS_YR, PS_TR, PS_BX, PS_BY, PS_BT, PS_N };

typedef struct prec {
  int32_t id, parent, flags, material, group, crack, nv, owner;
  double s[PS_N];
} prec; /* followed by nv lx, then nv ly */

/* a contact as it lies: its history (what dx_contacts_rebuild carries by
 * key) and, for a layout that keeps the contact list (a checkpoint's), the
 * rest of it */
typedef struct hrec {
  int32_t idi, idj, age, slip;
  double ft, nx, ny, hold, px, py, area, chord, fn, l0, kn, ks, mu, cn;
} hrec;

/* a contact's result of the step: what the law wrote and the resultants read */
enum { CR_NX, CR_NY, CR_PX, CR_PY, CR_AREA, CR_CHORD, CR_FN, CR_FT, CR_HOLD, CR_AGE, CR_SLIP, CREC_N };
/* a ghost's pose of the step */
#define GREC_N 6

/* a contact's key and its place in the pool */
typedef struct dx_keyidx {
  uint64_t key;
  uint32_t idx;
} dx_keyidx;

struct dx_dist {
  const dx_comm *comm;
  int me, P;
  const dx_scene *scene;
  dx_world *w;        /* this rank's: owned and ghost particles, slots in id order */
  dx_world *full;     /* rank 0: the whole world, for gathers */
  size_t ntotal;      /* particles of the whole world (grows with fragments) */
  size_t ref_cap;     /* the local world's reference-pose arrays hold this many */
  dx_decomp dec;
  double built_imb;   /* the decomposition's imbalance when it was built */
  int32_t *owner;     /* per local slot: the owning rank */
  size_t owner_cap;
  size_t nmine;       /* contacts 0 .. nmine-1 are computed here */
  /* the exchange plan, per neighbour q (CSR over nb): ghost poses out (owned
   * slots) and in (ghost slots), contact results out and in (contact
   * indices), each in id (key) order, so both sides list the same items */
  int nnb;
  int *nb;
  int32_t *go_off, *go, *gi_off, *gi, *co_off, *co, *ci_off, *ci;
  double *sbuf, *rbuf;
  size_t sbuf_n, rbuf_n;
  int64_t *wbuf;      /* the walls' forces as bits (group_forces) */
  size_t wcap;
  /* the distributed rebuild's scratch, kept from one rebuild to the next:
   * fresh buffers of this size (tens of MB at 10^5 particles a rank) cost
   * their page faults again at every rebuild */
  dx_keyidx *kv, *kv2; /* the contact pool's order (pool_order) */
  size_t kv_cap;
  dx_bytes_writer mine; /* the records of the particles that stay */
  struct hrec *pool;    /* the contact history */
  size_t pool_cap;
  struct pview *pv, *pv_scratch; /* the records parsed, and sort_views' scratch */
  size_t pv_cap, pv_scratch_cap;
  /* the light rebuild (light_rebuild): the poses each local slot's ghost
   * box was computed at, the local count then (NULL, 0: no layout yet), and
   * where each owned slot went as a ghost (make_plan's lists, by slot) */
  double *gx, *gy, *gth;
  size_t g_cap, layout_n;
  int32_t *gdo, *gd;
  size_t gd_cap;
  int64_t *xw;          /* per particle id: its XFEM weight (dx_dist_set_xfem_dofs) */
  size_t xw_n;
  dx_dist_stats st;
};

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void put_particle(dx_bytes_writer *b, const dx_world *w, size_t k, int32_t owner) {
  const dx_particles *p = &w->p;
  prec r;
  memset(&r, 0, sizeof r);
  r.id = p->id[k], r.parent = p->parent[k], r.flags = (int32_t)(p->flags[k] & ~DX_PF_GHOST);
  r.material = p->material[k], r.group = p->group[k], r.crack = p->crack[k];
  r.nv = p->vert_count[k], r.owner = owner;
  const double *f[PS_N] = {p->x, p->y, p->theta, p->vx, p->vy, p->omega, p->fx, p->fy, p->torque,
                           p->mass, p->inertia, p->inv_mass, p->inv_inertia, p->area, p->radius,
                           w->x_ref, w->y_ref, w->th_ref, w->bx0, w->by0, w->bth0};
  for (int q = 0; q < PS_N; q++) r.s[q] = f[q][k];
  dx_bytes_put(b, &r, sizeof r);
  DX_BYTES_PUT_ARRAY(b, w->v.lx + p->vert_begin[k], r.nv);
  DX_BYTES_PUT_ARRAY(b, w->v.ly + p->vert_begin[k], r.nv);
}

/* A parsed particle record: its header and where its vertices lie. */
typedef struct pview {
  prec r;
  const unsigned char *verts;
} pview;

static dx_status parse_particles(const unsigned char *buf, size_t n, pview **out, size_t *count,
                                 size_t *cap, dx_error *err) {
  dx_bytes_reader rd = dx_bytes_reader_of(buf, n);
  while (dx_bytes_remaining(&rd) > 0) {
    pview v;
    if (!dx_bytes_get(&rd, &v.r, sizeof v.r) || v.r.nv < 3 || v.r.nv > DX_MAX_VERTS)
      return dx_error_set(err, DX_ERR_INTERNAL, "distributed world: a damaged particle record");
    v.verts = dx_bytes_take_array(&rd, 2 * (uint64_t)v.r.nv, sizeof(double));
    if (!v.verts) return dx_error_set(err, DX_ERR_INTERNAL, "distributed world: a short particle record");
    if (*count == *cap) {
      size_t c = *cap ? 2 * *cap : 256;
      pview *q = realloc(*out, c * sizeof *q);
      if (!q) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (particle records)");
      *out = q, *cap = c;
    }
    (*out)[(*count)++] = v;
  }
  return DX_OK;
}

static int cmp_pview(const void *a, const void *b) {
  int32_t x = ((const pview *)a)->r.id, y = ((const pview *)b)->r.id;
  return (x > y) - (x < y);
}

/* pv[0 .. n-1] in id order.  A rebuild's records are mostly in it already
 * (the particles that stay, in the local world's slot order) with a few
 * after them (arrivals, ghosts): those are sorted and merged in, through
 * scratch (n records) instead of a qsort of every ~200-byte record. */
static void sort_views(pview **pv, size_t *cap, pview **scratch, size_t *scap, size_t n) {
  pview *v = *pv, *t = *scratch;
  size_t L = 1;
  while (L < n && v[L - 1].r.id <= v[L].r.id) L++;
  if (L >= n) return;
  qsort(v + L, n - L, sizeof *v, cmp_pview);
  size_t a = 0, b = L, o = 0;
  while (a < L && b < n) t[o++] = v[b].r.id < v[a].r.id ? v[b++] : v[a++];
  while (a < L) t[o++] = v[a++];
  while (b < n) t[o++] = v[b++];
  /* the merged array is the records now (no copy back) */
  size_t c = *cap;
  *pv = t, *scratch = v, *cap = *scap, *scap = c;
}

static uint64_t hkey(int32_t i, int32_t j) {
  return (uint64_t)((uint32_t)i ^ 0x80000000u) << 32 | ((uint32_t)j ^ 0x80000000u);
}

static hrec hist_of(const dx_world *w, size_t m) {
  const dx_contacts *c = &w->c;
  hrec h = {w->p.id[c->i[m]], w->p.id[c->j[m]], c->age[m], c->slip[m], c->ft[m], c->nx[m],
            c->ny[m], c->hold ? c->hold[m] : 0.0, c->px[m], c->py[m], c->area[m], c->chord[m],
            c->fn[m], c->l0 ? c->l0[m] : 0.0, w->c_kn[m], w->c_ks[m], w->c_mu[m],
            w->c_cn ? w->c_cn[m] : 0.0};
  return h;
}

/* The vertex box of a record, inflated by half the skin, the ghost margin
 * (contact.ghost_margin skins: a light rebuild finds candidates among
 * particles that moved up to that far since these boxes) and a margin for
 * the rounding of this transform against the kernel's (the test only
 * needs to be conservative: a ghost too many costs memory, one too few a
 * missed contact). */
static void record_box(const pview *v, double skin, double margin, int at_ref, double box[4]) {
  /* at_ref: at the pose of the last rebuild (a kept contact list's pairs
   * were found with those boxes) */
  const double th = v->r.s[at_ref ? PS_BT : PS_TH];
  const double x0r = v->r.s[at_ref ? PS_BX : PS_X], y0r = v->r.s[at_ref ? PS_BY : PS_Y];
  const double c = cos(th), s = sin(th);
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (int q = 0; q < v->r.nv; q++) {
    double lx, ly;
    memcpy(&lx, v->verts + (size_t)q * sizeof(double), sizeof lx);
    memcpy(&ly, v->verts + (size_t)(v->r.nv + q) * sizeof(double), sizeof ly);
    double x = x0r + c * lx - s * ly, y = y0r + s * lx + c * ly;
    x0 = fmin(x0, x), x1 = fmax(x1, x), y0 = fmin(y0, y), y1 = fmax(y1, y);
  }
  const double h = (0.5 + margin) * skin + 1e-9 * (1 + v->r.s[PS_R]);
  box[0] = x0 - h, box[1] = y0 - h, box[2] = x1 + h, box[3] = y1 + h;
}

static int boxes_meet(const double *a, const double *b) {
  return a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3];
}

/* The ghost rule: a rank whose extents (ne boxes: the union of its free
 * particles' boxes, then each of its walls' own) are ext needs a particle
 * of box `box` when the box meets one of them, and every wall (walls are
 * few, and a protocol reads their poses and moves them on every rank
 * alike). */
static int wanted(const pview *v, const double *box, const double *ext, size_t ne) {
  int meet = (v->r.flags & DX_PF_KINEMATIC) != 0;
  for (size_t q = 0; q < ne && !meet; q++) meet = boxes_meet(box, ext + 4 * q);
  return meet;
}

/* ---- the local world from records ------------------------------------------ */

/* Replaces the local world's particles by the records (sorted by id), the
 * ghosts flagged; owner[] follows. */
static dx_status lay_out(dx_dist *d, pview *v, size_t n, dx_error *err) {
  dx_world *w = d->w;
  if (n > d->ntotal)
    return dx_error_set(err, DX_ERR_INTERNAL, "distributed world: %zu particles on rank %d, more "
                        "than the whole world's %zu", n, d->me, d->ntotal);
  size_t nv = 0;
  for (size_t k = 0; k < n; k++) nv += (size_t)v[k].r.nv;
  w->p.count = 0, w->v.count = 0;
  DX_CHECK(dx_world_reserve(w, n + 1, nv + 1, 0, err));
  DX_CHECK(dx_contacts_reserve_slots(w, n, err));
  if (n + 1 > d->ref_cap) {
    /* the reference poses, sized at creation to the whole world then:
     * fragments may need more (the contents are all written below) */
    double **ra[3] = {&w->x_ref, &w->y_ref, &w->th_ref};
    for (int a = 0; a < 3; a++) {
      free(*ra[a]);
      *ra[a] = aligned_alloc(64, ((n + 1) * sizeof(double) + 63) & ~(size_t)63);
      if (!*ra[a]) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (reference poses)");
    }
    d->ref_cap = n + 1;
  }
  if (n + 1 > d->owner_cap) {
    int32_t *o = realloc(d->owner, (n + 1) * sizeof *o);
    if (!o) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (owners)");
    d->owner = o, d->owner_cap = n + 1;
  }
  dx_particles *p = &w->p;
  double *f[PS_N] = {p->x, p->y, p->theta, p->vx, p->vy, p->omega, p->fx, p->fy, p->torque,
                     p->mass, p->inertia, p->inv_mass, p->inv_inertia, p->area, p->radius,
                     w->x_ref, w->y_ref, w->th_ref, w->bx0, w->by0, w->bth0};
  size_t q = 0;
  for (size_t k = 0; k < n; k++) {
    const prec *r = &v[k].r;
    for (int a = 0; a < PS_N; a++) f[a][k] = r->s[a];
    p->id[k] = r->id, p->parent[k] = r->parent, p->material[k] = r->material;
    p->group[k] = r->group, p->crack[k] = r->crack;
    p->flags[k] = (uint32_t)r->flags | (r->owner != d->me ? DX_PF_GHOST : 0u);
    p->vert_begin[k] = (int32_t)q, p->vert_count[k] = r->nv;
    memcpy(w->v.lx + q, v[k].verts, (size_t)r->nv * sizeof(double));
    memcpy(w->v.ly + q, v[k].verts + (size_t)r->nv * sizeof(double), (size_t)r->nv * sizeof(double));
    d->owner[k] = r->owner;
    q += (size_t)r->nv;
  }
  p->count = n, w->v.count = nv;
  return DX_OK;
}

/* The slot of id in the local world (slots in id order), or -1. */
static int32_t slot_of_id(const dx_world *w, int32_t id) {
  size_t lo = 0, hi = w->p.count;
  while (lo < hi) {
    size_t m = (lo + hi) / 2;
    if (w->p.id[m] < id) lo = m + 1;
    else hi = m;
  }
  return lo < w->p.count && w->p.id[lo] == id ? (int32_t)lo : -1;
}

/* ---- the plan --------------------------------------------------------------- */

static void free_plan(dx_dist *d) {
  free(d->nb), free(d->go_off), free(d->go), free(d->gi_off), free(d->gi);
  free(d->co_off), free(d->co), free(d->ci_off), free(d->ci);
  d->nb = NULL, d->go_off = d->go = d->gi_off = d->gi = NULL;
  d->co_off = d->co = d->ci_off = d->ci = NULL;
  d->nnb = 0;
}

/* CSR of items grouped by rank (item k goes to rank key[k], -1: none), in
 * item order within a rank, over the neighbour list; counts per rank first. */
static dx_status csr_by_rank(const dx_dist *d, const int32_t *key, const int32_t *item, size_t n,
                             const int *nbi, int32_t **off, int32_t **idx, dx_error *err) {
  *off = calloc((size_t)d->nnb + 1, sizeof **off);
  *idx = malloc((n + 1) * sizeof **idx);
  if (!*off || !*idx) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (exchange plan)");
  for (size_t k = 0; k < n; k++)
    if (key[k] >= 0) (*off)[nbi[key[k]] + 1]++;
  for (int q = 0; q < d->nnb; q++) (*off)[q + 1] += (*off)[q];
  int32_t *at = malloc(((size_t)d->nnb + 1) * sizeof *at);
  if (!at) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (exchange plan)");
  memcpy(at, *off, ((size_t)d->nnb + 1) * sizeof *at);
  for (size_t k = 0; k < n; k++)
    if (key[k] >= 0) (*idx)[at[nbi[key[k]]]++] = item[k];
  free(at);
  return DX_OK;
}

/* After the layout and the contact rebuild: keeps the contacts with an owned
 * particle, own ones first; the incidence in partner order; the per-step
 * exchange lists, checked against the other sides' counts. gsent[k] lists
 * (as a bit mask over ranks < 64, or via gdest) where owned slot k went as
 * a ghost. */
static dx_status make_plan(dx_dist *d, const int32_t *gdest_off, const int32_t *gdest,
                           dx_error *err) {
  dx_world *w = d->w;
  dx_contacts *c = &w->c;
  const int me = d->me, P = d->P;
  const size_t nc = c->count, n = w->p.count;
  dx_status st = DX_OK;
  int32_t *sel = malloc((nc + 1) * sizeof *sel);
  int32_t *key = malloc((nc + n + 1) * sizeof *key), *item = malloc((nc + n + 1) * sizeof *item);
  int *nbi = malloc((size_t)P * sizeof *nbi);
  char *isnb = calloc((size_t)P, 1);
  int64_t *cnt = calloc(2 * (size_t)P, sizeof *cnt);
  void *rcv = NULL;
  if (!sel || !key || !item || !nbi || !isnb || !cnt) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (exchange plan)");
    goto done;
  }
  size_t m = 0;
  for (size_t k = 0; k < nc; k++)
    if (d->owner[c->i[k]] == me) sel[m++] = (int32_t)k;
  const size_t nmine = m;
  for (size_t k = 0; k < nc; k++)
    if (d->owner[c->i[k]] != me && d->owner[c->j[k]] == me) sel[m++] = (int32_t)k;
  /* the contact rebuild lays the list out so already (own_first in
   * engine/dem/contacts.c); a list kept from a whole world is not */
  bool same = m == nc;
  for (size_t k = 0; same && k < m; k++) same = sel[k] == (int32_t)k;
  if (!same) DX_GOTO(dx_contacts_select(w, sel, m, err), done);
  d->nmine = nmine;
  if (gdest_off != d->gdo) {
    /* kept for the light rebuilds, which keep the slots and the ghosts */
    const size_t need = n + 1 + (size_t)gdest_off[n];
    if (need > d->gd_cap) {
      int32_t *g = realloc(d->gdo, need * sizeof *g);
      if (!g) {
        st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (ghost lists)");
        goto done;
      }
      d->gdo = g, d->gd_cap = need;
    }
    memcpy(d->gdo, gdest_off, (n + 1) * sizeof *gdest_off);
    d->gd = d->gdo + n + 1;
    if (gdest_off[n]) memcpy(d->gd, gdest, (size_t)gdest_off[n] * sizeof *gdest);
  }
  DX_GOTO(dx_world_incidence_by_partner(w, err), done);
  /* neighbours: every rank with traffic either way */
  free_plan(d);
  for (size_t k = 0; k < nmine; k++)
    if (d->owner[c->j[k]] != me) isnb[d->owner[c->j[k]]] = 1;
  for (size_t k = nmine; k < m; k++) isnb[d->owner[c->i[k]]] = 1;
  for (size_t k = 0; k < n; k++)
    if (d->owner[k] != me) isnb[d->owner[k]] = 1;
  for (int q = 0; q < gdest_off[n]; q++) isnb[gdest[q]] = 1;
  d->nb = malloc(((size_t)P + 1) * sizeof *d->nb);
  if (!d->nb) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (exchange plan)");
    goto done;
  }
  for (int q = 0; q < P; q++) {
    nbi[q] = -1;
    if (isnb[q] && q != me) nbi[q] = d->nnb, d->nb[d->nnb++] = q;
  }
  /* contact results out: own contacts whose j is another rank's */
  for (size_t k = 0; k < nmine; k++) {
    key[k] = d->owner[c->j[k]] != me ? d->owner[c->j[k]] : -1;
    item[k] = (int32_t)k;
  }
  DX_GOTO(csr_by_rank(d, key, item, nmine, nbi, &d->co_off, &d->co, err), done);
  for (size_t k = nmine; k < m; k++) key[k - nmine] = d->owner[c->i[k]], item[k - nmine] = (int32_t)k;
  DX_GOTO(csr_by_rank(d, key, item, m - nmine, nbi, &d->ci_off, &d->ci, err), done);
  /* ghost poses in: the ghosts by owner; out: owned slots by destination */
  for (size_t k = 0; k < n; k++) key[k] = d->owner[k] != me ? d->owner[k] : -1, item[k] = (int32_t)k;
  DX_GOTO(csr_by_rank(d, key, item, n, nbi, &d->gi_off, &d->gi, err), done);
  {
    size_t ng = (size_t)gdest_off[n], g = 0;
    int32_t *k2 = malloc((ng + 1) * sizeof *k2), *i2 = malloc((ng + 1) * sizeof *i2);
    if (!k2 || !i2) {
      free(k2), free(i2);
      st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (exchange plan)");
      goto done;
    }
    for (size_t k = 0; k < n; k++)
      for (int32_t q = gdest_off[k]; q < gdest_off[k + 1]; q++) k2[g] = gdest[q], i2[g++] = (int32_t)k;
    st = csr_by_rank(d, k2, i2, ng, nbi, &d->go_off, &d->go, err);
    free(k2), free(i2);
    if (st != DX_OK) goto done;
  }
  /* each side's counts against the other's: a mismatch is a bug, found here
   * rather than as a hang or garbage in the step's exchanges */
  for (int q = 0; q < d->nnb; q++) {
    int r = d->nb[q];
    cnt[2 * r] = d->go_off[q + 1] - d->go_off[q];
    cnt[2 * r + 1] = d->co_off[q + 1] - d->co_off[q];
  }
  size_t sb[DX_DECOMP_MAX_PARTS], off[DX_DECOMP_MAX_PARTS + 1];
  for (int r = 0; r < P; r++) sb[r] = 2 * sizeof(int64_t);
  {
    double t0 = now_s();
    st = dx_comm_alltoallv(d->comm, cnt, sb, &rcv, off, err);
    d->st.comm_s += now_s() - t0;
  }
  if (st != DX_OK) goto done;
  for (int r = 0; r < P; r++) {
    int64_t g = 0, cc = 0;
    if (r != me) memcpy(&g, (char *)rcv + off[r], 8), memcpy(&cc, (char *)rcv + off[r] + 8, 8);
    int q = nbi[r];
    int64_t gi = q >= 0 ? d->gi_off[q + 1] - d->gi_off[q] : 0;
    int64_t ci = q >= 0 ? d->ci_off[q + 1] - d->ci_off[q] : 0;
    if (r != me && (g != gi || cc != ci)) {
      st = dx_error_set(err, DX_ERR_INTERNAL,
                        "distributed world: rank %d sends %lld ghosts and %lld contacts to rank %d, "
                        "which expects %lld and %lld", r, (long long)g, (long long)cc, me,
                        (long long)gi, (long long)ci);
      goto done;
    }
  }
  /* the step's buffers */
  {
    size_t so = 0, ri = 0;
    for (int q = 0; q < d->nnb; q++) {
      so += (size_t)(d->go_off[q + 1] - d->go_off[q]) * GREC_N + (size_t)(d->co_off[q + 1] - d->co_off[q]) * CREC_N;
      ri += (size_t)(d->gi_off[q + 1] - d->gi_off[q]) * GREC_N + (size_t)(d->ci_off[q + 1] - d->ci_off[q]) * CREC_N;
    }
    free(d->sbuf), free(d->rbuf);
    d->sbuf = malloc((so + 1) * sizeof(double));
    d->rbuf = malloc((ri + 1) * sizeof(double));
    if (!d->sbuf || !d->rbuf) {
      st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (exchange buffers)");
      goto done;
    }
    d->st.step_bytes = (int64_t)(so * sizeof(double));
  }
done:
  free(sel), free(key), free(item), free(nbi), free(isnb), free(cnt), free(rcv);
  return st;
}

/* ---- migration, ghosts, rebuild --------------------------------------------- */

/* Concatenates P writers into one buffer with its per-rank sizes. */
static dx_status flatten(dx_bytes_writer *wr, int P, unsigned char **out, size_t *sizes, dx_error *err) {
  size_t tot = 0;
  for (int r = 0; r < P; r++) {
    if (wr[r].nomem) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (messages)");
    tot += wr[r].n, sizes[r] = wr[r].n;
  }
  *out = malloc(tot + 1);
  if (!*out) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (%zu message bytes)", tot);
  size_t at = 0;
  for (int r = 0; r < P; r++) {
    if (wr[r].n) memcpy(*out + at, wr[r].p, wr[r].n);
    at += wr[r].n;
  }
  return DX_OK;
}

static dx_status exchange(dx_dist *d, dx_bytes_writer *wr, void **rcv, size_t *off, dx_error *err) {
  unsigned char *snd = NULL;
  size_t sizes[DX_DECOMP_MAX_PARTS];
  dx_status st = flatten(wr, d->P, &snd, sizes, err);
  for (int r = 0; r < d->P; r++) {
    if (r != d->me) d->st.rebuild_bytes += (int64_t)sizes[r];
    dx_bytes_writer_free(&wr[r]);
  }
  double t0 = now_s();
  if (st == DX_OK) st = dx_comm_alltoallv(d->comm, snd, sizes, rcv, off, err);
  d->st.comm_s += now_s() - t0;
  free(snd);
  return st;
}

int64_t dx_dist_xfem_weight(const dx_dist *d, int32_t id) {
  return id >= 0 && (size_t)id < d->xw_n ? d->xw[id] : 0;
}

dx_status dx_dist_set_xfem_dofs(dx_dist *d, const int32_t *id, const int32_t *dofs, size_t n,
                                int interval, dx_error *err) {
  int32_t top = -1;
  for (size_t q = 0; q < n; q++) top = id[q] > top ? id[q] : top;
  const size_t need = (size_t)top + 1;
  if (need > d->xw_n) {
    int64_t *x = realloc(d->xw, need * sizeof *x);
    if (!x) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (XFEM weights of %zu ids)", need);
    d->xw = x, d->xw_n = need;
  }
  if (d->xw_n) memset(d->xw, 0, d->xw_n * sizeof *d->xw);
  const double per = DX_DIST_DOF_COST / (interval > 0 ? interval : 1);
  for (size_t q = 0; q < n; q++)
    if (id[q] >= 0 && dofs[q] > 0) d->xw[id[q]] = (int64_t)ceil(dofs[q] * per);
  return DX_OK;
}

/* Each owned particle's cost count: 1 + its candidate contacts + its XFEM
 * weight (breakage over ranks: the checks run on the owner's rank). */
static int64_t cost_of(const dx_dist *d, const dx_world *w, size_t k) {
  return 1 + (int64_t)(w->inc_off[k + 1] - w->inc_off[k]) + dx_dist_xfem_weight(d, w->p.id[k]);
}

static dx_status decompose(dx_dist *d, dx_error *err) {
  dx_world *w = d->w;
  size_t n = 0;
  for (size_t k = 0; k < w->p.count; k++) n += d->owner[k] == d->me;
  double *x = malloc((n + 1) * sizeof *x), *y = malloc((n + 1) * sizeof *y);
  int64_t *c = malloc((n + 1) * sizeof *c);
  dx_status st = DX_OK;
  if (!x || !y || !c) st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (decomposition)");
  size_t m = 0;
  for (size_t k = 0; st == DX_OK && k < w->p.count; k++)
    if (d->owner[k] == d->me) x[m] = w->p.x[k], y[m] = w->p.y[k], c[m++] = cost_of(d, w, k);
  double t0 = now_s();
  double imb = INFINITY;
  if (st == DX_OK && d->dec.nparts == d->P)
    st = dx_decomp_imbalance(d->comm, &d->dec, m, x, y, c, &imb, NULL, err);
  /* a decomposition is rebuilt when its imbalance passes the threshold and
   * has grown since it was built (a few heavy particles may keep any
   * decomposition above the threshold: building it again at every rebuild
   * would gain nothing) */
  if (st == DX_OK && !(imb <= DX_DIST_REBALANCE) && !(imb <= DX_DIST_REGROW * d->built_imb)) {
    dx_decomp_free(&d->dec);
    st = dx_decomp_build(d->comm, d->P, m, x, y, c, &d->dec, err);
    if (st == DX_OK) st = dx_decomp_imbalance(d->comm, &d->dec, m, x, y, c, &imb, NULL, err);
    d->built_imb = imb;
    d->st.rebalances++;
  }
  d->st.comm_s += now_s() - t0;
  d->st.imbalance = imb;
  free(x), free(y), free(c);
  return st;
}

/* The pool's order by key (pair of ids), stable, in d->kv: a radix sort of
 * (key, index) pairs, 16 bits a pass; nothing to do when the pool is in key
 * order already (a rebuild's pool is mostly the local list, which is: the
 * own contacts, then the others, each run in key order).  Sorting the
 * 144-byte records themselves (qsort) took 60 ms of a 0.4 s distributed
 * rebuild of 150 000 particles. */
static dx_status pool_order(dx_dist *d, const hrec *pool, size_t n, dx_error *err) {
  if (n + 1 > d->kv_cap) {
    free(d->kv), free(d->kv2);
    d->kv = malloc((n + 1) * sizeof *d->kv), d->kv2 = malloc((n + 1) * sizeof *d->kv2);
    d->kv_cap = d->kv && d->kv2 ? n + 1 : 0;
    if (!d->kv_cap) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (contact order)");
  }
  dx_keyidx *a = d->kv, *b = d->kv2;
  bool sorted = true;
  for (size_t q = 0; q < n; q++) {
    a[q].key = hkey(pool[q].idi, pool[q].idj), a[q].idx = (uint32_t)q;
    if (q && a[q].key < a[q - 1].key) sorted = false;
  }
  if (sorted) return DX_OK;
  size_t cnt[1 << 16];
  for (int pass = 0; pass < 4; pass++) {
    const int sh = 16 * pass;
    memset(cnt, 0, sizeof cnt);
    for (size_t q = 0; q < n; q++) cnt[(a[q].key >> sh) & 0xffff]++;
    size_t at = 0;
    for (size_t r = 0; r < (1u << 16); r++) {
      size_t c = cnt[r];
      cnt[r] = at, at += c;
    }
    for (size_t q = 0; q < n; q++) b[cnt[(a[q].key >> sh) & 0xffff]++] = a[q];
    dx_keyidx *t = a;
    a = b, b = t;
  }
  /* four passes: the result is back in d->kv */
  return DX_OK;
}

/* The pool of contacts (ordered by pool_order) as the local world's contact list:
 * both ends present, one owned, each pair once.  keep: the pool is a whole
 * world's list as it lies (a checkpoint's, a fracture stage's), taken
 * whole, parameters included, with no rebuild (the reference poses came
 * with the particles); otherwise the history the local rebuild merges by
 * key into the candidates it finds. */
static dx_status contacts_from_pool(dx_dist *d, hrec *pool, size_t npool, int keep, dx_error *err) {
  dx_world *w = d->w;
  const int me = d->me;
  DX_CHECK(pool_order(d, pool, npool, err));
  DX_CHECK(dx_contacts_reserve(w, npool + 1, err));
  dx_contacts *c = &w->c;
  size_t m = 0;
  /* the pairs in key order: the lower id's slot only moves forward (slots
   * are in id order) */
  size_t si = 0;
  for (size_t q = 0; q < npool; q++) {
    if (q > 0 && d->kv[q].key == d->kv[q - 1].key) continue;
    const hrec *h = &pool[d->kv[q].idx];
    while (si < w->p.count && w->p.id[si] < h->idi) si++;
    int32_t i = si < w->p.count && w->p.id[si] == h->idi ? (int32_t)si : -1;
    int32_t j = slot_of_id(w, h->idj);
    if (i < 0 || j < 0 || (d->owner[i] != me && d->owner[j] != me)) continue;
    c->i[m] = i, c->j[m] = j, c->age[m] = h->age;
    c->ft[m] = h->ft, c->nx[m] = h->nx, c->ny[m] = h->ny;
    if (c->hold) c->hold[m] = h->hold;
    if (c->nkey) c->nkey[m] = 0;
    if (keep) {
      /* the contact as the whole world had it, its parameters included (a
       * protocol may have set its friction) */
      c->slip[m] = (uint8_t)h->slip, c->px[m] = h->px, c->py[m] = h->py;
      c->area[m] = h->area, c->chord[m] = h->chord, c->fn[m] = h->fn;
      if (c->l0) c->l0[m] = h->l0;
      w->c_kn[m] = h->kn, w->c_ks[m] = h->ks, w->c_mu[m] = h->mu;
      if (w->c_cn) w->c_cn[m] = h->cn;
    }
    m++;
  }
  c->count = m;
  w->order_n = 0; /* the slots changed: sort the ids again */
  /* a new BVH every distributed rebuild: the local slots were laid out
   * again (migrants in, ghosts changed), and a refitted tree keeps the old
   * slots' topology with boxes that may now lie far apart, so Embree's
   * collide reports ever more raw pairs (scenes/direct-shear-100k.json on 2
   * ranks, first 100 steps: 0.167 s a step with refits, 0.034 s with a new
   * tree each time; the pairs, and so the results, are the same) */
  if (w->broad) dx_broad_set_update(w->broad, DX_BROAD_REBUILD);
  if (!keep) return dx_contacts_rebuild(w, err);
  DX_CHECK(dx_world_sort_ids(w, err));
  return dx_world_incidence(w, err);
}

/* After a layout (the slots, the ghosts): the poses its ghost boxes were
 * computed at (at_ref: the rebuild reference poses), from which the light
 * rebuilds measure how far the particles moved. */
static dx_status mark_layout(dx_dist *d, int at_ref, dx_error *err) {
  const dx_world *w = d->w;
  const size_t n = w->p.count;
  if (n + 1 > d->g_cap) {
    double **g[3] = {&d->gx, &d->gy, &d->gth};
    for (int a = 0; a < 3; a++) {
      double *q = realloc(*g[a], (n + 1) * sizeof *q);
      if (!q) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (ghost reference poses)");
      *g[a] = q;
    }
    d->g_cap = n + 1;
  }
  memcpy(d->gx, at_ref ? w->bx0 : w->p.x, n * sizeof *d->gx);
  memcpy(d->gy, at_ref ? w->by0 : w->p.y, n * sizeof *d->gy);
  memcpy(d->gth, at_ref ? w->bth0 : w->p.theta, n * sizeof *d->gth);
  d->layout_n = n;
  return DX_OK;
}

/* The distributed rebuild (collective): decomposition if unbalanced,
 * migration with the contact history, ghosts, the local contact rebuild,
 * the plan. */
static dx_status redistribute(dx_dist *d, int keep, dx_error *err) {
  dx_world *w = d->w;
  const int me = d->me, P = d->P;
  const size_t n = w->p.count, nc = w->c.count;
  dx_status st = DX_OK;
  dx_bytes_writer *wr = calloc((size_t)P, sizeof *wr);
  void *rcv = NULL;
  size_t off[DX_DECOMP_MAX_PARTS + 1];
  pview *pv = NULL, *scratch = NULL;
  size_t scap = 0;
  size_t npv = 0, cpv = 0;
  hrec *pool = NULL;
  double *boxes = NULL, *ext = NULL;
  void *extbuf = NULL;
  int32_t *gdest_off = NULL, *gdest = NULL;
  if (!wr) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (messages)");
  if (!keep) DX_GOTO(decompose(d, err), done);
  /* 1. migration: each owned particle whose centroid left the part goes to
   * its new owner with the history of its contacts */
  for (size_t k = 0; k < n; k++) {
    if (d->owner[k] != me) continue;
    int to = dx_decomp_owner(&d->dec, w->p.x[k], w->p.y[k]);
    if (to == me) continue;
    d->st.migrated++;
    put_particle(&wr[to], w, k, to);
  }
  DX_GOTO(exchange(d, wr, &rcv, off, err), done);
  /* the particles that stay, then the arrivals, all as records; the bytes
   * of the staying ones are written into one more writer */
  dx_bytes_writer *mine = &d->mine; /* kept from one rebuild to the next */
  mine->n = 0, mine->nomem = false;
  for (size_t k = 0; k < n; k++)
    if (d->owner[k] == me && dx_decomp_owner(&d->dec, w->p.x[k], w->p.y[k]) == me)
      put_particle(mine, w, k, me);
  if (mine->nomem) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (particle records)");
    goto done;
  }
  /* history: every local contact, and those the arrivals' old owners hold */
  size_t npool = 0, cap = nc + 1;
  if (cap > d->pool_cap) {
    free(d->pool);
    d->pool = malloc(cap * sizeof *d->pool);
    d->pool_cap = d->pool ? cap : 0;
  }
  pool = d->pool, cap = d->pool_cap;
  if (!pool) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (contact history)");
    goto done;
  }
  for (size_t m = 0; m < nc; m++) pool[npool++] = hist_of(w, m);
  {
    /* the migrants' contact histories go to their new owners */
    for (size_t k = 0; k < n; k++) {
      if (d->owner[k] != me) continue;
      int to = dx_decomp_owner(&d->dec, w->p.x[k], w->p.y[k]);
      if (to == me) continue;
      for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
        hrec h = hist_of(w, (size_t)w->inc_idx[q]);
        dx_bytes_put(&wr[to], &h, sizeof h);
      }
    }
    void *hr = NULL;
    size_t hoff[DX_DECOMP_MAX_PARTS + 1];
    st = exchange(d, wr, &hr, hoff, err);
    size_t nh = st == DX_OK ? hoff[P] / sizeof(hrec) : 0;
    if (st == DX_OK && nh) {
      hrec *q = npool + nh + 1 <= cap ? pool : realloc(pool, (npool + nh + 1) * sizeof *q);
      if (!q) st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (contact history)");
      else {
        if (q != pool) d->pool = pool = q, d->pool_cap = cap = npool + nh + 1;
        memcpy(pool + npool, hr, nh * sizeof(hrec));
        npool += nh;
      }
    }
    free(hr);
    if (st != DX_OK) goto done;
  }
  /* room for the particles here now and a margin: the records are parsed
   * without growing the array one doubling at a time */
  if (n + 64 > d->pv_cap) {
    free(d->pv);
    d->pv = malloc((n + 64) * sizeof *d->pv);
    d->pv_cap = d->pv ? n + 64 : 0;
  }
  pv = d->pv, cpv = d->pv_cap;
  st = pv ? DX_OK : dx_error_set(err, DX_ERR_NOMEM, "out of memory (particle records)");
  if (st == DX_OK) st = parse_particles(mine->p, mine->n, &pv, &npv, &cpv, err);
  if (st == DX_OK) st = parse_particles(rcv, off[P], &pv, &npv, &cpv, err);
  /* pv points into mine->p and rcv: both live to the layout below */
  if (st != DX_OK) goto done;
  const size_t nown = npv;
  if (cpv > d->pv_scratch_cap) {
    free(d->pv_scratch);
    d->pv_scratch = malloc(cpv * sizeof *d->pv_scratch);
    d->pv_scratch_cap = d->pv_scratch ? cpv : 0;
  }
  scratch = d->pv_scratch, scap = d->pv_scratch_cap;
  d->pv_scratch = NULL, d->pv_scratch_cap = 0; /* held here until done */
  if (!scratch) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (particle records)");
    goto done;
  }
  sort_views(&pv, &cpv, &scratch, &scap, nown);
  /* 2. the owned particles' boxes (in id order); this rank's extents: the union of its
   * free particles' boxes and each wall's own (a long wall's box would
   * otherwise cover the part) */
  boxes = malloc((4 * nown + 4) * sizeof *boxes);
  ext = malloc((4 * nown + 8) * sizeof *ext);
  gdest_off = calloc(nown + 2, sizeof *gdest_off);
  if (!boxes || !ext || !gdest_off) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (ghost boxes)");
    goto done;
  }
  size_t next = 1;
  ext[0] = ext[1] = INFINITY, ext[2] = ext[3] = -INFINITY;
  for (size_t k = 0; k < nown; k++) {
    record_box(&pv[k], w->skin, d->scene->ghost_margin, keep, boxes + 4 * k);
    if (pv[k].r.flags & DX_PF_KINEMATIC) {
      memcpy(ext + 4 * next, boxes + 4 * k, 4 * sizeof *ext);
      next++;
    } else {
      ext[0] = fmin(ext[0], boxes[4 * k]), ext[1] = fmin(ext[1], boxes[4 * k + 1]);
      ext[2] = fmax(ext[2], boxes[4 * k + 2]), ext[3] = fmax(ext[3], boxes[4 * k + 3]);
    }
  }
  size_t eoff[DX_DECOMP_MAX_PARTS + 1];
  {
    double t0 = now_s();
    st = dx_comm_allgatherv(d->comm, ext, next * 4 * sizeof *ext, &extbuf, eoff, err);
    d->st.comm_s += now_s() - t0;
  }
  if (st != DX_OK) goto done;
  /* 3. ghosts: an owned particle goes to every other rank with an extent
   * its box meets; gdest lists where each went (for the plan) */
  {
    size_t gcap = nown + 16, ng = 0;
    gdest = malloc(gcap * sizeof *gdest);
    if (!gdest) st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (ghost lists)");
    for (size_t k = 0; st == DX_OK && k < nown; k++) {
      gdest_off[k] = (int32_t)ng;
      for (int r = 0; r < P && st == DX_OK; r++) {
        if (r == me) continue;
        const double *e = (const double *)((const char *)extbuf + eoff[r]);
        size_t ne = (eoff[r + 1] - eoff[r]) / (4 * sizeof(double));
        if (!wanted(&pv[k], boxes + 4 * k, e, ne)) continue;
        if (ng == gcap) {
          int32_t *g = realloc(gdest, 2 * gcap * sizeof *g);
          if (!g) {
            st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (ghost lists)");
            break;
          }
          gdest = g, gcap *= 2;
        }
        gdest[ng++] = r;
        /* the record as it lies, owner kept */
        dx_bytes_put(&wr[r], &pv[k].r, sizeof pv[k].r);
        dx_bytes_put(&wr[r], pv[k].verts, 2 * (size_t)pv[k].r.nv * sizeof(double));
      }
    }
    gdest_off[nown] = (int32_t)ng;
  }
  void *grcv = NULL;
  size_t goff[DX_DECOMP_MAX_PARTS + 1];
  if (st == DX_OK) st = exchange(d, wr, &grcv, goff, err);
  if (st == DX_OK) st = parse_particles(grcv, goff[P], &pv, &npv, &cpv, err);
  /* 4. the new local world: owned and ghosts in id order */
  if (st == DX_OK) {
    /* gdest_off is over the owned records in id order; the layout
     * interleaves ghosts, so it is spread to the final slots below */
    if (npv > scap) {
      pview *g = realloc(scratch, npv * sizeof *scratch);
      if (!g) st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (particle records)");
      else scratch = g, scap = npv;
    }
    if (st == DX_OK) sort_views(&pv, &cpv, &scratch, &scap, npv);
    if (st == DX_OK) st = lay_out(d, pv, npv, err);
  }
  free(grcv);
  if (st == DX_OK) st = mark_layout(d, keep, err);
  if (st != DX_OK) goto done;
  {
    /* gdest_off by final slot: owned slots take their lists in order */
    const size_t nl = w->p.count;
    int32_t *o2 = calloc(nl + 2, sizeof *o2);
    if (!o2) {
      st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (ghost lists)");
      goto done;
    }
    size_t r = 0;
    for (size_t k = 0; k < nl; k++) {
      o2[k] = gdest_off[r];
      if (d->owner[k] == me) r++;
    }
    o2[nl] = gdest_off[nown];
    free(gdest_off);
    gdest_off = o2;
  }
  /* the bonds' ends by id in the new slots (-1: not here) */
  for (size_t q = 0; q < w->nbonds; q++) {
    w->bonds[q].a = slot_of_id(w, w->bonds[q].ida);
    w->bonds[q].b = slot_of_id(w, w->bonds[q].idb);
  }
  /* 5. the history pool as this world's contacts, then (no keep) the
   * local rebuild merges it by key */
  dx_world_step_transform(w);
  DX_GOTO(contacts_from_pool(d, pool, npool, keep, err), done);
  DX_GOTO(make_plan(d, gdest_off, gdest ? gdest : (int32_t[1]){0}, err), done);
  d->st.rebuilds++;
done:
  for (int r = 0; r < P; r++) dx_bytes_writer_free(&wr[r]);
  /* the scratch stays for the next rebuild (parse_particles may have grown pv) */
  if (pv) d->pv = pv, d->pv_cap = cpv;
  if (scratch) free(d->pv_scratch), d->pv_scratch = scratch, d->pv_scratch_cap = scap;
  free(wr), free(rcv), free(boxes), free(ext), free(extbuf);
  free(gdest_off), free(gdest);
  return st;
}

/* The local world again from the whole world that every rank holds alike
 * (d->full, after a fracture stage ran on it: splits, new contacts, holds,
 * bonds, dt).  Every rank knows every particle, so it finds by itself what
 * it owns (the current decomposition), its extents and everyone's, its
 * ghosts (boxes at the rebuild reference poses, as a kept list needs: the
 * split's rebuild set them) and where its particles are ghosts; the whole
 * world's contacts and bonds are kept.  Collective only through the plan's
 * count check. */
dx_status dx_dist_layout_from_whole(dx_dist *d, dx_error *err) {
  const dx_world *W = d->full;
  dx_world *w = d->w;
  if (!W) return dx_error_set(err, DX_ERR_INTERNAL, "distributed world: no whole world to lay out from");
  const int me = d->me, P = d->P;
  const size_t n = W->p.count;
  dx_status st = DX_OK;
  dx_bytes_writer all = {0};
  pview *pv = NULL, *loc = NULL;
  size_t npv = 0, cpv = 0, nloc = 0;
  int32_t *own = malloc((n + 1) * sizeof *own), *gdest = NULL, *gdest_off = NULL;
  double *box = malloc((4 * n + 4) * sizeof *box), *ext = malloc(4 * ((size_t)P + 1) * sizeof *ext);
  hrec *pool = malloc((W->c.count + 1) * sizeof *pool);
  if (!own || !box || !ext || !pool) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (layout from the whole world)");
    goto done;
  }
  if (n > d->ntotal) d->ntotal = n; /* fragments: the share may grow with them */
  for (size_t k = 0; k < n; k++) put_particle(&all, W, k, 0);
  if (all.nomem) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (particle records)");
    goto done;
  }
  DX_GOTO(parse_particles(all.p, all.n, &pv, &npv, &cpv, err), done);
  /* in id order (a split gives a parent's slot a new id): the share's slots
   * follow it */
  if (npv) qsort(pv, npv, sizeof *pv, cmp_pview);
  /* owners, boxes at the reference poses, each rank's extent of free
   * particles (walls are on every rank, and their own boxes count as
   * extents of their owner) */
  for (int r = 0; r < P; r++) ext[4 * r] = ext[4 * r + 1] = INFINITY, ext[4 * r + 2] = ext[4 * r + 3] = -INFINITY;
  for (size_t k = 0; k < npv; k++) {
    own[k] = dx_decomp_owner(&d->dec, pv[k].r.s[PS_X], pv[k].r.s[PS_Y]);
    pv[k].r.owner = own[k];
    record_box(&pv[k], W->skin, d->scene->ghost_margin, 1, box + 4 * k);
    if (pv[k].r.flags & DX_PF_KINEMATIC) continue;
    double *e = ext + 4 * own[k];
    e[0] = fmin(e[0], box[4 * k]), e[1] = fmin(e[1], box[4 * k + 1]);
    e[2] = fmax(e[2], box[4 * k + 2]), e[3] = fmax(e[3], box[4 * k + 3]);
  }
  /* each rank's extents as the rebuild exchanges them: its free particles'
   * union, then its walls' own boxes (el, by rank through eo) */
  size_t nwall = 0;
  for (size_t k = 0; k < npv; k++) nwall += (pv[k].r.flags & DX_PF_KINEMATIC) != 0;
  double *el = malloc(4 * ((size_t)P + nwall + 1) * sizeof *el);
  size_t *eo = calloc((size_t)P + 1, sizeof *eo);
  gdest_off = calloc(npv + 2, sizeof *gdest_off);
  gdest = malloc((npv * (size_t)P + 1) * sizeof *gdest);
  loc = malloc((npv + 1) * sizeof *loc);
  if (!el || !eo || !gdest_off || !gdest || !loc) {
    free(el), free(eo);
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (layout from the whole world)");
    goto done;
  }
  size_t ne = 0;
  for (int r = 0; r < P; r++) {
    eo[r] = ne;
    memcpy(el + 4 * ne++, ext + 4 * r, 4 * sizeof *el);
    for (size_t k = 0; k < npv; k++)
      if ((pv[k].r.flags & DX_PF_KINEMATIC) && own[k] == r) memcpy(el + 4 * ne++, box + 4 * k, 4 * sizeof *el);
  }
  eo[P] = ne;
  /* particle k is needed on rank r: its owner, and the ranks the rebuild's
   * rule names (wanted) */
  size_t ng = 0;
  for (size_t k = 0; k < npv; k++) {
    for (int r = 0; r < P; r++) {
      if (own[k] != r && !wanted(&pv[k], box + 4 * k, el + 4 * eo[r], eo[r + 1] - eo[r])) continue;
      if (r == me) loc[nloc++] = pv[k];
      else if (own[k] == me) gdest[ng++] = r;
    }
    gdest_off[k + 1] = (int32_t)ng;
  }
  free(el), free(eo);
  DX_GOTO(lay_out(d, loc, nloc, err), done);
  DX_GOTO(mark_layout(d, 1, err), done);
  {
    /* the destinations by local slot (slots and records both in id order) */
    int32_t *o3 = calloc(w->p.count + 2, sizeof *o3);
    if (!o3) {
      st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (ghost lists)");
      goto done;
    }
    size_t q = 0, m = 0;
    for (size_t k = 0; k < w->p.count; k++) {
      while (pv[q].r.id != w->p.id[k]) q++;
      o3[k] = (int32_t)m;
      if (d->owner[k] == me)
        for (int32_t e = gdest_off[q]; e < gdest_off[q + 1]; e++) gdest[m++] = gdest[e];
    }
    o3[w->p.count] = (int32_t)m;
    free(gdest_off);
    gdest_off = o3;
  }
  dx_world_step_transform(w);
  for (size_t m = 0; m < W->c.count; m++) pool[m] = hist_of(W, m);
  DX_GOTO(contacts_from_pool(d, pool, W->c.count, 1, err), done);
  /* the split's bonds: each rank the bonds of its particles, by slot (-1
   * where a fragment is not here), in the whole world's order */
  w->nbonds = 0;
  for (size_t q = 0; q < W->nbonds; q++) {
    /* every bond on every rank (they are few and short-lived): a fragment
     * may migrate to a rank that holds neither end now */
    dx_bond b = W->bonds[q];
    b.ida = W->p.id[W->bonds[q].a], b.idb = W->p.id[W->bonds[q].b];
    b.a = dx_world_slot_of_id(w, b.ida);
    b.b = dx_world_slot_of_id(w, b.idb);
    DX_GOTO(dx_world_add_bond(w, &b, err), done);
  }
  /* dt after the fragments, and the splits' rebuilds in the count */
  w->dt = W->dt;
  w->broad_builds = W->broad_builds;
  DX_GOTO(make_plan(d, gdest_off, gdest, err), done);
done:
  dx_bytes_writer_free(&all);
  free(pv), free(loc), free(own), free(box), free(ext), free(pool), free(gdest), free(gdest_off);
  return st;
}

/* ---- the step --------------------------------------------------------------- */

static dx_status exchange_step(dx_dist *d, int ghosts, dx_error *err) {
  dx_world *w = d->w;
  dx_contacts *c = &w->c;
  dx_particles *p = &w->p;
  const int nn = d->nnb;
  if (nn == 0) return DX_OK;
  const void *sp[DX_DECOMP_MAX_PARTS];
  void *rp[DX_DECOMP_MAX_PARTS];
  size_t sb[DX_DECOMP_MAX_PARTS], rb[DX_DECOMP_MAX_PARTS];
  double *s = d->sbuf, *r = d->rbuf;
  const int32_t *oo = ghosts ? d->go_off : d->co_off, *oi = ghosts ? d->gi_off : d->ci_off;
  const int32_t *lo = ghosts ? d->go : d->co, *li = ghosts ? d->gi : d->ci;
  const int rn = ghosts ? GREC_N : CREC_N;
  for (int q = 0; q < nn; q++) {
    sp[q] = s, rp[q] = r;
    for (int32_t e = oo[q]; e < oo[q + 1]; e++) {
      const int32_t k = lo[e];
      if (ghosts) {
        s[0] = p->x[k], s[1] = p->y[k], s[2] = p->theta[k];
        s[3] = p->vx[k], s[4] = p->vy[k], s[5] = p->omega[k];
      } else {
        s[CR_NX] = c->nx[k], s[CR_NY] = c->ny[k], s[CR_PX] = c->px[k], s[CR_PY] = c->py[k];
        s[CR_AREA] = c->area[k], s[CR_CHORD] = c->chord[k], s[CR_FN] = c->fn[k], s[CR_FT] = c->ft[k];
        s[CR_HOLD] = c->hold ? c->hold[k] : 0.0, s[CR_AGE] = c->age[k], s[CR_SLIP] = c->slip[k];
      }
      s += rn;
    }
    sb[q] = (size_t)(oo[q + 1] - oo[q]) * (size_t)rn * sizeof(double);
    rb[q] = (size_t)(oi[q + 1] - oi[q]) * (size_t)rn * sizeof(double);
    r += (size_t)(oi[q + 1] - oi[q]) * (size_t)rn;
  }
  double t0 = now_s();
  DX_CHECK(dx_comm_neighbors(d->comm, nn, d->nb, sp, sb, rp, rb, err));
  d->st.comm_s += now_s() - t0;
  r = d->rbuf;
  for (int q = 0; q < nn; q++)
    for (int32_t e = oi[q]; e < oi[q + 1]; e++) {
      const int32_t k = li[e];
      if (ghosts) {
        p->x[k] = r[0], p->y[k] = r[1], p->theta[k] = r[2];
        p->vx[k] = r[3], p->vy[k] = r[4], p->omega[k] = r[5];
      } else {
        c->nx[k] = r[CR_NX], c->ny[k] = r[CR_NY], c->px[k] = r[CR_PX], c->py[k] = r[CR_PY];
        c->area[k] = r[CR_AREA], c->chord[k] = r[CR_CHORD], c->fn[k] = r[CR_FN], c->ft[k] = r[CR_FT];
        if (c->hold) c->hold[k] = r[CR_HOLD];
        c->age[k] = (int32_t)r[CR_AGE], c->slip[k] = (uint8_t)r[CR_SLIP];
      }
      r += rn;
    }
  return DX_OK;
}

/* The walls' group forces over the ranks, added from zero in wall-id order
 * as the serial boundary stage adds them.  Every rank holds every wall
 * (w->kin, in id order) and only the owner has its resultant: each entry is
 * sent as the bits of the owner's double, every other rank adding 0, so an
 * integer sum gives the owner's value exactly, with no allocation (a step's
 * hot path). */
static dx_status group_forces(dx_dist *d, dx_error *err) {
  dx_world *w = d->w;
  const size_t n = w->nkin;
  if (2 * n > d->wcap) {
    free(d->wbuf);
    d->wbuf = malloc(2 * n * sizeof *d->wbuf);
    d->wcap = d->wbuf ? 2 * n : 0;
    if (!d->wbuf) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (wall forces)");
  }
  int64_t *b = d->wbuf;
  for (size_t r = 0; r < n; r++) {
    const int32_t k = w->kin[r];
    b[2 * r] = b[2 * r + 1] = 0;
    if (d->owner[k] != d->me) continue;
    memcpy(&b[2 * r], &w->p.fx[k], sizeof(double));
    memcpy(&b[2 * r + 1], &w->p.fy[k], sizeof(double));
  }
  double t0 = now_s();
  DX_CHECK(dx_comm_allreduce_i64(d->comm, b, (int)(2 * n), DX_COMM_SUM, err));
  d->st.comm_s += now_s() - t0;
  for (int g = 0; g < w->ngroups; g++) w->groups[g].force[0] = w->groups[g].force[1] = 0;
  for (size_t r = 0; r < n; r++) {
    const int32_t k = w->kin[r];
    double fx, fy;
    memcpy(&fx, &b[2 * r], sizeof fx);
    memcpy(&fy, &b[2 * r + 1], sizeof fy);
    for (int g = 0; g < w->ngroups; g++) {
      dx_wall_group *gr = &w->groups[g];
      if ((uint32_t)w->p.group[k] != gr->id) continue;
      gr->force[0] += fx;
      gr->force[1] += fy;
      break;
    }
  }
  return DX_OK;
}

dx_status dx_dist_agree(const dx_comm *c, dx_status mine, dx_error *err) {
  const int me = dx_comm_rank(c), P = dx_comm_size(c);
  int64_t who = mine != DX_OK ? me : P;
  DX_CHECK(dx_comm_allreduce_i64(c, &who, 1, DX_COMM_MIN, err));
  if (who == P) return DX_OK;
  dx_error e = {0};
  if (who == me && err) e = *err;
  if (who == me && !err) e.status = mine;
  DX_CHECK(dx_comm_bcast(c, &e, sizeof e, (int)who, err));
  if (who != me) {
    if (err) *err = e;
    dx_error_prefix(err, "rank %d", (int)who);
  }
  return e.status != DX_OK ? e.status : DX_ERR_INTERNAL;
}

static dx_status agree(dx_dist *d, dx_status mine, dx_error *err) {
  return dx_dist_agree(d->comm, mine, err);
}

/* Whether this rank's layout still holds every ghost a contact rebuild
 * needs now: no local particle's vertices moved more than the ghost margin
 * since the ghost boxes were computed, and no particle came or went.  (A
 * ghost's boxes and poses are its owner's, so its owner finds the same:
 * the decision is a MAX over the ranks.) */
static int layout_holds(const dx_dist *d) {
  const dx_world *w = d->w;
  if (!d->gx || w->p.count != d->layout_n) return 0;
  return !dx_contacts_moved(w, d->gx, d->gy, d->gth, d->scene->ghost_margin * w->skin);
}

/* The light rebuild (collective through the plan's count check): the
 * slots, owners and ghosts stay; the local world's contact rebuild finds
 * the candidates, which by the ghost margin are every pair with an owned
 * particle, and the plan's contact lists follow.  What it saves against
 * redistribute: the records of every staying particle, the history pool,
 * the new layout, the new BVH (the slots did not change, so the broad
 * phase refits as one world's does) and the narrow phase's memory. */
static dx_status light_rebuild(dx_dist *d, dx_error *err) {
  dx_world *w = d->w;
  if (w->broad) dx_broad_set_update(w->broad, DX_BROAD_AUTO);
  DX_CHECK(dx_contacts_rebuild(w, err));
  DX_CHECK(make_plan(d, d->gdo, d->gd, err));
  d->st.rebuilds++, d->st.light_rebuilds++;
  return DX_OK;
}

static dx_status step_once(dx_dist *d, dx_error *err) {
  dx_world *w = d->w;
  dx_world_step_transform(w);
  /* [0]: a rebuild is due; [1]: some rank's layout no longer holds */
  int64_t due[2] = {dx_contacts_stale(w), 0};
  if (due[0]) due[1] = !layout_holds(d);
  double t0 = now_s();
  DX_CHECK(dx_comm_allreduce_i64(d->comm, due, 2, DX_COMM_MAX, err));
  d->st.comm_s += now_s() - t0;
  if (due[0]) DX_TIMED(&w->prof, "rebuild", DX_CHECK(due[1] ? redistribute(d, 0, err) : light_rebuild(d, err)));
  dx_world_step_contacts(w, d->nmine);
  DX_CHECK(exchange_step(d, 0, err));
  dx_world_step_resultants(w);
  if (w->ngroups) DX_CHECK(group_forces(d, err));
  dx_world_step_advance(w);
  return exchange_step(d, 1, err);
}

dx_status dx_dist_step(dx_dist *d, int64_t n, dx_error *err) {
  if (n < 0) return dx_error_set(err, DX_ERR_ARGUMENT, "negative step count %lld", (long long)n);
  for (int64_t k = 0; k < n; k++) {
    DX_CHECK(step_once(d, err));
    if ((d->w->step & 255) == 0) DX_CHECK(agree(d, dx_world_check_finite(d->w, err), err));
  }
  return DX_OK;
}

/* ---- creation ----------------------------------------------------------------- */

dx_status dx_dist_create_from(const dx_comm *c, dx_world *w, int keep, dx_dist **out,
                              dx_error *err) {
  *out = NULL;
  const dx_scene *scene = w->scene;
  dx_status st = DX_OK;
  if (dx_comm_size(c) > DX_DECOMP_MAX_PARTS)
    st = dx_error_set(err, DX_ERR_UNSUPPORTED, "%d ranks: at most %d", dx_comm_size(c),
                      DX_DECOMP_MAX_PARTS);
  dx_dist *d = st == DX_OK ? calloc(1, sizeof *d) : NULL;
  if (st == DX_OK && !d) st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (distributed world)");
  if (st != DX_OK) {
    dx_world_destroy(w);
    return st;
  }
  d->comm = c, d->me = dx_comm_rank(c), d->P = dx_comm_size(c), d->scene = scene;
  d->w = w;
  const size_t n = w->p.count;
  const int64_t builds = w->broad_builds;
  d->ntotal = n, d->ref_cap = n + 1;
  d->owner = malloc((n + 1) * sizeof *d->owner);
  d->owner_cap = n + 1;
  if (!d->owner) st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (owners)");
  /* the first decomposition: the points split over the ranks by slot, so
   * the collective build sees each point once */
  for (size_t k = 0; st == DX_OK && k < n; k++) d->owner[k] = (int32_t)(k % (size_t)d->P);
  if (st == DX_OK) st = decompose(d, err);
  /* then every particle is its part's: none migrates, each rank keeps its
   * own, and the ghosts and the plan come from the general rebuild */
  for (size_t k = 0; st == DX_OK && k < n; k++)
    d->owner[k] = dx_decomp_owner(&d->dec, w->p.x[k], w->p.y[k]);
  if (st == DX_OK) st = redistribute(d, keep, err);
  /* the layout's rebuild finds the candidates the whole world holds now
   * (the same boxes): it is not one of the run's rebuilds */
  w->broad_builds = builds;
  dx_status ok = agree(d, st, err);
  if (st == DX_OK) st = ok;
  if (st != DX_OK) {
    dx_dist_destroy(d);
    return st;
  }
  *out = d;
  return DX_OK;
}

dx_status dx_dist_create(const dx_comm *c, const dx_scene *scene, dx_dist **out, dx_error *err) {
  *out = NULL;
  if (scene->shear.enabled)
    return dx_error_set(err, DX_ERR_UNSUPPORTED,
                        "scene '%s' has a shear box: its distributed world comes with the "
                        "simulation (dx_run_scene_ranks)", scene->name);
  /* every rank builds the whole world as one process would (so the start,
   * the initial-overlap resolution included, is the serial one), then keeps
   * its share: a start of O(N) memory per rank, once */
  dx_world *w = NULL;
  dx_status st = dx_world_create(scene, &w, err);
  /* every rank loads the same scene: a rank that failed (out of memory,
   * most likely) says so to the others */
  st = dx_dist_agree(c, st, err);
  if (st != DX_OK) {
    dx_world_destroy(w);
    return st;
  }
  return dx_dist_create_from(c, w, 0, out, err);
}

void dx_dist_set_whole_all(dx_dist *d, dx_world *whole) {
  dx_world_destroy(d->full);
  d->full = whole;
}

dx_world *dx_dist_whole(dx_dist *d) { return d->full; }

dx_world *dx_dist_take_whole(dx_dist *d) {
  dx_world *f = d->full;
  d->full = NULL;
  return f;
}

void dx_dist_set_whole(dx_dist *d, dx_world *whole) {
  if (d->me == 0 && !d->full) d->full = whole;
  else dx_world_destroy(whole);
}

void dx_dist_destroy(dx_dist *d) {
  if (!d) return;
  dx_world_destroy(d->w);
  dx_world_destroy(d->full);
  dx_decomp_free(&d->dec);
  free_plan(d);
  free(d->owner), free(d->sbuf), free(d->rbuf), free(d->wbuf), free(d->kv), free(d->kv2);
  dx_bytes_writer_free(&d->mine);
  free(d->pool), free(d->pv), free(d->pv_scratch), free(d->xw), free(d->gdo);
  free(d->gx), free(d->gy), free(d->gth);
  free(d);
}

dx_world *dx_dist_local(dx_dist *d) { return d->w; }
const dx_comm *dx_dist_comm(const dx_dist *d) { return d->comm; }
int dx_dist_owner_of(const dx_dist *d, double x, double y) { return dx_decomp_owner(&d->dec, x, y); }
size_t dx_dist_computed(const dx_dist *d) { return d->nmine; }

void dx_dist_stats_get(const dx_dist *d, dx_dist_stats *st) {
  *st = d->st;
  st->owned = st->ghosts = 0;
  for (size_t k = 0; k < d->w->p.count; k++) {
    if (d->owner[k] == d->me) st->owned++;
    else st->ghosts++;
  }
  st->contacts = (int64_t)d->w->c.count;
  st->computed = (int64_t)d->nmine;
}

/* ---- the whole state ------------------------------------------------------------ */

/* what the gather and the hash read of a particle and of a contact */
/* x y theta vx vy omega fx fy torque, then what a checkpoint of the
 * gathered world saves besides: the reference poses, the rebuild's */
enum { GP_N = 15 };
typedef struct gp {
  int32_t id, group;
  uint32_t flags, pad;
  double s[GP_N];
} gp;
enum { GC_NX, GC_NY, GC_PX, GC_PY, GC_AREA, GC_CHORD, GC_FN, GC_FT, GC_L0, GC_HOLD, GC_KN, GC_KS,
       GC_MU, GC_CN, GC_N };
typedef struct gc {
  int32_t idi, idj, age, slip;
  double s[GC_N];
} gc;

static int cmp_gp(const void *a, const void *b) {
  int32_t x = ((const gp *)a)->id, y = ((const gp *)b)->id;
  return (x > y) - (x < y);
}
static int cmp_gc(const void *a, const void *b) {
  uint64_t x = hkey(((const gc *)a)->idi, ((const gc *)a)->idj);
  uint64_t y = hkey(((const gc *)b)->idi, ((const gc *)b)->idj);
  return (x > y) - (x < y);
}

/* Every owned particle and every computed contact of all ranks, sorted by
 * id and by key (on every rank). */
static dx_status gather_all(dx_dist *d, gp **pp, size_t *np, gc **cc, size_t *nc, dx_error *err) {
  dx_world *w = d->w;
  const dx_particles *p = &w->p;
  const dx_contacts *c = &w->c;
  *pp = NULL, *cc = NULL;
  size_t n = 0;
  for (size_t k = 0; k < p->count; k++) n += d->owner[k] == d->me;
  gp *a = calloc(n + 1, sizeof *a);
  gc *b = calloc(d->nmine + 1, sizeof *b);
  if (!a || !b) {
    free(a), free(b);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (gather)");
  }
  n = 0;
  for (size_t k = 0; k < p->count; k++) {
    if (d->owner[k] != d->me) continue;
    gp e = {p->id[k], p->group[k], p->flags[k] & ~DX_PF_GHOST, 0,
            {p->x[k], p->y[k], p->theta[k], p->vx[k], p->vy[k], p->omega[k], p->fx[k], p->fy[k],
             p->torque[k], w->x_ref[k], w->y_ref[k], w->th_ref[k], w->bx0[k], w->by0[k], w->bth0[k]}};
    a[n++] = e;
  }
  for (size_t k = 0; k < d->nmine; k++) {
    gc e = {p->id[c->i[k]], p->id[c->j[k]], c->age[k], c->slip[k],
            {c->nx[k], c->ny[k], c->px[k], c->py[k], c->area[k], c->chord[k], c->fn[k], c->ft[k],
             c->l0 ? c->l0[k] : 0, c->hold ? c->hold[k] : 0, w->c_kn[k], w->c_ks[k], w->c_mu[k],
             w->c_cn ? w->c_cn[k] : 0}};
    b[k] = e;
  }
  void *ra = NULL, *rb = NULL;
  size_t oa[DX_DECOMP_MAX_PARTS + 1], ob[DX_DECOMP_MAX_PARTS + 1];
  dx_status st = dx_comm_allgatherv(d->comm, a, n * sizeof *a, &ra, oa, err);
  if (st == DX_OK) st = dx_comm_allgatherv(d->comm, b, d->nmine * sizeof *b, &rb, ob, err);
  free(a), free(b);
  if (st != DX_OK) {
    free(ra), free(rb);
    return st;
  }
  *np = oa[d->P] / sizeof(gp), *nc = ob[d->P] / sizeof(gc);
  *pp = ra, *cc = rb;
  if (*np) qsort(*pp, *np, sizeof **pp, cmp_gp);
  if (*nc) qsort(*cc, *nc, sizeof **cc, cmp_gc);
  return DX_OK;
}

dx_status dx_dist_hash(dx_dist *d, uint64_t *hash, dx_error *err) {
  gp *a;
  gc *b;
  size_t na, nb;
  DX_CHECK(gather_all(d, &a, &na, &b, &nb, err));
  /* the bytes of dx_world_hash, in its order */
  uint64_t h = 1469598103934665603ull;
  for (int f = 0; f < 6; f++)
    for (size_t r = 0; r < na; r++) h = dx_fnv1a(h, &a[r].s[f], sizeof(double));
  for (size_t k = 0; k < nb; k++) h = dx_fnv1a(h, &b[k].idi, sizeof(int32_t));
  for (size_t k = 0; k < nb; k++) h = dx_fnv1a(h, &b[k].idj, sizeof(int32_t));
  for (size_t k = 0; k < nb; k++) h = dx_fnv1a(h, &b[k].s[GC_FT], sizeof(double));
  h = dx_fnv1a(h, &d->w->step, sizeof d->w->step);
  free(a), free(b);
  *hash = h;
  return DX_OK;
}

/* Each owned particle's world vertices (id, then wx, wy of its vertices)
 * onto f (rank 0's whole world; NULL elsewhere). */
static dx_status gather_vertices(dx_dist *d, dx_world *f, dx_error *err) {
  const dx_world *w = d->w;
  size_t n = 0;
  for (size_t k = 0; k < w->p.count; k++)
    if (d->owner[k] == d->me) n += 1 + 2 * (size_t)w->p.vert_count[k];
  double *b = malloc((n + 1) * sizeof *b);
  if (!b) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (gather)");
  size_t q = 0;
  for (size_t k = 0; k < w->p.count; k++) {
    if (d->owner[k] != d->me) continue;
    const int32_t v0 = w->p.vert_begin[k], nv = w->p.vert_count[k];
    b[q++] = (double)w->p.id[k];
    memcpy(b + q, w->v.wx + v0, (size_t)nv * sizeof *b), q += (size_t)nv;
    memcpy(b + q, w->v.wy + v0, (size_t)nv * sizeof *b), q += (size_t)nv;
  }
  void *all = NULL;
  size_t off[DX_DECOMP_MAX_PARTS + 1];
  dx_status st = dx_comm_allgatherv(d->comm, b, n * sizeof *b, &all, off, err);
  free(b);
  const double *a = all;
  const size_t na = st == DX_OK ? off[d->P] / sizeof *a : 0;
  for (size_t p = 0; f && p < na;) {
    const int32_t k = dx_world_slot_of_id(f, (int32_t)a[p++]);
    const int32_t v0 = f->p.vert_begin[k], nv = f->p.vert_count[k];
    memcpy(f->v.wx + v0, a + p, (size_t)nv * sizeof *a), p += (size_t)nv;
    memcpy(f->v.wy + v0, a + p, (size_t)nv * sizeof *a), p += (size_t)nv;
  }
  free(all);
  return st;
}

dx_status dx_dist_gather(dx_dist *d, dx_world **fullp, dx_error *err) {
  *fullp = NULL;
  gp *a;
  gc *b;
  size_t na, nb;
  DX_CHECK(gather_all(d, &a, &na, &b, &nb, err));
  dx_status st = DX_OK;
  /* rank 0's whole world, made at the first gather (a run that writes
   * nothing never pays for it); with breakage every rank has one */
  if (d->me == 0 && !d->full) st = dx_world_create(d->scene, &d->full, err);
  dx_world *f = d->full;
  if (f && st == DX_OK) {
    /* the whole world's slots by id (slot = id until a split) */
    if (na != f->p.count) st = dx_error_set(err, DX_ERR_INTERNAL, "gather: %zu particles of %zu", na, f->p.count);
    for (size_t r = 0; st == DX_OK && r < na; r++) {
      const int32_t k = dx_world_slot_of_id(f, a[r].id);
      if (k < 0) {
        st = dx_error_set(err, DX_ERR_INTERNAL, "gather: particle %d not in the whole world", a[r].id);
        break;
      }
      double *dst[GP_N] = {f->p.x, f->p.y, f->p.theta, f->p.vx, f->p.vy, f->p.omega, f->p.fx,
                           f->p.fy, f->p.torque, f->x_ref, f->y_ref, f->th_ref, f->bx0, f->by0,
                           f->bth0};
      for (int q = 0; q < GP_N; q++) dst[q][k] = a[r].s[q];
      f->p.group[k] = a[r].group, f->p.flags[k] = a[r].flags;
    }
    if (st == DX_OK) st = dx_contacts_reserve(f, nb + 1, err);
    if (st == DX_OK) {
      dx_contacts *c = &f->c;
      for (size_t k = 0; k < nb; k++) {
        const gc *e = &b[k];
        c->i[k] = dx_world_slot_of_id(f, e->idi), c->j[k] = dx_world_slot_of_id(f, e->idj);
        c->age[k] = e->age, c->slip[k] = (uint8_t)e->slip;
        c->nx[k] = e->s[GC_NX], c->ny[k] = e->s[GC_NY], c->px[k] = e->s[GC_PX], c->py[k] = e->s[GC_PY];
        c->area[k] = e->s[GC_AREA], c->chord[k] = e->s[GC_CHORD], c->fn[k] = e->s[GC_FN];
        c->ft[k] = e->s[GC_FT];
        if (c->l0) c->l0[k] = e->s[GC_L0];
        if (c->hold) c->hold[k] = e->s[GC_HOLD];
        if (c->nkey) c->nkey[k] = 0;
        f->c_kn[k] = e->s[GC_KN], f->c_ks[k] = e->s[GC_KS], f->c_mu[k] = e->s[GC_MU];
        if (f->c_cn) f->c_cn[k] = e->s[GC_CN];
      }
      c->count = nb;
      /* the split's bonds of the whole world (breakage) aged as every rank
       * aged its copies since the whole world last stepped */
      for (int64_t q = f->step; q < d->w->step && f->nbonds; q++) dx_world_age_bonds(f);
      st = dx_world_incidence(f, err);
      /* the bits of the rebuild reference do not matter to a reader; the
       * time, the step and the groups are every rank's */
      f->t = d->w->t, f->dt = d->w->dt, f->step = d->w->step, f->alpha = d->w->alpha;
      f->skin = d->w->skin;
      memcpy(f->groups, d->w->groups, sizeof f->groups);
      f->broad_builds = d->w->broad_builds;

    }
  }
  free(a), free(b);
  /* the world-frame vertices as the ranks hold them (transformed at the
   * step's start, before the integration moved the poses: what the rows'
   * area and the snapshots of one world read) */
  if (st == DX_OK) st = gather_vertices(d, f, err);
  if (st == DX_OK && d->me == 0) *fullp = f;
  return st;
}

/* ---- whole-world answers ------------------------------------------------------ */

bool dx_dist_owns(const dx_dist *d, size_t k) { return !d || d->owner[k] == d->me; }

size_t dx_dist_own_contacts(const dx_dist *d, const dx_world *w) { return d ? d->nmine : w->c.count; }

typedef struct kv {
  uint64_t key;
  double v;
} kv;

static int cmp_kv(const void *a, const void *b) {
  uint64_t x = ((const kv *)a)->key, y = ((const kv *)b)->key;
  return (x > y) - (x < y);
}

dx_status dx_dist_sum_ordered(const dx_dist *d, const uint64_t *key, const double *v, size_t n,
                              double *sum, dx_error *err) {
  double s = 0;
  if (!d) {
    for (size_t q = 0; q < n; q++) s += v[q];
    *sum = s;
    return DX_OK;
  }
  kv *t = malloc((n + 1) * sizeof *t);
  if (!t) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (ordered sum)");
  for (size_t q = 0; q < n; q++) t[q].key = key[q], t[q].v = v[q];
  void *all = NULL;
  size_t off[DX_DECOMP_MAX_PARTS + 1];
  double t0 = now_s();
  dx_status st = dx_comm_allgatherv(d->comm, t, n * sizeof *t, &all, off, (dx_error *)err);
  ((dx_dist *)d)->st.comm_s += now_s() - t0;
  free(t);
  if (st != DX_OK) return st;
  size_t na = off[d->P] / sizeof(kv);
  kv *a = all;
  if (na) qsort(a, na, sizeof *a, cmp_kv);
  for (size_t q = 0; q < na; q++) s += a[q].v;
  free(all);
  *sum = s;
  return DX_OK;
}

/* The terms of one rank's contacts (contacts) or particles in id order,
 * keyed, then their ordered sum and count over the ranks. */
static dx_status sum_terms(const dx_dist *d, const dx_world *w, dx_dist_term term, int contacts,
                           double *sum, int64_t *n, dx_error *err) {
  const size_t m = contacts ? dx_dist_own_contacts(d, w) : w->p.count;
  uint64_t *key = malloc((m + 1) * sizeof *key);
  double *v = malloc((m + 1) * sizeof *v);
  if (!key || !v) {
    free(key), free(v);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (a sum over the %s)",
                        contacts ? "contacts" : "particles");
  }
  int64_t c = 0;
  for (size_t q = 0; q < m; q++) {
    const size_t k = contacts ? q : dx_world_slot_of(w, q);
    if (!contacts && !dx_dist_owns(d, k)) continue;
    if (!term(w, k, &v[c])) continue;
    key[c++] = contacts ? (uint64_t)(uint32_t)w->p.id[w->c.i[k]] << 32 | (uint32_t)w->p.id[w->c.j[k]]
                        : (uint64_t)(uint32_t)w->p.id[k];
  }
  dx_status st = dx_dist_sum_ordered(d, key, v, (size_t)c, sum, err);
  free(key), free(v);
  if (st == DX_OK) st = dx_dist_sum_i64(d, &c, 1, err);
  if (n) *n = c;
  return st;
}

dx_status dx_dist_sum_contacts(const dx_dist *d, const dx_world *w, dx_dist_term term, double *sum,
                               int64_t *n, dx_error *err) {
  return sum_terms(d, w, term, 1, sum, n, err);
}

dx_status dx_dist_sum_particles(const dx_dist *d, const dx_world *w, dx_dist_term term, double *sum,
                                int64_t *n, dx_error *err) {
  return sum_terms(d, w, term, 0, sum, n, err);
}

dx_status dx_dist_sum_i64(const dx_dist *d, int64_t *v, int n, dx_error *err) {
  return d ? dx_comm_allreduce_i64(d->comm, v, n, DX_COMM_SUM, err) : DX_OK;
}

dx_status dx_dist_any(const dx_dist *d, int *flag, dx_error *err) {
  if (!d) return DX_OK;
  int64_t f = *flag != 0;
  DX_CHECK(dx_comm_allreduce_i64(d->comm, &f, 1, DX_COMM_MAX, err));
  *flag = f != 0;
  return DX_OK;
}

dx_status dx_dist_rebuild_now(dx_dist *d, dx_world *w, dx_error *err) {
  dx_world_step_transform(w);
  if (!d) return dx_contacts_rebuild(w, err);
  return redistribute(d, 0, err);
}
