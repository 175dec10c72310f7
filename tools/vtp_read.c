/* The ASCII VTK XML PolyData reader (tools/vtp_read.h), and of the
 * parallel .pvtp over its pieces. */
#include "vtp_read.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The whole file as one NUL-terminated string, or NULL. */
static char *slurp(const char *path, char *why, size_t nwhy) {
  FILE *f = fopen(path, "rb");
  if (!f) {
    snprintf(why, nwhy, "%s: cannot open: %s", path, strerror(errno));
    return NULL;
  }
  size_t cap = 1 << 16, n = 0;
  char *buf = malloc(cap);
  while (buf) {
    n += fread(buf + n, 1, cap - n - 1, f);
    if (n < cap - 1) break;
    char *nb = realloc(buf, cap *= 2);
    if (!nb) free(buf);
    buf = nb;
  }
  int bad = ferror(f);
  fclose(f);
  if (!buf || bad) {
    snprintf(why, nwhy, "%s: %s", path, buf ? "read error" : "out of memory");
    free(buf);
    return NULL;
  }
  buf[n] = 0;
  return buf;
}

/* The value of attribute name="..." inside the tag [tag, end), copied to
 * out; 0 when absent. */
static int attr(const char *tag, const char *end, const char *name, char *out, size_t n) {
  char key[80];
  snprintf(key, sizeof key, " %s=\"", name);
  size_t kl = strlen(key);
  for (const char *p = tag; p + kl < end; p++) {
    if (strncmp(p, key, kl)) continue;
    const char *v = p + kl, *q = memchr(v, '"', (size_t)(end - v));
    if (!q) return 0;
    size_t len = (size_t)(q - v) < n - 1 ? (size_t)(q - v) : n - 1;
    memcpy(out, v, len);
    out[len] = 0;
    return 1;
  }
  return 0;
}

static long attr_long(const char *tag, const char *end, const char *name) {
  char v[32];
  return attr(tag, end, name, v, sizeof v) ? strtol(v, NULL, 10) : -1;
}

static int vtp_read_one(const char *path, dx_vtp *out, char *why, size_t nwhy) {
  memset(out, 0, sizeof *out);
  char *text = slurp(path, why, nwhy);
  if (!text) return -1;
  int rc = -1;
  const char *piece = strstr(text, "<Piece");
  const char *pend = piece ? strchr(piece, '>') : NULL;
  if (!pend) {
    snprintf(why, nwhy, "%s: no <Piece> (not a PolyData file dexfem wrote)", path);
    goto done;
  }
  out->npoints = attr_long(piece, pend, "NumberOfPoints");
  out->npolys = attr_long(piece, pend, "NumberOfPolys");
  out->nlines = attr_long(piece, pend, "NumberOfLines");
  if (out->npoints < 0 || out->npolys < 0 || out->nlines < 0) {
    snprintf(why, nwhy, "%s: <Piece> lacks NumberOfPoints, NumberOfPolys or NumberOfLines", path);
    goto done;
  }
  /* cell data has one tuple per cell: the polygons, or the lines */
  const long ncells = out->npolys ? out->npolys : out->nlines;
  const char *p = pend;
  int cap = 0;
  while ((p = strstr(p, "<DataArray"))) {
    const char *tend = strchr(p, '>');
    if (!tend) break;
    if (out->narrays == cap) {
      cap = cap ? 2 * cap : 16;
      dx_vtp_array *na = realloc(out->arrays, sizeof *na * (size_t)cap);
      if (!na) {
        snprintf(why, nwhy, "%s: out of memory", path);
        goto done;
      }
      out->arrays = na;
    }
    dx_vtp_array *a = &out->arrays[out->narrays];
    memset(a, 0, sizeof *a);
    char fmt[32] = "";
    if (!attr(p, tend, "Name", a->name, sizeof a->name)) {
      snprintf(why, nwhy, "%s: a DataArray without a Name", path);
      goto done;
    }
    attr(p, tend, "format", fmt, sizeof fmt);
    if (strcmp(fmt, "ascii")) {
      snprintf(why, nwhy, "%s: DataArray '%s': format \"%s\" (only ascii is read)", path, a->name,
               fmt);
      goto done;
    }
    long nc = attr_long(p, tend, "NumberOfComponents");
    a->ncomp = nc > 0 ? (int)nc : 1;
    const char *close = strstr(tend, "</DataArray>");
    if (!close) {
      snprintf(why, nwhy, "%s: DataArray '%s' is not closed (file cut short?)", path, a->name);
      goto done;
    }
    out->narrays++;
    size_t vcap = 0;
    char *q = (char *)tend + 1;
    for (;;) {
      char *e;
      double v = strtod(q, &e);
      if (e == q || e > close) break;
      if (!isfinite(v)) {
        snprintf(why, nwhy, "%s: DataArray '%s': value %zu is not finite", path, a->name, a->n);
        goto done;
      }
      if (a->n == vcap) {
        vcap = vcap ? 2 * vcap : 256;
        double *nv = realloc(a->v, sizeof *nv * vcap);
        if (!nv) {
          snprintf(why, nwhy, "%s: out of memory", path);
          goto done;
        }
        a->v = nv;
      }
      a->v[a->n++] = v;
      q = e;
    }
    while (q < close && (*q == ' ' || *q == '\n' || *q == '\t' || *q == '\r')) q++;
    if (q != close) {
      snprintf(why, nwhy, "%s: DataArray '%s': value %zu is not a number", path, a->name, a->n);
      goto done;
    }
    /* the counts the Piece implies, where they are known */
    long want = -1;
    if (!strcmp(a->name, "Points")) want = 3 * out->npoints;
    else if (!strcmp(a->name, "offsets")) want = ncells;
    else if (strcmp(a->name, "connectivity")) want = ncells * a->ncomp;
    if (want >= 0 && (long)a->n != want) {
      snprintf(why, nwhy, "%s: DataArray '%s': %zu values, the Piece needs %ld", path, a->name,
               a->n, want);
      goto done;
    }
    p = close;
  }
  rc = 0;
done:
  free(text);
  if (rc) dx_vtp_free(out);
  return rc;
}

