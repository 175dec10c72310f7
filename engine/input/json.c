/* JSON documents with comments, source positions and validated getters.
 *
 * Load: the file is read whole; comments outside strings are overwritten by
 * spaces (newlines kept) so a byte offset in the stripped text is the offset
 * in the file.  cJSON parses the stripped text; since cJSON keeps no
 * positions, a small scanner then walks the stripped text and the parsed tree
 * together (same order: values, keys, members) and records, for every cJSON
 * node, the offset of its value and (for object members) of its key.  The
 * same walk detects duplicate keys, which cJSON accepts silently.
 *
 * The index is an open-addressing hash map keyed by node address.  Its
 * entries also carry the "read" mark of a member (set by getters) and, for an
 * object, the list of keys getters asked for, so dx_json_check_unknown can
 * name the known keys.  Nodes created by dx_json_override have no offset;
 * they remember which --set created them instead. */
#include "engine/input/json.h"

#include <assert.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "base/error.h"

typedef struct entry {
  const cJSON *node;    /* NULL: empty slot */
  long off;             /* offset of the value in text, -1 if none */
  long key_off;         /* offset of the member's key, -1 if none */
  int origin;           /* index into doc->overrides that created it, or -1 */
  bool read;            /* a getter asked for this member */
  char *known;          /* objects: ", "-separated keys getters asked for */
} entry;

struct dx_json {
  char *name;           /* file name for messages */
  char *text;           /* stripped text, NUL-terminated */
  size_t len;
  cJSON *root;
  entry *map;
  size_t cap, used;     /* cap is a power of two; used <= cap / 2 */
  char **overrides;     /* assignments applied, for messages */
  int noverrides;
};

/* ---- the node index ------------------------------------------------- */

static size_t hash_ptr(const void *p) {
  uint64_t h = (uint64_t)(uintptr_t)p;
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  return (size_t)h;
}

static entry *lookup(const dx_json *d, const cJSON *node) {
  if (!d->map || !node) return NULL;
  for (size_t i = hash_ptr(node) & (d->cap - 1);; i = (i + 1) & (d->cap - 1)) {
    if (d->map[i].node == node) return &d->map[i];
    if (!d->map[i].node) return NULL;
  }
}

static bool grow(dx_json *d) {
  size_t ncap = d->cap ? 2 * d->cap : 64;
  entry *nm = calloc(ncap, sizeof *nm);
  if (!nm) return false;
  for (size_t k = 0; k < d->cap; k++) {
    if (!d->map[k].node) continue;
    size_t i = hash_ptr(d->map[k].node) & (ncap - 1);
    while (nm[i].node) i = (i + 1) & (ncap - 1);
    nm[i] = d->map[k];
  }
  free(d->map);
  d->map = nm;
  d->cap = ncap;
  return true;
}

/* Inserts or resets the entry of node.  A reset matters: a node freed by an
 * override may have its address reused by a new node. */
static entry *record(dx_json *d, const cJSON *node, long off, int origin) {
  if ((d->used + 1) * 2 > d->cap && !grow(d)) return NULL;
  size_t i = hash_ptr(node) & (d->cap - 1);
  while (d->map[i].node && d->map[i].node != node) i = (i + 1) & (d->cap - 1);
  if (!d->map[i].node) d->used++;
  free(d->map[i].known);
  d->map[i] = (entry){.node = node, .off = off, .key_off = -1, .origin = origin};
  return &d->map[i];
}

/* Records a subtree created by override number origin. */
static bool record_tree(dx_json *d, const cJSON *node, int origin) {
  if (!record(d, node, -1, origin)) return false;
  for (const cJSON *c = node->child; c; c = c->next)
    if (!record_tree(d, c, origin)) return false;
  return true;
}

/* ---- positions ------------------------------------------------------ */

static void line_col(const dx_json *d, long off, int *line, int *col) {
  int l = 1, c = 1;
  for (long i = 0; i < off && (size_t)i < d->len; i++) {
    if (d->text[i] == '\n') {
      l++;
      c = 1;
    } else {
      c++;
    }
  }
  *line = l;
  *col = c;
}

static void where_off(const dx_json *d, long off, int origin, char *buf, size_t n) {
  if (off >= 0) {
    int l, c;
    line_col(d, off, &l, &c);
    snprintf(buf, n, "%s:%d:%d", d->name, l, c);
  } else if (origin >= 0 && origin < d->noverrides) {
    snprintf(buf, n, "%s (--set %s)", d->name, d->overrides[origin]);
  } else {
    snprintf(buf, n, "%s", d->name);
  }
}

void dx_json_where(dx_json *doc, const cJSON *node, char *buf, size_t n) {
  const entry *e = lookup(doc, node);
  where_off(doc, e ? e->off : -1, e ? e->origin : -1, buf, n);
}

/* Position of a member's key (falls back to its value). */
static void where_key(dx_json *doc, const cJSON *node, char *buf, size_t n) {
  const entry *e = lookup(doc, node);
  if (e && e->key_off >= 0)
    where_off(doc, e->key_off, -1, buf, n);
  else
    dx_json_where(doc, node, buf, n);
}

/* ---- comments ------------------------------------------------------- */

/* Blanks // and block comments outside strings in place.  Returns the
 * offset of an unterminated block comment, or -1. */
