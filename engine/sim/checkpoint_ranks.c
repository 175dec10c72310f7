/* Checkpoints over MPI ranks: each rank's part, and the whole state put
 * together again from a manifest's parts (checkpoint_ranks.h; the format in
 * checkpoint.h, "Over ranks"; docs/scale-out.md, "Checkpoints and
 * restarts").
 *
 * A part holds what its rank owns: its particles (every field the one-file
 * PART and VERT sections hold, by id) and the contacts it computes (the
 * pair's lower id is its own: each contact in exactly one part), and the
 * XFEM bodies it holds current (dx_breakage_put_held).  The manifest, rank
 * 0's, holds the shared state (the world's scalars, the protocol, the
 * crack state's bookkeeping, the bonds by id, the scene) and names each
 * part with its size and checksum.  Reading puts the parts together in id
 * order into the one-file sections (slots in id order; the incidence is
 * built again, as a gather builds it), so the one-file reader applies them
 * unchanged, and a run checkpointed on N ranks resumes on any count. */
#include "engine/sim/checkpoint_ranks.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "engine/breakage/breakage.h"
#include "engine/par/dist.h"

static const char PART_MAGIC[8] = {'D', 'X', 'C', 'P', 'A', 'R', 'T', '\0'};

/* the one-file sections a part's rows become (checkpoint.c's tags) */
#define T_PART DX_CKPT_TAG('P', 'A', 'R', 'T')
#define T_VERT DX_CKPT_TAG('V', 'E', 'R', 'T')
#define T_CONT DX_CKPT_TAG('C', 'O', 'N', 'T')
#define T_HOLD DX_CKPT_TAG('H', 'O', 'L', 'D')
#define T_BOND DX_CKPT_TAG('B', 'O', 'N', 'D')

/* A particle's row: ints, then the PART doubles, then its vertices. */
#define P_NI 6  /* id, parent, crack, group, material, nv */
#define P_ND 21 /* the doubles of PART, in its order */
#define C_ND 14 /* the 13 doubles of CONT, in its order, and the hold */

/* PATH's file name + ".part-STEP-RANK-CHECKSUM": a name is rewritten only
 * with the same bytes, so a part the last manifest names is never replaced
 * by another before the next manifest is in place (a resumed run writing
 * at the same step holds its bodies elsewhere: other bytes, another name) */
static void part_name(char *out, size_t cap, const char *path, int64_t step, int rank,
                      uint64_t checksum) {
  const char *base = strrchr(path, '/');
  snprintf(out, cap, "%s.part-%lld-%d-%016llx", base ? base + 1 : path, (long long)step, rank,
           (unsigned long long)checksum);
}

static void sibling(char *out, size_t cap, const char *path, const char *name) {
  const char *slash = strrchr(path, '/');
  if (slash) snprintf(out, cap, "%.*s/%s", (int)(slash - path), path, name);
  else snprintf(out, cap, "%s", name);
}

