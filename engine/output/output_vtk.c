/* ParaView snapshots: ASCII VTK XML PolyData (.vtp) and .pvd collections;
 * over MPI ranks one piece per rank and a .pvtp naming them, so each rank
 * writes its share and nothing is gathered.
 * ASCII keeps the files readable by any XML parser (the tests read them
 * back with Python's); at ~1000 particles they stay small. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/analysis/analysis.h"
#include "engine/breakage/breakage.h"
#include "base/error.h"
#include "engine/output/output.h"
#include "engine/par/dist.h"

/* An array as the pieces write it and the .pvtp declares it: one table
 * per file kind, so the two cannot drift apart (ParaView drops an array
 * whose PDataArray differs from the pieces'). */
typedef struct arr_decl {
  const char *type, *name;
  int ncomp;
} arr_decl;

static const arr_decl points_decl = {"Float64", "Points", 3};
enum { PA_ID, PA_PARENT, PA_WALL, PA_CRACKED, PA_BROKEN, PA_DISP, PA_ROT, PA_VEL, PA_MS, PA_SIZE, PA_N };
static const arr_decl particle_arrays[PA_N] = {
    {"Int32", "id", 1},           {"Int32", "parent", 1},         {"UInt8", "wall", 1},
    {"UInt8", "cracked", 1},      {"UInt8", "broken", 1},         {"Float64", "displacement", 3},
    {"Float64", "rotation", 1},   {"Float64", "velocity", 3},     {"Float64", "mean_stress", 1},
    {"Float64", "size", 1}};
enum { CA_FN, CA_FT, CA_CLASS, CA_WALL, CA_NORMAL, CA_IDI, CA_IDJ, CA_POINT, CA_AREA, CA_N };
static const arr_decl contact_arrays[CA_N] = {
    {"Float64", "fn", 1},     {"Float64", "ft", 1},   {"UInt8", "class", 1},
    {"UInt8", "wall", 1},     {"Float64", "normal", 3}, {"Int32", "id_i", 1},
    {"Int32", "id_j", 1},     {"Float64", "point", 3},  {"Float64", "area", 1}};
enum { KA_PARTICLE, KA_N };
static const arr_decl crack_arrays[KA_N] = {{"Int32", "particle", 1}};

static void arr_begin(FILE *f, const char *type, const char *name, int ncomp) {
  fprintf(f, "        <DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"ascii\">\n",
          type, name, ncomp);
}
static void arr_decl_begin(FILE *f, const arr_decl *a) { arr_begin(f, a->type, a->name, a->ncomp); }
static void arr_end(FILE *f) { fprintf(f, "\n        </DataArray>\n"); }

static dx_status open_tmp(const char *path, FILE **f, dx_error *err) {
  char tmp[1300];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  *f = fopen(tmp, "w");
  if (!*f) return dx_error_set(err, DX_ERR_IO, "cannot write %s: %s", tmp, strerror(errno));
  return DX_OK;
}

static dx_status close_rename(const char *path, FILE *f, dx_error *err) {
  char tmp[1300];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  int bad = ferror(f);
  if (fclose(f) != 0 || bad) return dx_error_set(err, DX_ERR_IO, "cannot write %s", tmp);
  if (rename(tmp, path) != 0) return dx_error_set(err, DX_ERR_IO, "cannot rename %s: %s", tmp, strerror(errno));
  return DX_OK;
}

/* The particles of slots slot[0 .. n-1] (slot NULL: every slot, in slot
 * order) with ms[k], slot k's sum of r . f / 2 over its contacts.  compact:
 * the points are the written particles' vertices only (a piece; a ghost's
 * vertices are another piece's); otherwise every vertex of the world, as a
 * one-rank snapshot has always written them. */
