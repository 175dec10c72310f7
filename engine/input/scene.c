/* The scene loader: JSON (engine/input/json.c) -> validated struct dx_scene.
 *
 * The keys are data: the tables at the end of this file give, for every
 * key, its kind, field, default, range, unit and meaning, and both the
 * reader and the writer of the resolved scene walk them
 * (engine/input/scene_keys.c).  Every key is read through a getter that
 * checks its type and range, every object is then checked for unknown keys
 * (the keys its table asked for), and every polygon goes through
 * dx_polygon_check.  The order: overrides first (so --set values get the
 * same checks), then the rows in table order, then the cross-section rules
 * ("no particles").  Hand-written, because they have no fixed layout: the
 * particles and walls (polygons, segments, motions), the gradation curve,
 * material references, the name and folder rules, and the rules between
 * keys; each is a hook named by its row.  The resolved scene - every
 * default filled in, polygons normalized to CCW, segments turned into
 * rectangles - is rebuilt as a cJSON tree from the struct, so what run.json
 * records is exactly what the engine got.  docs/scene-format.md is the
 * reference for every key. */
#include <assert.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/input/json.h"
#include "engine/geom/polygon_check.h"
#include "engine/input/gen_files.h"
#include "engine/input/scene.h"
#include "engine/input/scene_keys.h"

#define INF INFINITY

/* "where: path: message" positioned at node. */
#define node_fail dx_json_fail

static void copy_name(char *dst, size_t n, const char *src) {
  snprintf(dst, n, "%s", src);
}

/* The one material of a scene without "materials". */
static const char default_material[] = "rock";
static const char *const wall_motions[] = {"fixed", "velocity", "servo", NULL};

/* The bodies are particles first, then walls. */
static int nparticles(const dx_scene *sc) {
  int n = 0;
  while (n < sc->nbodies && !sc->bodies[n].kinematic) n++;
  return n;
}

/* ---- pieces shared by several sections ------------------------------ */

/* A material given as an index or by name, under `key`. */
static dx_status material_ref(dx_jobj *o, const dx_scene *sc, const char *key, int *out,
                              dx_error *err) {
  const cJSON *c = o->node ? cJSON_GetObjectItemCaseSensitive(o->node, key) : NULL;
  if (c && cJSON_IsString(c)) {
    const char *name;
    DX_CHECK(dx_json_string(o, key, false, "", &name, err));
    for (int k = 0; k < sc->nmaterials; k++)
      if (!strcmp(sc->materials[k].name, name)) {
        *out = k;
        return DX_OK;
      }
    char list[DX_MAX_MATERIALS * 34] = "";
    for (int k = 0; k < sc->nmaterials; k++) {
      strcat(list, k ? ", " : "");
      strcat(list, sc->materials[k].name);
    }
    return node_fail(o->doc, c, DX_ERR_SCENE, err, "%s.%s: no material named '%s' (materials: %s)",
                     o->path, key, name, list);
  }
  if (c && !cJSON_IsNumber(c))
    return node_fail(o->doc, c, DX_ERR_SCENE, err,
                     "%s.%s: expected a material index or name, got %s", o->path, key,
                     dx_json_type_name(c));
  long m;
  DX_CHECK(dx_json_int(o, key, false, 0, 0, sc->nmaterials - 1, &m, err));
  *out = (int)m;
  return DX_OK;
}

/* "vertices": [[x, y], ...] -> a checked CCW polygon. */
static dx_status read_vertices(dx_jobj *o, dx_scene_body *b, dx_error *err) {
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(o, "vertices", &arr, &n, err));
  assert(arr);
  if (n < 3 || n > DX_MAX_VERTS)
    return node_fail(o->doc, arr, DX_ERR_GEOMETRY, err, "%s: %s: %d vertices (a polygon has 3 to %d)",
                     o->path, n < 3 ? "too few vertices" : "too many vertices", n, DX_MAX_VERTS);
  double x[DX_MAX_VERTS], y[DX_MAX_VERTS];
  int k = 0;
  for (const cJSON *v = arr->child; v; v = v->next, k++) {
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 2 || !cJSON_IsNumber(v->child) ||
        !cJSON_IsNumber(v->child->next))
      return node_fail(o->doc, v, DX_ERR_SCENE, err,
                       "%s.vertices[%d]: expected [x, y] (two numbers, m), got %s", o->path, k,
                       cJSON_IsArray(v) ? "another array" : dx_json_type_name(v));
    x[k] = v->child->valuedouble;
    y[k] = v->child->next->valuedouble;
    if (!isfinite(x[k]) || !isfinite(y[k]))
      return node_fail(o->doc, v, DX_ERR_SCENE, err, "%s.vertices[%d]: must be finite, got [%g, %g]",
                       o->path, k, x[k], y[k]);
  }
  char why[256];
  if (dx_polygon_check(n, x, y, b->vx, b->vy, why, sizeof why) != DX_OK)
    return node_fail(o->doc, arr, DX_ERR_GEOMETRY, err, "%s: %s", o->path, why);
  b->nverts = n;
  return DX_OK;
}

/* ---- the bodies (hand-written: polygons, segments, motions) ----------- */