/* Appends piece b to a (same arrays in the same order): the points and
 * cells after a's, connectivity shifted by a's points and offsets by a's
 * connectivity entries, so the cells read as one dataset. */
static int append_piece(dx_vtp *a, const dx_vtp *b, const char *src, char *why, size_t nwhy) {
  if (b->narrays != a->narrays) {
    snprintf(why, nwhy, "%s: %d arrays, the first piece has %d", src, b->narrays, a->narrays);
    return -1;
  }
  const dx_vtp_array *conn = dx_vtp_get(a, "connectivity");
  const double shift_conn = (double)a->npoints, shift_off = conn ? (double)conn->n : 0;
  for (int k = 0; k < a->narrays; k++) {
    dx_vtp_array *x = &a->arrays[k];
    const dx_vtp_array *y = &b->arrays[k];
    if (strcmp(x->name, y->name) || x->ncomp != y->ncomp) {
      snprintf(why, nwhy, "%s: array %d is '%s' (%d components), the first piece's '%s' (%d)", src,
               k, y->name, y->ncomp, x->name, x->ncomp);
      return -1;
    }
    double *nv = realloc(x->v, sizeof *nv * (x->n + y->n + 1));
    if (!nv) {
      snprintf(why, nwhy, "%s: out of memory", src);
      return -1;
    }
    x->v = nv;
    const double shift = !strcmp(x->name, "connectivity") ? shift_conn
                         : !strcmp(x->name, "offsets")    ? shift_off
                                                          : 0;
    /* a field is copied as it is (adding 0 would turn -0 into 0) */
    for (size_t q = 0; q < y->n; q++) x->v[x->n + q] = shift != 0 ? y->v[q] + shift : y->v[q];
    x->n += y->n;
  }
  a->npoints += b->npoints, a->npolys += b->npolys, a->nlines += b->nlines;
  return 0;
}

/* A .pvtp: every <Piece Source="..."> (relative to the .pvtp's folder),
 * read and concatenated in file order (dexfem names them in rank order). */
static int pvtp_read(const char *path, dx_vtp *out, char *why, size_t nwhy) {
  memset(out, 0, sizeof *out);
  char *text = slurp(path, why, nwhy);
  if (!text) return -1;
  const char *slash = strrchr(path, '/');
  const int dlen = slash ? (int)(slash - path + 1) : 0;
  int rc = 0, npieces = 0;
  for (const char *p = text; rc == 0 && (p = strstr(p, "<Piece"));) {
    const char *tend = strchr(p, '>');
    char src[512], full[1200];
    if (!tend || !attr(p, tend, "Source", src, sizeof src)) {
      snprintf(why, nwhy, "%s: a <Piece> without a Source", path);
      rc = -1;
      break;
    }
    snprintf(full, sizeof full, "%.*s%s", dlen, path, src);
    dx_vtp piece;
    if (vtp_read_one(full, &piece, why, nwhy)) {
      rc = -1;
      break;
    }
    if (npieces++ == 0) *out = piece;
    else {
      rc = append_piece(out, &piece, full, why, nwhy);
      dx_vtp_free(&piece);
    }
    p = tend;
  }
  if (rc == 0 && npieces == 0) {
    snprintf(why, nwhy, "%s: no <Piece Source=...> (not a .pvtp dexfem wrote)", path);
    rc = -1;
  }
  free(text);
  if (rc) dx_vtp_free(out);
  return rc;
}

int dx_vtp_read(const char *path, dx_vtp *out, char *why, size_t nwhy) {
  const size_t n = strlen(path);
  if (n > 5 && !strcmp(path + n - 5, ".pvtp")) return pvtp_read(path, out, why, nwhy);
  return vtp_read_one(path, out, why, nwhy);
}

const dx_vtp_array *dx_vtp_get(const dx_vtp *v, const char *name) {
  for (int k = 0; k < v->narrays; k++)
    if (!strcmp(v->arrays[k].name, name)) return &v->arrays[k];
  return NULL;
}

void dx_vtp_free(dx_vtp *v) {
  for (int k = 0; k < v->narrays; k++) free(v->arrays[k].v);
  free(v->arrays);
  memset(v, 0, sizeof *v);
}
