/* Reader of "dexfem-pairs 1" files (see pairs_io.h and
 * ../shared/bench/make_pairs.py for the format). */
#include "engine/input/pairs_io.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"

typedef struct cursor {
  const char *path;
  long line;
  char *p;
} cursor;

/* What a number is, for messages; built only when something is wrong (a
 * formatted name per number would cost more than the parsing). */
enum what { W_COUNT, W_X, W_Y, W_POSE, W_AREA, W_CHORD };

static const char *describe(char *buf, size_t n, enum what w, int vertex, const char *poly) {
  switch (w) {
    case W_COUNT: snprintf(buf, n, "the vertex count of polygon %s", poly); break;
    case W_X: snprintf(buf, n, "x of vertex %d of polygon %s", vertex, poly); break;
    case W_Y: snprintf(buf, n, "y of vertex %d of polygon %s", vertex, poly); break;
    case W_POSE: snprintf(buf, n, "the pose (px py th) of polygon %s", poly); break;
    case W_AREA: snprintf(buf, n, "the reference area"); break;
    case W_CHORD: snprintf(buf, n, "the reference chord"); break;
  }
  return buf;
}

static dx_status next_double(cursor *c, enum what w, int vertex, const char *poly, double *v,
                             dx_error *err) {
  char *end, what[64];
  while (*c->p == ' ' || *c->p == '\t') c->p++;
  if (*c->p == '\0' || *c->p == '\n' || *c->p == '\r')
    return dx_error_set(err, DX_ERR_PARSE, "%s:%ld: line ends before %s", c->path, c->line,
                        describe(what, sizeof what, w, vertex, poly));
  *v = strtod(c->p, &end);
  if (end == c->p || (*end && *end != ' ' && *end != '\t' && *end != '\n' && *end != '\r')) {
    char tok[32];
    size_t n = strcspn(c->p, " \t\r\n");
    snprintf(tok, sizeof tok, "%.*s", (int)(n < 31 ? n : 31), c->p);
    return dx_error_set(err, DX_ERR_PARSE, "%s:%ld: %s is not a number: '%s'", c->path, c->line,
                        describe(what, sizeof what, w, vertex, poly), tok);
  }
  if (!isfinite(*v))
    return dx_error_set(err, DX_ERR_PARSE, "%s:%ld: %s is not finite", c->path, c->line,
                        describe(what, sizeof what, w, vertex, poly));
  c->p = end;
  return DX_OK;
}

static dx_status next_count(cursor *c, const char *poly, int *n, dx_error *err) {
  double v;
  char what[64];
  DX_CHECK(next_double(c, W_COUNT, 0, poly, &v, err));
  if (v != floor(v) || v < 3 || v > DX_MAX_VERTS)
    return dx_error_set(err, DX_ERR_PARSE, "%s:%ld: %s = %g, expected an integer in 3..%d",
                        c->path, c->line, describe(what, sizeof what, W_COUNT, 0, poly), v,
                        DX_MAX_VERTS);
  *n = (int)v;
  return DX_OK;
}

/* One polygon: count, body-frame vertices, pose; appended in world frame. */
static dx_status read_polygon(cursor *c, const char *name, dx_pairs_file *pf, size_t *nv,
                              size_t poly, dx_error *err) {
  int n = 0;
  DX_CHECK(next_count(c, name, &n, err));
  double lx[DX_MAX_VERTS], ly[DX_MAX_VERTS], px, py, th;
  for (int v = 0; v < n; v++) {
    DX_CHECK(next_double(c, W_X, v + 1, name, &lx[v], err));
    DX_CHECK(next_double(c, W_Y, v + 1, name, &ly[v], err));
  }
  DX_CHECK(next_double(c, W_POSE, 0, name, &px, err));
  DX_CHECK(next_double(c, W_POSE, 0, name, &py, err));
  DX_CHECK(next_double(c, W_POSE, 0, name, &th, err));
  /* convex and counter-clockwise, else the kernels' contract is broken */
  for (int v = 0; v < n; v++) {
    int v1 = (v + 1) % n, v2 = (v + 2) % n;
    double cr = (lx[v1] - lx[v]) * (ly[v2] - ly[v1]) - (ly[v1] - ly[v]) * (lx[v2] - lx[v1]);
    if (!(cr > 0))
      return dx_error_set(err, DX_ERR_PARSE,
                          "%s:%ld: polygon %s is not strictly convex and counter-clockwise at "
                          "vertex %d",
                          c->path, c->line, name, v1 + 1);
  }
  double cs = cos(th), sn = sin(th);
  pf->begin[poly] = (int32_t)*nv;
  pf->nverts[poly] = n;
  for (int v = 0; v < n; v++) {
    pf->x[*nv] = px + cs * lx[v] - sn * ly[v];
    pf->y[*nv] = py + sn * lx[v] + cs * ly[v];
    (*nv)++;
  }
  return DX_OK;
}

void dx_pairs_file_destroy(dx_pairs_file *pf) {
  if (!pf) return;
  free(pf->x);
  free(pf->y);
  free(pf->begin);
  free(pf->nverts);
  free(pf->pi);
  free(pf->pj);
  free(pf->ref_area);
  free(pf->ref_chord);
  free(pf);
}

static int blank_or_comment(const char *s) {
  while (*s == ' ' || *s == '\t') s++;
  return *s == '#' || *s == '\n' || *s == '\r' || *s == '\0';
}

/* Grows every array of pf to n pairs (at least 1) and sets *cap; 0 when out
 * of memory (the arrays that did grow are kept, dx_pairs_file_destroy frees
 * them). */