dx_status dx_ckpt_part_write(const dx_sim *sim, const char *path, uint64_t scene_hash,
                             dx_ckpt_part_info *info, dx_error *err) {
  const dx_world *w = sim->w;
  const dx_particles *p = &w->p;
  const dx_vertices *v = &w->v;
  const dx_contacts *c = &w->c;
  const dx_comm *cm = dx_dist_comm(sim->dist);
  const int me = dx_comm_rank(cm), P = dx_comm_size(cm);
  memset(info, 0, sizeof *info);
  dx_bytes_writer b = {0};
  uint64_t np = 0, nc = dx_dist_computed(sim->dist);
  for (size_t k = 0; k < p->count; k++) np += dx_dist_owns(sim->dist, k);
  dx_bytes_put_u32(&b, (uint32_t)me);
  dx_bytes_put_u32(&b, (uint32_t)P);
  dx_bytes_put_i64(&b, w->step);
  dx_bytes_put_u64(&b, np);
  dx_bytes_put_u64(&b, nc);
  const double *pd[P_ND] = {p->x, p->y, p->theta, p->vx, p->vy, p->omega, p->fx, p->fy, p->torque,
                            p->mass, p->inertia, p->inv_mass, p->inv_inertia, p->area, p->radius,
                            w->x_ref, w->y_ref, w->th_ref, w->bx0, w->by0, w->bth0};
  /* the share's slots are in id order: so are the rows */
  for (size_t k = 0; k < p->count; k++) {
    if (!dx_dist_owns(sim->dist, k)) continue;
    int32_t iv[P_NI] = {p->id[k], p->parent[k], p->crack[k], p->group[k], p->material[k],
                        p->vert_count[k]};
    DX_BYTES_PUT_ARRAY(&b, iv, P_NI);
    dx_bytes_put_u32(&b, p->flags[k] & ~(uint32_t)DX_PF_GHOST);
    for (int q = 0; q < P_ND; q++) dx_bytes_put_f64(&b, pd[q][k]);
    const int32_t vb = p->vert_begin[k], n = p->vert_count[k];
    DX_BYTES_PUT_ARRAY(&b, v->lx + vb, n);
    DX_BYTES_PUT_ARRAY(&b, v->ly + vb, n);
    DX_BYTES_PUT_ARRAY(&b, v->wx + vb, n);
    DX_BYTES_PUT_ARRAY(&b, v->wy + vb, n);
  }
  const double *cd[C_ND] = {c->nx, c->ny, c->px, c->py, c->area, c->chord, c->fn, c->ft,
                            c->l0, w->c_kn, w->c_ks, w->c_mu, w->c_cn, c->hold};
  /* the own contacts come first in the share's list, in key order */
  for (size_t m = 0; m < nc; m++) {
    int32_t iv[4] = {p->id[c->i[m]], p->id[c->j[m]], c->age[m], c->slip[m]};
    DX_BYTES_PUT_ARRAY(&b, iv, 4);
    for (int q = 0; q < C_ND; q++) dx_bytes_put_f64(&b, cd[q] ? cd[q][m] : 0.0);
  }
  /* the bodies this rank holds, from its copy of the whole world */
  if (sim->bk) dx_breakage_put_held(sim->bk, dx_dist_whole(sim->dist), me, &b);
  else dx_bytes_put_u64(&b, 0);
  if (b.nomem) {
    dx_bytes_writer_free(&b);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory serializing a checkpoint part of %s", path);
  }
  dx_ckpt_header h;
  memset(&h, 0, sizeof h);
  memcpy(h.magic, PART_MAGIC, 8);
  h.format = 1;
  h.bom = DX_CKPT_BOM;
  snprintf(h.version, sizeof h.version, "%s", DX_VERSION_STRING);
  h.scene_hash = scene_hash;
  h.payload_len = b.n;
  h.checksum = dx_ckpt_fnv64(b.p, b.n);
  info->len = b.n, info->checksum = h.checksum, info->np = np, info->nc = nc;
  part_name(info->name, sizeof info->name, path, w->step, me, h.checksum);
  char file[4096];
  sibling(file, sizeof file, path, info->name);
  dx_status st = dx_ckpt_write_file(file, &h, b.p, b.n, err);
  dx_bytes_writer_free(&b);
  return st;
}

void dx_ckpt_parts_prune(const char *path, const dx_ckpt_part_info *keep, int nkeep) {
  char dir[4096], prefix[512];
  const char *slash = strrchr(path, '/');
  if (slash) snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
  else snprintf(dir, sizeof dir, ".");
  snprintf(prefix, sizeof prefix, "%s.part-", slash ? slash + 1 : path);
  DIR *d = opendir(slash && slash == path ? "/" : dir);
  if (!d) return;
  const size_t lp = strlen(prefix);
  struct dirent *e;
  while ((e = readdir(d))) {
    if (strncmp(e->d_name, prefix, lp) != 0) continue;
    bool kept = false;
    for (int q = 0; q < nkeep && !kept; q++) kept = !strcmp(e->d_name, keep[q].name);
    if (kept) continue;
    char f[4600];
    snprintf(f, sizeof f, "%s/%s", dir, e->d_name);
    unlink(f);
  }
  closedir(d);
}

