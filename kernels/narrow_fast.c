/* Narrow phase, fast version.  Same geometry and the same rules as
 * kernels/narrow_ref.c (read its header for the sign rule of n and the
 * degenerate cases); what changes is the method for the generic pair,
 * which needs no Sutherland-Hodgman passes at all:
 *
 *   1. Side tests, SIMD within the pair: the side of every vertex of i with
 *      respect to every edge line of j, and of every vertex of j with respect
 *      to every edge line of i, as bit masks "vertex strictly outside".  The
 *      expression and the local coordinates are the reference's, so the
 *      values are bitwise the reference's side values.  The masks are their
 *      sign bits; a value 0 or -0 (where the sign bit and "< 0" differ) is
 *      detected on the smallest |value| and sends the pair to the reference,
 *      unless step 2 found a separating line first (a -0 counts as outside
 *      there, which is right: with every vertex of one polygon on or outside
 *      a line of the other, the overlap has zero area, as the reference
 *      finds too).
 *   2. Separating-axis early exit: a row with every vertex outside separates
 *      the pair (area 0).  Many broad-phase candidates are near misses.
 *   3. Crossings from the masks: edge a of i and edge b of j cross iff the
 *      endpoints of a lie on opposite sides of line b AND the endpoints of b
 *      on opposite sides of line a (sign changes along a row are a xor of
 *      the mask with itself rotated by one).  No crossing and no containment
 *      means disjoint.
 *   4. For two convex polygons with two crossings the overlap is: the entry
 *      point E (i's edge enters j), the vertices of i after it up to the
 *      exit X, then X, then the vertices of j after X's edge up to E's edge.
 *      E and X are computed on i's edges with the reference's formula
 *      t = s_p / (s_p - s_q); area and centroid by the reference's fan
 *      formula, from E, so results agree with it to rounding (the reference
 *      may compute a crossing from an already clipped piece of the edge,
 *      starts its fan at another vertex and sums in another order).
 *   5. Anything else (a side value exactly 0: touching, shared vertices or
 *      coincident edges; containment; more than two crossings; a zero
 *      chord; an area near the reference's noise threshold) is handed to
 *      dx_narrow_ref, so both kernels agree on every degenerate case by
 *      construction.
 *
 * Two implementations of steps 1-4: fast_pair8 for polygons of at most 8
 * vertices each (every generated particle, the whole benchmark file), and
 * fast_pair for larger ones.  fast_pair8 keeps a polygon in the 8 lanes of
 * a v8 (one AVX-512 vector, two AVX2 ones, 8 scalars in the base build) and
 * has no loop or branch that depends on the data besides the exits of
 * steps 2 and 5: the side masks are two 64-bit 8 x 8 bit matrices, both
 * with a byte per vertex (edge) of i, so that the crossings come from word
 * operations without a transpose; the fan sums are masked lane sums over
 * the edges of the two runs, with the two pieces at X added apart.  Against
 * the previous version of this file, which gathered the vertices through
 * tables, built the overlap polygon and summed its fan serially: 1018
 * instead of 1420 instructions a pair on AVX2 (callgrind) and 1.8x faster
 * on AVX-512 (figures in docs/benchmarks-contact.md).  Every variant does
 * the same arithmetic in the same order (lane-wise IEEE operations, one
 * fixed tree for the lane sums), so base, AVX2 and AVX-512 give bitwise the
 * same results (tests/test_narrow.c checks it).  Coordinates are assumed
 * finite.
 *
 * The memory (dx_narrow_cached_fast, kernels.h stage 3b) runs the same
 * steps of fast_pair8, entered from a key: a separating key checks its one
 * row of side values and writes zeros; a crossing key computes both side
 * matrices, checks that the decision of step 3 lands on its two crossings
 * (cross_key_holds) and runs step 4 from the key, without waiting for the
 * crossings to be extracted; two consecutive crossing-key pairs run stage
 * by stage across the pair (cached_cross2).  A key that fails continues
 * into the full kernel from what was computed.  So the memory's outputs are
 * the full kernel's bits by construction, and its reference
 * (kernels/narrow_cached_ref.c) says the same with plain loops.
 *
 * OpenMP: static schedule over fixed chunks of pairs, and only from OMP_MIN
 * pairs on: the step pipeline calls this on every candidate every step, and
 * on a small world (tens to a few thousand pairs, a few us of work) waking
 * the thread team costs more than it saves.  Each pair is computed
 * independently, so the results are bitwise the same for any thread count
 * and either side of the threshold. */
#include <assert.h>
#include <math.h>
#include <stddef.h>

#include "contact_range.h"
#include "dispatch.h"
#include "kernels.h"
#include "narrow_common.h"
#include "simd.h"

/* padded vertex arrays: room for a whole last vector */
#define PAD_CAP (DX_MAX_VERTS + 8)
/* the per-pair steps: inlined into each loop whatever their number of
 * callers (the full kernel's loop was one function before the memory
 * split it into steps) */
#define ALWAYS_INLINE static inline __attribute__((always_inline))
/* pairs per OpenMP work item */
#define CHUNK 128
/* fewer pairs than this run on the calling thread only (~0.4 ms of work at
 * ~100 ns per pair, well above a thread wake-up) */
#define OMP_MIN 2048
/* A measurement build only, never the default (its outputs are wrong):
 * DX_NARROW_PROBE 1 takes the crossing keys of cached_cross2 unchecked
 * (no side matrices), 2 runs the check alone (a pair whose key holds is
 * written as zeros).  They split a warm pair's time between the check and
 * the overlap (docs/benchmarks-contact.md, "What the check costs"). */
#ifndef DX_NARROW_PROBE
#define DX_NARROW_PROBE 0
#endif
/* overlap polygon of the generic case: at most ni + nj + 2 vertices */
#define OV_CAP (2 * DX_MAX_VERTS + 2)

/* Side masks of the padded points (px, py), np real points, w.r.t. the line
 * a -> a + e: bit v of *out set when point v is strictly outside (right of
 * the line); returns 1 when some side value is exactly 0. */
static inline int side_bits(const double *px, const double *py, int np, double ax, double ay,
                            double ex, double ey, uint32_t *out) {
  dx_wd vax = dx_set1(ax), vay = dx_set1(ay), vex = dx_set1(ex), vey = dx_set1(ey);
  dx_wd zero = dx_set1(0.0);
  uint32_t lt = 0, le = 0;
  for (int c = 0; c * DX_W < np; c++) {
    dx_wd x = dx_load(px + c * DX_W), y = dx_load(py + c * DX_W);
    dx_wd v = dx_sub(dx_mul(vex, dx_sub(y, vay)), dx_mul(vey, dx_sub(x, vax)));
    lt |= (uint32_t)dx_mask_bits(dx_lt(v, zero)) << (c * DX_W);
    le |= (uint32_t)dx_mask_bits(dx_le(v, zero)) << (c * DX_W);
  }
  uint32_t full = np == 32 ? 0xffffffffu : (1u << np) - 1u;
  *out = lt & full;
  return ((lt ^ le) & full) != 0;
}

/* bit v set iff bits v and v + 1 (cyclic over n bits) differ */
static inline uint32_t changes(uint32_t bits, int n) {
  uint32_t next = (bits >> 1) | ((bits & 1u) << (n - 1));
  return bits ^ next;
}

/* any byte of x zero */
/* Bit b of the low byte set iff every valid byte of A (i's vertices, one
 * byte a vertex, below ROWI) has bit b set: edge line b of j has every
 * vertex of i outside it, a separating axis. */
