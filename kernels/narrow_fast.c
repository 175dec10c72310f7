/* Narrow phase, fast version.  Same geometry and the same rules as
 * kernels/narrow_ref.c (read its header for the sign rule of n and the
 * degenerate cases); what changes is the method for the generic pair,
 * which needs no Sutherland-Hodgman passes at all:
 *
 *   1. Side tests: the side of every vertex of i with respect to every edge
 *      line of j, and of every vertex of j with respect to every edge line
 *      of i, as bit masks "vertex strictly outside".  The expression is the
 *      reference's, so the values are bitwise the reference's side values.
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
 *      Those vertices are exactly the vertices of each polygon inside the
 *      other (checked: a pair where the masks disagree goes to step 5).  E
 *      and X are computed on i's edges with the reference's formula
 *      t = s_p / (s_p - s_q); area and centroid are shoelace sums about E,
 *      so results agree with the reference to rounding (the reference may
 *      compute a crossing from an already clipped piece of the edge, starts
 *      its fan at another vertex and sums in another order).
 *   5. Anything else (a side value exactly 0: touching, shared vertices or
 *      coincident edges; containment; more than two crossings; a zero
 *      chord) is handed to dx_narrow_ref, so both kernels agree on every
 *      degenerate case by construction.
 *
 * Pairs whose polygons have at most 8 vertices each (every generated
 * particle, the whole benchmark file) go through steps 1-4 eight pairs at a
 * time with one pair per SIMD lane (one AVX-512 vector, two AVX2 ones,
 * eight scalar passes in the base variant): vertices gathered into
 * [slot][pair] arrays, 2 x 64 side tests per pair as vector operations whose
 * comparison masks are stored as bytes and turned into one 8 x 8 bit matrix
 * per pair by bit and byte transposes, the classification (step 2-3) in
 * 64-bit word operations per pair, and the overlap area with the polygon
 * runs selected by lane masks (no polygon is built).  Everything runs with
 * fixed trip counts: the reference is slow for its mispredicted
 * data-dependent branches (~19 per pair, see docs/benchmarks-contact.md),
 * and across pairs the lanes are all useful where within a pair of 3..8-gons
 * they were not.  Larger polygons use fast_pair, one pair at a time.
 *
 * Every variant does the same IEEE operations in the same order on each
 * pair (a lane is a pair; no FMA, no reassociation), so base, AVX2 and
 * AVX-512 give bitwise the same results (tests/test_narrow.c checks it).
 *
 * OpenMP: static schedule over fixed chunks of pairs, only from OMP_MIN
 * pairs on (a small world pays no thread wake-up); each pair is computed
 * independently, so the results are bitwise the same for any thread
 * count. */
#include <assert.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "dispatch.h"
#include "kernels.h"
#include "simd.h"

/* padded vertex arrays: room for a whole last vector */
#define PAD_CAP (DX_MAX_VERTS + 8)
/* pairs per block (one pair per lane; the AVX-512 width) */
#define BLK 8
/* pairs per OpenMP work item (a multiple of BLK) */
#define CHUNK 512
/* fewer pairs than this run on the calling thread only */
#define OMP_MIN 4096
/* overlap polygon of the generic case: at most ni + nj + 2 vertices */
#define OV_CAP (2 * DX_MAX_VERTS + 2)

static inline double side_of(double ax, double ay, double ex, double ey, double px, double py) {
  return ex * (py - ay) - ey * (px - ax);
}

