/* Breakage, job 5 of 5: the fracture stage over MPI ranks (breakage.h,
 * dx_breakage_stage_ranks, docs/scale-out.md "Breakage").  Each rank holds
 * the whole world (gathered) and the breakage state on it; a particle's
 * check runs on its checker (the owner of its centroid's part), where its
 * XFEM body lives.  Three exchanges a stage:
 *  1. bodies to their new checkers (particles whose checker changed since
 *     their last check: few, the decomposition's boundary crossings);
 *  2. every check's result, with the bodies of the through cracks, to
 *     every rank (the splits run everywhere, on the same bodies);
 *  3. (snapshots only, dx_breakage_sync_owners) copies of the bodies of
 *     each rank's particles that another rank checks, for its crack piece.
 * Then every rank applies the results serially in id order, as one world
 * does: the same splits, fragment ids, counters and state. */
#include <stdlib.h>
#include <string.h>

#include "base/bytes.h"
#include "base/comm.h"
#include "base/error.h"
#include "engine/breakage/breakage.h"
#include "engine/breakage/breakage_internal.h"
#include "engine/par/decomp.h"
#include "engine/par/dist.h"

/* A job's result as it travels: what dx_bk_apply reads; then, for a failed
 * check, its message, and for a through crack, the body's record. */
typedef struct job_rec {
  int32_t q, st;
  int32_t nloads, solves, factors, inits, growths, junctions, runouts, ndof;
  uint8_t screened, checked, through, skipped, flawed, has_cracks, pad[2];
  double p0[2], p1[2];
} job_rec;

/* One writer's bytes per destination rank (out NULL: none), flattened for
 * dx_comm_alltoallv.  Every rank takes part in the exchange whatever went
 * wrong on it before (mine: its status so far), sending nothing then, so no
 * rank waits for it; the status returned is mine's, or the exchange's. */
static dx_status send_all(const dx_comm *c, dx_bytes_writer *out, int P, void **rcv, size_t *off,
                          dx_status mine, dx_error *err) {
  size_t sizes[DX_DECOMP_MAX_PARTS + 1] = {0}, total = 0;
  for (int r = 0; mine == DX_OK && out && r < P; r++) {
    if (out[r].nomem) mine = dx_error_set(err, DX_ERR_NOMEM, "breakage over ranks: out of memory");
    total += out[r].n;
  }
  unsigned char *buf = mine == DX_OK ? malloc(total + 1) : NULL;
  if (mine == DX_OK && !buf) mine = dx_error_set(err, DX_ERR_NOMEM, "breakage over ranks: out of memory");
  size_t at = 0;
  for (int r = 0; mine == DX_OK && out && r < P; r++) {
    if (out[r].n) memcpy(buf + at, out[r].p, out[r].n);
    at += sizes[r] = out[r].n;
  }
  unsigned char none = 0;
  dx_error e2 = {0};
  dx_status st = dx_comm_alltoallv(c, buf ? (const void *)buf : &none, sizes, rcv, off, &e2);
  free(buf);
  if (mine != DX_OK) return mine;
  if (st != DX_OK && err) *err = e2;
  return st;
}

/* Exchange 1: each job's body to its checker chk[q], from the rank that
 * holds it current.  A body current everywhere stays on its checker alone;
 * the other ranks drop theirs. */
static dx_status move_bodies(dx_breakage_state *s, dx_world *w, const dx_comm *c,
                             const int32_t *chk, size_t nj, dx_error *err) {
  const int me = dx_comm_rank(c), P = dx_comm_size(c);
  dx_bytes_writer *out = calloc((size_t)P, sizeof *out);
  size_t off[DX_DECOMP_MAX_PARTS + 1];
  void *rcv = NULL;
  dx_status st = out ? DX_OK : dx_error_set(err, DX_ERR_NOMEM, "breakage over ranks: out of memory");
  for (size_t q = 0; out && q < nj; q++) {
    const int32_t k = s->jobs[q].k, slot = w->p.crack[k];
    dx_bk_slot *sl = &s->slot[slot];
    if (sl->at == chk[q] + 1) continue;
    if (sl->at == 0) {
      if (me != chk[q]) {
        dx_xfem_body_destroy(s->body[slot]);
        s->body[slot] = NULL;
      }
    } else if (me == sl->at - 1) {
      const int32_t qi = (int32_t)q;
      DX_BYTES_PUT_ARRAY(&out[chk[q]], &qi, 1);
      dx_bk_body_pack(s, w, k, &out[chk[q]]);
      s->rk.bodies_out++;
      dx_xfem_body_destroy(s->body[slot]);
      s->body[slot] = NULL;
    }
    sl->at = chk[q] + 1;
  }
  DX_GOTO(send_all(c, out, P, &rcv, off, st, err), done);
  dx_bytes_reader r = dx_bytes_reader_of(rcv, off[P]);
  while (st == DX_OK && dx_bytes_remaining(&r)) {
    int32_t q = -1;
    dx_bytes_get(&r, &q, 4);
    if (r.short_read || q < 0 || (size_t)q >= nj) {
      st = dx_error_set(err, DX_ERR_INTERNAL, "breakage over ranks: a body for job %d of %zu", q, nj);
      break;
    }
    st = dx_bk_body_unpack(s, w, s->jobs[q].k, &r, err);
    s->rk.bodies_in++;
  }
done:
  for (int q = 0; out && q < P; q++) dx_bytes_writer_free(&out[q]);
  free(out), free(rcv);
  return st;
}

