/* Narrow phase, fast version.  Same geometry and the same rules as
 * kernels/narrow_ref.c (read its header for the sign rule of n and the
 * degenerate cases); what changes is the method for the generic pair,
 * which needs no Sutherland-Hodgman passes at all:
 *
 *   1. Side tests, SIMD within the pair: the side of every vertex of i with
 *      respect to every edge line of j, and of every vertex of j with respect
 *      to every edge line of i, as bit masks "vertex strictly outside".  The
 *      expression is the reference's, so the values are bitwise the
 *      reference's side values.
 *   2. Separating-axis early exit: a row with every vertex outside separates
 *      the pair (area 0).  Many broad-phase candidates are near misses.
 *   3. Crossings from the masks: edge a of i and edge b of j cross iff the
 *      endpoints of a lie on opposite sides of line b AND the endpoints of b
 *      on opposite sides of line a (sign changes along a row are a xor of
 *      the mask with itself rotated by one bit).  No crossing and no
 *      containment means disjoint.
 *   4. For two convex polygons with two crossings the overlap is: the entry
 *      point E (i's edge enters j), the vertices of i after it up to the
 *      exit X, then X, then the vertices of j after X's edge up to E's edge.
 *      E and X are computed on i's edges with the reference's formula
 *      t = s_p / (s_p - s_q); area and centroid by the same fan formula as
 *      the reference, so results agree with it to rounding (the reference
 *      may compute a crossing from an already clipped piece of the edge, and
 *      starts its fan at another vertex).
 *   5. Anything else (a side value exactly 0: touching, shared vertices or
 *      coincident edges; containment; more than two crossings; a zero
 *      chord) is handed to dx_narrow_ref, so both kernels agree on every
 *      degenerate case by construction.
 *
 * Two implementations of steps 1-4: fast_pair8 for polygons of at most 8
 * vertices each (every generated particle, the whole benchmark file), and
 * fast_pair for larger ones.  fast_pair8 keeps the vertices in 8 lanes
 * (one AVX-512 vector, two AVX2 ones), tests one vertex against all the
 * edges of the other polygon per step, packs the masks into 64-bit 8 x 8
 * bit matrices and finds crossings with word operations and a bit
 * transpose, with fixed trip counts and table-driven indices in the wide
 * variants.  The point is branches, not flops: on the real candidate stream
 * the reference executes about as many instructions (~1470 per pair) but
 * mispredicts ~19 branches per pair, this ~0.6 (callgrind, see
 * docs/benchmarks-contact.md); the reference also runs 2x faster when the
 * same 2000 pairs are repeated and the predictor learns them.  Every
 * variant does the same arithmetic in the same order, so base, AVX2 and
 * AVX-512 give bitwise the same results (tests/test_narrow.c checks it).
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

#include "dispatch.h"
#include "kernels.h"
#include "simd.h"

/* padded vertex arrays: room for a whole last vector */
#define PAD_CAP (DX_MAX_VERTS + 8)
/* pairs per OpenMP work item */
#define CHUNK 128
/* fewer pairs than this run on the calling thread only (~0.4 ms of work at
 * ~100 ns per pair, well above a thread wake-up) */
#define OMP_MIN 2048
/* overlap polygon of the generic case: at most ni + nj + 2 vertices */
#define OV_CAP (2 * DX_MAX_VERTS + 2)

static inline double side_of(double ax, double ay, double ex, double ey, double px, double py) {
  return ex * (py - ay) - ey * (px - ax);
}

static void write_zero(dx_overlap *out, size_t k) {
  out->area[k] = out->cx[k] = out->cy[k] = 0;
  if (out->ax) out->ax[k] = out->ay[k] = out->bx[k] = out->by[k] = 0;
  out->chord[k] = out->nx[k] = out->ny[k] = 0;
}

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