static dx_status read_particle_list(dx_jobj *top, dx_scene *sc, cJSON *arr, int n,
                                    const char *key, dx_error *err) {
  static const double zero2[2] = {0, 0};
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    DX_CHECK(dx_json_array_object(top, key, arr, k, &o, err));
    dx_scene_body *b = &sc->bodies[sc->nbodies];
    memset(b, 0, sizeof *b);
    if (!cJSON_GetObjectItemCaseSensitive(o.node, "vertices")) {
      cJSON *dummy;
      int dn;
      DX_CHECK(dx_json_array(&o, "vertices", &dummy, &dn, err)); /* lists it as known */
      return node_fail(top->doc, o.node, DX_ERR_SCENE, err, "%s: missing required key 'vertices'",
                       o.path);
    }
    DX_CHECK(read_vertices(&o, b, err));
    DX_CHECK(dx_json_vec(&o, "velocity", false, zero2, 2, b->vel, err));
    DX_CHECK(dx_json_number(&o, "omega", false, 0, (dx_range){-INF, INF, false, false, "rad/s"},
                            &b->vel[2], err));
    DX_CHECK(material_ref(&o, sc, "material", &b->material, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
    b->kinematic = false;
    b->motion = DX_MOTION_FIXED;
    snprintf(b->name, sizeof b->name, "particle%d", k);
    sc->nbodies++;
  }
  return DX_OK;
}

/* The "particles" row; it also sizes the body array for the walls. */
static dx_status read_particles(dx_jobj *top, const dx_scene_key *key, dx_scene *sc, void *base,
                                dx_error *err) {
  (void)base;
  cJSON *parr, *warr;
  int np, nw;
  DX_CHECK(dx_json_array(top, key->name, &parr, &np, err));
  /* the walls follow in the same array: counted here, so a "walls" that is
   * not an array is reported before any particle */
  DX_CHECK(dx_json_array(top, "walls", &warr, &nw, err));
  if (np + nw > 0) {
    sc->bodies = calloc((size_t)(np + nw), sizeof *sc->bodies);
    if (!sc->bodies)
      return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory for %d bodies", sc->path, np + nw);
  }
  return read_particle_list(top, sc, parr, np, key->name, err);
}

/* A segment from->to of thickness t: the rectangle on the left of from->to. */
static dx_status read_segment(dx_jobj *w, dx_scene_body *b, dx_error *err) {
  dx_jobj s;
  double a[2], c[2], t;
  DX_CHECK(dx_json_object(w, "segment", &s, err));
  DX_CHECK(dx_json_vec(&s, "from", true, NULL, 2, a, err));
  DX_CHECK(dx_json_vec(&s, "to", true, NULL, 2, c, err));
  DX_CHECK(dx_json_number(&s, "thickness", true, 0, (dx_range){0, INF, true, false, "m"}, &t, err));
  DX_CHECK(dx_json_check_unknown(&s, err));
  double dx = c[0] - a[0], dy = c[1] - a[1], len = hypot(dx, dy);
  if (!(len > 0))
    return node_fail(w->doc, s.node, DX_ERR_GEOMETRY, err, "%s.segment: 'from' and 'to' coincide",
                     w->path);
  double nx = -dy / len * t, ny = dx / len * t; /* left normal times thickness */
  double x[4] = {a[0], c[0], c[0] + nx, a[0] + nx};
  double y[4] = {a[1], c[1], c[1] + ny, a[1] + ny};
  char why[256];
  if (dx_polygon_check(4, x, y, b->vx, b->vy, why, sizeof why) != DX_OK)
    return node_fail(w->doc, s.node, DX_ERR_GEOMETRY, err, "%s.segment: %s", w->path, why);
  b->nverts = 4;
  return DX_OK;
}

static dx_status read_walls(dx_jobj *top, const dx_scene_key *key, dx_scene *sc, void *base,
                            dx_error *err) {
  (void)base;
  static const double zero2[2] = {0, 0};
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(top, key->name, &arr, &n, err));
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    DX_CHECK(dx_json_array_object(top, key->name, arr, k, &o, err));
    dx_scene_body *b = &sc->bodies[sc->nbodies];
    memset(b, 0, sizeof *b);
    char defname[32];
    snprintf(defname, sizeof defname, "wall%d", k);
    const char *name;
    DX_CHECK(dx_json_string(&o, "name", false, defname, &name, err));
    if (!name[0] || strlen(name) >= sizeof b->name)
      return node_fail(top->doc, cJSON_GetObjectItemCaseSensitive(o.node, "name"), DX_ERR_SCENE,
                       err, "%s.name: must have 1 to %zu characters", o.path, sizeof b->name - 1);
    copy_name(b->name, sizeof b->name, name);
    bool has_v = cJSON_GetObjectItemCaseSensitive(o.node, "vertices") != NULL;
    bool has_s = cJSON_GetObjectItemCaseSensitive(o.node, "segment") != NULL;
    if (has_v == has_s)
      return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                       "%s: give exactly one of 'vertices' and 'segment' (got %s)", o.path,
                       has_v ? "both" : "neither");
    if (has_v)
      DX_CHECK(read_vertices(&o, b, err));
    else
      DX_CHECK(read_segment(&o, b, err));
    int motion;
    long group;
    DX_CHECK(dx_json_enum(&o, "motion", false, 0, wall_motions, &motion, err));
    DX_CHECK(dx_json_vec(&o, "velocity", false, zero2, 2, b->vel, err));
    DX_CHECK(dx_json_number(&o, "omega", false, 0, (dx_range){-INF, INF, false, false, "rad/s"},
                            &b->vel[2], err));
    DX_CHECK(dx_json_int(&o, "group", false, 0, 0, 1000, &group, err));
    DX_CHECK(material_ref(&o, sc, "material", &b->material, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
    b->motion = (dx_motion)motion;
    b->group = (uint32_t)group;
    b->kinematic = true;
    /* a fixed wall with a velocity is a contradiction, not a default */
    if (b->motion == DX_MOTION_FIXED && (b->vel[0] != 0 || b->vel[1] != 0 || b->vel[2] != 0))
      return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                       "%s: motion \"fixed\" but velocity/omega nonzero (use motion \"velocity\")",
                       o.path);
    if (b->motion == DX_MOTION_SERVO && b->group == 0)
      return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                       "%s: motion \"servo\" needs a group >= 1 (the servo names the group)", o.path);
    sc->nbodies++;
  }
  return DX_OK;
}

static cJSON *polygon_json(const dx_scene_body *b) {
  cJSON *a = cJSON_CreateArray();
  for (int k = 0; a && k < b->nverts; k++) {
    double p[2] = {b->vx[k], b->vy[k]};
    if (!cJSON_AddItemToArray(a, dx_json_vec_new(p, 2))) {
      cJSON_Delete(a);
      return NULL;
    }
  }
  return a;
}

/* The "particles" (walls false) or "walls" row: the bodies of that kind in
 * body order, walls with their name, motion and group; false when out of
 * memory. */
static bool write_bodies(cJSON *r, const char *key, const dx_scene *sc, bool walls) {
  cJSON *arr = cJSON_CreateArray();
  if (!dx_json_add(r, key, arr)) return false;
  for (int k = 0; k < sc->nbodies; k++) {
    const dx_scene_body *b = &sc->bodies[k];
    if (b->kinematic != walls) continue;
    cJSON *o = cJSON_CreateObject();
    if (!cJSON_AddItemToArray(arr, o)) return false;
    bool ok = (!walls || dx_json_add(o, "name", cJSON_CreateString(b->name))) &&
              dx_json_add(o, "vertices", polygon_json(b)) &&
              (!walls || dx_json_add(o, "motion", cJSON_CreateString(wall_motions[b->motion]))) &&
              dx_json_add(o, "velocity", dx_json_vec_new(b->vel, 2)) &&
              dx_json_add(o, "omega", cJSON_CreateNumber(b->vel[2])) &&
              (!walls || dx_json_add(o, "group", cJSON_CreateNumber(b->group))) &&
              dx_json_add(o, "material", cJSON_CreateNumber(b->material));
    if (!ok) return false;
  }
  return true;
}
static bool write_particles(cJSON *r, const dx_scene_key *key, const dx_scene *sc,
                            const void *base) {
  (void)base;
  return write_bodies(r, key->name, sc, false);
}
static bool write_walls(cJSON *r, const dx_scene_key *key, const dx_scene *sc, const void *base) {
  (void)base;
  return write_bodies(r, key->name, sc, true);
}

