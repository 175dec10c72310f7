/* The scene loader: JSON (engine/input/json.c) -> validated struct dx_scene.
 *
 * Every key is read through a getter that checks its type and range, every
 * object is then checked for unknown keys, and every polygon goes through
 * dx_polygon_check.  The order: overrides first (so --set values get the
 * same checks), then each section, then the cross-section rules (servos and
 * walls, generator region, "no particles").  The resolved scene - every
 * default filled in, polygons normalized to CCW, segments turned into
 * rectangles - is rebuilt as a cJSON tree from the struct, so what run.json
 * records is exactly what the engine got.  docs/scene-format.md is the
 * reference for every key. */
#include <assert.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/input/json.h"
#include "engine/geom/polygon_check.h"
#include "engine/input/scene.h"

#define INF INFINITY

static dx_range rng(double lo, double hi, bool lo_open, bool hi_open, const char *unit) {
  return (dx_range){lo, hi, lo_open, hi_open, unit};
}
static dx_range gt0(const char *unit) { return rng(0, INF, true, false, unit); }
static dx_range ge0(const char *unit) { return rng(0, INF, false, false, unit); }
static dx_range any(const char *unit) { return rng(-INF, INF, false, false, unit); }

#include <limits.h>
/* No upper bound (dx_json_int still refuses values a double cannot hold
 * exactly, beyond 2^53). */
#define MAX_EXACT LONG_MAX


/* "where: path: message" positioned at node. */
#define node_fail dx_json_fail

static void copy_name(char *dst, size_t n, const char *src) {
  snprintf(dst, n, "%s", src);
}

/* ---- pieces shared by several sections ------------------------------ */

