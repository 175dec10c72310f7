/* engine/input/scene.c and engine/geom/polygon_check.c: a complete scene loads with
 * the values written in it, defaults fill the rest (the values of
 * docs/scene-format.md and Table 3 of the paper), polygons come out CCW,
 * the resolved JSON loads back to the same scene; then one bad scene per
 * rule, each checked for its status and for a message naming the key or
 * index and the rule. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/geom/polygon_check.h"
#include "engine/input/scene.h"
#include "engine/input/scene_keys.h"
#include "harness.h"

#define CONTAINS(msg, s) DX_EXPECT_MSG(strstr((msg), (s)) != NULL, "'%s' not in '%s'", (s), (msg))

/* A minimal valid scene around the given extra top-level keys. */
#define TRI "{\"vertices\": [[0, 0], [1, 0], [0, 1]]}"

static void expect_bad(const char *text, const char *set, dx_status want, const char *s1,
                       const char *s2) {
  dx_scene *sc = NULL;
  dx_error e = {0};
  const char *ov[1] = {set};
  dx_status st = dx_scene_parse("bad.json", text, ov, set ? 1 : 0, &sc, &e);
  DX_EXPECT_MSG(st == want, "status %s, expected %s (message: %s)", dx_status_name(st),
                dx_status_name(want), e.message);
  DX_EXPECT(sc == NULL);
  if (s1) CONTAINS(e.message, s1);
  if (s2) CONTAINS(e.message, s2);
  dx_scene_destroy(sc);
}