static long strip_comments(char *t, size_t n) {
  size_t i = 0;
  while (i < n) {
    char c = t[i];
    if (c == '"') {
      for (i++; i < n && t[i] != '"'; i++)
        if (t[i] == '\\' && i + 1 < n) i++;
      i++;
    } else if (c == '/' && i + 1 < n && t[i + 1] == '/') {
      while (i < n && t[i] != '\n') t[i++] = ' ';
    } else if (c == '/' && i + 1 < n && t[i + 1] == '*') {
      size_t start = i;
      t[i++] = ' ';
      t[i++] = ' ';
      while (i < n && !(t[i] == '*' && i + 1 < n && t[i + 1] == '/')) {
        if (t[i] != '\n' && t[i] != '\r') t[i] = ' ';
        i++;
      }
      if (i >= n) return (long)start;
      t[i++] = ' ';
      t[i++] = ' ';
    } else {
      i++;
    }
  }
  return -1;
}

/* ---- the position scanner ------------------------------------------- */

typedef struct scanner {
  dx_json *d;
  size_t pos;
  dx_error *err;
} scanner;

static void skip_ws(scanner *s) {
  const char *t = s->d->text;
  while (s->pos < s->d->len &&
         (t[s->pos] == ' ' || t[s->pos] == '\t' || t[s->pos] == '\n' || t[s->pos] == '\r'))
    s->pos++;
}

static void skip_string(scanner *s) {
  const char *t = s->d->text;
  assert(t[s->pos] == '"');
  for (s->pos++; s->pos < s->d->len && t[s->pos] != '"'; s->pos++)
    if (t[s->pos] == '\\') s->pos++;
  s->pos++;
}

static dx_status mismatch(scanner *s) {
  char w[600];
  where_off(s->d, (long)s->pos, -1, w, sizeof w);
  return dx_error_set(s->err, DX_ERR_INTERNAL,
                      "%s: position index out of step with the parsed tree", w);
}

static dx_status scan_value(scanner *s, cJSON *node, const char *path);

/* "path.key" (or "key" at the top level), truncated to n - 1 characters. */
static void join(char *out, size_t n, const char *path, const char *key) {
  size_t used = 0;
  for (const char *s = path; *s && used + 1 < n; s++) out[used++] = *s;
  if (path[0] && used + 1 < n) out[used++] = '.';
  for (const char *s = key; *s && used + 1 < n; s++) out[used++] = *s;
  out[used] = 0;
}

static dx_status scan_object(scanner *s, cJSON *node, const char *path) {
  const char *t = s->d->text;
  s->pos++; /* '{' */
  skip_ws(s);
  if (t[s->pos] == '}') {
    s->pos++;
    return node->child ? mismatch(s) : DX_OK;
  }
  for (cJSON *child = node->child;; child = child->next) {
    skip_ws(s);
    if (!child || t[s->pos] != '"') return mismatch(s);
    long key_off = (long)s->pos;
    skip_string(s);
    skip_ws(s);
    if (t[s->pos] != ':') return mismatch(s);
    s->pos++;
    char sub[512];
    join(sub, sizeof sub, path, child->string);
    DX_CHECK(scan_value(s, child, sub));
    entry *e = lookup(s->d, child);
    e->key_off = key_off;
    for (const cJSON *prev = node->child; prev != child; prev = prev->next) {
      if (strcmp(prev->string, child->string) != 0) continue;
      char w1[600], w2[600];
      where_key(s->d, prev, w1, sizeof w1);
      where_off(s->d, key_off, -1, w2, sizeof w2);
      return dx_error_set(s->err, DX_ERR_PARSE, "%s: %s: duplicate key '%s' (first given at %s)",
                          w2, sub, child->string, w1);
    }
    skip_ws(s);
    if (t[s->pos] == ',') {
      s->pos++;
      continue;
    }
    if (t[s->pos] == '}' && !child->next) {
      s->pos++;
      return DX_OK;
    }
    return mismatch(s);
  }
}

static dx_status scan_array(scanner *s, cJSON *node, const char *path) {
  const char *t = s->d->text;
  s->pos++; /* '[' */
  skip_ws(s);
  if (t[s->pos] == ']') {
    s->pos++;
    return node->child ? mismatch(s) : DX_OK;
  }
  int k = 0;
  for (cJSON *child = node->child;; child = child->next, k++) {
    if (!child) return mismatch(s);
    char sub[512];
    snprintf(sub, sizeof sub, "%s[%d]", path, k);
    DX_CHECK(scan_value(s, child, sub));
    skip_ws(s);
    if (t[s->pos] == ',') {
      s->pos++;
      continue;
    }
    if (t[s->pos] == ']' && !child->next) {
      s->pos++;
      return DX_OK;
    }
    return mismatch(s);
  }
}