/* ---- reading ------------------------------------------------------------------ */

/* One particle's row, parsed (pointers into its part). */
typedef struct prow {
  int32_t iv[P_NI];
  uint32_t flags;
  const unsigned char *d;   /* P_ND doubles */
  const unsigned char *vx;  /* 4 x nv doubles: lx, ly, wx, wy */
} prow;

typedef struct crow {
  int32_t iv[4];
  const unsigned char *d;   /* C_ND doubles */
  int32_t si, sj;           /* slots in the put-together world */
} crow;

static int cmp_prow(const void *a, const void *b) {
  const prow *x = a, *y = b;
  return (x->iv[0] > y->iv[0]) - (x->iv[0] < y->iv[0]);
}

static int cmp_crow(const void *a, const void *b) {
  const crow *x = a, *y = b;
  if (x->iv[0] != y->iv[0]) return (x->iv[0] > y->iv[0]) - (x->iv[0] < y->iv[0]);
  return (x->iv[1] > y->iv[1]) - (x->iv[1] < y->iv[1]);
}

static double f64_at(const unsigned char *d, size_t k) {
  double x;
  memcpy(&x, d + 8 * k, 8);
  return x;
}

/* The slot of id among the sorted rows (-1: none). */
static int32_t slot_of(const prow *rows, size_t n, int32_t id) {
  size_t lo = 0, hi = n;
  while (lo < hi) {
    size_t mid = (lo + hi) / 2;
    if (rows[mid].iv[0] < id) lo = mid + 1;
    else hi = mid;
  }
  return lo < n && rows[lo].iv[0] == id ? (int32_t)lo : -1;
}

static dx_status bad(dx_error *err, const char *path, const char *part, const char *what) {
  return dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: part %s: %s", path, part, what);
}

/* Part q of the manifest, loaded and checked against it: *data its file. */
static dx_status load_part(const char *path, const unsigned char *rec, int q, int nparts,
                           uint64_t scene_hash, int64_t step, unsigned char **data,
                           dx_bytes_reader *payload, char *name, dx_error *err) {
  memcpy(name, rec, DX_CKPT_PART_NAME);
  name[DX_CKPT_PART_NAME - 1] = 0;
  uint64_t want[2];
  memcpy(want, rec + DX_CKPT_PART_NAME, sizeof want);
  if (strchr(name, '/') || !name[0]) return bad(err, path, name, "a part name with a folder in it");
  char file[4096];
  sibling(file, sizeof file, path, name);
  size_t n = 0;
  dx_error e2 = {0};
  if (dx_ckpt_load(file, data, &n, &e2) != DX_OK)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: part %d of %d (%s) is missing or unreadable: %s",
                        path, q, nparts, name, e2.message);
  dx_ckpt_header h;
  if (n < sizeof h) return bad(err, path, name, "truncated (shorter than its header)");
  memcpy(&h, *data, sizeof h);
  if (memcmp(h.magic, PART_MAGIC, 8) != 0) return bad(err, path, name, "not a dexfem checkpoint part");
  if (h.bom != DX_CKPT_BOM) return bad(err, path, name, "written on a machine of the other byte order");
  if (h.format != 1) return bad(err, path, name, "a part format this build does not read");
  if (h.payload_len != n - sizeof h || h.payload_len != want[0])
    return bad(err, path, name, "truncated or padded (its size is not the manifest's)");
  if (dx_ckpt_fnv64(*data + sizeof h, n - sizeof h) != h.checksum || h.checksum != want[1])
    return bad(err, path, name, "damaged (its checksum is not the manifest's)");
  if (h.scene_hash != scene_hash) return bad(err, path, name, "written for another scene than its manifest");
  *payload = dx_bytes_reader_of(*data + sizeof h, n - sizeof h);
  uint32_t rank = dx_bytes_get_u32(payload), nr = dx_bytes_get_u32(payload);
  int64_t pstep = dx_bytes_get_i64(payload);
  if (payload->short_read || (int)rank != q || (int)nr != nparts || pstep != step)
    return bad(err, path, name, "another rank's, run's or step's part");
  return DX_OK;
}