static dx_scene *load_ok(const char *path) {
  dx_scene *sc = NULL;
  dx_error e = {0};
  dx_status st = dx_scene_load(path, NULL, 0, &sc, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s: %s", path, e.message);
  return sc;
}

static double signed_area(const dx_scene_body *b) {
  double a = 0;
  for (int i = 0; i < b->nverts; i++) {
    int j = (i + 1) % b->nverts;
    a += b->vx[i] * b->vy[j] - b->vx[j] * b->vy[i];
  }
  return 0.5 * a;
}

DX_TEST(scene_full_file_loads_with_expected_values) {
  dx_scene *sc = load_ok("tests/scenes/full.json");
  if (!sc) return;
  DX_EXPECT(!strcmp(sc->name, "full"));
  DX_EXPECT_INT(sc->seed, 7);
  DX_EXPECT_INT(sc->threads, 2);
  DX_EXPECT_NEAR(sc->thickness, 0.5, 0);
  DX_EXPECT_NEAR(sc->gravity[1], -9.81, 0);
  DX_EXPECT_NEAR(sc->dt_safety, 0.2, 0);
  DX_EXPECT_NEAR(sc->dt, 1e-5, 0);
  DX_EXPECT_INT(sc->steps, 100);
  DX_EXPECT_NEAR(sc->duration, 0.5, 0);
  DX_EXPECT_INT(sc->law, DX_LAW_ENERGY);
  DX_EXPECT_NEAR(sc->skin, 0.01, 0);
  DX_EXPECT_NEAR(sc->overlap_tol, 0.002, 0);
  DX_EXPECT(sc->resolve_overlaps);
  DX_EXPECT_INT(sc->nmaterials, 2);
  /* materials[0] gives only its name: Table 3 defaults */
  const dx_material *m0 = &sc->materials[0], *m1 = &sc->materials[1];
  DX_EXPECT(!strcmp(m0->name, "rock"));
  DX_EXPECT_NEAR(m0->density, 2500, 0);
  DX_EXPECT_NEAR(m0->kn, 2e7, 0);
  DX_EXPECT_NEAR(m0->ks, 2e7, 0);
  DX_EXPECT_NEAR(m0->mu, 0.6, 0);
  DX_EXPECT_NEAR(m0->mu_wall, 0.4, 0);
  DX_EXPECT_NEAR(m0->damping, 0.7, 0);
  DX_EXPECT_NEAR(m0->viscous, 0, 0);
  DX_EXPECT_NEAR(m0->young, 20e9, 0);
  DX_EXPECT_NEAR(m0->poisson, 0.2, 0);
  DX_EXPECT_NEAR(m0->sigma_ci, 30e6, 0);
  DX_EXPECT_NEAR(m0->m_i, 25, 0);
  DX_EXPECT_NEAR(m0->k_ic, 0.2e6, 0);
  DX_EXPECT(!strcmp(m1->name, "steel"));
  DX_EXPECT_NEAR(m1->density, 7800, 0);
  DX_EXPECT_NEAR(m1->kn, 1e9, 0);
  DX_EXPECT_NEAR(m1->ks, 5e8, 0);
  DX_EXPECT_NEAR(m1->mu, 0.3, 0);
  DX_EXPECT_NEAR(m1->mu_wall, 0.2, 0);
  DX_EXPECT_NEAR(m1->damping, 0.5, 0);
  DX_EXPECT_NEAR(m1->viscous, 0.1, 0);
  DX_EXPECT_NEAR(m1->young, 200e9, 0);
  DX_EXPECT_NEAR(m1->poisson, 0.3, 0);
  DX_EXPECT_NEAR(m1->sigma_ci, 250e6, 0);
  DX_EXPECT_NEAR(m1->m_i, 10, 0);
  DX_EXPECT_NEAR(m1->k_ic, 50e6, 0);

  DX_EXPECT_INT(sc->nbodies, 6); /* 3 particles, then 3 walls */
  const dx_scene_body *b = sc->bodies;
  for (int k = 0; k < sc->nbodies; k++) DX_EXPECT_MSG(signed_area(&b[k]) > 0, "body %d not CCW", k);
  DX_EXPECT_NEAR(signed_area(&b[0]), 1, 1e-15);
  DX_EXPECT(!b[0].kinematic && b[0].material == 0);
  /* the CW square [2,0],[2,1],[3,1],[3,0] comes out reversed: [3,0],[3,1],[2,1],[2,0] */
  DX_EXPECT_INT(b[1].nverts, 4);
  DX_EXPECT_NEAR(b[1].vx[0], 3, 0);
  DX_EXPECT_NEAR(b[1].vy[0], 0, 0);
  DX_EXPECT_NEAR(b[1].vx[1], 3, 0);
  DX_EXPECT_NEAR(b[1].vy[1], 1, 0);
  DX_EXPECT_NEAR(b[1].vx[3], 2, 0);
  DX_EXPECT_NEAR(b[1].vy[3], 0, 0);
  DX_EXPECT_NEAR(b[1].vel[0], 1.5, 0);
  DX_EXPECT_NEAR(b[1].vel[1], -2, 0);
  DX_EXPECT_NEAR(b[1].vel[2], 0.25, 0);
  DX_EXPECT_INT(b[1].material, 1); /* "steel" by name */
  DX_EXPECT_INT(b[2].material, 1); /* by index */
  DX_EXPECT_NEAR(signed_area(&b[2]), 0.5, 1e-15);
  /* segment (10,-1) -> (-10,-1), thickness 0.5: the rectangle on its left, below y = -1 */
  DX_EXPECT(b[3].kinematic && !strcmp(b[3].name, "bottom"));
  DX_EXPECT_INT(b[3].motion, DX_MOTION_FIXED);
  DX_EXPECT_INT(b[3].nverts, 4);
  DX_EXPECT_NEAR(signed_area(&b[3]), 20 * 0.5, 1e-12);
  double ymin = INFINITY, ymax = -INFINITY;
  for (int i = 0; i < 4; i++) {
    ymin = fmin(ymin, b[3].vy[i]);
    ymax = fmax(ymax, b[3].vy[i]);
  }
  DX_EXPECT_NEAR(ymax, -1, 1e-15);
  DX_EXPECT_NEAR(ymin, -1.5, 1e-15);
  DX_EXPECT(!strcmp(b[4].name, "top"));
  DX_EXPECT_INT(b[4].motion, DX_MOTION_SERVO);
  DX_EXPECT_INT(b[4].group, 2);
  DX_EXPECT_INT(b[4].material, 1);
  DX_EXPECT(!strcmp(b[5].name, "wall2")); /* default name */
  DX_EXPECT_INT(b[5].motion, DX_MOTION_VELOCITY);
  DX_EXPECT_NEAR(b[5].vel[0], 0.1, 0);
  DX_EXPECT_INT(sc->nservos, 1);
  DX_EXPECT(sc->servos[0].enabled);
  DX_EXPECT_INT(sc->servos[0].group, 2);
  DX_EXPECT_INT(sc->servos[0].axis, 1);
  DX_EXPECT_NEAR(sc->servos[0].target, 1e6, 0);
  DX_EXPECT_NEAR(sc->servos[0].gain, 1e-8, 0);
  DX_EXPECT_NEAR(sc->servos[0].vmax, 0.5, 0);
  DX_EXPECT_NEAR(sc->servos[0].tolerance, 0.05, 0);
  const dx_generator *g = &sc->gen;
  DX_EXPECT(!g->enabled);
  DX_EXPECT_INT(g->count, 50);
  DX_EXPECT_INT(g->shapes, 5);
  DX_EXPECT_INT(g->min_verts, 5);
  DX_EXPECT_INT(g->max_verts, 7);
  DX_EXPECT_NEAR(g->aspect_min, 0.6, 0);
  DX_EXPECT_INT(g->ngrad, 3);
  DX_EXPECT_NEAR(g->grad_size[2], 0.4, 0);
  DX_EXPECT_NEAR(g->grad_pass[1], 40, 0);
  DX_EXPECT_NEAR(g->region[2], 5, 0);
  DX_EXPECT_INT(g->seed, 99);
  DX_EXPECT_INT(g->material, 1);
  const dx_shear *s = &sc->shear;
  DX_EXPECT(!s->enabled);
  DX_EXPECT_NEAR(s->length, 20, 0);
  DX_EXPECT_NEAR(s->height, 10, 0);
  DX_EXPECT_NEAR(s->wall_thickness, 1, 0);
  DX_EXPECT_NEAR(s->gap, 0.1, 0);
  DX_EXPECT_NEAR(s->compaction_stress, 1e6, 0);
  DX_EXPECT_NEAR(s->balance_tol, 2e-3, 0);
  DX_EXPECT_NEAR(s->sigma_v, 3e6, 0);
  DX_EXPECT_NEAR(s->rld_rate, 0.01, 0);
  DX_EXPECT_NEAR(s->rld_end, 0.2, 0);
  DX_EXPECT_NEAR(s->target_void_ratio, 0, 0);
  DX_EXPECT_NEAR(s->void_ratio_tol, 0.02, 0);
  DX_EXPECT_NEAR(s->output_rld, 0.002, 0);
  DX_EXPECT_NEAR(s->inertial_max, 2e-3, 0);
  DX_EXPECT(sc->breakage.enabled);
  DX_EXPECT_NEAR(sc->breakage.min_size, 0.05, 0);
  DX_EXPECT_INT(sc->breakage.interval, 50);
  DX_EXPECT_NEAR(sc->breakage.mesh_size, 0.1, 0);
  DX_EXPECT(!strcmp(sc->output.dir, "/tmp/dx-full"));
  DX_EXPECT_INT(sc->output.interval, 10);
  DX_EXPECT_INT(sc->output.snapshot_interval, 20);
  DX_EXPECT(!sc->output.vtk && !sc->output.figures);
  dx_scene_destroy(sc);
}

DX_TEST(scene_defaults_fill_every_field) {
  dx_scene *sc = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(dx_scene_parse("dir/tiny.json", "{\"particles\": [" TRI "]}", NULL, 0, &sc, &e),
                DX_OK);
  if (!sc) return;
  DX_EXPECT(!strcmp(sc->name, "tiny")); /* the file stem */
  DX_EXPECT(!strcmp(sc->output.dir, "results/tiny"));
  DX_EXPECT_INT(sc->seed, 1);
  DX_EXPECT_INT(sc->threads, 0);
  DX_EXPECT_NEAR(sc->thickness, 1, 0);
  DX_EXPECT_NEAR(sc->gravity[0], 0, 0);
  DX_EXPECT_NEAR(sc->gravity[1], 0, 0);
  DX_EXPECT_NEAR(sc->dt_safety, 0.1, 0);
  DX_EXPECT_NEAR(sc->dt, 0, 0);
  DX_EXPECT_INT(sc->law, DX_LAW_POLY);
  DX_EXPECT_NEAR(sc->overlap_tol, 1e-3, 0);
  DX_EXPECT(!sc->resolve_overlaps);
  DX_EXPECT_INT(sc->nmaterials, 1);
  DX_EXPECT(!strcmp(sc->materials[0].name, "rock"));
  DX_EXPECT_NEAR(sc->materials[0].kn, 2e7, 0);
  DX_EXPECT_INT(sc->nbodies, 1);
  DX_EXPECT_INT(sc->nservos, 0);
  DX_EXPECT_INT(sc->gen.count, 1000);
  DX_EXPECT_INT(sc->gen.shapes, 20);
  DX_EXPECT_INT(sc->gen.min_verts, 4);
  DX_EXPECT_INT(sc->gen.max_verts, 8);
  DX_EXPECT_NEAR(sc->gen.aspect_min, 0.5, 0);
  DX_EXPECT_INT(sc->gen.seed, 1); /* the scene seed */
  DX_EXPECT_NEAR(sc->shear.length, 18, 0);
  DX_EXPECT_NEAR(sc->shear.height, 9, 0);
  DX_EXPECT_NEAR(sc->shear.sigma_v, 2e6, 0);
  DX_EXPECT_NEAR(sc->shear.rld_rate, 0.005, 0);
  DX_EXPECT_NEAR(sc->shear.rld_end, 0.18, 0);
  DX_EXPECT_NEAR(sc->shear.target_void_ratio, 0.2, 0);
  DX_EXPECT_NEAR(sc->shear.output_rld, 0.001, 0);
  DX_EXPECT(!sc->breakage.enabled);
  DX_EXPECT_INT(sc->breakage.interval, 100);
  DX_EXPECT_NEAR(sc->breakage.mesh_size, 0.1, 0);
  DX_EXPECT_INT(sc->output.interval, 1000);
  DX_EXPECT(sc->output.vtk && sc->output.figures);
  dx_scene_destroy(sc);
}

DX_TEST(scene_overrides_change_values_before_validation) {
  dx_scene *sc = NULL;
  dx_error e = {0};
  const char *ov[] = {"materials[0].kn=5e6", "breakage.enabled=true", "name=renamed"};
  DX_EXPECT_INT(dx_scene_parse("o.json", "{\"materials\": [{}], \"particles\": [" TRI "]}", ov, 3,
                               &sc, &e),
                DX_OK);
  if (!sc) return;
  DX_EXPECT_NEAR(sc->materials[0].kn, 5e6, 0);
  DX_EXPECT(sc->breakage.enabled);
  DX_EXPECT(!strcmp(sc->name, "renamed"));
  DX_EXPECT(!strcmp(sc->output.dir, "results/renamed"));
  dx_scene_destroy(sc);
}

/* The resolved JSON is itself a valid scene and loads back to the same one. */
DX_TEST(scene_resolved_json_round_trips) {
  dx_scene *a = load_ok("tests/scenes/full.json");
  if (!a) return;
  char *text = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(dx_scene_to_json(a, &text, &e), DX_OK);
  DX_EXPECT(text && strstr(text, "\"k_ic\":") && strstr(text, "\"dt_safety\":"));
  dx_scene *b = NULL;
  DX_EXPECT_INT(dx_scene_parse("tests/scenes/full.json", text, NULL, 0, &b, &e), DX_OK);
  if (b) {
    DX_EXPECT_INT(b->nbodies, a->nbodies);
    DX_EXPECT(!memcmp(a->bodies, b->bodies, sizeof *a->bodies * (size_t)a->nbodies));
    DX_EXPECT(!memcmp(a->materials, b->materials, sizeof a->materials));
    DX_EXPECT(!memcmp(&a->gen, &b->gen, offsetof(dx_generator, nuser_shapes)));
    DX_EXPECT_INT(b->gen.nuser_shapes, a->gen.nuser_shapes);
    DX_EXPECT(!memcmp(a->servos, b->servos, sizeof a->servos));
    DX_EXPECT(!memcmp(&a->shear, &b->shear, sizeof a->shear));
    DX_EXPECT(!memcmp(&a->breakage, &b->breakage, sizeof a->breakage));
    DX_EXPECT(!memcmp(&a->output, &b->output, sizeof a->output));
    DX_EXPECT(a->dt == b->dt && a->skin == b->skin && a->seed == b->seed && a->law == b->law);
    /* and a changed value does show: the comparison can fail */
    b->bodies[1].vx[0] += 1e-12;
    DX_EXPECT(memcmp(a->bodies, b->bodies, sizeof *a->bodies * (size_t)a->nbodies) != 0);
  }
  free(text);
  dx_scene_destroy(a);
  dx_scene_destroy(b);
}

/* ---- every row of the key tables round-trips ------------------------- */

/* Values for the rows a generic pick cannot serve: rows with hooks (names,
 * folders, cross-key rules) and the bodies, and servo groups, which must
 * name the servo walls given here.  json[1] is for the second element of a
 * list. */
static const struct {
  const char *path;
  const char *json[2];
} rt_values[] = {
  {"name", {"\"roundtrip\""}},
  {"materials[].name", {"\"granite\"", "\"steel\""}},
  {"particles",
   {"[{\"vertices\": [[2, 0], [2, 1], [3, 1], [3, 0]], \"velocity\": [1.5, -2], \"omega\": 0.25, "
    "\"material\": \"steel\"}, {\"vertices\": [[0, 0], [1, 0], [0, 1]], \"material\": 0}]"}},
  {"walls",
   {"[{\"name\": \"floor\", \"segment\": {\"from\": [10, -1], \"to\": [-10, -1], "
    "\"thickness\": 0.5}, \"material\": 1}, "
    "{\"name\": \"top\", \"vertices\": [[-10, 5], [10, 5], [10, 6], [-10, 6]], "
    "\"motion\": \"servo\", \"group\": 2}, "
    "{\"name\": \"left\", \"vertices\": [[-11, -2], [-10, -2], [-10, 6]], "
    "\"motion\": \"servo\", \"group\": 3}, "
    "{\"vertices\": [[11, -2], [12, -2], [12, 6]], \"motion\": \"velocity\", "
    "\"velocity\": [0.1, 0], \"omega\": 0.5, \"group\": 4}]"}},
  {"servos[].group", {"2", "3"}},
  {"generator.max_vertices", {"11"}},
  {"generator.gradation", {"{\"size\": [0.1, 0.2, 0.4], \"passing\": [0, 40, 100]}"}},
  /* "" is "no file"; the files themselves: tests/test_generate.c */
  {"generator.gradation_file", {"\"\""}},
  {"generator.shapes_file", {"\"\""}},
  {"generator.shape_polygons", {"[[[0, 0], [1, 0], [0, 1]], [[0, 0], [0, 1], [2, 1], [2, 0]]]"}},
  {"generator.region", {"[-5, 0, 5, 4]"}},
  {"generator.seed", {"99"}},
  {"generator.material", {"\"steel\""}},
  {"output.dir", {"\"/tmp/dx-roundtrip\""}},
};
#define RT_NVALUES (int)(sizeof rt_values / sizeof rt_values[0])

/* An in-range value of a row that is not its default; salt varies it from
 * row to row. */
static double rt_pick_double(const dx_scene_key *k, int salt) {
  double v;
  if (isfinite(k->lo) && isfinite(k->hi)) {
    v = k->lo + (0.3 + 0.05 * (salt % 8)) * (k->hi - k->lo);
    if (v == k->def) v = k->lo + 0.8 * (k->hi - k->lo);
  } else if (isfinite(k->lo)) {
    v = (k->def > k->lo ? k->def : k->lo + 1) * (1.5 + 0.01 * (salt % 10));
  } else {
    v = k->def + 1.5 + 0.01 * salt;
  }
  return v;
}
static long rt_pick_int(const dx_scene_key *k, int salt) {
  long v = (long)k->def + 1 + salt % 3;
  if (isfinite(k->hi) && v > (long)k->hi) v = (long)k->def - 1;
  return v;
}

typedef struct rt_build {
  bool used[RT_NVALUES];
  int salt;
} rt_build;

static void rt_fill(cJSON *obj, const dx_scene_table *t, const char *path, int elem, rt_build *rb);

static cJSON *rt_value(const dx_scene_key *k, const char *path, int elem, rt_build *rb) {
  for (int i = 0; i < RT_NVALUES; i++)
    if (!strcmp(rt_values[i].path, path)) {
      rb->used[i] = true;
      return cJSON_Parse(rt_values[i].json[elem && rt_values[i].json[1] ? 1 : 0]);
    }
  int salt = rb->salt++;
  bool value_kind = k->kind != DX_KEY_OBJECT && k->kind != DX_KEY_LIST;
  DX_EXPECT_MSG(!(k->kind == DX_KEY_CUSTOM || (k->read && value_kind)),
                "row %s has a hook: give it a value in rt_values", path);
  switch (k->kind) {
  case DX_KEY_DOUBLE:
    return cJSON_CreateNumber(rt_pick_double(k, salt));
  case DX_KEY_INT:
    return cJSON_CreateNumber((double)rt_pick_int(k, salt));
  case DX_KEY_BOOL:
    return cJSON_CreateBool(k->def == 0);
  case DX_KEY_ENUM:
    return cJSON_CreateString(k->choices[k->def == 0 ? 1 : 0]);
  case DX_KEY_STRING: {
    char s[32];
    snprintf(s, sizeof s, "s%d", salt);
    return cJSON_CreateString(s);
  }
  case DX_KEY_VEC: {
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; i < k->size / sizeof(double); i++)
      cJSON_AddItemToArray(a, cJSON_CreateNumber(k->def_vec[i] + 1.5 + (double)i + 0.01 * salt));
    return a;
  }
  case DX_KEY_OBJECT: {
    cJSON *o = cJSON_CreateObject();
    rt_fill(o, k->sub, path, elem, rb);
    return o;
  }
  case DX_KEY_LIST: {
    cJSON *a = cJSON_CreateArray();
    char sub[160];
    DX_EXPECT(snprintf(sub, sizeof sub, "%s[]", path) < (int)sizeof sub);
    for (int e = 0; e < 2; e++) {
      cJSON *o = cJSON_CreateObject();
      rt_fill(o, k->sub, sub, e, rb);
      cJSON_AddItemToArray(a, o);
    }
    return a;
  }
  case DX_KEY_CUSTOM:
    break;
  }
  return NULL;
}