static dx_status scan_value(scanner *s, cJSON *node, const char *path) {
  skip_ws(s);
  if (s->pos >= s->d->len) return mismatch(s);
  if (!record(s->d, node, (long)s->pos, -1))
    return dx_error_set(s->err, DX_ERR_NOMEM, "%s: out of memory indexing positions", s->d->name);
  char c = s->d->text[s->pos];
  if (c == '{') {
    if (!cJSON_IsObject(node)) return mismatch(s);
    return scan_object(s, node, path);
  }
  if (c == '[') {
    if (!cJSON_IsArray(node)) return mismatch(s);
    return scan_array(s, node, path);
  }
  if (c == '"') {
    if (!cJSON_IsString(node)) return mismatch(s);
    skip_string(s);
    return DX_OK;
  }
  /* number or literal: runs to the next delimiter */
  while (s->pos < s->d->len && !strchr(",]} \t\r\n", s->d->text[s->pos])) s->pos++;
  return DX_OK;
}

/* ---- load / parse / destroy ----------------------------------------- */


/* Depth of open objects and arrays at offset off of text (strings skipped;
 * comments are already blanked by strip_comments), counting the bracket at
 * off itself when it opens one. */
static int nesting_at(const char *text, long off) {
  int depth = 0;
  bool in_str = false;
  for (long i = 0; i <= off && text[i]; i++) {
    char c = text[i];
    if (in_str) {
      if (c == '\\') i++;
      else if (c == '"') in_str = false;
    } else if (c == '"') {
      in_str = true;
    } else if (c == '{' || c == '[') {
      depth++;
    } else if (c == '}' || c == ']') {
      depth--;
    }
  }
  return depth;
}

/* cJSON_ParseWithLengthOpts (NUL required inside n), tried twice: cJSON
 * returns NULL both for a syntax error and for a failed allocation, and
 * a transient allocation failure reported as "invalid JSON near ..." (or,
 * for a --set value, read as a string) names a fault the file does not
 * have.  A syntax error fails the second time too; an allocation that fails
 * twice is still reported as a syntax error (cJSON does not say which). */
static cJSON *parse_text(const char *text, size_t n, const char **end) {
  cJSON *r = cJSON_ParseWithLengthOpts(text, n, end, 1);
  if (!r) r = cJSON_ParseWithLengthOpts(text, n, end, 1);
  return r;
}

static dx_status parse_owned(const char *name, char *text, size_t len, dx_json **out,
                             dx_error *err) {
  *out = NULL;
  dx_json *d = calloc(1, sizeof *d);
  if (!d) {
    free(text);
    return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", name);
  }
  d->name = strdup(name);
  d->text = text;
  d->len = len;
  if (!d->name) {
    dx_json_destroy(d);
    return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", name);
  }
  if (memchr(text, 0, len)) {
    long off = (long)((const char *)memchr(text, 0, len) - text);
    d->len = (size_t)off; /* positions are only meaningful up to the NUL */
    char w[600];
    where_off(d, off, -1, w, sizeof w);
    dx_json_destroy(d);
    return dx_error_set(err, DX_ERR_PARSE, "%s: NUL byte in the file (not a text file?)", w);
  }
  long bad = strip_comments(text, len);
  if (bad >= 0) {
    char w[600];
    where_off(d, bad, -1, w, sizeof w);
    dx_json_destroy(d);
    return dx_error_set(err, DX_ERR_PARSE, "%s: unterminated /* comment", w);
  }
  const char *end = NULL;
  /* The length includes the terminating NUL: with require_null_terminated,
   * cJSON looks for the NUL inside the given length. */
  d->root = parse_text(text, len + 1, &end);
  if (!d->root) {
    long off = end ? (long)(end - text) : 0;
    if (off < 0 || (size_t)off > len) off = (long)len;
    char w[600], near[32];
    where_off(d, off, -1, w, sizeof w);
    size_t k = 0;
    for (long i = off; (size_t)i < len && k < 20 && text[i] != '\n' && text[i] != '\r'; i++)
      near[k++] = text[i];
    near[k] = 0;
    int depth = nesting_at(text, off);
    dx_json_destroy(d);
    /* cJSON stops at its nesting limit with the position of the opening
     * bracket too many: say so, not "invalid JSON" */
    if (depth > CJSON_NESTING_LIMIT)
      return dx_error_set(err, DX_ERR_PARSE,
                          "%s: objects and arrays nested %d deep: at most %d levels are read", w,
                          depth, (int)CJSON_NESTING_LIMIT);
    if (k == 0)
      return dx_error_set(err, DX_ERR_PARSE, "%s: invalid JSON (unexpected end of %s)", w,
                          off >= (long)len ? "file" : "line");
    return dx_error_set(err, DX_ERR_PARSE, "%s: invalid JSON near '%s'", w, near);
  }
  scanner s = {.d = d, .pos = 0, .err = err};
  /* cJSON skips a UTF-8 byte order mark: so does the scanner */
  if (len >= 3 && !memcmp(text, "\xEF\xBB\xBF", 3)) s.pos = 3;
  dx_status st = scan_value(&s, d->root, "");
  if (st != DX_OK) {
    dx_json_destroy(d);
    return st;
  }
  *out = d;
  return DX_OK;
}

dx_status dx_json_parse(const char *name, const char *text, dx_json **out, dx_error *err) {
  assert(name && text && out);
  size_t len = strlen(text);
  char *copy = malloc(len + 1);
  if (!copy) return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", name);
  memcpy(copy, text, len + 1);
  return parse_owned(name, copy, len, out, err);
}

