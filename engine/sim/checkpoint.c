/* Checkpoint writer and reader (format in checkpoint.h). */
#include "engine/sim/checkpoint.h"
#include "engine/sim/checkpoint_file.h"
#include "engine/sim/checkpoint_ranks.h"
#include "engine/par/dist.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "engine/breakage/breakage.h"
#include "engine/dem/contacts.h"
#include "base/bytes.h"
#include "base/fault.h"
#include "base/error.h"
#include "engine/output/run_row.h"
#include "engine/protocol/protocol.h"

static const char MAGIC[8] = {'D', 'X', 'C', 'H', 'K', 'P', 'T', '\0'};
#define BOM DX_CKPT_BOM
#define SEC_REQUIRED DX_CKPT_REQUIRED
#define TAG DX_CKPT_TAG
#define T_WRLD TAG('W', 'R', 'L', 'D')
#define T_PART TAG('P', 'A', 'R', 'T')
#define T_VERT TAG('V', 'E', 'R', 'T')
#define T_CONT TAG('C', 'O', 'N', 'T')
#define T_PROT TAG('P', 'R', 'O', 'T')
/* the contacts' held force (dx_contacts.hold: contacts born overlapping by a
 * split, docs/breakage.md), nc doubles in the order of CONT; written by
 * breakage-on worlds only.  A file without it (breakage off, or written
 * before holds existed) loads with nothing held */
#define T_HOLD TAG('H', 'O', 'L', 'D')
/* the bonds between newborn fragments (dx_bond, engine/dem/world.h): u64 n,
 * then n i32 a, b, age and n f64 fx, fy, m, px, py; written by breakage-on
 * worlds only, required (a build without them would release the parent's
 * internal forces at once) */
#define T_BOND TAG('B', 'O', 'N', 'D')
/* crack state (engine/breakage/breakage_save.c, versioned inside), only with breakage on */
#define T_XFEM TAG('X', 'F', 'E', 'M')
/* optional: refusals by reason and per-split audits (breakage_split.c), only
 * with breakage on; a file without them starts them at zero */
#define T_SPLT TAG('S', 'P', 'L', 'T')
/* optional: what the simulation keeps beyond its parts (<fn>_0); a file
 * without it (older builds) leaves the reader to recompute what it can */
#define T_SIMS TAG('S', 'I', 'M', 'S')
/* optional: the resolved scene JSON the file was written for, so a reader
 * refusing another scene can name the keys that differ (older files
 * without it get the hash alone) */
#define T_SCNJ TAG('S', 'C', 'N', 'J')
/* over ranks, the manifest (checkpoint_ranks.c): the parts (u32 n, u32 0,
 * then per part its file name in 160 bytes, payload length and checksum,
 * u64 each), and the bonds by particle id (u64 n, then n x u32 ida, idb,
 * age, f64 fx, fy, m, px, py); the manifest has no PART, VERT, CONT, HOLD
 * or BOND (the parts do) and its XFEM section has no bodies */
#define T_MANI TAG('M', 'A', 'N', 'I')
#define T_BNDI TAG('B', 'N', 'D', 'I')

/* Fixed scalars of the world. */
typedef struct world_scalars {
  double t, dt, alpha, skin;
  int64_t step, broad_builds, ngroups;
  dx_wall_group groups[16];
} world_scalars;

/* The resolved scene less the keys that may differ between runs from one
 * checkpoint (docs/direct-shear.md, "Checkpoints": the table of keys per
 * state); NULL when out of memory. */
/* Which keys may differ depends on the state the file holds (its class,
 * kept in the header's reserved0 word; 0 in files from before classes):
 * 0, any state: breakage, xfem, output, threads, name, contact.cache,
 *    time.steps and time.duration;
 * 1, the start of shearing (the confined checkpoint): also
 *    shear_box.sigma_v (the protocol re-confines the sample to it),
 *    shear_box.rld_end, shear_box.rld_rate, shear_box.output_rld (the rows'
 *    spacing: a finer series of the same shearing, e.g. to look for a
 *    contraction inside the first 0.1 % RLD) and every material's damping and
 *    viscous (the dissipation acts on motion; the confined sample is the
 *    same sample under another one, which the study of the peak needs),
 *    and time.dt_safety and time.dt (one sample sheared at several time
 *    steps isolates the step's error from the sample's: docs/benchmarks.md,
 *    "Accuracy and cost of the DEM step"). */
#define CLASS_ANY 0u
#define CLASS_SHEAR_START 1u
static cJSON *hashed_copy(const cJSON *root, uint32_t cls) {
  cJSON *c = cJSON_Duplicate(root, 1);
  if (!c) return NULL;
  cJSON *sb = cJSON_GetObjectItemCaseSensitive(c, "shear_box");
  if (sb && cls == CLASS_SHEAR_START) {
    static const char *const free_keys[] = {"sigma_v", "rld_end", "rld_rate", "output_rld"};
    for (size_t k = 0; k < sizeof free_keys / sizeof free_keys[0]; k++)
      cJSON_DeleteItemFromObjectCaseSensitive(sb, free_keys[k]);
  }
  cJSON *tm = cJSON_GetObjectItemCaseSensitive(c, "time");
  if (tm && cls == CLASS_SHEAR_START) {
    cJSON_DeleteItemFromObjectCaseSensitive(tm, "dt_safety");
    cJSON_DeleteItemFromObjectCaseSensitive(tm, "dt");
  }
  cJSON *mats = cJSON_GetObjectItemCaseSensitive(c, "materials");
  if (cls == CLASS_SHEAR_START && cJSON_IsArray(mats))
    for (cJSON *m = mats->child; m; m = m->next) {
      cJSON_DeleteItemFromObjectCaseSensitive(m, "damping");
      cJSON_DeleteItemFromObjectCaseSensitive(m, "viscous");
    }
  static const char *const drop[] = {"breakage", "xfem", "output", "threads", "name"};
  for (size_t k = 0; k < sizeof drop / sizeof drop[0]; k++) cJSON_DeleteItemFromObjectCaseSensitive(c, drop[k]);
  /* contact.cache and contact.ghost_margin change the speed, never a bit
   * of the state */
  cJSON *ct = cJSON_GetObjectItemCaseSensitive(c, "contact");
  if (ct) cJSON_DeleteItemFromObjectCaseSensitive(ct, "cache");
  if (ct) cJSON_DeleteItemFromObjectCaseSensitive(ct, "ghost_margin");
  cJSON *t = cJSON_GetObjectItemCaseSensitive(c, "time");
  if (t) {
    cJSON_DeleteItemFromObjectCaseSensitive(t, "steps");
    cJSON_DeleteItemFromObjectCaseSensitive(t, "duration");
  }
  return c;
}

