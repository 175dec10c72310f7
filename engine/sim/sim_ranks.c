/* The simulation over MPI ranks (sim.h, docs/scale-out.md): its creation,
 * the whole state for the run driver, a checkpoint read on every rank.
 * Apart from sim.c because the checkpoint reader calls into the
 * simulation, and this calls the reader. */
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/sim/checkpoint.h"
#include "engine/sim/sim.h"

dx_status dx_sim_create_ranks(const dx_scene *scene, const dx_comm *c, dx_sim **out, dx_error *err) {
  *out = NULL;
  if (dx_comm_size(c) == 1) return dx_sim_create(scene, out, err);
  dx_sim *s = NULL, *b = NULL;
  dx_status st = dx_sim_create(scene, &s, err);
  /* the protocol's first step's start on the whole world */
  if (st == DX_OK && s->protocol) st = dx_protocol_init(s->protocol, s->w, err);
  /* with breakage every rank keeps that whole world for the fracture stage
   * (the breakage state lives on it) and splits a second one alike */
  if (st == DX_OK && scene->breakage.enabled) {
    st = dx_sim_create(scene, &b, err);
    if (st == DX_OK && b->protocol) st = dx_protocol_init(b->protocol, b->w, err);
  }
  DX_GOTO(dx_dist_agree(c, st, err), fail);
  dx_world *whole = b ? s->w : NULL;
  st = dx_dist_create_from(c, b ? b->w : s->w, 0, &s->dist, err);
  if (b) b->w = NULL;
  /* the world is the distributed world's now, destroyed with it on failure */
  s->w = st == DX_OK ? dx_dist_local(s->dist) : NULL;
  if (st != DX_OK) {
    dx_world_destroy(whole);
    goto fail;
  }
  if (whole) dx_dist_set_whole_all(s->dist, whole);
  if (s->protocol) {
    dx_protocol_set_dist(s->protocol, s->dist);
    dx_protocol_contacts_rebuilt(s->protocol, s->w);
  }
  /* rank 0's whole world for the gathers: a second one of the same
   * creation (the protocol's walls and sample in it; breakage has one) */
  dx_sim *t = NULL;
  st = dx_comm_rank(c) == 0 && !whole ? dx_sim_create(scene, &t, err) : DX_OK;
  if (st == DX_OK && t) {
    dx_dist_set_whole(s->dist, t->w);
    t->w = NULL;
  }
  dx_sim_destroy(t);
  DX_GOTO(dx_dist_agree(c, st, err), fail);
  dx_sim_destroy(b); /* its world is the share now; its breakage state and protocol go */
  *out = s;
  return DX_OK;
fail:
  dx_sim_destroy(b);
  dx_sim_destroy(s);
  return st;
}

dx_status dx_sim_whole(dx_sim *s, dx_sim **view, dx_error *err) {
  *view = NULL;
  if (!s->dist) {
    *view = s;
    return DX_OK;
  }
  dx_world *f = NULL;
  DX_CHECK(dx_dist_gather(s->dist, &f, err));
  if (!f) return DX_OK;
  if (!s->view && !(s->view = calloc(1, sizeof *s->view)))
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (whole state)");
  dx_sim *v = s->view;
  /* a shallow copy: everything but the world is the simulation's own (the
   * protocol measures a whole world without the ranks: it is not the
   * distributed world's share) */
  *v = *s;
  v->w = f, v->dist = NULL, v->view = NULL, v->row_fn = NULL;
  memset(&v->cracks, 0, sizeof v->cracks);
  v->cracks_generation = 0;
  *view = v;
  return DX_OK;
}

dx_status dx_sim_sync_bodies(dx_sim *s, dx_error *err) {
  if (!s->dist || !s->bk) return DX_OK;
  return dx_breakage_sync_owners(s->bk, s->w, s->dist, err);
}

dx_status dx_sim_read_ranks(dx_sim *s, const char *path, dx_error *err) {
  if (!s->dist) return dx_error_set(err, DX_ERR_INTERNAL, "dx_sim_read_ranks: a one-world simulation");
  const dx_comm *c = dx_dist_comm(s->dist);
  /* t: the whole simulation of the file; with breakage a second reading
   * (t2) is split, and t's world stays every rank's whole world */
  dx_sim *t = NULL, *t2 = NULL;
  dx_status st = dx_sim_create(s->scene, &t, err);
  if (st == DX_OK) st = dx_checkpoint_read(t, path, err);
  if (st == DX_OK && s->bk) {
    st = dx_sim_create(s->scene, &t2, err);
    if (st == DX_OK) st = dx_checkpoint_read(t2, path, err);
  }
  DX_GOTO(dx_dist_agree(c, st, err), fail);
  dx_dist *nd = NULL;
  dx_sim *split = t2 ? t2 : t;
  st = dx_dist_create_from(c, split->w, 1, &nd, err);
  split->w = NULL; /* nd's now, or destroyed */
  DX_GOTO(st, fail);
  if (t2) {
    /* the file's bonds come with the whole world's layout */
    dx_dist_set_whole_all(nd, t->w);
    t->w = NULL;
    st = dx_dist_layout_from_whole(nd, err);
    if (st != DX_OK) {
      dx_dist_destroy(nd);
      goto fail;
    }
  } else {
    /* rank 0's whole world moves to the new split */
    dx_dist_set_whole(nd, dx_dist_take_whole(s->dist));
  }
  dx_dist_destroy(s->dist);
  s->dist = nd;
  s->w = dx_dist_local(nd);
  /* the file's protocol state (phase, servo, generated poses) and crack
   * state (on the whole world) */
  dx_protocol *op = s->protocol;
  s->protocol = t->protocol;
  t->protocol = op;
  dx_breakage_state *ob = s->bk;
  s->bk = t->bk;
  t->bk = ob;
  if (s->protocol) dx_protocol_set_dist(s->protocol, s->dist);
  s->fn_mean0 = t->fn_mean0;
  s->info = t->info;
  s->generation++;
  dx_sim_rearm(s);
fail:
  dx_sim_destroy(t2);
  dx_sim_destroy(t);
  return st;
}
