/* The walk over the key tables of engine/input/scene_keys.h: one generic
 * read and one generic write per kind.  The reads go through the validated
 * getters of engine/input/json.c, so messages, defaults and the unknown-key
 * bookkeeping are theirs; the writes give the resolved scene's cJSON tree,
 * which run.json records and the checkpoint scene hash is taken over
 * (engine/sim/checkpoint.c), so a write must stay what it was: the same
 * keys, in the same order, as the same JSON types. */
#include "engine/input/scene_keys.h"

#include <assert.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "base/error.h"

static void *field(void *base, const dx_scene_key *k) { return (char *)base + k->offset; }
static const void *cfield(const void *base, const dx_scene_key *k) {
  return (const char *)base + k->offset;
}

/* Integer fields are int, int64_t, uint32_t, uint64_t or an enum: copied
 * through a signed integer of the same width.  The unsigned ones hold
 * values in [0, 2^53] (their rows' ranges), where both read the same. */
static void put_int(void *p, size_t size, long v) {
  if (size == sizeof(int32_t)) {
    int32_t x = (int32_t)v;
    memcpy(p, &x, sizeof x);
  } else {
    assert(size == sizeof(int64_t));
    int64_t x = v;
    memcpy(p, &x, sizeof x);
  }
}

long dx_scene_key_get_int(const dx_scene_key *k, const void *base) {
  const void *p = cfield(base, k);
  if (k->size == sizeof(int32_t)) {
    int32_t x;
    memcpy(&x, p, sizeof x);
    return x;
  }
  assert(k->size == sizeof(int64_t));
  int64_t x;
  memcpy(&x, p, sizeof x);
  return (long)x;
}

void *dx_scene_key_element(const dx_scene_key *k, void *base, int i) {
  assert(k->kind == DX_KEY_LIST && i >= 0);
  return (char *)base + k->offset + (size_t)i * k->size;
}

int dx_scene_key_count(const dx_scene_key *k, const void *base) {
  assert(k->kind == DX_KEY_LIST);
  int n;
  memcpy(&n, (const char *)base + k->count_offset, sizeof n);
  return n;
}

dx_status dx_scene_key_read(dx_jobj *o, const dx_scene_key *k, dx_scene *sc, void *base,
                            dx_error *err) {
  void *p = field(base, k);
  switch (k->kind) {
  case DX_KEY_DOUBLE: {
    dx_range r = {k->lo, k->hi, k->lo_open, k->hi_open, k->unit};
    assert(k->size == sizeof(double));
    return dx_json_number(o, k->name, k->required, k->def, r, p, err);
  }
  case DX_KEY_INT: {
    long v;
    /* LONG_MAX is how dx_json_int is told "no upper bound" */
    long hi = isinf(k->hi) ? LONG_MAX : (long)k->hi;
    DX_CHECK(dx_json_int(o, k->name, k->required, (long)k->def, (long)k->lo, hi, &v, err));
    put_int(p, k->size, v);
    return DX_OK;
  }
  case DX_KEY_BOOL:
    assert(k->size == sizeof(bool));
    return dx_json_bool(o, k->name, k->required, k->def != 0, p, err);
  case DX_KEY_ENUM: {
    int v;
    DX_CHECK(dx_json_enum(o, k->name, k->required, (int)k->def, k->choices, &v, err));
    put_int(p, k->size, v);
    return DX_OK;
  }
  case DX_KEY_STRING: {
    const char *s;
    DX_CHECK(dx_json_string(o, k->name, k->required, k->def_str ? k->def_str : "", &s, err));
    const cJSON *at = o->node ? cJSON_GetObjectItemCaseSensitive(o->node, k->name) : NULL;
    if (strlen(s) >= k->size)
      return dx_json_fail(o->doc, at, DX_ERR_SCENE, err, "%s%s%s: longer than %zu characters",
                          o->path, o->path[0] ? "." : "", k->name, k->size - 1);
    snprintf(p, k->size, "%s", s);
    return DX_OK;
  }
  case DX_KEY_VEC:
    return dx_json_vec(o, k->name, k->required, k->def_vec, (int)(k->size / sizeof(double)), p,
                       err);
  case DX_KEY_OBJECT: {
    dx_jobj sub;
    DX_CHECK(dx_json_object(o, k->name, &sub, err));
    return dx_scene_table_read(&sub, k->sub, sc, base, err);
  }
  case DX_KEY_LIST:
  case DX_KEY_CUSTOM:
    break;
  }
  assert(!"a LIST or CUSTOM row has a read hook");
  return dx_error_set(err, DX_ERR_INTERNAL, "scene key '%s' has no read hook", k->name);
}