/* Appends to msg (cap bytes, len used) the key paths where a and b differ
 * (a key missing on one side differs), at most *room more of them; *more
 * counts those left out. */
static void scene_diff(const cJSON *a, const cJSON *b, const char *at, char *msg, size_t cap,
                       size_t *len, int *room, int *more) {
  if (cJSON_IsObject(a) && cJSON_IsObject(b)) {
    char path[512];
    for (int side = 0; side < 2; side++) {
      const cJSON *x = side ? b : a, *y = side ? a : b;
      for (const cJSON *e = x->child; e; e = e->next) {
        const cJSON *o = cJSON_GetObjectItemCaseSensitive(y, e->string);
        if (side && o) continue; /* seen from a's side */
        snprintf(path, sizeof path, "%s%s%s", at, at[0] ? "." : "", e->string);
        if (o) scene_diff(side ? o : e, side ? e : o, path, msg, cap, len, room, more);
        else scene_diff(side ? NULL : e, side ? e : NULL, path, msg, cap, len, room, more);
      }
    }
    return;
  }
  if (cJSON_IsArray(a) && cJSON_IsArray(b) && cJSON_GetArraySize(a) == cJSON_GetArraySize(b)) {
    char path[512];
    int k = 0;
    for (const cJSON *x = a->child, *y = b->child; x && y; x = x->next, y = y->next, k++) {
      snprintf(path, sizeof path, "%s[%d]", at, k);
      scene_diff(x, y, path, msg, cap, len, room, more);
    }
    return;
  }
  if (a && b && cJSON_Compare(a, b, 1)) return;
  if (*room <= 0) {
    ++*more;
    return;
  }
  --*room;
  if (*len < cap) *len += (size_t)snprintf(msg + *len, cap - *len, "%s%s", *len ? ", " : "", at);
}

/* The hash of the scene for a checkpoint holding a state of class cls;
 * DX_ERR_NOMEM when the copy or the text of the tree could not be made.
 * Returning 0 there (as the public function must) made a reader under memory
 * pressure refuse a good file as "written for another scene", and a writer
 * store hash 0 in a file that no reader would accept. */
static dx_status scene_hash_class(const dx_scene *scene, uint32_t cls, uint64_t *out,
                                  dx_error *err) {
  *out = 0;
  const cJSON *root = scene->json;
  if (!root) return DX_OK;
  cJSON *c = hashed_copy(root, cls);
  if (!c) return dx_error_set(err, DX_ERR_NOMEM, "out of memory hashing the scene of a checkpoint");
  char *t = cJSON_PrintUnformatted(c);
  cJSON_Delete(c);
  if (!t) return dx_error_set(err, DX_ERR_NOMEM, "out of memory hashing the scene of a checkpoint");
  uint64_t h = dx_ckpt_fnv64(t, strlen(t));
  free(t);
  *out = h ? h : 1;
  return DX_OK;
}

uint64_t dx_checkpoint_scene_hash(const dx_scene *scene) {
  uint64_t h;
  dx_error e = {0};
  return scene_hash_class(scene, CLASS_ANY, &h, &e) == DX_OK ? h : 0;
}

/* ---- writing ------------------------------------------------------------- */

/* The bonds as section tag: u64 n, then per bond u32 a, b (slots, or with
 * by_id the particles' ids), age, f64 fx, fy, m, px, py. */
static void put_bonds(dx_bytes_writer *b, const dx_world *w, uint32_t tag, bool by_id, uint32_t *nsec) {
  size_t at = dx_ckpt_sec_begin(b, tag, SEC_REQUIRED, nsec);
  dx_bytes_put_u64(b, w->nbonds);
  for (size_t q = 0; q < w->nbonds; q++) {
    const dx_bond *bd = &w->bonds[q];
    dx_bytes_put_u32(b, (uint32_t)(by_id ? bd->ida : bd->a));
    dx_bytes_put_u32(b, (uint32_t)(by_id ? bd->idb : bd->b));
    dx_bytes_put_u32(b, (uint32_t)bd->age);
    dx_bytes_put_f64(b, bd->fx), dx_bytes_put_f64(b, bd->fy), dx_bytes_put_f64(b, bd->m);
    dx_bytes_put_f64(b, bd->px), dx_bytes_put_f64(b, bd->py);
  }
  dx_ckpt_sec_end(b, at);
}

/* The sections of a one-file checkpoint, or (manifest) of a manifest over
 * ranks: the shared state alone. */
