/* dexfem: DEM of breakable convex polygons with XFEM fracture.  Public API.
 *
 * Conventions: every function that can fail returns a dx_status and, when the
 * caller passes a dx_error, fills it with a message that names what was wrong
 * (file, key, particle id, value).  The library never prints to stdout and
 * never exits.  Objects come in create/destroy pairs; destroy accepts NULL.
 * All physical quantities are SI (m, kg, s, N, Pa); 2D bodies have a unit
 * out-of-plane thickness unless the scene says otherwise. */
#ifndef DEXFEM_DEXFEM_H
#define DEXFEM_DEXFEM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define DX_VERSION_MAJOR 0
#define DX_VERSION_MINOR 1
#define DX_VERSION_PATCH 0
#define DX_VERSION_STRING "0.1.0"

typedef enum dx_status {
  DX_OK = 0,
  DX_ERR_IO,          /* a file could not be opened, read or written */
  DX_ERR_PARSE,       /* malformed JSON or text */
  DX_ERR_SCENE,       /* a scene value broke a rule (range, type, unknown key) */
  DX_ERR_GEOMETRY,    /* non-convex, degenerate or overlapping polygons */
  DX_ERR_NOMEM,       /* allocation failed */
  DX_ERR_NUMERIC,     /* NaN/inf appeared, or a factorization failed */
  DX_ERR_CHECKPOINT,  /* damaged, truncated or mismatched checkpoint */
  DX_ERR_UNSUPPORTED, /* a feature this build does not have */
  DX_ERR_INTERRUPTED, /* the run was stopped by a signal */
  DX_ERR_INTERNAL     /* a bug: please report */
} dx_status;

#define DX_ERROR_MESSAGE_MAX 1024

/* Filled by failing calls.  message is always NUL-terminated. */
typedef struct dx_error {
  dx_status status;
  char message[DX_ERROR_MESSAGE_MAX];
} dx_error;

const char *dx_status_name(dx_status s);
const char *dx_version(void);

/* SIMD level used by the fast kernels.  DX_SIMD_AUTO picks the best the CPU
 * has; the environment variable DX_SIMD=none|avx2|avx512 overrides it. */
typedef enum dx_simd_level {
  DX_SIMD_AUTO = -1,
  DX_SIMD_NONE = 0, /* fast kernels with one lane (scalar fallback) */
  DX_SIMD_AVX2 = 1,
  DX_SIMD_AVX512 = 2
} dx_simd_level;

/* Selects the SIMD level; a level the CPU or the build lacks is refused. */
dx_status dx_simd_set(dx_simd_level level, dx_error *err);
dx_simd_level dx_simd_get(void);
const char *dx_simd_name(dx_simd_level level);

/* ---- scenes --------------------------------------------------------- */
typedef struct dx_scene dx_scene;

/* Loads and validates a scene file (JSON, comments allowed).  overrides are
 * "key.path=value" strings applied before validation, as with --set. */
dx_status dx_scene_load(const char *path, const char *const *overrides,
                        int n_overrides, dx_scene **out, dx_error *err);
void dx_scene_destroy(dx_scene *scene);
/* The resolved scene (every default filled in) as a JSON text, malloc'ed;
 * the caller frees it. */
dx_status dx_scene_to_json(const dx_scene *scene, char **json, dx_error *err);

/* ---- world ---------------------------------------------------------- */
typedef struct dx_world dx_world;

/* The bare DEM world of a scene without a protocol or breakage (those need
 * dx_sim_create: DX_ERR_UNSUPPORTED here). */
dx_status dx_world_create(const dx_scene *scene, dx_world **out, dx_error *err);
void dx_world_destroy(dx_world *world);
/* Advances n steps of the pipeline. */
dx_status dx_world_step(dx_world *world, int64_t n, dx_error *err);
/* FNV-1a hash of the dynamic state (poses, velocities, contact history):
 * equal hashes mean bitwise-equal states. */
uint64_t dx_world_hash(const dx_world *world);
double dx_world_time(const dx_world *world);     /* s */
double dx_world_dt(const dx_world *world);       /* s */
size_t dx_world_particle_count(const dx_world *world);
size_t dx_world_contact_count(const dx_world *world);

/* ---- simulation ----------------------------------------------------- */
/* A world with what acts on it from above: the scene's loading protocol
 * (the shear box) and the breakage state.  This is what `dexfem run` runs;
 * a scene with a shear box or breakage needs it (dx_world_create refuses
 * such a scene, whose walls would never move). */
typedef struct dx_sim dx_sim;

/* Creates the simulation of a scene; the scene must outlive it. */
dx_status dx_sim_create(const dx_scene *scene, dx_sim **out, dx_error *err);
void dx_sim_destroy(dx_sim *sim);

#ifdef __cplusplus
}
#endif
#endif
