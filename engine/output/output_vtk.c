/* ParaView snapshots: ASCII VTK XML PolyData (.vtp) and .pvd collections.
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

static void arr_begin(FILE *f, const char *type, const char *name, int ncomp) {
  fprintf(f, "        <DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"ascii\">\n",
          type, name, ncomp);
}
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

static dx_status particles_vtp(const dx_world *w, const char *path, dx_error *err) {
  FILE *f;
  DX_CHECK(open_tmp(path, &f, err));
  const dx_particles *p = &w->p;
  size_t np = p->count, nv = w->v.count;
  fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
             "  <PolyData>\n    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
             "NumberOfStrips=\"0\" NumberOfPolys=\"%zu\">\n      <Points>\n", nv, np);
  arr_begin(f, "Float64", "Points", 3);
  for (size_t q = 0; q < nv; q++) fprintf(f, "%.9g %.9g 0 ", w->v.wx[q], w->v.wy[q]);
  arr_end(f);
  fprintf(f, "      </Points>\n      <Polys>\n");
  arr_begin(f, "Int64", "connectivity", 1);
  for (size_t k = 0; k < np; k++)
    for (int q = 0; q < p->vert_count[k]; q++) fprintf(f, "%d ", p->vert_begin[k] + q);
  arr_end(f);
  /* offsets count connectivity entries, cell by cell: a particle's vertex
   * block need not follow the previous one (fragments reuse and append
   * blocks), so they are not the vertex indices */
  arr_begin(f, "Int64", "offsets", 1);
  long long off = 0;
  for (size_t k = 0; k < np; k++) fprintf(f, "%lld ", off += p->vert_count[k]);
  arr_end(f);
  fprintf(f, "      </Polys>\n      <CellData Scalars=\"id\">\n");
  arr_begin(f, "Int32", "id", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%d ", p->id[k]);
  arr_end(f);
  arr_begin(f, "Int32", "parent", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%d ", p->parent[k]);
  arr_end(f);
  arr_begin(f, "UInt8", "wall", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%d ", (p->flags[k] & DX_PF_KINEMATIC) != 0);
  arr_end(f);
  arr_begin(f, "UInt8", "cracked", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%d ", (p->flags[k] & DX_PF_CRACKED) != 0);
  arr_end(f);
  arr_begin(f, "UInt8", "broken", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%d ", (p->flags[k] & DX_PF_FRAGMENT) != 0);
  arr_end(f);
  arr_begin(f, "Float64", "displacement", 3);
  for (size_t k = 0; k < np; k++) fprintf(f, "%.9g %.9g 0 ", p->x[k] - w->x_ref[k], p->y[k] - w->y_ref[k]);
  arr_end(f);
  arr_begin(f, "Float64", "rotation", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%.9g ", p->theta[k] - w->th_ref[k]);
  arr_end(f);
  arr_begin(f, "Float64", "velocity", 3);
  for (size_t k = 0; k < np; k++) fprintf(f, "%.9g %.9g %.9g ", p->vx[k], p->vy[k], p->omega[k]);
  arr_end(f);
  /* mean stress of each particle: -(1/A_p) sum of r . f / 2 over its
   * contacts, compression positive */
  double *ms = calloc(np + 1, sizeof(double));
  if (!ms) {
    fclose(f);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  }
  for (size_t c = 0; c < w->c.count; c++) {
    if (!(w->c.area[c] > 0)) continue;
    int32_t i = w->c.i[c], j = w->c.j[c];
    double fx = dx_contact_fx(&w->c, c), fy = dx_contact_fy(&w->c, c), px = w->c.px[c], py = w->c.py[c];
    ms[j] -= 0.5 * ((px - p->x[j]) * fx + (py - p->y[j]) * fy);
    ms[i] += 0.5 * ((px - p->x[i]) * fx + (py - p->y[i]) * fy);
  }
  arr_begin(f, "Float64", "mean_stress", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%.9g ", ms[k] / p->area[k]);
  arr_end(f);
  free(ms);
  arr_begin(f, "Float64", "size", 1);
  for (size_t k = 0; k < np; k++) fprintf(f, "%.9g ", sqrt(4 * p->area[k] / M_PI));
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
  uint8_t *cls = malloc(n + 1);
  if (!idx || !fn || !cls) {
    free(idx), free(fn), free(cls);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  }
  /* classes by the mean normal force of particle-particle contacts (as in
   * series.csv); wall contacts are classed against the same thresholds */
  size_t npp = 0;
  for (size_t k = 0; k < c->count; k++)
    if (c->area[k] > 0 && !((p->flags[c->i[k]] | p->flags[c->j[k]]) & DX_PF_KINEMATIC)) fn[npp++] = c->fn[k];
  size_t counts[3];
  double mean = dx_force_classes(npp, fn, counts, NULL);
  n = 0;
  for (size_t k = 0; k < c->count; k++)
    if (c->area[k] > 0) {
      idx[n] = (int32_t)k;
      cls[n] = c->fn[k] > 2 * mean ? 2 : (c->fn[k] < mean ? 0 : 1);
      n++;
    }
  FILE *f;
  dx_status st = open_tmp(path, &f, err);
  if (st != DX_OK) {
    free(idx), free(fn), free(cls);
    return st;
  }
  fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
             "  <PolyData>\n    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" NumberOfLines=\"%zu\" "
             "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <Points>\n", 2 * n, n);
  arr_begin(f, "Float64", "Points", 3);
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
  arr_begin(f, "Float64", "fn", 1);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", c->fn[idx[q]]);
  arr_end(f);
  arr_begin(f, "Float64", "ft", 1);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", c->ft[idx[q]]);
  arr_end(f);
  arr_begin(f, "UInt8", "class", 1);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", cls[q]);
  arr_end(f);
  arr_begin(f, "UInt8", "wall", 1);
  for (size_t q = 0; q < n; q++)
    fprintf(f, "%d ", ((p->flags[c->i[idx[q]]] | p->flags[c->j[idx[q]]]) & DX_PF_KINEMATIC) != 0);
  arr_end(f);
  arr_begin(f, "Float64", "normal", 3);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g %.9g 0 ", c->nx[idx[q]], c->ny[idx[q]]);
  arr_end(f);
  /* which particles touch (their ids, as particles_<k>.vtp's id) and where:
   * the line ends alone do not say it (a wall's end is the contact point),
   * and `dexfem export` writes them per contact */
  arr_begin(f, "Int32", "id_i", 1);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", p->id[c->i[idx[q]]]);
  arr_end(f);
  arr_begin(f, "Int32", "id_j", 1);
  for (size_t q = 0; q < n; q++) fprintf(f, "%d ", p->id[c->j[idx[q]]]);
  arr_end(f);
  arr_begin(f, "Float64", "point", 3);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g %.9g 0 ", c->px[idx[q]], c->py[idx[q]]);
  arr_end(f);
  arr_begin(f, "Float64", "area", 1);
  for (size_t q = 0; q < n; q++) fprintf(f, "%.9g ", c->area[idx[q]]);
  arr_end(f);
  fprintf(f, "      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
  free(idx), free(fn), free(cls);
  return close_rename(path, f, err);
}

/* Crack paths as polylines (breakage runs only). */
static dx_status cracks_vtp(const dx_breakage_state *bk, const dx_world *w, const char *path,
                            dx_error *err) {
  dx_crack_lines cl = {0};
  DX_CHECK(dx_breakage_crack_lines(bk, w, &cl, err));
  FILE *f;
  dx_status st = open_tmp(path, &f, err);
  if (st != DX_OK) {
    dx_crack_lines_free(&cl);
    return st;
  }
  fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
             "  <PolyData>\n    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"0\" NumberOfLines=\"%zu\" "
             "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <Points>\n", cl.npoints, cl.nlines);
  arr_begin(f, "Float64", "Points", 3);
  for (size_t q = 0; q < cl.npoints; q++) fprintf(f, "%.9g %.9g 0 ", cl.x[q], cl.y[q]);
  arr_end(f);
  fprintf(f, "      </Points>\n      <Lines>\n");
  arr_begin(f, "Int64", "connectivity", 1);
  for (size_t q = 0; q < cl.npoints; q++) fprintf(f, "%zu ", q);
  arr_end(f);
  arr_begin(f, "Int64", "offsets", 1);
  for (size_t l = 0; l < cl.nlines; l++) fprintf(f, "%zu ", cl.offset[l + 1]);
  arr_end(f);
  fprintf(f, "      </Lines>\n      <CellData Scalars=\"particle\">\n");
  arr_begin(f, "Int32", "particle", 1);
  for (size_t l = 0; l < cl.nlines; l++) fprintf(f, "%d ", cl.particle[l]);
  arr_end(f);
  fprintf(f, "      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
  dx_crack_lines_free(&cl);
  return close_rename(path, f, err);
}

dx_status dx_vtk_snapshot(const dx_world *w, const dx_breakage_state *bk, const char *dir, int k,
                          dx_error *err) {
  char path[1200];
  snprintf(path, sizeof path, "%s/snapshots", dir);
  DX_CHECK(dx_mkdirs(path, err));
  snprintf(path, sizeof path, "%s/snapshots/particles_%d.vtp", dir, k);
  DX_CHECK(particles_vtp(w, path, err));
  snprintf(path, sizeof path, "%s/snapshots/contacts_%d.vtp", dir, k);
  DX_CHECK(contacts_vtp(w, path, err));
  if (!bk) return DX_OK;
  snprintf(path, sizeof path, "%s/snapshots/cracks_%d.vtp", dir, k);
  return cracks_vtp(bk, w, path, err);
}

dx_status dx_vtk_collections(const char *dir, int n, const double *times, bool cracks,
                             dx_error *err) {
  const char *kinds[] = {"particles", "contacts", "cracks"};
  for (int q = 0; q < (cracks ? 3 : 2); q++) {
    size_t cap = 256 + (size_t)n * 160, len = 0;
    char *buf = malloc(cap);
    if (!buf) return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
    len += (size_t)snprintf(buf + len, cap - len,
                            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n");
    for (int k = 0; k < n; k++)
      len += (size_t)snprintf(buf + len, cap - len,
                              "    <DataSet timestep=\"%.9g\" part=\"0\" file=\"snapshots/%s_%d.vtp\"/>\n",
                              times[k], kinds[q], k);
    len += (size_t)snprintf(buf + len, cap - len, "  </Collection>\n</VTKFile>\n");
    char path[1200];
    snprintf(path, sizeof path, "%s/%s.pvd", dir, kinds[q]);
    dx_status st = dx_write_atomic(path, buf, len, err);
    free(buf);
    DX_CHECK(st);
  }
  return DX_OK;
}
