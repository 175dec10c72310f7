/* Internals shared by the files of engine/breakage (not for other folders):
 * the state behind dx_breakage_state and the helpers more than one of its
 * jobs needs (bodies and their slots, grown arrays, sizes).
 *
 * The helpers are static inline rather than defined in one file: the stage
 * (breakage.c) calls the split (breakage_split.c), which needs new_slot and
 * make_body; defined in breakage.c they would make the two files call each
 * other (tools/check_layers.py forbids call cycles between files). */
#ifndef DX_ENGINE_BREAKAGE_INTERNAL_H
#define DX_ENGINE_BREAKAGE_INTERNAL_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/bytes.h"
#include "base/error.h"
#include "engine/breakage/breakage.h"

/* One particle's check in a stage: filled by its worker, applied serially. */
typedef struct dx_bk_job {
  int32_t k;
  dx_status st;
  dx_error err;
  bool screened, checked, through, skipped;
  bool flawed;             /* a sub-element flaw grew and arrested (cracked, not stored) */
  bool has_cracks;         /* the body holds a crack after the check */
  double p0[2], p1[2];
  int nloads, solves, factors, inits, growths, junctions, runouts;
  int32_t ndof;            /* its body's degrees of freedom after the check (0: no body) */
} dx_bk_job;

/* Where a body slot's body is current over MPI ranks (breakage_ranks.c):
 * at 0 on every rank (as made, read or split alike everywhere), r + 1 on
 * rank r alone (its checker: the other ranks' copies are stale or gone).
 * owed: a body rebuilt here from a record, whose first factorization the
 * original would not have made. */
typedef struct dx_bk_slot {
  int32_t at;
  uint8_t owed;
} dx_bk_slot;

struct dx_breakage_state {
  int nworkers;
  dx_xfem_worker **workers;
  dx_xfem_body **body;     /* slots, indexed by dx_particles.crack */
  size_t nbody, body_cap;
  dx_bk_slot *slot;        /* per body slot (nbody of slot_cap) */
  size_t slot_cap;
  size_t known;            /* particles seen by attach */
  int32_t next_id;
  int32_t *root;           /* per particle index: the original particle's index, -1 for walls */
  size_t root_cap;
  uint8_t *orig_cracked, *orig_broken; /* per original index */
  size_t norig;
  dx_bk_job *jobs;
  size_t jobs_cap;
  dx_breakage_counters ctr;
  dx_breakage_rank_stats rk; /* this rank's (breakage_ranks.c) */
  /* the splits since the list was last emptied (dx_breakage_events) */
  dx_break_event *events;
  size_t nevents, events_cap;
  /* per-split audits (dx_breakage_split_stats): energy change with and
   * without the held forces, chord-to-crack area fraction for the chord
   * cut along and for the entry-exit chord */
  double *audit_e, *audit_e_raw, *audit_area, *audit_area_straight;
  size_t naudit_e, audit_e_cap, audit_e_raw_cap, naudit_area, audit_area_cap,
      audit_area_straight_cap;
  void *nb_scratch;        /* the split's per-neighbour energies (breakage_split.c) */
  size_t nb_cap;
};

/* Equal-area diameter (m) of a particle of area `area` (m^2): the size
 * breakage.min_size is measured in. */
static inline double eq_diameter(double area) { return 2.0 * sqrt(area / M_PI); }

/* Distance (m) from (x, y) to the segment (x0, y0)-(x1, y1). */
static inline double seg_dist(double x, double y, double x0, double y0, double x1, double y1) {
  double dx = x1 - x0, dy = y1 - y0, l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((x - x0) * dx + (y - y0) * dy) / l2 : 0;
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return hypot(x - x0 - t * dx, y - y0 - t * dy);
}

/* Grows *p (cap entries of elem bytes) to at least need entries, doubling;
 * the new entries are zero. */
static inline dx_status grow_bytes(void **p, size_t *cap, size_t need, size_t elem,
                                   dx_error *err) {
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

/* The XFEM body of particle k from its local vertices: element size
 * xfem.mesh_size times the larger of the equivalent diameter and the
 * bounding radius; a free body (inertia relief and three minimal
 * constraints, kept across load cases so the factor is reused).  The
 * bounding radius decides only for slender pieces (aspect above about 4):
 * sized by its small area alone, a sliver 160 elements long got a fan mesh of
 * 40 000 nodes, and a few of them made a fracture stage take minutes. */
static inline dx_status make_body(const dx_world *w, int32_t k, dx_xfem_body **out,
                                  dx_error *err) {
  int32_t b = w->p.vert_begin[k], n = w->p.vert_count[k];
  const dx_material *s = &w->scene->materials[w->p.material[k]];
  dx_xfem_material m = {.E = s->young, .nu = s->poisson, .K_IC = s->k_ic,
                        .sigma_ci = s->sigma_ci, .m_i = s->m_i,
                        .thickness = 1.0, .plane_strain = false};
  dx_xfem_options o;
  dx_xfem_options_default(&o);
  o.h = w->scene->breakage.mesh_size * fmax(eq_diameter(w->p.area[k]), w->p.radius[k]);
  dx_status st = dx_xfem_body_create(w->v.lx + b, w->v.ly + b, n, &m, &o, out, err);
  if (st != DX_OK) {
    dx_error_prefix(err, "particle %d: xfem body", w->p.id[k]);
    return st;
  }
  dx_xfem_body_free(*out, -1, -1);
  return DX_OK;
}

/* A free slot index for a particle's body (the body itself is made later). */
static inline dx_status new_slot(dx_breakage_state *s, int32_t *slot, dx_error *err) {
  DX_CHECK(grow_bytes((void **)&s->body, &s->body_cap, s->nbody + 1, sizeof *s->body, err));
  DX_CHECK(grow_bytes((void **)&s->slot, &s->slot_cap, s->nbody + 1, sizeof *s->slot, err));
  s->body[s->nbody] = NULL;
  memset(&s->slot[s->nbody], 0, sizeof *s->slot);
  *slot = (int32_t)s->nbody++;
  return DX_OK;
}

/* The stage in three parts (breakage.c), for the stage over ranks
 * (breakage_ranks.c): the jobs of the stage in id order, their checks
 * (only those with mine[q] set; all for mine NULL), their results applied
 * serially. */
dx_status dx_bk_jobs(dx_breakage_state *s, dx_world *w, size_t *njobs, dx_error *err);
void dx_bk_check(dx_breakage_state *s, const dx_world *w, size_t nj, const uint8_t *mine);
dx_status dx_bk_apply(dx_breakage_state *s, dx_world *w, size_t nj, dx_error *err);

/* A body's record (breakage_save.c): what the checkpoint keeps of particle
 * k's body, written, and read into k's slot in place of its body. */
void dx_bk_body_pack(const dx_breakage_state *s, const dx_world *w, int32_t k, dx_bytes_writer *b);
dx_status dx_bk_body_unpack(dx_breakage_state *s, dx_world *w, int32_t k, dx_bytes_reader *r,
                            dx_error *err);
/* Whether a body has state a record must keep (cracks or a skip memory);
 * one without is the body the stage makes. */
bool dx_bk_body_has_state(const dx_xfem_body *bd);

#endif
