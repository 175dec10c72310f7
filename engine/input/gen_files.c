/* The generator's input files (engine/input/gen_files.h). */
#include "engine/input/gen_files.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/geom/polygon_check.h"
#include "engine/input/generate.h"

/* Longest line either CSV may have: a 12-vertex polygon is 24 numbers, so
 * 4 KiB is room for comments and any number format. */
#define LINE_MAX_CHARS 4096

dx_status dx_path_beside(const char *base_path, const char *rel, char *out, size_t n,
                         dx_error *err) {
  const char *slash = base_path ? strrchr(base_path, '/') : NULL;
  int len;
  if (rel[0] == '/' || !slash)
    len = snprintf(out, n, "%s", rel);
  else
    len = snprintf(out, n, "%.*s/%s", (int)(slash - base_path), base_path, rel);
  if (len < 0 || (size_t)len >= n)
    return dx_error_set(err, DX_ERR_SCENE, "%s: path too long (%zu bytes at most)", rel, n - 1);
  return DX_OK;
}

/* ---- a small CSV line reader ------------------------------------------- */
typedef struct csv_file {
  FILE *f;
  const char *path;
  int line;                     /* 1-based number of the line in buf */
  char buf[LINE_MAX_CHARS];
} csv_file;

static dx_status csv_open(csv_file *c, const char *path, dx_error *err) {
  c->path = path;
  c->line = 0;
  c->f = fopen(path, "r");
  if (!c->f) return dx_error_set(err, DX_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  return DX_OK;
}

/* The next line with content (comments and blanks skipped): 1, 0 at the end,
 * or an error status through *st. */
static int csv_next(csv_file *c, dx_status *st, dx_error *err) {
  *st = DX_OK;
  while (fgets(c->buf, sizeof c->buf, c->f)) {
    c->line++;
    size_t len = strlen(c->buf);
    if (len == sizeof c->buf - 1 && c->buf[len - 1] != '\n' && !feof(c->f)) {
      *st = dx_error_set(err, DX_ERR_SCENE, "%s:%d: line longer than %d characters", c->path,
                         c->line, LINE_MAX_CHARS - 2);
      return 0;
    }
    char *hash = strchr(c->buf, '#');
    if (hash) *hash = 0;
    const char *p = c->buf;
    while (isspace((unsigned char)*p)) p++;
    if (*p) return 1;
  }
  if (ferror(c->f))
    *st = dx_error_set(err, DX_ERR_IO, "%s: read error: %s", c->path, strerror(errno));
  return 0;
}

/* Splits the line at commas into at most max finite numbers.  Returns the
 * count, or -1 when a field is not a number (its 1-based index in *bad). */
static int csv_numbers(char *line, double *out, int max, int *bad) {
  int n = 0;
  char *p = line;
  for (;;) {
    while (isspace((unsigned char)*p)) p++;
    char *end;
    errno = 0;
    double v = strtod(p, &end);
    char *q = end;
    while (isspace((unsigned char)*q)) q++;
    if (end == p || (*q && *q != ',') || !isfinite(v) || n >= max) {
      *bad = n + 1;
      return n >= max ? -2 : -1;
    }
    out[n++] = v;
    if (!*q) return n;
    p = q + 1;
  }
}

/* true when the line holds a letter before any digit: a header row */
static bool looks_like_header(const char *s) {
  for (; *s; s++) {
    if (isdigit((unsigned char)*s)) return false;
    if (isalpha((unsigned char)*s)) return true;
  }
  return false;
}

/* ---- the sieve curve ------------------------------------------------------ */
dx_status dx_gradation_file_read(const char *path, dx_generator *g, dx_error *err) {
  csv_file c;
  DX_CHECK(csv_open(&c, path, err));
  dx_status st = DX_OK;
  int n = 0, rows = 0, last_line = 0;
  while (csv_next(&c, &st, err)) {
    if (rows++ == 0 && looks_like_header(c.buf)) continue;
    double v[2];
    int bad = 0, m = csv_numbers(c.buf, v, 2, &bad);
    if (m != 2) {
      st = dx_error_set(err, DX_ERR_SCENE,
                        "%s:%d: expected \"size, passing\" (two numbers: m, %%), %s", path, c.line,
                        m == -2 ? "got more than two fields"
                        : m < 0 ? "a field is not a finite number"
                                : "got one field");
      break;
    }
    if (n >= DX_MAX_GRADATION) {
      st = dx_error_set(err, DX_ERR_SCENE, "%s:%d: more than %d points", path, c.line,
                        DX_MAX_GRADATION);
      break;
    }
    double d = v[0], p = v[1];
    if (!(d > 0)) {
      st = dx_error_set(err, DX_ERR_SCENE, "%s:%d: size must be > 0 m, got %g", path, c.line, d);
      break;
    }
    if (n && !(d > g->grad_size[n - 1])) {
      st = dx_error_set(err, DX_ERR_SCENE, "%s:%d: sizes must increase, got %g m after %g m",
                        path, c.line, d, g->grad_size[n - 1]);
      break;
    }
    if (!(p >= 0 && p <= 100)) {
      st = dx_error_set(err, DX_ERR_SCENE, "%s:%d: passing must be in [0, 100] %%, got %g", path,
                        c.line, p);
      break;
    }
    if (n && p < g->grad_pass[n - 1]) {
      st = dx_error_set(err, DX_ERR_SCENE,
                        "%s:%d: percent passing must not decrease, got %g after %g", path, c.line,
                        p, g->grad_pass[n - 1]);
      break;
    }
    g->grad_size[n] = d;
    g->grad_pass[n] = p;
    n++;
    last_line = c.line;
  }
  fclose(c.f);
  if (st != DX_OK) return st;
  if (n < 2)
    return dx_error_set(err, DX_ERR_SCENE, "%s: needs 2 to %d \"size, passing\" rows, got %d",
                        path, DX_MAX_GRADATION, n);
  if (g->grad_pass[n - 1] != 100)
    return dx_error_set(err, DX_ERR_SCENE,
                        "%s:%d: the last passing must be 100 %% (all material passes the largest "
                        "size), got %g",
                        path, last_line, g->grad_pass[n - 1]);
  g->ngrad = n;
  return DX_OK;
}

/* ---- shapes ----------------------------------------------------------------- */
typedef struct shape_buf {
  int n, cap, nv;
  int32_t *begin;   /* n + 1 offsets */
  double *x, *y;
} shape_buf;

/* Checks one polygon and appends it (CCW).  why gets the broken rule. */
static dx_status shape_add(shape_buf *b, int nv, const double *x, const double *y, char *why,
                           size_t nwhy) {
  if (nv < 3 || nv > DX_GEN_MAX_VERTS) {
    snprintf(why, nwhy, "%d vertices (a shape has 3 to %d)", nv, DX_GEN_MAX_VERTS);
    return DX_ERR_GEOMETRY;
  }
  if (b->n >= DX_GEN_MAX_USER_SHAPES) {
    snprintf(why, nwhy, "more than %d shapes", DX_GEN_MAX_USER_SHAPES);
    return DX_ERR_SCENE;
  }
  double ox[DX_MAX_VERTS], oy[DX_MAX_VERTS];
  if (dx_polygon_check(nv, x, y, ox, oy, why, nwhy) != DX_OK) return DX_ERR_GEOMETRY;
  if (b->n + 2 > b->cap) {
    int cap = b->cap ? 2 * b->cap : 32;
    int32_t *nb = realloc(b->begin, sizeof *nb * (size_t)(cap + 1));
    if (!nb) goto nomem;
    b->begin = nb;
    double *nx = realloc(b->x, sizeof *nx * (size_t)cap * DX_GEN_MAX_VERTS);
    if (!nx) goto nomem;
    b->x = nx;
    double *ny = realloc(b->y, sizeof *ny * (size_t)cap * DX_GEN_MAX_VERTS);
    if (!ny) goto nomem;
    b->y = ny;
    b->cap = cap;
  }
  if (!b->n) b->begin[0] = 0;
  memcpy(b->x + b->nv, ox, sizeof *ox * (size_t)nv);
  memcpy(b->y + b->nv, oy, sizeof *oy * (size_t)nv);
  b->nv += nv;
  b->begin[++b->n] = b->nv;
  return DX_OK;
nomem:
  snprintf(why, nwhy, "out of memory");
  return DX_ERR_NOMEM;
}

static void shape_buf_free(shape_buf *b) {
  free(b->begin);
  free(b->x);
  free(b->y);
  memset(b, 0, sizeof *b);
}

/* Hands the shapes to g (replacing any it had). */
static void shape_buf_give(shape_buf *b, dx_generator *g) {
  dx_gen_user_shapes_free(g);
  g->nuser_shapes = b->n;
  g->user_begin = b->begin;
  g->user_x = b->x;
  g->user_y = b->y;
  memset(b, 0, sizeof *b);
}

void dx_gen_user_shapes_free(dx_generator *g) {
  free(g->user_begin);
  free(g->user_x);
  free(g->user_y);
  g->user_begin = NULL;
  g->user_x = g->user_y = NULL;
  g->nuser_shapes = 0;
}

dx_status dx_shapes_json_read(dx_json *doc, const cJSON *arr, const char *what, dx_generator *g,
                              dx_error *err) {
  if (!cJSON_IsArray(arr))
    return dx_json_fail(doc, arr, DX_ERR_SCENE, err,
                        "%s: expected a list of polygons (each a list of [x, y]), got %s", what,
                        dx_json_type_name(arr));
  shape_buf b = {0};
  dx_status st = DX_OK;
  int k = 0;
  for (const cJSON *poly = arr->child; poly; poly = poly->next, k++) {
    double x[DX_MAX_VERTS], y[DX_MAX_VERTS];
    int nv = cJSON_IsArray(poly) ? cJSON_GetArraySize(poly) : -1;
    if (nv < 0) {
      st = dx_json_fail(doc, poly, DX_ERR_SCENE, err,
                        "%s[%d]: expected a list of [x, y] vertices, got %s", what, k,
                        dx_json_type_name(poly));
      break;
    }
    if (nv > DX_MAX_VERTS) nv = DX_MAX_VERTS + 1; /* refused below by its count */
    int i = 0;
    for (const cJSON *v = poly->child; v && i < DX_MAX_VERTS; v = v->next, i++) {
      if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 2 || !cJSON_IsNumber(v->child) ||
          !cJSON_IsNumber(v->child->next) || !isfinite(v->child->valuedouble) ||
          !isfinite(v->child->next->valuedouble)) {
        st = dx_json_fail(doc, v, DX_ERR_SCENE, err,
                          "%s[%d][%d]: expected [x, y] (two finite numbers)", what, k, i);
        break;
      }
      x[i] = v->child->valuedouble;
      y[i] = v->child->next->valuedouble;
    }
    if (st != DX_OK) break;
    char why[256];
    dx_status s = shape_add(&b, nv, x, y, why, sizeof why);
    if (s != DX_OK) {
      st = dx_json_fail(doc, poly, s, err, "%s[%d]: %s", what, k, why);
      break;
    }
  }
  if (st == DX_OK && b.n == 0)
    st = dx_json_fail(doc, arr, DX_ERR_SCENE, err, "%s: no polygons (give 1 to %d)", what,
                      DX_GEN_MAX_USER_SHAPES);
  if (st == DX_OK) shape_buf_give(&b, g);
  shape_buf_free(&b);
  return st;
}

