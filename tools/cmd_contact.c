/* dexfem contact --pairs FILE [--simd none|avx2|avx512] [--ref]
 * The narrow phase alone: one CSV row per pair of the file, %.17g. */
#include <stdio.h>
#include <string.h>

#include "commands.h"
#include "kernels/kernels.h"
#include "engine/input/pairs_io.h"

void dx_cmd_contact_usage(FILE *f) {
  fprintf(f, "usage: dexfem contact --pairs FILE [--simd none|avx2|avx512] [--ref]\n"
             "  the narrow phase alone on a pairs file, one CSV row a pair\n"
             "  --pairs FILE   the pairs (docs: dexfem-pairs format)\n"
             "  --simd L       kernels' instruction set (default: the best)\n"
             "  --ref          the scalar reference kernel\n"
             "  --help         this text\n");
}
#define usage_text dx_cmd_contact_usage

static int usage(void) {
  usage_text(stderr);
  return 2;
}

int dx_cmd_contact(int argc, char **argv) {
  const char *path = NULL;
  const char *simd = NULL;
  int use_ref = 0;
  for (int a = 0; a < argc; a++)
    if (!strcmp(argv[a], "--help") || !strcmp(argv[a], "-h")) {
      usage_text(stdout);
      return 0;
    }
  for (int a = 0; a < argc; a++) {
    if (!strcmp(argv[a], "--pairs") && a + 1 < argc) path = argv[++a];
    else if (!strcmp(argv[a], "--simd") && a + 1 < argc) simd = argv[++a];
    else if (!strcmp(argv[a], "--ref")) use_ref = 1;
    else {
      fprintf(stderr, "dexfem contact: unknown or incomplete argument '%s'\n", argv[a]);
      return usage();
    }
  }
  if (!path) return usage();
  dx_error err = {0};
  if (simd) {
    dx_simd_level lvl;
    if (!strcmp(simd, "none")) lvl = DX_SIMD_NONE;
    else if (!strcmp(simd, "avx2")) lvl = DX_SIMD_AVX2;
    else if (!strcmp(simd, "avx512")) lvl = DX_SIMD_AVX512;
    else {
      fprintf(stderr, "dexfem contact: --simd '%s': expected none, avx2 or avx512\n", simd);
      return 2;
    }
    if (dx_simd_set(lvl, &err) != DX_OK) {
      fprintf(stderr, "dexfem contact: %s\n", err.message);
      return 1;
    }
  }
  dx_pairs_file *pf = NULL;
  if (dx_pairs_file_read(path, &pf, &err) != DX_OK) {
    fprintf(stderr, "dexfem contact: %s\n", err.message);
    return 1;
  }
  dx_overlap ov;
  if (dx_overlap_buf_alloc(&ov, pf->count, &err) != DX_OK) {
    fprintf(stderr, "dexfem contact: %s\n", err.message);
    dx_pairs_file_destroy(pf);
    return 1;
  }
  dx_polys polys = dx_pairs_file_polys(pf);
  if (use_ref) dx_narrow_ref(&polys, pf->pi, pf->pj, pf->count, &ov);
  else dx_narrow_fast(&polys, pf->pi, pf->pj, pf->count, &ov);
  printf("pair,area,chord,nx,ny,poly_x,poly_y,energy_x,energy_y\n");
  for (size_t k = 0; k < pf->count; k++) {
    double ex = ov.area[k] > 0 ? 0.5 * (ov.ax[k] + ov.bx[k]) : 0;
    double ey = ov.area[k] > 0 ? 0.5 * (ov.ay[k] + ov.by[k]) : 0;
    printf("%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", k, ov.area[k], ov.chord[k],
           ov.nx[k], ov.ny[k], ov.cx[k], ov.cy[k], ex, ey);
  }
  int rc = 0;
  if (fflush(stdout) != 0 || ferror(stdout)) {
    fprintf(stderr, "dexfem contact: error writing the CSV to stdout\n");
    rc = 1;
  }
  dx_overlap_buf_free(&ov);
  dx_pairs_file_destroy(pf);
  return rc;
}
