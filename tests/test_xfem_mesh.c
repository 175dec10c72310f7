/* XFEM meshes (fan of convex polygons, grids), the sif/brazilian scene
 * reader (valid scenes, bad input named by key and position) and the sif
 * command's library path end to end (scenes/verify against Irwin). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/xfem/xfem.h"
#include "harness.h"

/* Shoelace area of a polygon, independent of the mesh code. */
static double shoelace(const double *x, const double *y, int n) {
  double a = 0;
  for (int k = 0; k < n; k++) a += x[k] * y[(k + 1) % n] - x[(k + 1) % n] * y[k];
  return 0.5 * a;
}

/* Area sum, orientation and edge lengths of a mesh against h. */
static void check_mesh(const dx_xfem_mesh *m, double area, double h, const char *what) {
  double sum = 0, emax = 0, emin = INFINITY;
  int inverted = 0;
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    double tx[3] = {m->x[t[0]], m->x[t[1]], m->x[t[2]]}, ty[3] = {m->y[t[0]], m->y[t[1]], m->y[t[2]]};
    double a = shoelace(tx, ty, 3);
    if (!(a > 0)) inverted++;
    sum += a;
    for (int k = 0; k < 3; k++) {
      double l = hypot(tx[(k + 1) % 3] - tx[k], ty[(k + 1) % 3] - ty[k]);
      emax = fmax(emax, l);
      emin = fmin(emin, l);
    }
  }
  DX_EXPECT_MSG(inverted == 0, "%s: %d inverted or degenerate elements", what, inverted);
  DX_EXPECT_MSG(fabs(sum - area) <= 1e-12 * area, "%s: area sum %.17g vs %.17g", what, sum, area);
  /* no edge longer than h, and the mesh is not needlessly fine */
  DX_EXPECT_MSG(emax <= h * (1 + 1e-9), "%s: longest edge %g > h = %g", what, emax, h);
  DX_EXPECT_MSG(emax >= 0.5 * h, "%s: longest edge %g < h/2 = %g", what, emax, h / 2);
  DX_EXPECT_MSG(emin > 0.05 * h, "%s: shortest edge %g", what, emin);
}

DX_TEST(fan_mesh_of_convex_polygons) {
  dx_error err;
  /* a triangle, a regular 9-gon, an irregular hexagon, a thin quad */
  double tx[3] = {0, 1, 0.2}, ty[3] = {0, 0.1, 0.8};
  double nx[9], ny[9];
  for (int k = 0; k < 9; k++) {
    nx[k] = 0.3 * cos(2 * M_PI * k / 9) + 5;
    ny[k] = 0.3 * sin(2 * M_PI * k / 9) - 2;
  }
  double hx[6] = {0, 0.5, 0.8, 0.7, 0.3, -0.1}, hy[6] = {0, -0.1, 0.2, 0.6, 0.7, 0.4};
  double qx[4] = {0, 1, 1, 0}, qy[4] = {0, 0, 0.1, 0.1};
  struct { const double *x, *y; int n; double h; const char *name; } cases[] = {
      {tx, ty, 3, 0.1, "triangle"}, {nx, ny, 9, 0.05, "9-gon"}, {nx, ny, 9, 1.0, "9-gon coarse"},
      {hx, hy, 6, 0.07, "hexagon"}, {qx, qy, 4, 0.05, "thin quad"}};
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    dx_xfem_mesh *m = NULL;
    dx_status st = dx_xfem_mesh_polygon(cases[c].x, cases[c].y, cases[c].n, cases[c].h, &m, &err);
    DX_EXPECT_MSG(st == DX_OK, "%s: %s", cases[c].name, err.message);
    if (st) continue;
    double A = shoelace(cases[c].x, cases[c].y, cases[c].n);
    /* the coarse 9-gon has one element per fan triangle: edges are the
     * polygon's, shorter than h, so only the area and orientation apply */
    if (cases[c].h < 0.5) check_mesh(m, A, cases[c].h, cases[c].name);
    else DX_EXPECT_INT(m->ne, 9);
    /* every boundary vertex is a node */
    for (int k = 0; k < cases[c].n; k++) {
      int found = 0;
      for (int i = 0; i < m->nn; i++)
        found |= hypot(m->x[i] - cases[c].x[k], m->y[i] - cases[c].y[k]) < 1e-14;
      DX_EXPECT_MSG(found, "%s: vertex %d is not a node", cases[c].name, k);
    }
    dx_xfem_mesh_destroy(m);
  }
  /* clockwise and non-convex input is refused, with the reason */
  double cw[3] = {0, 0.2, 1}, cwy[3] = {0, 0.8, 0.1};
  dx_xfem_mesh *m = NULL;
  DX_EXPECT(dx_xfem_mesh_polygon(cw, cwy, 3, 0.1, &m, &err) == DX_ERR_GEOMETRY);
  DX_EXPECT(strstr(err.message, "counter-clockwise") != NULL);
  double ncx[4] = {0, 1, 0.3, 0}, ncy[4] = {0, 0, 0.3, 1};
  DX_EXPECT(dx_xfem_mesh_polygon(ncx, ncy, 4, 0.1, &m, &err) == DX_ERR_GEOMETRY);
  DX_EXPECT(strstr(err.message, "not convex") != NULL);
  DX_EXPECT(m == NULL);
}