/* A material given as an index or by name. */
static dx_status material_ref(dx_jobj *o, const dx_scene *sc, int *out, dx_error *err) {
  const cJSON *c = o->node ? cJSON_GetObjectItemCaseSensitive(o->node, "material") : NULL;
  if (c && cJSON_IsString(c)) {
    const char *name;
    DX_CHECK(dx_json_string(o, "material", false, "", &name, err));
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
    return node_fail(o->doc, c, DX_ERR_SCENE, err, "%s.material: no material named '%s' (materials: %s)",
                     o->path, name, list);
  }
  if (c && !cJSON_IsNumber(c))
    return node_fail(o->doc, c, DX_ERR_SCENE, err,
                     "%s.material: expected a material index or name, got %s", o->path,
                     dx_json_type_name(c));
  long m;
  DX_CHECK(dx_json_int(o, "material", false, 0, 0, sc->nmaterials - 1, &m, err));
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

/* ---- sections -------------------------------------------------------- */

static dx_status read_time(dx_jobj *top, dx_scene *sc, dx_error *err) {
  dx_jobj o;
  long steps;
  DX_CHECK(dx_json_object(top, "time", &o, err));
  DX_CHECK(dx_json_number(&o, "dt_safety", false, 0.1, rng(0, 1, true, false, NULL), &sc->dt_safety, err));
  DX_CHECK(dx_json_number(&o, "dt", false, 0, ge0("s"), &sc->dt, err));
  DX_CHECK(dx_json_int(&o, "steps", false, 0, 0, MAX_EXACT, &steps, err));
  DX_CHECK(dx_json_number(&o, "duration", false, 0, ge0("s"), &sc->duration, err));
  sc->steps = steps;
  return dx_json_check_unknown(&o, err);
}

static dx_status read_contact(dx_jobj *top, dx_scene *sc, dx_error *err) {
  static const char *const laws[] = {"poly", "energy", NULL};
  dx_jobj o;
  int law;
  DX_CHECK(dx_json_object(top, "contact", &o, err));
  DX_CHECK(dx_json_enum(&o, "law", false, 0, laws, &law, err));
  DX_CHECK(dx_json_number(&o, "skin", false, 0, ge0("m"), &sc->skin, err));
  sc->law = law == 0 ? DX_LAW_POLY : DX_LAW_ENERGY;
  DX_CHECK(dx_json_check_unknown(&o, err));
  DX_CHECK(dx_json_object(top, "initial_overlap", &o, err));
  DX_CHECK(dx_json_number(&o, "tolerance", false, 1e-3, rng(0, 1, false, false, NULL),
                          &sc->overlap_tol, err));
  DX_CHECK(dx_json_bool(&o, "resolve", false, false, &sc->resolve_overlaps, err));
  return dx_json_check_unknown(&o, err);
}

static dx_status read_materials(dx_jobj *top, dx_scene *sc, dx_error *err) {
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(top, "materials", &arr, &n, err));
  if (arr && n == 0)
    return node_fail(top->doc, arr, DX_ERR_SCENE, err,
                     "materials: empty (leave the key out for the default material \"rock\")");
  if (n > DX_MAX_MATERIALS)
    return node_fail(top->doc, arr, DX_ERR_SCENE, err, "materials: %d materials (at most %d)", n,
                     DX_MAX_MATERIALS);
  sc->nmaterials = arr ? n : 1;
  for (int k = 0; k < sc->nmaterials; k++) {
    dx_jobj o = {.doc = top->doc, .node = NULL};
    snprintf(o.path, sizeof o.path, "materials[%d]", k);
    if (arr) DX_CHECK(dx_json_array_object(top, "materials", arr, k, &o, err));
    dx_material *m = &sc->materials[k];
    char defname[32];
    snprintf(defname, sizeof defname, arr ? "material%d" : "rock", k);
    const char *name;
    DX_CHECK(dx_json_string(&o, "name", false, defname, &name, err));
    const cJSON *nn = o.node ? cJSON_GetObjectItemCaseSensitive(o.node, "name") : NULL;
    if (!name[0] || strlen(name) >= sizeof m->name)
      return node_fail(top->doc, nn, DX_ERR_SCENE, err, "%s.name: must have 1 to %zu characters",
                       o.path, sizeof m->name - 1);
    for (int j = 0; j < k; j++)
      if (!strcmp(sc->materials[j].name, name))
        return node_fail(top->doc, nn, DX_ERR_SCENE, err,
                         "%s.name: '%s' is already the name of materials[%d]", o.path, name, j);
    copy_name(m->name, sizeof m->name, name);
    DX_CHECK(dx_json_number(&o, "density", false, 2500, gt0("kg/m^3"), &m->density, err));
    DX_CHECK(dx_json_number(&o, "kn", false, 2e7, gt0("N/m"), &m->kn, err));
    DX_CHECK(dx_json_number(&o, "ks", false, 2e7, ge0("N/m"), &m->ks, err));
    DX_CHECK(dx_json_number(&o, "mu", false, 0.6, ge0(NULL), &m->mu, err));
    DX_CHECK(dx_json_number(&o, "mu_wall", false, 0.4, ge0(NULL), &m->mu_wall, err));
    DX_CHECK(dx_json_number(&o, "damping", false, 0.7, rng(0, 1, false, true, NULL), &m->damping, err));
    DX_CHECK(dx_json_number(&o, "viscous", false, 0, rng(0, 1, false, false, NULL), &m->viscous, err));
    DX_CHECK(dx_json_number(&o, "young", false, 20e9, gt0("Pa"), &m->young, err));
    DX_CHECK(dx_json_number(&o, "poisson", false, 0.2, rng(0, 0.5, false, true, NULL), &m->poisson, err));
    DX_CHECK(dx_json_number(&o, "sigma_ci", false, 30e6, gt0("Pa"), &m->sigma_ci, err));
    DX_CHECK(dx_json_number(&o, "m_i", false, 25, gt0(NULL), &m->m_i, err));
    DX_CHECK(dx_json_number(&o, "k_ic", false, 0.2e6, gt0("Pa m^0.5"), &m->k_ic, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
  }
  return DX_OK;
}

static dx_status read_particles(dx_jobj *top, dx_scene *sc, cJSON *arr, int n, dx_error *err) {
  static const double zero2[2] = {0, 0};
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    DX_CHECK(dx_json_array_object(top, "particles", arr, k, &o, err));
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
    DX_CHECK(dx_json_number(&o, "omega", false, 0, any("rad/s"), &b->vel[2], err));
    DX_CHECK(material_ref(&o, sc, &b->material, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
    b->kinematic = false;
    b->motion = DX_MOTION_FIXED;
    snprintf(b->name, sizeof b->name, "particle%d", k);
    sc->nbodies++;
  }
  return DX_OK;
}

/* A segment from->to of thickness t: the rectangle on the left of from->to. */
static dx_status read_segment(dx_jobj *w, dx_scene_body *b, dx_error *err) {
  dx_jobj s;
  double a[2], c[2], t;
  DX_CHECK(dx_json_object(w, "segment", &s, err));
  DX_CHECK(dx_json_vec(&s, "from", true, NULL, 2, a, err));
  DX_CHECK(dx_json_vec(&s, "to", true, NULL, 2, c, err));
  DX_CHECK(dx_json_number(&s, "thickness", true, 0, gt0("m"), &t, err));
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

static dx_status read_walls(dx_jobj *top, dx_scene *sc, cJSON *arr, int n, dx_error *err) {
  static const char *const motions[] = {"fixed", "velocity", "servo", NULL};
  static const double zero2[2] = {0, 0};
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    DX_CHECK(dx_json_array_object(top, "walls", arr, k, &o, err));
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
    DX_CHECK(dx_json_enum(&o, "motion", false, 0, motions, &motion, err));
    DX_CHECK(dx_json_vec(&o, "velocity", false, zero2, 2, b->vel, err));
    DX_CHECK(dx_json_number(&o, "omega", false, 0, any("rad/s"), &b->vel[2], err));
    DX_CHECK(dx_json_int(&o, "group", false, 0, 0, 1000, &group, err));
    DX_CHECK(material_ref(&o, sc, &b->material, err));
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

static dx_status read_servos(dx_jobj *top, dx_scene *sc, int first_wall, dx_error *err) {
  static const char *const axes[] = {"x", "y", NULL};
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(top, "servos", &arr, &n, err));
  int max = (int)(sizeof sc->servos / sizeof sc->servos[0]);
  if (n > max)
    return node_fail(top->doc, arr, DX_ERR_SCENE, err, "servos: %d servos (at most %d)", n, max);
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    DX_CHECK(dx_json_array_object(top, "servos", arr, k, &o, err));
    dx_servo *s = &sc->servos[k];
    long group;
    DX_CHECK(dx_json_int(&o, "group", true, 0, 1, 1000, &group, err));
    DX_CHECK(dx_json_enum(&o, "axis", false, 1, axes, &s->axis, err));
    DX_CHECK(dx_json_number(&o, "target", false, 2e6, gt0("Pa"), &s->target, err));
    DX_CHECK(dx_json_number(&o, "gain", false, 0, ge0("(m/s)/Pa"), &s->gain, err));
    DX_CHECK(dx_json_number(&o, "vmax", false, 0, ge0("m/s"), &s->vmax, err));
    DX_CHECK(dx_json_number(&o, "tolerance", false, 0.02, rng(0, 1, true, true, NULL), &s->tolerance, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
    s->enabled = true;
    s->group = (uint32_t)group;
    for (int j = 0; j < k; j++)
      if (sc->servos[j].group == s->group)
        return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                         "%s: group %ld already has a servo (servos[%d])", o.path, group, j);
    bool found = false;
    for (int b = first_wall; b < sc->nbodies; b++)
      found |= sc->bodies[b].motion == DX_MOTION_SERVO && sc->bodies[b].group == s->group;
    if (!found)
      return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                       "%s: group %ld has no wall with motion \"servo\"", o.path, group);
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

static dx_status read_shear(dx_jobj *top, dx_scene *sc, dx_error *err) {
  dx_jobj o;
  dx_shear *s = &sc->shear;
  DX_CHECK(dx_json_object(top, "shear_box", &o, err));
  DX_CHECK(dx_json_bool(&o, "enabled", false, false, &s->enabled, err));
  DX_CHECK(dx_json_number(&o, "length", false, 18, gt0("m"), &s->length, err));
  DX_CHECK(dx_json_number(&o, "height", false, 9, gt0("m"), &s->height, err));
  DX_CHECK(dx_json_number(&o, "wall_thickness", false, 0.5, gt0("m"), &s->wall_thickness, err));
  DX_CHECK(dx_json_number(&o, "gap", false, 0, ge0("m"), &s->gap, err));
  DX_CHECK(dx_json_number(&o, "compaction_stress", false, 2e6, gt0("Pa"), &s->compaction_stress, err));
  DX_CHECK(dx_json_number(&o, "balance_tolerance", false, 1e-3, gt0(NULL), &s->balance_tol, err));
  DX_CHECK(dx_json_number(&o, "sigma_v", false, 2e6, gt0("Pa"), &s->sigma_v, err));
  DX_CHECK(dx_json_number(&o, "rld_rate", false, 0.005, gt0("1/s"), &s->rld_rate, err));
  DX_CHECK(dx_json_number(&o, "rld_end", false, 0.18, rng(0, 1, true, true, NULL), &s->rld_end, err));
  DX_CHECK(dx_json_number(&o, "target_void_ratio", false, 0.2, any(NULL), &s->target_void_ratio, err));
  DX_CHECK(dx_json_number(&o, "void_ratio_tolerance", false, 0.01, gt0(NULL), &s->void_ratio_tol, err));
  DX_CHECK(dx_json_number(&o, "output_rld", false, 0.001, gt0(NULL), &s->output_rld, err));
  DX_CHECK(dx_json_number(&o, "inertial_max", false, 1e-3, gt0(NULL), &s->inertial_max, err));
  DX_CHECK(dx_json_number(&o, "compaction_widening", false, 1.4, rng(1, 4, false, false, NULL),
                          &s->compaction_widening, err));
  DX_CHECK(dx_json_number(&o, "compaction_friction_max", false, 1.5, ge0(NULL),
                          &s->compaction_friction_max, err));
  return dx_json_check_unknown(&o, err);
}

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

static dx_status read_generator(dx_jobj *top, dx_scene *sc, dx_error *err) {
  dx_jobj o, g;
  dx_generator *gen = &sc->gen;
  long count, shapes, vmin, vmax, seed;
  DX_CHECK(dx_json_object(top, "generator", &o, err));
  DX_CHECK(dx_json_bool(&o, "enabled", false, false, &gen->enabled, err));
  DX_CHECK(dx_json_int(&o, "count", false, 1000, 1, 10000000, &count, err));
  DX_CHECK(dx_json_int(&o, "shapes", false, 20, 1, 1000, &shapes, err));
  DX_CHECK(dx_json_int(&o, "min_vertices", false, 4, 3, 12, &vmin, err));
  DX_CHECK(dx_json_int(&o, "max_vertices", false, vmin > 8 ? vmin : 8, vmin, 12, &vmax, err));
  DX_CHECK(dx_json_number(&o, "aspect_min", false, 0.5, rng(0, 1, true, false, NULL), &gen->aspect_min, err));
  DX_CHECK(dx_json_object(&o, "gradation", &g, err));
  if (g.node)
    DX_CHECK(read_gradation(&g, gen, err));
  else if (gen->enabled)
    return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                     "generator: missing required key 'gradation' (required when enabled)");
  const double none[4] = {0, 0, 0, 0};
  bool need_region = gen->enabled && !sc->shear.enabled;
  const cJSON *rn = o.node ? cJSON_GetObjectItemCaseSensitive(o.node, "region") : NULL;
  if (need_region && !rn)
    return node_fail(top->doc, o.node, DX_ERR_SCENE, err,
                     "generator: missing required key 'region' (required when enabled without "
                     "shear_box)");
  DX_CHECK(dx_json_vec(&o, "region", false, none, 4, gen->region, err));
  if (rn && !(gen->region[2] > gen->region[0] && gen->region[3] > gen->region[1]))
    return node_fail(top->doc, rn, DX_ERR_SCENE, err,
                     "generator.region: needs xmax > xmin and ymax > ymin, got [%g, %g, %g, %g]",
                     gen->region[0], gen->region[1], gen->region[2], gen->region[3]);
  DX_CHECK(dx_json_int(&o, "seed", false, (long)sc->seed, 0, MAX_EXACT, &seed, err));
  dx_jobj mo = o; /* material_ref works on an absent object too */
  DX_CHECK(material_ref(&mo, sc, &gen->material, err));
  DX_CHECK(dx_json_check_unknown(&o, err));
  gen->count = count;
  gen->shapes = (int)shapes;
  gen->min_verts = (int)vmin;
  gen->max_verts = (int)vmax;
  gen->seed = (uint64_t)seed;
  return DX_OK;
}

static dx_status read_breakage_output(dx_jobj *top, dx_scene *sc, dx_error *err) {
  dx_jobj o;
  long interval, snap;
  DX_CHECK(dx_json_object(top, "breakage", &o, err));
  DX_CHECK(dx_json_bool(&o, "enabled", false, false, &sc->breakage.enabled, err));
  DX_CHECK(dx_json_number(&o, "min_size", false, 0, ge0("m"), &sc->breakage.min_size, err));
  DX_CHECK(dx_json_check_unknown(&o, err));
  DX_CHECK(dx_json_object(top, "xfem", &o, err));
  DX_CHECK(dx_json_int(&o, "interval", false, 100, 1, MAX_EXACT, &interval, err));
  DX_CHECK(dx_json_number(&o, "mesh_size", false, 0.25, rng(0, 1, true, false, NULL),
                          &sc->breakage.mesh_size, err));
  DX_CHECK(dx_json_check_unknown(&o, err));
  sc->breakage.interval = interval;

  char defdir[sizeof sc->output.dir];
  snprintf(defdir, sizeof defdir, "results/%.*s", (int)(sizeof defdir - 9), sc->name);
  const char *dir;
  DX_CHECK(dx_json_object(top, "output", &o, err));
  DX_CHECK(dx_json_string(&o, "dir", false, "", &dir, err));
  if (strlen(dir) >= sizeof sc->output.dir)
    return node_fail(top->doc, cJSON_GetObjectItemCaseSensitive(o.node, "dir"), DX_ERR_SCENE, err,
                     "output.dir: longer than %zu characters", sizeof sc->output.dir - 1);
  copy_name(sc->output.dir, sizeof sc->output.dir, dir[0] ? dir : defdir);
  DX_CHECK(dx_json_int(&o, "interval", false, 1000, 1, MAX_EXACT, &interval, err));
  DX_CHECK(dx_json_int(&o, "snapshot_interval", false, 0, 0, MAX_EXACT, &snap, err));
  DX_CHECK(dx_json_bool(&o, "vtk", false, true, &sc->output.vtk, err));
  DX_CHECK(dx_json_bool(&o, "figures", false, true, &sc->output.figures, err));
  sc->output.interval = interval;
  sc->output.snapshot_interval = snap;
  return dx_json_check_unknown(&o, err);
}

/* ---- the resolved scene as JSON -------------------------------------- */

static cJSON *vec_json(const double *v, int n) {
  cJSON *a = cJSON_CreateArray();
  for (int k = 0; a && k < n; k++) cJSON_AddItemToArray(a, cJSON_CreateNumber(v[k]));
  return a;
}

static cJSON *polygon_json(const dx_scene_body *b) {
  cJSON *a = cJSON_CreateArray();
  for (int k = 0; a && k < b->nverts; k++) {
    double p[2] = {b->vx[k], b->vy[k]};
    cJSON_AddItemToArray(a, vec_json(p, 2));
  }
  return a;
}

/* Builds the tree; a failed allocation anywhere shows as a NULL somewhere,
 * which cJSON's add functions ignore: the print is then checked instead. */
static cJSON *resolved_json(const dx_scene *sc) {
  static const char *const motions[] = {"fixed", "velocity", "servo"};
  cJSON *r = cJSON_CreateObject();
  if (!r) return NULL;
  cJSON_AddStringToObject(r, "name", sc->name);
  cJSON_AddNumberToObject(r, "seed", (double)sc->seed);
  cJSON_AddNumberToObject(r, "threads", sc->threads);
  cJSON_AddNumberToObject(r, "thickness", sc->thickness);
  cJSON_AddItemToObject(r, "gravity", vec_json(sc->gravity, 2));
  cJSON *t = cJSON_AddObjectToObject(r, "time");
  cJSON_AddNumberToObject(t, "dt_safety", sc->dt_safety);
  cJSON_AddNumberToObject(t, "dt", sc->dt);
  cJSON_AddNumberToObject(t, "steps", (double)sc->steps);
  cJSON_AddNumberToObject(t, "duration", sc->duration);
  cJSON *c = cJSON_AddObjectToObject(r, "contact");
  cJSON_AddStringToObject(c, "law", sc->law == DX_LAW_POLY ? "poly" : "energy");
  cJSON_AddNumberToObject(c, "skin", sc->skin);
  cJSON *ov = cJSON_AddObjectToObject(r, "initial_overlap");
  cJSON_AddNumberToObject(ov, "tolerance", sc->overlap_tol);
  cJSON_AddBoolToObject(ov, "resolve", sc->resolve_overlaps);
  cJSON *mats = cJSON_AddArrayToObject(r, "materials");
  for (int k = 0; k < sc->nmaterials; k++) {
    const dx_material *m = &sc->materials[k];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddItemToArray(mats, o);
    cJSON_AddStringToObject(o, "name", m->name);
    cJSON_AddNumberToObject(o, "density", m->density);
    cJSON_AddNumberToObject(o, "kn", m->kn);
    cJSON_AddNumberToObject(o, "ks", m->ks);
    cJSON_AddNumberToObject(o, "mu", m->mu);
    cJSON_AddNumberToObject(o, "mu_wall", m->mu_wall);
    cJSON_AddNumberToObject(o, "damping", m->damping);
    cJSON_AddNumberToObject(o, "viscous", m->viscous);
    cJSON_AddNumberToObject(o, "young", m->young);
    cJSON_AddNumberToObject(o, "poisson", m->poisson);
    cJSON_AddNumberToObject(o, "sigma_ci", m->sigma_ci);
    cJSON_AddNumberToObject(o, "m_i", m->m_i);
    cJSON_AddNumberToObject(o, "k_ic", m->k_ic);
  }
  cJSON *parts = cJSON_AddArrayToObject(r, "particles");
  cJSON *walls = cJSON_AddArrayToObject(r, "walls");
  for (int k = 0; k < sc->nbodies; k++) {
    const dx_scene_body *b = &sc->bodies[k];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddItemToArray(b->kinematic ? walls : parts, o);
    if (b->kinematic) cJSON_AddStringToObject(o, "name", b->name);
    cJSON_AddItemToObject(o, "vertices", polygon_json(b));
    if (b->kinematic) cJSON_AddStringToObject(o, "motion", motions[b->motion]);
    cJSON_AddItemToObject(o, "velocity", vec_json(b->vel, 2));
    cJSON_AddNumberToObject(o, "omega", b->vel[2]);
    if (b->kinematic) cJSON_AddNumberToObject(o, "group", b->group);
    cJSON_AddNumberToObject(o, "material", b->material);
  }
  const dx_generator *g = &sc->gen;
  cJSON *go = cJSON_AddObjectToObject(r, "generator");
  cJSON_AddBoolToObject(go, "enabled", g->enabled);
  cJSON_AddNumberToObject(go, "count", (double)g->count);
  cJSON_AddNumberToObject(go, "shapes", g->shapes);
  cJSON_AddNumberToObject(go, "min_vertices", g->min_verts);
  cJSON_AddNumberToObject(go, "max_vertices", g->max_verts);
  cJSON_AddNumberToObject(go, "aspect_min", g->aspect_min);
  if (g->ngrad) {
    cJSON *gr = cJSON_AddObjectToObject(go, "gradation");
    cJSON_AddItemToObject(gr, "size", vec_json(g->grad_size, g->ngrad));
    cJSON_AddItemToObject(gr, "passing", vec_json(g->grad_pass, g->ngrad));
  }
  if (g->region[2] > g->region[0]) cJSON_AddItemToObject(go, "region", vec_json(g->region, 4));
  cJSON_AddNumberToObject(go, "seed", (double)g->seed);
  cJSON_AddNumberToObject(go, "material", g->material);
  cJSON *sv = cJSON_AddArrayToObject(r, "servos");
  for (int k = 0; k < sc->nservos; k++) {
    const dx_servo *s = &sc->servos[k];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddItemToArray(sv, o);
    cJSON_AddNumberToObject(o, "group", s->group);
    cJSON_AddStringToObject(o, "axis", s->axis ? "y" : "x");
    cJSON_AddNumberToObject(o, "target", s->target);
    cJSON_AddNumberToObject(o, "gain", s->gain);
    cJSON_AddNumberToObject(o, "vmax", s->vmax);
    cJSON_AddNumberToObject(o, "tolerance", s->tolerance);
  }
  const dx_shear *s = &sc->shear;
  cJSON *so = cJSON_AddObjectToObject(r, "shear_box");
  cJSON_AddBoolToObject(so, "enabled", s->enabled);
  cJSON_AddNumberToObject(so, "length", s->length);
  cJSON_AddNumberToObject(so, "height", s->height);
  cJSON_AddNumberToObject(so, "wall_thickness", s->wall_thickness);
  cJSON_AddNumberToObject(so, "gap", s->gap);
  cJSON_AddNumberToObject(so, "compaction_stress", s->compaction_stress);
  cJSON_AddNumberToObject(so, "balance_tolerance", s->balance_tol);
  cJSON_AddNumberToObject(so, "sigma_v", s->sigma_v);
  cJSON_AddNumberToObject(so, "rld_rate", s->rld_rate);
  cJSON_AddNumberToObject(so, "rld_end", s->rld_end);
  cJSON_AddNumberToObject(so, "target_void_ratio", s->target_void_ratio);
  cJSON_AddNumberToObject(so, "void_ratio_tolerance", s->void_ratio_tol);
  cJSON_AddNumberToObject(so, "output_rld", s->output_rld);
  cJSON_AddNumberToObject(so, "inertial_max", s->inertial_max);
  cJSON_AddNumberToObject(so, "compaction_widening", s->compaction_widening);
  cJSON_AddNumberToObject(so, "compaction_friction_max", s->compaction_friction_max);
  cJSON *bo = cJSON_AddObjectToObject(r, "breakage");
  cJSON_AddBoolToObject(bo, "enabled", sc->breakage.enabled);
  cJSON_AddNumberToObject(bo, "min_size", sc->breakage.min_size);
  cJSON *xo = cJSON_AddObjectToObject(r, "xfem");
  cJSON_AddNumberToObject(xo, "interval", (double)sc->breakage.interval);
  cJSON_AddNumberToObject(xo, "mesh_size", sc->breakage.mesh_size);
  cJSON *oo = cJSON_AddObjectToObject(r, "output");
  cJSON_AddStringToObject(oo, "dir", sc->output.dir);
  cJSON_AddNumberToObject(oo, "interval", (double)sc->output.interval);
  cJSON_AddNumberToObject(oo, "snapshot_interval", (double)sc->output.snapshot_interval);
  cJSON_AddBoolToObject(oo, "vtk", sc->output.vtk);
  cJSON_AddBoolToObject(oo, "figures", sc->output.figures);
  return r;
}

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

  char stem[sizeof sc->name];
  file_stem(path, stem, sizeof stem);
  const char *name;
  long seed, threads;
  DX_CHECK(dx_json_string(&top, "name", false, stem, &name, err));
  if (!name[0] || strlen(name) >= sizeof sc->name || strchr(name, '/'))
    return node_fail(doc, cJSON_GetObjectItemCaseSensitive(root, "name"), DX_ERR_SCENE, err,
                     "name: must have 1 to %zu characters and no '/'", sizeof sc->name - 1);
  copy_name(sc->name, sizeof sc->name, name);
  DX_CHECK(dx_json_int(&top, "seed", false, 1, 0, MAX_EXACT, &seed, err));
  DX_CHECK(dx_json_int(&top, "threads", false, 0, 0, 256, &threads, err));
  sc->seed = (uint64_t)seed;
  sc->threads = (int)threads;
  DX_CHECK(dx_json_number(&top, "thickness", false, 1, gt0("m"), &sc->thickness, err));
  const double zero2[2] = {0, 0};
  DX_CHECK(dx_json_vec(&top, "gravity", false, zero2, 2, sc->gravity, err));
  DX_CHECK(read_time(&top, sc, err));
  DX_CHECK(read_contact(&top, sc, err));
  DX_CHECK(read_materials(&top, sc, err));

  cJSON *parr, *warr;
  int np, nw;
  DX_CHECK(dx_json_array(&top, "particles", &parr, &np, err));
  DX_CHECK(dx_json_array(&top, "walls", &warr, &nw, err));
  if (np + nw > 0) {
    sc->bodies = calloc((size_t)(np + nw), sizeof *sc->bodies);
    if (!sc->bodies)
      return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory for %d bodies", path, np + nw);
  }
  DX_CHECK(read_particles(&top, sc, parr, np, err));
  DX_CHECK(read_walls(&top, sc, warr, nw, err));
  DX_CHECK(read_servos(&top, sc, np, err));
  DX_CHECK(read_shear(&top, sc, err));
  DX_CHECK(read_generator(&top, sc, err));
  DX_CHECK(read_breakage_output(&top, sc, err));
  DX_CHECK(dx_json_check_unknown(&top, err));
  if (np == 0 && !sc->gen.enabled)
    return node_fail(doc, root, DX_ERR_SCENE, err,
                     "the scene has no particles: give 'particles' or enable 'generator'");
  sc->json = resolved_json(sc);
  if (!sc->json) return dx_error_set(err, DX_ERR_NOMEM, "%s: out of memory", path);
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