dx_status dx_json_load(const char *path, dx_json **out, dx_error *err) {
  assert(path && out);
  *out = NULL;
  FILE *f = fopen(path, "rb");
  if (!f) return dx_error_set(err, DX_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  size_t cap = 1 << 16, len = 0;
  char *buf = malloc(cap);
  if (!buf) {
    fclose(f);
    return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
  }
  for (;;) {
    if (len + 1 >= cap) {
      char *nb = realloc(buf, 2 * cap);
      if (!nb) {
        free(buf);
        fclose(f);
        return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
      }
      buf = nb;
      cap *= 2;
    }
    size_t got = fread(buf + len, 1, cap - 1 - len, f);
    len += got;
    if (got == 0) break;
  }
  if (ferror(f)) {
    int e = errno;
    free(buf);
    fclose(f);
    return dx_error_set(err, DX_ERR_IO, "%s: cannot read: %s", path, strerror(e));
  }
  fclose(f);
  buf[len] = 0;
  return parse_owned(path, buf, len, out, err);
}

void dx_json_destroy(dx_json *doc) {
  if (!doc) return;
  for (size_t i = 0; i < doc->cap; i++) free(doc->map[i].known);
  free(doc->map);
  for (int k = 0; k < doc->noverrides; k++) free(doc->overrides[k]);
  free(doc->overrides);
  cJSON_Delete(doc->root);
  free(doc->text);
  free(doc->name);
  free(doc);
}

cJSON *dx_json_root(dx_json *doc) { return doc ? doc->root : NULL; }

/* ---- cursors and getters -------------------------------------------- */

dx_jobj dx_json_top(dx_json *doc) {
  dx_jobj o = {.doc = doc, .node = doc ? doc->root : NULL};
  o.path[0] = 0;
  return o;
}

const char *dx_json_type_name(const cJSON *n) {
  if (cJSON_IsNull(n)) return "null";
  if (cJSON_IsBool(n)) return "a boolean";
  if (cJSON_IsNumber(n)) return "a number";
  if (cJSON_IsString(n)) return "a string";
  if (cJSON_IsArray(n)) return "an array";
  if (cJSON_IsObject(n)) return "an object";
  return "an invalid value";
}

/* A number as the user would write it: shortest of %.15g / %.17g that
 * reads back exactly, and nan / inf spelled out. */
static const char *fmt_num(double v, char *buf, size_t n) {
  if (isnan(v)) {
    snprintf(buf, n, "nan");
  } else if (isinf(v)) {
    snprintf(buf, n, v > 0 ? "inf" : "-inf");
  } else {
    snprintf(buf, n, "%.15g", v);
    if (strtod(buf, NULL) != v) snprintf(buf, n, "%.17g", v);
  }
  return buf;
}

/* "where: path.key: message", positioned at node `at` (or at the object
 * when the key is absent). */
static dx_status fail(dx_jobj *o, const cJSON *at, const char *key, dx_status st,
                      dx_error *err, const char *fmt, ...)
    __attribute__((format(printf, 6, 7)));
static dx_status fail(dx_jobj *o, const cJSON *at, const char *key, dx_status st,
                      dx_error *err, const char *fmt, ...) {
  char w[600], p[512], msg[DX_ERROR_MESSAGE_MAX];
  dx_json_where(o->doc, at ? at : o->node, w, sizeof w);
  if (key)
    join(p, sizeof p, o->path, key);
  else
    snprintf(p, sizeof p, "%s", o->path[0] ? o->path : "(top level)");
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return dx_error_set(err, st, "%s: %s: %s", w, p, msg);
}

/* Adds key to the list of keys asked of an object (for check_unknown).
 * Allocation failure only shortens that list: it is for messages. */
static void add_known(entry *e, const char *key) {
  size_t kl = strlen(key);
  if (e->known) {
    for (const char *s = e->known; (s = strstr(s, key)) != NULL; s += kl) {
      bool starts = s == e->known || (s[-1] == ' ' && s[-2] == ',');
      bool ends = s[kl] == 0 || s[kl] == ',';
      if (starts && ends) return;
    }
  }
  size_t ol = e->known ? strlen(e->known) : 0;
  char *nk = realloc(e->known, ol + kl + 3);
  if (!nk) return;
  if (ol)
    snprintf(nk + ol, kl + 3, ", %s", key);
  else
    memcpy(nk, key, kl + 1);
  e->known = nk;
}

/* Finds o.key: records the key as known and the member as read.  The cursor
 * must be an object or absent. */
static dx_status member(dx_jobj *o, const char *key, cJSON **out, dx_error *err) {
  assert(o && key && out);
  *out = NULL;
  if (!o->node) return DX_OK;
  if (!cJSON_IsObject(o->node))
    return fail(o, NULL, NULL, DX_ERR_SCENE, err, "expected an object, got %s",
                dx_json_type_name(o->node));
  entry *e = lookup(o->doc, o->node);
  if (!e) e = record(o->doc, o->node, -1, -1);
  if (e) add_known(e, key);
  cJSON *c = cJSON_GetObjectItemCaseSensitive(o->node, key);
  if (c) {
    entry *ce = lookup(o->doc, c);
    if (!ce) ce = record(o->doc, c, -1, -1);
    if (ce) ce->read = true;
  }
  *out = c;
  return DX_OK;
}

static dx_status missing(dx_jobj *o, const char *key, dx_error *err) {
  char w[600];
  dx_json_where(o->doc, o->node, w, sizeof w);
  return dx_error_set(err, DX_ERR_SCENE, "%s: %s: missing required key '%s'", w,
                      o->path[0] ? o->path : "(top level)", key);
}

static void sub_path(char *out, size_t n, const dx_jobj *parent, const char *key) {
  join(out, n, parent->path, key);
}

dx_status dx_json_object(dx_jobj *parent, const char *key, dx_jobj *out, dx_error *err) {
  cJSON *c;
  DX_CHECK(member(parent, key, &c, err));
  out->doc = parent->doc;
  out->node = NULL;
  sub_path(out->path, sizeof out->path, parent, key);
  if (!c) return DX_OK;
  if (!cJSON_IsObject(c))
    return fail(parent, c, key, DX_ERR_SCENE, err, "expected an object, got %s", dx_json_type_name(c));
  out->node = c;
  return DX_OK;
}

dx_status dx_json_array(dx_jobj *parent, const char *key, cJSON **arr, int *n, dx_error *err) {
  cJSON *c;
  *arr = NULL;
  *n = 0;
  DX_CHECK(member(parent, key, &c, err));
  if (!c) return DX_OK;
  if (!cJSON_IsArray(c))
    return fail(parent, c, key, DX_ERR_SCENE, err, "expected an array, got %s", dx_json_type_name(c));
  *arr = c;
  *n = cJSON_GetArraySize(c);
  return DX_OK;
}

dx_status dx_json_array_object(dx_jobj *parent, const char *key, cJSON *arr, int k,
                               dx_jobj *out, dx_error *err) {
  assert(arr && cJSON_IsArray(arr) && k >= 0);
  char base[512];
  sub_path(base, sizeof base, parent, key);
  out->doc = parent->doc;
  out->node = NULL;
  char idx[24];
  snprintf(idx, sizeof idx, "[%d]", k);
  join(out->path, sizeof out->path - sizeof idx, "", base);
  strcat(out->path, idx);
  cJSON *c = cJSON_GetArrayItem(arr, k);
  assert(c && "index within the array");
  if (!cJSON_IsObject(c)) {
    char w[600];
    dx_json_where(parent->doc, c, w, sizeof w);
    return dx_error_set(err, DX_ERR_SCENE, "%s: %s: expected an object, got %s", w, out->path,
                        dx_json_type_name(c));
  }
  out->node = c;
  return DX_OK;
}

/* "> 0 N/m", "in [0, 1)" ... ; empty when the range is the whole line. */
static void range_text(dx_range r, char *buf, size_t n) {
  char a[32], b[32];
  const char *u = r.unit ? r.unit : "";
  const char *sp = r.unit ? " " : "";
  bool lo = isfinite(r.lo), hi = isfinite(r.hi);
  if (lo && hi)
    snprintf(buf, n, "in %c%s, %s%c%s%s", r.lo_open ? '(' : '[', fmt_num(r.lo, a, sizeof a),
             fmt_num(r.hi, b, sizeof b), r.hi_open ? ')' : ']', sp, u);
  else if (lo)
    snprintf(buf, n, "%s %s%s%s", r.lo_open ? ">" : ">=", fmt_num(r.lo, a, sizeof a), sp, u);
  else if (hi)
    snprintf(buf, n, "%s %s%s%s", r.hi_open ? "<" : "<=", fmt_num(r.hi, b, sizeof b), sp, u);
  else
    snprintf(buf, n, "finite");
}

static bool in_range(double v, dx_range r) {
  if (isfinite(r.lo) && (r.lo_open ? !(v > r.lo) : !(v >= r.lo))) return false;
  if (isfinite(r.hi) && (r.hi_open ? !(v < r.hi) : !(v <= r.hi))) return false;
  return true;
}

/* Checks one number node against r. */
static dx_status check_number(dx_jobj *o, const cJSON *c, const char *key, dx_range r,
                              double *out, dx_error *err) {
  char rt[160], num[32];
  range_text(r, rt, sizeof rt);
  if (!cJSON_IsNumber(c))
    return fail(o, c, key, DX_ERR_SCENE, err, "expected a number (%s), got %s", rt,
                dx_json_type_name(c));
  double v = c->valuedouble;
  if (!isfinite(v))
    return fail(o, c, key, DX_ERR_SCENE, err, "must be finite, got %s", fmt_num(v, num, sizeof num));
  if (!in_range(v, r))
    return fail(o, c, key, DX_ERR_SCENE, err, "must be %s, got %s", rt, fmt_num(v, num, sizeof num));
  *out = v;
  return DX_OK;
}

dx_status dx_json_number(dx_jobj *o, const char *key, bool required, double def,
                         dx_range r, double *out, dx_error *err) {
  cJSON *c;
  DX_CHECK(member(o, key, &c, err));
  if (!c) {
    if (required) return missing(o, key, err);
    *out = def;
    return DX_OK;
  }
  return check_number(o, c, key, r, out, err);
}

dx_status dx_json_int(dx_jobj *o, const char *key, bool required, long def,
                      long lo, long hi, long *out, dx_error *err) {
  cJSON *c;
  DX_CHECK(member(o, key, &c, err));
  if (!c) {
    if (required) return missing(o, key, err);
    *out = def;
    return DX_OK;
  }
  char rt[96], num[32];
  if (hi == LONG_MAX)
    snprintf(rt, sizeof rt, "an integer >= %ld", lo);
  else
    snprintf(rt, sizeof rt, "an integer in [%ld, %ld]", lo, hi);
  if (!cJSON_IsNumber(c))
    return fail(o, c, key, DX_ERR_SCENE, err, "expected %s, got %s", rt, dx_json_type_name(c));
  double v = c->valuedouble;
  /* 2^53: beyond it a double no longer holds every integer exactly */
  if (!isfinite(v) || v != floor(v) || fabs(v) > 9007199254740992.0 || v < (double)lo ||
      v > (double)hi)
    return fail(o, c, key, DX_ERR_SCENE, err, "must be %s, got %s", rt, fmt_num(v, num, sizeof num));
  *out = (long)v;
  return DX_OK;
}

dx_status dx_json_bool(dx_jobj *o, const char *key, bool required, bool def,
                       bool *out, dx_error *err) {
  cJSON *c;
  DX_CHECK(member(o, key, &c, err));
  if (!c) {
    if (required) return missing(o, key, err);
    *out = def;
    return DX_OK;
  }
  if (!cJSON_IsBool(c))
    return fail(o, c, key, DX_ERR_SCENE, err, "expected true or false, got %s", dx_json_type_name(c));
  *out = cJSON_IsTrue(c);
  return DX_OK;
}

static void choices_text(const char *const *choices, char *buf, size_t n) {
  size_t used = 0;
  buf[0] = 0;
  for (int k = 0; choices[k] && used < n; k++) {
    int w = snprintf(buf + used, n - used, "%s\"%s\"", k ? ", " : "", choices[k]);
    if (w < 0) break;
    used += (size_t)w;
  }
}

dx_status dx_json_enum(dx_jobj *o, const char *key, bool required, int def,
                       const char *const *choices, int *out, dx_error *err) {
  assert(choices && choices[0]);
  cJSON *c;
  DX_CHECK(member(o, key, &c, err));
  if (!c) {
    if (required) return missing(o, key, err);
    *out = def;
    return DX_OK;
  }
  char list[512];
  choices_text(choices, list, sizeof list);
  if (!cJSON_IsString(c))
    return fail(o, c, key, DX_ERR_SCENE, err, "expected one of %s, got %s", list, dx_json_type_name(c));
  for (int k = 0; choices[k]; k++) {
    if (!strcmp(choices[k], c->valuestring)) {
      *out = k;
      return DX_OK;
    }
  }
  return fail(o, c, key, DX_ERR_SCENE, err, "must be one of %s, got \"%s\"", list, c->valuestring);
}

dx_status dx_json_string(dx_jobj *o, const char *key, bool required, const char *def,
                         const char **out, dx_error *err) {
  cJSON *c;
  DX_CHECK(member(o, key, &c, err));
  if (!c) {
    if (required) return missing(o, key, err);
    *out = def;
    return DX_OK;
  }
  if (!cJSON_IsString(c))
    return fail(o, c, key, DX_ERR_SCENE, err, "expected a string, got %s", dx_json_type_name(c));
  *out = c->valuestring;
  return DX_OK;
}

dx_status dx_json_vec(dx_jobj *o, const char *key, bool required, const double *def,
                      int n, double *out, dx_error *err) {
  assert(n > 0);
  cJSON *c;
  DX_CHECK(member(o, key, &c, err));
  if (!c) {
    if (required) return missing(o, key, err);
    assert(def);
    memcpy(out, def, (size_t)n * sizeof *out);
    return DX_OK;
  }
  if (!cJSON_IsArray(c))
    return fail(o, c, key, DX_ERR_SCENE, err, "expected an array of %d numbers, got %s", n,
                dx_json_type_name(c));
  int m = cJSON_GetArraySize(c);
  if (m != n)
    return fail(o, c, key, DX_ERR_SCENE, err, "expected an array of %d numbers, got %d element%s",
                n, m, m == 1 ? "" : "s");
  dx_range any = {-INFINITY, INFINITY, false, false, NULL};
  int k = 0;
  for (cJSON *e = c->child; e; e = e->next, k++) {
    char ek[300];
    snprintf(ek, sizeof ek, "%s[%d]", key, k);
    DX_CHECK(check_number(o, e, ek, any, &out[k], err));
  }
  return DX_OK;
}

dx_status dx_json_check_unknown(dx_jobj *o, dx_error *err) {
  if (!o->node || !cJSON_IsObject(o->node)) return DX_OK;
  const entry *oe = lookup(o->doc, o->node);
  for (const cJSON *c = o->node->child; c; c = c->next) {
    const entry *e = lookup(o->doc, c);
    if (e && e->read) continue;
    char w[600];
    where_key(o->doc, c, w, sizeof w);
    return dx_error_set(err, DX_ERR_SCENE, "%s: unknown key '%s' in %s (known: %s)", w,
                        c->string, o->path[0] ? o->path : "the top level",
                        oe && oe->known ? oe->known : "none");
  }
  return DX_OK;
}

/* ---- overrides ------------------------------------------------------ */

typedef struct step {
  char key[128];        /* member name, or "" for an index */
  long index;
} step;

/* Splits "a.b[2].c" into steps. */
static dx_status parse_path(const char *s, size_t n, step *steps, int max, int *nsteps,
                            const char *assignment, dx_error *err) {
  int ns = 0;
  size_t i = 0;
  bool need_key = true;
  while (i < n) {
    if (ns == max)
      return dx_error_set(err, DX_ERR_PARSE, "--set '%s': key path too deep", assignment);
    if (s[i] == '[') {
      char *end;
      errno = 0;
      long idx = strtol(s + i + 1, &end, 10);
      if (end == s + i + 1 || (size_t)(end - s) >= n || *end != ']' || idx < 0 || errno)
        return dx_error_set(err, DX_ERR_PARSE,
                            "--set '%s': bad index at character %zu (expected [n] with n >= 0)",
                            assignment, i + 1);
      if (ns == 0)
        return dx_error_set(err, DX_ERR_PARSE, "--set '%s': the path must start with a key",
                            assignment);
      steps[ns].key[0] = 0;
      steps[ns].index = idx;
      ns++;
      i = (size_t)(end - s) + 1;
      need_key = false;
    } else if (s[i] == '.' && !need_key) {
      i++;
      need_key = true;
      if (i == n)
        return dx_error_set(err, DX_ERR_PARSE, "--set '%s': empty key after '.'", assignment);
    } else {
      if (!need_key)
        return dx_error_set(err, DX_ERR_PARSE,
                            "--set '%s': expected '.' or '[' at character %zu", assignment, i + 1);
      size_t j = i;
      while (j < n && s[j] != '.' && s[j] != '[' && s[j] != ']') j++;
      if (j == i || j - i >= sizeof steps[ns].key)
        return dx_error_set(err, DX_ERR_PARSE, "--set '%s': empty or too long key at character %zu",
                            assignment, i + 1);
      memcpy(steps[ns].key, s + i, j - i);
      steps[ns].key[j - i] = 0;
      steps[ns].index = -1;
      ns++;
      i = j;
      need_key = false;
    }
  }
  if (ns == 0)
    return dx_error_set(err, DX_ERR_PARSE, "--set '%s': expected key.path=value", assignment);
  *nsteps = ns;
  return DX_OK;
}

/* Marker strings standing for the non-JSON words nan, inf, -inf while the
 * value is parsed; replaced by number nodes afterwards. */
static const char *const MARK[3] = {"\x01nan", "\x01inf", "\x01-inf"};

/* Length of a nan / inf / infinity word (with sign) at t, 0 if none; *kind
 * gets the MARK index. */
static size_t special_word(const char *t, int *kind) {
  bool neg = *t == '-';
  const char *w = t + (*t == '-' || *t == '+');
  size_t n = 0;
  if (!strncasecmp(w, "nan", 3)) {
    n = 3;
    *kind = 0;
  } else if (!strncasecmp(w, "infinity", 8)) {
    n = 8;
    *kind = neg ? 2 : 1;
  } else if (!strncasecmp(w, "inf", 3)) {
    n = 3;
    *kind = neg ? 2 : 1;
  } else {
    return 0;
  }
  char after = w[n];
  if (after && !strchr(",]} \t", after)) return 0; /* "info" is a word, not inf */
  return (size_t)(w - t) + n;
}

/* Replaces marker strings in the tree by NaN / inf numbers. */
static void unmark(cJSON *node) {
  if (cJSON_IsString(node) && node->valuestring[0] == '\x01') {
    for (int k = 0; k < 3; k++) {
      if (strcmp(node->valuestring, MARK[k]) != 0) continue;
      cJSON_free(node->valuestring);
      node->valuestring = NULL;
      node->type = cJSON_Number;
      node->valuedouble = k == 0 ? NAN : k == 1 ? INFINITY : -INFINITY;
      node->valueint = 0;
      return;
    }
  }
  for (cJSON *c = node->child; c; c = c->next) unmark(c);
}

/* The value of an assignment: JSON if it parses (nan and inf allowed as
 * numbers anywhere in it, so that the getters reject them by name), any
 * other bare word as a string. */
static cJSON *parse_override_value(const char *v) {
  while (*v == ' ' || *v == '\t') v++;
  size_t n = strlen(v);
  while (n && (v[n - 1] == ' ' || v[n - 1] == '\t')) n--;
  /* each word of at least 3 characters becomes a marker of at most 7 */
  char *t = malloc(3 * n + 8);
  if (!t) return NULL;
  size_t o = 0;
  bool in_str = false;
  for (size_t i = 0; i < n;) {
    int kind;
    size_t w;
    bool at_word_start = i == 0 || strchr("[,: \t", v[i - 1]);
    if (in_str) {
      if (v[i] == '\\' && i + 1 < n) t[o++] = v[i++];
      else if (v[i] == '"') in_str = false;
      t[o++] = v[i++];
    } else if (v[i] == '"') {
      in_str = true;
      t[o++] = v[i++];
    } else if (at_word_start && (w = special_word(v + i, &kind)) > 0 && i + w <= n) {
      o += (size_t)sprintf(t + o, "\"%s\"", MARK[kind]);
      i += w;
    } else {
      t[o++] = v[i++];
    }
  }
  t[o] = 0;
  cJSON *r = o ? parse_text(t, o + 1, NULL) : NULL;
  if (r) {
    unmark(r);
  } else {
    memcpy(t, v, n);
    t[n] = 0;
    r = cJSON_CreateString(t);
  }
  free(t);
  return r;
}

dx_status dx_json_override(dx_json *doc, const char *assignment, dx_error *err) {
  assert(doc && assignment);
  const char *eq = strchr(assignment, '=');
  if (!eq || eq == assignment)
    return dx_error_set(err, DX_ERR_PARSE, "--set '%s': expected key.path=value", assignment);
  step steps[32];
  int ns = 0;
  /* spaces around the path are not part of it: "kn = 5" sets kn */
  const char *ps = assignment, *pe = eq;
  while (ps < pe && (*ps == ' ' || *ps == '\t')) ps++;
  while (pe > ps && (pe[-1] == ' ' || pe[-1] == '\t')) pe--;
  DX_CHECK(parse_path(ps, (size_t)(pe - ps), steps, 32, &ns, assignment, err));

  char **no = realloc(doc->overrides, (size_t)(doc->noverrides + 1) * sizeof *no);
  if (!no) return dx_error_set(err, DX_ERR_NOMEM, "--set '%s': out of memory", assignment);
  doc->overrides = no;
  if (!(no[doc->noverrides] = strdup(assignment)))
    return dx_error_set(err, DX_ERR_NOMEM, "--set '%s': out of memory", assignment);
  int origin = doc->noverrides++;

  cJSON *v = parse_override_value(eq + 1);
  if (!v) return dx_error_set(err, DX_ERR_NOMEM, "--set '%s': out of memory", assignment);

  cJSON *cur = doc->root;
  char walked[512] = "";
  for (int k = 0; k < ns; k++) {
    bool last = k == ns - 1;
    const char *what = walked[0] ? walked : "the top level";
    if (steps[k].key[0]) {
      if (!cJSON_IsObject(cur)) {
        cJSON_Delete(v);
        return dx_error_set(err, DX_ERR_SCENE, "--set '%s': %s is %s, not an object", assignment,
                            what, dx_json_type_name(cur));
      }
      cJSON *child = cJSON_GetObjectItemCaseSensitive(cur, steps[k].key);
      if (last) {
        bool ok = child ? cJSON_ReplaceItemInObjectCaseSensitive(cur, steps[k].key, v)
                        : cJSON_AddItemToObject(cur, steps[k].key, v);
        /* cJSON's replace puts v in the tree even when copying the key
         * failed: an item without a name, which every later lookup in this
         * object stops at (cJSON's get_object_item ends on a NULL name), so
         * the next --set or the scene reader would see the wrong value */
        if (ok && !v->string) {
          cJSON_Delete(cJSON_DetachItemViaPointer(cur, v));
          return dx_error_set(err, DX_ERR_NOMEM, "--set '%s': out of memory", assignment);
        }
        if (!ok || !record_tree(doc, v, origin)) {
          if (!ok) cJSON_Delete(v);
          return dx_error_set(err, DX_ERR_NOMEM, "--set '%s': out of memory", assignment);
        }
        return DX_OK;
      }
      if (!child) {
        child = cJSON_CreateObject();
        if (!child || !cJSON_AddItemToObject(cur, steps[k].key, child) ||
            !record(doc, child, -1, origin)) {
          cJSON_Delete(v);
          return dx_error_set(err, DX_ERR_NOMEM, "--set '%s': out of memory", assignment);
        }
      }
      char tmp[sizeof walked];
      join(tmp, sizeof tmp, walked, steps[k].key);
      memcpy(walked, tmp, sizeof walked);
      cur = child;
    } else {
      if (!cJSON_IsArray(cur)) {
        cJSON_Delete(v);
        return dx_error_set(err, DX_ERR_SCENE, "--set '%s': %s is %s, not an array", assignment,
                            what, dx_json_type_name(cur));
      }
      int size = cJSON_GetArraySize(cur);
      if (steps[k].index >= size) {
        cJSON_Delete(v);
        return dx_error_set(err, DX_ERR_SCENE,
                            "--set '%s': index %ld out of range: %s has %d element%s", assignment,
                            steps[k].index, what, size, size == 1 ? "" : "s");
      }
      if (last) {
        if (!cJSON_ReplaceItemInArray(cur, (int)steps[k].index, v)) {
          cJSON_Delete(v);
          return dx_error_set(err, DX_ERR_INTERNAL, "--set '%s': replace failed", assignment);
        }
        if (!record_tree(doc, v, origin))
          return dx_error_set(err, DX_ERR_NOMEM, "--set '%s': out of memory", assignment);
        return DX_OK;
      }
      size_t wl = strlen(walked);
      snprintf(walked + wl, sizeof walked - wl, "[%ld]", steps[k].index);
      cur = cJSON_GetArrayItem(cur, (int)steps[k].index);
    }
  }
  cJSON_Delete(v);
  return dx_error_set(err, DX_ERR_INTERNAL, "--set '%s': empty path", assignment);
}

dx_status dx_json_fail(dx_json *doc, const cJSON *node, dx_status st, dx_error *err,
                       const char *fmt, ...) {
  char w[700], msg[DX_ERROR_MESSAGE_MAX];
  dx_json_where(doc, node, w, sizeof w);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return dx_error_set(err, st, "%s: %s", w, msg);
}