/* 8 x 8 bit-matrix transpose: bit 8r + c <-> bit 8c + r (byte r = row r). */
static inline uint64_t transpose8(uint64_t x) {
  uint64_t t;
  t = (x ^ (x >> 7)) & 0x00AA00AA00AA00AAull;
  x = x ^ t ^ (t << 7);
  t = (x ^ (x >> 14)) & 0x0000CCCC0000CCCCull;
  x = x ^ t ^ (t << 14);
  t = (x ^ (x >> 28)) & 0x00000000F0F0F0F0ull;
  x = x ^ t ^ (t << 28);
  return x;
}

/* clamp8[n][v] = min(v, n - 1): lanes past the last vertex repeat it */
static const uint8_t clamp8[9][8] = {
    {0, 0, 0, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0, 0, 0, 0},
    {0, 1, 1, 1, 1, 1, 1, 1},
    {0, 1, 2, 2, 2, 2, 2, 2},
    {0, 1, 2, 3, 3, 3, 3, 3},
    {0, 1, 2, 3, 4, 4, 4, 4},
    {0, 1, 2, 3, 4, 5, 5, 5},
    {0, 1, 2, 3, 4, 5, 6, 6},
    {0, 1, 2, 3, 4, 5, 6, 7}};
/* next8[n][b] = the vertex after b (0 after n - 1); b itself on padded lanes */
static const uint8_t next8[9][8] = {
    {0, 0, 0, 0, 0, 0, 0, 0},
    {0, 1, 2, 3, 4, 5, 6, 7},
    {1, 0, 2, 3, 4, 5, 6, 7},
    {1, 2, 0, 3, 4, 5, 6, 7},
    {1, 2, 3, 0, 4, 5, 6, 7},
    {1, 2, 3, 4, 0, 5, 6, 7},
    {1, 2, 3, 4, 5, 0, 6, 7},
    {1, 2, 3, 4, 5, 6, 0, 7},
    {1, 2, 3, 4, 5, 6, 7, 0}};
/* mod8[n][v] = v mod n */
static const uint8_t mod8[9][8] = {
    {0, 0, 0, 0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0, 0, 0, 0},
    {0, 1, 0, 1, 0, 1, 0, 1},
    {0, 1, 2, 0, 1, 2, 0, 1},
    {0, 1, 2, 3, 0, 1, 2, 3},
    {0, 1, 2, 3, 4, 0, 1, 2},
    {0, 1, 2, 3, 4, 5, 0, 1},
    {0, 1, 2, 3, 4, 5, 6, 0},
    {0, 1, 2, 3, 4, 5, 6, 7}};

/* any byte of x zero */
static inline int has_zero_byte(uint64_t x) {
  return ((x - 0x0101010101010101ull) & ~x & 0x8080808080808080ull) != 0;
}

/* Columns of side masks: for each point v < 8 of (px, py) (padded), the
 * edges b < 8 of polygon (qx, qy) (nq real vertices) that v lies strictly
 * outside of (bit b of byte v), returned transposed: byte b = bits v (row
 * b).  Padded edge lanes get the line x = -1e300 (ex = 0, ey = -1), which
 * has every point strictly inside, so they are neither outside nor on the
 * line.  Returns 1 when some real side value is exactly 0. */
