/* The fuzz targets (fuzz.h): each feeds one input to a loader the way the
 * command line does, and on success exercises what the loaded thing is used
 * for first (a few steps of the world, the narrow phase of the pairs), so a
 * loader that accepts something inconsistent shows up as a crash there. */
#include "fuzz.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "engine/input/pairs_io.h"
#include "engine/input/scene.h"
#include "engine/sim/checkpoint.h"
#include "engine/sim/sim.h"
#include "engine/xfem/xfem.h"

#ifndef DX_SOURCE_ROOT
#define DX_SOURCE_ROOT "."
#endif

/* 30 particles instead of 200 keep the shear scene's checkpoints below
 * 64 KB and its creation (sample generation) quick enough to run per input */
const char *const dx_fuzz_ckpt_scenes[DX_FUZZ_NCKPT_SCENES][2] = {
    {"scenes/examples/falling-box.json", "time.steps=0"}, /* (no change: the file as it is) */
    {"scenes/direct-shear-small.json", "generator.count=30"}};

static dx_scene *ckpt_scene(int which) {
  static dx_scene *scenes[DX_FUZZ_NCKPT_SCENES];
  if (!scenes[which]) {
    char path[1024];
    dx_error e = {0};
    snprintf(path, sizeof path, "%s/%s", DX_SOURCE_ROOT, dx_fuzz_ckpt_scenes[which][0]);
    const char *ov[1] = {dx_fuzz_ckpt_scenes[which][1]};
    if (dx_scene_load(path, ov, 1, &scenes[which], &e) != DX_OK) {
      fprintf(stderr, "fuzz checkpoint: %s\n", e.message);
      abort(); /* a broken harness must not look like a clean run */
    }
  }
  return scenes[which];
}

int dx_fuzz_make_checkpoint(int which, long steps, const char *out) {
  dx_sim *sim = NULL;
  dx_error e = {0};
  char tmp[1024];
  snprintf(tmp, sizeof tmp, "%s.dxc", out);
  int rc = -1;
  if (dx_sim_create(ckpt_scene(which), &sim, &e) == DX_OK && dx_sim_step(sim, steps, &e) == DX_OK &&
      dx_sim_checkpoint(sim, tmp, &e) == DX_OK) {
    FILE *in = fopen(tmp, "rb"), *o = fopen(out, "wb");
    if (in && o && fputc(which, o) != EOF) {
      int ch;
      while ((ch = fgetc(in)) != EOF) fputc(ch, o);
      rc = 0;
    }
    if (in) fclose(in);
    if (o && fclose(o) != 0) rc = -1;
    remove(tmp);
  } else {
    fprintf(stderr, "fuzz make-checkpoint: %s\n", e.message);
  }
  dx_sim_destroy(sim);
  return rc;
}

/* The readers of files (scene, checkpoint, pairs) take a path: the input is
 * written to one file per process under $TMPDIR (AFL runs one process per
 * core, so two never share it). */
static const char *temp_path(void) {
  static char path[512];
  if (!path[0]) {
    const char *dir = getenv("TMPDIR");
    snprintf(path, sizeof path, "%s/dx-fuzz-%ld.in", dir && dir[0] ? dir : "/tmp", (long)getpid());
  }
  return path;
}

static int write_temp(const void *data, size_t n) {
  FILE *f = fopen(temp_path(), "wb");
  if (!f) return -1;
  int ok = (n == 0 || fwrite(data, n, 1, f) == 1);
  ok &= fclose(f) == 0;
  return ok ? 0 : -1;
}

/* DX_FUZZ_VERBOSE=1 prints why an input was refused: to check that seeds
 * are accepted (a refused seed explores only the first checks). */
static void note(const char *target, const dx_error *e) {
  static int verbose = -1;
  if (verbose < 0) verbose = getenv("DX_FUZZ_VERBOSE") != NULL;
  if (verbose) fprintf(stderr, "%s: %s\n", target, e->message[0] ? e->message : "accepted");
}

/* NUL-terminated copy (the text readers take C strings). */
static char *text_of(const uint8_t *data, size_t n) {
  char *t = malloc(n + 1);
  if (!t) return NULL;
  if (n) memcpy(t, data, n);
  t[n] = '\0';
  return t;
}

/* A small free scene runs a few steps: the world is created from what the
 * loader accepted (validation of overlaps, masses, dt) and stepped.  Large,
 * generated and shear scenes are only loaded: their sample generation
 * would make each execution take seconds. */
#define SMALL_SCENE 32
static void step_small(const dx_scene *s) {
  if (s->nbodies > SMALL_SCENE || s->gen.enabled || s->shear.enabled || s->breakage.enabled) return;
  dx_sim *sim = NULL;
  dx_error e = {0};
  if (dx_sim_create(s, &sim, &e) == DX_OK) (void)dx_sim_step(sim, 3, &e);
  dx_sim_destroy(sim);
}