/* ---- hooks of rows with rules of their own --------------------------- */

/* Top-level "name": it names the results folder, so no '/'.  Its default,
 * the file stem, is in the field already (read_scene). */
static dx_status read_scene_name(dx_jobj *o, const dx_scene_key *key, dx_scene *sc, void *base,
                                 dx_error *err) {
  char *dst = (char *)base + key->offset, stem[sizeof sc->name];
  copy_name(stem, sizeof stem, dst);
  const char *name;
  DX_CHECK(dx_json_string(o, key->name, false, stem, &name, err));
  if (!name[0] || strlen(name) >= key->size || strchr(name, '/'))
    return node_fail(o->doc, cJSON_GetObjectItemCaseSensitive(o->node, key->name), DX_ERR_SCENE,
                     err, "%s: must have 1 to %zu characters and no '/'", key->name, key->size - 1);
  copy_name(dst, key->size, name);
  return DX_OK;
}

/* materials[k].name: default "material<k>" ("rock" for the one default
 * material), unique. */
static dx_status read_material_name(dx_jobj *o, const dx_scene_key *key, dx_scene *sc,
                                    void *base, dx_error *err) {
  int k = (int)((dx_material *)base - sc->materials);
  char *dst = (char *)base + key->offset, defname[32];
  if (o->node)
    snprintf(defname, sizeof defname, "material%d", k);
  else
    copy_name(defname, sizeof defname, default_material);
  const char *name;
  DX_CHECK(dx_json_string(o, key->name, false, defname, &name, err));
  const cJSON *nn = o->node ? cJSON_GetObjectItemCaseSensitive(o->node, key->name) : NULL;
  if (!name[0] || strlen(name) >= key->size)
    return node_fail(o->doc, nn, DX_ERR_SCENE, err, "%s.%s: must have 1 to %zu characters",
                     o->path, key->name, key->size - 1);
  for (int j = 0; j < k; j++)
    if (!strcmp(sc->materials[j].name, name))
      return node_fail(o->doc, nn, DX_ERR_SCENE, err,
                       "%s.%s: '%s' is already the name of materials[%d]", o->path, key->name,
                       name, j);
  copy_name(dst, key->size, name);
  return DX_OK;
}

/* "materials": 1 to DX_MAX_MATERIALS objects of material_keys; absent, one
 * material of defaults. */
static dx_status read_materials(dx_jobj *top, const dx_scene_key *key, dx_scene *sc,
                                void *base, dx_error *err) {
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(top, key->name, &arr, &n, err));
  if (arr && n == 0)
    return node_fail(top->doc, arr, DX_ERR_SCENE, err,
                     "%s: empty (leave the key out for the default material \"%s\")", key->name,
                     default_material);
  if (n > DX_MAX_MATERIALS)
    return node_fail(top->doc, arr, DX_ERR_SCENE, err, "%s: %d materials (at most %d)", key->name,
                     n, DX_MAX_MATERIALS);
  sc->nmaterials = arr ? n : 1;
  for (int k = 0; k < sc->nmaterials; k++) {
    dx_jobj o = {.doc = top->doc, .node = NULL};
    snprintf(o.path, sizeof o.path, "%s[%d]", key->name, k);
    if (arr) DX_CHECK(dx_json_array_object(top, key->name, arr, k, &o, err));
    DX_CHECK(dx_scene_table_read(&o, key->sub, sc, dx_scene_key_element(key, base, k), err));
  }
  return DX_OK;
}

/* "servos": at most 4 objects of servo_keys; one servo per group, each
 * group with a wall of motion "servo" and each such wall with a servo. */
static dx_status read_servos(dx_jobj *top, const dx_scene_key *key, dx_scene *sc, void *base,
                             dx_error *err) {
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(top, key->name, &arr, &n, err));
  int max = (int)(sizeof sc->servos / sizeof sc->servos[0]);
  if (n > max)
    return node_fail(top->doc, arr, DX_ERR_SCENE, err, "%s: %d servos (at most %d)", key->name, n,
                     max);
  int first_wall = nparticles(sc);
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    DX_CHECK(dx_json_array_object(top, key->name, arr, k, &o, err));
    dx_servo *s = dx_scene_key_element(key, base, k);
    DX_CHECK(dx_scene_table_read(&o, key->sub, sc, s, err));
    s->enabled = true;
    for (int j = 0; j < k; j++)
      if (sc->servos[j].group == s->group)
        return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                         "%s: group %ld already has a servo (%s[%d])", o.path, (long)s->group,
                         key->name, j);
    bool found = false;
    for (int b = first_wall; b < sc->nbodies; b++)
      found |= sc->bodies[b].motion == DX_MOTION_SERVO && sc->bodies[b].group == s->group;
    if (!found)
      return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                       "%s: group %ld has no wall with motion \"servo\"", o.path, (long)s->group);
  }
  sc->nservos = n;
  for (int b = first_wall; b < sc->nbodies; b++) {
    if (sc->bodies[b].motion != DX_MOTION_SERVO) continue;
    bool found = false;
    for (int k = 0; k < n; k++) found |= sc->servos[k].group == sc->bodies[b].group;
    if (!found) {
      cJSON *walls = cJSON_GetObjectItemCaseSensitive(top->node, "walls");
      return node_fail(top->doc, cJSON_GetArrayItem(walls, b - first_wall), DX_ERR_SCENE, err,
                       "walls[%d]: motion \"servo\" but no servo drives group %u", b - first_wall,
                       (unsigned)sc->bodies[b].group);
    }
  }
  return DX_OK;
}

/* An array of numbers of length 2..max (gradation curves). */
static dx_status number_list(dx_jobj *o, const char *key, int max, double *out, int *n,
                             cJSON **node, dx_error *err) {
  DX_CHECK(dx_json_array(o, key, node, n, err));
  if (!*node) {
    char w[700];
    dx_json_where(o->doc, o->node, w, sizeof w);
    return dx_error_set(err, DX_ERR_SCENE, "%s: %s: missing required key '%s'", w, o->path, key);
  }
  if (*n < 2 || *n > max)
    return node_fail(o->doc, *node, DX_ERR_SCENE, err, "%s.%s: needs 2 to %d values, got %d",
                     o->path, key, max, *n);
  int k = 0;
  for (const cJSON *v = (*node)->child; v; v = v->next, k++) {
    if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble))
      return node_fail(o->doc, v, DX_ERR_SCENE, err, "%s.%s[%d]: expected a finite number, got %s",
                       o->path, key, k, dx_json_type_name(v));
    out[k] = v->valuedouble;
  }
  return DX_OK;
}