static void rt_fill(cJSON *obj, const dx_scene_table *t, const char *path, int elem, rt_build *rb) {
  for (int i = 0; i < t->n; i++) {
    const dx_scene_key *k = &t->keys[i];
    char p[160];
    DX_EXPECT(snprintf(p, sizeof p, "%s%s%s", path, path[0] ? "." : "", k->name) < (int)sizeof p);
    cJSON *v = rt_value(k, p, elem, rb);
    DX_EXPECT_MSG(v != NULL, "no value for %s", p);
    if (v) cJSON_AddItemToObject(obj, k->name, v);
  }
}

/* The fields of every value row of a scene, in table order: the element
 * structs of the lists as the loader fills them. */
typedef struct rt_fields {
  int n;
  char path[256][64];
  unsigned char *at[256];
  size_t size[256];
} rt_fields;

static void rt_collect(const dx_scene_table *t, void *base, const char *path, rt_fields *f) {
  for (int i = 0; i < t->n; i++) {
    const dx_scene_key *k = &t->keys[i];
    char p[64];
    DX_EXPECT(snprintf(p, sizeof p, "%s%s%s", path, path[0] ? "." : "", k->name) < (int)sizeof p);
    if (k->kind == DX_KEY_CUSTOM) continue; /* the bodies, the gradation: compared whole */
    if (k->kind == DX_KEY_OBJECT) {
      rt_collect(k->sub, base, p, f);
      continue;
    }
    if (k->kind == DX_KEY_LIST) {
      for (int e = 0; e < dx_scene_key_count(k, base); e++) {
        char pe[64];
        DX_EXPECT(snprintf(pe, sizeof pe, "%s[%d]", p, e) < (int)sizeof pe);
        rt_collect(k->sub, dx_scene_key_element(k, base, e), pe, f);
      }
      continue;
    }
    if (f->n == 256) {
      DX_EXPECT_MSG(false, "more than 256 rows");
      return;
    }
    DX_EXPECT(snprintf(f->path[f->n], sizeof f->path[0], "%s", p) < (int)sizeof f->path[0]);
    f->at[f->n] = (unsigned char *)base + k->offset;
    f->size[f->n] = k->size;
    f->n++;
  }
}