/* Input: leading lines "--set key=value" are overrides (at most 8), the rest
 * is the scene file. */
int dx_fuzz_scene(const uint8_t *data, size_t n) {
  char *t = text_of(data, n);
  if (!t) return 0;
  const char *ov[8];
  int nov = 0;
  char *body = t;
  while (nov < 8 && strncmp(body, "--set ", 6) == 0) {
    char *nl = strchr(body, '\n');
    if (!nl) break;
    *nl = '\0';
    ov[nov++] = body + 6;
    body = nl + 1;
  }
  dx_scene *s = NULL;
  dx_error e = {0};
  /* the file gets the raw bytes after the overrides, NUL bytes included
   * (the reader has a message for those) */
  size_t off = (size_t)(body - t);
  if (write_temp(data + off, n - off) == 0 && dx_scene_load(temp_path(), ov, nov, &s, &e) == DX_OK) {
    char *json = NULL;
    if (dx_scene_to_json(s, &json, &e) == DX_OK) free(json);
    step_small(s);
  }
  note("scene", &e);
  dx_scene_destroy(s);
  free(t);
  return 0;
}

/* The XFEM scene reader, as `dexfem sif` and `dexfem brazilian` call it
 * (tools/cmd_xfem_io.c): the sif target's seeds are sif scenes, the
 * brazilian target's brazilian ones, so each explores its own keys. */
static int xfem_scene(const uint8_t *data, size_t n) {
  char *t = text_of(data, n);
  if (!t) return 0;
  dx_xfem_scene *sc = NULL;
  dx_error e = {0};
  if (dx_xfem_scene_parse("fuzz.json", t, &sc, &e) == DX_OK) dx_xfem_scene_destroy(sc);
  note("xfem", &e);
  free(t);
  return 0;
}
int dx_fuzz_sif(const uint8_t *data, size_t n) { return xfem_scene(data, n); }
int dx_fuzz_brazilian(const uint8_t *data, size_t n) { return xfem_scene(data, n); }

/* FNV-1a 64 as engine/sim/checkpoint.c computes the payload checksum. */
static uint64_t fnv64(const uint8_t *b, size_t n) {
  uint64_t h = 1469598103934665603ull;
  for (size_t k = 0; k < n; k++) h = (h ^ b[k]) * 1099511628211ull;
  return h;
}

/* Input: byte 0 picks the scene (dx_fuzz_ckpt_scenes), the rest is a
 * checkpoint file.  The header's payload length, checksum and scene hash
 * are recomputed over the mutated bytes, so a mutant is not refused by the
 * first checks and reaches the section parser; the restored world then
 * steps twice.  The scenes are loaded once (read-only after loading). */
#define HDR 80
#define OFF_HASH 32 /* magic 8, format 4, byte-order mark 4, version 16 */
#define OFF_LEN 40
#define OFF_SUM 48
int dx_fuzz_checkpoint(const uint8_t *data, size_t n) {
  if (n < 1) return 0;
  int which = data[0] % DX_FUZZ_NCKPT_SCENES;
  dx_scene *scene = ckpt_scene(which);
  dx_error e = {0};
  uint8_t *f = malloc(n);
  if (!f) return 0;
  memcpy(f, data + 1, n - 1);
  size_t len = n - 1;
  if (len >= HDR) {
    uint64_t pl = len - HDR, sum = fnv64(f + HDR, pl), sh = dx_checkpoint_scene_hash(scene);
    memcpy(f + OFF_HASH, &sh, 8);
    memcpy(f + OFF_LEN, &pl, 8);
    memcpy(f + OFF_SUM, &sum, 8);
  }
  dx_sim *sim = NULL;
  if (write_temp(f, len) == 0 && dx_sim_create(scene, &sim, &e) == DX_OK &&
      dx_sim_restore(sim, temp_path(), &e) == DX_OK)
    (void)dx_sim_step(sim, 2, &e);
  note("checkpoint", &e);
  dx_sim_destroy(sim);
  free(f);
  return 0;
}

/* Input: a pairs file ("dexfem-pairs 1"); the pairs read then go through
 * the reference narrow phase, as `dexfem contact` does. */
int dx_fuzz_pairs(const uint8_t *data, size_t n) {
  dx_pairs_file *pf = NULL;
  dx_error e = {0};
  if (write_temp(data, n) == 0 && dx_pairs_file_read(temp_path(), &pf, &e) == DX_OK) {
    dx_overlap ov;
    if (pf->count > 0 && dx_overlap_buf_alloc(&ov, pf->count, &e) == DX_OK) {
      dx_polys polys = dx_pairs_file_polys(pf);
      dx_narrow_ref(&polys, pf->pi, pf->pj, pf->count, &ov);
      dx_overlap_buf_free(&ov);
    }
  }
  note("pairs", &e);
  dx_pairs_file_destroy(pf);
  return 0;
}