static inline uint64_t rows_all_outside(uint64_t A, uint64_t ROWI) {
  uint64_t sa = A | ~ROWI;
  sa &= sa >> 32;
  sa &= sa >> 16;
  sa &= sa >> 8;
  return sa;
}

static inline int has_zero_byte(uint64_t x) {
  return ((x - 0x0101010101010101ull) & ~x & 0x8080808080808080ull) != 0;
}

/* ---- 8 lanes of doubles: one AVX-512 register, two AVX2 ones, or 8 scalars.
 * Lane v holds vertex (or edge) v of a polygon of at most 8 vertices.  Every
 * operation is lane-wise IEEE arithmetic, and the one horizontal operation
 * (v8_reduce4) adds the lanes in one fixed tree in all three variants, which
 * is what makes base, AVX2 and AVX-512 bitwise equal. */

#if DX_W == 8
typedef __m512d v8;
static inline v8 v8_set1(double a) { return _mm512_set1_pd(a); }
static inline v8 v8_add(v8 a, v8 b) { return _mm512_add_pd(a, b); }
static inline v8 v8_sub(v8 a, v8 b) { return _mm512_sub_pd(a, b); }
static inline v8 v8_mul(v8 a, v8 b) { return _mm512_mul_pd(a, b); }
static inline v8 v8_abs(v8 a) { return _mm512_abs_pd(a); }
/* lanes whose bit is clear become +0 */
static inline v8 v8_keep(unsigned bits, v8 a) { return _mm512_maskz_mov_pd((__mmask8)bits, a); }
static inline void v8_store(double *p, v8 a) { _mm512_storeu_pd(p, a); }
/* p[clamp(v)] - o and p[next(v)] - o, reading only p[0 .. n-1]: masked
 * loads merged into a broadcast, straight from memory (no permute on the
 * dependency chain) */
static inline v8 v8_load_poly(const double *p, int n, double o) {
  const v8 v = _mm512_mask_loadu_pd(_mm512_set1_pd(p[n - 1]), (__mmask8)((1u << n) - 1u), p);
  return _mm512_sub_pd(v, _mm512_set1_pd(o));
}
static inline v8 v8_load_next(const double *p, int n, double o) {
  const v8 v = _mm512_mask_loadu_pd(_mm512_set1_pd(p[0]), (__mmask8)((1u << (n - 1)) - 1u), p + 1);
  return _mm512_sub_pd(v, _mm512_set1_pd(o));
}
/* Side values of the points (px, py)[0..7] w.r.t. the 8 lines q + t e, as
 * the reference writes them: their sign bits (bit 8v + b: point v, line b)
 * and, in *zmin, the smallest |value| seen.  A sign bit means "< 0" only
 * when no value is 0 or -0, which the caller checks on *zmin. */
static inline uint64_t v8_side_bits(const double *px, const double *py, v8 qx, v8 qy, v8 ex,
                                    v8 ey, v8 *zmin) {
  uint64_t m = 0;
  v8 z = *zmin;
#pragma GCC unroll 4
  for (int v = 0; v < 8; v += 2) {
    const v8 d0 = _mm512_sub_pd(_mm512_mul_pd(ex, _mm512_sub_pd(_mm512_set1_pd(py[v]), qy)),
                                _mm512_mul_pd(ey, _mm512_sub_pd(_mm512_set1_pd(px[v]), qx)));
    const v8 d1 = _mm512_sub_pd(_mm512_mul_pd(ex, _mm512_sub_pd(_mm512_set1_pd(py[v + 1]), qy)),
                                _mm512_mul_pd(ey, _mm512_sub_pd(_mm512_set1_pd(px[v + 1]), qx)));
    /* vrangepd: min(|z|, |d|), sign cleared (imm 0b1010), one instruction */
    z = _mm512_range_pd(z, d0, 0xA);
    z = _mm512_range_pd(z, d1, 0xA);
    const __mmask16 w = _mm512_kunpackb(_mm512_movepi64_mask(_mm512_castpd_si512(d1)),
                                        _mm512_movepi64_mask(_mm512_castpd_si512(d0)));
    m |= (uint64_t)_cvtmask16_u32(w) << (8 * v);
  }
  *zmin = z;
  return m;
}
/* The same with the roles swapped: the points in the lanes (X, Y), the
 * lines broadcast from qx[a] + t ex[a]; bit 8a + w: point w outside line a. */
static inline uint64_t v8_side_bits_t(const double *qx, const double *qy, const double *ex,
                                      const double *ey, v8 X, v8 Y, v8 *zmin) {
  uint64_t m = 0;
  v8 z = *zmin;
#pragma GCC unroll 4
  for (int a = 0; a < 8; a += 2) {
    const v8 d0 = _mm512_sub_pd(
        _mm512_mul_pd(_mm512_set1_pd(ex[a]), _mm512_sub_pd(Y, _mm512_set1_pd(qy[a]))),
        _mm512_mul_pd(_mm512_set1_pd(ey[a]), _mm512_sub_pd(X, _mm512_set1_pd(qx[a]))));
    const v8 d1 = _mm512_sub_pd(
        _mm512_mul_pd(_mm512_set1_pd(ex[a + 1]), _mm512_sub_pd(Y, _mm512_set1_pd(qy[a + 1]))),
        _mm512_mul_pd(_mm512_set1_pd(ey[a + 1]), _mm512_sub_pd(X, _mm512_set1_pd(qx[a + 1]))));
    z = _mm512_range_pd(z, d0, 0xA);
    z = _mm512_range_pd(z, d1, 0xA);
    const __mmask16 w = _mm512_kunpackb(_mm512_movepi64_mask(_mm512_castpd_si512(d1)),
                                        _mm512_movepi64_mask(_mm512_castpd_si512(d0)));
    m |= (uint64_t)_cvtmask16_u32(w) << (8 * a);
  }
  *zmin = z;
  return m;
}
/* some lane <= 0 */
static inline int v8_any_le0(v8 a) {
  return _mm512_cmp_pd_mask(a, _mm512_setzero_pd(), _CMP_LE_OQ) != 0;
}
/* bit v: the sign bit of lane v */
static inline unsigned v8_signs(v8 a) {
  return (unsigned)_cvtmask8_u32(_mm512_movepi64_mask(_mm512_castpd_si512(a)));
}
/* r[q] = the lanes of the q-th vector added as ((0+4)+(2+6)) + ((1+5)+(3+7)) */
static inline void v8_reduce4(v8 a, v8 b, v8 c, v8 d, double r[4]) {
  const v8 ab = _mm512_add_pd(_mm512_shuffle_f64x2(a, b, 0x44), _mm512_shuffle_f64x2(a, b, 0xEE));
  const v8 cd = _mm512_add_pd(_mm512_shuffle_f64x2(c, d, 0x44), _mm512_shuffle_f64x2(c, d, 0xEE));
  v8 s = _mm512_add_pd(_mm512_shuffle_f64x2(ab, cd, 0x88), _mm512_shuffle_f64x2(ab, cd, 0xDD));
  s = _mm512_add_pd(s, _mm512_permute_pd(s, 0x55));
  double t[8];
  _mm512_storeu_pd(t, s);
  r[0] = t[0], r[1] = t[2], r[2] = t[4], r[3] = t[6];
}

