/* Run-time selection among the compiled variants of a fast kernel.
 *
 * At the end of a fast kernel file, after defining DX_FN(name):
 *   DX_DISPATCH(void, dx_narrow_fast, (const dx_polys *ps, size_t n), (ps, n))
 * In the baseline compilation this also defines dx_narrow_fast itself, which
 * calls name_avx512, name_avx2 or name_base according to dx_simd_active(). */
#ifndef DX_KERNELS_DISPATCH_H
#define DX_KERNELS_DISPATCH_H

#include "kernels.h"
#include "simd.h"

#if DX_W == 1 && defined(DX_SIMD_NONE_BUILD)
#define DX_DISPATCH(ret, name, params, args) \
  ret name params { return name##_base args; }
#elif DX_W == 1
#define DX_DISPATCH(ret, name, params, args)                    \
  ret name##_avx512 params;                                     \
  ret name##_avx2 params;                                       \
  ret name params {                                             \
    switch (dx_simd_active()) {                                 \
      case DX_SIMD_AVX512: return name##_avx512 args;           \
      case DX_SIMD_AVX2: return name##_avx2 args;               \
      default: return name##_base args;                         \
    }                                                           \
  }
#else
#define DX_DISPATCH(ret, name, params, args)
#endif

#endif