static dx_status serialize(const dx_sim *sim, dx_bytes_writer *b, uint32_t *nsec, bool manifest,
                           dx_error *err) {
  const dx_world *w = sim->w;
  const dx_particles *p = &w->p;
  const dx_vertices *v = &w->v;
  const dx_contacts *c = &w->c;
  world_scalars ws;
  memset(&ws, 0, sizeof ws);
  ws.t = w->t, ws.dt = w->dt, ws.alpha = w->alpha, ws.skin = w->skin;
  ws.step = w->step, ws.broad_builds = w->broad_builds, ws.ngroups = w->ngroups;
  memcpy(ws.groups, w->groups, sizeof ws.groups);
  size_t at = dx_ckpt_sec_begin(b, T_WRLD, SEC_REQUIRED, nsec);
  dx_bytes_put(b, &ws, sizeof ws);
  dx_ckpt_sec_end(b, at);

  uint64_t np = p->count, nv = v->count, nc = c->count;
  if (manifest) goto shared;
  at = dx_ckpt_sec_begin(b, T_PART, SEC_REQUIRED, nsec);
  dx_bytes_put_u64(b, np);
  const double *pd[] = {p->x, p->y, p->theta, p->vx, p->vy, p->omega, p->fx, p->fy, p->torque,
                        p->mass, p->inertia, p->inv_mass, p->inv_inertia, p->area, p->radius,
                        w->x_ref, w->y_ref, w->th_ref, w->bx0, w->by0, w->bth0};
  for (size_t k = 0; k < sizeof pd / sizeof pd[0]; k++) DX_BYTES_PUT_ARRAY(b, pd[k], np);
  const int32_t *pi[] = {p->vert_begin, p->vert_count, p->material, p->id, p->parent, p->crack, p->group};
  for (size_t k = 0; k < sizeof pi / sizeof pi[0]; k++) DX_BYTES_PUT_ARRAY(b, pi[k], np);
  DX_BYTES_PUT_ARRAY(b, p->flags, np);
  dx_ckpt_sec_end(b, at);

  at = dx_ckpt_sec_begin(b, T_VERT, SEC_REQUIRED, nsec);
  dx_bytes_put_u64(b, nv);
  const double *vd[] = {v->lx, v->ly, v->wx, v->wy};
  for (size_t k = 0; k < sizeof vd / sizeof vd[0]; k++) DX_BYTES_PUT_ARRAY(b, vd[k], nv);
  dx_ckpt_sec_end(b, at);

  at = dx_ckpt_sec_begin(b, T_CONT, SEC_REQUIRED, nsec);
  dx_bytes_put_u64(b, nc);
  const int32_t *ci[] = {c->i, c->j, c->age};
  for (size_t k = 0; k < sizeof ci / sizeof ci[0]; k++) DX_BYTES_PUT_ARRAY(b, ci[k], nc);
  DX_BYTES_PUT_ARRAY(b, c->slip, nc);
  /* the force vector is derived from fn, ft and n (dx_contact_fx) */
  const double *cd[] = {c->nx, c->ny, c->px, c->py, c->area, c->chord, c->fn, c->ft,
                        c->l0, w->c_kn, w->c_ks, w->c_mu, w->c_cn};
  /* l0 and c_cn exist only for the energy law and viscous damping: absent
   * arrays are written as zeros so the section layout never changes */
  for (size_t k = 0; k < sizeof cd / sizeof cd[0]; k++) {
    if (cd[k]) DX_BYTES_PUT_ARRAY(b, cd[k], nc);
    else dx_bytes_put_zeros(b, nc * sizeof(double));
  }
  /* the particle -> contact incidence, exactly as the pipeline built it */
  DX_BYTES_PUT_ARRAY(b, w->inc_off, np + 2);
  DX_BYTES_PUT_ARRAY(b, w->inc_idx, 2 * nc);
  dx_ckpt_sec_end(b, at);
  if (c->hold) {
    /* required: a build that ignored it would release every held force at
     * once, the launch the hold exists to prevent */
    at = dx_ckpt_sec_begin(b, T_HOLD, SEC_REQUIRED, nsec);
    dx_bytes_put_u64(b, nc);
    DX_BYTES_PUT_ARRAY(b, c->hold, nc);
    dx_ckpt_sec_end(b, at);
    put_bonds(b, w, T_BOND, false, nsec);
  }

shared:
  if (manifest && sim->bk) {
    put_bonds(b, w, T_BNDI, true, nsec);
  }
  if (sim->protocol) {
    at = dx_ckpt_sec_begin(b, T_PROT, SEC_REQUIRED, nsec);
    dx_protocol_save(sim->protocol, b);
    dx_ckpt_sec_end(b, at);
  }
  if (sim->bk) {
    /* required: a reader that cannot rebuild the cracks must not run on
     * without them (this build reads it into a breakage-off world too, and
     * drops it there) */
    at = dx_ckpt_sec_begin(b, T_XFEM, SEC_REQUIRED, nsec);
    if (manifest) {
      /* the whole world's bookkeeping in id order (the parts' slot order),
       * the bodies in the parts */
      dx_world *W = dx_dist_whole(sim->dist);
      DX_CHECK(dx_world_sort_ids(W, err));
      dx_breakage_save_shared(sim->bk, W, W->order, b);
    } else {
      dx_breakage_save(sim->bk, w, b);
    }
    dx_ckpt_sec_end(b, at);
    at = dx_ckpt_sec_begin(b, T_SPLT, 0, nsec);
    dx_breakage_split_save(sim->bk, b);
    dx_ckpt_sec_end(b, at);
  }
  at = dx_ckpt_sec_begin(b, T_SIMS, 0, nsec);
  dx_bytes_put_f64(b, sim->fn_mean0);
  dx_ckpt_sec_end(b, at);
  if (sim->scene->json) {
    char *txt = cJSON_PrintUnformatted(sim->scene->json);
    if (!txt) return dx_error_set(err, DX_ERR_NOMEM, "out of memory serializing the checkpoint");
    at = dx_ckpt_sec_begin(b, T_SCNJ, 0, nsec);
    dx_bytes_put(b, txt, strlen(txt));
    dx_ckpt_sec_end(b, at);
    free(txt);
  }
  if (b->nomem) return dx_error_set(err, DX_ERR_NOMEM, "out of memory serializing the checkpoint");
  return DX_OK;
}

/* The header's payload fields for payload b (nsec sections). */
static void seal(dx_ckpt_header *h, const dx_bytes_writer *b, uint32_t nsec) {
  h->payload_len = b->n;
  h->checksum = dx_ckpt_fnv64(b->p, b->n);
  h->nsections = nsec;
}

/* The header of a checkpoint of sim's state whose payload is b (nsec
 * sections). */
static dx_status header_of(const dx_sim *sim, const dx_bytes_writer *b, uint32_t nsec,
                           dx_ckpt_header *h, dx_error *err) {
  memset(h, 0, sizeof *h);
  memcpy(h->magic, MAGIC, 8);
  h->format = DX_CHECKPOINT_FORMAT;
  h->bom = BOM;
  snprintf(h->version, sizeof h->version, "%s", DX_VERSION_STRING);
  /* the state decides which keys a later run may change */
  uint32_t cls = sim->protocol && dx_protocol_at_shear_start(sim->protocol, sim->w) ? CLASS_SHEAR_START
                                                                                   : CLASS_ANY;
  DX_CHECK(scene_hash_class(sim->scene, cls, &h->scene_hash, err));
  h->reserved0 = cls;
  seal(h, b, nsec);
  return DX_OK;
}