#elif DX_W == 4
typedef struct v8 {
  __m256d lo, hi; /* lanes 0-3, 4-7 */
} v8;
/* lane v of lanes64[n]: all ones for v < n */
static const int64_t lanes64[9][8] __attribute__((aligned(64))) = {
    {0, 0, 0, 0, 0, 0, 0, 0},        {-1, 0, 0, 0, 0, 0, 0, 0},
    {-1, -1, 0, 0, 0, 0, 0, 0},      {-1, -1, -1, 0, 0, 0, 0, 0},
    {-1, -1, -1, -1, 0, 0, 0, 0},    {-1, -1, -1, -1, -1, 0, 0, 0},
    {-1, -1, -1, -1, -1, -1, 0, 0},  {-1, -1, -1, -1, -1, -1, -1, 0},
    {-1, -1, -1, -1, -1, -1, -1, -1}};
static inline v8 v8_set1(double a) { return (v8){_mm256_set1_pd(a), _mm256_set1_pd(a)}; }
static inline v8 v8_add(v8 a, v8 b) {
  return (v8){_mm256_add_pd(a.lo, b.lo), _mm256_add_pd(a.hi, b.hi)};
}
static inline v8 v8_sub(v8 a, v8 b) {
  return (v8){_mm256_sub_pd(a.lo, b.lo), _mm256_sub_pd(a.hi, b.hi)};
}
static inline v8 v8_mul(v8 a, v8 b) {
  return (v8){_mm256_mul_pd(a.lo, b.lo), _mm256_mul_pd(a.hi, b.hi)};
}
static inline v8 v8_abs(v8 a) {
  const __m256d m = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffll));
  return (v8){_mm256_and_pd(a.lo, m), _mm256_and_pd(a.hi, m)};
}
static inline v8 v8_keep(unsigned bits, v8 a) {
  const __m256i b = _mm256_set1_epi64x(bits);
  const __m256i l0 = _mm256_setr_epi64x(1, 2, 4, 8), l1 = _mm256_setr_epi64x(16, 32, 64, 128);
  const __m256d m0 = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(b, l0), l0));
  const __m256d m1 = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(b, l1), l1));
  return (v8){_mm256_and_pd(a.lo, m0), _mm256_and_pd(a.hi, m1)};
}
static inline void v8_store(double *p, v8 a) {
  _mm256_storeu_pd(p, a.lo);
  _mm256_storeu_pd(p + 4, a.hi);
}
static inline v8 v8_load_poly(const double *p, int n, double o) {
  const __m256i m0 = _mm256_load_si256((const __m256i *)lanes64[n]);
  const __m256i m1 = _mm256_load_si256((const __m256i *)(lanes64[n] + 4));
  const __m256d last = _mm256_set1_pd(p[n - 1]), vo = _mm256_set1_pd(o);
  const __m256d lo = _mm256_blendv_pd(last, _mm256_maskload_pd(p, m0), _mm256_castsi256_pd(m0));
  const __m256d hi = _mm256_blendv_pd(last, _mm256_maskload_pd(p + 4, m1), _mm256_castsi256_pd(m1));
  return (v8){_mm256_sub_pd(lo, vo), _mm256_sub_pd(hi, vo)};
}
static inline v8 v8_load_next(const double *p, int n, double o) {
  const __m256i m0 = _mm256_load_si256((const __m256i *)lanes64[n - 1]);
  const __m256i m1 = _mm256_load_si256((const __m256i *)(lanes64[n - 1] + 4));
  const __m256d first = _mm256_set1_pd(p[0]), vo = _mm256_set1_pd(o);
  const __m256d lo =
      _mm256_blendv_pd(first, _mm256_maskload_pd(p + 1, m0), _mm256_castsi256_pd(m0));
  const __m256d hi =
      _mm256_blendv_pd(first, _mm256_maskload_pd(p + 5, m1), _mm256_castsi256_pd(m1));
  return (v8){_mm256_sub_pd(lo, vo), _mm256_sub_pd(hi, vo)};
}
/* as the AVX-512 version: sign bits, and min |value| in *zmin */
static inline uint64_t v8_side_bits(const double *px, const double *py, v8 qx, v8 qy, v8 ex,
                                    v8 ey, v8 *zmin) {
  uint64_t m = 0;
  const __m256d abs = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffll));
  __m256d z0 = zmin->lo, z1 = zmin->hi;
#pragma GCC unroll 8
  for (int v = 0; v < 8; v++) {
    const __m256d vx = _mm256_set1_pd(px[v]), vy = _mm256_set1_pd(py[v]);
    const __m256d d0 = _mm256_sub_pd(_mm256_mul_pd(ex.lo, _mm256_sub_pd(vy, qy.lo)),
                                     _mm256_mul_pd(ey.lo, _mm256_sub_pd(vx, qx.lo)));
    const __m256d d1 = _mm256_sub_pd(_mm256_mul_pd(ex.hi, _mm256_sub_pd(vy, qy.hi)),
                                     _mm256_mul_pd(ey.hi, _mm256_sub_pd(vx, qx.hi)));
    z0 = _mm256_min_pd(z0, _mm256_and_pd(d0, abs));
    z1 = _mm256_min_pd(z1, _mm256_and_pd(d1, abs));
    m |= (uint64_t)(_mm256_movemask_pd(d0) | (_mm256_movemask_pd(d1) << 4)) << (8 * v);
  }
  zmin->lo = z0, zmin->hi = z1;
  return m;
}
static inline uint64_t v8_side_bits_t(const double *qx, const double *qy, const double *ex,
                                      const double *ey, v8 X, v8 Y, v8 *zmin) {
  uint64_t m = 0;
  const __m256d abs = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffll));
  __m256d z0 = zmin->lo, z1 = zmin->hi;
#pragma GCC unroll 8
  for (int a = 0; a < 8; a++) {
    const __m256d vqx = _mm256_set1_pd(qx[a]), vqy = _mm256_set1_pd(qy[a]);
    const __m256d vex = _mm256_set1_pd(ex[a]), vey = _mm256_set1_pd(ey[a]);
    const __m256d d0 = _mm256_sub_pd(_mm256_mul_pd(vex, _mm256_sub_pd(Y.lo, vqy)),
                                     _mm256_mul_pd(vey, _mm256_sub_pd(X.lo, vqx)));
    const __m256d d1 = _mm256_sub_pd(_mm256_mul_pd(vex, _mm256_sub_pd(Y.hi, vqy)),
                                     _mm256_mul_pd(vey, _mm256_sub_pd(X.hi, vqx)));
    z0 = _mm256_min_pd(z0, _mm256_and_pd(d0, abs));
    z1 = _mm256_min_pd(z1, _mm256_and_pd(d1, abs));
    m |= (uint64_t)(_mm256_movemask_pd(d0) | (_mm256_movemask_pd(d1) << 4)) << (8 * a);
  }
  zmin->lo = z0, zmin->hi = z1;
  return m;
}
static inline int v8_any_le0(v8 a) {
  const __m256d z = _mm256_setzero_pd();
  return _mm256_movemask_pd(_mm256_or_pd(_mm256_cmp_pd(a.lo, z, _CMP_LE_OQ),
                                         _mm256_cmp_pd(a.hi, z, _CMP_LE_OQ))) != 0;
}
static inline unsigned v8_signs(v8 a) {
  return (unsigned)(_mm256_movemask_pd(a.lo) | (_mm256_movemask_pd(a.hi) << 4));
}
static inline void v8_reduce4(v8 a, v8 b, v8 c, v8 d, double r[4]) {
  const __m256d A = _mm256_add_pd(a.lo, a.hi), B = _mm256_add_pd(b.lo, b.hi);
  const __m256d C = _mm256_add_pd(c.lo, c.hi), D = _mm256_add_pd(d.lo, d.hi);
  const __m256d ab =
      _mm256_add_pd(_mm256_permute2f128_pd(A, B, 0x20), _mm256_permute2f128_pd(A, B, 0x31));
  const __m256d cd =
      _mm256_add_pd(_mm256_permute2f128_pd(C, D, 0x20), _mm256_permute2f128_pd(C, D, 0x31));
  double t[4];
  _mm256_storeu_pd(t, _mm256_hadd_pd(ab, cd)); /* a, c, b, d */
  r[0] = t[0], r[1] = t[2], r[2] = t[1], r[3] = t[3];
}