/* The gradation object's own keys, "size" and "passing", are hand-written
 * here and in write_gradation: lists of a length the scene gives. */
static dx_status read_gradation(dx_jobj *g, dx_generator *gen, dx_error *err) {
  cJSON *sn, *pn;
  int ns, np;
  DX_CHECK(number_list(g, "size", DX_MAX_GRADATION, gen->grad_size, &ns, &sn, err));
  DX_CHECK(number_list(g, "passing", DX_MAX_GRADATION, gen->grad_pass, &np, &pn, err));
  DX_CHECK(dx_json_check_unknown(g, err));
  if (ns != np)
    return node_fail(g->doc, pn, DX_ERR_SCENE, err,
                     "%s: 'size' has %d values but 'passing' has %d (one percentage per size)",
                     g->path, ns, np);
  for (int k = 0; k < ns; k++) {
    cJSON *sk = cJSON_GetArrayItem(sn, k), *pk = cJSON_GetArrayItem(pn, k);
    if (!(gen->grad_size[k] > 0))
      return node_fail(g->doc, sk, DX_ERR_SCENE, err, "%s.size[%d]: must be > 0 m, got %g", g->path,
                       k, gen->grad_size[k]);
    if (k && !(gen->grad_size[k] > gen->grad_size[k - 1]))
      return node_fail(g->doc, sk, DX_ERR_SCENE, err,
                       "%s.size[%d]: sizes must increase, got %g after %g", g->path, k,
                       gen->grad_size[k], gen->grad_size[k - 1]);
    if (!(gen->grad_pass[k] >= 0 && gen->grad_pass[k] <= 100))
      return node_fail(g->doc, pk, DX_ERR_SCENE, err, "%s.passing[%d]: must be in [0, 100] %%, got %g",
                       g->path, k, gen->grad_pass[k]);
    if (k && gen->grad_pass[k] < gen->grad_pass[k - 1])
      return node_fail(g->doc, pk, DX_ERR_SCENE, err,
                       "%s.passing[%d]: percent passing must not decrease, got %g after %g",
                       g->path, k, gen->grad_pass[k], gen->grad_pass[k - 1]);
  }
  if (gen->grad_pass[ns - 1] != 100)
    return node_fail(g->doc, cJSON_GetArrayItem(pn, ns - 1), DX_ERR_SCENE, err,
                     "%s.passing[%d]: the last value must be 100 %% (all material passes the "
                     "largest size), got %g",
                     g->path, ns - 1, gen->grad_pass[ns - 1]);
  gen->ngrad = ns;
  return DX_OK;
}

/* generator.gradation_file: a CSV sieve curve, relative to the scene file
 * (engine/input/gen_files.h).  It fills the gradation; the resolved scene
 * then carries the curve itself under "gradation" (what the engine got, and
 * what the checkpoint's scene hash covers), not the file's name. */
typedef dx_status (*gen_file_reader)(const char *path, dx_generator *g, dx_error *err);

/* A generator key naming a file relative to the scene file ("" = none):
 * read reads it into sc->gen; an error says where the key is. */
static dx_status read_gen_file(dx_jobj *o, const dx_scene_key *key, dx_scene *sc,
                               gen_file_reader read, dx_error *err) {
  const char *rel;
  DX_CHECK(dx_json_string(o, key->name, false, "", &rel, err));
  if (!rel[0]) return DX_OK;
  char path[1024], where[700];
  const cJSON *node = cJSON_GetObjectItemCaseSensitive(o->node, key->name);
  dx_json_where(o->doc, node, where, sizeof where);
  dx_status st = dx_path_beside(sc->path, rel, path, sizeof path, err);
  if (st == DX_OK) st = read(path, &sc->gen, err);
  if (st != DX_OK) dx_error_prefix(err, "%s: %s.%s", where, o->path, key->name);
  return st;
}

static dx_status read_gradation_file(dx_jobj *o, const dx_scene_key *key, dx_scene *sc,
                                     void *base, dx_error *err) {
  (void)base;
  return read_gen_file(o, key, sc, dx_gradation_file_read, err);
}

/* Written as "gradation" (read_gradation_file says why). */
static bool write_nothing(cJSON *go, const dx_scene_key *key, const dx_scene *sc,
                          const void *base) {
  (void)go, (void)key, (void)sc, (void)base;
  return true;
}

/* generator.gradation: required when the generator is enabled, unless
 * gradation_file (the row before) gave the curve; not both. */
static dx_status read_gradation_key(dx_jobj *o, const dx_scene_key *key, dx_scene *sc,
                                    void *base, dx_error *err) {
  (void)base;
  dx_jobj g;
  DX_CHECK(dx_json_object(o, key->name, &g, err));
  if (g.node && sc->gen.ngrad)
    return node_fail(o->doc, g.node, DX_ERR_SCENE, err,
                     "%s: give one of '%s' and 'gradation_file', not both", o->path, key->name);
  if (g.node) return read_gradation(&g, &sc->gen, err);
  if (sc->gen.enabled && !sc->gen.ngrad)
    return node_fail(o->doc, o->node, DX_ERR_SCENE, err,
                     "%s: missing required key '%s' (required when enabled; or give "
                     "'gradation_file')",
                     o->path, key->name);
  return DX_OK;
}

/* generator.shapes_file: polygons to draw the base shapes from, relative to
 * the scene file (JSON or CSV, engine/input/gen_files.h).  The resolved scene
 * carries them under "shape_polygons", as the gradation. */
static dx_status read_shapes_file(dx_jobj *o, const dx_scene_key *key, dx_scene *sc, void *base,
                                  dx_error *err) {
  (void)base;
  return read_gen_file(o, key, sc, dx_shapes_file_read, err);
}

/* generator.shape_polygons: the same polygons inline; not with shapes_file. */
static dx_status read_shape_polygons(dx_jobj *o, const dx_scene_key *key, dx_scene *sc,
                                     void *base, dx_error *err) {
  (void)base;
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(o, key->name, &arr, &n, err));
  if (!arr) return DX_OK;
  if (sc->gen.nuser_shapes)
    return node_fail(o->doc, arr, DX_ERR_SCENE, err,
                     "%s: give one of '%s' and 'shapes_file', not both", o->path, key->name);
  char what[300];
  snprintf(what, sizeof what, "%s.%s", o->path, key->name);
  return dx_shapes_json_read(o->doc, arr, what, &sc->gen, err);
}