/* Rows whose fields differ; the first one's path in *first. */
static int rt_diff(const rt_fields *a, const rt_fields *b, const char **first) {
  int n = 0;
  *first = "";
  for (int i = 0; i < a->n && i < b->n; i++)
    if (memcmp(a->at[i], b->at[i], a->size[i]) != 0 && n++ == 0) *first = a->path[i];
  return n + abs(a->n - b->n);
}

DX_TEST(scene_every_table_key_round_trips) {
  const dx_scene_table *top = dx_scene_keys();
  /* the resolved JSON's order is a permutation of the rows */
  bool seen[64] = {false};
  DX_EXPECT(top->n <= 64);
  for (int i = 0; top->json_order && i < top->n && top->n <= 64; i++) {
    int r = top->json_order[i];
    DX_EXPECT_MSG(r >= 0 && r < top->n && !seen[r], "json_order[%d] = %d", i, r);
    if (r >= 0 && r < top->n) seen[r] = true;
  }

  /* a scene giving every row a value that is in range and not the default */
  rt_build rb = {{false}, 0};
  cJSON *root = cJSON_CreateObject();
  rt_fill(root, top, "", 0, &rb);
  for (int i = 0; i < RT_NVALUES; i++)
    DX_EXPECT_MSG(rb.used[i], "rt_values: %s is no row", rt_values[i].path);
  char *text = cJSON_Print(root);
  cJSON_Delete(root);
  dx_scene *a = NULL, *b = NULL, *d = NULL;
  dx_error e = {0};
  DX_EXPECT_MSG(dx_scene_parse("rt.json", text, NULL, 0, &a, &e) == DX_OK, "%s\n%s", e.message,
                text);
  /* the defaults, with one servo to compare the servo rows against */
  DX_EXPECT_MSG(dx_scene_parse("rt.json",
                               "{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, -2], "
                               "[1, -2], [1, -1]], \"motion\": \"servo\", \"group\": 1}], "
                               "\"servos\": [{\"group\": 1}]}",
                               NULL, 0, &d, &e) == DX_OK,
                "%s", e.message);
  free(text);
  if (!a || !d) goto done;
  static rt_fields fa, fb, fd;
  fa.n = fb.n = fd.n = 0;
  rt_collect(top, a, "", &fa);
  DX_EXPECT_INT(a->nmaterials, 2);
  DX_EXPECT_INT(a->nservos, 2);
  DX_EXPECT_MSG(fa.n > 80, "%d value rows", fa.n);

  /* every value landed in a field of its own: no two rows share bytes */
  for (int i = 0; i < fa.n; i++)
    for (int j = i + 1; j < fa.n; j++)
      DX_EXPECT_MSG(fa.at[i] + fa.size[i] <= fa.at[j] || fa.at[j] + fa.size[j] <= fa.at[i],
                    "%s and %s share a field", fa.path[i], fa.path[j]);
  /* and is not the default (the list elements against the first default one) */
  rt_collect(top, d, "", &fd);
  for (int i = 0; i < fa.n; i++) {
    const char *p = fa.path[i];
    bool found = false;
    for (int j = 0; j < fd.n; j++) {
      /* materials[1].kn -> materials[0].kn */
      char q[64];
      DX_EXPECT(snprintf(q, sizeof q, "%s", p) < (int)sizeof q);
      char *br = strstr(q, "[1]");
      if (br) br[1] = '0';
      if (strcmp(fd.path[j], q)) continue;
      found = true;
      DX_EXPECT_MSG(memcmp(fa.at[i], fd.at[j], fa.size[i]) != 0, "%s: the default", p);
    }
    DX_EXPECT_MSG(found, "%s: not in the defaults scene", p);
  }

  /* resolved JSON -> scene again: every row equal, the rest too */
  char *json = NULL, *json2 = NULL;
  DX_EXPECT_INT(dx_scene_to_json(a, &json, &e), DX_OK);
  DX_EXPECT_MSG(dx_scene_parse("rt.json", json, NULL, 0, &b, &e) == DX_OK, "%s", e.message);
  if (b) {
    rt_collect(top, b, "", &fb);
    const char *first;
    DX_EXPECT_MSG(rt_diff(&fa, &fb, &first) == 0, "%s differs after the round trip", first);
    DX_EXPECT_INT(b->nbodies, a->nbodies);
    if (b->nbodies == a->nbodies)
      DX_EXPECT(!memcmp(a->bodies, b->bodies, sizeof *a->bodies * (size_t)a->nbodies));
    /* the generator's fields, then its given shapes by value (they are on the heap) */
    DX_EXPECT(!memcmp(&a->gen, &b->gen, offsetof(dx_generator, nuser_shapes)));
    DX_EXPECT_INT(b->gen.nuser_shapes, 2);
    if (a->gen.nuser_shapes == 2 && b->gen.nuser_shapes == 2) {
      DX_EXPECT(!memcmp(a->gen.user_begin, b->gen.user_begin, 3 * sizeof(int32_t)));
      DX_EXPECT(!memcmp(a->gen.user_x, b->gen.user_x, 7 * sizeof(double)));
      DX_EXPECT(!memcmp(a->gen.user_y, b->gen.user_y, 7 * sizeof(double)));
      double area2 = 0; /* the clockwise one stored counter-clockwise */
      for (int v = 3; v < 7; v++) {
        int w = v == 6 ? 3 : v + 1;
        area2 += b->gen.user_x[v] * b->gen.user_y[w] - b->gen.user_x[w] * b->gen.user_y[v];
      }
      DX_EXPECT_NEAR(area2, 4, 1e-12);
    }
    DX_EXPECT(!memcmp(a->materials, b->materials, sizeof a->materials));
    DX_EXPECT(!memcmp(a->servos, b->servos, sizeof a->servos));
    DX_EXPECT(!memcmp(&a->shear, &b->shear, sizeof a->shear));
    DX_EXPECT(!memcmp(&a->breakage, &b->breakage, sizeof a->breakage));
    DX_EXPECT(!memcmp(&a->output, &b->output, sizeof a->output));
    DX_EXPECT_INT(dx_scene_to_json(b, &json2, &e), DX_OK);
    DX_EXPECT(json && json2 && !strcmp(json, json2));
    /* the comparison sees a change in any one row, and only there */
    for (int i = 0; i < fb.n; i++) {
      fb.at[i][0] ^= 1;
      DX_EXPECT_MSG(rt_diff(&fa, &fb, &first) == 1 && !strcmp(first, fb.path[i]),
                    "a change in %s shows as %s", fb.path[i], first);
      fb.at[i][0] ^= 1;
    }
  }
  free(json);
  free(json2);
done:
  dx_scene_destroy(a);
  dx_scene_destroy(b);
  dx_scene_destroy(d);
}

