/* Breakage, job 4 of 4: the saved state (breakage.h, dx_breakage_save,
 * dx_breakage_load, dx_breakage_check_saved, dx_breakage_restart): the
 * crack state in a checkpoint's XFEM section, written and read through
 * base/bytes.h. */
#include <stdlib.h>
#include <string.h>

#include "base/bytes.h"
#include "base/error.h"
#include "engine/breakage/breakage.h"
#include "engine/breakage/breakage_internal.h"

/* ---- checkpoint state ----------------------------------------------------------
 *
 * Layout (host byte order, like the rest of the checkpoint), version 1:
 *   u32 version, u32 reserved; i64 next_id, known;
 *   14 x i64: the counters n_original .. force_refreshes, max_loads; f64 worst error;
 *   u64 norig, u8 orig_cracked[norig], u8 orig_broken[norig];
 *   u64 nroot, i32 root[nroot]; u64 nbody (slots);
 *   u64 nrec, then per body with cracks: i32 particle, i32 slot, i32 ncrack,
 *   i32 reserved; per crack i32 n, u8 tip0, u8 tip1, u8 held0, u8 held1 (version 1:
 *   reserved, 0),
 *   f64 x[n], f64 y[n] (body frame).
 * Version 2 appends the skip's memory (docs/breakage.md, step 3):
 *   i64 skipped, i64 failed; u64 nmemo, then per quiet body: i32 particle, i32 slot,
 *   i32 n, i32 reserved, f64 f[n] (its last solve's load vector).
 * Without it a resumed run would solve the checks the uninterrupted one
 * skips and compare later ones against other vectors.
 * Intact bodies are not written otherwise: the stage makes them again on the
 * next check (a body is a function of its particle's polygon and its
 * cracks).  Version 1 (no memory: the first checks solve) is still read. */

#define BK_SAVE_VERSION 2u
#define BK_MAX_MEMO_DOFS 10000000 /* a sanity bound on a saved load vector */

/* Does the body carry a skip memory worth saving? */
static bool has_memo(const dx_xfem_body *bd) {
  return bd && bd->quiet && bd->enr_valid && bd->f_n > 0 && bd->f_n == bd->ndof;
}
#define BK_MAX_CRACK_POINTS 10000 /* the placeholder below spans 2e-6 x this of the size */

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

/* The body's cracks: per crack i32 n, u8 tip0, tip1, held0, held1, f64 x[n],
 * f64 y[n] (the checkpoint's records and the ranks' body records). */
static void put_cracks(dx_bytes_writer *b, const dx_xfem_body *bd) {
  for (int q = 0; q < bd->ncrack; q++) {
    const dx_xfem_crack *ck = &bd->cracks[q];
    int32_t n = ck->n;
    uint8_t t[4] = {ck->tip[0], ck->tip[1], ck->held[0], ck->held[1]};
    DX_BYTES_PUT_ARRAY(b, &n, 1);
    DX_BYTES_PUT_ARRAY(b, t, 4);
    DX_BYTES_PUT_ARRAY(b, ck->x, ck->n);
    DX_BYTES_PUT_ARRAY(b, ck->y, ck->n);
  }
}

/* ncrack cracks read from r into particle k's body bd (NULL: checked and
 * skipped, dx_breakage_check_saved).  The saved polyline was valid in this
 * very body; it is installed as saved (bit for bit, tips included), so the
 * continuation is the one the writer would have run.  A placeholder
 * polyline near the centroid, which always passes the solver's checks,
 * reserves the crack's storage. */