static int reserve_pairs(dx_pairs_file *pf, size_t n, size_t *cap) {
  if (n < 1) n = 1;
  size_t nvmax = 2 * n * DX_MAX_VERTS;
  void *q;
#define DX_GROW_(a, m)                         \
  if (!(q = realloc(a, (m) * sizeof *(a)))) return 0; \
  a = q
  DX_GROW_(pf->x, nvmax);
  DX_GROW_(pf->y, nvmax);
  DX_GROW_(pf->begin, 2 * n);
  DX_GROW_(pf->nverts, 2 * n);
  DX_GROW_(pf->pi, n);
  DX_GROW_(pf->pj, n);
  DX_GROW_(pf->ref_area, n);
  DX_GROW_(pf->ref_chord, n);
#undef DX_GROW_
  *cap = n;
  return 1;
}

dx_status dx_pairs_file_read(const char *path, dx_pairs_file **out, dx_error *err) {
  *out = NULL;
  FILE *f = fopen(path, "r");
  if (!f) return dx_error_set(err, DX_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  dx_status st = DX_OK;
  dx_pairs_file *pf = calloc(1, sizeof *pf);
  char *buf = NULL;
  size_t cap = 0, count = 0, k = 0, nv = 0, pcap = 0; /* pcap: pairs the arrays hold */
  long line = 0;
  ssize_t len;
  int have_header = 0;
  if (!pf) {
    st = dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
    goto done;
  }
  while ((len = getline(&buf, &cap, f)) >= 0) {
    line++;
    if (blank_or_comment(buf)) continue;
    cursor c = {path, line, buf};
    if (!have_header) {
      int ver = 0;
      long long n = -1;
      char tail = 0;
      if (sscanf(buf, "dexfem-pairs %d %lld %c", &ver, &n, &tail) != 2 || ver != 1 || n < 0 ||
          n > (1ll << 28)) {
        st = dx_error_set(err, DX_ERR_PARSE,
                          "%s:%ld: expected the header 'dexfem-pairs 1 <count>'", path, line);
        goto done;
      }
      count = (size_t)n;
      /* room for the first pairs only: the header's count (up to 2^28) is
       * not trusted with the allocation, a damaged or hostile header would
       * ask for up to 270 GB before a single pair is read (found by
       * fuzzing: ASan's allocator refused 54 GB); reserve_pairs grows it */
      if (!reserve_pairs(pf, count < 1024 ? count : 1024, &pcap)) {
        st = dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory for %zu pairs", path, count);
        goto done;
      }
      have_header = 1;
      continue;
    }
    if (k == count) {
      st = dx_error_set(err, DX_ERR_PARSE, "%s:%ld: more pairs than the header's %zu", path, line,
                        count);
      goto done;
    }
    if (k == pcap && k < count && !reserve_pairs(pf, 2 * k < count ? 2 * k : count, &pcap)) {
      st = dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory for %zu pairs", path, count);
      goto done;
    }
    DX_GOTO(read_polygon(&c, "A", pf, &nv, 2 * k, err), done);
    DX_GOTO(read_polygon(&c, "B", pf, &nv, 2 * k + 1, err), done);
    DX_GOTO(next_double(&c, W_AREA, 0, "", &pf->ref_area[k], err), done);
    DX_GOTO(next_double(&c, W_CHORD, 0, "", &pf->ref_chord[k], err), done);
    while (*c.p == ' ' || *c.p == '\t' || *c.p == '\r' || *c.p == '\n') c.p++;
    if (*c.p) {
      st = dx_error_set(err, DX_ERR_PARSE, "%s:%ld: unexpected text after the chord: '%.20s'",
                        path, line, c.p);
      goto done;
    }
    pf->pi[k] = (int32_t)(2 * k);
    pf->pj[k] = (int32_t)(2 * k + 1);
    k++;
  }
  if (ferror(f)) {
    st = dx_error_set(err, DX_ERR_IO, "%s: read error: %s", path, strerror(errno));
    goto done;
  }
  if (!have_header) {
    st = dx_error_set(err, DX_ERR_PARSE, "%s:%ld: no 'dexfem-pairs 1 <count>' header", path, line);
    goto done;
  }
  if (k != count) {
    st = dx_error_set(err, DX_ERR_PARSE, "%s:%ld: the header announces %zu pairs, the file has %zu",
                      path, line, count, k);
    goto done;
  }
  pf->count = count;
done:
  free(buf);
  fclose(f);
  if (st != DX_OK) {
    dx_pairs_file_destroy(pf);
    return st;
  }
  *out = pf;
  return DX_OK;
}

dx_polys dx_pairs_file_polys(const dx_pairs_file *pf) {
  dx_polys p = {pf->x, pf->y, pf->begin, pf->nverts};
  return p;
}

dx_status dx_overlap_buf_alloc(dx_overlap *ov, size_t n, dx_error *err) {
  double *m = calloc(10 * (n ? n : 1), sizeof *m);
  if (!m) return dx_error_set(err, DX_ERR_NOMEM, "out of memory for %zu overlaps", n);
  double **f[10] = {&ov->area, &ov->cx, &ov->cy, &ov->ax, &ov->ay,
                    &ov->bx,   &ov->by, &ov->chord, &ov->nx, &ov->ny};
  for (int q = 0; q < 10; q++) *f[q] = m + (size_t)q * (n ? n : 1);
  return DX_OK;
}

void dx_overlap_buf_free(dx_overlap *ov) {
  if (ov) free(ov->area);
}
