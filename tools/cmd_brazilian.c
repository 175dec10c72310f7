/* dexfem brazilian SCENE [--h H]
 * The Brazilian disc test of the paper (engine/xfem/xfem_brazilian.c): JSON on
 * stdout with the load at initiation and at failure (N), the tensile
 * strength sigma_t = 2 P / (pi D t) (Pa), the crack path and the mesh. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "cmd_xfem_io.h"
#include "commands.h"
#include "engine/xfem/xfem.h"

void dx_cmd_brazilian_usage(FILE *f) {
  fprintf(f, "usage: dexfem brazilian SCENE [--h H]\n"
             "  the Brazilian disc test of the scene's disc: tensile strength (JSON)\n"
             "  --h H    element size (m; default: the scene's)\n"
             "  --help   this text\n");
}
#define usage_text dx_cmd_brazilian_usage

static int usage(void) {
  usage_text(stderr);
  return 2;
}

int dx_cmd_brazilian(int argc, char **argv) {
  const char *path = NULL;
  double h = 0;
  for (int a = 0; a < argc; a++)
    if (!strcmp(argv[a], "--help") || !strcmp(argv[a], "-h")) {
      usage_text(stdout);
      return 0;
    }
  for (int a = 0; a < argc; a++) {
    if (!strcmp(argv[a], "--h") && a + 1 < argc) {
      char *end;
      h = strtod(argv[++a], &end);
      if (*end || !(h > 0) || !isfinite(h)) {
        fprintf(stderr, "dexfem brazilian: --h '%s': expected an element size > 0 (m)\n", argv[a]);
        return 2;
      }
    } else if (argv[a][0] == '-' || path) {
      fprintf(stderr, "dexfem brazilian: unknown, incomplete or extra argument '%s'\n", argv[a]);
      return usage();
    } else path = argv[a];
  }
  if (!path) return usage();
  dx_xfem_scene *sc = dx_cmd_xfem_load("brazilian", path, DX_XFEM_TEST_BRAZILIAN);
  if (!sc) return 1;
  dx_error err = {0};
  if (h > 0) sc->braz.opt.h = h;
  dx_xfem_worker *w = NULL;
  dx_xfem_brazilian_result r;
  if (dx_xfem_worker_create(&w, &err) != DX_OK ||
      dx_xfem_brazilian_run(w, &sc->braz, &r, &err) != DX_OK) {
    fprintf(stderr, "dexfem brazilian: %s: %s\n", path, err.message);
    dx_xfem_worker_destroy(w);
    dx_xfem_scene_destroy(sc);
    return 1;
  }
  const dx_xfem_brazilian *p = &sc->braz;
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "scene", path);
  cJSON_AddNumberToObject(root, "diameter_m", p->D);
  cJSON_AddNumberToObject(root, "thickness_m", p->t);
  cJSON_AddNumberToObject(root, "sides", p->sides);
  cJSON *mesh = cJSON_AddObjectToObject(root, "mesh");
  cJSON_AddNumberToObject(mesh, "h_m", p->opt.h);
  cJSON_AddNumberToObject(mesh, "elements", r.ne);
  cJSON_AddNumberToObject(mesh, "dofs_final", r.ndof);
  cJSON_AddNumberToObject(root, "P_init_N", r.P_init);
  cJSON_AddNumberToObject(root, "P_fail_N", r.P_fail);
  cJSON_AddNumberToObject(root, "sigma_t_Pa", r.sigma_t);
  cJSON_AddNumberToObject(root, "P_unstable_N", r.P_unstable);
  cJSON_AddNumberToObject(root, "sigma_t_unstable_Pa", 2 * r.P_unstable / (M_PI * p->D * p->t));
  cJSON *hist = cJSON_AddArrayToObject(root, "growth_history");
  for (int i = 0; i < r.nhist; i++) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "crack_length_over_D", r.hist_len[i]);
    cJSON_AddNumberToObject(o, "load_to_grow_N", r.hist_P[i]);
    cJSON_AddItemToArray(hist, o);
  }
  cJSON_AddBoolToObject(root, "split", r.split);
  cJSON_AddNumberToObject(root, "growth_steps", r.steps);
  double ip[2] = {r.init_x, r.init_y};
  cJSON_AddItemToObject(root, "initiation_m", cJSON_CreateDoubleArray(ip, 2));
  cJSON_AddNumberToObject(root, "max_offset_over_R", r.max_offset);
  cJSON *path_arr = cJSON_AddArrayToObject(root, "crack_path_m");
  for (int i = 0; i < r.npath; i++) {
    double v[2] = {r.path_x[i], r.path_y[i]};
    cJSON_AddItemToArray(path_arr, cJSON_CreateDoubleArray(v, 2));
  }
  int rc = dx_cmd_print_json("brazilian", root);
  dx_xfem_brazilian_result_free(&r);
  dx_xfem_worker_destroy(w);
  dx_xfem_scene_destroy(sc);
  return rc;
}
