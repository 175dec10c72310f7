/* dexfem export RUN --snapshot N|last|LABEL --csv [--out DIR]
 *
 * Snapshot N of a results folder as CSV, read from its VTK files
 * (RUN/snapshots/particles_N.vtp, contacts_N.vtp, or over MPI ranks their
 * .pvtp with every rank's piece; tools/vtp_read.h):
 *   particles_N.csv  one row a particle: id, the centroid (m, from the
 *                    polygon), area (m^2), vertex count, then every per-
 *                    particle field of the snapshot (docs/output-format.md);
 *   vertices_N.csv   the outlines: id, vertex index, x, y (m, CCW);
 *   contacts_N.csv   one row a contact: the line's two ends (m), then every
 *                    per-contact field (fn, ft in N per m of thickness,
 *                    the particle ids id_i, id_j, the contact point, ...).
 * N is the snapshot number of snapshots/index.csv; "last" is its last row, a
 * label (rld-4, end-compaction, ...) the last row with that label.  The files
 * go to DIR (RUN/export by default); their paths are printed. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "commands.h"
#include "vtp_read.h"

static int usage(void) {
  fprintf(stderr,
          "usage: dexfem export RUN --snapshot N|last|LABEL --csv [--out DIR]\n"
          "  writes particles_N.csv, vertices_N.csv, contacts_N.csv of snapshot N of the\n"
          "  results folder RUN (snapshots/index.csv numbers them) to DIR (RUN/export)\n");
  return 2;
}

/* Snapshot k's file of kind: the .pvtp of a run over MPI ranks (its
 * pieces read as one), else the .vtp. */
static void snapshot_file(char *buf, size_t n, const char *run, const char *kind, long k) {
  struct stat sb;
  snprintf(buf, n, "%s/snapshots/%s_%ld.pvtp", run, kind, k);
  if (stat(buf, &sb) != 0) snprintf(buf, n, "%s/snapshots/%s_%ld.vtp", run, kind, k);
}

/* The snapshot number sel names in RUN/snapshots/index.csv (k,step,time,
 * phase,rld,label); -1 with a message on stderr. */
static long snapshot_number(const char *run, const char *sel) {
  char *end;
  long k = strtol(sel, &end, 10);
  if (*sel && !*end) {
    if (k < 0) fprintf(stderr, "dexfem export: --snapshot %s: expected N >= 0\n", sel);
    return k < 0 ? -1 : k;
  }
  char path[1200];
  snprintf(path, sizeof path, "%s/snapshots/index.csv", run);
  FILE *f = fopen(path, "r");
  if (!f) {
    fprintf(stderr, "dexfem export: %s: cannot open: %s\n", path, strerror(errno));
    return -1;
  }
  char line[512];
  long found = -1, last = -1;
  int row = 0;
  while (fgets(line, sizeof line, f)) {
    if (row++ == 0) continue; /* the header */
    line[strcspn(line, "\r\n")] = 0;
    long n = strtol(line, &end, 10);
    if (end == line) continue;
    last = n;
    const char *label = strrchr(line, ',');
    if (label && !strcmp(label + 1, sel)) found = n;
  }
  fclose(f);
  long r = !strcmp(sel, "last") ? last : found;
  if (r < 0)
    fprintf(stderr, "dexfem export: --snapshot %s: %s in %s\n", sel,
            strcmp(sel, "last") ? "no snapshot with that label" : "no snapshot", path);
  return r;
}

/* How a field's components are named in the CSV (NULL: not written, the
 * z of a 2D vector); fields not listed: name, or name_x, name_y, name_z. */
static const struct {
  const char *name, *comp[3];
} COMPONENTS[] = {
    {"displacement", {"ux", "uy", NULL}},
    {"velocity", {"vx", "vy", "omega"}}, /* m/s, m/s, rad/s */
    {"normal", {"nx", "ny", NULL}},
    {"point", {"px", "py", NULL}},
};

/* true for the arrays that describe the geometry, not a cell's field */
static int geometry_array(const char *name) {
  return !strcmp(name, "Points") || !strcmp(name, "connectivity") || !strcmp(name, "offsets");
}