dx_status dx_scene_table_read(dx_jobj *o, const dx_scene_table *t, dx_scene *sc, void *base,
                              dx_error *err) {
  for (int i = 0; i < t->n; i++) {
    const dx_scene_key *k = &t->keys[i];
    DX_CHECK(k->read ? k->read(o, k, sc, base, err) : dx_scene_key_read(o, k, sc, base, err));
  }
  return dx_json_check_unknown(o, err);
}

bool dx_json_add(cJSON *o, const char *name, cJSON *item) {
  if (!item) return false;
  if (o && cJSON_AddItemToObject(o, name, item)) return true;
  cJSON_Delete(item);
  return false;
}

cJSON *dx_json_vec_new(const double *v, int n) {
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; a && i < n; i++)
    if (!cJSON_AddItemToArray(a, cJSON_CreateNumber(v[i]))) {
      cJSON_Delete(a);
      return NULL;
    }
  return a;
}

bool dx_scene_key_write(cJSON *o, const dx_scene_key *k, const dx_scene *sc, const void *base) {
  const void *p = cfield(base, k);
  switch (k->kind) {
  case DX_KEY_DOUBLE:
    return dx_json_add(o, k->name, cJSON_CreateNumber(*(const double *)p));
  case DX_KEY_INT:
    return dx_json_add(o, k->name, cJSON_CreateNumber((double)dx_scene_key_get_int(k, base)));
  case DX_KEY_BOOL:
    return dx_json_add(o, k->name, cJSON_CreateBool(*(const bool *)p));
  case DX_KEY_ENUM:
    return dx_json_add(o, k->name, cJSON_CreateString(k->choices[dx_scene_key_get_int(k, base)]));
  case DX_KEY_STRING:
    return dx_json_add(o, k->name, cJSON_CreateString(p));
  case DX_KEY_VEC:
    return dx_json_add(o, k->name, dx_json_vec_new(p, (int)(k->size / sizeof(double))));
  case DX_KEY_OBJECT: {
    cJSON *sub = cJSON_CreateObject();
    return dx_json_add(o, k->name, sub) && dx_scene_table_write(sub, k->sub, sc, base);
  }
  case DX_KEY_LIST: {
    cJSON *arr = cJSON_CreateArray();
    if (!dx_json_add(o, k->name, arr)) return false;
    for (int i = 0; i < dx_scene_key_count(k, base); i++) {
      cJSON *e = cJSON_CreateObject();
      if (!cJSON_AddItemToArray(arr, e) ||
          !dx_scene_table_write(e, k->sub, sc, dx_scene_key_element(k, (void *)base, i)))
        return false;
    }
    return true;
  }
  case DX_KEY_CUSTOM:
    break;
  }
  assert(!"a CUSTOM row has a write hook");
  return false;
}

bool dx_scene_table_write(cJSON *o, const dx_scene_table *t, const dx_scene *sc,
                          const void *base) {
  if (!o) return false;
  for (int i = 0; i < t->n; i++) {
    const dx_scene_key *k = &t->keys[t->json_order ? t->json_order[i] : i];
    if (!(k->write ? k->write(o, k, sc, base) : dx_scene_key_write(o, k, sc, base))) return false;
  }
  return true;
}