static bool write_shape_polygons(cJSON *go, const dx_scene_key *key, const dx_scene *sc,
                                 const void *base) {
  (void)base;
  const dx_generator *g = &sc->gen;
  if (!g->nuser_shapes) return true;
  cJSON *list = cJSON_CreateArray();
  if (!dx_json_add(go, key->name, list)) return false;
  for (int s = 0; s < g->nuser_shapes; s++) {
    cJSON *poly = cJSON_CreateArray();
    if (!cJSON_AddItemToArray(list, poly)) return false;
    for (int32_t v = g->user_begin[s]; v < g->user_begin[s + 1]; v++) {
      double xy[2] = {g->user_x[v], g->user_y[v]};
      if (!cJSON_AddItemToArray(poly, dx_json_vec_new(xy, 2))) return false;
    }
  }
  return true;
}

static bool write_gradation(cJSON *go, const dx_scene_key *key, const dx_scene *sc,
                            const void *base) {
  (void)base;
  const dx_generator *g = &sc->gen;
  if (!g->ngrad) return true;
  cJSON *gr = cJSON_CreateObject();
  return dx_json_add(go, key->name, gr) && dx_json_add(gr, "size", dx_json_vec_new(g->grad_size, g->ngrad)) &&
         dx_json_add(gr, "passing", dx_json_vec_new(g->grad_pass, g->ngrad));
}

/* generator.region: required when enabled without the shear box (the box is
 * then the region); written only when given (an empty box is "none"). */
static dx_status read_region(dx_jobj *o, const dx_scene_key *key, dx_scene *sc, void *base,
                             dx_error *err) {
  const double *r = sc->gen.region;
  const cJSON *rn = o->node ? cJSON_GetObjectItemCaseSensitive(o->node, key->name) : NULL;
  if (sc->gen.enabled && !sc->shear.enabled && !rn)
    return node_fail(o->doc, o->node, DX_ERR_SCENE, err,
                     "%s: missing required key '%s' (required when enabled without shear_box)",
                     o->path, key->name);
  DX_CHECK(dx_scene_key_read(o, key, sc, base, err));
  if (rn && !(r[2] > r[0] && r[3] > r[1]))
    return node_fail(o->doc, rn, DX_ERR_SCENE, err,
                     "%s.%s: needs xmax > xmin and ymax > ymin, got [%g, %g, %g, %g]", o->path,
                     key->name, r[0], r[1], r[2], r[3]);
  return DX_OK;
}

static bool write_region(cJSON *go, const dx_scene_key *key, const dx_scene *sc,
                         const void *base) {
  return !(sc->gen.region[2] > sc->gen.region[0]) || dx_scene_key_write(go, key, sc, base);
}

/* generator.max_vertices: at least min_vertices, which also raises the
 * default. */
static dx_status read_max_vertices(dx_jobj *o, const dx_scene_key *key, dx_scene *sc, void *base,
                                   dx_error *err) {
  dx_scene_key k = *key;
  k.lo = sc->gen.min_verts;
  if (k.def < k.lo) k.def = k.lo;
  return dx_scene_key_read(o, &k, sc, base, err);
}

/* generator.seed: the scene seed by default. */
static dx_status read_generator_seed(dx_jobj *o, const dx_scene_key *key, dx_scene *sc,
                                     void *base, dx_error *err) {
  dx_scene_key k = *key;
  k.def = (double)sc->seed; /* exact: seeds are below 2^53 */
  return dx_scene_key_read(o, &k, sc, base, err);
}

/* generator.material: an index or a name. */
static dx_status read_material_key(dx_jobj *o, const dx_scene_key *key, dx_scene *sc, void *base,
                                   dx_error *err) {
  assert(key->size == sizeof(int));
  return material_ref(o, sc, key->name, (int *)(void *)((char *)base + key->offset), err);
}

/* output.dir: "" or absent is results/<scene name>. */
static dx_status read_output_dir(dx_jobj *o, const dx_scene_key *key, dx_scene *sc, void *base,
                                 dx_error *err) {
  DX_CHECK(dx_scene_key_read(o, key, sc, base, err));
  char *dst = (char *)base + key->offset;
  if (!dst[0]) snprintf(dst, key->size, "results/%.*s", (int)(key->size - 9), sc->name);
  return DX_OK;
}

/* ---- the keys ---------------------------------------------------------
 *
 * One row per key, in reading order (which is also the order of the known
 * keys in unknown-key messages, and of the keys in the resolved JSON but
 * where a table says otherwise).  Defaults and ranges are those of
 * docs/scene-format.md; units SI.  A row without a unit is dimensionless. */

#define ROWS(a) (int)(sizeof(a) / sizeof(a)[0])
#define AT(type, member) .offset = offsetof(type, member), .size = sizeof(((type *)0)->member)
#define NUM(key, type, member) .name = key, .kind = DX_KEY_DOUBLE, AT(type, member)
#define INT(key, type, member, a, b) \
  .name = key, .kind = DX_KEY_INT, AT(type, member), .lo = a, .hi = b
#define BOOL(key, type, member) .name = key, .kind = DX_KEY_BOOL, AT(type, member)
#define ENUM(key, type, member, list) \
  .name = key, .kind = DX_KEY_ENUM, AT(type, member), .choices = list
#define STR(key, type, member) .name = key, .kind = DX_KEY_STRING, AT(type, member)
#define VEC(key, type, member, d) .name = key, .kind = DX_KEY_VEC, AT(type, member), .def_vec = d
#define OBJ(key, table) .name = key, .kind = DX_KEY_OBJECT, .sub = &table
#define LIST(key, type, array, count, table)                                    \
  .name = key, .kind = DX_KEY_LIST, .offset = offsetof(type, array),              \
  .size = sizeof(((type *)0)->array[0]), .count_offset = offsetof(type, count), \
  .sub = &table
/* ranges of DOUBLE rows: "> 0 unit", ">= 0 unit", finite, or an interval
 * with open (true) or closed ends */
#define GT0(u) .lo = 0, .hi = INF, .lo_open = true, .unit = u
#define GE0(u) .lo = 0, .hi = INF, .unit = u
#define ANY(u) .lo = -INF, .hi = INF, .unit = u
#define IN(a, b, a_open, b_open) .lo = a, .hi = b, .lo_open = a_open, .hi_open = b_open

/* enum rows are stored 4 bytes wide, as the index of the choice */
_Static_assert(sizeof(dx_contact_law) == 4 && DX_LAW_POLY == 0 && DX_LAW_ENERGY == 1,
               "contact.law is stored as the index into laws");