static const char *component(const dx_vtp_array *a, int c, char *buf, size_t n) {
  for (size_t k = 0; k < sizeof COMPONENTS / sizeof COMPONENTS[0]; k++)
    if (!strcmp(COMPONENTS[k].name, a->name)) return c < 3 ? COMPONENTS[k].comp[c] : NULL;
  if (a->ncomp == 1) return a->name;
  static const char *const xyz[] = {"x", "y", "z"};
  if (a->ncomp <= 3) snprintf(buf, n, "%s_%s", a->name, xyz[c]);
  else snprintf(buf, n, "%s_%d", a->name, c);
  return buf;
}

/* The header of every field of v, after a comma. */
static void field_header(FILE *f, const dx_vtp *v) {
  char buf[96];
  for (int k = 0; k < v->narrays; k++) {
    const dx_vtp_array *a = &v->arrays[k];
    if (geometry_array(a->name)) continue;
    for (int c = 0; c < a->ncomp; c++) {
      const char *h = component(a, c, buf, sizeof buf);
      if (h) fprintf(f, ",%s", h);
    }
  }
  fputc('\n', f);
}

/* Cell i's fields, after a comma each (%.9g: as the snapshot has them). */
static void field_row(FILE *f, const dx_vtp *v, long i) {
  char buf[96];
  for (int k = 0; k < v->narrays; k++) {
    const dx_vtp_array *a = &v->arrays[k];
    if (geometry_array(a->name)) continue;
    for (int c = 0; c < a->ncomp; c++)
      if (component(a, c, buf, sizeof buf)) fprintf(f, ",%.9g", a->v[(size_t)i * (size_t)a->ncomp + (size_t)c]);
  }
  fputc('\n', f);
}

/* The cells' point lists: offsets[i - 1] .. offsets[i] of connectivity,
 * each index a valid point.  0, or -1 with a message. */
static int check_cells(const char *path, const dx_vtp *v, long ncells, const dx_vtp_array **conn,
                       const dx_vtp_array **off) {
  const dx_vtp_array *pts = dx_vtp_get(v, "Points");
  *conn = dx_vtp_get(v, "connectivity");
  *off = dx_vtp_get(v, "offsets");
  if (!pts || !*conn || !*off) {
    fprintf(stderr, "dexfem export: %s: no Points, connectivity or offsets\n", path);
    return -1;
  }
  double prev = 0;
  for (long i = 0; i < ncells; i++) {
    double o = (*off)->v[i];
    if (!(o >= prev && o <= (double)(*conn)->n)) {
      fprintf(stderr, "dexfem export: %s: offsets[%ld] = %g out of order\n", path, i, o);
      return -1;
    }
    prev = o;
  }
  for (size_t q = 0; q < (*conn)->n; q++)
    if (!((*conn)->v[q] >= 0 && (*conn)->v[q] < (double)v->npoints)) {
      fprintf(stderr, "dexfem export: %s: connectivity[%zu] = %g is no point\n", path, q,
              (*conn)->v[q]);
      return -1;
    }
  return 0;
}

static FILE *open_out(const char *dir, const char *name, long k, char *path, size_t n) {
  snprintf(path, n, "%s/%s_%ld.csv", dir, name, k);
  FILE *f = fopen(path, "w");
  if (!f) fprintf(stderr, "dexfem export: %s: cannot write: %s\n", path, strerror(errno));
  return f;
}

static int close_out(FILE *f, const char *path) {
  if (fclose(f) != 0) {
    fprintf(stderr, "dexfem export: %s: write error: %s\n", path, strerror(errno));
    return -1;
  }
  printf("%s\n", path);
  return 0;
}