#else
/* lane v of clamp64[n]: min(v, n - 1) (lanes past the last vertex repeat it);
 * of next64[n]: the vertex after v, 0 after n - 1 (and on padded lanes) */
static const int64_t clamp64[9][8] __attribute__((aligned(64))) = {
    {0, 0, 0, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0, 0, 0}, {0, 1, 1, 1, 1, 1, 1, 1},
    {0, 1, 2, 2, 2, 2, 2, 2}, {0, 1, 2, 3, 3, 3, 3, 3}, {0, 1, 2, 3, 4, 4, 4, 4},
    {0, 1, 2, 3, 4, 5, 5, 5}, {0, 1, 2, 3, 4, 5, 6, 6}, {0, 1, 2, 3, 4, 5, 6, 7}};
static const int64_t next64[9][8] __attribute__((aligned(64))) = {
    {0, 0, 0, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0, 0, 0}, {1, 0, 0, 0, 0, 0, 0, 0},
    {1, 2, 0, 0, 0, 0, 0, 0}, {1, 2, 3, 0, 0, 0, 0, 0}, {1, 2, 3, 4, 0, 0, 0, 0},
    {1, 2, 3, 4, 5, 0, 0, 0}, {1, 2, 3, 4, 5, 6, 0, 0}, {1, 2, 3, 4, 5, 6, 7, 0}};

typedef struct v8 {
  double l[8];
} v8;
static inline v8 v8_set1(double a) {
  v8 r;
  for (int v = 0; v < 8; v++) r.l[v] = a;
  return r;
}
static inline v8 v8_add(v8 a, v8 b) {
  for (int v = 0; v < 8; v++) a.l[v] += b.l[v];
  return a;
}
static inline v8 v8_sub(v8 a, v8 b) {
  for (int v = 0; v < 8; v++) a.l[v] -= b.l[v];
  return a;
}
static inline v8 v8_mul(v8 a, v8 b) {
  for (int v = 0; v < 8; v++) a.l[v] *= b.l[v];
  return a;
}
static inline v8 v8_abs(v8 a) {
  for (int v = 0; v < 8; v++) a.l[v] = fabs(a.l[v]);
  return a;
}
static inline v8 v8_keep(unsigned bits, v8 a) {
  for (int v = 0; v < 8; v++) a.l[v] = (bits >> v) & 1u ? a.l[v] : 0.0;
  return a;
}
static inline void v8_store(double *p, v8 a) {
  for (int v = 0; v < 8; v++) p[v] = a.l[v];
}
static inline v8 v8_load_poly(const double *p, int n, double o) {
  v8 r;
  for (int v = 0; v < 8; v++) r.l[v] = p[clamp64[n][v]] - o;
  return r;
}
static inline v8 v8_load_next(const double *p, int n, double o) {
  v8 r;
  for (int v = 0; v < 8; v++) r.l[v] = p[next64[n][v]] - o;
  return r;
}
static inline uint64_t v8_side_bits(const double *px, const double *py, v8 qx, v8 qy, v8 ex,
                                    v8 ey, v8 *zmin) {
  uint64_t m = 0;
  for (int v = 0; v < 8; v++)
    for (int b = 0; b < 8; b++) {
      const double d = ex.l[b] * (py[v] - qy.l[b]) - ey.l[b] * (px[v] - qx.l[b]);
      const double ad = fabs(d);
      zmin->l[b] = zmin->l[b] < ad ? zmin->l[b] : ad; /* min(|z|, |d|), as vrangepd */
      m |= (uint64_t)(signbit(d) != 0) << (8 * v + b);
    }
  return m;
}
static inline uint64_t v8_side_bits_t(const double *qx, const double *qy, const double *ex,
                                      const double *ey, v8 X, v8 Y, v8 *zmin) {
  uint64_t m = 0;
  for (int a = 0; a < 8; a++)
    for (int w = 0; w < 8; w++) {
      const double d = ex[a] * (Y.l[w] - qy[a]) - ey[a] * (X.l[w] - qx[a]);
      const double ad = fabs(d);
      zmin->l[w] = zmin->l[w] < ad ? zmin->l[w] : ad;
      m |= (uint64_t)(signbit(d) != 0) << (8 * a + w);
    }
  return m;
}
static inline int v8_any_le0(v8 a) {
  int r = 0;
  for (int v = 0; v < 8; v++) r |= a.l[v] <= 0;
  return r;
}
static inline unsigned v8_signs(v8 a) {
  unsigned r = 0;
  for (int v = 0; v < 8; v++) r |= (unsigned)(signbit(a.l[v]) != 0) << v;
  return r;
}
static inline void v8_reduce4(v8 a, v8 b, v8 c, v8 d, double r[4]) {
  r[0] = tree8(a.l), r[1] = tree8(b.l), r[2] = tree8(c.l), r[3] = tree8(d.l);
}
#endif


/* The common case, both polygons with at most 8 vertices, one polygon in
 * the 8 lanes of a v8.  No loop here depends on the data: the side values
 * are two 8 x 8 bit matrices, the crossings come from word operations on
 * them, and the overlap area and centroid are masked lane sums, so that the
 * only data-dependent branches are the rare exits to the reference.  The
 * steps are functions of their own (load8, sides8, classify8, overlap8)
 * because the memory (dx_narrow_cached_fast, below) enters between them. */
typedef struct pair8 {
  /* local frame at i's vertex 0, as the reference; lanes >= n repeat the
   * last vertex, N* hold the next vertex, E* the edge vectors (m) */
  v8 XI, YI, XJ, YJ, NXI, NYI, NXJ, NYJ, EXI, EYI, EXJ, EYJ;
  double xi[8], yi[8], xj[8], yj[8], nxi[8], nyi[8], nxj[8], nyj[8], exi[8], eyi[8];
  double ox, oy;
  int ni, nj;
} pair8;