static dx_status take_cracks(dx_bytes_reader *r, dx_xfem_body *bd, const dx_world *w, int32_t k,
                             int32_t ncrack, dx_error *err) {
  for (int32_t c = 0; c < ncrack; c++) {
    int32_t n;
    uint8_t t[4];
    dx_bytes_get(r, &n, 4);
    dx_bytes_get(r, t, 4);
    if (r->short_read || n < 2 || n > BK_MAX_CRACK_POINTS)
      return dx_error_set(err, DX_ERR_CHECKPOINT,
                          "crack state: particle %d crack %d: bad point count %d", k, c, n);
    const double *xs = dx_bytes_take_array(r, (uint64_t)n, 8);
    const double *ys = dx_bytes_take_array(r, (uint64_t)n, 8);
    if (r->short_read)
      return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: particle %d crack %d truncated", k, c);
    if (!bd) continue;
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
    ck->held[0] = t[2] != 0, ck->held[1] = t[3] != 0; /* 0 in version 1 */
    bd->enr_valid = false;
  }
  return DX_OK;
}

/* The skip memory f[0 .. n-1] installed in particle k's body: the body as
 * the stage would make it, its enrichment brought up to date so that its
 * DOFs are those the vector was saved for, and quiet. */
static dx_status take_memo(dx_xfem_body *bd, const dx_world *w, int32_t k, const void *f, int32_t n,
                           dx_error *err) {
  double *fc = malloc((size_t)n * sizeof *fc); /* the reader's bytes may be unaligned */
  if (!fc) return dx_error_set(err, DX_ERR_NOMEM, "crack state: out of memory");
  memcpy(fc, f, (size_t)n * sizeof *fc);
  dx_status st = dx_xfem_update_enrichment(bd, err);
  if (st == DX_OK) st = dx_xfem_set_last_loads(bd, fc, n, err);
  free(fc);
  if (st != DX_OK) {
    dx_error_prefix(err, "crack state: particle %d", w->p.id[k]);
    return st;
  }
  bd->quiet = true;
  return DX_OK;
}

/* The saved state, particles in slot order (order NULL) or in the order
 * order[0 .. count-1] gives (a checkpoint over ranks: id order), with the
 * bodies' records (bodies) or without (they are in the ranks' parts). */
static void save_state(const dx_breakage_state *s, const dx_world *w, const int32_t *order,
                       bool bodies, dx_bytes_writer *b) {
  if (!s) return;
  const dx_particles *p = &w->p;
  dx_bytes_put_u32(b, BK_SAVE_VERSION);
  dx_bytes_put_u32(b, 0);
  dx_bytes_put_i64(b, s->next_id);
  dx_bytes_put_i64(b, (int64_t)s->known);
  dx_breakage_counters c = s->ctr;
  int64_t cv[14];
  double worst;
  counters_io(&c, cv, &worst, true);
  DX_BYTES_PUT_ARRAY(b, cv, 14);
  dx_bytes_put_f64(b, worst);
  dx_bytes_put_u64(b, s->norig);
  dx_bytes_put(b, s->orig_cracked, s->norig);
  dx_bytes_put(b, s->orig_broken, s->norig);
  dx_bytes_put_u64(b, p->count);
  if (order)
    for (size_t r = 0; r < p->count; r++) DX_BYTES_PUT_ARRAY(b, &s->root[order[r]], 1);
  else
    DX_BYTES_PUT_ARRAY(b, s->root, p->count);
  dx_bytes_put_u64(b, s->nbody);
  uint64_t nrec = 0;
  for (size_t k = 0; bodies && k < p->count; k++) {
    const dx_xfem_body *bd = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    nrec += bd && bd->ncrack > 0;
  }
  dx_bytes_put_u64(b, nrec);
  for (size_t k = 0; bodies && k < p->count; k++) {
    const dx_xfem_body *bd = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    if (!bd || bd->ncrack == 0) continue;
    int32_t rec[4] = {(int32_t)k, p->crack[k], bd->ncrack, 0};
    DX_BYTES_PUT_ARRAY(b, rec, 4);
    put_cracks(b, bd);
  }
  dx_bytes_put_i64(b, s->ctr.skipped);
  dx_bytes_put_i64(b, s->ctr.failed);
  uint64_t nmemo = 0;
  for (size_t k = 0; bodies && k < p->count; k++)
    nmemo += has_memo(p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL);
  dx_bytes_put_u64(b, nmemo);
  for (size_t k = 0; bodies && k < p->count; k++) {
    const dx_xfem_body *bd = p->crack[k] >= 0 ? s->body[p->crack[k]] : NULL;
    if (!has_memo(bd)) continue;
    int32_t rec[4] = {(int32_t)k, p->crack[k], bd->f_n, 0};
    DX_BYTES_PUT_ARRAY(b, rec, 4);
    DX_BYTES_PUT_ARRAY(b, bd->f, (size_t)bd->f_n);
  }
}