DX_TEST(scene_examples_load) {
  const char *files[] = {"scenes/examples/falling-box.json", "scenes/examples/two-particles.json"};
  for (int k = 0; k < 2; k++) {
    dx_scene *sc = load_ok(files[k]);
    DX_EXPECT(sc && sc->nbodies >= 2);
    dx_scene_destroy(sc);
  }
}

/* ---- one bad scene per rule ------------------------------------------ */

DX_TEST(bad_unknown_keys) {
  expect_bad("{\"particles\": [" TRI "], \"gravty\": [0, -9.81]}", NULL, DX_ERR_SCENE,
             "unknown key 'gravty' in the top level", "gravity");
  expect_bad("{\"materials\": [{\"kn_\": 1}], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "unknown key 'kn_' in materials[0]", "known: name, density, kn, ks");
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 0], [0, 1]], \"mass\": 1}]}", NULL,
             DX_ERR_SCENE, "unknown key 'mass' in particles[0]", NULL);
  expect_bad("{\"particles\": [" TRI "], \"time\": {\"dtt\": 1}}", NULL, DX_ERR_SCENE,
             "unknown key 'dtt' in time", "dt_safety");
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"segment\": {\"from\": [0, 0], \"to\": [1, 0], "
             "\"thickness\": 1, \"width\": 2}}]}",
             NULL, DX_ERR_SCENE, "unknown key 'width' in walls[0].segment", NULL);
}