static dx_status particles_write(const dx_world *w, const size_t *slot, size_t n, const double *ms,
                                 bool compact, const char *path, dx_error *err) {
  FILE *f;
  DX_CHECK(open_tmp(path, &f, err));
  const dx_particles *p = &w->p;
#define SLOT(q) (slot ? slot[q] : (q))
  size_t nv = 0;
  if (compact)
    for (size_t q = 0; q < n; q++) nv += (size_t)p->vert_count[SLOT(q)];
  else
    nv = w->v.count;
  fprintf(f,
          "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
          "  <PolyData>\n    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
          "NumberOfStrips=\"0\" NumberOfPolys=\"%zu\">\n      <Points>\n",
          nv, n);
  arr_decl_begin(f, &points_decl);
  if (compact)
    for (size_t q = 0; q < n; q++)
      for (int v = 0; v < p->vert_count[SLOT(q)]; v++) {
        const int32_t g = p->vert_begin[SLOT(q)] + v;
        fprintf(f, "%.9g %.9g 0 ", w->v.wx[g], w->v.wy[g]);
      }
  else
    for (size_t q = 0; q < nv; q++) fprintf(f, "%.9g %.9g 0 ", w->v.wx[q], w->v.wy[q]);
  arr_end(f);
  fprintf(f, "      </Points>\n      <Polys>\n");
  arr_begin(f, "Int64", "connectivity", 1);
  long long next = 0;
  for (size_t q = 0; q < n; q++)
    for (int v = 0; v < p->vert_count[SLOT(q)]; v++)
      if (compact) fprintf(f, "%lld ", next++);
      else fprintf(f, "%d ", p->vert_begin[SLOT(q)] + v);
  arr_end(f);
  /* offsets count connectivity entries, cell by cell: a particle's vertex
   * block need not follow the previous one (fragments reuse and append
   * blocks), so they are not the vertex indices */
  arr_begin(f, "Int64", "offsets", 1);
  long long off = 0;
  for (size_t q = 0; q < n; q++) fprintf(f, "%lld ", off += p->vert_count[SLOT(q)]);
  arr_end(f);
  fprintf(f, "      </Polys>\n      <CellData Scalars=\"id\">\n");
  arr_decl_begin(f, &particle_arrays[PA_ID]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", p->id[SLOT(q)]);
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_PARENT]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", p->parent[SLOT(q)]);
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_WALL]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", (p->flags[SLOT(q)] & DX_PF_KINEMATIC) != 0);
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_CRACKED]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", (p->flags[SLOT(q)] & DX_PF_CRACKED) != 0);
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_BROKEN]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", (p->flags[SLOT(q)] & DX_PF_FRAGMENT) != 0);
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_DISP]);
  for (size_t q = 0; q < n; q++) {
    const size_t k = SLOT(q);
    fprintf(f, "%.9g %.9g 0 ", p->x[k] - w->x_ref[k], p->y[k] - w->y_ref[k]);
  }
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_ROT]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", p->theta[SLOT(q)] - w->th_ref[SLOT(q)]);
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_VEL]);
  for (size_t q = 0; q < n; q++) {
    const size_t k = SLOT(q);
    fprintf(f, "%.9g %.9g %.9g ", p->vx[k], p->vy[k], p->omega[k]);
  }
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_MS]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", ms[SLOT(q)] / p->area[SLOT(q)]);
  arr_end(f);
  arr_decl_begin(f, &particle_arrays[PA_SIZE]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", sqrt(4 * p->area[SLOT(q)] / M_PI));
  arr_end(f);
#undef SLOT
  fprintf(f, "      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
  return close_rename(path, f, err);
}

/* Contact c's terms of the mean stress of its two particles:
 * -(1/A_p) sum of r . f / 2, compression positive (the force on j is +f). */
static void mean_stress_add(const dx_world *w, size_t c, double *ms) {
  const dx_particles *p = &w->p;
  int32_t i = w->c.i[c], j = w->c.j[c];
  double fx = dx_contact_fx(&w->c, c), fy = dx_contact_fy(&w->c, c), px = w->c.px[c], py = w->c.py[c];
  ms[j] -= 0.5 * ((px - p->x[j]) * fx + (py - p->y[j]) * fy);
  ms[i] += 0.5 * ((px - p->x[i]) * fx + (py - p->y[i]) * fy);
}

static dx_status particles_vtp(const dx_world *w, const char *path, dx_error *err) {
  const size_t np = w->p.count;
  double *ms = calloc(np + 1, sizeof(double));
  if (!ms) return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
  for (size_t c = 0; c < w->c.count; c++)
    if (w->c.area[c] > 0) mean_stress_add(w, c, ms);
  dx_status st = particles_write(w, NULL, np, ms, false, path, err);
  free(ms);
  return st;
}

/* The contacts idx[0 .. n-1], classed against mean (the mean normal force
 * of the whole world's touching particle-particle contacts, as in
 * series.csv; wall contacts are classed against the same thresholds). */
static dx_status contacts_write(const dx_world *w, const int32_t *idx, size_t n, double mean,
                                const char *path, dx_error *err) {
  const dx_particles *p = &w->p;
  const dx_contacts *c = &w->c;
  FILE *f;
  DX_CHECK(open_tmp(path, &f, err));
  fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
             "  <PolyData>\n    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" NumberOfLines=\"%zu\" "
             "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <Points>\n", 2 * n, n);
  arr_decl_begin(f, &points_decl);
  for (size_t q = 0; q < n; q++) {
    int32_t k = idx[q], i = c->i[k], j = c->j[k];
    /* a wall's centroid means nothing: its end of the line is the contact point */
    double xi = p->flags[i] & DX_PF_KINEMATIC ? c->px[k] : p->x[i];
    double yi = p->flags[i] & DX_PF_KINEMATIC ? c->py[k] : p->y[i];
    double xj = p->flags[j] & DX_PF_KINEMATIC ? c->px[k] : p->x[j];
    double yj = p->flags[j] & DX_PF_KINEMATIC ? c->py[k] : p->y[j];
    fprintf(f, "%.9g %.9g 0 %.9g %.9g 0 ", xi, yi, xj, yj);
  }
  arr_end(f);
  fprintf(f, "      </Points>\n      <Lines>\n");
  arr_begin(f, "Int64", "connectivity", 1);
  for (size_t q = 0; q < 2 * n; q++) fprintf(f, "%zu ", q);
  arr_end(f);
  arr_begin(f, "Int64", "offsets", 1);
  for (size_t q = 0; q < n; q++) fprintf(f, "%zu ", 2 * q + 2);
  arr_end(f);
  fprintf(f, "      </Lines>\n      <CellData Scalars=\"fn\">\n");
  arr_decl_begin(f, &contact_arrays[CA_FN]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", c->fn[idx[q]]);
  arr_end(f);
  arr_decl_begin(f, &contact_arrays[CA_FT]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", c->ft[idx[q]]);
  arr_end(f);
  arr_decl_begin(f, &contact_arrays[CA_CLASS]);
  for (size_t q = 0; q < n; q++) {
    const double fn = c->fn[idx[q]];
    fprintf(f, "%d ", fn > 2 * mean ? 2 : (fn < mean ? 0 : 1));
  }
  arr_end(f);
  arr_decl_begin(f, &contact_arrays[CA_WALL]);
  for (size_t q = 0; q < n; q++)
    fprintf(f, "%d ", ((p->flags[c->i[idx[q]]] | p->flags[c->j[idx[q]]]) & DX_PF_KINEMATIC) != 0);
  arr_end(f);
  arr_decl_begin(f, &contact_arrays[CA_NORMAL]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g %.9g 0 ", c->nx[idx[q]], c->ny[idx[q]]);
  arr_end(f);
  /* which particles touch (their ids, as particles_<k>.vtp's id) and where:
   * the line ends alone do not say it (a wall's end is the contact point),
   * and `dexfem export` writes them per contact */
  arr_decl_begin(f, &contact_arrays[CA_IDI]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", p->id[c->i[idx[q]]]);
  arr_end(f);
  arr_decl_begin(f, &contact_arrays[CA_IDJ]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", p->id[c->j[idx[q]]]);
  arr_end(f);
  arr_decl_begin(f, &contact_arrays[CA_POINT]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g %.9g 0 ", c->px[idx[q]], c->py[idx[q]]);
  arr_end(f);
  arr_decl_begin(f, &contact_arrays[CA_AREA]);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", c->area[idx[q]]);
  arr_end(f);
  fprintf(f, "      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
  return close_rename(path, f, err);
}

static dx_status contacts_vtp(const dx_world *w, const char *path, dx_error *err) {
  const dx_particles *p = &w->p;
  const dx_contacts *c = &w->c;
  size_t n = 0;
  for (size_t k = 0; k < c->count; k++) n += c->area[k] > 0;
  int32_t *idx = malloc((n + 1) * sizeof(int32_t));
  double *fn = malloc((n + 1) * sizeof(double));
  if (!idx || !fn) {
    free(idx), free(fn);
    return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
  }
  size_t npp = 0;
  n = 0;
  for (size_t k = 0; k < c->count; k++) {
    if (!(c->area[k] > 0)) continue;
    idx[n++] = (int32_t)k;
    if (!((p->flags[c->i[k]] | p->flags[c->j[k]]) & DX_PF_KINEMATIC)) fn[npp++] = c->fn[k];
  }
  size_t counts[3];
  const double mean = dx_force_classes(npp, fn, counts, NULL);
  dx_status st = contacts_write(w, idx, n, mean, path, err);
  free(idx), free(fn);
  return st;
}

/* Crack paths as polylines (breakage runs only). */
static dx_status cracks_write(const dx_crack_lines *cl, const char *path, dx_error *err) {
  FILE *f;
  DX_CHECK(open_tmp(path, &f, err));
  fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
             "  <PolyData>\n    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" NumberOfLines=\"%zu\" "
             "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <Points>\n", cl->npoints, cl->nlines);
  arr_decl_begin(f, &points_decl);
  for (size_t q = 0; q < cl->npoints; q++) fprintf(f, "%.9g %.9g 0 ", cl->x[q], cl->y[q]);
  arr_end(f);
  fprintf(f, "      </Points>\n      <Lines>\n");
  arr_begin(f, "Int64", "connectivity", 1);
  for (size_t q = 0; q < cl->npoints; q++) fprintf(f, "%zu ", q);
  arr_end(f);
  arr_begin(f, "Int64", "offsets", 1);
  for (size_t l = 0; l < cl->nlines; l++) fprintf(f, "%zu ", cl->offset[l + 1]);
  arr_end(f);
  fprintf(f, "      </Lines>\n      <CellData Scalars=\"particle\">\n");
  arr_decl_begin(f, &crack_arrays[KA_PARTICLE]);
  for (size_t l = 0; l < cl->nlines; l++) fprintf(f, "%d ", cl->particle[l]);
  arr_end(f);
  fprintf(f, "      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
  return close_rename(path, f, err);
}

static dx_status cracks_vtp(const dx_breakage_state *bk, const dx_world *w, const char *path,
                            dx_error *err) {
  dx_crack_lines cl = {0};
  DX_CHECK(dx_breakage_crack_lines(bk, w, &cl, err));
  dx_status st = cracks_write(&cl, path, err);
  dx_crack_lines_free(&cl);
  return st;
}

/* The file of one kind of snapshot k under dir/snapshots: the whole
 * snapshot (rank < 0), rank's piece, or the .pvtp naming the pieces. */
static void snap_path(char *buf, size_t n, const char *dir, const char *kind, int k, int rank,
                      const char *ext) {
  if (rank < 0) snprintf(buf, n, "%s/snapshots/%s_%d.%s", dir, kind, k, ext);
  else snprintf(buf, n, "%s/snapshots/%s_%d_%d.%s", dir, kind, k, rank, ext);
}

/* A snapshot number written again (a resumed run repeats those after its
 * checkpoint, maybe on another rank count) must not leave the other form
 * behind: the collections name whichever form is there (dx_vtk_pieces_of). */
static void remove_other_form(const char *dir, int k, const char *ext) {
  const char *kinds[] = {"particles", "contacts", "cracks"};
  for (int q = 0; q < 3; q++) {
    char path[1200];
    snap_path(path, sizeof path, dir, kinds[q], k, -1, ext);
    remove(path); /* absent is the usual case */
  }
}

dx_status dx_vtk_snapshot(const dx_world *w, const dx_breakage_state *bk, const char *dir, int k,
                          dx_error *err) {
  char path[1200];
  snprintf(path, sizeof path, "%s/snapshots", dir);
  DX_CHECK(dx_mkdirs(path, err));
  remove_other_form(dir, k, "pvtp");
  snap_path(path, sizeof path, dir, "particles", k, -1, "vtp");
  DX_CHECK(particles_vtp(w, path, err));
  snap_path(path, sizeof path, dir, "contacts", k, -1, "vtp");
  DX_CHECK(contacts_vtp(w, path, err));
  if (!bk) return DX_OK;
  snap_path(path, sizeof path, dir, "cracks", k, -1, "vtp");
  return cracks_vtp(bk, w, path, err);
}

/* ---- over MPI ranks: one piece per rank, and the .pvtp naming them -------- */

/* (id i, id j): the order of the whole world's contact list, which the
 * one-world loops (and so the one-rank file's sums) follow */
static uint64_t pair_key(const dx_world *w, size_t c) {
  return (uint64_t)(uint32_t)w->p.id[w->c.i[c]] << 32 | (uint32_t)w->p.id[w->c.j[c]];
}

typedef struct keyed {
  uint64_t key;
  size_t c;
} keyed;

static int cmp_keyed(const void *a, const void *b) {
  uint64_t x = ((const keyed *)a)->key, y = ((const keyed *)b)->key;
  return (x > y) - (x < y);
}

/* The term of the contact classes' mean: a touching particle-particle
 * contact's fn (series.csv's <fn>) */
static bool class_term(const dx_world *w, size_t k, double *v) {
  if (!(w->c.area[k] > 0) ||
      ((w->p.flags[w->c.i[k]] | w->p.flags[w->c.j[k]]) & DX_PF_KINEMATIC))
    return false;
  *v = w->c.fn[k];
  return true;
}

/* ms[k] for every owned slot k (ms NULL: out of memory, reported after
 * taking part in the gather), bit for bit the one-rank sum: the local
 * list holds every contact of an owned particle (computed here or received
 * with its forces), and they are added in the whole list's order; a ghost's
 * sum is partial and not written.  Then the walls' sums reach rank 0, whose
 * piece holds every wall: each wall's owner sends (id, sum). */
static dx_status local_mean_stress(dx_dist *d, const dx_world *w, double *ms, dx_error *err) {
  const dx_contacts *c = &w->c;
  keyed *o = malloc((c->count + 1) * sizeof *o);
  size_t n = 0, nw = 0;
  for (size_t k = 0; k < w->p.count; k++)
    nw += (w->p.flags[k] & DX_PF_KINEMATIC) && dx_dist_owns(d, k);
  double *wb = malloc((2 * nw + 1) * sizeof *wb);
  dx_status st = o && wb && ms ? DX_OK : dx_error_set(err, DX_ERR_NOMEM, "snapshot piece: out of memory");
  if (st == DX_OK) {
    for (size_t k = 0; k < c->count; k++)
      if (c->area[k] > 0) o[n].key = pair_key(w, k), o[n++].c = k;
    if (n) qsort(o, n, sizeof *o, cmp_keyed);
    for (size_t q = 0; q < n; q++) mean_stress_add(w, o[q].c, ms);
    nw = 0;
    for (size_t k = 0; k < w->p.count; k++)
      if ((w->p.flags[k] & DX_PF_KINEMATIC) && dx_dist_owns(d, k))
        wb[2 * nw] = (double)w->p.id[k], wb[2 * nw + 1] = ms[k], nw++;
  } else {
    nw = 0; /* the gather below still runs: every rank calls it */
  }
  free(o);
  const dx_comm *cm = dx_dist_comm(d);
  size_t *off = calloc((size_t)dx_comm_size(cm) + 1, sizeof *off);
  void *all = NULL;
  dx_status sg = off ? dx_comm_allgatherv(cm, wb, 2 * nw * sizeof *wb, &all, off, err)
                     : dx_error_set(err, DX_ERR_NOMEM, "snapshot piece: out of memory");
  free(wb);
  if (st == DX_OK) st = sg;
  if (st == DX_OK && dx_comm_rank(cm) == 0) {
    const double *a = all;
    for (size_t q = 0; q + 1 < off[dx_comm_size(cm)] / sizeof *a; q += 2) {
      const int32_t k = dx_world_slot_of_id(w, (int32_t)a[q]);
      if (k < 0) {
        st = dx_error_set(err, DX_ERR_INTERNAL, "snapshot piece: wall %d not on rank 0", (int)a[q]);
        break;
      }
      ms[k] = a[q + 1];
    }
  }
  free(all), free(off);
  return st;
}

/* The crack lines of this rank's piece: those of the particles it owns.
 * Each XFEM body lives on its particle's checker (docs/scale-out.md,
 * "Breakage"); before a snapshot the run driver gives every owner a current
 * copy of its particles' bodies (dx_sim_sync_bodies).  The local world's
 * slots carry each particle's body index (p->crack) and its pose now, so
 * the lines are those of the one-rank snapshot (the whole world's poses are
 * only as new as the last fracture stage). */
static dx_status crack_lines_mine(const dx_dist *d, const dx_breakage_state *bk, const dx_world *w,
                                  dx_crack_lines *out, dx_error *err) {
  DX_CHECK(dx_breakage_crack_lines(bk, w, out, err));
  size_t nl = 0, np = 0;
  for (size_t l = 0; l < out->nlines; l++) {
    const int32_t k = dx_world_slot_of_id(w, out->particle[l]);
    if (k < 0 || !dx_dist_owns(d, (size_t)k)) continue;
    /* keep line l: move its points down to np (never ahead of them) */
    const size_t b = out->offset[l], e = out->offset[l + 1];
    for (size_t q = b; q < e; q++) out->x[np] = out->x[q], out->y[np] = out->y[q], np++;
    out->particle[nl] = out->particle[l];
    out->offset[++nl] = np;
  }
  out->nlines = nl, out->npoints = np;
  return DX_OK;
}

dx_status dx_vtk_snapshot_piece(dx_dist *d, const dx_breakage_state *bk, const char *dir, int k,
                                dx_error *err) {
  const dx_world *w = dx_dist_local(d);
  const int me = dx_comm_rank(dx_dist_comm(d));
  const size_t np = w->p.count, nown = dx_dist_computed(d);
  /* the collectives first, so a rank that fails later still took part */
  double *ms = calloc(np + 1, sizeof *ms);
  dx_status st = local_mean_stress(d, w, ms, err);
  double sum = 0;
  int64_t npp = 0;
  dx_error e2 = {0};
  dx_status s2 = dx_dist_sum_contacts(d, w, class_term, &sum, &npp, st == DX_OK ? err : &e2);
  if (st == DX_OK) st = s2;
  /* dx_force_classes' mean: the same sum in the same order, over the count */
  const double mean = npp ? sum / (double)npp : NAN;
  size_t *slot = malloc((np + 1) * sizeof *slot);
  int32_t *idx = malloc((nown + 1) * sizeof *idx);
  if (st == DX_OK && (!slot || !idx)) st = dx_error_set(err, DX_ERR_NOMEM, "snapshot piece: out of memory");
  char path[1200];
  if (st == DX_OK) {
    snprintf(path, sizeof path, "%s/snapshots", dir);
    st = dx_mkdirs(path, err);
  }
  if (st == DX_OK) {
    /* its own particles; every wall in rank 0's piece alone (every rank
     * holds every wall) */
    size_t n = 0;
    for (size_t q = 0; q < np; q++) {
      const bool wall = (w->p.flags[q] & DX_PF_KINEMATIC) != 0;
      if (wall ? me == 0 : dx_dist_owns(d, q)) slot[n++] = q;
    }
    snap_path(path, sizeof path, dir, "particles", k, me, "vtp");
    st = particles_write(w, slot, n, ms, true, path, err);
  }
  if (st == DX_OK) {
    /* the contacts it computes: each contact is one rank's own */
    size_t n = 0;
    for (size_t q = 0; q < nown; q++)
      if (w->c.area[q] > 0) idx[n++] = (int32_t)q;
    snap_path(path, sizeof path, dir, "contacts", k, me, "vtp");
    st = contacts_write(w, idx, n, mean, path, err);
  }
  if (st == DX_OK && bk) {
    dx_crack_lines cl = {0};
    st = crack_lines_mine(d, bk, w, &cl, err);
    snap_path(path, sizeof path, dir, "cracks", k, me, "vtp");
    if (st == DX_OK) st = cracks_write(&cl, path, err);
    dx_crack_lines_free(&cl);
  }
  free(ms), free(slot), free(idx);
  return st;
}

static void pdecl(FILE *f, const arr_decl *a) {
  fprintf(f, "      <PDataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\"/>\n", a->type,
          a->name, a->ncomp);
}

/* kind's .pvtp of snapshot k: the arrays as the pieces declare them, and
 * one Piece per rank (Source relative to the .pvtp, as VTK reads it). */
static dx_status pvtp_write(const char *dir, const char *kind, int k, int nranks,
                            const arr_decl *cells, int ncells, const char *scalars, dx_error *err) {
  char path[1200];
  snap_path(path, sizeof path, dir, kind, k, -1, "pvtp");
  FILE *f;
  DX_CHECK(open_tmp(path, &f, err));
  fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PPolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
             "  <PPolyData GhostLevel=\"0\">\n    <PPoints>\n");
  pdecl(f, &points_decl);
  fprintf(f, "    </PPoints>\n    <PCellData Scalars=\"%s\">\n", scalars);
  for (int q = 0; q < ncells; q++) pdecl(f, &cells[q]);
  fprintf(f, "    </PCellData>\n");
  for (int r = 0; r < nranks; r++) fprintf(f, "    <Piece Source=\"%s_%d_%d.vtp\"/>\n", kind, k, r);
  fprintf(f, "  </PPolyData>\n</VTKFile>\n");
  return close_rename(path, f, err);
}

dx_status dx_vtk_snapshot_pvtp(const char *dir, int k, int nranks, bool cracks, dx_error *err) {
  remove_other_form(dir, k, "vtp");
  DX_CHECK(pvtp_write(dir, "particles", k, nranks, particle_arrays, PA_N, "id", err));
  DX_CHECK(pvtp_write(dir, "contacts", k, nranks, contact_arrays, CA_N, "fn", err));
  if (!cracks) return DX_OK;
  return pvtp_write(dir, "cracks", k, nranks, crack_arrays, KA_N, "particle", err);
}

bool dx_vtk_pieces_of(const char *dir, int k) {
  char path[1200];
  snap_path(path, sizeof path, dir, "particles", k, -1, "pvtp");
  FILE *f = fopen(path, "rb");
  if (f) fclose(f);
  return f != NULL;
}

dx_status dx_vtk_collections(const char *dir, int n, const double *times, const bool *pieces,
                             bool cracks, dx_error *err) {
  const char *kinds[] = {"particles", "contacts", "cracks"};
  for (int q = 0; q < (cracks ? 3 : 2); q++) {
    size_t cap = 256 + (size_t)n * 160, len = 0;
    char *buf = malloc(cap);
    if (!buf) return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
    len += (size_t)snprintf(buf + len, cap - len,
                            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n");
    for (int k = 0; k < n; k++)
      len += (size_t)snprintf(buf + len, cap - len,
                              "    <DataSet timestep=\"%.9g\" part=\"0\" file=\"snapshots/%s_%d.%s\"/>\n",
                              times[k], kinds[q], k, pieces && pieces[k] ? "pvtp" : "vtp");
    len += (size_t)snprintf(buf + len, cap - len, "  </Collection>\n</VTKFile>\n");
    char path[1200];
    snprintf(path, sizeof path, "%s/%s.pvd", dir, kinds[q]);
    dx_status st = dx_write_atomic(path, buf, len, err);
    free(buf);
    DX_CHECK(st);
  }
  return DX_OK;
}