ALWAYS_INLINE void load8(const dx_polys *polys, int32_t i, int32_t j, pair8 *q) {
  const int32_t bi = polys->begin[i], ni = polys->count[i];
  const int32_t bj = polys->begin[j], nj = polys->count[j];
  const double ox = polys->x[bi], oy = polys->y[bi];
  q->ox = ox, q->oy = oy, q->ni = ni, q->nj = nj;
  q->XI = v8_load_poly(polys->x + bi, ni, ox), q->YI = v8_load_poly(polys->y + bi, ni, oy);
  q->XJ = v8_load_poly(polys->x + bj, nj, ox), q->YJ = v8_load_poly(polys->y + bj, nj, oy);
  q->NXI = v8_load_next(polys->x + bi, ni, ox), q->NYI = v8_load_next(polys->y + bi, ni, oy);
  q->NXJ = v8_load_next(polys->x + bj, nj, ox), q->NYJ = v8_load_next(polys->y + bj, nj, oy);
  q->EXI = v8_sub(q->NXI, q->XI), q->EYI = v8_sub(q->NYI, q->YI);
  q->EXJ = v8_sub(q->NXJ, q->XJ), q->EYJ = v8_sub(q->NYJ, q->YJ);
  v8_store(q->xi, q->XI), v8_store(q->yi, q->YI), v8_store(q->xj, q->XJ), v8_store(q->yj, q->YJ);
  v8_store(q->nxi, q->NXI), v8_store(q->nyi, q->NYI), v8_store(q->nxj, q->NXJ);
  v8_store(q->nyj, q->NYJ);
  v8_store(q->exi, q->EXI), v8_store(q->eyi, q->EYI);
  /* the side loops broadcast xi[v] etc. from these stores: without this the
   * compiler rebuilds each from the register with an index vector and a
   * lane permute, three instructions instead of one load */
  __asm__ volatile("" ::: "memory");
}

/* Two 8 x 8 bit matrices, both with a byte per vertex (edge) of i:
 *   *A:  bit 8v + b = vertex v of i strictly outside edge line b of j,
 *   *BT: bit 8a + w = vertex w of j strictly outside edge line a of i.
 * The side values are the reference's expression on the reference's local
 * coordinates, so these are the signs the reference sees.  Returns 1 when
 * some side value is 0 or -0 (where a sign bit and "< 0" differ). */
ALWAYS_INLINE int sides8(const pair8 *q, uint64_t *A, uint64_t *BT) {
  v8 zmin = v8_set1(INFINITY);
  const uint64_t ones = 0x0101010101010101ull;
  const uint64_t ROWI = ~0ull >> (64 - 8 * q->ni); /* the valid bytes */
  const uint64_t cols = (uint64_t)((1u << q->nj) - 1u) * ones;
  *A = v8_side_bits(q->xi, q->yi, q->XJ, q->YJ, q->EXJ, q->EYJ, &zmin) & ROWI & cols;
  *BT = v8_side_bits_t(q->xi, q->yi, q->exi, q->eyi, q->XJ, q->YJ, &zmin) & ROWI & cols;
  return v8_any_le0(zmin);
}

/* The two-crossing overlap: E on i's edge aE (crossing j's edge line bE),
 * X on i's edge aX (line bX).  The overlap polygon is E, i's vertices
 * aE+1 .. aX, X, j's vertices bX+1 .. bE.  Its area and centroid by the
 * fan from E, term by term the reference's formula: the fan triangles on
 * the edges that touch E are 0, which leaves the edges of i inside the run
 * (both ends in it), the piece i_aX -> X, the piece X -> j_bX+1 and the
 * edges of j inside its run.  Returns as fast_pair. */
/* In three stages (the crossing points, the lane sums, the end) so that
 * the memory's loop can interleave two pairs (cached_cross2). */
typedef struct ov8 {
  double Ex, Ey, Xx, Xy, r[4];
  unsigned Ri, Rj;
  int aE, bE, aX, bX;
} ov8;

ALWAYS_INLINE void ov8_points(const pair8 *q, int aE, int bE, int aX, int bX, ov8 *s) {
  s->aE = aE, s->bE = bE, s->aX = aX, s->bX = bX;
  cross_point(q->xj[bE], q->yj[bE], q->nxj[bE] - q->xj[bE], q->nyj[bE] - q->yj[bE], q->xi[aE],
              q->yi[aE], q->nxi[aE], q->nyi[aE], &s->Ex, &s->Ey);
  cross_point(q->xj[bX], q->yj[bX], q->nxj[bX] - q->xj[bX], q->nyj[bX] - q->yj[bX], q->xi[aX],
              q->yi[aX], q->nxi[aX], q->nyi[aX], &s->Xx, &s->Xy);
  two_crossing_runs(aE, bE, aX, bX, q->ni, q->nj, &s->Ri, &s->Rj);
}

ALWAYS_INLINE void ov8_sums(const pair8 *q, ov8 *s) {
  const unsigned Ri = s->Ri, Rj = s->Rj;
  const unsigned EMi = Ri & ~(1u << s->aX), EMj = Rj & ~(1u << s->bE);
  const v8 ex = v8_set1(s->Ex), ey = v8_set1(s->Ey);
  const v8 uxi = v8_sub(q->XI, ex), uyi = v8_sub(q->YI, ey);
  const v8 wxi = v8_sub(q->NXI, ex), wyi = v8_sub(q->NYI, ey);
  const v8 uxj = v8_sub(q->XJ, ex), uyj = v8_sub(q->YJ, ey);
  const v8 wxj = v8_sub(q->NXJ, ex), wyj = v8_sub(q->NYJ, ey);
  const v8 ci = v8_keep(EMi, v8_sub(v8_mul(uxi, wyi), v8_mul(wxi, uyi)));
  const v8 cj = v8_keep(EMj, v8_sub(v8_mul(uxj, wyj), v8_mul(wxj, uyj)));
  const v8 a2 = v8_add(ci, cj);
  const v8 sx = v8_add(v8_mul(v8_add(uxi, wxi), ci), v8_mul(v8_add(uxj, wxj), cj));
  const v8 sy = v8_add(v8_mul(v8_add(uyi, wyi), ci), v8_mul(v8_add(uyj, wyj), cj));
  /* L1 length of the edges that carry the overlap's boundary (i's aE ..
   * aX, j's bX .. bE): an upper bound of its width + height */
  const v8 per =
      v8_add(v8_keep(Ri | (1u << s->aE), v8_add(v8_abs(q->EXI), v8_abs(q->EYI))),
             v8_keep(Rj | (1u << s->bX), v8_add(v8_abs(q->EXJ), v8_abs(q->EYJ))));
  v8_reduce4(a2, sx, sy, per, s->r);
}

ALWAYS_INLINE int ov8_finish(const pair8 *q, const ov8 *s, dx_overlap *out, size_t k) {
  /* the two pieces; each multiplied by 1 or 0 (exact) as its run is empty or
   * not, so that no branch depends on it */
  const unsigned Ri = s->Ri, Rj = s->Rj;
  const double hi = (double)((Ri | (0u - Ri)) >> 31), hj = (double)((Rj | (0u - Rj)) >> 31);
  return finish_two_crossings(s->r, s->Ex, s->Ey, s->Xx, s->Xy, q->xi[s->aX], q->yi[s->aX],
                              q->nxj[s->bX], q->nyj[s->bX], hi, hj, q->ox, q->oy, out, k);
}

ALWAYS_INLINE int overlap8(const pair8 *q, int aE, int bE, int aX, int bX, dx_overlap *out,
                           size_t k) {
  ov8 s;
  ov8_points(q, aE, bE, aX, bX, &s);
  ov8_sums(q, &s);
  return ov8_finish(q, &s, out, k);
}

/* Steps 2-4 from the side matrices; *key gets what was learned (the
 * separating line, the two crossings, or nothing when the reference
 * decides).  Returns as fast_pair. */