/* Exchange 2: every rank's results (and through bodies) to every rank. */
static dx_status share_results(dx_breakage_state *s, dx_world *w, const dx_comm *c,
                               const uint8_t *mine, size_t nj, dx_error *err) {
  const int me = dx_comm_rank(c), P = dx_comm_size(c);
  dx_bytes_writer b = {0};
  for (size_t q = 0; q < nj; q++) {
    if (!mine[q]) continue;
    const dx_bk_job *j = &s->jobs[q];
    job_rec e = {(int32_t)q, (int32_t)j->st, j->nloads, j->solves, j->factors, j->inits,
                 j->growths, j->junctions, j->runouts, j->ndof, j->screened, j->checked, j->through,
                 j->skipped, j->flawed, j->has_cracks, {0, 0}, {j->p0[0], j->p0[1]},
                 {j->p1[0], j->p1[1]}};
    dx_bytes_put(&b, &e, sizeof e);
    if (j->st != DX_OK) dx_bytes_put(&b, j->err.message, sizeof j->err.message);
    else if (j->through) {
      /* its length first: the checker skips its own */
      const size_t at = b.n;
      dx_bytes_put_u64(&b, 0);
      dx_bk_body_pack(s, w, j->k, &b);
      const uint64_t len = b.n - at - 8;
      if (!b.nomem) dx_bytes_patch(&b, at, &len, sizeof len);
    }
  }
  /* every rank takes part, a rank out of memory with nothing */
  size_t off[DX_DECOMP_MAX_PARTS + 1];
  void *all = NULL;
  const bool nomem = b.nomem;
  dx_status st = dx_comm_allgatherv(c, nomem ? NULL : b.p, nomem ? 0 : b.n, &all, off, err);
  if (nomem) st = dx_error_set(err, DX_ERR_NOMEM, "breakage over ranks: out of memory (results)");
  dx_bytes_writer_free(&b);
  for (int r = 0; st == DX_OK && r < P; r++) {
    dx_bytes_reader rd = dx_bytes_reader_of((const char *)all + off[r], off[r + 1] - off[r]);
    while (st == DX_OK && dx_bytes_remaining(&rd)) {
      job_rec e;
      dx_bytes_get(&rd, &e, sizeof e);
      if (rd.short_read || e.q < 0 || (size_t)e.q >= nj) {
        st = dx_error_set(err, DX_ERR_INTERNAL, "breakage over ranks: a result for job %d of %zu", e.q, nj);
        break;
      }
      dx_bk_job *j = &s->jobs[e.q];
      const int32_t slot = w->p.crack[j->k];
      if (r != me) {
        j->st = (dx_status)e.st, j->nloads = e.nloads, j->solves = e.solves, j->factors = e.factors;
        j->inits = e.inits, j->growths = e.growths, j->junctions = e.junctions, j->runouts = e.runouts;
        j->ndof = e.ndof;
        j->screened = e.screened, j->checked = e.checked, j->through = e.through;
        j->skipped = e.skipped, j->flawed = e.flawed, j->has_cracks = e.has_cracks;
        memcpy(j->p0, e.p0, sizeof j->p0), memcpy(j->p1, e.p1, sizeof j->p1);
      }
      if (e.st != DX_OK) {
        if (r != me) {
          j->err.status = (dx_status)e.st;
          dx_bytes_get(&rd, j->err.message, sizeof j->err.message);
          j->err.message[sizeof j->err.message - 1] = 0;
        } else {
          dx_bytes_take(&rd, sizeof j->err.message);
        }
      } else if (e.through) {
        /* the split reads the crack path and carries the other cracks:
         * every rank takes the checker's body; it is current everywhere */
        const uint64_t len = dx_bytes_get_u64(&rd);
        const void *rec = dx_bytes_take(&rd, (size_t)len);
        if (rd.short_read) {
          st = dx_error_set(err, DX_ERR_INTERNAL, "breakage over ranks: a body record cut short");
          break;
        }
        if (r != me) {
          dx_bytes_reader br = dx_bytes_reader_of(rec, (size_t)len);
          st = dx_bk_body_unpack(s, w, j->k, &br, err);
        }
        s->slot[slot].at = 0;
      }
    }
  }
  free(all);
  return st;
}