void dx_breakage_save(const dx_breakage_state *s, const dx_world *w, dx_bytes_writer *b) {
  save_state(s, w, NULL, true, b);
}

void dx_breakage_save_shared(const dx_breakage_state *s, const dx_world *w, const int32_t *order,
                             dx_bytes_writer *b) {
  save_state(s, w, order, false, b);
}

/* One pass over a saved state: checks everything against the particle
 * count np and the particles' body slots (crack[], as in the checkpoint),
 * and when w is given, rebuilds the state into it. */
static dx_status parse_state(const unsigned char *data, size_t len, size_t np,
                             const int32_t *crack, dx_breakage_state *s, dx_world *w, dx_error *err) {
  dx_bytes_reader r = dx_bytes_reader_of(data, len);
  uint32_t ver[2];
  dx_bytes_get(&r, ver, sizeof ver);
  if (r.short_read) return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: truncated header");
  if (ver[0] != 1u && ver[0] != BK_SAVE_VERSION)
    return dx_error_set(err, DX_ERR_CHECKPOINT,
                        "crack state: version %u, this build reads versions 1 to %u", ver[0],
                        BK_SAVE_VERSION);
  int64_t ids[2], cv[14];
  dx_bytes_get(&r, ids, sizeof ids);
  dx_bytes_get(&r, cv, sizeof cv);
  double worst = dx_bytes_get_f64(&r);
  uint64_t norig = dx_bytes_get_u64(&r);
  const uint8_t *oc = dx_bytes_take_array(&r, norig, 1), *ob = dx_bytes_take_array(&r, norig, 1);
  uint64_t nroot = dx_bytes_get_u64(&r);
  const unsigned char *rootp = dx_bytes_take_array(&r, nroot, 4);
  uint64_t nbody = dx_bytes_get_u64(&r), nrec = dx_bytes_get_u64(&r);
  if (r.short_read) return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: truncated");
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
    /* every rank reads the whole state: each body is current everywhere */
    DX_CHECK(grow_bytes((void **)&s->slot, &s->slot_cap, (size_t)nbody + 1, sizeof *s->slot, err));
    memset(s->slot, 0, s->slot_cap * sizeof *s->slot);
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
    dx_bytes_get(&r, rec, sizeof rec);
    if (r.short_read) return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: truncated at body %llu", (unsigned long long)q);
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
    DX_CHECK(take_cracks(&r, bd, w, k, ncrack, err));
  }
  if (ver[0] >= 2) {
    int64_t skipped = dx_bytes_get_i64(&r), failed = dx_bytes_get_i64(&r);
    uint64_t nmemo = dx_bytes_get_u64(&r);
    if (r.short_read || skipped < 0 || failed < 0 || nmemo > np)
      return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: bad skip memory header");
    if (s) s->ctr.skipped = skipped, s->ctr.failed = failed;
    for (uint64_t q = 0; q < nmemo; q++) {
      int32_t rec[4];
      dx_bytes_get(&r, rec, sizeof rec);
      int32_t k = rec[0], slot = rec[1], n = rec[2];
      if (r.short_read || k < 0 || (size_t)k >= np || slot < 0 || crack[k] != slot || n < 1 ||
          n > BK_MAX_MEMO_DOFS)
        return dx_error_set(err, DX_ERR_CHECKPOINT,
                            "crack state: skip memory %llu (particle %d, slot %d, %d DOFs) does "
                            "not match the particles", (unsigned long long)q, k, slot, n);
      const double *f = dx_bytes_take_array(&r, (uint64_t)n, 8);
      if (r.short_read)
        return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: skip memory of particle %d truncated", k);
      if (!s) continue;
      if (!s->body[slot]) DX_CHECK(make_body(w, k, &s->body[slot], err));
      DX_CHECK(take_memo(s->body[slot], w, k, f, n, err));
    }
  }
  if (dx_bytes_remaining(&r) != 0)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: bytes after the last body");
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