dx_status dx_checkpoint_write(const dx_sim *sim, const char *path, dx_error *err) {
  dx_bytes_writer b = {0};
  uint32_t nsec = 0;
  dx_status st;
  DX_GOTO(serialize(sim, &b, &nsec, false, err), done);
  dx_ckpt_header h;
  DX_GOTO(header_of(sim, &b, nsec, &h, err), done);
  st = dx_ckpt_write_file(path, &h, b.p, b.n, err);
done:
  dx_bytes_writer_free(&b);
  return st;
}

dx_status dx_checkpoint_write_ranks(const dx_sim *sim, const char *path, dx_error *err) {
  if (!sim->dist) return dx_checkpoint_write(sim, path, err);
  const dx_comm *c = dx_dist_comm(sim->dist);
  const int me = dx_comm_rank(c), P = dx_comm_size(c);
  dx_ckpt_part_info mine;
  dx_ckpt_header h;
  dx_bytes_writer b = {0};
  uint32_t nsec = 0;
  void *all = NULL;
  size_t *off = malloc(((size_t)P + 1) * sizeof *off);
  dx_status st = off ? DX_OK : dx_error_set(err, DX_ERR_NOMEM, "out of memory (checkpoint parts)");
  /* 1. each rank its part (the scene hash of the state's class, as the
   *    manifest's header has it) */
  if (st == DX_OK) st = header_of(sim, &b, 0, &h, err);
  if (st == DX_OK) st = dx_ckpt_part_write(sim, path, h.scene_hash, &mine, err);
  DX_GOTO(dx_dist_agree(c, st, err), done);
  /* 2. rank 0 the manifest naming them, once every part is in place */
  DX_GOTO(dx_comm_allgatherv(c, &mine, sizeof mine, &all, off, err), done);
  if (me == 0) {
    dx_bytes_writer_free(&b);
    st = serialize(sim, &b, &nsec, true, err);
    if (st == DX_OK) {
      size_t at = dx_ckpt_sec_begin(&b, T_MANI, SEC_REQUIRED, &nsec);
      dx_bytes_put_u32(&b, (uint32_t)P);
      dx_bytes_put_u32(&b, 0);
      for (int r = 0; r < P; r++) {
        const dx_ckpt_part_info *pi = (const dx_ckpt_part_info *)((const char *)all + off[r]);
        dx_bytes_put(&b, pi->name, DX_CKPT_PART_NAME);
        dx_bytes_put_u64(&b, pi->len);
        dx_bytes_put_u64(&b, pi->checksum);
      }
      dx_ckpt_sec_end(&b, at);
      /* the parts' header, scene hash and class, with the manifest's payload */
      if (b.nomem) st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (checkpoint manifest)");
      else seal(&h, &b, nsec);
    }
    if (st == DX_OK) st = dx_ckpt_write_file(path, &h, b.p, b.n, err);
    /* 3. the older generations' parts are no longer named */
    if (st == DX_OK) dx_ckpt_parts_prune(path, (const dx_ckpt_part_info *)all, P);
  }
  st = dx_dist_agree(c, st, err);
done:
  dx_bytes_writer_free(&b);
  free(all), free(off);
  return st;
}

/* ---- reading ---------------------------------------------------------------- */

typedef dx_ckpt_sec sec;

static dx_status fail(dx_error *err, const char *path, const char *fmt, const char *what) {
  return dx_error_set(err, DX_ERR_CHECKPOINT, fmt, path, what);
}

/* Element k of an int32 array inside the file, whatever its alignment. */
static int32_t at_i32(const void *a, uint64_t k) {
  int32_t v;
  memcpy(&v, (const unsigned char *)a + 4 * k, 4);
  return v;
}

static dx_status realloc_d(double **a, size_t n, dx_error *err) {
  free(*a);
  *a = aligned_alloc(64, ((n + 1) * sizeof(double) + 63) & ~(size_t)63);
  if (!*a) return dx_error_set(err, DX_ERR_NOMEM, "out of memory restoring a checkpoint");
  return DX_OK;
}