static int export_particles(const char *in, const char *dir, long k) {
  dx_vtp v;
  char why[1400], path[1300], vpath[1300];
  if (dx_vtp_read(in, &v, why, sizeof why)) {
    fprintf(stderr, "dexfem export: %s\n", why);
    return 1;
  }
  const dx_vtp_array *conn, *off, *pts = dx_vtp_get(&v, "Points");
  int rc = 1;
  if (check_cells(in, &v, v.npolys, &conn, &off)) goto done;
  FILE *f = open_out(dir, "particles", k, path, sizeof path);
  if (!f) goto done;
  FILE *fv = open_out(dir, "vertices", k, vpath, sizeof vpath);
  if (!fv) {
    fclose(f);
    goto done;
  }
  fprintf(f, "index,x,y,area,nverts");
  field_header(f, &v);
  fprintf(fv, "index,id,k,x,y\n");
  const dx_vtp_array *ids = dx_vtp_get(&v, "id");
  for (long i = 0; i < v.npolys; i++) {
    size_t b = i ? (size_t)off->v[i - 1] : 0, e = (size_t)off->v[i];
    /* centroid and area by the shoelace formula (the polygon is CCW) */
    double a = 0, sx = 0, sy = 0;
    for (size_t q = b; q < e; q++) {
      size_t r = q + 1 < e ? q + 1 : b;
      const double *p0 = pts->v + 3 * (size_t)conn->v[q], *p1 = pts->v + 3 * (size_t)conn->v[r];
      double c = p0[0] * p1[1] - p1[0] * p0[1];
      a += c, sx += (p0[0] + p1[0]) * c, sy += (p0[1] + p1[1]) * c;
      fprintf(fv, "%ld,%.9g,%zu,%.9g,%.9g\n", i, ids ? ids->v[i] : (double)i, q - b, p0[0], p0[1]);
    }
    a *= 0.5;
    double cx = a != 0 ? sx / (6 * a) : 0, cy = a != 0 ? sy / (6 * a) : 0;
    fprintf(f, "%ld,%.9g,%.9g,%.9g,%zu", i, cx, cy, a, e - b);
    field_row(f, &v, i);
  }
  rc = (close_out(f, path) | close_out(fv, vpath)) ? 1 : 0;
done:
  dx_vtp_free(&v);
  return rc;
}

static int export_contacts(const char *in, const char *dir, long k) {
  dx_vtp v;
  char why[1400], path[1300];
  if (dx_vtp_read(in, &v, why, sizeof why)) {
    fprintf(stderr, "dexfem export: %s\n", why);
    return 1;
  }
  const dx_vtp_array *conn, *off, *pts = dx_vtp_get(&v, "Points");
  int rc = 1;
  if (check_cells(in, &v, v.nlines, &conn, &off)) goto done;
  FILE *f = open_out(dir, "contacts", k, path, sizeof path);
  if (!f) goto done;
  fprintf(f, "index,xi,yi,xj,yj");
  field_header(f, &v);
  for (long i = 0; i < v.nlines; i++) {
    size_t b = i ? (size_t)off->v[i - 1] : 0, e = (size_t)off->v[i];
    if (e - b != 2) {
      fprintf(stderr, "dexfem export: %s: line %ld has %zu points, expected 2\n", in, i, e - b);
      fclose(f);
      goto done;
    }
    const double *p0 = pts->v + 3 * (size_t)conn->v[b], *p1 = pts->v + 3 * (size_t)conn->v[b + 1];
    fprintf(f, "%ld,%.9g,%.9g,%.9g,%.9g", i, p0[0], p0[1], p1[0], p1[1]);
    field_row(f, &v, i);
  }
  rc = close_out(f, path) ? 1 : 0;
done:
  dx_vtp_free(&v);
  return rc;
}

int dx_cmd_export(int argc, char **argv) {
  const char *run = NULL, *sel = NULL, *out = NULL;
  int csv = 0;
  for (int a = 0; a < argc; a++) {
    if (!strcmp(argv[a], "--snapshot") && a + 1 < argc) sel = argv[++a];
    else if (!strcmp(argv[a], "--out") && a + 1 < argc) out = argv[++a];
    else if (!strcmp(argv[a], "--csv")) csv = 1;
    else if (argv[a][0] != '-' && !run) run = argv[a];
    else {
      fprintf(stderr, "dexfem export: unknown or incomplete argument '%s'\n", argv[a]);
      return usage();
    }
  }
  if (!run || !sel) return usage();
  if (!csv) {
    fprintf(stderr, "dexfem export: give the format: --csv (the only one so far)\n");
    return usage();
  }
  long k = snapshot_number(run, sel);
  if (k < 0) return 1;
  char dir[1100], in[1200];
  snprintf(dir, sizeof dir, "%s", out ? out : run);
  if (!out) strncat(dir, "/export", sizeof dir - strlen(dir) - 1);
  if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
    fprintf(stderr, "dexfem export: %s: cannot create: %s\n", dir, strerror(errno));
    return 1;
  }
  snapshot_file(in, sizeof in, run, "particles", k);
  if (export_particles(in, dir, k)) return 1;
  snapshot_file(in, sizeof in, run, "contacts", k);
  return export_contacts(in, dir, k);
}