DX_TEST(bad_types_and_missing_keys) {
  expect_bad("{\"particles\": [" TRI "], \"thickness\": \"1\"}", NULL, DX_ERR_SCENE,
             "bad.json:1:", "thickness: expected a number (> 0 m), got a string");
  expect_bad("{\"particles\": [" TRI "], \"breakage\": {\"enabled\": 1}}", NULL, DX_ERR_SCENE,
             "breakage.enabled: expected true or false", NULL);
  expect_bad("{\"particles\": [" TRI "], \"contact\": {\"law\": \"hertz\"}}", NULL, DX_ERR_SCENE,
             "contact.law: must be one of \"poly\", \"energy\", got \"hertz\"", NULL);
  expect_bad("{\"particles\": [" TRI "], \"seed\": 1.5}", NULL, DX_ERR_SCENE,
             "seed: must be an integer >= 0, got 1.5", NULL);
  expect_bad("{\"particles\": [" TRI ", {\"velocity\": [1, 0]}]}", NULL, DX_ERR_SCENE,
             "particles[1]: missing required key 'vertices'", NULL);
  expect_bad("{\"particles\": [" TRI "], \"servos\": [{\"axis\": \"y\"}]}", NULL, DX_ERR_SCENE,
             "servos[0]: missing required key 'group'", NULL);
  expect_bad("{\"particles\": [[0, 1]]}", NULL, DX_ERR_SCENE,
             "particles[0]: expected an object, got an array", NULL);
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 0], [0, \"1\"]]}]}", NULL, DX_ERR_SCENE,
             "particles[0].vertices[2]: expected [x, y]", NULL);
  expect_bad("[1, 2]", NULL, DX_ERR_SCENE, "a scene is a JSON object", NULL);
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 0], [0, 1]], \"material\": "
             "\"granite\"}]}",
             NULL, DX_ERR_SCENE, "particles[0].material: no material named 'granite'",
             "materials: rock");
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 0], [0, 1]], \"material\": 1}]}", NULL,
             DX_ERR_SCENE, "particles[0].material: must be an integer in [0, 0], got 1", NULL);
}