__attribute__((always_inline)) static inline int side_cols8(const double *px, const double *py,
                                                            int np, const double *qx,
                                                            const double *qy, int nq,
                                                            uint64_t *out_rows) {
  double ax[8], ay[8], ex[8], ey[8];
#pragma GCC unroll 8
  for (int b = 0; b < 8; b++) {
    /* products by 1 and 0 and sums with 0 are exact: the real lanes keep the
     * reference's values bit for bit, without a (mispredicted) branch */
    int b1 = next8[nq][b];
    double valid = (double)(((unsigned)(b - nq)) >> 31), pad = 1.0 - valid; /* b < nq */
    ax[b] = qx[b] * valid - 1e300 * pad;
    ay[b] = qy[b] * valid;
    ex[b] = (qx[b1] - qx[b]) * valid;
    ey[b] = (qy[b1] - qy[b]) * valid - pad;
  }
  const dx_wd zero = dx_set1(0.0);
  dx_wd dmin = dx_set1(INFINITY); /* smallest |side| seen */
  uint64_t lt = 0;
  const int nv = DX_W == 1 ? np : 8; /* the scalar variant skips padded points */
#pragma GCC unroll 8
  for (int v = 0; v < nv; v++) {
    const dx_wd x = dx_set1(px[v]), y = dx_set1(py[v]);
#pragma GCC unroll 8
    for (int c = 0; c < 8 / DX_W; c++) {
      if (DX_W == 1 && c >= nq) break;
      dx_wd d = dx_sub(dx_mul(dx_load(ex + c * DX_W), dx_sub(y, dx_load(ay + c * DX_W))),
                       dx_mul(dx_load(ey + c * DX_W), dx_sub(x, dx_load(ax + c * DX_W))));
      lt |= (uint64_t)dx_mask_bits(dx_lt(d, zero)) << (8 * v + c * DX_W);
      dmin = dx_min(dmin, dx_max(d, dx_sub(zero, d)));
    }
  }
  *out_rows = transpose8(lt);
  return dx_any(dx_le(dmin, zero));
}

/* The common case, both polygons with at most 8 vertices: the same
 * arithmetic as fast_pair (so the same bits), with fixed trip counts and
 * bit-matrix logic instead of data-dependent loops, which on these sizes
 * cost more in mispredicted branches than in arithmetic.  Returns as
 * fast_pair. */
