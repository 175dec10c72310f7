/* JSON documents with comments, and typed, validated access to them.
 *
 * cJSON_Parse refuses comments and cJSON_Minify strips them but shifts every
 * position, so dx_json_load strips comments itself, replacing each comment
 * character by a space (newlines kept): positions in the stripped text are
 * positions in the file, and every error names file:line:column.
 *
 * Every getter checks type and range and reports the full key path
 * ("materials[1].kn"), so error messages read like
 *   scene.json:12:9: materials[1].kn: must be > 0 (N/m), got -5
 * Getters mark the keys they read; dx_json_check_unknown then rejects any key
 * of an object that no getter asked for (typos never pass silently). */
#ifndef DX_ENGINE_JSON_H
#define DX_ENGINE_JSON_H

#include <stdbool.h>
#include <stddef.h>

#include <cjson/cJSON.h>

#include "dexfem/dexfem.h"

typedef struct dx_json dx_json;   /* a loaded document */

/* Reads, strips comments, parses.  Parse errors name line and column. */
dx_status dx_json_load(const char *path, dx_json **out, dx_error *err);
/* Same from a string in memory; `name` stands for the file in messages. */
dx_status dx_json_parse(const char *name, const char *text, dx_json **out, dx_error *err);
void dx_json_destroy(dx_json *doc);
cJSON *dx_json_root(dx_json *doc);

/* Applies "a.b[2].c=value" (value is JSON: 3, 1e7, true, "text", [..], {..};
 * a bare word that is not JSON is taken as a string).  Creates missing object
 * keys; an index must exist. */
dx_status dx_json_override(dx_json *doc, const char *assignment, dx_error *err);

/* A cursor: the object being read and its key path, for messages. */
typedef struct dx_jobj {
  dx_json *doc;
  cJSON *node;          /* an object (or NULL when the key was absent) */
  char path[256];       /* "" for the root, else "materials[1]" */
} dx_jobj;

dx_jobj dx_json_top(dx_json *doc);
/* Child object; absent -> node NULL (getters on it return defaults);
 * present but not an object -> error. */
dx_status dx_json_object(dx_jobj *parent, const char *key, dx_jobj *out, dx_error *err);
/* Child array: *n = length (0 when absent). */
dx_status dx_json_array(dx_jobj *parent, const char *key, cJSON **arr, int *n, dx_error *err);
/* Element k of an array as an object cursor (path "key[k]"). */
dx_status dx_json_array_object(dx_jobj *parent, const char *key, cJSON *arr, int k,
                               dx_jobj *out, dx_error *err);

/* Range rules for numbers. */
typedef struct dx_range {
  double lo, hi;        /* bounds; use -INFINITY / INFINITY when open */
  bool lo_open, hi_open;/* true: strict inequality */
  const char *unit;     /* for messages, e.g. "N/m" (may be NULL) */
} dx_range;

/* Each getter: absent and required -> error "missing required key";
 * absent and optional -> *out = def; wrong type, NaN/inf, out of range ->
 * error naming the key, the rule and the value. */
dx_status dx_json_number(dx_jobj *o, const char *key, bool required, double def,
                         dx_range r, double *out, dx_error *err);
dx_status dx_json_int(dx_jobj *o, const char *key, bool required, long def,
                      long lo, long hi, long *out, dx_error *err);
dx_status dx_json_bool(dx_jobj *o, const char *key, bool required, bool def,
                       bool *out, dx_error *err);
/* One of `choices` (NULL-terminated); *out = index into choices. */
dx_status dx_json_enum(dx_jobj *o, const char *key, bool required, int def,
                       const char *const *choices, int *out, dx_error *err);
/* A string; *out points into the document (valid until destroy). */
dx_status dx_json_string(dx_jobj *o, const char *key, bool required, const char *def,
                         const char **out, dx_error *err);
/* A fixed-length array of numbers, e.g. [x, y]. */
dx_status dx_json_vec(dx_jobj *o, const char *key, bool required, const double *def,
                      int n, double *out, dx_error *err);

/* Error if o has a key no getter read: "unknown key 'kn_' in materials[0]
 * (known: density, kn, ks, ...)". */
dx_status dx_json_check_unknown(dx_jobj *o, dx_error *err);

/* Records status st with "file:line:col: message" positioned at node. */
dx_status dx_json_fail(dx_json *doc, const cJSON *node, dx_status st, dx_error *err,
                       const char *fmt, ...) __attribute__((format(printf, 5, 6)));

/* The JSON type of a node for messages: "a number", "an array", "null"... */
const char *dx_json_type_name(const cJSON *n);

/* "file:line:col" of a node (for messages about values checked later). */
void dx_json_where(dx_json *doc, const cJSON *node, char *buf, size_t n);

#endif