static dx_status apply(dx_sim *sim, const char *path, sec *secs, int ns, dx_error *err) {
  dx_world *w = sim->w;
  const sec *sw = NULL, *sp = NULL, *sv = NULL, *sc = NULL, *spr = NULL, *sx = NULL, *ss = NULL;
  const sec *sh = NULL, *ssp = NULL, *sbd = NULL;
  for (int k = 0; k < ns; k++) {
    if (secs[k].tag == T_WRLD) sw = &secs[k];
    else if (secs[k].tag == T_PART) sp = &secs[k];
    else if (secs[k].tag == T_VERT) sv = &secs[k];
    else if (secs[k].tag == T_CONT) sc = &secs[k];
    else if (secs[k].tag == T_PROT) spr = &secs[k];
    else if (secs[k].tag == T_XFEM) sx = &secs[k];
    else if (secs[k].tag == T_SIMS) ss = &secs[k];
    else if (secs[k].tag == T_HOLD) sh = &secs[k];
    else if (secs[k].tag == T_SPLT) ssp = &secs[k];
    else if (secs[k].tag == T_BOND) sbd = &secs[k];
  }
  if (ss && ss->len != 8) return fail(err, path, "checkpoint %s: section %s has the wrong size", "SIMS");
  if (!sw || !sp || !sv || !sc)
    return fail(err, path, "checkpoint %s: missing section %s", !sw ? "WRLD" : !sp ? "PART" : !sv ? "VERT" : "CONT");
  if (!spr != !sim->protocol)
    return fail(err, path, "checkpoint %s: %s", spr ? "has a protocol state but the scene has no protocol"
                                                    : "has no protocol state but the scene has a protocol");
  /* parse everything first: nothing changes in w until every size checks */
  world_scalars ws;
  if (sw->len != sizeof ws) return fail(err, path, "checkpoint %s: section %s has the wrong size", "WRLD");
  memcpy(&ws, sw->data, sizeof ws);
  if (ws.ngroups < 0 || ws.ngroups > 16) return fail(err, path, "checkpoint %s: %s", "wall group count out of range");
  dx_bytes_reader r = dx_bytes_reader_of(sp->data, sp->len);
  uint64_t np = dx_bytes_get_u64(&r), nv, nc, npv;
  const double *pd[21];
  for (int k = 0; k < 21; k++) pd[k] = dx_bytes_take_array(&r, np, sizeof(double));
  const int32_t *pi[7];
  for (int k = 0; k < 7; k++) pi[k] = dx_bytes_take_array(&r, np, sizeof(int32_t));
  const uint32_t *pf = dx_bytes_take_array(&r, np, sizeof(uint32_t));
  if (r.short_read || dx_bytes_remaining(&r)) return fail(err, path, "checkpoint %s: section %s has the wrong size", "PART");
  dx_bytes_reader rv = dx_bytes_reader_of(sv->data, sv->len);
  nv = dx_bytes_get_u64(&rv);
  const double *vd[4];
  for (int k = 0; k < 4; k++) vd[k] = dx_bytes_take_array(&rv, nv, sizeof(double));
  if (rv.short_read || dx_bytes_remaining(&rv)) return fail(err, path, "checkpoint %s: section %s has the wrong size", "VERT");
  dx_bytes_reader rc = dx_bytes_reader_of(sc->data, sc->len);
  nc = dx_bytes_get_u64(&rc);
  const int32_t *ci = dx_bytes_take_array(&rc, nc, 4), *cj = dx_bytes_take_array(&rc, nc, 4);
  const int32_t *cage = dx_bytes_take_array(&rc, nc, 4);
  const uint8_t *cslip = dx_bytes_take_array(&rc, nc, 1);
  const double *cd[13];
  for (int k = 0; k < 13; k++) cd[k] = dx_bytes_take_array(&rc, nc, sizeof(double));
  const int32_t *ioff = dx_bytes_take_array(&rc, np + 2, 4);
  const int32_t *iidx = dx_bytes_take_array(&rc, 2 * nc, 4);
  if (rc.short_read || dx_bytes_remaining(&rc)) return fail(err, path, "checkpoint %s: section %s has the wrong size", "CONT");
  const double *chold = NULL;
  if (sh) {
    dx_bytes_reader rh = dx_bytes_reader_of(sh->data, sh->len);
    uint64_t nh = dx_bytes_get_u64(&rh);
    chold = dx_bytes_take_array(&rh, nh, sizeof(double));
    if (rh.short_read || dx_bytes_remaining(&rh) || nh != nc)
      return fail(err, path, "checkpoint %s: section %s has the wrong size", "HOLD");
  }
  /* bonds: parsed and checked here, copied with the contacts below */
  uint64_t nbond = 0;
  dx_bytes_reader rb = {0};
  if (sbd) {
    rb = dx_bytes_reader_of(sbd->data, sbd->len);
    nbond = dx_bytes_get_u64(&rb);
    if (nbond > sbd->len / 52 || sbd->len != 8 + 52 * nbond)
      return fail(err, path, "checkpoint %s: section %s has the wrong size", "BOND");
    dx_bytes_reader chk = rb;
    for (uint64_t q = 0; q < nbond; q++) {
      uint32_t a = dx_bytes_get_u32(&chk), b = dx_bytes_get_u32(&chk), age = dx_bytes_get_u32(&chk);
      for (int f = 0; f < 5; f++) (void)dx_bytes_get_f64(&chk);
      if ((uint64_t)a >= np || (uint64_t)b >= np || a == b || age > (uint32_t)INT32_MAX)
        return fail(err, path, "checkpoint %s: %s", "a fragment bond names a particle that does not exist");
    }
  }
  /* consistency: vertex ranges and contact indices inside the arrays */
  for (uint64_t k = 0; k < np; k++)
    if (pi[0][k] < 0 || pi[1][k] < 3 || pi[1][k] > DX_MAX_VERTS || (uint64_t)pi[0][k] + (uint64_t)pi[1][k] > nv)
      return fail(err, path, "checkpoint %s: %s", "a particle's vertex range is outside the vertex array");
  for (uint64_t k = 0; k < nc; k++)
    if (ci[k] < 0 || cj[k] < 0 || ci[k] == cj[k] || (uint64_t)ci[k] >= np || (uint64_t)cj[k] >= np)
      return fail(err, path, "checkpoint %s: %s", "a contact names a particle that does not exist");
  /* the contact list is sorted by the pair of ids (i the lower) without
   * repeats: the next rebuild carries the history over by merging on that
   * key (docs/architecture.md, "Order and determinism") */
  for (uint64_t k = 0; k < nc; k++) {
    int64_t a = at_i32(pi[3], (uint64_t)at_i32(ci, k)), b = at_i32(pi[3], (uint64_t)at_i32(cj, k));
    if (a >= b) return fail(err, path, "checkpoint %s: %s", "a contact's i has not the lower id (a build before 2026-12-18 wrote its contacts in slot order, which differs after a split: resume from the run's confined checkpoint)");
    if (k == 0) continue;
    int64_t a0 = at_i32(pi[3], (uint64_t)at_i32(ci, k - 1)), b0 = at_i32(pi[3], (uint64_t)at_i32(cj, k - 1));
    if (a < a0 || (a == a0 && b <= b0))
      return fail(err, path, "checkpoint %s: %s", "the contact list is not sorted by particle ids (a build before 2026-12-18 wrote its contacts in slot order, which differs after a split: resume from the run's confined checkpoint)");
  }
  /* indices the arrays are read through: the contact parameters index the
   * scene's materials by p.material (a file of another build or a damaged
   * one made dx_contacts_rebuild read past them: found by fuzzing), the
   * force reduction walks the incidence */
  for (uint64_t k = 0; k < np; k++)
    if (at_i32(pi[2], k) < 0 || at_i32(pi[2], k) >= sim->scene->nmaterials)
      return fail(err, path, "checkpoint %s: %s", "a particle's material is not one of the scene's");
  /* the incidence follows the contacts' slip bytes: not 4-byte aligned in
   * the file, so it is read through at_i32 (memcpy) */
  if (at_i32(ioff, 0) != 0 || (uint64_t)at_i32(ioff, np) != 2 * nc)
    return fail(err, path, "checkpoint %s: %s", "the contact incidence does not cover the contacts");
  for (uint64_t k = 0; k < np; k++) {
    int32_t q0 = at_i32(ioff, k), q1 = at_i32(ioff, k + 1);
    if (q1 < q0) return fail(err, path, "checkpoint %s: %s", "the contact incidence is not ascending");
    for (int32_t q = q0; q < q1; q++) {
      int32_t m = at_i32(iidx, (uint64_t)q);
      if (m < 0 || (uint64_t)m >= nc || (at_i32(ci, (uint64_t)m) != (int32_t)k && at_i32(cj, (uint64_t)m) != (int32_t)k))
        return fail(err, path, "checkpoint %s: %s", "the contact incidence names a contact of another particle");
    }
  }
  npv = np;
  /* the crack state, when both the file and the world have one */
  if (sx && sim->bk) {
    dx_status st = dx_breakage_check_saved(sx->data, sx->len, np, pi[5], err);
    if (st != DX_OK) {
      dx_error_prefix(err, "checkpoint %s", path);
      return st;
    }
  }

  /* apply */
  dx_particles *p = &w->p;
  DX_CHECK(dx_world_reserve(w, npv, nv, nc, err));
  p->count = npv;
  double *pdst[] = {p->x, p->y, p->theta, p->vx, p->vy, p->omega, p->fx, p->fy, p->torque,
                    p->mass, p->inertia, p->inv_mass, p->inv_inertia, p->area, p->radius};
  for (int k = 0; k < 15; k++) memcpy(pdst[k], pd[k], npv * sizeof(double));
  int32_t *idst[] = {p->vert_begin, p->vert_count, p->material, p->id, p->parent, p->crack, p->group};
  for (int k = 0; k < 7; k++) memcpy(idst[k], pi[k], npv * sizeof(int32_t));
  memcpy(p->flags, pf, npv * sizeof(uint32_t));
  w->v.count = nv;
  double *vdst[] = {w->v.lx, w->v.ly, w->v.wx, w->v.wy};
  for (int k = 0; k < 4; k++) memcpy(vdst[k], vd[k], nv * sizeof(double));
  DX_CHECK(realloc_d(&w->x_ref, npv, err));
  DX_CHECK(realloc_d(&w->y_ref, npv, err));
  DX_CHECK(realloc_d(&w->th_ref, npv, err));
  memcpy(w->x_ref, pd[15], npv * sizeof(double));
  memcpy(w->y_ref, pd[16], npv * sizeof(double));
  memcpy(w->th_ref, pd[17], npv * sizeof(double));
  w->t = ws.t, w->dt = ws.dt, w->alpha = ws.alpha, w->skin = ws.skin;
  w->step = ws.step;
  w->ngroups = (int)ws.ngroups;
  memcpy(w->groups, ws.groups, sizeof w->groups);
  /* the shear box's walls are now the file's: the protocol measures the box
   * from them and widens end blocks built for a shorter rld_end (before the
   * rebuild, which sizes the broad phase from their bounding radii) */
  if (sim->protocol) dx_protocol_adopt_walls(sim->protocol, w);
  /* a rebuild sizes the broad phase boxes and incidence for this particle
   * count (and gives the BVH the new particles); its contact list is then
   * replaced by the saved one, history and rebuild reference included */
  DX_CHECK(dx_contacts_rebuild(w, err));
  memcpy(w->bx0, pd[18], npv * sizeof(double));
  memcpy(w->by0, pd[19], npv * sizeof(double));
  memcpy(w->bth0, pd[20], npv * sizeof(double));
  DX_CHECK(dx_contacts_reserve(w, nc, err));
  dx_contacts *c = &w->c;
  c->count = nc;
  /* with no contacts saved the contact arrays may never have been allocated
   * (NULL), and memcpy from or to NULL is undefined even for 0 bytes */
  if (nc > 0) {
    memcpy(c->i, ci, nc * 4), memcpy(c->j, cj, nc * 4), memcpy(c->age, cage, nc * 4);
    memcpy(c->slip, cslip, nc);
    double *cdst[] = {c->nx, c->ny, c->px, c->py, c->area, c->chord, c->fn, c->ft,
                      c->l0, w->c_kn, w->c_ks, w->c_mu, w->c_cn};
    for (int k = 0; k < 13; k++)
      if (cdst[k]) memcpy(cdst[k], cd[k], nc * sizeof(double));
    /* a breakage-off world has no holds (a breakage-on file's are dropped
     * with its cracks); a file without them holds nothing */
    if (c->hold && chold) memcpy(c->hold, chold, nc * sizeof(double));
    else if (c->hold) memset(c->hold, 0, nc * sizeof(double));
    /* the narrow phase's memory is not saved: it starts empty, which costs
     * the resumed run's first step the full kernel and changes no bit */
    if (c->nkey) memset(c->nkey, 0, nc * sizeof *c->nkey);
  }
  /* bonds only into a breakage-on world (a breakage-off one drops them with
   * the cracks) */
  w->nbonds = 0;
  for (uint64_t q = 0; c->hold && q < nbond; q++) {
    dx_bond bd;
    bd.a = (int32_t)dx_bytes_get_u32(&rb), bd.b = (int32_t)dx_bytes_get_u32(&rb);
    bd.age = (int32_t)dx_bytes_get_u32(&rb);
    bd.fx = dx_bytes_get_f64(&rb), bd.fy = dx_bytes_get_f64(&rb), bd.m = dx_bytes_get_f64(&rb);
    bd.px = dx_bytes_get_f64(&rb), bd.py = dx_bytes_get_f64(&rb);
    DX_CHECK(dx_world_add_bond(w, &bd, err));
  }
  memcpy(w->inc_off, ioff, (npv + 2) * 4);
  free(w->inc_idx);
  w->inc_idx = malloc((2 * nc + 1) * 4);
  if (!w->inc_idx) return dx_error_set(err, DX_ERR_NOMEM, "out of memory restoring a checkpoint");
  memcpy(w->inc_idx, iidx, 2 * nc * 4);
  w->broad_builds = ws.broad_builds;
  if (spr) {
    dx_status st = dx_protocol_load(sim->protocol, spr->data, spr->len, err);
    if (st != DX_OK) {
      dx_error_prefix(err, "checkpoint %s", path);
      return st;
    }
  }
  /* breakage: the saved cracks into a breakage-on world; otherwise (a
   * file written with breakage off, or a breakage-off world) the loaded
   * particles start intact, with no body slots */
  dx_status st = sx && sim->bk ? dx_breakage_load(sim->bk, w, sx->data, sx->len, err)
                              : dx_breakage_restart(&sim->bk, w, err);
  if (st == DX_OK && sx && ssp && sim->bk)
    st = dx_breakage_split_load(sim->bk, ssp->data, ssp->len, err);
  if (st != DX_OK) {
    dx_error_prefix(err, "checkpoint %s", path);
    return st;
  }
  /* <fn>_0: saved (SIMS), or, in a file without it, the loaded world's when
   * the file holds the rld-0 state itself (the confined checkpoint: shearing,
   * no step of it yet); otherwise unknown */
  sim->fn_mean0 = NAN;
  if (ss) {
    dx_bytes_reader r = {ss->data, ss->len, 0, false};
    sim->fn_mean0 = dx_bytes_get_f64(&r);
  } else if (sim->protocol && dx_protocol_phase(sim->protocol) == DX_PHASE_SHEARING) {
    dx_proto_stats ps;
    dx_protocol_stats(sim->protocol, w, &ps);
    if (ps.phase_steps == 0) sim->fn_mean0 = dx_row_fn_mean(w);
  }
  return DX_OK;
}

