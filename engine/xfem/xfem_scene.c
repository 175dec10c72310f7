/* Scenes of the `sif` and `brazilian` commands: JSON (engine/input/json.c) ->
 * a meshed, loaded, cracked dx_xfem_body, or a dx_xfem_brazilian.
 *
 * Every number goes through a getter with its range and unit, every object
 * through dx_json_check_unknown, so a typo or a bad value is an error that
 * names file:line:col and the key.  The keys and their defaults are in
 * docs/xfem.md ("Scene keys for sif and brazilian"). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/input/json.h"
#include "engine/geom/polygon_check.h"
#include "engine/xfem/xfem.h"
#include "kernels/soa.h"

#define INF INFINITY
#define MAX_CRACK_POINTS 1024

static dx_range rng(double lo, double hi, bool lo_open, bool hi_open, const char *unit) {
  return (dx_range){lo, hi, lo_open, hi_open, unit};
}
static dx_range gt0(const char *unit) { return rng(0, INF, true, false, unit); }
static dx_range any(const char *unit) { return rng(-INF, INF, false, false, unit); }

/* "file:line:col: message" positioned at node. */
#define at_fail dx_json_fail

/* Prefixes an error from a library call (geometry of a crack, a load) with
 * the position of the node it came from. */
static dx_status at_wrap(dx_json *doc, const cJSON *node, const char *path, dx_status st,
                         dx_error *err) {
  if (st == DX_OK) return st;
  char msg[DX_ERROR_MESSAGE_MAX];
  snprintf(msg, sizeof msg, "%s", err->message);
  return at_fail(doc, node, st, err, "%s: %s", path, msg);
}

/* An array of [x, y] pairs (m): 2..max of them. */
static dx_status read_points(dx_jobj *o, const char *key, int min, int max, double *x, double *y,
                             int *n, cJSON **node, dx_error *err) {
  DX_CHECK(dx_json_array(o, key, node, n, err));
  if (!*node) {
    char w[700];
    dx_json_where(o->doc, o->node, w, sizeof w);
    return dx_error_set(err, DX_ERR_SCENE, "%s: %s: missing required key '%s'", w,
                        o->path[0] ? o->path : "(top)", key);
  }
  if (*n < min || *n > max)
    return at_fail(o->doc, *node, DX_ERR_SCENE, err, "%s.%s: needs %d to %d points [x, y], got %d",
                   o->path, key, min, max, *n);
  int k = 0;
  for (const cJSON *v = (*node)->child; v; v = v->next, k++) {
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 2 || !cJSON_IsNumber(v->child) ||
        !cJSON_IsNumber(v->child->next) || !isfinite(v->child->valuedouble) ||
        !isfinite(v->child->next->valuedouble))
      return at_fail(o->doc, v, DX_ERR_SCENE, err, "%s.%s[%d]: expected [x, y] (two finite numbers, m)",
                     o->path, key, k);
    x[k] = v->child->valuedouble;
    y[k] = v->child->next->valuedouble;
  }
  return DX_OK;
}

static dx_status read_material(dx_jobj *top, bool with_thickness, dx_xfem_material *m,
                               dx_error *err) {
  dx_jobj o;
  DX_CHECK(dx_json_object(top, "material", &o, err));
  if (!o.node) {
    char w[700];
    dx_json_where(top->doc, top->node, w, sizeof w);
    return dx_error_set(err, DX_ERR_SCENE, "%s: missing required key 'material'", w);
  }
  DX_CHECK(dx_json_number(&o, "E", true, 0, gt0("Pa"), &m->E, err));
  DX_CHECK(dx_json_number(&o, "nu", false, 0.2, rng(0, 0.5, false, true, NULL), &m->nu, err));
  DX_CHECK(dx_json_number(&o, "K_IC", true, 0, gt0("Pa m^0.5"), &m->K_IC, err));
  DX_CHECK(dx_json_number(&o, "sigma_ci", false, 30e6, gt0("Pa"), &m->sigma_ci, err));
  DX_CHECK(dx_json_number(&o, "m_i", false, 25, gt0(NULL), &m->m_i, err));
  m->thickness = 1;
  if (with_thickness)
    DX_CHECK(dx_json_number(&o, "thickness", false, 1, gt0("m"), &m->thickness, err));
  static const char *const planes[] = {"stress", "strain", NULL};
  int plane;
  DX_CHECK(dx_json_enum(&o, "plane", false, 0, planes, &plane, err));
  m->plane_strain = plane == 1;
  return dx_json_check_unknown(&o, err);
}