DX_TEST(grid_mesh_area_and_size) {
  dx_error err;
  double xs[200];
  int n = dx_xfem_graded_lines(-0.5, 0.5, 0.01, 0.1, 0.01, 1.2, 0.08, xs, 200);
  DX_EXPECT(n > 20);
  for (int i = 1; i < n; i++) DX_EXPECT(xs[i] - xs[i - 1] <= 0.08 * (1 + 1e-9) + 0.04);
  dx_xfem_mesh *m = NULL;
  DX_EXPECT(dx_xfem_mesh_grid(xs, n, xs, n, &m, &err) == DX_OK);
  if (!m) return;
  double sum = 0;
  int inverted = 0;
  for (int e = 0; e < m->ne; e++) {
    const int *t = m->tri + 3 * e;
    double tx[3] = {m->x[t[0]], m->x[t[1]], m->x[t[2]]}, ty[3] = {m->y[t[0]], m->y[t[1]], m->y[t[2]]};
    double a = shoelace(tx, ty, 3);
    inverted += !(a > 0);
    sum += a;
  }
  DX_EXPECT_INT(inverted, 0);
  DX_EXPECT_NEAR(sum, 1.0, 1e-12);
  DX_EXPECT_INT(m->ne, 2 * (n - 1) * (n - 1));
  dx_xfem_mesh_destroy(m);
}

static const char *const VALID =
    "{ // a square plate with an edge crack, held at the bottom\n"
    "  \"test\": \"sif\",\n"
    "  \"body\": {\"polygon\": [[0, 0], [1, 0], [1, 1], [0, 1]]},\n"
    "  \"material\": {\"E\": 10e9, \"nu\": 0.25, \"K_IC\": 1e6, \"plane\": \"strain\"},\n"
    "  \"mesh\": {\"h\": 0.1},\n"
    "  \"enrichment\": {\"branch\": \"tip\"},\n"
    "  \"sif\": {\"q_radius\": 3},\n"
    "  \"loads\": {\"tractions\": [{\"from\": [0, 1], \"to\": [1, 1], \"traction\": [0, 1e6]}],\n"
    "            \"points\": [{\"at\": [1, 0.5], \"force\": [10, 0]}],\n"
    "            \"fixed\": [{\"at\": [0, 0], \"x\": 0, \"y\": 0}, {\"at\": [1, 0], \"y\": 0}]},\n"
    "  \"cracks\": [{\"points\": [[-0.1, 0.5], [0.3, 0.5], [0.4, 0.55]]}],\n"
    "  \"growth\": {\"increment\": 1.5, \"max_steps\": 7, \"load\": \"critical\"}\n"
    "}\n";