static int fast_pair8(const dx_polys *polys, int32_t i, int32_t j, dx_overlap *out, size_t k) {
  /* vertices; lanes >= n repeat the last vertex (harmless in any/all tests);
   * xi[n .. n+7] also hold vertices 0..7 again for the cyclic runs below */
  double xi[24], yi[24], xj[24], yj[24];
  const int32_t bi = polys->begin[i], ni = polys->count[i];
  const int32_t bj = polys->begin[j], nj = polys->count[j];
  const double ox = polys->x[bi], oy = polys->y[bi];
#pragma GCC unroll 8
  for (int v = 0; v < 8; v++) {
    int vi = clamp8[ni][v], vj = clamp8[nj][v];
    xi[v] = polys->x[bi + vi] - ox;
    yi[v] = polys->y[bi + vi] - oy;
    xj[v] = polys->x[bj + vj] - ox;
    yj[v] = polys->y[bj + vj] - oy;
  }
  const uint32_t fulli = (1u << ni) - 1u, fullj = (1u << nj) - 1u;

  /* OJ: byte b = the vertices of i strictly outside edge line b of j; OI
   * the same with i and j swapped.  Computed a column at a time (one vertex
   * against all the edges of the other polygon in the lanes), then
   * transposed; the side values are those of the reference. */
  uint64_t OJ, OI;
  const int zero =
      side_cols8(xi, yi, ni, xj, yj, nj, &OJ) | side_cols8(xj, yj, nj, xi, yi, ni, &OI);
  const uint64_t ones = 0x0101010101010101ull;
  const uint64_t BITI = fulli * ones, BITJ = fullj * ones;
  OJ &= BITI; /* rows b >= nj are 0 already (see side_cols8) */
  OI &= BITJ;
  /* a row with every vertex outside: some byte of OJ equals fulli */
  const int sep = has_zero_byte(OJ ^ BITI) | has_zero_byte(OI ^ BITJ);
  /* sign changes along each row: bit v set iff vertices v, v+1 differ */
  const uint64_t CJ = OJ ^ (((OJ >> 1) & 0x7f7f7f7f7f7f7f7full) | ((OJ & ones) << (ni - 1)));
  const uint64_t CI = OI ^ (((OI >> 1) & 0x7f7f7f7f7f7f7f7full) | ((OI & ones) << (nj - 1)));
  if (sep) {
    write_zero(out, k);
    return 1;
  }
  if (zero) return 0;
  /* crossing (a, b): bit 8b + a of CJ and bit 8a + b of CI */
  const uint64_t C = CJ & transpose8(CI);
  const uint64_t CE = C & OJ, CX = C & ~OJ; /* vertex a outside line b: entry */
  const int nc = __builtin_popcountll(C);
  if (nc == 0) {
    uint64_t anyi = OJ, anyj = OI; /* OR of the rows */
    anyi |= anyi >> 32;
    anyi |= anyi >> 16;
    anyi |= anyi >> 8;
    anyj |= anyj >> 32;
    anyj |= anyj >> 16;
    anyj |= anyj >> 8;
    if ((anyi & 0xff) != fulli || (anyj & 0xff) != fullj) return 0; /* containment */
    write_zero(out, k);
    return 1;
  }
  if (nc != 2 || __builtin_popcountll(CE) != 1) return 0;
  const int pE = __builtin_ctzll(CE), pX = __builtin_ctzll(CX);
  const int aE = pE & 7, bE = pE >> 3, aX = pX & 7, bX = pX >> 3;

  /* the overlap polygon E, i's aE+1 .. aX, X, j's bX+1 .. bE, then copies
   * of E up to a fixed length (they add exact zeros to the sums) */
#pragma GCC unroll 8
  for (int v = 0; v < 8; v++) {
    int ri = mod8[ni][v], rj = mod8[nj][v];
    xi[ni + v] = xi[ri];
    yi[ni + v] = yi[ri];
    xj[nj + v] = xj[rj];
    yj[nj + v] = yj[rj];
  }
  double px[32], py[32];
  double Ex, Ey, Xx, Xy;
  {
    int a1 = aE + 1, b1 = bE + 1 == nj ? 0 : bE + 1;
    double ax = xj[bE], ay = yj[bE], ex = xj[b1] - ax, ey = yj[b1] - ay;
    double sp = side_of(ax, ay, ex, ey, xi[aE], yi[aE]);
    double sq = side_of(ax, ay, ex, ey, xi[a1], yi[a1]);
    double t = sp / (sp - sq);
    Ex = xi[aE] + t * (xi[a1] - xi[aE]);
    Ey = yi[aE] + t * (yi[a1] - yi[aE]);
  }
  {
    int a1 = aX + 1, b1 = bX + 1 == nj ? 0 : bX + 1;
    double ax = xj[bX], ay = yj[bX], ex = xj[b1] - ax, ey = yj[b1] - ay;
    double sp = side_of(ax, ay, ex, ey, xi[aX], yi[aX]);
    double sq = side_of(ax, ay, ex, ey, xi[a1], yi[a1]);
    double t = sp / (sp - sq);
    Xx = xi[aX] + t * (xi[a1] - xi[aX]);
    Xy = yi[aX] + t * (yi[a1] - yi[aX]);
  }
  const int cnti = aX - aE + (aX < aE ? ni : 0), cntj = bE - bX + (bE < bX ? nj : 0);
  const int si = aE + 1, sj = bX + 1; /* < n + 1: inside the repeated copies */
  px[0] = Ex;
  py[0] = Ey;
#pragma GCC unroll 8
  for (int v = 0; v < 8; v++) {
    px[1 + v] = xi[si + v];
    py[1 + v] = yi[si + v];
  }
  px[1 + cnti] = Xx;
  py[1 + cnti] = Xy;
#pragma GCC unroll 8
  for (int v = 0; v < 8; v++) {
    px[2 + cnti + v] = xj[sj + v];
    py[2 + cnti + v] = yj[sj + v];
  }
  const int m = 2 + cnti + cntj;
#pragma GCC unroll 8
  for (int v = 0; v < 8; v++) {
    px[m + v] = Ex;
    py[m + v] = Ey;
  }

  double x0 = Ex, y0 = Ey;
  double a2 = 0, sx = 0, sy = 0;
  double minx = x0, maxx = x0, miny = y0, maxy = y0;
  const int vend = m <= 8 ? 8 : 16; /* fixed trip counts; the tail adds zeros */
  for (int v = 1; v < vend; v++) {
    double ux = px[v] - x0, uy = py[v] - y0;
    double wx = px[v + 1] - x0, wy = py[v + 1] - y0;
    double c = ux * wy - wx * uy;
    a2 += c;
    sx += (ux + wx) * c;
    sy += (uy + wy) * c;
    double x = px[v], y = py[v];
    minx = x < minx ? x : minx;
    maxx = x > maxx ? x : maxx;
    miny = y < miny ? y : miny;
    maxy = y > maxy ? y : maxy;
  }
  double area = 0.5 * a2;
  if (!(area > 0) || !(area > 1e-12 * (maxx - minx) * (maxy - miny))) {
    write_zero(out, k);
    return 1;
  }
  double dx = Ex - Xx, dy = Ey - Xy;
  double L = sqrt(dx * dx + dy * dy);
  if (!(L > 0)) return 0;
  out->area[k] = area;
  out->cx[k] = x0 + sx / (3 * a2) + ox;
  out->cy[k] = y0 + sy / (3 * a2) + oy;
  if (out->ax) { /* optional: only the energy law uses the end points */
    out->ax[k] = Xx + ox;
    out->ay[k] = Xy + oy;
    out->bx[k] = Ex + ox;
    out->by[k] = Ey + oy;
  }
  out->chord[k] = L;
  out->nx[k] = -dy / L;
  out->ny[k] = dx / L;
  return 1;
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

  /* area and centroid: the reference's fan formula */
  double x0 = px[0], y0 = py[0];
  double a2 = 0, sx = 0, sy = 0;
  double minx = x0, maxx = x0, miny = y0, maxy = y0;
  for (int v = 1; v + 1 < m; v++) {
    double ux = px[v] - x0, uy = py[v] - y0;
    double wx = px[v + 1] - x0, wy = py[v + 1] - y0;
    double c = ux * wy - wx * uy;
    a2 += c;
    sx += (ux + wx) * c;
    sy += (uy + wy) * c;
  }
  for (int v = 1; v < m; v++) {
    double x = px[v], y = py[v];
    minx = x < minx ? x : minx;
    maxx = x > maxx ? x : maxx;
    miny = y < miny ? y : miny;
    maxy = y > maxy ? y : maxy;
  }
  double area = 0.5 * a2;
  if (!(area > 0) || !(area > 1e-12 * (maxx - minx) * (maxy - miny))) {
    write_zero(out, k);
    return 1;
  }
  /* chord: a = X (i's part ends), b = E (it starts) */
  double ax = px[mX], ay = py[mX], bx = px[0], by = py[0];
  double dx = bx - ax, dy = by - ay;
  double L = sqrt(dx * dx + dy * dy);
  if (!(L > 0)) return 0;

  out->area[k] = area;
  out->cx[k] = x0 + sx / (3 * a2) + ox;
  out->cy[k] = y0 + sy / (3 * a2) + oy;
  if (out->ax) { /* optional: only the energy law uses the end points */
    out->ax[k] = ax + ox;
    out->ay[k] = ay + oy;
    out->bx[k] = bx + ox;
    out->by[k] = by + oy;
  }
  out->chord[k] = L;
  out->nx[k] = -dy / L;
  out->ny[k] = dx / L;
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
      int done = polys->count[i] <= 8 && polys->count[j] <= 8 ? fast_pair8(polys, i, j, out, k)
                                                               : fast_pair(polys, i, j, out, k);
      if (!done) ref_one(polys, pi, pj, k, out);
    }
  }
}

DX_DISPATCH(void, dx_narrow_fast,
            (const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t n,
             dx_overlap *out),
            (polys, pi, pj, n, out))