/* The decomposition's XFEM weights from the stage's results (the same on
 * every rank): each job's particle, by its id before the splits, and its
 * body's DOFs. */
static dx_status hand_weights(const dx_breakage_state *s, const dx_world *w, dx_dist *d, size_t nj,
                              dx_error *err) {
  int32_t *id = malloc((nj + 1) * sizeof *id), *dofs = malloc((nj + 1) * sizeof *dofs);
  dx_status st = id && dofs ? DX_OK : dx_error_set(err, DX_ERR_NOMEM, "breakage over ranks: out of memory");
  for (size_t q = 0; st == DX_OK && q < nj; q++) id[q] = w->p.id[s->jobs[q].k], dofs[q] = s->jobs[q].ndof;
  if (st == DX_OK) st = dx_dist_set_xfem_dofs(d, id, dofs, nj, w->scene->breakage.interval, err);
  free(id), free(dofs);
  return st;
}

dx_status dx_breakage_stage_ranks(dx_breakage_state *s, dx_world *w, dx_dist *d,
                                  dx_error *err) {
  if (!s) return DX_OK;
  s->nevents = 0;
  size_t nj;
  DX_CHECK(dx_bk_jobs(s, w, &nj, err));
  /* nj is every rank's (the same whole world) */
  if (!nj) return DX_OK;
  const dx_comm *c = dx_dist_comm(d);
  const int me = dx_comm_rank(c);
  int32_t *chk = malloc(nj * sizeof *chk);
  uint8_t *mine = malloc(nj);
  dx_status st = DX_OK;
  if (!chk || !mine) st = dx_error_set(err, DX_ERR_NOMEM, "breakage over ranks: out of memory");
  for (size_t q = 0; st == DX_OK && q < nj; q++) {
    const int32_t k = s->jobs[q].k;
    chk[q] = dx_dist_owner_of(d, w->p.x[k], w->p.y[k]);
    mine[q] = chk[q] == me;
  }
  /* a rank's failure in an exchange is every rank's (each step of the
   * collective sequence is agreed before the next) */
  if (st == DX_OK) st = move_bodies(s, w, c, chk, nj, err);
  DX_GOTO(dx_dist_agree(c, st, err), done);
  dx_bk_check(s, w, nj, mine);
  for (size_t q = 0; q < nj; q++)
    if (mine[q]) s->rk.jobs++, s->rk.solves += s->jobs[q].solves, s->rk.dofs += s->jobs[q].ndof;
  st = share_results(s, w, c, mine, nj, err);
  DX_GOTO(dx_dist_agree(c, st, err), done);
  /* the same arrays on every rank; only memory can fail here, on one rank */
  st = hand_weights(s, w, d, nj, err);
  DX_GOTO(dx_dist_agree(c, st, err), done);
  st = dx_bk_apply(s, w, nj, err);
done:
  free(chk), free(mine);
  return st;
}

