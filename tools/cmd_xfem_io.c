/* What the two XFEM commands (dexfem sif, dexfem brazilian) share: loading
 * their scene file and checking it is for that command, and printing the
 * JSON result. */
#include <stdio.h>
#include <stdlib.h>

#include "cmd_xfem_io.h"

dx_xfem_scene *dx_cmd_xfem_load(const char *cmd, const char *path, int test) {
  dx_error err = {0};
  dx_xfem_scene *sc = NULL;
  if (dx_xfem_scene_load(path, &sc, &err) != DX_OK) {
    fprintf(stderr, "dexfem %s: %s\n", cmd, err.message);
    return NULL;
  }
  if (sc->test != test) {
    const char *other = sc->test == DX_XFEM_TEST_SIF ? "sif" : "brazilian";
    fprintf(stderr, "dexfem %s: %s: \"test\" is \"%s\": use dexfem %s\n", cmd, path, other, other);
    dx_xfem_scene_destroy(sc);
    return NULL;
  }
  return sc;
}

int dx_cmd_print_json(const char *cmd, cJSON *root) {
  char *text = cJSON_Print(root);
  int rc = 0;
  if (!text || printf("%s\n", text) < 0) {
    fprintf(stderr, "dexfem %s: could not write the result\n", cmd);
    rc = 1;
  }
  free(text);
  cJSON_Delete(root);
  return rc;
}