static const char *const laws[] = {"poly", "energy", NULL};
static const char *const axes[] = {"x", "y", NULL};
static const double zero2[2] = {0, 0}, no_region[4] = {0, 0, 0, 0};

static const dx_scene_key time_keys[] = {
  {NUM("dt_safety", dx_scene, dt_safety), .def = 0.1, IN(0, 1, true, false),
   .doc = "dt = dt_safety * min over particles of sqrt(m / k)"},
  {NUM("dt", dx_scene, dt), .def = 0, GE0("s"), .doc = "fixed time step; 0 = derived"},
  {INT("steps", dx_scene, steps, 0, INF), .def = 0, .doc = "steps to run without a protocol"},
  {NUM("duration", dx_scene, duration), .def = 0, GE0("s"), .doc = "or simulated time to run"},
};
static const dx_scene_table time_table = {"time", time_keys, ROWS(time_keys), NULL};

static const dx_scene_key contact_keys[] = {
  {ENUM("law", dx_scene, law, laws), .def = 0, .doc = "normal force law"},
  {NUM("skin", dx_scene, skin), .def = 0, GE0("m"),
   .doc = "broad-phase box inflation; 0 = 0.1 x mean radius"},
  {NUM("ghost_margin", dx_scene, ghost_margin), .def = DX_SCENE_GHOST_MARGIN, GE0("skins"),
   .doc = "over MPI ranks: ghosts chosen with boxes this many skins wider, so that a contact "
          "rebuild keeps the layout while no particle moved farther; results do not depend on it"},
  {BOOL("cache", dx_scene, contact_cache), .def = true,
   .doc = "narrow phase remembers each contact's crossing edges or separating line; "
          "results bitwise the same, faster"},
};
static const dx_scene_table contact_table = {"contact", contact_keys, ROWS(contact_keys), NULL};

static const dx_scene_key overlap_keys[] = {
  {NUM("tolerance", dx_scene, overlap_tol), .def = 1e-3, IN(0, 1, false, false),
   .doc = "initial overlap allowed, fraction of the smaller area"},
  {BOOL("resolve", dx_scene, resolve_overlaps), .def = false,
   .doc = "push initial overlaps apart instead of failing"},
};
static const dx_scene_table overlap_table = {"initial_overlap", overlap_keys, ROWS(overlap_keys),
                                             NULL};

/* Table 3 of the paper */
static const dx_scene_key material_keys[] = {
  {STR("name", dx_material, name), .read = read_material_name,
   .doc = "\"material<k>\" (\"rock\" alone); 1..31 characters, unique"},
  {NUM("density", dx_material, density), .def = 2500, GT0("kg/m^3"), .doc = "density"},
  {NUM("kn", dx_material, kn), .def = 2e7, GT0("N/m"), .doc = "normal contact stiffness"},
  {NUM("ks", dx_material, ks), .def = 2e7, GE0("N/m"), .doc = "shear contact stiffness"},
  {NUM("mu", dx_material, mu), .def = 0.6, GE0(NULL), .doc = "particle-particle friction"},
  {NUM("mu_wall", dx_material, mu_wall), .def = 0.4, GE0(NULL), .doc = "wall-particle friction"},
  {NUM("damping", dx_material, damping), .def = 0.7, IN(0, 1, false, true),
   .doc = "local (Cundall) damping"},
  {NUM("viscous", dx_material, viscous), .def = 0, IN(0, 1, false, false),
   .doc = "contact viscous damping ratio"},
  {NUM("young", dx_material, young), .def = 20e9, GT0("Pa"), .doc = "Young's modulus (XFEM)"},
  {NUM("poisson", dx_material, poisson), .def = 0.2, IN(0, 0.5, false, true),
   .doc = "Poisson's ratio (XFEM)"},
  {NUM("sigma_ci", dx_material, sigma_ci), .def = 30e6, GT0("Pa"),
   .doc = "uniaxial compressive strength (Hoek-Brown)"},
  {NUM("m_i", dx_material, m_i), .def = 25, GT0(NULL), .doc = "Hoek-Brown constant"},
  {NUM("k_ic", dx_material, k_ic), .def = 0.2e6, GT0("Pa m^0.5"), .doc = "fracture toughness"},
};
static const dx_scene_table material_table = {"materials[k]", material_keys, ROWS(material_keys),
                                              NULL};

static const dx_scene_key servo_keys[] = {
  {INT("group", dx_servo, group, 1, 1000), .required = true, .doc = "the wall group it drives"},
  {ENUM("axis", dx_servo, axis, axes), .def = 1, .doc = "direction of the driven velocity"},
  {NUM("target", dx_servo, target), .def = 2e6, GT0("Pa"), .doc = "stress to hold"},
  {NUM("gain", dx_servo, gain), .def = 0, GE0("(m/s)/Pa"),
   .doc = "0 = derived from the wall stiffness"},
  {NUM("vmax", dx_servo, vmax), .def = 0, GE0("m/s"), .doc = "cap on the wall speed; 0 = auto"},
  {NUM("tolerance", dx_servo, tolerance), .def = 0.02, IN(0, 1, true, true),
   .doc = "relative error that counts as reached"},
};
static const dx_scene_table servo_table = {"servos[k]", servo_keys, ROWS(servo_keys), NULL};