/* enrichment, sif and growth.increment: the numerical options (h is set by
 * the caller from "mesh"). */
static dx_status read_options(dx_jobj *top, dx_xfem_options *opt, dx_error *err) {
  dx_jobj o;
  DX_CHECK(dx_json_object(top, "enrichment", &o, err));
  static const char *const kinds[] = {"tip", "radius", NULL};
  int kind;
  DX_CHECK(dx_json_enum(&o, "branch", false, 0, kinds, &kind, err));
  double radius;
  DX_CHECK(dx_json_number(&o, "radius", false, 2, rng(0, 10, true, false, "element sizes"),
                          &radius, err));
  opt->tip_radius = kind == 1 ? radius : 0;
  DX_CHECK(dx_json_number(&o, "small_area", false, 1e-4, rng(0, 0.1, false, true, NULL),
                          &opt->small_area, err));
  long order;
  DX_CHECK(dx_json_int(&o, "tip_order", false, 6, 2, 16, &order, err));
  opt->tip_order = (int)order;
  DX_CHECK(dx_json_check_unknown(&o, err));
  DX_CHECK(dx_json_object(top, "sif", &o, err));
  DX_CHECK(dx_json_number(&o, "q_radius", false, 2.5, rng(1, 10, false, false, "element sizes"),
                          &opt->q_radius, err));
  DX_CHECK(dx_json_number(&o, "q_crack", false, opt->q_crack, rng(0, 10, true, false, NULL),
                          &opt->q_crack, err));
  DX_CHECK(dx_json_check_unknown(&o, err));
  /* the length of an initiated crack: the caller's default (0 = one element) */
  DX_CHECK(dx_json_object(top, "initiation", &o, err));
  DX_CHECK(dx_json_number(&o, "length", false, opt->init_length, rng(0, 1e3, true, false, "m"),
                          &opt->init_length, err));
  return dx_json_check_unknown(&o, err);
}

static dx_status read_growth(dx_jobj *top, dx_xfem_options *opt, long def_steps, long *steps,
                             int *load_mode, bool sif, dx_error *err) {
  dx_jobj o;
  DX_CHECK(dx_json_object(top, "growth", &o, err));
  DX_CHECK(dx_json_number(&o, "increment", false, 1, rng(0, 10, true, false, "element sizes"),
                          &opt->growth, err));
  DX_CHECK(dx_json_int(&o, "max_steps", false, def_steps, 1, 100000, steps, err));
  if (sif) {
    static const char *const modes[] = {"constant", "critical", NULL};
    DX_CHECK(dx_json_enum(&o, "load", false, DX_XFEM_LOAD_CONSTANT, modes, load_mode, err));
  }
  return dx_json_check_unknown(&o, err);
}