ALWAYS_INLINE int classify8(const pair8 *q, uint64_t A, uint64_t BT, int zero, dx_overlap *out,
                            size_t k, dx_narrow_key *key) {
  const uint64_t ones = 0x0101010101010101ull;
  const int ni = q->ni, nj = q->nj;
  const uint64_t ROWI = ~0ull >> (64 - 8 * ni);
  const unsigned fullj = (1u << nj) - 1u;
  *key = DX_NKEY_NONE;
  /* separating axis: a line of j with every vertex of i outside (a bit set
   * in every valid byte of A), or a line of i with every vertex of j
   * outside (a full byte of BT) */
  const uint64_t sa = rows_all_outside(A, ROWI);
  const uint64_t nb = (BT ^ (fullj * ones)) | ~ROWI; /* a zero byte: a full byte of BT */
  const uint64_t zb = (nb - ones) & ~nb & 0x8080808080808080ull; /* its lowest bit is exact */
  if ((sa & 0xff) | zb) {
    *key = (sa & 0xff) ? DX_NKEY_SEP_J(__builtin_ctzll(sa & 0xff))
                       : DX_NKEY_SEP_I(__builtin_ctzll(zb) >> 3);
    write_zero(out, k);
    return 1;
  }
  if (zero) return 0; /* touching, shared vertex or coincident edges */
  /* byte a of CA: the lines of j that edge a (a -> a + 1) of i crosses (its
   * ends on opposite sides); of CB: the edges of j that cross line a of i */
  const uint64_t CA = A ^ (((A >> 8) | (A << (8 * (ni - 1)))) & ROWI);
  const uint64_t CB = BT ^ (((BT >> 1) & 0x7f7f7f7f7f7f7f7full) | ((BT & ones) << (nj - 1)));
  /* bit 8a + b: edges a of i and b of j cross */
  const uint64_t C = CA & CB;
  if (!C) {
    /* some vertex inside the other polygon: containment (a vertex of i with
     * a zero byte in A, a vertex of j with a zero bit in every byte of BT) */
    uint64_t anyj = BT;
    anyj |= anyj >> 32;
    anyj |= anyj >> 16;
    anyj |= anyj >> 8;
    if (has_zero_byte(A | ~ROWI) || (anyj & 0xff) != fullj) return 0;
    write_zero(out, k);
    return 1;
  }
  const uint64_t CE = C & A, CX = C & ~A; /* vertex a outside line b: i enters j */
  if (!CE || (CE & (CE - 1)) || !CX || (CX & (CX - 1))) return 0; /* not two crossings */
  const int pE = __builtin_ctzll(CE), pX = __builtin_ctzll(CX);
  if (!overlap8(q, pE >> 3, pE & 7, pX >> 3, pX & 7, out, k)) return 0;
  *key = DX_NKEY_CROSS(pE, pX);
  return 1;
}

/* The full kernel on one pair of at most 8 vertices each.  Returns as
 * fast_pair; *key as classify8. */
ALWAYS_INLINE int fast_pair8(const dx_polys *polys, int32_t i, int32_t j, dx_overlap *out, size_t k,
                      dx_narrow_key *key) {
  pair8 q;
  load8(polys, i, j, &q);
  uint64_t A, BT;
  const int zero = sides8(&q, &A, &BT);
  return classify8(&q, A, BT, zero, out, k, key);
}

/* The full kernel where a memory failed its check (rare): out of line, so
 * that the memory's loops stay small. */
static __attribute__((noinline)) int classify8_slow(const pair8 *q, uint64_t A, uint64_t BT,
                                                     int zero, dx_overlap *out, size_t k,
                                                     dx_narrow_key *key) {
  return classify8(q, A, BT, zero, out, k, key);
}

/* The signs of the side values of the points (X, Y) (lanes, n of them)
 * w.r.t. the line q + t e, as sides8 computes them, all set: the line
 * separates (bit v: point v strictly outside). */
static inline int row_separates(v8 X, v8 Y, int n, double qx, double qy, double ex, double ey) {
  const v8 d = v8_sub(v8_mul(v8_set1(ex), v8_sub(Y, v8_set1(qy))),
                      v8_mul(v8_set1(ey), v8_sub(X, v8_set1(qx))));
  const unsigned full = (1u << n) - 1u;
  return (v8_signs(d) & full) == full;
}

/* A crossing key holds iff the full kernel's decision on these side
 * matrices lands on its two crossings: no separating line, no side value
 * 0, and the crossing matrix C holding just these two bits with the entry
 * (vertex aE outside line bE) at pE. */
static inline int cross_key_holds(const pair8 *q, uint64_t A, uint64_t BT, int zero,
                                  dx_narrow_key key) {
  const unsigned pE = DX_NKEY_A(key), pX = DX_NKEY_B(key);
  const int ni = q->ni, nj = q->nj;
  const uint64_t ones = 0x0101010101010101ull;
  const uint64_t ROWI = ~0ull >> (64 - 8 * ni);
  const unsigned fullj = (1u << nj) - 1u;
  const uint64_t sa = rows_all_outside(A, ROWI);
  const uint64_t CA = A ^ (((A >> 8) | (A << (8 * (ni - 1)))) & ROWI);
  const uint64_t CB = BT ^ (((BT >> 1) & 0x7f7f7f7f7f7f7f7full) | ((BT & ones) << (nj - 1)));
  const uint64_t want = (1ull << pE) | (1ull << pX);
  return !(sa & 0xff) & !has_zero_byte((BT ^ (fullj * ones)) | ~ROWI) & !zero &
         ((CA & CB) == want) & (int)((A >> pE) & 1u) & (int)(~(A >> pX) & 1u);
}

/* One pair with its key.  Returns 2 when the key passed its check (the
 * pair is written), 1 when the full kernel wrote it, 0 when the reference
 * must (*key is then 0). */
static int cached_pair8(const dx_polys *polys, int32_t i, int32_t j, dx_overlap *out, size_t k,
                        dx_narrow_key *key) {
  const unsigned kind = DX_NKEY_KIND(*key), ka = DX_NKEY_A(*key);
  const int32_t bi = polys->begin[i], ni = polys->count[i];
  const int32_t bj = polys->begin[j], nj = polys->count[j];
  if ((kind == 1 && (int)ka < nj) || (kind == 2 && (int)ka < ni)) {
    /* edge line ka of one polygon (j for kind 1, i for kind 2) against the
     * other's vertices, as load8 and sides8 compute them (one row of A, the
     * origin i's first vertex either way): 8 side values instead of 2 x 64 */
    const int32_t be = kind == 1 ? bj : bi, ne = kind == 1 ? nj : ni;
    const int32_t bv = kind == 1 ? bi : bj, nv = kind == 1 ? ni : nj;
    const double ox = polys->x[bi], oy = polys->y[bi];
    const int e1 = (int)ka + 1 == ne ? 0 : (int)ka + 1;
    const double qx = polys->x[be + ka] - ox, qy = polys->y[be + ka] - oy;
    const double ex = (polys->x[be + e1] - ox) - qx, ey = (polys->y[be + e1] - oy) - qy;
    if (row_separates(v8_load_poly(polys->x + bv, nv, ox), v8_load_poly(polys->y + bv, nv, oy),
                      nv, qx, qy, ex, ey)) {
      write_zero(out, k);
      return 2;
    }
  } else if (kind == 3) {
    /* The two crossings are this step's iff the full kernel would find
     * exactly them (cross_key_holds).  The side matrices are computed in
     * full for that (a sign anywhere can change the answer), but the
     * overlap no longer waits for the crossings to be extracted from them:
     * it starts from the key, in parallel. */
    pair8 q;
    load8(polys, i, j, &q);
    uint64_t A, BT;
    const int zero = sides8(&q, &A, &BT);
    const unsigned pE = ka, pX = DX_NKEY_B(*key);
    if (cross_key_holds(&q, A, BT, zero, *key) &&
        overlap8(&q, (int)pE >> 3, (int)pE & 7, (int)pX >> 3, (int)pX & 7, out, k))
      return 2;
    /* a failed check or a pair the reference decides: the full kernel, from
     * the side matrices already computed */
    return classify8_slow(&q, A, BT, zero, out, k, key);
  }
  /* no key (a new pair, or one the reference decided last step) or a
   * separating line that no longer separates: the full kernel, inline (on
   * cold pairs this is every pair) */
  return fast_pair8(polys, i, j, out, k, key);
}