static const dx_scene_key shear_keys[] = {
  {BOOL("enabled", dx_scene, shear.enabled), .def = false, .doc = "run the direct shear protocol"},
  {NUM("length", dx_scene, shear.length), .def = 18, GT0("m"), .doc = "inside length of the box"},
  {NUM("height", dx_scene, shear.height), .def = 9, GT0("m"), .doc = "inside height of the box"},
  {NUM("wall_thickness", dx_scene, shear.wall_thickness), .def = 0.5, GT0("m"), .doc = "walls"},
  {NUM("gap", dx_scene, shear.gap), .def = 0, GE0("m"),
   .doc = "vertical gap between the two halves"},
  {NUM("compaction_stress", dx_scene, shear.compaction_stress), .def = 2e6, GT0("Pa"),
   .doc = "hydrostatic stress of the compaction"},
  {NUM("balance_tolerance", dx_scene, shear.balance_tol), .def = 1e-3, GT0(NULL),
   .doc = "out-of-balance force ratio that ends a relaxation"},
  {NUM("sigma_v", dx_scene, shear.sigma_v), .def = 2e6, GT0("Pa"),
   .doc = "normal (confining) stress during shear"},
  {NUM("rld_rate", dx_scene, shear.rld_rate), .def = 0.005, GT0("1/s"),
   .doc = "relative lateral displacement per second of simulated time"},
  {NUM("rld_end", dx_scene, shear.rld_end), .def = 0.18, IN(0, 1, true, true),
   .doc = "RLD at which shearing stops"},
  {NUM("block_travel", dx_scene, shear.block_travel), .def = 0.25, IN(0, 1, true, true),
   .doc = "RLD the end blocks are built to cover, at least (wider when rld_end is larger)"},
  {NUM("target_void_ratio", dx_scene, shear.target_void_ratio), .def = 0.2, ANY(NULL),
   .doc = "void ratio to reach before shearing; <= 0 = off"},
  {NUM("void_ratio_tolerance", dx_scene, shear.void_ratio_tol), .def = 0.01, GT0(NULL),
   .doc = "of target_void_ratio"},
  {NUM("output_rld", dx_scene, shear.output_rld), .def = 0.001, GT0(NULL),
   .doc = "a series row every this much RLD"},
  {NUM("inertial_max", dx_scene, shear.inertial_max), .def = 1e-3, GT0(NULL),
   .doc = "quasi-static limit on the inertial number"},
  {NUM("compaction_widening", dx_scene, shear.compaction_widening), .def = 1.4,
   IN(1, 4, false, false), .doc = "generation box length / L; side walls close to L"},
  {NUM("compaction_friction_max", dx_scene, shear.compaction_friction_max), .def = 1.5, GE0(NULL),
   .doc = "upper end of the compaction friction search (>= mu: checked by the protocol)"},
  {NUM("compaction_friction_start", dx_scene, shear.compaction_friction_start), .def = -1, ANY(NULL),
   .doc = "friction of the search's first preparation (a known answer saves preparations); < 0 = mu"},
};
static const dx_scene_table shear_table = {"shear_box", shear_keys, ROWS(shear_keys), NULL};

static const dx_scene_key generator_keys[] = {
  {BOOL("enabled", dx_scene, gen.enabled), .def = false, .doc = "random particles"},
  {INT("count", dx_scene, gen.count, 1, 10000000), .def = 1000, .doc = "number of particles"},
  {INT("shapes", dx_scene, gen.shapes, 1, 1000), .def = 20, .doc = "distinct base shapes"},
  {INT("min_vertices", dx_scene, gen.min_verts, 3, 12), .def = 4, .doc = "vertices per shape"},
  {INT("max_vertices", dx_scene, gen.max_verts, 3, 12), .def = 8, .read = read_max_vertices,
   .doc = "at least min_vertices, which also raises the default"},
  {NUM("aspect_min", dx_scene, gen.aspect_min), .def = 0.5, IN(0, 1, true, false),
   .doc = "smallest minor/major axis ratio"},
  {.name = "gradation_file", .kind = DX_KEY_CUSTOM, .read = read_gradation_file,
   .write = write_nothing,
   .doc = "CSV sieve curve (size m, percent passing), relative to the scene file"},
  {.name = "gradation", .kind = DX_KEY_CUSTOM, .read = read_gradation_key,
   .write = write_gradation,
   .doc = "{\"size\": [m...], \"passing\": [%...]}; required when enabled"},
  {.name = "shapes_file", .kind = DX_KEY_CUSTOM, .read = read_shapes_file,
   .write = write_nothing,
   .doc = "polygons (JSON list of vertex lists, or CSV x0,y0,x1,y1,... a line) for the base "
          "shapes, relative to the scene file"},
  {.name = "shape_polygons", .kind = DX_KEY_CUSTOM, .read = read_shape_polygons,
   .write = write_shape_polygons, .doc = "the base shapes inline: [[[x, y], ...], ...]"},
  {VEC("region", dx_scene, gen.region, no_region), .unit = "m", .read = read_region,
   .write = write_region,
   .doc = "[xmin, ymin, xmax, ymax]; required when enabled without shear_box"},
  {INT("seed", dx_scene, gen.seed, 0, INF), .def = 1, .read = read_generator_seed,
   .doc = "the scene seed by default (the hook replaces def)"},
  {INT("material", dx_scene, gen.material, 0, INF), .def = 0, .read = read_material_key,
   .doc = "index into materials, or a name"},
};
static const dx_scene_table generator_table = {"generator", generator_keys,
                                               ROWS(generator_keys), NULL};

static const dx_scene_key breakage_keys[] = {
  {BOOL("enabled", dx_scene, breakage.enabled), .def = false, .doc = "crack particles with XFEM"},
  {NUM("min_size", dx_scene, breakage.min_size), .def = 0, GE0("m"),
   .doc = "fragments smaller than this do not break again"},
  {NUM("mass_floor_size", dx_scene, breakage.mass_floor_size), .def = 0, GE0("m"),
   .doc = "a fragment below this equal-area diameter carries the mass of a disc of it "
          "(density scaling, for dt); 0: off"},
};
static const dx_scene_table breakage_table = {"breakage", breakage_keys, ROWS(breakage_keys),
                                              NULL};

static const dx_scene_key xfem_keys[] = {
  {INT("interval", dx_scene, breakage.interval, 1, INF), .def = 100, .unit = "steps",
   .doc = "steps between fracture checks"},
  /* 0.1: the coarsest mesh the breakage studies find converged (the small
   * scene over three seeds, the paper-size job to 18 % RLD; docs/breakage.md) */
  {NUM("mesh_size", dx_scene, breakage.mesh_size), .def = 0.1, IN(0, 1, true, false),
   .doc = "element size, fraction of the particle size"},
  {NUM("flaw_length", dx_scene, breakage.flaw_length), .def = 0, GE0("m"),
   .doc = "length of a flaw Hoek-Brown opens; 0 = 2 l, l = (K_IC m_i/sigma_ci)^2/pi"},
  {NUM("growth_length", dx_scene, breakage.growth_length), .def = 0.1, IN(0, 1, true, false),
   .doc = "crack growth increment, fraction of the particle size"},
  {NUM("skip_tolerance", dx_scene, breakage.skip_tolerance), .def = 0.01, IN(0, 1, false, true),
   .doc = "skip a check whose load vector moved by at most this fraction since its last quiet "
          "solve; 0 = check every time"},
};
static const dx_scene_table xfem_table = {"xfem", xfem_keys, ROWS(xfem_keys), NULL};