DX_TEST(scene_reader_valid) {
  dx_error err;
  dx_xfem_scene *s = NULL;
  dx_status st = dx_xfem_scene_parse("t.json", VALID, &s, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  if (st) return;
  DX_EXPECT_INT(s->test, DX_XFEM_TEST_SIF);
  dx_xfem_body *b = s->body;
  DX_EXPECT_NEAR(b->mat.E, 10e9, 0);
  DX_EXPECT_NEAR(b->mat.nu, 0.25, 0);
  DX_EXPECT(b->mat.plane_strain);
  DX_EXPECT_NEAR(b->mat.thickness, 1, 0);        /* default */
  DX_EXPECT_NEAR(b->mat.sigma_ci, 30e6, 0);      /* default */
  DX_EXPECT_NEAR(b->opt.h, 0.1, 0);
  DX_EXPECT_NEAR(b->opt.tip_radius, 0, 0);       /* "tip" */
  DX_EXPECT_NEAR(b->opt.q_radius, 3, 0);
  DX_EXPECT_NEAR(b->opt.growth, 1.5, 0);
  DX_EXPECT_INT(s->max_steps, 7);
  DX_EXPECT_INT(s->load_mode, DX_XFEM_LOAD_CRITICAL);
  DX_EXPECT_INT(b->ncrack, 1);
  DX_EXPECT_INT(dx_xfem_tip_count(b), 1);        /* the end at x = -0.1 is clipped */
  DX_EXPECT_NEAR(b->cracks[0].x[0], 0, 1e-12);
  DX_EXPECT_INT(b->ntr, 1);
  DX_EXPECT_INT(b->npl, 1);
  DX_EXPECT_INT(b->nfx, 3);
  DX_EXPECT(!b->relief);
  /* the fan mesh of the unit square with h = 0.1 covers it */
  double sum = 0;
  for (int e = 0; e < b->mesh->ne; e++) sum += b->mesh->area[e];
  DX_EXPECT_NEAR(sum, 1.0, 1e-12);
  dx_xfem_scene_destroy(s);
}

/* Replaces the first occurrence of `from` in VALID by `to`, parses, expects
 * failure with every one of the `want` fragments in the message. */
static void expect_bad(const char *from, const char *to, const char *want1, const char *want2) {
  char text[4096];
  const char *p = strstr(VALID, from);
  DX_EXPECT_MSG(p != NULL, "test bug: '%s' not in the scene", from);
  if (!p) return;
  snprintf(text, sizeof text, "%.*s%s%s", (int)(p - VALID), VALID, to, p + strlen(from));
  dx_error err = {0};
  dx_xfem_scene *s = NULL;
  dx_status st = dx_xfem_scene_parse("t.json", text, &s, &err);
  DX_EXPECT_MSG(st != DX_OK, "'%s' -> '%s' was accepted", from, to);
  DX_EXPECT(s == NULL);
  if (st == DX_OK) {
    dx_xfem_scene_destroy(s);
    return;
  }
  DX_EXPECT_MSG(strstr(err.message, "t.json:") == err.message, "no position: %s", err.message);
  DX_EXPECT_MSG(strstr(err.message, want1), "'%s' missing from: %s", want1, err.message);
  if (want2) DX_EXPECT_MSG(strstr(err.message, want2), "'%s' missing from: %s", want2, err.message);
}

DX_TEST(scene_reader_rejects_bad_input) {
  expect_bad("\"E\"", "\"E_\"", "missing required key 'E'", "material");
  expect_bad("\"nu\"", "\"nu_\"", "unknown key 'nu_'", "material"); /* typo of an optional key */
  expect_bad("\"nu\": 0.25", "\"nu\": 0.5", "nu", "0.5");    /* out of range */
  expect_bad("\"h\": 0.1", "\"h\": -1", "h", "-1");
  expect_bad("\"tip\"", "\"tips\"", "branch", "tips");        /* not one of the choices */
  expect_bad("\"q_radius\": 3", "\"q_radius\": 30", "q_radius", NULL);
  expect_bad("[0.4, 0.55]]", "[1.4, 0.55], [2, 2]]", "cracks[0]", "not inside");
  expect_bad("\"traction\": [0, 1e6]", "\"traction\": [0]", "traction", NULL);
  expect_bad("\"load\": \"critical\"", "\"load\": \"critical\", \"steps\": 3", "steps", "growth");
  expect_bad("[[0, 0], [1, 0], [1, 1], [0, 1]]", "[[0, 0], [1, 0], [0.2, 0.2], [0, 1]]", "body.polygon",
             "convex");
  expect_bad("\"test\": \"sif\"", "\"test\": \"shear\"", "test", "shear");
  expect_bad("{\"at\": [1, 0], \"y\": 0}", "{\"at\": [1, 0]}", "fixed[1]", NULL);
}

static double scene_kbar(const char *path, double a, int *ntips, dx_xfem_run *keep,
                         dx_xfem_body **keep_body, dx_xfem_scene **keep_scene, int steps) {
  dx_error err = {0};
  dx_xfem_scene *s = NULL;
  dx_status st = dx_xfem_scene_load(path, &s, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  if (st) return NAN;
  dx_xfem_worker *w = NULL;
  DX_EXPECT(dx_xfem_worker_create(&w, &err) == DX_OK);
  dx_xfem_run r;
  st = dx_xfem_run_sif(w, s->body, steps, s->load_mode, &r, &err);
  DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
  dx_xfem_worker_destroy(w);
  if (st) {
    dx_xfem_scene_destroy(s);
    return NAN;
  }
  *ntips = r.tip_ptr[1];
  double k = 0;
  for (int i = 0; i < *ntips; i++) k += r.tips[i].K_I / *ntips;
  *keep = r;
  *keep_body = s->body;
  *keep_scene = s;
  return k / (1e6 * sqrt(M_PI * a));
}

DX_TEST(sif_scenes_end_to_end) {
  /* the verify scenes through the sif command's library path: Irwin /
   * Feddersen sqrt(sec(pi a / W)) within 1.5 % (h = W/41, radius-2h enrichment) */
  const struct { const char *path; double a, exact; } cases[] = {
      {"scenes/verify/center-crack-a4.json", 0.25, 1.18920712},
      {"scenes/verify/center-crack-a6.json", 1.0 / 6, 1.07456993}};
  for (int c = 0; c < 2; c++) {
    int nt = 0;
    dx_xfem_run r;
    dx_xfem_body *b;
    dx_xfem_scene *s;
    double k = scene_kbar(cases[c].path, cases[c].a, &nt, &r, &b, &s, 0);
    if (isnan(k)) continue;
    printf("  %s: Kbar %.4f (exact %.4f, %.2f %%), %d DOFs\n", cases[c].path, k, cases[c].exact,
           100 * (k / cases[c].exact - 1), r.ndof[0]);
    DX_EXPECT_INT(nt, 2);
    DX_EXPECT_REL(k, cases[c].exact, 0.015);
    DX_EXPECT_INT(r.nstate, 1);
    DX_EXPECT_INT(r.end, DX_XFEM_END_NONE);
    DX_EXPECT(r.t_factor > 0 && r.t_solve > 0 && r.t_sif > 0);
    dx_xfem_run_free(&r);
    dx_xfem_scene_destroy(s);
  }
  /* the inclined crack (graded grid): K_I = K_II = 0.5 sigma sqrt(pi a) at 45 deg */
  {
    int nt = 0;
    dx_xfem_run r;
    dx_xfem_body *b;
    dx_xfem_scene *s;
    double k = scene_kbar("scenes/verify/inclined-crack.json", 0.05, &nt, &r, &b, &s, 0);
    if (!isnan(k)) {
      DX_EXPECT_INT(nt, 2);
      DX_EXPECT_REL(k, 0.5, 0.03);
      for (int i = 0; i < nt; i++)
        DX_EXPECT_REL(fabs(r.tips[i].K_II) / (1e6 * sqrt(M_PI * 0.05)), 0.5, 0.03);
      dx_xfem_run_free(&r);
      dx_xfem_scene_destroy(s);
    }
  }
  /* --grow at the critical load: the central crack runs straight through to
   * both sides (mode I by symmetry), the load factor falls as it grows
   * (K rises with a), and the ends lie on x = +-W/2 near y = 0 */
  {
    int nt = 0;
    dx_xfem_run r;
    dx_xfem_body *b;
    dx_xfem_scene *s;
    double k = scene_kbar("scenes/verify/center-crack-a4.json", 0.25, &nt, &r, &b, &s, 40);
    if (!isnan(k)) {
      DX_EXPECT_INT(r.end, DX_XFEM_END_THROUGH);
      DX_EXPECT(r.nstate > 5);
      /* first state: the critical factor is K_IC / K_I */
      DX_EXPECT_REL(r.scale[0], b->mat.K_IC / r.tips[0].K_eq, 1e-12);
      DX_EXPECT(r.scale[r.nstate - 1] < 0.5 * r.scale[0]);
      double p0[2], p1[2];
      DX_EXPECT(dx_xfem_through(b, 0, p0, p1));
      DX_EXPECT_NEAR(fabs(p0[0]), 0.5, 1e-9);
      DX_EXPECT_NEAR(fabs(p1[0]), 0.5, 1e-9);
      DX_EXPECT(fabs(p0[1]) < 0.02 && fabs(p1[1]) < 0.02);
      dx_xfem_run_free(&r);
      dx_xfem_scene_destroy(s);
    }
  }
}

DX_TEST(brazilian_scenes_load) {
  const char *rocks[4] = {"granite", "limestone", "marble", "sandstone"};
  const double sci[4] = {170.3e6, 76.9e6, 100e6, 105.3e6}, kic[4] = {0.85e6, 0.93e6, 0.15e6, 1.18e6};
  for (int i = 0; i < 4; i++) {
    char path[128];
    snprintf(path, sizeof path, "scenes/verify/%s.json", rocks[i]);
    dx_error err = {0};
    dx_xfem_scene *s = NULL;
    dx_status st = dx_xfem_scene_load(path, &s, &err);
    DX_EXPECT_MSG(st == DX_OK, "%s", err.message);
    if (st) continue;
    DX_EXPECT_INT(s->test, DX_XFEM_TEST_BRAZILIAN);
    DX_EXPECT(s->body == NULL);
    DX_EXPECT_NEAR(s->braz.D, 0.05, 0);
    DX_EXPECT_NEAR(s->braz.mat.thickness, 0.025, 0);
    DX_EXPECT_INT(s->braz.sides, 16);
    DX_EXPECT_NEAR(s->braz.mat.sigma_ci, sci[i], 0);
    DX_EXPECT_NEAR(s->braz.mat.K_IC, kic[i], 0);
    dx_xfem_scene_destroy(s);
  }
  /* material.thickness is not a Brazilian key: the disc has it */
  dx_error err = {0};
  dx_xfem_scene *s = NULL;
  DX_EXPECT(dx_xfem_scene_parse("b.json",
                                "{\"test\": \"brazilian\", \"material\": {\"E\": 1e9, \"K_IC\": 1e6, "
                                "\"thickness\": 0.02}}",
                                &s, &err) == DX_ERR_SCENE);
  DX_EXPECT(strstr(err.message, "thickness") && strstr(err.message, "b.json:1:"));
}
