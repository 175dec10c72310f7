/* dexfem sif SCENE [--grow]
 * One XFEM solve of a cracked body (engine/xfem/xfem_scene.c reads the scene):
 * JSON on stdout with K_I, K_II, K_eq and the propagation angle of every
 * tip, the mesh size and counts, and the timings; with --grow the crack
 * growth steps (docs/xfem.md), the paths and how growth ended. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "cmd_xfem_io.h"
#include "commands.h"
#include "engine/xfem/xfem.h"

void dx_cmd_sif_usage(FILE *f) {
  fprintf(f, "usage: dexfem sif SCENE [--grow]\n"
             "  one XFEM solve of the scene's particle: K_I, K_II per crack tip (JSON)\n"
             "  --grow   grow the cracks to arrest or through\n"
             "  --help   this text\n");
}
#define usage_text dx_cmd_sif_usage

static int usage(void) {
  usage_text(stderr);
  return 2;
}

static const char *end_name(int end) {
  switch (end) {
  case DX_XFEM_END_ARREST: return "arrest";
  case DX_XFEM_END_THROUGH: return "through";
  case DX_XFEM_END_MAX_STEPS: return "max_steps";
  case DX_XFEM_END_NO_TIPS: return "no_tips";
  default: return "none";
  }
}

static cJSON *point(double x, double y) {
  double v[2] = {x, y};
  return cJSON_CreateDoubleArray(v, 2);
}

static cJSON *tips_json(const dx_xfem_tip *t, int n) {
  cJSON *arr = cJSON_CreateArray();
  for (int i = 0; i < n; i++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "crack", t[i].crack);
    cJSON_AddNumberToObject(o, "end", t[i].end);
    cJSON_AddItemToObject(o, "position_m", point(t[i].x, t[i].y));
    cJSON_AddNumberToObject(o, "direction_deg", t[i].dir * 180 / M_PI);
    cJSON_AddNumberToObject(o, "K_I", t[i].K_I);
    cJSON_AddNumberToObject(o, "K_II", t[i].K_II);
    cJSON_AddNumberToObject(o, "K_eq", t[i].K_eq);
    cJSON_AddNumberToObject(o, "angle_deg", t[i].angle * 180 / M_PI);
    cJSON_AddItemToArray(arr, o);
  }
  return arr;
}

int dx_cmd_sif(int argc, char **argv) {
  const char *path = NULL;
  bool grow = false;
  for (int a = 0; a < argc; a++)
    if (!strcmp(argv[a], "--help") || !strcmp(argv[a], "-h")) {
      usage_text(stdout);
      return 0;
    }
  for (int a = 0; a < argc; a++) {
    if (!strcmp(argv[a], "--grow")) grow = true;
    else if (argv[a][0] == '-' || path) {
      fprintf(stderr, "dexfem sif: unknown or extra argument '%s'\n", argv[a]);
      return usage();
    } else path = argv[a];
  }
  if (!path) return usage();
  dx_xfem_scene *sc = dx_cmd_xfem_load("sif", path, DX_XFEM_TEST_SIF);
  if (!sc) return 1;
  dx_error err = {0};
  dx_xfem_worker *w = NULL;
  dx_xfem_run r = {0};
  dx_xfem_body *b = sc->body;
  if (dx_xfem_worker_create(&w, &err) != DX_OK ||
      dx_xfem_run_sif(w, b, grow ? sc->max_steps : 0, sc->load_mode, &r, &err) != DX_OK) {
    fprintf(stderr, "dexfem sif: %s: %s\n", path, err.message);
    dx_xfem_worker_destroy(w);
    dx_xfem_scene_destroy(sc);
    return 1;
  }
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "scene", path);
  cJSON *mesh = cJSON_AddObjectToObject(root, "mesh");
  cJSON_AddNumberToObject(mesh, "h_m", b->opt.h);
  cJSON_AddNumberToObject(mesh, "nodes", b->mesh->nn);
  cJSON_AddNumberToObject(mesh, "elements", b->mesh->ne);
  cJSON_AddNumberToObject(mesh, "dofs", r.ndof[0]);
  int nh, nb;
  cJSON *t = cJSON_AddObjectToObject(root, "timings_s");
  cJSON_AddNumberToObject(t, "analysis", r.t_analyze);
  cJSON_AddNumberToObject(t, "factorization", r.t_factor);
  cJSON_AddNumberToObject(t, "solve", r.t_solve);
  cJSON_AddNumberToObject(t, "sif", r.t_sif);
  cJSON_AddNumberToObject(t, "total", r.t_total);
  cJSON_AddItemToObject(root, "tips", tips_json(r.tips, r.tip_ptr[1]));
  if (grow) {
    cJSON *g = cJSON_AddObjectToObject(root, "growth");
    cJSON_AddStringToObject(g, "end", end_name(r.end));
    cJSON_AddStringToObject(g, "load", sc->load_mode == DX_XFEM_LOAD_CRITICAL ? "critical" : "constant");
    cJSON *steps = cJSON_AddArrayToObject(g, "states");
    for (int s = 0; s < r.nstate; s++) {
      cJSON *o = cJSON_CreateObject();
      cJSON_AddNumberToObject(o, "state", s);
      cJSON_AddNumberToObject(o, "load_factor", r.scale[s]);
      cJSON_AddNumberToObject(o, "dofs", r.ndof[s]);
      cJSON_AddItemToObject(o, "tips", tips_json(r.tips + r.tip_ptr[s], r.tip_ptr[s + 1] - r.tip_ptr[s]));
      cJSON_AddItemToArray(steps, o);
    }
    cJSON *cr = cJSON_AddArrayToObject(g, "cracks");
    for (int c = 0; c < b->ncrack; c++) {
      const dx_xfem_crack *k = &b->cracks[c];
      cJSON *o = cJSON_CreateObject();
      cJSON *p = cJSON_AddArrayToObject(o, "path_m");
      for (int i = 0; i < k->n; i++) cJSON_AddItemToArray(p, point(k->x[i], k->y[i]));
      double p0[2], p1[2];
      bool th = dx_xfem_through(b, c, p0, p1);
      cJSON_AddBoolToObject(o, "through", th);
      if (th) {
        cJSON *bp = cJSON_AddArrayToObject(o, "boundary_points_m");
        cJSON_AddItemToArray(bp, point(p0[0], p0[1]));
        cJSON_AddItemToArray(bp, point(p1[0], p1[1]));
      }
      cJSON_AddItemToArray(cr, o);
    }
  }
  dx_xfem_enrichment_counts(b, &nh, &nb);
  cJSON_AddNumberToObject(mesh, "heaviside_nodes", nh);
  cJSON_AddNumberToObject(mesh, "branch_nodes", nb);
  int rc = dx_cmd_print_json("sif", root);
  dx_xfem_run_free(&r);
  dx_xfem_worker_destroy(w);
  dx_xfem_scene_destroy(sc);
  return rc;
}