static const dx_scene_key output_keys[] = {
  {STR("dir", dx_scene, output.dir), .read = read_output_dir,
   .doc = "results folder; \"\" = results/<name>"},
  {INT("interval", dx_scene, output.interval, 1, INF), .def = 1000, .unit = "steps",
   .doc = "steps between series rows without a protocol"},
  {INT("snapshot_interval", dx_scene, output.snapshot_interval, 0, INF), .def = 0,
   .unit = "steps", .doc = "steps between snapshots; 0 = only at marks"},
  {BOOL("vtk", dx_scene, output.vtk), .def = true, .doc = "write .vtp / .pvd"},
  {BOOL("figures", dx_scene, output.figures), .def = true, .doc = "draw the figures at the end"},
};
static const dx_scene_table output_table = {"output", output_keys, ROWS(output_keys), NULL};

static const dx_scene_key top_keys[] = {
  {STR("name", dx_scene, name), .read = read_scene_name,
   .doc = "the file stem by default; 1..127 characters, no '/'"},
  {INT("seed", dx_scene, seed, 0, INF), .def = 1, .doc = "random seed"},
  {INT("threads", dx_scene, threads, 0, 256), .def = 0, .doc = "OpenMP threads; 0 = default"},
  {NUM("thickness", dx_scene, thickness), .def = 1, GT0("m"), .doc = "out-of-plane thickness"},
  {VEC("gravity", dx_scene, gravity, zero2), .unit = "m/s^2",
   .doc = "body acceleration; zero skips the gravity stage"},
  {OBJ("time", time_table), .doc = "time step and run length"},
  {OBJ("contact", contact_table), .doc = "contact law"},
  {OBJ("initial_overlap", overlap_table), .doc = "overlaps at t = 0"},
  {LIST("materials", dx_scene, materials, nmaterials, material_table), .read = read_materials,
   .doc = "1..16 materials; absent: one \"rock\" of defaults"},
  {.name = "particles", .kind = DX_KEY_CUSTOM, .read = read_particles, .write = write_particles,
   .doc = "explicit particles"},
  {.name = "walls", .kind = DX_KEY_CUSTOM, .read = read_walls, .write = write_walls,
   .doc = "kinematic bodies"},
  {LIST("servos", dx_scene, servos, nservos, servo_table), .read = read_servos,
   .doc = "at most 4 stress servos on wall groups"},
  {OBJ("shear_box", shear_table), .doc = "the direct shear protocol"},
  {OBJ("generator", generator_table), .doc = "random particles (after shear_box: its region)"},
  {OBJ("breakage", breakage_table), .doc = "particle fracture"},
  {OBJ("xfem", xfem_table), .doc = "fracture solver"},
  {OBJ("output", output_table), .doc = "results"},
};
/* The resolved JSON has the generator right after the bodies, while reading
 * needs shear_box first (with the box, the box is the generator's region).
 * The checkpoint scene hash (engine/sim/checkpoint.c) is taken over that
 * text, so its order stays: rows 0..10, then generator (13), servos (11),
 * shear_box (12), and the rest. */
static const int top_json_order[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13, 11, 12, 14, 15, 16};
_Static_assert(sizeof top_json_order / sizeof top_json_order[0] ==
                   sizeof top_keys / sizeof top_keys[0],
               "one position per top-level row");
static const dx_scene_table top_table = {"", top_keys, ROWS(top_keys), top_json_order};

const dx_scene_table *dx_scene_keys(void) { return &top_table; }

/* ---- the whole scene -------------------------------------------------- */

/* "dir/direct-shear.json" -> "direct-shear" */
static void file_stem(const char *path, char *out, size_t n) {
  const char *base = strrchr(path, '/');
  base = base ? base + 1 : path;
  const char *dot = strrchr(base, '.');
  size_t len = dot && dot != base ? (size_t)(dot - base) : strlen(base);
  if (len >= n) len = n - 1;
  memcpy(out, base, len);
  out[len] = 0;
  if (!out[0]) snprintf(out, n, "scene");
}

static dx_status read_scene(dx_json *doc, const char *path, dx_scene *sc, dx_error *err) {
  cJSON *root = dx_json_root(doc);
  if (!cJSON_IsObject(root))
    return node_fail(doc, root, DX_ERR_SCENE, err, "a scene is a JSON object {...}, got %s",
                     dx_json_type_name(root));
  dx_jobj top = dx_json_top(doc);
  copy_name(sc->path, sizeof sc->path, path);
  file_stem(path, sc->name, sizeof sc->name); /* the default of "name" */
  DX_CHECK(dx_scene_table_read(&top, &top_table, sc, sc, err));
  if (nparticles(sc) == 0 && !sc->gen.enabled)
    return node_fail(doc, root, DX_ERR_SCENE, err,
                     "the scene has no particles: give 'particles' or enable 'generator'");
  sc->json = cJSON_CreateObject();
  if (!dx_scene_table_write(sc->json, &top_table, sc, sc))
    return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
  return DX_OK;
}

static dx_status scene_from_doc(dx_json *doc, const char *path, const char *const *overrides,
                                int n_overrides, dx_scene **out, dx_error *err) {
  for (int k = 0; k < n_overrides; k++) DX_CHECK(dx_json_override(doc, overrides[k], err));
  dx_scene *sc = calloc(1, sizeof *sc);
  if (!sc) return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
  dx_status st = read_scene(doc, path, sc, err);
  if (st != DX_OK) {
    dx_scene_destroy(sc);
    return st;
  }
  *out = sc;
  return DX_OK;
}

dx_status dx_scene_load(const char *path, const char *const *overrides, int n_overrides,
                        dx_scene **out, dx_error *err) {
  assert(path && out && n_overrides >= 0);
  *out = NULL;
  dx_json *doc;
  DX_CHECK(dx_json_load(path, &doc, err));
  dx_status st = scene_from_doc(doc, path, overrides, n_overrides, out, err);
  dx_json_destroy(doc);
  return st;
}

dx_status dx_scene_parse(const char *name, const char *text, const char *const *overrides,
                         int n_overrides, dx_scene **out, dx_error *err) {
  assert(name && text && out && n_overrides >= 0);
  *out = NULL;
  dx_json *doc;
  DX_CHECK(dx_json_parse(name, text, &doc, err));
  dx_status st = scene_from_doc(doc, name, overrides, n_overrides, out, err);
  dx_json_destroy(doc);
  return st;
}

void dx_scene_destroy(dx_scene *scene) {
  if (!scene) return;
  cJSON_Delete(scene->json);
  dx_gen_user_shapes_free(&scene->gen);
  free(scene->bodies);
  free(scene);
}

dx_status dx_scene_to_json(const dx_scene *scene, char **json, dx_error *err) {
  assert(scene && json);
  *json = scene->json ? cJSON_Print(scene->json) : NULL;
  if (!*json)
    return dx_error_set(err, DX_ERR_NOMEM, "%s: cannot print the resolved scene (out of memory)",
                        scene->path);
  return DX_OK;
}