dx_status dx_breakage_sync_owners(dx_breakage_state *s, dx_world *w, const dx_dist *d,
                                  dx_error *err) {
  if (!s || !d) return DX_OK;
  const dx_comm *c = dx_dist_comm(d);
  const int me = dx_comm_rank(c), P = dx_comm_size(c);
  dx_world *W = dx_dist_whole((dx_dist *)d);
  dx_bytes_writer *out = calloc((size_t)P, sizeof *out);
  size_t off[DX_DECOMP_MAX_PARTS + 1];
  void *rcv = NULL;
  dx_status st = !out ? dx_error_set(err, DX_ERR_NOMEM, "breakage over ranks: out of memory")
                 : !W ? dx_error_set(err, DX_ERR_INTERNAL, "breakage over ranks: no whole world")
                      : DX_OK;
  /* 1. each owned particle whose body another rank checks: its id to it */
  for (size_t k = 0; st == DX_OK && k < w->p.count; k++) {
    const int32_t slot = w->p.crack[k];
    if (!dx_dist_owns(d, k) || slot < 0) continue;
    const int32_t at = s->slot[slot].at;
    if (at != 0 && at - 1 != me) DX_BYTES_PUT_ARRAY(&out[at - 1], &w->p.id[k], 1);
  }
  /* each exchange is agreed before the next, so a rank's failure stops all */
  st = dx_dist_agree(c, send_all(c, out, P, &rcv, off, st, err), err);
  if (st != DX_OK) goto done;
  /* 2. the checkers answer with the records, from their whole world */
  for (int r = 0; r < P; r++) out[r].n = 0;
  for (int r = 0; r < P && st == DX_OK; r++)
    for (size_t q = off[r]; q + 4 <= off[r + 1]; q += 4) {
      int32_t id;
      memcpy(&id, (const char *)rcv + q, 4);
      const int32_t k = dx_world_slot_of_id(W, id);
      if (k < 0) {
        st = dx_error_set(err, DX_ERR_INTERNAL, "breakage over ranks: a body asked for particle %d", id);
        break;
      }
      DX_BYTES_PUT_ARRAY(&out[r], &id, 1);
      dx_bk_body_pack(s, W, k, &out[r]);
      s->rk.bodies_to_owners++;
    }
  free(rcv);
  rcv = NULL;
  st = dx_dist_agree(c, send_all(c, out, P, &rcv, off, st, err), err);
  if (st != DX_OK) goto done;
  /* 3. the owners' copies replaced (they stay copies: the checker is not
   * changed, and a later move sends a fresh record) */
  dx_bytes_reader r = dx_bytes_reader_of(rcv, off[P]);
  while (st == DX_OK && dx_bytes_remaining(&r)) {
    int32_t id = -1;
    dx_bytes_get(&r, &id, 4);
    const int32_t k = r.short_read ? -1 : dx_world_slot_of_id(w, id);
    if (k < 0) {
      st = dx_error_set(err, DX_ERR_INTERNAL, "breakage over ranks: a body for particle %d", id);
      break;
    }
    st = dx_bk_body_unpack(s, w, k, &r, err);
  }
  st = dx_dist_agree(c, st, err);
done:
  for (int q = 0; out && q < P; q++) dx_bytes_writer_free(&out[q]);
  free(out), free(rcv);
  return st;
}

bool dx_breakage_holds(const dx_breakage_state *s, const dx_world *w, size_t k, int rank) {
  const int32_t slot = s ? w->p.crack[k] : -1;
  const int32_t at = slot >= 0 ? s->slot[slot].at : 0;
  return at == 0 ? rank == 0 : at - 1 == rank;
}

void dx_breakage_rank_stats_get(const dx_breakage_state *s, dx_breakage_rank_stats *out) {
  if (s) *out = s->rk;
  else memset(out, 0, sizeof *out);
}

/* ---- the bodies of a checkpoint part (engine/sim/checkpoint.c) ---------------- */

void dx_breakage_put_held(const dx_breakage_state *s, const dx_world *w, int rank,
                          dx_bytes_writer *b) {
  uint64_t n = 0;
  for (size_t k = 0; s && k < w->p.count; k++)
    n += w->p.crack[k] >= 0 && dx_breakage_holds(s, w, k, rank) && dx_bk_body_has_state(s->body[w->p.crack[k]]);
  dx_bytes_put_u64(b, n);
  for (size_t k = 0; s && k < w->p.count; k++) {
    if (w->p.crack[k] < 0 || !dx_breakage_holds(s, w, k, rank) || !dx_bk_body_has_state(s->body[w->p.crack[k]]))
      continue;
    DX_BYTES_PUT_ARRAY(b, &w->p.id[k], 1);
    dx_bk_body_pack(s, w, (int32_t)k, b);
  }
}

dx_status dx_breakage_take_held(dx_breakage_state *s, dx_world *w, const void *data, size_t len,
                                dx_error *err) {
  dx_bytes_reader r = dx_bytes_reader_of(data, len);
  uint64_t n = dx_bytes_get_u64(&r);
  if (r.short_read || n > w->p.count)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: %llu bodies for %zu particles",
                        (unsigned long long)n, w->p.count);
  for (uint64_t q = 0; q < n; q++) {
    int32_t id = -1;
    dx_bytes_get(&r, &id, 4);
    const int32_t k = r.short_read ? -1 : dx_world_slot_of_id(w, id);
    if (k < 0 || w->p.crack[k] < 0 || (size_t)w->p.crack[k] >= s->nbody)
      return dx_error_set(err, DX_ERR_CHECKPOINT,
                          "crack state: a body for particle %d, which has no body slot", id);
    dx_status st = dx_bk_body_unpack(s, w, k, &r, err);
    if (st != DX_OK) {
      /* a malformed record is the file's fault */
      if (st == DX_ERR_INTERNAL) st = DX_ERR_CHECKPOINT;
      if (err) err->status = st;
      dx_error_prefix(err, "crack state");
      return st;
    }
  }
  if (dx_bytes_remaining(&r))
    return dx_error_set(err, DX_ERR_CHECKPOINT, "crack state: bytes after the last body");
  return DX_OK;
}