static void write_zero(dx_overlap *out, size_t k) {
  out->area[k] = out->cx[k] = out->cy[k] = 0;
  out->ax[k] = out->ay[k] = out->bx[k] = out->by[k] = 0;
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

/* 8 x 8 byte-matrix transpose in place: byte c of w[r] <-> byte r of w[c]
 * (three rounds of block swaps, as transpose8 does with bits). */
static inline void transpose_bytes8(uint64_t w[8]) {
  static const uint64_t mask[3] = {0x00FF00FF00FF00FFull, 0x0000FFFF0000FFFFull,
                                   0x00000000FFFFFFFFull};
#pragma GCC unroll 3
  for (int s = 0; s < 3; s++) {
    const int d = 1 << s, sh = 8 << s;
#pragma GCC unroll 8
    for (int r = 0; r < 8; r++) {
      if (r & d) continue;
      uint64_t t = ((w[r] >> sh) ^ w[r + d]) & mask[s];
      w[r + d] ^= t;
      w[r] ^= t << sh;
    }
  }
}

/* any byte of x zero */
static inline int has_zero_byte(uint64_t x) {
  return ((x - 0x0101010101010101ull) & ~x & 0x8080808080808080ull) != 0;
}

/* OR of the 8 bytes of x */
static inline unsigned or_bytes(uint64_t x) {
  x |= x >> 32;
  x |= x >> 16;
  x |= x >> 8;
  return (unsigned)(x & 0xff);
}

/* ---- lane helpers the block code needs beyond simd.h ------------------- */
#if DX_W == 8
static inline dx_wm w_eq(dx_wd a, dx_wd b) { return _mm512_cmp_pd_mask(a, b, _CMP_EQ_OQ); }
/* lane mask from bits (bit l = lane l of the vector at lane offset l0) */
static inline dx_wm w_mask(unsigned bits, int l0) { return (dx_wm)(bits >> l0); }
#elif DX_W == 4
static inline dx_wm w_eq(dx_wd a, dx_wd b) { return _mm256_cmp_pd(a, b, _CMP_EQ_OQ); }
static inline dx_wm w_mask(unsigned bits, int l0) {
  const unsigned m = (bits >> l0) & 15u;
  return _mm256_castsi256_pd(_mm256_set_epi64x(-(long long)((m >> 3) & 1), -(long long)((m >> 2) & 1),
                                               -(long long)((m >> 1) & 1), -(long long)(m & 1)));
}
#else
static inline dx_wm w_eq(dx_wd a, dx_wd b) { return a == b; }
static inline dx_wm w_mask(unsigned bits, int l0) { return (int)((bits >> l0) & 1u); }
#endif

/* ---- eight pairs at a time (polygons of at most 8 vertices) ------------- */

/* Local coordinates of eight pairs (m, relative to vertex 0 of each pair's
 * polygon i, as in the reference), [slot][lane].  Slots n .. 7 repeat
 * vertex 0 and slot 8 is vertex 0 again, so edge s runs from slot s to slot
 * s + 1 for every s < 8; for s >= n that edge has length 0 (every side value
 * exactly 0, never "outside", excluded from the zero test by its lane mask),
 * and the sign changes along a row of a side matrix are a fixed 8-bit
 * rotation whatever n (column n is a copy of column 0). */
typedef struct block {
  double xi[9][BLK], yi[9][BLK], xj[9][BLK], yj[9][BLK];
  double ox[BLK], oy[BLK];   /* the local origin (m) */
  double nid[BLK], njd[BLK]; /* vertex counts, for lane masks */
  int ni[BLK], nj[BLK];
} block;

enum { CL_SKIP, CL_ZERO, CL_REF, CL_BIG, CL_GEN };

/* What the classification found for a generic pair. */
typedef struct gen_info {
  int32_t idx[8][BLK];  /* gather indices slot * BLK + lane: i[aE], i[aE+1],
                           j[bE], j[bE+1], i[aX], i[aX+1], j[bX], j[bX+1] */
  uint8_t in_i[BLK], in_j[BLK];   /* vertices inside the other polygon */
  uint8_t run_i[BLK], run_j[BLK]; /* edges with both ends inside */
} gen_info;

/* Lanes nl .. 7 of a last, partial block repeat pair nl - 1 (never written). */
static void load_block(const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t k0,
                       int nl, block *B, uint8_t *cls) {
  int32_t bi[BLK], bj[BLK], gi[8][BLK], gj[8][BLK];
  for (int l = 0; l < BLK; l++) {
    const size_t k = k0 + (size_t)(l < nl ? l : nl - 1);
    const int32_t i = pi[k], j = pj[k];
    int ni = polys->count[i], nj = polys->count[j];
    assert(ni >= 3 && ni <= DX_MAX_VERTS && nj >= 3 && nj <= DX_MAX_VERTS);
    cls[l] = l >= nl ? CL_SKIP : ni > 8 || nj > 8 ? CL_BIG : CL_GEN;
    ni = ni > 8 ? 8 : ni; /* a big lane reads real vertices, then is redone */
    nj = nj > 8 ? 8 : nj;
    bi[l] = polys->begin[i];
    bj[l] = polys->begin[j];
    B->ni[l] = ni;
    B->nj[l] = nj;
    B->nid[l] = ni;
    B->njd[l] = nj;
  }
  for (int v = 0; v < 8; v++)
    for (int l = 0; l < BLK; l++) {
      gi[v][l] = bi[l] + (v < B->ni[l] ? v : 0);
      gj[v][l] = bj[l] + (v < B->nj[l] ? v : 0);
    }
#pragma GCC unroll 8
  for (int c = 0; c < BLK / DX_W; c++) {
    const int l0 = c * DX_W;
    const dx_wd ox = dx_gather(polys->x, &gi[0][l0]), oy = dx_gather(polys->y, &gi[0][l0]);
    dx_store(B->ox + l0, ox);
    dx_store(B->oy + l0, oy);
#pragma GCC unroll 8
    for (int v = 0; v < 8; v++) {
      dx_store(&B->xi[v][l0], dx_sub(dx_gather(polys->x, &gi[v][l0]), ox));
      dx_store(&B->yi[v][l0], dx_sub(dx_gather(polys->y, &gi[v][l0]), oy));
      dx_store(&B->xj[v][l0], dx_sub(dx_gather(polys->x, &gj[v][l0]), ox));
      dx_store(&B->yj[v][l0], dx_sub(dx_gather(polys->y, &gj[v][l0]), oy));
    }
    dx_store(&B->xi[8][l0], dx_load(&B->xi[0][l0]));
    dx_store(&B->yi[8][l0], dx_load(&B->yi[0][l0]));
    dx_store(&B->xj[8][l0], dx_load(&B->xj[0][l0]));
    dx_store(&B->yj[8][l0], dx_load(&B->yj[0][l0]));
  }
}

/* Side matrix of the points (px, py) against the edge lines of (qx, qy),
 * for the eight pairs: M[8 b + v] = the lanes whose point v is strictly
 * outside edge line b.  Returns the lanes with a side value exactly 0 on a
 * real edge (nq = the edge counts as doubles). */
__attribute__((always_inline)) static inline unsigned side_block(
    const double (*px)[BLK], const double (*py)[BLK], const double (*qx)[BLK],
    const double (*qy)[BLK], const double *nq, uint8_t M[64]) {
  unsigned zl = 0;
  const dx_wd zero = dx_set1(0.0);
#pragma GCC unroll 8
  for (int c = 0; c < BLK / DX_W; c++) {
    const int l0 = c * DX_W;
    const dx_wd n = dx_load(nq + l0);
    dx_wd x[8], y[8];
#pragma GCC unroll 8
    for (int v = 0; v < 8; v++) {
      x[v] = dx_load(&px[v][l0]);
      y[v] = dx_load(&py[v][l0]);
    }
#pragma GCC unroll 8
    for (int b = 0; b < 8; b++) {
      const dx_wd ax = dx_load(&qx[b][l0]), ay = dx_load(&qy[b][l0]);
      const dx_wd ex = dx_sub(dx_load(&qx[b + 1][l0]), ax);
      const dx_wd ey = dx_sub(dx_load(&qy[b + 1][l0]), ay);
      dx_wm zb = dx_lt(zero, zero); /* no lane */
#pragma GCC unroll 8
      for (int v = 0; v < 8; v++) {
        /* the reference's side_of, bit for bit */
        const dx_wd d = dx_sub(dx_mul(ex, dx_sub(y[v], ay)), dx_mul(ey, dx_sub(x[v], ax)));
        M[8 * b + v] |= (uint8_t)(dx_mask_bits(dx_lt(d, zero)) << l0);
        zb = dx_or(zb, w_eq(d, zero));
      }
      zl |= (unsigned)dx_mask_bits(dx_and(zb, dx_lt(dx_set1((double)b), n))) << l0;
    }
  }
  return zl;
}

/* From the byte masks of side_block to one 8 x 8 bit matrix per pair:
 * byte b of rows[l] = the points of pair l outside edge line b. */
static inline void rows_per_pair(const uint8_t M[64], uint64_t rows[BLK]) {
#pragma GCC unroll 8
  for (int b = 0; b < 8; b++) {
    uint64_t w;
    memcpy(&w, M + 8 * b, 8); /* byte v = lanes (little-endian) */
    rows[b] = transpose8(w);  /* byte l = points v of lane l */
  }
  transpose_bytes8(rows);
}

/* bits s .. s + cnt - 1, cyclic over n bits (s < n, cnt < n) */
static inline unsigned cyclic_run(int s, int cnt, int n) {
  unsigned m = ((1u << cnt) - 1u) << s;
  return (m | (m >> n)) & ((1u << n) - 1u);
}

/* bit v set iff bits v and v + 1 (cyclic over n) are both set */
static inline unsigned both_ends(unsigned bits, int n) {
  return bits & ((bits >> 1) | ((bits & 1u) << (n - 1)));
}

/* Steps 2-3 for lane l: the side matrices OJ (byte b: vertices of i
 * outside edge line b of j) and OI (the same, i and j swapped).  The rules
 * (and their order) are those of the per-pair fast path. */
static int classify(uint64_t OJ, uint64_t OI, int zero, int ni, int nj, int l, gen_info *g) {
  const uint64_t ones = 0x0101010101010101ull;
  /* a row with every vertex outside (padding columns copy column 0) */
  if (has_zero_byte(~OJ) | has_zero_byte(~OI)) return CL_ZERO;
  if (zero) return CL_REF; /* touching, shared vertex or coincident edges */
  const uint64_t CJ = OJ ^ (((OJ >> 1) & 0x7f7f7f7f7f7f7f7full) | ((OJ & ones) << 7));
  const uint64_t CI = OI ^ (((OI >> 1) & 0x7f7f7f7f7f7f7f7full) | ((OI & ones) << 7));
  /* crossing (a, b): bit 8b + a */
  const uint64_t C = CJ & transpose8(CI);
  const uint64_t CE = C & OJ, CX = C & ~OJ; /* vertex a outside line b: entry */
  const int nc = __builtin_popcountll(C);
  const unsigned anyi = or_bytes(OJ), anyj = or_bytes(OI);
  if (nc == 0) return anyi != 0xffu || anyj != 0xffu ? CL_REF : CL_ZERO; /* containment */
  if (nc != 2 || __builtin_popcountll(CE) != 1) return CL_REF;
  const int pE = __builtin_ctzll(CE), pX = __builtin_ctzll(CX);
  const int aE = pE & 7, bE = pE >> 3, aX = pX & 7, bX = pX >> 3;
  const unsigned in_i = ~anyi & ((1u << ni) - 1u), in_j = ~anyj & ((1u << nj) - 1u);
  /* the runs of the overlap boundary: i's aE+1 .. aX, j's bX+1 .. bE; the
   * masks must say the same, or the pair is too close to degenerate */
  const int cnti = aX - aE + (aX < aE ? ni : 0), cntj = bE - bX + (bE < bX ? nj : 0);
  if (in_i != cyclic_run(aE + 1 == ni ? 0 : aE + 1, cnti, ni) ||
      in_j != cyclic_run(bX + 1 == nj ? 0 : bX + 1, cntj, nj))
    return CL_REF;
  const int32_t slot[8] = {aE, aE + 1, bE, bE + 1, aX, aX + 1, bX, bX + 1};
  for (int q = 0; q < 8; q++) g->idx[q][l] = slot[q] * BLK + l;
  g->in_i[l] = (uint8_t)in_i;
  g->in_j[l] = (uint8_t)in_j;
  g->run_i[l] = (uint8_t)both_ends(in_i, ni);
  g->run_j[l] = (uint8_t)both_ends(in_j, nj);
  return CL_GEN;
}

/* lanes of slot v: byte v of the returned word (bit l = lane l) */
static inline uint64_t lanes_of_slots(const uint8_t bits[BLK]) {
  uint64_t w;
  memcpy(&w, bits, 8);
  return transpose8(w);
}

/* One row of the shoelace sum about E: edge u -> w (relative to E), kept
 * where m is set. */
#define SHOELACE(m, ux, uy, wx, wy)                                        \
  do {                                                                     \
    const dx_wd c_ = dx_sub(dx_mul(ux, wy), dx_mul(wx, uy));               \
    const dx_wd cm_ = dx_select(m, c_, zero);                              \
    a2 = dx_add(a2, cm_);                                                  \
    sx = dx_add(sx, dx_mul(dx_add(ux, wx), cm_));                          \
    sy = dx_add(sy, dx_mul(dx_add(uy, wy), cm_));                          \
  } while (0)

enum { R_AREA, R_THR, R_CX, R_CY, R_AX, R_AY, R_BX, R_BY, R_L, R_NX, R_NY, R_N };

/* Step 4 for the generic lanes: crossings, area, centroid, chord, normal
 * (res[R_*][lane]; other lanes get garbage that is never written). */
static void overlap_block(const block *B, const gen_info *g, double res[R_N][BLK]) {
  const uint64_t Li = lanes_of_slots(g->in_i), Lj = lanes_of_slots(g->in_j);
  const uint64_t Ri = lanes_of_slots(g->run_i), Rj = lanes_of_slots(g->run_j);
  unsigned nonempty_i = 0, nonempty_j = 0;
  for (int l = 0; l < BLK; l++) {
    nonempty_i |= (unsigned)(g->in_i[l] != 0) << l;
    nonempty_j |= (unsigned)(g->in_j[l] != 0) << l;
  }
  const dx_wd zero = dx_set1(0.0);
  const double *xi = &B->xi[0][0], *yi = &B->yi[0][0], *xj = &B->xj[0][0], *yj = &B->yj[0][0];
#pragma GCC unroll 8
  for (int c = 0; c < BLK / DX_W; c++) {
    const int l0 = c * DX_W;
    /* E on edge aE of i, entering line bE of j; X likewise (exit) */
    dx_wd P[2][2], Pa[2][2], Pb1[2][2]; /* the point; i's vertex a; j's vertex b + 1 */
#pragma GCC unroll 2
    for (int q = 0; q < 2; q++) {
      const dx_wd xa = dx_gather(xi, &g->idx[4 * q][l0]), ya = dx_gather(yi, &g->idx[4 * q][l0]);
      const dx_wd xa1 = dx_gather(xi, &g->idx[4 * q + 1][l0]);
      const dx_wd ya1 = dx_gather(yi, &g->idx[4 * q + 1][l0]);
      const dx_wd xb = dx_gather(xj, &g->idx[4 * q + 2][l0]), yb = dx_gather(yj, &g->idx[4 * q + 2][l0]);
      const dx_wd xb1 = dx_gather(xj, &g->idx[4 * q + 3][l0]);
      const dx_wd yb1 = dx_gather(yj, &g->idx[4 * q + 3][l0]);
      const dx_wd ex = dx_sub(xb1, xb), ey = dx_sub(yb1, yb);
      const dx_wd sp = dx_sub(dx_mul(ex, dx_sub(ya, yb)), dx_mul(ey, dx_sub(xa, xb)));
      const dx_wd sq = dx_sub(dx_mul(ex, dx_sub(ya1, yb)), dx_mul(ey, dx_sub(xa1, xb)));
      const dx_wd t = dx_div(sp, dx_sub(sp, sq));
      P[q][0] = dx_add(xa, dx_mul(t, dx_sub(xa1, xa)));
      P[q][1] = dx_add(ya, dx_mul(t, dx_sub(ya1, ya)));
      Pa[q][0] = xa;
      Pa[q][1] = ya;
      Pb1[q][0] = xb1;
      Pb1[q][1] = yb1;
    }
    const dx_wd Ex = P[0][0], Ey = P[0][1], Xx = P[1][0], Xy = P[1][1];
    dx_wd a2 = zero, sx = zero, sy = zero;
    dx_wd minx = dx_min(Ex, Xx), maxx = dx_max(Ex, Xx);
    dx_wd miny = dx_min(Ey, Xy), maxy = dx_max(Ey, Xy);
    /* i's run: edges with both ends inside j */
    dx_wd ux = dx_sub(dx_load(&B->xi[0][l0]), Ex), uy = dx_sub(dx_load(&B->yi[0][l0]), Ey);
#pragma GCC unroll 8
    for (int v = 0; v < 8; v++) {
      const dx_wd x1 = dx_load(&B->xi[v + 1][l0]), y1 = dx_load(&B->yi[v + 1][l0]);
      const dx_wd wx = dx_sub(x1, Ex), wy = dx_sub(y1, Ey);
      SHOELACE(w_mask((unsigned)(Ri >> (8 * v)) & 0xffu, l0), ux, uy, wx, wy);
      const dx_wm in = w_mask((unsigned)(Li >> (8 * v)) & 0xffu, l0);
      const dx_wd x = dx_load(&B->xi[v][l0]), y = dx_load(&B->yi[v][l0]);
      minx = dx_min(minx, dx_select(in, x, Ex));
      maxx = dx_max(maxx, dx_select(in, x, Ex));
      miny = dx_min(miny, dx_select(in, y, Ey));
      maxy = dx_max(maxy, dx_select(in, y, Ey));
      ux = wx;
      uy = wy;
    }
    /* i[aX] -> X and X -> j[bX + 1], where those runs are not empty */
    {
      const dx_wd px = dx_sub(Pa[1][0], Ex), py = dx_sub(Pa[1][1], Ey);
      const dx_wd qx = dx_sub(Xx, Ex), qy = dx_sub(Xy, Ey);
      const dx_wd rx = dx_sub(Pb1[1][0], Ex), ry = dx_sub(Pb1[1][1], Ey);
      SHOELACE(w_mask(nonempty_i, l0), px, py, qx, qy);
      SHOELACE(w_mask(nonempty_j, l0), qx, qy, rx, ry);
    }
    /* j's run */
    ux = dx_sub(dx_load(&B->xj[0][l0]), Ex);
    uy = dx_sub(dx_load(&B->yj[0][l0]), Ey);
#pragma GCC unroll 8
    for (int v = 0; v < 8; v++) {
      const dx_wd x1 = dx_load(&B->xj[v + 1][l0]), y1 = dx_load(&B->yj[v + 1][l0]);
      const dx_wd wx = dx_sub(x1, Ex), wy = dx_sub(y1, Ey);
      SHOELACE(w_mask((unsigned)(Rj >> (8 * v)) & 0xffu, l0), ux, uy, wx, wy);
      const dx_wm in = w_mask((unsigned)(Lj >> (8 * v)) & 0xffu, l0);
      const dx_wd x = dx_load(&B->xj[v][l0]), y = dx_load(&B->yj[v][l0]);
      minx = dx_min(minx, dx_select(in, x, Ex));
      maxx = dx_max(maxx, dx_select(in, x, Ex));
      miny = dx_min(miny, dx_select(in, y, Ey));
      maxy = dx_max(maxy, dx_select(in, y, Ey));
      ux = wx;
      uy = wy;
    }
    const dx_wd ox = dx_load(B->ox + l0), oy = dx_load(B->oy + l0);
    const dx_wd a3 = dx_mul(dx_set1(3.0), a2);
    const dx_wd dx = dx_sub(Ex, Xx), dy = dx_sub(Ey, Xy);
    const dx_wd L = dx_sqrt(dx_add(dx_mul(dx, dx), dx_mul(dy, dy)));
    dx_store(&res[R_AREA][l0], dx_mul(dx_set1(0.5), a2));
    dx_store(&res[R_THR][l0],
             dx_mul(dx_mul(dx_set1(1e-12), dx_sub(maxx, minx)), dx_sub(maxy, miny)));
    dx_store(&res[R_CX][l0], dx_add(dx_add(Ex, dx_div(sx, a3)), ox));
    dx_store(&res[R_CY][l0], dx_add(dx_add(Ey, dx_div(sy, a3)), oy));
    /* chord: a = X (i's part of the boundary ends), b = E (it starts) */
    dx_store(&res[R_AX][l0], dx_add(Xx, ox));
    dx_store(&res[R_AY][l0], dx_add(Xy, oy));
    dx_store(&res[R_BX][l0], dx_add(Ex, ox));
    dx_store(&res[R_BY][l0], dx_add(Ey, oy));
    dx_store(&res[R_L][l0], L);
    dx_store(&res[R_NX][l0], dx_div(dx_mul(dx_set1(-1.0), dy), L)); /* -dy / L */
    dx_store(&res[R_NY][l0], dx_div(dx_add(dx, zero), L));
  }
}
#undef SHOELACE

static int fast_pair(const dx_polys *polys, int32_t i, int32_t j, dx_overlap *out, size_t k);
static void ref_one(const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t k,
                    dx_overlap *out);

/* Pairs k0 .. k0 + nl - 1 (nl <= BLK). */
static void narrow_block(const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t k0,
                         int nl, dx_overlap *out) {
  block B;
  uint8_t cls[BLK];
  load_block(polys, pi, pj, k0, nl, &B, cls);
  uint8_t M[64];
  uint64_t OJ[BLK], OI[BLK];
  memset(M, 0, sizeof M);
  unsigned zero = side_block(B.xi, B.yi, B.xj, B.yj, B.njd, M);
  rows_per_pair(M, OJ);
  memset(M, 0, sizeof M);
  zero |= side_block(B.xj, B.yj, B.xi, B.yi, B.nid, M);
  rows_per_pair(M, OI);
  gen_info g;
  memset(&g, 0, sizeof g); /* lanes that are not generic gather slot 0 */
  for (int q = 0; q < 8; q++)
    for (int l = 0; l < BLK; l++) g.idx[q][l] = l;
  int ngen = 0;
  for (int l = 0; l < BLK; l++) {
    if (cls[l] != CL_GEN) continue;
    cls[l] = (uint8_t)classify(OJ[l], OI[l], (int)(zero >> l) & 1, B.ni[l], B.nj[l], l, &g);
    ngen += cls[l] == CL_GEN;
  }
  double res[R_N][BLK];
  if (ngen) overlap_block(&B, &g, res);
  for (int l = 0; l < nl; l++) {
    const size_t k = k0 + (size_t)l;
    switch (cls[l]) {
      case CL_ZERO: write_zero(out, k); break;
      case CL_REF: ref_one(polys, pi, pj, k, out); break;
      case CL_BIG:
        if (!fast_pair(polys, pi[k], pj[k], out, k)) ref_one(polys, pi, pj, k, out);
        break;
      default: {
        const double area = res[R_AREA][l];
        if (!(area > 0) || !(area > res[R_THR][l])) {
          write_zero(out, k);
        } else if (!(res[R_L][l] > 0)) {
          ref_one(polys, pi, pj, k, out);
        } else {
          out->area[k] = area;
          out->cx[k] = res[R_CX][l];
          out->cy[k] = res[R_CY][l];
          out->ax[k] = res[R_AX][l];
          out->ay[k] = res[R_AY][l];
          out->bx[k] = res[R_BX][l];
          out->by[k] = res[R_BY][l];
          out->chord[k] = res[R_L][l];
          out->nx[k] = res[R_NX][l];
          out->ny[k] = res[R_NY][l];
        }
      }
    }
  }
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
  out->ax[k] = ax + ox;
  out->ay[k] = ay + oy;
  out->bx[k] = bx + ox;
  out->by[k] = by + oy;
  out->chord[k] = L;
  out->nx[k] = -dy / L;
  out->ny[k] = dx / L;
  return 1;
}

/* The reference on pair k alone. */
static void ref_one(const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t k,
                    dx_overlap *out) {
  dx_overlap o = {out->area + k, out->cx + k, out->cy + k, out->ax + k, out->ay + k,
                  out->bx + k, out->by + k, out->chord + k, out->nx + k, out->ny + k};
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
    for (size_t k = k0; k < k1; k += BLK)
      narrow_block(polys, pi, pj, k, k1 - k < BLK ? (int)(k1 - k) : BLK, out);
  }
}

DX_DISPATCH(void, dx_narrow_fast,
            (const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t n,
             dx_overlap *out),
            (polys, pi, pj, n, out))