/* The body: "polygon" (fan mesh) or "rectangle" (grid, optionally graded). */
static dx_status read_body(dx_jobj *top, const dx_xfem_material *mat, dx_xfem_options *opt,
                           dx_xfem_body **out, dx_error *err) {
  dx_jobj body, mesh, rect, grad;
  DX_CHECK(dx_json_object(top, "body", &body, err));
  if (!body.node) {
    char w[700];
    dx_json_where(top->doc, top->node, w, sizeof w);
    return dx_error_set(err, DX_ERR_SCENE, "%s: missing required key 'body'", w);
  }
  DX_CHECK(dx_json_object(top, "mesh", &mesh, err));
  DX_CHECK(dx_json_number(&mesh, "h", true, 0, gt0("m"), &opt->h, err));
  DX_CHECK(dx_json_object(&body, "rectangle", &rect, err));
  cJSON *poly_node;
  int np;
  DX_CHECK(dx_json_array(&body, "polygon", &poly_node, &np, err));
  if (!!rect.node == !!poly_node)
    return at_fail(body.doc, body.node, DX_ERR_SCENE, err,
                   "body: give exactly one of 'polygon' or 'rectangle'");
  if (poly_node) {
    double x[DX_MAX_VERTS], y[DX_MAX_VERTS], cx[DX_MAX_VERTS], cy[DX_MAX_VERTS];
    DX_CHECK(read_points(&body, "polygon", 3, DX_MAX_VERTS, x, y, &np, &poly_node, err));
    char why[256];
    if (dx_polygon_check(np, x, y, cx, cy, why, sizeof why) != DX_OK)
      return at_fail(body.doc, poly_node, DX_ERR_GEOMETRY, err, "body.polygon: %s", why);
    DX_CHECK(dx_json_object(&mesh, "grading", &grad, err));
    if (grad.node)
      return at_fail(mesh.doc, grad.node, DX_ERR_SCENE, err,
                     "mesh.grading: only a rectangle body has a graded mesh");
    DX_CHECK(dx_json_check_unknown(&mesh, err));
    DX_CHECK(dx_json_check_unknown(&body, err));
    return at_wrap(body.doc, poly_node, "body.polygon",
                   dx_xfem_body_create(cx, cy, np, mat, opt, out, err), err);
  }
  double W, H;
  DX_CHECK(dx_json_number(&rect, "width", true, 0, gt0("m"), &W, err));
  DX_CHECK(dx_json_number(&rect, "height", true, 0, gt0("m"), &H, err));
  DX_CHECK(dx_json_check_unknown(&rect, err));
  DX_CHECK(dx_json_check_unknown(&body, err));
  DX_CHECK(dx_json_object(&mesh, "grading", &grad, err));
  int cap = 20001;
  double *xs = malloc(sizeof(double) * (size_t)cap), *ys = malloc(sizeof(double) * (size_t)cap);
  dx_status st = DX_OK;
  int nxs = 0, nys = 0;
  if (!xs || !ys) {
    st = dx_error_set(err, DX_ERR_NOMEM, "body.rectangle: out of memory");
    goto done;
  }
  if (grad.node) {
    /* h_min within `half` of `center`, growing by `ratio` per cell to h */
    double hmin, ratio, c[2], half[2];
    const double c0[2] = {0, 0};
    DX_GOTO(dx_json_number(&grad, "h_min", true, 0, rng(0, opt->h, true, false, "m"), &hmin, err), done);
    DX_GOTO(dx_json_number(&grad, "ratio", false, 1.15, rng(1, 2, false, false, NULL), &ratio, err), done);
    DX_GOTO(dx_json_vec(&grad, "center", false, c0, 2, c, err), done);
    DX_GOTO(dx_json_vec(&grad, "half", true, NULL, 2, half, err), done);
    DX_GOTO(dx_json_check_unknown(&grad, err), done);
    if (fabs(c[0]) >= W / 2 || fabs(c[1]) >= H / 2 || !(half[0] >= 0) || !(half[1] >= 0)) {
      st = at_fail(grad.doc, grad.node, DX_ERR_SCENE, err,
                   "mesh.grading: center must lie inside the rectangle and half be >= 0");
      goto done;
    }
    nxs = dx_xfem_graded_lines(-W / 2, W / 2, c[0], half[0], hmin, ratio, opt->h, xs, cap);
    nys = dx_xfem_graded_lines(-H / 2, H / 2, c[1], half[1], hmin, ratio, opt->h, ys, cap);
    opt->h = hmin; /* q radius, tip radius and growth count in the fine size */
  } else {
    nxs = (int)fmin(ceil(W / opt->h - 1e-9), cap - 1) + 1;
    nys = (int)fmin(ceil(H / opt->h - 1e-9), cap - 1) + 1;
    for (int i = 0; i < nxs; i++) xs[i] = -W / 2 + W * i / (nxs - 1);
    for (int j = 0; j < nys; j++) ys[j] = -H / 2 + H * j / (nys - 1);
  }
  if (nxs < 2 || nys < 2 || (double)nxs * nys > 4e6) {
    st = at_fail(mesh.doc, mesh.node, DX_ERR_SCENE, err,
                 "mesh: h = %g m gives too many grid lines for a %g x %g m rectangle", opt->h, W, H);
    goto done;
  }
  DX_GOTO(dx_json_check_unknown(&mesh, err), done);
  dx_xfem_mesh *m;
  DX_GOTO(dx_xfem_mesh_grid(xs, nxs, ys, nys, &m, err), done);
  {
    double px[4] = {-W / 2, W / 2, W / 2, -W / 2}, py[4] = {-H / 2, -H / 2, H / 2, H / 2};
    st = dx_xfem_body_create_mesh(px, py, 4, m, mat, opt, out, err);
  }
done:
  free(xs);
  free(ys);
  return st;
}