DX_TEST(bad_material_values) {
  expect_bad("{\"materials\": [{\"density\": 0}], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "materials[0].density: must be > 0 kg/m^3, got 0", NULL);
  expect_bad("{\"materials\": [{}, {\"density\": -2500}], \"particles\": [" TRI "]}", NULL,
             DX_ERR_SCENE, "materials[1].density: must be > 0 kg/m^3, got -2500", NULL);
  expect_bad("{\"materials\": [{}, {\"kn\": -5}], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "bad.json:1:", "materials[1].kn: must be > 0 N/m, got -5");
  expect_bad("{\"materials\": [{\"kn\": 0}], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "materials[0].kn: must be > 0 N/m, got 0", NULL);
  expect_bad("{\"materials\": [{\"ks\": -1}], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "materials[0].ks: must be >= 0 N/m, got -1", NULL);
  expect_bad("{\"materials\": [{\"damping\": 1}], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "materials[0].damping: must be in [0, 1), got 1", NULL);
  expect_bad("{\"materials\": [{\"poisson\": 0.5}], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "materials[0].poisson: must be in [0, 0.5), got 0.5", NULL);
  expect_bad("{\"materials\": [{\"name\": \"a\"}, {\"name\": \"a\"}], \"particles\": [" TRI "]}",
             NULL, DX_ERR_SCENE, "materials[1].name: 'a' is already the name of materials[0]", NULL);
  expect_bad("{\"materials\": [], \"particles\": [" TRI "]}", NULL, DX_ERR_SCENE,
             "materials: empty", NULL);
}

DX_TEST(bad_nan_via_set) {
  expect_bad("{\"materials\": [{}], \"particles\": [" TRI "]}", "materials[0].kn=nan", DX_ERR_SCENE,
             "bad.json (--set materials[0].kn=nan): materials[0].kn: must be finite, got nan", NULL);
  expect_bad("{\"particles\": [" TRI "]}", "gravity=[0, -inf]", DX_ERR_SCENE,
             "gravity[1]", "must be finite");
  expect_bad("{\"particles\": [" TRI "]}", "particles[0].vertices[1]=[nan, 0]", DX_ERR_SCENE,
             "particles[0].vertices[1]: must be finite", NULL);
  expect_bad("{\"particles\": [" TRI "]}", "particles[3].omega=1", DX_ERR_SCENE,
             "index 3 out of range", NULL);
  /* a --set of an unknown key is caught like a typo in the file */
  expect_bad("{\"particles\": [" TRI "]}", "contact.lw=poly", DX_ERR_SCENE,
             "unknown key 'lw' in contact", NULL);
}

DX_TEST(bad_geometry) {
  /* dart: vertex 2 at (1, 0.5) turns clockwise */
  expect_bad("{\"particles\": [" TRI ", {\"vertices\": [[0, 0], [2, 0], [1, 0.5], [2, 2], [0, 2]]}]}",
             NULL, DX_ERR_GEOMETRY, "particles[1]: not convex (turn at vertex 2 is clockwise)", NULL);
  /* the same dart given clockwise: the message still names input vertex 2 */
  expect_bad("{\"particles\": [{\"vertices\": [[0, 2], [2, 2], [1, 0.5], [2, 0], [0, 0]]}]}", NULL,
             DX_ERR_GEOMETRY, "particles[0]: not convex (turn at vertex 2 is clockwise)", NULL);
  dx_scene *sc = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(dx_scene_load("tests/scenes/bad-star.json", NULL, 0, &sc, &e), DX_ERR_GEOMETRY);
  CONTAINS(e.message, "tests/scenes/bad-star.json:5:19: particles[0]: self-intersecting");
  CONTAINS(e.message, "2 times");
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 0], [1, 0], [0, 1]]}]}", NULL,
             DX_ERR_GEOMETRY, "particles[0]: repeated vertex (vertices 1 and 2 coincide", NULL);
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 1], [2, 2]]}]}", NULL, DX_ERR_GEOMETRY,
             "particles[0]: degenerate: zero area", NULL);
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 0], [2, 0], [2, 1], [0, 1]]}]}", NULL,
             DX_ERR_GEOMETRY, "particles[0]: vertex 1 is collinear with its neighbours", NULL);
  expect_bad("{\"particles\": [{\"vertices\": [[0, 0], [1, 0]]}]}", NULL, DX_ERR_GEOMETRY,
             "particles[0]: too few vertices", NULL);
  /* 33 vertices on a circle: convex, but one more than DX_MAX_VERTS */
  char text[4096];
  int used = snprintf(text, sizeof text, "{\"particles\": [{\"vertices\": [");
  for (int k = 0; k <= DX_MAX_VERTS; k++)
    used += snprintf(text + used, sizeof text - (size_t)used, "%s[%.17g, %.17g]", k ? ", " : "",
                     cos(6.283185307179586 * k / (DX_MAX_VERTS + 1)),
                     sin(6.283185307179586 * k / (DX_MAX_VERTS + 1)));
  snprintf(text + used, sizeof text - (size_t)used, "]}]}");
  expect_bad(text, NULL, DX_ERR_GEOMETRY, "particles[0]: too many vertices: 33", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, 0], [1, 0], [1, 1], [0.9, 0.1]]}]}",
             NULL, DX_ERR_GEOMETRY, "walls[0]: not convex", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"segment\": {\"from\": [1, 1], \"to\": [1, 1], "
             "\"thickness\": 1}}]}",
             NULL, DX_ERR_GEOMETRY, "walls[0].segment: 'from' and 'to' coincide", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"segment\": {\"from\": [0, 0], \"to\": [1, 0], "
             "\"thickness\": 0}}]}",
             NULL, DX_ERR_SCENE, "walls[0].segment.thickness: must be > 0 m, got 0", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, 0], [1, 0], [0, 1]], "
             "\"segment\": {\"from\": [0, 0], \"to\": [1, 0], \"thickness\": 1}}]}",
             NULL, DX_ERR_SCENE, "walls[0]: give exactly one of 'vertices' and 'segment' (got both)",
             NULL);
}

DX_TEST(bad_files) {
  dx_scene *sc = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(dx_scene_load("tests/scenes/does-not-exist.json", NULL, 0, &sc, &e), DX_ERR_IO);
  CONTAINS(e.message, "tests/scenes/does-not-exist.json");
  CONTAINS(e.message, "No such file or directory");
  DX_EXPECT(sc == NULL);
  /* the '{' of the second particle at line 5, column 5, where ',' was due */
  DX_EXPECT_INT(dx_scene_load("tests/scenes/bad-syntax.json", NULL, 0, &sc, &e), DX_ERR_PARSE);
  CONTAINS(e.message, "tests/scenes/bad-syntax.json:5:5:");
}

DX_TEST(bad_servos_and_walls) {
  expect_bad("{\"particles\": [" TRI "], \"servos\": [{\"group\": 1}]}", NULL, DX_ERR_SCENE,
             "servos[0]: group 1 has no wall with motion \"servo\"", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, -2], [1, -2], [1, -1]], "
             "\"motion\": \"servo\", \"group\": 2}]}",
             NULL, DX_ERR_SCENE, "walls[0]: motion \"servo\" but no servo drives group 2", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, -2], [1, -2], [1, -1]], "
             "\"motion\": \"servo\"}]}",
             NULL, DX_ERR_SCENE, "walls[0]: motion \"servo\" needs a group >= 1", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, -2], [1, -2], [1, -1]], "
             "\"velocity\": [0, 1]}]}",
             NULL, DX_ERR_SCENE, "walls[0]: motion \"fixed\" but velocity/omega nonzero", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, -2], [1, -2], [1, -1]], "
             "\"motion\": \"servo\", \"group\": 2}], \"servos\": [{\"group\": 2}, {\"group\": 2}]}",
             NULL, DX_ERR_SCENE, "servos[1]: group 2 already has a servo", NULL);
  expect_bad("{\"particles\": [" TRI "], \"servos\": [{\"group\": 1}, {\"group\": 2}, {\"group\": 3}, "
             "{\"group\": 4}, {\"group\": 5}]}",
             NULL, DX_ERR_SCENE, "servos: 5 servos (at most 4)", NULL);
  expect_bad("{\"particles\": [" TRI "], \"walls\": [{\"vertices\": [[0, -2], [1, -2], [1, -1]], "
             "\"motion\": \"servo\", \"group\": 2}], \"servos\": [{\"group\": 2, \"tolerance\": 1}]}",
             NULL, DX_ERR_SCENE, "servos[0].tolerance: must be in (0, 1), got 1", NULL);
}

