/* The wide-double type the fast kernels are written against, once.
 *
 * A fast kernel source is compiled three times: with -mavx512f (8 lanes),
 * with -mavx2 -mfma (4 lanes) and with the baseline flags (1 lane, the scalar
 * fallback).  DX_ISA names the variant and DX_FN(name) gives each compiled
 * copy its own symbol (name_avx512, name_avx2, name_base); kernels/dispatch.c
 * picks one at run time from the CPU and the DX_SIMD setting, so one binary
 * runs on any x86-64.
 *
 * Only operations with a direct instruction are here; a kernel that needs
 * more writes it in terms of these. */
#ifndef DX_KERNELS_SIMD_H
#define DX_KERNELS_SIMD_H

#include <stdint.h>

#define DX_CAT_(a, b) a##_##b
#define DX_CAT(a, b) DX_CAT_(a, b)

#if defined(__AVX512F__) && !defined(DX_FORCE_SCALAR)
#include <immintrin.h>
#define DX_ISA avx512
#define DX_W 8
typedef __m512d dx_wd;
typedef __mmask8 dx_wm;
static inline dx_wd dx_set1(double a) { return _mm512_set1_pd(a); }
static inline dx_wd dx_load(const double *p) { return _mm512_loadu_pd(p); }
static inline void dx_store(double *p, dx_wd a) { _mm512_storeu_pd(p, a); }
static inline dx_wd dx_add(dx_wd a, dx_wd b) { return _mm512_add_pd(a, b); }
static inline dx_wd dx_sub(dx_wd a, dx_wd b) { return _mm512_sub_pd(a, b); }
static inline dx_wd dx_mul(dx_wd a, dx_wd b) { return _mm512_mul_pd(a, b); }
static inline dx_wd dx_div(dx_wd a, dx_wd b) { return _mm512_div_pd(a, b); }
static inline dx_wd dx_min(dx_wd a, dx_wd b) { return _mm512_min_pd(a, b); }
static inline dx_wd dx_max(dx_wd a, dx_wd b) { return _mm512_max_pd(a, b); }
static inline dx_wd dx_sqrt(dx_wd a) { return _mm512_sqrt_pd(a); }
/* a*b + c with a single rounding */
static inline dx_wd dx_fma(dx_wd a, dx_wd b, dx_wd c) { return _mm512_fmadd_pd(a, b, c); }
static inline dx_wm dx_lt(dx_wd a, dx_wd b) { return _mm512_cmp_pd_mask(a, b, _CMP_LT_OQ); }
static inline dx_wm dx_le(dx_wd a, dx_wd b) { return _mm512_cmp_pd_mask(a, b, _CMP_LE_OQ); }
static inline dx_wm dx_gt(dx_wd a, dx_wd b) { return _mm512_cmp_pd_mask(a, b, _CMP_GT_OQ); }
static inline dx_wm dx_and(dx_wm a, dx_wm b) { return (dx_wm)(a & b); }
static inline dx_wm dx_or(dx_wm a, dx_wm b) { return (dx_wm)(a | b); }
static inline int dx_any(dx_wm m) { return m != 0; }
static inline int dx_mask_bits(dx_wm m) { return (int)m; }
/* m ? a : b per lane */
static inline dx_wd dx_select(dx_wm m, dx_wd a, dx_wd b) { return _mm512_mask_blend_pd(m, b, a); }
/* p[idx[k]] for each lane k */
static inline dx_wd dx_gather(const double *p, const int32_t *idx) {
  return _mm512_i32gather_pd(_mm256_loadu_si256((const __m256i *)idx), p, 8);
}
/* the first n lanes (0 < n < DX_W) of p, the others 0; and their store:
 * the memory past p + n is neither read nor written */
static inline dx_wd dx_load_n(const double *p, int n) {
  return _mm512_maskz_loadu_pd((__mmask8)((1u << n) - 1), p);
}
static inline void dx_store_n(double *p, dx_wd a, int n) {
  _mm512_mask_storeu_pd(p, (__mmask8)((1u << n) - 1), a);
}

