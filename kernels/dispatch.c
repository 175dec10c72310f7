/* Which SIMD variant the fast kernels run: the best the CPU has, unless the
 * DX_SIMD environment variable (none|avx2|avx512) or dx_simd_set says
 * otherwise. */
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "kernels.h"

static int active = -2; /* -2: not resolved yet */

dx_simd_level dx_simd_best(void) {
#ifdef DX_SIMD_NONE_BUILD
  return DX_SIMD_NONE;
#else
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512vl"))
    return DX_SIMD_AVX512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return DX_SIMD_AVX2;
  return DX_SIMD_NONE;
#endif
}

const char *dx_simd_name(dx_simd_level level) {
  switch (level) {
    case DX_SIMD_AUTO: return "auto";
    case DX_SIMD_NONE: return "none";
    case DX_SIMD_AVX2: return "avx2";
    case DX_SIMD_AVX512: return "avx512";
  }
  return "?";
}

dx_status dx_simd_set(dx_simd_level level, dx_error *err) {
  dx_simd_level best = dx_simd_best();
  if (level == DX_SIMD_AUTO) level = best;
  if (level < DX_SIMD_NONE || level > best)
    return dx_error_set(err, DX_ERR_UNSUPPORTED,
                        "SIMD level '%s' is not available (this CPU and build support up to '%s')",
                        dx_simd_name(level), dx_simd_name(best));
  active = level;
  return DX_OK;
}

dx_simd_level dx_simd_get(void) { return dx_simd_active(); }

dx_simd_level dx_simd_active(void) {
  /* Benign race: every thread computes the same value. */
  if (active == -2) {
    dx_simd_level lvl = dx_simd_best();
    const char *env = getenv("DX_SIMD");
    if (env && *env) {
      if (!strcmp(env, "none") || !strcmp(env, "scalar")) lvl = DX_SIMD_NONE;
      else if (!strcmp(env, "avx2") && lvl >= DX_SIMD_AVX2) lvl = DX_SIMD_AVX2;
      /* "avx512"/"auto" or an unavailable level: keep the best */
    }
    active = lvl;
  }
  return (dx_simd_level)active;
}