static dx_status read_cracks(dx_jobj *top, dx_xfem_body *b, dx_error *err) {
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(top, "cracks", &arr, &n, err));
  double *x = malloc(sizeof(double) * MAX_CRACK_POINTS), *y = malloc(sizeof(double) * MAX_CRACK_POINTS);
  dx_status st = DX_OK;
  if (!x || !y) {
    st = dx_error_set(err, DX_ERR_NOMEM, "cracks: out of memory");
    goto done;
  }
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    DX_GOTO(dx_json_array_object(top, "cracks", arr, k, &o, err), done);
    int np;
    cJSON *node;
    DX_GOTO(read_points(&o, "points", 2, MAX_CRACK_POINTS, x, y, &np, &node, err), done);
    DX_GOTO(dx_json_check_unknown(&o, err), done);
    DX_GOTO(at_wrap(o.doc, node, o.path, dx_xfem_body_add_crack(b, x, y, np, err), err), done);
  }
done:
  free(x);
  free(y);
  return st;
}

static dx_status read_loads(dx_jobj *top, dx_xfem_body *b, dx_error *err) {
  dx_jobj lo;
  DX_CHECK(dx_json_object(top, "loads", &lo, err));
  cJSON *arr;
  int n;
  DX_CHECK(dx_json_array(&lo, "tractions", &arr, &n, err));
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    double p0[2], p1[2], t[2];
    DX_CHECK(dx_json_array_object(&lo, "tractions", arr, k, &o, err));
    DX_CHECK(dx_json_vec(&o, "from", true, NULL, 2, p0, err));
    DX_CHECK(dx_json_vec(&o, "to", true, NULL, 2, p1, err));
    DX_CHECK(dx_json_vec(&o, "traction", true, NULL, 2, t, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
    DX_CHECK(at_wrap(o.doc, o.node, o.path,
                     dx_xfem_body_traction(b, p0[0], p0[1], p1[0], p1[1], t[0], t[1], err), err));
  }
  DX_CHECK(dx_json_array(&lo, "points", &arr, &n, err));
  for (int k = 0; k < n; k++) {
    dx_jobj o;
    double p[2], f[2];
    DX_CHECK(dx_json_array_object(&lo, "points", arr, k, &o, err));
    DX_CHECK(dx_json_vec(&o, "at", true, NULL, 2, p, err));
    DX_CHECK(dx_json_vec(&o, "force", true, NULL, 2, f, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
    DX_CHECK(at_wrap(o.doc, o.node, o.path, dx_xfem_body_point_load(b, p[0], p[1], f[0], f[1], err), err));
  }
  int nfix;
  DX_CHECK(dx_json_array(&lo, "fixed", &arr, &nfix, err));
  for (int k = 0; k < nfix; k++) {
    dx_jobj o;
    double p[2], ux, uy;
    DX_CHECK(dx_json_array_object(&lo, "fixed", arr, k, &o, err));
    DX_CHECK(dx_json_vec(&o, "at", true, NULL, 2, p, err));
    DX_CHECK(dx_json_number(&o, "x", false, NAN, any("m"), &ux, err));
    DX_CHECK(dx_json_number(&o, "y", false, NAN, any("m"), &uy, err));
    DX_CHECK(dx_json_check_unknown(&o, err));
    if (isnan(ux) && isnan(uy))
      return at_fail(o.doc, o.node, DX_ERR_SCENE, err, "%s: give 'x' and/or 'y' (m)", o.path);
    if (dx_xfem_poly_dist(b, p[0], p[1]) > 1e-6 * (fabs(p[0]) + fabs(p[1]) + b->opt.h))
      return at_fail(o.doc, o.node, DX_ERR_GEOMETRY, err, "%s: (%g, %g) is outside the body", o.path,
                     p[0], p[1]);
    if (!isnan(ux)) DX_CHECK(at_wrap(o.doc, o.node, o.path, dx_xfem_body_fix(b, p[0], p[1], 0, ux, err), err));
    if (!isnan(uy)) DX_CHECK(at_wrap(o.doc, o.node, o.path, dx_xfem_body_fix(b, p[0], p[1], 1, uy, err), err));
  }
  bool freeb;
  DX_CHECK(dx_json_bool(&lo, "free", false, nfix == 0, &freeb, err));
  DX_CHECK(dx_json_check_unknown(&lo, err));
  if (freeb && nfix)
    return at_fail(lo.doc, lo.node, DX_ERR_SCENE, err,
                   "loads: 'free' (inertia relief) and 'fixed' exclude each other");
  if (!freeb && nfix == 0)
    return at_fail(lo.doc, lo.node ? lo.node : dx_json_root(lo.doc), DX_ERR_SCENE, err,
                   "loads: a body that is not free needs 'fixed' displacements");
  if (freeb) dx_xfem_body_free(b, -1, -1);
  return DX_OK;
}

static dx_status read_scene(dx_json *doc, dx_xfem_scene *s, dx_error *err) {
  dx_jobj top = dx_json_top(doc);
  static const char *const tests[] = {"sif", "brazilian", NULL};
  DX_CHECK(dx_json_enum(&top, "test", true, 0, tests, &s->test, err));
  DX_CHECK(dx_json_string(&top, "description", false, "", &(const char *){0}, err));
  if (s->test == DX_XFEM_TEST_SIF) {
    dx_xfem_material mat;
    dx_xfem_options opt;
    dx_xfem_options_default(&opt);
    DX_CHECK(read_material(&top, true, &mat, err));
    DX_CHECK(read_options(&top, &opt, err));
    long steps;
    DX_CHECK(read_growth(&top, &opt, 50, &steps, &s->load_mode, true, err));
    s->max_steps = (int)steps;
    DX_CHECK(read_body(&top, &mat, &opt, &s->body, err));
    DX_CHECK(read_cracks(&top, s->body, err));
    DX_CHECK(read_loads(&top, s->body, err));
    if (s->body->npl + s->body->ntr == 0 && s->body->nfx == 0)
      return at_fail(doc, dx_json_root(doc), DX_ERR_SCENE, err,
                     "loads: no traction, point load or displacement");
    return dx_json_check_unknown(&top, err);
  }
  dx_xfem_brazilian *p = &s->braz;
  dx_xfem_brazilian_default(p);
  dx_jobj disc, mesh;
  DX_CHECK(dx_json_object(&top, "disc", &disc, err));
  DX_CHECK(dx_json_number(&disc, "diameter", false, p->D, gt0("m"), &p->D, err));
  DX_CHECK(dx_json_number(&disc, "thickness", false, p->t, gt0("m"), &p->t, err));
  long sides;
  DX_CHECK(dx_json_int(&disc, "sides", false, p->sides, 4, 256, &sides, err));
  if (sides % 2)
    return at_fail(doc, disc.node, DX_ERR_SCENE, err, "disc.sides: must be even, got %ld", sides);
  p->sides = (int)sides;
  DX_CHECK(dx_json_check_unknown(&disc, err));
  DX_CHECK(read_material(&top, false, &p->mat, err));
  p->mat.thickness = p->t;
  DX_CHECK(read_options(&top, &p->opt, err));
  long steps;
  DX_CHECK(read_growth(&top, &p->opt, p->max_steps, &steps, NULL, false, err));
  p->max_steps = (int)steps;
  static const char *const fails[] = {"unstable", "max", NULL};
  DX_CHECK(dx_json_enum(&top, "failure", false, DX_XFEM_FAIL_UNSTABLE, fails, &p->failure, err));
  DX_CHECK(dx_json_object(&top, "mesh", &mesh, err));
  DX_CHECK(dx_json_number(&mesh, "h", false, p->D / 25, rng(0, p->D / 4, true, false, "m"),
                          &p->opt.h, err));
  DX_CHECK(dx_json_check_unknown(&mesh, err));
  DX_CHECK(dx_json_check_unknown(&top, err));
  return dx_xfem_check_input(&p->mat, &p->opt, err);
}

static dx_status scene_from_doc(dx_json *doc, dx_xfem_scene **out, dx_error *err) {
  dx_xfem_scene *s = calloc(1, sizeof *s);
  if (!s) {
    dx_json_destroy(doc);
    return dx_error_set(err, DX_ERR_NOMEM, "xfem scene: out of memory");
  }
  dx_status st = read_scene(doc, s, err);
  dx_json_destroy(doc);
  if (st != DX_OK) {
    dx_xfem_scene_destroy(s);
    return st;
  }
  *out = s;
  return DX_OK;
}

dx_status dx_xfem_scene_load(const char *path, dx_xfem_scene **out, dx_error *err) {
  *out = NULL;
  dx_json *doc;
  DX_CHECK(dx_json_load(path, &doc, err));
  return scene_from_doc(doc, out, err);
}

dx_status dx_xfem_scene_parse(const char *name, const char *text, dx_xfem_scene **out,
                              dx_error *err) {
  *out = NULL;
  dx_json *doc;
  DX_CHECK(dx_json_parse(name, text, &doc, err));
  return scene_from_doc(doc, out, err);
}

void dx_xfem_scene_destroy(dx_xfem_scene *s) {
  if (!s) return;
  dx_xfem_body_destroy(s->body);
  free(s);
}