#elif defined(__AVX2__) && !defined(DX_FORCE_SCALAR)
#include <immintrin.h>
#define DX_ISA avx2
#define DX_W 4
typedef __m256d dx_wd;
typedef __m256d dx_wm;
static inline dx_wd dx_set1(double a) { return _mm256_set1_pd(a); }
static inline dx_wd dx_load(const double *p) { return _mm256_loadu_pd(p); }
static inline void dx_store(double *p, dx_wd a) { _mm256_storeu_pd(p, a); }
static inline dx_wd dx_add(dx_wd a, dx_wd b) { return _mm256_add_pd(a, b); }
static inline dx_wd dx_sub(dx_wd a, dx_wd b) { return _mm256_sub_pd(a, b); }
static inline dx_wd dx_mul(dx_wd a, dx_wd b) { return _mm256_mul_pd(a, b); }
static inline dx_wd dx_div(dx_wd a, dx_wd b) { return _mm256_div_pd(a, b); }
static inline dx_wd dx_min(dx_wd a, dx_wd b) { return _mm256_min_pd(a, b); }
static inline dx_wd dx_max(dx_wd a, dx_wd b) { return _mm256_max_pd(a, b); }
static inline dx_wd dx_sqrt(dx_wd a) { return _mm256_sqrt_pd(a); }
static inline dx_wd dx_fma(dx_wd a, dx_wd b, dx_wd c) { return _mm256_fmadd_pd(a, b, c); }
static inline dx_wm dx_lt(dx_wd a, dx_wd b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
static inline dx_wm dx_le(dx_wd a, dx_wd b) { return _mm256_cmp_pd(a, b, _CMP_LE_OQ); }
static inline dx_wm dx_gt(dx_wd a, dx_wd b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
static inline dx_wm dx_and(dx_wm a, dx_wm b) { return _mm256_and_pd(a, b); }
static inline dx_wm dx_or(dx_wm a, dx_wm b) { return _mm256_or_pd(a, b); }
static inline int dx_any(dx_wm m) { return _mm256_movemask_pd(m) != 0; }
static inline int dx_mask_bits(dx_wm m) { return _mm256_movemask_pd(m); }
static inline dx_wd dx_select(dx_wm m, dx_wd a, dx_wd b) { return _mm256_blendv_pd(b, a, m); }
static inline dx_wd dx_gather(const double *p, const int32_t *idx) {
  return _mm256_i32gather_pd(p, _mm_loadu_si128((const __m128i *)idx), 8);
}
static inline __m256i dx_mask_n_(int n) {
  return _mm256_cmpgt_epi64(_mm256_set1_epi64x(n), _mm256_setr_epi64x(0, 1, 2, 3));
}
static inline dx_wd dx_load_n(const double *p, int n) { return _mm256_maskload_pd(p, dx_mask_n_(n)); }
static inline void dx_store_n(double *p, dx_wd a, int n) { _mm256_maskstore_pd(p, dx_mask_n_(n), a); }

#else
#include <math.h>
#define DX_ISA base
#define DX_W 1
typedef double dx_wd;
typedef int dx_wm;
static inline dx_wd dx_set1(double a) { return a; }
static inline dx_wd dx_load(const double *p) { return *p; }
static inline void dx_store(double *p, dx_wd a) { *p = a; }
static inline dx_wd dx_add(dx_wd a, dx_wd b) { return a + b; }
static inline dx_wd dx_sub(dx_wd a, dx_wd b) { return a - b; }
static inline dx_wd dx_mul(dx_wd a, dx_wd b) { return a * b; }
static inline dx_wd dx_div(dx_wd a, dx_wd b) { return a / b; }
static inline dx_wd dx_min(dx_wd a, dx_wd b) { return a < b ? a : b; }
static inline dx_wd dx_max(dx_wd a, dx_wd b) { return a > b ? a : b; }
static inline dx_wd dx_sqrt(dx_wd a) { return sqrt(a); }
/* fma() keeps the single rounding of the wide variants, so all three give
 * bitwise-equal results for the same lane arithmetic. */
static inline dx_wd dx_fma(dx_wd a, dx_wd b, dx_wd c) { return fma(a, b, c); }
static inline dx_wm dx_lt(dx_wd a, dx_wd b) { return a < b; }
static inline dx_wm dx_le(dx_wd a, dx_wd b) { return a <= b; }
static inline dx_wm dx_gt(dx_wd a, dx_wd b) { return a > b; }
static inline dx_wm dx_and(dx_wm a, dx_wm b) { return a && b; }
static inline dx_wm dx_or(dx_wm a, dx_wm b) { return a || b; }
static inline int dx_any(dx_wm m) { return m != 0; }
static inline int dx_mask_bits(dx_wm m) { return m ? 1 : 0; }
static inline dx_wd dx_select(dx_wm m, dx_wd a, dx_wd b) { return m ? a : b; }
static inline dx_wd dx_gather(const double *p, const int32_t *idx) { return p[idx[0]]; }
/* one lane: n is never below 1 where these are called (0 < n < DX_W has
 * no solution), so they exist only for the source to compile once */
static inline dx_wd dx_load_n(const double *p, int n) { return n > 0 ? *p : 0.0; }
static inline void dx_store_n(double *p, dx_wd a, int n) { if (n > 0) *p = a; }
#endif

/* The per-variant symbol of a fast kernel. */
#define DX_FN(name) DX_CAT(name, DX_ISA)

#endif
