/* The scene's keys as data: one row per key.
 *
 * Every key of a fixed-layout part of the scene (the top-level scalars,
 * time, contact, initial_overlap, materials[k], servos[k], shear_box,
 * generator, breakage, xfem, output) is one row of a table in
 * engine/input/scene.c: its JSON name, kind, the struct field it fills
 * (offsetof/sizeof), default, range, unit and meaning.  The reader and the
 * writer of the resolved scene both walk these rows (scene_keys.c), so a key
 * is spelled, bounded and defaulted in one place, and the unknown-key check
 * (dx_json_check_unknown) knows exactly the keys the walk asked for.
 *
 * What has no fixed layout - the particles and walls (polygons, segments),
 * the gradation curve, material references by index or name, names and
 * folders with rules of their own, rules between keys - is hand-written in
 * hooks a row points to; the row still names the key, so the hooks take the
 * name from it. */
#ifndef DX_ENGINE_SCENE_KEYS_H
#define DX_ENGINE_SCENE_KEYS_H

#include <stdbool.h>
#include <stddef.h>

#include <cjson/cJSON.h>

#include "engine/input/json.h"
#include "engine/input/scene.h"

typedef enum dx_scene_key_kind {
  DX_KEY_DOUBLE, /* double in [lo, hi] (lo_open/hi_open: strict), finite */
  DX_KEY_INT,    /* an integer field of size 4 or 8 bytes, in [lo, hi]; hi = INFINITY: no
                    upper bound (dx_json_int still refuses beyond 2^53) */
  DX_KEY_BOOL,   /* bool; def 0 or 1 */
  DX_KEY_ENUM,   /* a 4-byte field holding an index into choices; def is an index */
  DX_KEY_STRING, /* char[size] */
  DX_KEY_VEC,    /* double[size / sizeof(double)], each finite */
  DX_KEY_OBJECT, /* a JSON object whose keys are the table `sub` (offsets from the same base) */
  DX_KEY_LIST,   /* a JSON array of objects whose keys are `sub`: the struct array at offset,
                    size bytes an element, count_offset its int count; a read hook does the
                    array's own rules */
  DX_KEY_CUSTOM  /* irregular: the hooks do all */
} dx_scene_key_kind;

typedef struct dx_scene_key dx_scene_key;
typedef struct dx_scene_table dx_scene_table;

/* Reads key k of object o into the struct at base (sc: the scene read so
 * far, for rules that depend on earlier keys). */
typedef dx_status (*dx_scene_key_read_fn)(dx_jobj *o, const dx_scene_key *k, dx_scene *sc,
                                          void *base, dx_error *err);
/* Adds key k of the struct at base to the cJSON object o; false when an
 * allocation failed (o then lacks the key). */
typedef bool (*dx_scene_key_write_fn)(cJSON *o, const dx_scene_key *k, const dx_scene *sc,
                                      const void *base);

struct dx_scene_key {
  const char *name;          /* the JSON key */
  dx_scene_key_kind kind;
  size_t offset, size;       /* the field, from the table's base struct (LIST: the elements) */
  size_t count_offset;       /* LIST: the int number of elements */
  bool required;             /* absent is an error (no default) */
  double def;                /* DOUBLE, INT (exact below 2^53), BOOL, ENUM (index) */
  const double *def_vec;     /* VEC */
  const char *def_str;       /* STRING; NULL: "" (or the read hook computes it) */
  double lo, hi;             /* DOUBLE, INT (ignored by the other kinds) */
  bool lo_open, hi_open;     /* DOUBLE only: strict bounds */
  const char *unit;          /* in messages ("N/m"); NULL: none */
  const char *const *choices;/* ENUM, NULL-terminated */
  const dx_scene_table *sub; /* OBJECT, LIST */
  dx_scene_key_read_fn read; /* NULL: the generic read of the kind */
  dx_scene_key_write_fn write; /* NULL: the generic write of the kind */
  const char *doc;           /* meaning (docs/scene-format.md says more); with a hook, the rule */
};

struct dx_scene_table {
  const char *what;          /* the object described: "time", "materials[k]", "" (top level) */
  const dx_scene_key *keys;
  int n;
  const int *json_order;     /* the resolved JSON's key order (row indices); NULL: row order */
};

/* The top-level table (engine/input/scene.c); OBJECT and LIST rows lead to
 * the others. */
const dx_scene_table *dx_scene_keys(void);

/* Every row of t in order (its hook or the generic read), then the
 * unknown-key check of o. */
dx_status dx_scene_table_read(dx_jobj *o, const dx_scene_table *t, dx_scene *sc, void *base,
                              dx_error *err);
/* The generic read of one row by its kind, ignoring k->read (a hook may call
 * it with a changed copy of its row: a default or bound from an earlier key). */
dx_status dx_scene_key_read(dx_jobj *o, const dx_scene_key *k, dx_scene *sc, void *base,
                            dx_error *err);
/* Every row of t in json_order (its hook or the generic write); false when
 * an allocation failed: the tree then lacks items, and a resolved scene
 * missing keys would hash and print as another scene, so the caller fails. */
bool dx_scene_table_write(cJSON *o, const dx_scene_table *t, const dx_scene *sc,
                          const void *base);
/* The generic write of one row by its kind, ignoring k->write. */
bool dx_scene_key_write(cJSON *o, const dx_scene_key *k, const dx_scene *sc, const void *base);
/* Adds item (NULL: a failed allocation) to o under name, freeing it when
 * the add fails; false then. */
bool dx_json_add(cJSON *o, const char *name, cJSON *item);
/* [v0, .., v(n-1)] or NULL when out of memory. */
cJSON *dx_json_vec_new(const double *v, int n);

/* The value of an INT or ENUM row's field (stored 4 or 8 bytes wide). */
long dx_scene_key_get_int(const dx_scene_key *k, const void *base);
/* A LIST row's element i (the base of its `sub` table) and count. */
void *dx_scene_key_element(const dx_scene_key *k, void *base, int i);
int dx_scene_key_count(const dx_scene_key *k, const void *base);

#endif