dx_status dx_checkpoint_read(dx_sim *sim, const char *path, dx_error *err) {
  unsigned char *data = NULL;
  size_t n = 0;
  DX_CHECK(dx_ckpt_load(path, &data, &n, err));
  dx_status st = DX_OK;
  dx_ckpt_header h;
  sec secs[64];
  int ns = 0;
  dx_scene *reread = NULL; /* the file's scene as this build reads it */
  dx_ckpt_assembled parts = {0}; /* a manifest's parts */
  if (n < sizeof h) {
    st = dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: truncated (%zu bytes, the header alone is %zu)",
                      path, n, sizeof h);
    goto done;
  }
  memcpy(&h, data, sizeof h);
  const uint64_t file_hash = h.scene_hash; /* the parts carry it too */
  if (memcmp(h.magic, MAGIC, 8) != 0) {
    st = fail(err, path, "checkpoint %s: %s", "not a dexfem checkpoint (wrong magic)");
    goto done;
  }
  if (h.bom != BOM) {
    st = fail(err, path, "checkpoint %s: %s", "written on a machine of the other byte order");
    goto done;
  }
  if (h.format != DX_CHECKPOINT_FORMAT && !(h.format == 2 && sim->scene->thickness == 1.0)) {
    h.version[15] = '\0';
    st = dx_error_set(err, DX_ERR_CHECKPOINT,
                      "checkpoint %s: format version %u (dexfem %s), this build reads version %u (dexfem %s)",
                      path, h.format, h.version, DX_CHECKPOINT_FORMAT, DX_VERSION_STRING);
    goto done;
  }
  if (h.payload_len != n - sizeof h) {
    st = dx_error_set(err, DX_ERR_CHECKPOINT,
                      "checkpoint %s: truncated or padded: the header says %llu payload bytes, the file has %zu",
                      path, (unsigned long long)h.payload_len, n - sizeof h);
    goto done;
  }
  uint64_t sum = dx_ckpt_fnv64(data + sizeof h, n - sizeof h);
  if (sum != h.checksum) {
    st = dx_error_set(err, DX_ERR_CHECKPOINT,
                      "checkpoint %s: damaged: checksum %016llx, expected %016llx", path,
                      (unsigned long long)sum, (unsigned long long)h.checksum);
    goto done;
  }
  dx_bytes_reader r = dx_bytes_reader_of(data + sizeof h, n - sizeof h);
  for (uint32_t k = 0; k < h.nsections; k++) {
    uint32_t tag = dx_bytes_get_u32(&r), flags = dx_bytes_get_u32(&r);
    uint64_t len = dx_bytes_get_u64(&r);
    const unsigned char *q = dx_bytes_take_array(&r, len, 1);
    if (r.short_read) {
      st = fail(err, path, "checkpoint %s: %s", "a section runs past the end of the file");
      goto done;
    }
    bool known = tag == T_WRLD || tag == T_PART || tag == T_VERT || tag == T_CONT || tag == T_PROT ||
                 tag == T_HOLD || tag == T_BOND || tag == T_SPLT || tag == T_XFEM || tag == T_SIMS || tag == T_SCNJ ||
                 tag == T_MANI || tag == T_BNDI;
    if (!known && (flags & SEC_REQUIRED)) {
      char t4[5] = {(char)(tag & 255), (char)(tag >> 8 & 255), (char)(tag >> 16 & 255), (char)(tag >> 24), 0};
      st = dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: required section '%s' unknown to this build",
                        path, t4);
      goto done;
    }
    if (!known) continue;
    if (ns == 64) {
      st = fail(err, path, "checkpoint %s: %s", "too many sections");
      goto done;
    }
    secs[ns++] = (sec){tag, flags, q, (size_t)len};
  }
  if (dx_bytes_remaining(&r)) {
    st = fail(err, path, "checkpoint %s: %s", "bytes after the last section");
    goto done;
  }
  if (h.reserved0 > CLASS_SHEAR_START) {
    st = dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: state class %u unknown to this build", path,
                      h.reserved0);
    goto done;
  }
  const char *may = h.reserved0 == CLASS_SHEAR_START
                        ? "breakage, xfem, output, threads, name, time.steps, time.duration, "
                          "shear_box.sigma_v, shear_box.rld_end, shear_box.rld_rate, shear_box.output_rld, "
                          "time.dt_safety, time.dt and materials[].damping and .viscous"
                        : "breakage, xfem, output, threads, name, time.steps and time.duration";
  const sec *scnj = NULL;
  for (int k = 0; k < ns; k++)
    if (secs[k].tag == T_SCNJ) scnj = &secs[k];
  uint64_t sh;
  if ((st = scene_hash_class(sim->scene, h.reserved0, &sh, err)) != DX_OK) goto done;
  if (sh != h.scene_hash && scnj) {
    /* The file's scene read by this build: keys added since it was written
     * take their defaults, which keep the old behaviour, so a file differs
     * from this scene only where the re-read scene does (a new key alone
     * must not orphan every checkpoint written before it). */
    char *text = malloc(scnj->len + 1);
    dx_error e2 = {0};
    if (!text) {
      st = dx_error_set(err, DX_ERR_NOMEM, "out of memory reading the scene of checkpoint %s", path);
      goto done;
    }
    memcpy(text, scnj->data, scnj->len);
    text[scnj->len] = 0;
    uint64_t sh_old = 0;
    if (dx_scene_parse(path, text, NULL, 0, &reread, &e2) == DX_OK &&
        scene_hash_class(reread, h.reserved0, &sh_old, &e2) == DX_OK && sh_old == sh)
      h.scene_hash = sh;
    free(text);
  }
  if (sh != h.scene_hash) {
    /* name the keys, from the scene the file holds (when it does) */
    char keys[768] = "";
    size_t kl = 0;
    int room = 12, more = 0;
    if (scnj && sim->scene->json) {
      /* named from the re-read scene when this build could read it: keys
       * added since then at their defaults are no difference */
      cJSON *old = reread && reread->json ? cJSON_Duplicate(reread->json, 1)
                                          : cJSON_ParseWithLength((const char *)scnj->data, scnj->len);
      cJSON *a = old ? hashed_copy(old, h.reserved0) : NULL, *b = hashed_copy(sim->scene->json, h.reserved0);
      if (a && b) scene_diff(a, b, "", keys, sizeof keys, &kl, &room, &more);
      cJSON_Delete(a), cJSON_Delete(b), cJSON_Delete(old);
    }
    if (kl)
      st = dx_error_set(err, DX_ERR_CHECKPOINT,
                        "checkpoint %s: written for another scene: %s%s %s (only %s may)", path, keys,
                        more ? " and more keys" : "", room == 11 && !more ? "differs" : "differ", may);
    else
      st = dx_error_set(err, DX_ERR_CHECKPOINT,
                        "checkpoint %s: written for another scene (scene hash %016llx, this scene %016llx): "
                        "only %s may differ",
                        path, (unsigned long long)h.scene_hash, (unsigned long long)sh, may);
    goto done;
  }
  /* the confined sample, loaded for another sigma_v: re-confined first */
  double old_sv = NAN, old_safety = NAN, old_dt = 0; /* time.dt: 0 = derived */
  if (h.reserved0 == CLASS_SHEAR_START && scnj) {
    cJSON *old = cJSON_ParseWithLength((const char *)scnj->data, scnj->len);
    const cJSON *sv = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(old, "shear_box"), "sigma_v");
    if (cJSON_IsNumber(sv)) old_sv = sv->valuedouble;
    const cJSON *tm = cJSON_GetObjectItemCaseSensitive(old, "time");
    const cJSON *sf = cJSON_GetObjectItemCaseSensitive(tm, "dt_safety");
    const cJSON *fd = cJSON_GetObjectItemCaseSensitive(tm, "dt");
    if (cJSON_IsNumber(sf)) old_safety = sf->valuedouble;
    if (cJSON_IsNumber(fd)) old_dt = fd->valuedouble;
    cJSON_Delete(old);
  }
  /* a manifest (over ranks): its parts put together into the one-file
   * sections, checked against it first */
  const sec *mani = NULL, *xfem = NULL;
  for (int k = 0; k < ns; k++) {
    if (secs[k].tag == T_MANI) mani = &secs[k];
    if (secs[k].tag == T_XFEM) xfem = &secs[k];
  }
  if (mani) {
    const sec *wrld = NULL, *bndi = NULL;
    for (int k = 0; k < ns; k++) {
      if (secs[k].tag == T_WRLD) wrld = &secs[k];
      if (secs[k].tag == T_BNDI) bndi = &secs[k];
      if (secs[k].tag == T_PART || secs[k].tag == T_VERT || secs[k].tag == T_CONT ||
          secs[k].tag == T_HOLD || secs[k].tag == T_BOND) {
        st = fail(err, path, "checkpoint %s: %s", "a manifest with the sections of a whole file");
        goto done;
      }
    }
    if ((st = dx_ckpt_assemble(path, file_hash, mani, wrld, bndi, xfem != NULL, &parts, err)) != DX_OK)
      goto done;
    dx_bytes_reader ar = dx_bytes_reader_of(parts.secs.p, parts.secs.n);
    for (uint32_t k = 0; k < parts.nsecs && ns < 64; k++) {
      uint32_t tag = dx_bytes_get_u32(&ar), flags = dx_bytes_get_u32(&ar);
      uint64_t len = dx_bytes_get_u64(&ar);
      secs[ns++] = (sec){tag, flags, dx_bytes_take_array(&ar, len, 1), (size_t)len};
    }
  }
  st = apply(sim, path, secs, ns, err);
  /* the put-together world's incidence as a gather builds it, and the
   * parts' XFEM bodies */
  if (st == DX_OK && mani) st = dx_world_incidence(sim->w, err);
  if (st == DX_OK && mani && xfem && sim->bk) {
    st = dx_breakage_take_held(sim->bk, sim->w, parts.held.p, parts.held.n, err);
    if (st != DX_OK) dx_error_prefix(err, "checkpoint %s", path);
  }
  /* a confined sample may be sheared under another damping: the scene's
   * dissipation, not the file's (the same values when the scenes agree) */
  if (st == DX_OK) dx_contacts_refresh_dissipation(sim->w);
  if (st == DX_OK && sim->protocol && isfinite(old_sv) && old_sv != sim->scene->shear.sigma_v)
    dx_protocol_reconfine(sim->protocol, sim->w);
  /* a confined sample sheared at another time step: dt from this scene's
   * dt_safety (or fixed dt) and the loaded particles, as world creation
   * computes it.  Only when the scene asks for another step, so a load
   * under the same one keeps the file's dt to the bit.  The file's
   * velocities are at t - dt_old/2 and the first step advances them by the
   * new dt: an O(dt) shift of their time level on a sample at rest. */
  if (st == DX_OK && h.reserved0 == CLASS_SHEAR_START &&
      (old_safety != sim->scene->dt_safety || old_dt != sim->scene->dt) && isfinite(old_safety))
    dx_world_update_dt(sim->w);
  if (st == DX_OK) dx_sim_rearm(sim);
done:
  dx_ckpt_assembled_free(&parts);
  dx_scene_destroy(reread);
  free(data);
  return st;
}
