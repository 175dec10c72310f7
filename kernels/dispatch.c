/* Which SIMD variant the fast kernels run: the best the CPU has, unless the
 * DX_SIMD environment variable (none|avx2|avx512) or dx_simd_set says
 * otherwise. */
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "kernels.h"

/* The process-wide SIMD level (the library's one global setting: every
 * simulation uses it).  Atomic because two simulations may step on two
 * threads while a third sets it; relaxed, as it orders nothing else. */
static _Atomic int active = -2; /* -2: not resolved yet */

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
  atomic_store_explicit(&active, level, memory_order_relaxed);
  return DX_OK;
}

dx_simd_level dx_simd_get(void) { return dx_simd_active(); }

dx_simd_level dx_simd_active(void) {
  int a = atomic_load_explicit(&active, memory_order_relaxed);
  /* Threads resolving at once all compute the same value. */
  if (a == -2) {
    dx_simd_level lvl = dx_simd_best();
    const char *env = getenv("DX_SIMD");
    if (env && *env) {
      if (!strcmp(env, "none") || !strcmp(env, "scalar")) lvl = DX_SIMD_NONE;
      else if (!strcmp(env, "avx2") && lvl >= DX_SIMD_AVX2) lvl = DX_SIMD_AVX2;
      /* "avx512"/"auto" or an unavailable level: keep the best */
    }
    /* unless dx_simd_set chose meanwhile */
    int unresolved = -2;
    atomic_compare_exchange_strong_explicit(&active, &unresolved, (int)lvl, memory_order_relaxed,
                                            memory_order_relaxed);
    a = atomic_load_explicit(&active, memory_order_relaxed);
  }
  return (dx_simd_level)a;
}