#define GEN(grad) "{\"generator\": {\"enabled\": true, \"region\": [0, 0, 10, 10], \"gradation\": " grad "}}"

DX_TEST(bad_generator_and_gradation) {
  dx_scene *sc = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(dx_scene_parse("g.json", GEN("{\"size\": [0.1, 0.3], \"passing\": [0, 100]}"), NULL,
                               0, &sc, &e),
                DX_OK);
  if (sc) {
    DX_EXPECT(sc->gen.enabled && sc->gen.ngrad == 2 && sc->nbodies == 0);
    DX_EXPECT_NEAR(sc->gen.grad_size[1], 0.3, 0);
  }
  dx_scene_destroy(sc);
  expect_bad(GEN("{\"size\": [0.1, 0.2, 0.3], \"passing\": [0, 60, 50]}"), NULL, DX_ERR_SCENE,
             "generator.gradation.passing[2]: percent passing must not decrease, got 50 after 60",
             NULL);
  expect_bad(GEN("{\"size\": [0.1, 0.2], \"passing\": [0, 90]}"), NULL, DX_ERR_SCENE,
             "generator.gradation.passing[1]: the last value must be 100", NULL);
  expect_bad(GEN("{\"size\": [0.2, 0.1], \"passing\": [0, 100]}"), NULL, DX_ERR_SCENE,
             "generator.gradation.size[1]: sizes must increase", NULL);
  expect_bad(GEN("{\"size\": [0, 0.1], \"passing\": [0, 100]}"), NULL, DX_ERR_SCENE,
             "generator.gradation.size[0]: must be > 0 m, got 0", NULL);
  expect_bad(GEN("{\"size\": [0.1, 0.2, 0.3], \"passing\": [0, 100]}"), NULL, DX_ERR_SCENE,
             "generator.gradation: 'size' has 3 values but 'passing' has 2", NULL);
  expect_bad(GEN("{\"size\": [0.1, 0.2], \"passing\": [-1, 100]}"), NULL, DX_ERR_SCENE,
             "generator.gradation.passing[0]: must be in [0, 100]", NULL);
  expect_bad(GEN("{\"size\": [0.1, 0.2]}"), NULL, DX_ERR_SCENE,
             "generator.gradation: missing required key 'passing'", NULL);
  expect_bad("{\"generator\": {\"enabled\": true, \"region\": [0, 0, 1, 1]}}", NULL, DX_ERR_SCENE,
             "generator: missing required key 'gradation'", NULL);
  expect_bad("{\"generator\": {\"enabled\": true, \"gradation\": {\"size\": [0.1, 0.2], "
             "\"passing\": [0, 100]}}}",
             NULL, DX_ERR_SCENE, "generator: missing required key 'region'", NULL);
  expect_bad(GEN("{\"size\": [0.1, 0.2], \"passing\": [0, 100]}"), "generator.region=[0, 0, -1, 1]",
             DX_ERR_SCENE, "generator.region: needs xmax > xmin", NULL);
  expect_bad(GEN("{\"size\": [0.1, 0.2], \"passing\": [0, 100]}"), "generator.max_vertices=3",
             DX_ERR_SCENE, "generator.max_vertices: must be an integer in [4, 12], got 3", NULL);
  /* with the shear box, the box is the region */
  DX_EXPECT_INT(dx_scene_parse("g.json",
                               "{\"shear_box\": {\"enabled\": true}, \"generator\": {\"enabled\": true, "
                               "\"gradation\": {\"size\": [0.1, 0.2], \"passing\": [0, 100]}}}",
                               NULL, 0, &sc, &e),
                DX_OK);
  dx_scene_destroy(sc);
  expect_bad("{\"generator\": {\"enabled\": false}}", NULL, DX_ERR_SCENE,
             "the scene has no particles: give 'particles' or enable 'generator'", NULL);
  expect_bad("{}", NULL, DX_ERR_SCENE, "no particles", NULL);
}

DX_TEST(polygon_check_direct) {
  double ox[DX_MAX_VERTS], oy[DX_MAX_VERTS];
  char why[256] = "";
  /* far from the origin, rotated: still a valid square */
  double c = cos(0.3), s = sin(0.3), x[4], y[4];
  const double ux[4] = {0, 1, 1, 0}, uy[4] = {0, 0, 1, 1};
  for (int i = 0; i < 4; i++) {
    x[i] = 1e6 + c * ux[i] - s * uy[i];
    y[i] = -2e6 + s * ux[i] + c * uy[i];
  }
  DX_EXPECT_INT(dx_polygon_check(4, x, y, ox, oy, why, sizeof why), DX_OK);
  for (int i = 0; i < 4; i++) DX_EXPECT(ox[i] == x[i] && oy[i] == y[i]); /* CCW kept as is */
  /* a nearly collinear vertex (sin of the turn 2e-7 > 1e-9) is a real corner */
  const double nx[4] = {0, 1, 2, 1}, ny[4] = {0, -1e-7, 0, 1};
  DX_EXPECT_INT(dx_polygon_check(4, nx, ny, ox, oy, why, sizeof why), DX_OK);
  const double cx[4] = {0, 1, 2, 1}, cy[4] = {0, -1e-12, 0, 1};
  DX_EXPECT_INT(dx_polygon_check(4, cx, cy, ox, oy, why, sizeof why), DX_ERR_GEOMETRY);
  CONTAINS(why, "vertex 1 is collinear");
  /* a bowtie: mixed turns */
  const double bx[4] = {0, 1, 0, 1}, by[4] = {0, 1, 1, 0};
  DX_EXPECT_INT(dx_polygon_check(4, bx, by, ox, oy, why, sizeof why), DX_ERR_GEOMETRY);
}