/* One pair.  Returns 1 when it was written, 0 when the reference must do it. */
static int fast_pair(const dx_polys *polys, int32_t i, int32_t j, dx_overlap *out, size_t k) {
  double xi[PAD_CAP], yi[PAD_CAP], xj[PAD_CAP], yj[PAD_CAP];
  uint32_t oj[DX_MAX_VERTS]; /* oj[b]: vertices of i outside edge line b of j */
  uint32_t oi[DX_MAX_VERTS]; /* oi[a]: vertices of j outside edge line a of i */
  int32_t bi = polys->begin[i], ni = polys->count[i];
  int32_t bj = polys->begin[j], nj = polys->count[j];
  assert(ni >= 3 && ni <= DX_MAX_VERTS && nj >= 3 && nj <= DX_MAX_VERTS);
  const double ox = polys->x[bi], oy = polys->y[bi];
  const int pi_ = (ni + DX_W - 1) / DX_W * DX_W, pj_ = (nj + DX_W - 1) / DX_W * DX_W;
  for (int v = 0; v < ni; v++) {
    xi[v] = polys->x[bi + v] - ox;
    yi[v] = polys->y[bi + v] - oy;
  }
  for (int v = ni; v < pi_; v++) {
    xi[v] = xi[0];
    yi[v] = yi[0];
  }
  for (int v = 0; v < nj; v++) {
    xj[v] = polys->x[bj + v] - ox;
    yj[v] = polys->y[bj + v] - oy;
  }
  for (int v = nj; v < pj_; v++) {
    xj[v] = xj[0];
    yj[v] = yj[0];
  }
  const uint32_t fulli = ni == 32 ? 0xffffffffu : (1u << ni) - 1u;
  const uint32_t fullj = nj == 32 ? 0xffffffffu : (1u << nj) - 1u;

  int zero = 0;
  for (int b = 0; b < nj; b++) {
    int b1 = b + 1 == nj ? 0 : b + 1;
    zero |= side_bits(xi, yi, ni, xj[b], yj[b], xj[b1] - xj[b], yj[b1] - yj[b], &oj[b]);
    if (oj[b] == fulli) {
      write_zero(out, k);
      return 1;
    }
  }
  for (int a = 0; a < ni; a++) {
    int a1 = a + 1 == ni ? 0 : a + 1;
    zero |= side_bits(xj, yj, nj, xi[a], yi[a], xi[a1] - xi[a], yi[a1] - yi[a], &oi[a]);
    if (oi[a] == fullj) {
      write_zero(out, k);
      return 1;
    }
  }
  if (zero) return 0; /* touching, shared vertex or coincident edges */

  /* the crossings: (edge a of i, edge b of j) */
  int na = 0, aE = -1, bE = -1, aX = -1, bX = -1;
  for (int b = 0; b < nj; b++) {
    uint32_t ch = changes(oj[b], ni);
    while (ch) {
      int a = __builtin_ctz(ch);
      ch &= ch - 1;
      if (!((changes(oi[a], nj) >> b) & 1u)) continue;
      if (++na > 2) return 0;
      if ((oj[b] >> a) & 1u) { /* vertex a outside line b: i enters j */
        aE = a;
        bE = b;
      } else {
        aX = a;
        bX = b;
      }
    }
  }
  if (na == 0) {
    uint32_t any_i = 0, any_j = 0;
    for (int b = 0; b < nj; b++) any_i |= oj[b];
    for (int a = 0; a < ni; a++) any_j |= oi[a];
    if (any_i != fulli || any_j != fullj) return 0; /* containment */
    write_zero(out, k);
    return 1;
  }
  if (aE < 0 || aX < 0) return 0;

  /* the overlap polygon: E, i's vertices aE+1 .. aX, X, j's bX+1 .. bE */
  double px[OV_CAP], py[OV_CAP];
  int m = 0;
  {
    int a1 = aE + 1 == ni ? 0 : aE + 1, b1 = bE + 1 == nj ? 0 : bE + 1;
    double ax = xj[bE], ay = yj[bE], ex = xj[b1] - ax, ey = yj[b1] - ay;
    double sp = side_of(ax, ay, ex, ey, xi[aE], yi[aE]);
    double sq = side_of(ax, ay, ex, ey, xi[a1], yi[a1]);
    double t = sp / (sp - sq);
    px[m] = xi[aE] + t * (xi[a1] - xi[aE]);
    py[m] = yi[aE] + t * (yi[a1] - yi[aE]);
    m++;
  }
  for (int a = aE; a != aX;) {
    a = a + 1 == ni ? 0 : a + 1;
    px[m] = xi[a];
    py[m] = yi[a];
    m++;
  }
  const int mX = m;
  {
    int a1 = aX + 1 == ni ? 0 : aX + 1, b1 = bX + 1 == nj ? 0 : bX + 1;
    double ax = xj[bX], ay = yj[bX], ex = xj[b1] - ax, ey = yj[b1] - ay;
    double sp = side_of(ax, ay, ex, ey, xi[aX], yi[aX]);
    double sq = side_of(ax, ay, ex, ey, xi[a1], yi[a1]);
    double t = sp / (sp - sq);
    px[m] = xi[aX] + t * (xi[a1] - xi[aX]);
    py[m] = yi[aX] + t * (yi[a1] - yi[aX]);
    m++;
  }
  for (int b = bX; b != bE;) {
    b = b + 1 == nj ? 0 : b + 1;
    px[m] = xj[b];
    py[m] = yj[b];
    m++;
  }

  /* area and centroid: the reference's fan formula (narrow_common.h) */
  double area, cx, cy;
  if (!fan_area_centroid(px, py, m, &area, &cx, &cy)) {
    write_zero(out, k);
    return 1;
  }
  /* chord: a = X (i's part ends), b = E (it starts) */
  double ax = px[mX], ay = py[mX], bx = px[0], by = py[0];
  double dx = bx - ax, dy = by - ay;
  double L = sqrt(dx * dx + dy * dy);
  if (!(L > 0)) return 0;

  write_overlap(out, k, ox, oy, area, cx, cy, ax, ay, bx, by, L, -dy / L, dx / L);
  return 1;
}

/* The reference on pair k alone. */
static void ref_one(const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t k,
                    dx_overlap *out) {
  const int ends = out->ax != NULL;
  dx_overlap o = {out->area + k, out->cx + k, out->cy + k, ends ? out->ax + k : NULL,
                  ends ? out->ay + k : NULL, ends ? out->bx + k : NULL, ends ? out->by + k : NULL,
                  out->chord + k, out->nx + k, out->ny + k};
  dx_narrow_ref(polys, pi + k, pj + k, 1, &o);
}