dx_status dx_ckpt_assemble(const char *path, uint64_t scene_hash, const dx_ckpt_sec *mani,
                           const dx_ckpt_sec *wrld, const dx_ckpt_sec *bndi, int breakage,
                           dx_ckpt_assembled *out, dx_error *err) {
  memset(out, 0, sizeof *out);
  dx_bytes_reader mr = dx_bytes_reader_of(mani->data, mani->len);
  uint32_t nparts = dx_bytes_get_u32(&mr);
  (void)dx_bytes_get_u32(&mr);
  const size_t rec_len = DX_CKPT_PART_NAME + 16;
  const unsigned char *recs = dx_bytes_take_array(&mr, nparts, rec_len);
  if (mr.short_read || dx_bytes_remaining(&mr) || nparts < 1 || nparts > 1u << 20)
    return dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: a damaged part list (MANI)", path);
  /* the step every part must be of: the world's (WRLD: t, dt, alpha, skin, then step) */
  int64_t step = 0;
  if (!wrld || wrld->len < 40) return dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: missing section WRLD", path);
  memcpy(&step, wrld->data + 32, 8);
  dx_status st = DX_OK;
  unsigned char **files = calloc(nparts, sizeof *files);
  prow *pr = NULL;
  crow *cr = NULL;
  size_t npr = 0, ncr = 0, cap_p = 0, cap_c = 0, nvert = 0;
  dx_bytes_writer held = {0}, sec = {0};
  uint64_t nheld = 0;
  dx_bytes_put_u64(&held, 0);
  if (!files) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory reading checkpoint %s", path);
    goto done;
  }
  for (uint32_t q = 0; q < nparts; q++) {
    char name[DX_CKPT_PART_NAME];
    dx_bytes_reader r;
    DX_GOTO(load_part(path, recs + q * rec_len, (int)q, (int)nparts, scene_hash, step, &files[q], &r,
                      name, err), done);
    uint64_t np = dx_bytes_get_u64(&r), nc = dx_bytes_get_u64(&r);
    if (r.short_read || np > dx_bytes_remaining(&r) || nc > dx_bytes_remaining(&r)) {
      st = bad(err, path, name, "counts out of range");
      goto done;
    }
    prow *g = npr + np > cap_p ? realloc(pr, (cap_p = 2 * (npr + np) + 16) * sizeof *pr) : pr;
    crow *gc = ncr + nc > cap_c ? realloc(cr, (cap_c = 2 * (ncr + nc) + 16) * sizeof *cr) : cr;
    if (g) pr = g;
    if (gc) cr = gc;
    if (!g || !gc) {
      st = dx_error_set(err, DX_ERR_NOMEM, "out of memory reading checkpoint %s", path);
      goto done;
    }
    for (uint64_t k = 0; k < np; k++) {
      prow *e = &pr[npr];
      dx_bytes_get(&r, e->iv, sizeof e->iv);
      e->flags = dx_bytes_get_u32(&r);
      e->d = dx_bytes_take_array(&r, P_ND, 8);
      const int32_t nv = e->iv[5];
      if (r.short_read || nv < 3 || nv > DX_MAX_VERTS) {
        st = bad(err, path, name, "a particle row cut short or with a bad vertex count");
        goto done;
      }
      e->vx = dx_bytes_take_array(&r, 4 * (uint64_t)nv, 8);
      if (r.short_read) {
        st = bad(err, path, name, "a particle row cut short");
        goto done;
      }
      nvert += (size_t)nv;
      npr++;
    }
    for (uint64_t m = 0; m < nc; m++) {
      crow *e = &cr[ncr];
      dx_bytes_get(&r, e->iv, sizeof e->iv);
      e->d = dx_bytes_take_array(&r, C_ND, 8);
      if (r.short_read) {
        st = bad(err, path, name, "a contact row cut short");
        goto done;
      }
      ncr++;
    }
    /* the bodies: appended as they are (each record delimits itself) */
    uint64_t nb = dx_bytes_get_u64(&r);
    /* a part holds the bodies of its checker's particles, which need not
     * be the ones it owns (and rank 0 those current everywhere) */
    if (r.short_read || nb > dx_bytes_remaining(&r)) {
      st = bad(err, path, name, "a bad body count");
      goto done;
    }
    nheld += nb;
    size_t left = dx_bytes_remaining(&r);
    dx_bytes_put(&held, dx_bytes_take(&r, left), left);
  }
  if (npr) qsort(pr, npr, sizeof *pr, cmp_prow);
  for (size_t k = 1; k < npr; k++)
    if (pr[k].iv[0] == pr[k - 1].iv[0]) {
      st = dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: particle %d is in two parts", path, pr[k].iv[0]);
      goto done;
    }
  if (ncr) qsort(cr, ncr, sizeof *cr, cmp_crow);
  for (size_t m = 0; m < ncr; m++) {
    cr[m].si = slot_of(pr, npr, cr[m].iv[0]);
    cr[m].sj = slot_of(pr, npr, cr[m].iv[1]);
    if (cr[m].si < 0 || cr[m].sj < 0 || (m && !cmp_crow(&cr[m], &cr[m - 1]))) {
      st = dx_error_set(err, DX_ERR_CHECKPOINT,
                        "checkpoint %s: contact (%d, %d) names a particle of no part or is in two parts",
                        path, cr[m].iv[0], cr[m].iv[1]);
      goto done;
    }
  }
  /* the one-file sections, in the put-together world's slots (id order) */
  uint32_t nsec = 0;
  size_t at[5];
  at[0] = dx_ckpt_sec_begin(&sec, T_PART, DX_CKPT_REQUIRED, &nsec);
  dx_bytes_put_u64(&sec, npr);
  for (int q = 0; q < P_ND; q++)
    for (size_t k = 0; k < npr; k++) dx_bytes_put_f64(&sec, f64_at(pr[k].d, (size_t)q));
  int32_t vb = 0;
  for (size_t k = 0; k < npr; k++) DX_BYTES_PUT_ARRAY(&sec, &vb, 1), vb += pr[k].iv[5];
  /* vert_count, material, id, parent, crack, group: the rows' ints */
  const int col[6] = {5, 4, 0, 1, 2, 3};
  for (int q = 0; q < 6; q++)
    for (size_t k = 0; k < npr; k++) DX_BYTES_PUT_ARRAY(&sec, &pr[k].iv[col[q]], 1);
  for (size_t k = 0; k < npr; k++) dx_bytes_put_u32(&sec, pr[k].flags);
  dx_ckpt_sec_end(&sec, at[0]);
  at[1] = dx_ckpt_sec_begin(&sec, T_VERT, DX_CKPT_REQUIRED, &nsec);
  dx_bytes_put_u64(&sec, nvert);
  for (int q = 0; q < 4; q++)
    for (size_t k = 0; k < npr; k++) {
      const int32_t nv = pr[k].iv[5];
      dx_bytes_put(&sec, pr[k].vx + 8 * (size_t)q * (size_t)nv, 8 * (size_t)nv);
    }
  dx_ckpt_sec_end(&sec, at[1]);
  at[2] = dx_ckpt_sec_begin(&sec, T_CONT, DX_CKPT_REQUIRED, &nsec);
  dx_bytes_put_u64(&sec, ncr);
  for (size_t m = 0; m < ncr; m++) DX_BYTES_PUT_ARRAY(&sec, &cr[m].si, 1);
  for (size_t m = 0; m < ncr; m++) DX_BYTES_PUT_ARRAY(&sec, &cr[m].sj, 1);
  for (size_t m = 0; m < ncr; m++) DX_BYTES_PUT_ARRAY(&sec, &cr[m].iv[2], 1);
  for (size_t m = 0; m < ncr; m++) {
    uint8_t s8 = (uint8_t)cr[m].iv[3];
    dx_bytes_put(&sec, &s8, 1);
  }
  for (int q = 0; q < C_ND - 1; q++)
    for (size_t m = 0; m < ncr; m++) dx_bytes_put_f64(&sec, f64_at(cr[m].d, (size_t)q));
  /* an incidence that covers the contacts (each particle's, in list order):
   * the reader builds the pipeline's again from the list (dx_world_incidence) */
  {
    int32_t *deg = calloc(npr + 2, sizeof *deg), *idx = malloc((2 * ncr + 1) * sizeof *idx);
    if (!deg || !idx) {
      free(deg), free(idx);
      st = dx_error_set(err, DX_ERR_NOMEM, "out of memory reading checkpoint %s", path);
      goto done;
    }
    for (size_t m = 0; m < ncr; m++) deg[cr[m].si + 1]++, deg[cr[m].sj + 1]++;
    for (size_t k = 0; k < npr; k++) deg[k + 1] += deg[k];
    deg[npr + 1] = deg[npr];
    DX_BYTES_PUT_ARRAY(&sec, deg, npr + 2);
    for (size_t m = 0; m < ncr; m++) idx[deg[cr[m].si]++] = (int32_t)m, idx[deg[cr[m].sj]++] = (int32_t)m;
    DX_BYTES_PUT_ARRAY(&sec, idx, 2 * ncr);
    free(deg), free(idx);
  }
  dx_ckpt_sec_end(&sec, at[2]);
  if (breakage) {
    at[3] = dx_ckpt_sec_begin(&sec, T_HOLD, DX_CKPT_REQUIRED, &nsec);
    dx_bytes_put_u64(&sec, ncr);
    for (size_t m = 0; m < ncr; m++) dx_bytes_put_f64(&sec, f64_at(cr[m].d, C_ND - 1));
    dx_ckpt_sec_end(&sec, at[3]);
    /* the bonds: by id in the manifest, by slot here */
    dx_bytes_reader br = dx_bytes_reader_of(bndi ? bndi->data : NULL, bndi ? bndi->len : 0);
    uint64_t nb = bndi ? dx_bytes_get_u64(&br) : 0;
    if (br.short_read || nb > (bndi ? bndi->len : 0) / 52) {
      st = dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: a damaged bond list (BNDI)", path);
      goto done;
    }
    at[4] = dx_ckpt_sec_begin(&sec, T_BOND, DX_CKPT_REQUIRED, &nsec);
    dx_bytes_put_u64(&sec, nb);
    for (uint64_t q = 0; q < nb; q++) {
      int32_t ida = (int32_t)dx_bytes_get_u32(&br), idb = (int32_t)dx_bytes_get_u32(&br);
      uint32_t age = dx_bytes_get_u32(&br);
      const int32_t a = slot_of(pr, npr, ida), b = slot_of(pr, npr, idb);
      if (br.short_read || a < 0 || b < 0) {
        st = dx_error_set(err, DX_ERR_CHECKPOINT, "checkpoint %s: a bond names particle %d or %d, of no part",
                          path, ida, idb);
        goto done;
      }
      dx_bytes_put_u32(&sec, (uint32_t)a), dx_bytes_put_u32(&sec, (uint32_t)b), dx_bytes_put_u32(&sec, age);
      for (int f = 0; f < 5; f++) dx_bytes_put_f64(&sec, dx_bytes_get_f64(&br));
    }
    dx_ckpt_sec_end(&sec, at[4]);
  }
  dx_bytes_patch(&held, 0, &nheld, sizeof nheld);
  if (sec.nomem || held.nomem) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory reading checkpoint %s", path);
    goto done;
  }
  out->secs = sec, out->nsecs = nsec, out->held = held;
  memset(&sec, 0, sizeof sec), memset(&held, 0, sizeof held);
done:
  for (uint32_t q = 0; files && q < nparts; q++) free(files[q]);
  free(files), free(pr), free(cr);
  dx_bytes_writer_free(&sec), dx_bytes_writer_free(&held);
  return st;
}

void dx_ckpt_assembled_free(dx_ckpt_assembled *a) {
  dx_bytes_writer_free(&a->secs);
  dx_bytes_writer_free(&a->held);
}