static bool ends_with(const char *s, const char *tail) {
  size_t a = strlen(s), b = strlen(tail);
  return a >= b && !strcmp(s + a - b, tail);
}

dx_status dx_shapes_file_read(const char *path, dx_generator *g, dx_error *err) {
  if (ends_with(path, ".json")) {
    dx_json *doc;
    DX_CHECK(dx_json_load(path, &doc, err));
    dx_status st = dx_shapes_json_read(doc, dx_json_root(doc), "shapes", g, err);
    dx_json_destroy(doc);
    return st;
  }
  csv_file c;
  DX_CHECK(csv_open(&c, path, err));
  shape_buf b = {0};
  dx_status st = DX_OK;
  int rows = 0;
  while (csv_next(&c, &st, err)) {
    if (rows++ == 0 && looks_like_header(c.buf)) continue;
    double v[2 * DX_GEN_MAX_VERTS + 2];
    int bad = 0, m = csv_numbers(c.buf, v, 2 * DX_GEN_MAX_VERTS + 1, &bad);
    if (m == -2 || (m > 0 && m > 2 * DX_GEN_MAX_VERTS)) {
      st = dx_error_set(err, DX_ERR_GEOMETRY, "%s:%d: more than %d vertices (a shape has 3 to %d)",
                        path, c.line, DX_GEN_MAX_VERTS, DX_GEN_MAX_VERTS);
      break;
    }
    if (m < 0) {
      st = dx_error_set(err, DX_ERR_SCENE, "%s:%d: field %d is not a finite number", path, c.line,
                        bad);
      break;
    }
    if (m % 2) {
      st = dx_error_set(err, DX_ERR_SCENE,
                        "%s:%d: %d numbers: expected x, y pairs (x0, y0, x1, y1, ...)", path,
                        c.line, m);
      break;
    }
    double x[DX_GEN_MAX_VERTS], y[DX_GEN_MAX_VERTS];
    for (int i = 0; i < m / 2; i++) {
      x[i] = v[2 * i];
      y[i] = v[2 * i + 1];
    }
    char why[256];
    dx_status s = shape_add(&b, m / 2, x, y, why, sizeof why);
    if (s != DX_OK) {
      st = dx_error_set(err, s, "%s:%d: shape %d: %s", path, c.line, b.n, why);
      break;
    }
  }
  fclose(c.f);
  if (st == DX_OK && b.n == 0)
    st = dx_error_set(err, DX_ERR_SCENE, "%s: no polygons (give 1 to %d, one a line)", path,
                      DX_GEN_MAX_USER_SHAPES);
  if (st == DX_OK) shape_buf_give(&b, g);
  shape_buf_free(&b);
  return st;
}