void DX_FN(dx_narrow_fast)(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                           size_t n, dx_overlap *out);
void DX_FN(dx_narrow_fast)(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                           size_t n, dx_overlap *out) {
  const ptrdiff_t nchunk = (ptrdiff_t)((n + CHUNK - 1) / CHUNK);
#pragma omp parallel for schedule(static) if (n >= OMP_MIN)
  for (ptrdiff_t c = 0; c < nchunk; c++) {
    size_t k0 = (size_t)c * CHUNK, k1 = k0 + CHUNK < n ? k0 + CHUNK : n;
    for (size_t k = k0; k < k1; k++) {
      int32_t i = pi[k], j = pj[k];
      dx_narrow_key unused;
      int done = polys->count[i] <= 8 && polys->count[j] <= 8
                     ? fast_pair8(polys, i, j, out, k, &unused)
                     : fast_pair(polys, i, j, out, k);
      if (!done) ref_one(polys, pi, pj, k, out);
    }
  }
}

/* Two consecutive pairs, both with crossing keys, written stage by stage
 * across the two (loads, side matrices, crossing points, lane sums, ends)
 * so that the core runs the chains of both at once: one pair's chain of
 * dependent operations (loads, two divisions, the lane sums, a square root
 * and two more divisions) is longer than the out-of-order window can hide.
 * Each pair's arithmetic is cached_pair8's.  Returns the hits (0 to 2);
 * *done0, *done1 as fast_pair's return. */
static inline int cached_cross2(const dx_polys *polys, int32_t i0, int32_t j0, int32_t i1,
                                int32_t j1, dx_overlap *out, size_t k, dx_narrow_key *key,
                                int *done0, int *done1) {
  pair8 q0, q1;
  load8(polys, i0, j0, &q0);
  load8(polys, i1, j1, &q1);
  uint64_t A0 = 0, BT0 = 0, A1 = 0, BT1 = 0;
#if DX_NARROW_PROBE == 1
  const int z0 = 0, z1 = 0, h0 = 1, h1 = 1;
#else
  const int z0 = sides8(&q0, &A0, &BT0), z1 = sides8(&q1, &A1, &BT1);
  const int h0 = cross_key_holds(&q0, A0, BT0, z0, key[0]);
  const int h1 = cross_key_holds(&q1, A1, BT1, z1, key[1]);
#endif
#if DX_NARROW_PROBE == 2
  if (h0 & h1) {
    write_zero(out, k);
    write_zero(out, k + 1);
    *done0 = *done1 = 1;
    return 2;
  }
#endif
  if (h0 & h1) {
    ov8 s0, s1;
    const unsigned e0 = DX_NKEY_A(key[0]), x0 = DX_NKEY_B(key[0]);
    const unsigned e1 = DX_NKEY_A(key[1]), x1 = DX_NKEY_B(key[1]);
    ov8_points(&q0, (int)e0 >> 3, (int)e0 & 7, (int)x0 >> 3, (int)x0 & 7, &s0);
    ov8_points(&q1, (int)e1 >> 3, (int)e1 & 7, (int)x1 >> 3, (int)x1 & 7, &s1);
    ov8_sums(&q0, &s0);
    ov8_sums(&q1, &s1);
    const int f0 = ov8_finish(&q0, &s0, out, k), f1 = ov8_finish(&q1, &s1, out, k + 1);
    *done0 = f0 ? 1 : classify8_slow(&q0, A0, BT0, z0, out, k, &key[0]);
    *done1 = f1 ? 1 : classify8_slow(&q1, A1, BT1, z1, out, k + 1, &key[1]);
    return f0 + f1;
  }
  /* one check or both failed (rare): each on its own */
  int hits = 0;
  if (h0) {
    const unsigned e = DX_NKEY_A(key[0]), x = DX_NKEY_B(key[0]);
    hits += *done0 = overlap8(&q0, (int)e >> 3, (int)e & 7, (int)x >> 3, (int)x & 7, out, k);
  }
  if (!hits) *done0 = classify8_slow(&q0, A0, BT0, z0, out, k, &key[0]);
  int hit1 = 0;
  if (h1) {
    const unsigned e = DX_NKEY_A(key[1]), x = DX_NKEY_B(key[1]);
    hit1 = *done1 = overlap8(&q1, (int)e >> 3, (int)e & 7, (int)x >> 3, (int)x & 7, out, k + 1);
  }
  if (!hit1) *done1 = classify8_slow(&q1, A1, BT1, z1, out, k + 1, &key[1]);
  return hits + hit1;
}

/* Pairs k0 .. k1 - 1 with the memory: the body of dx_narrow_cached_fast's
 * chunks, and of the fused contact pass's (kernels/contact_fast.c).
 * Returns the hits. */
size_t DX_FN(dx_narrow_cached_range)(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                                     size_t k0, size_t k1, dx_narrow_key *key, dx_overlap *out) {
  size_t hits = 0;
  for (size_t k = k0; k < k1; k++) {
    int32_t i = pi[k], j = pj[k];
    int done;
    if (k + 1 < k1 && DX_NKEY_KIND(key[k]) == 3 && DX_NKEY_KIND(key[k + 1]) == 3 &&
        polys->count[i] <= 8 && polys->count[j] <= 8 && polys->count[pi[k + 1]] <= 8 &&
        polys->count[pj[k + 1]] <= 8) {
      int done1;
      hits += (size_t)cached_cross2(polys, i, j, pi[k + 1], pj[k + 1], out, k, key + k, &done,
                                    &done1);
      if (!done) ref_one(polys, pi, pj, k, out);
      k++;
      if (!done1) ref_one(polys, pi, pj, k, out);
      continue;
    }
    if (polys->count[i] <= 8 && polys->count[j] <= 8) {
      done = cached_pair8(polys, i, j, out, k, &key[k]);
      hits += done == 2;
    } else {
      key[k] = DX_NKEY_NONE;
      done = fast_pair(polys, i, j, out, k);
    }
    if (!done) ref_one(polys, pi, pj, k, out);
  }
  return hits;
}

/* The same loop with the memory (kernels.h, stage 3b): same chunks, same
 * threshold, each pair independent, so any thread count gives the same
 * outputs and keys; the hit count is an integer sum. */
size_t DX_FN(dx_narrow_cached_fast)(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                                    size_t n, dx_narrow_key *key, dx_overlap *out);
size_t DX_FN(dx_narrow_cached_fast)(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                                    size_t n, dx_narrow_key *key, dx_overlap *out) {
  const ptrdiff_t nchunk = (ptrdiff_t)((n + CHUNK - 1) / CHUNK);
  size_t hits = 0;
#pragma omp parallel for schedule(static) reduction(+ : hits) if (n >= OMP_MIN)
  for (ptrdiff_t c = 0; c < nchunk; c++) {
    size_t k0 = (size_t)c * CHUNK, k1 = k0 + CHUNK < n ? k0 + CHUNK : n;
    hits += DX_FN(dx_narrow_cached_range)(polys, pi, pj, k0, k1, key, out);
  }
  return hits;
}

DX_DISPATCH(void, dx_narrow_fast,
            (const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t n,
             dx_overlap *out),
            (polys, pi, pj, n, out))

DX_DISPATCH(size_t, dx_narrow_cached_fast,
            (const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t n,
             dx_narrow_key *key, dx_overlap *out),
            (polys, pi, pj, n, key, out))