/* ---- one body's record (the ranks' fracture stage, breakage_ranks.c) ---------
 *
 * i32 ncrack, its cracks as put_cracks writes them; i32 n, f64 f[n] (the
 * skip memory, n = 0 without one); u8 whether the body's factor was valid.
 * What the checkpoint keeps of a body, so a body rebuilt from its record
 * checks as the original would (docs/scale-out.md, "Breakage"). */

void dx_bk_body_pack(const dx_breakage_state *s, const dx_world *w, int32_t k, dx_bytes_writer *b) {
  const int32_t slot = w->p.crack[k];
  const dx_xfem_body *bd = slot >= 0 ? s->body[slot] : NULL;
  int32_t nc = bd ? bd->ncrack : 0, nm = has_memo(bd) ? bd->f_n : 0;
  DX_BYTES_PUT_ARRAY(b, &nc, 1);
  if (bd) put_cracks(b, bd);
  DX_BYTES_PUT_ARRAY(b, &nm, 1);
  if (nm) DX_BYTES_PUT_ARRAY(b, bd->f, (size_t)nm);
  /* the factor the next solve would reuse (xfem_solve.c: valid, and the
   * enrichment and constraints it was made for still current) */
  uint8_t fv = (bd && bd->factor_valid && bd->enr_valid && bd->bc_valid) ||
               (slot >= 0 && s->slot[slot].owed); /* rebuilt, not solved since: still the original's */
  dx_bytes_put(b, &fv, 1);
}

dx_status dx_bk_body_unpack(dx_breakage_state *s, dx_world *w, int32_t k, dx_bytes_reader *r,
                            dx_error *err) {
  const int32_t slot = w->p.crack[k];
  int32_t nc = -1;
  dx_bytes_get(r, &nc, 4);
  if (r->short_read || nc < 0 || nc > 64 || slot < 0)
    return dx_error_set(err, DX_ERR_INTERNAL, "body record of particle %d: %d cracks, slot %d",
                        w->p.id[k], nc, slot);
  dx_xfem_body_destroy(s->body[slot]);
  s->body[slot] = NULL;
  /* a body without cracks or memory is the one the stage makes */
  dx_xfem_body *bd = NULL;
  if (nc > 0) {
    DX_CHECK(make_body(w, k, &s->body[slot], err));
    bd = s->body[slot];
  }
  DX_CHECK(take_cracks(r, bd, w, k, nc, err));
  int32_t nm = -1;
  dx_bytes_get(r, &nm, 4);
  const void *f = nm > 0 ? dx_bytes_take_array(r, (uint64_t)nm, 8) : NULL;
  uint8_t fv = 0;
  dx_bytes_get(r, &fv, 1);
  if (r->short_read || nm < 0 || nm > BK_MAX_MEMO_DOFS)
    return dx_error_set(err, DX_ERR_INTERNAL, "body record of particle %d: truncated", w->p.id[k]);
  if (nm) {
    if (!s->body[slot]) DX_CHECK(make_body(w, k, &s->body[slot], err));
    DX_CHECK(take_memo(s->body[slot], w, k, f, nm, err));
  }
  /* the rebuilt body factors at its first solve; the original would have
   * only if its factor was stale: that factorization is the move's, not
   * the check's (dx_breakage_counters.factorizations stays the one-rank
   * count) */
  s->slot[slot].owed = fv;
  return DX_OK;
}

bool dx_bk_body_has_state(const dx_xfem_body *bd) { return bd && (bd->ncrack > 0 || has_memo(bd)); }
