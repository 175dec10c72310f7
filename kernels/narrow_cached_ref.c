/* Narrow phase with a memory, scalar reference (kernels.h, stage 3b).
 *
 * The contract is the full fast kernel's outputs, bit for bit, whatever the
 * keys hold.  This file says, with plain loops, what that takes for a pair
 * of polygons of at most 8 vertices each:
 *   - the side value of every vertex of i against every edge line of j and
 *     of every vertex of j against every edge line of i, with
 *     kernels/narrow_common.h's side_of on the reference's local
 *     coordinates (i's vertex 0 at the origin), which is what
 *     kernels/narrow_fast.c computes lane by lane;
 *   - a key is used only when this step's side values give the answer it
 *     stands for: a separating key when its line still has every vertex of
 *     the other polygon strictly outside (sign bit set: the full kernel's
 *     separating test, which it makes before any other); a crossing key
 *     when the full kernel's decision would land on the same two crossings
 *     (no separating line, no side value 0, exactly these crossings, the
 *     entry at pE).  Otherwise the full kernel's decisions are made from the
 *     same side values (learn_pair) and the key rewritten;
 *   - the two-crossing overlap with the fast kernel's operations: its 8
 *     lanes written out (lanes past the last vertex repeat it, the "next"
 *     of the last lane is vertex 0), masked lanes +0, the lane sums in the
 *     one tree (tree8), and the same end (finish_two_crossings).
 * Pairs the full kernel hands to dx_narrow_ref go there; pairs with a
 * polygon of more than 8 vertices run dx_narrow_fast (they have no memory).
 * Lengths in m, areas in m^2. */
#include <assert.h>
#include <math.h>

#include "kernels.h"
#include "narrow_common.h"

/* A pair in i's local frame. */
typedef struct lpair {
  double xi[8], yi[8], xj[8], yj[8];
  double ox, oy;
  int ni, nj;
} lpair;

static void load(const dx_polys *polys, int32_t i, int32_t j, lpair *q) {
  const int32_t bi = polys->begin[i], bj = polys->begin[j];
  q->ni = polys->count[i], q->nj = polys->count[j];
  q->ox = polys->x[bi], q->oy = polys->y[bi];
  for (int v = 0; v < q->ni; v++) q->xi[v] = polys->x[bi + v] - q->ox;
  for (int v = 0; v < q->ni; v++) q->yi[v] = polys->y[bi + v] - q->oy;
  for (int v = 0; v < q->nj; v++) q->xj[v] = polys->x[bj + v] - q->ox;
  for (int v = 0; v < q->nj; v++) q->yj[v] = polys->y[bj + v] - q->oy;
}

static int next(int v, int n) { return v + 1 == n ? 0 : v + 1; }

/* Side value of point (px, py) w.r.t. edge line e (e -> e + 1) of polygon (x, y, n). */
static double side_edge(const double *x, const double *y, int n, int e, double px, double py) {
  const int e1 = next(e, n);
  return side_of(x[e], y[e], x[e1] - x[e], y[e1] - y[e], px, py);
}

/* Vertex v of i strictly outside edge line b of j (the sign bit: -0 counts). */
static int out_i(const lpair *q, int v, int b) {
  return signbit(side_edge(q->xj, q->yj, q->nj, b, q->xi[v], q->yi[v])) != 0;
}
/* Vertex w of j strictly outside edge line a of i. */
static int out_j(const lpair *q, int w, int a) {
  return signbit(side_edge(q->xi, q->yi, q->ni, a, q->xj[w], q->yj[w])) != 0;
}

static int sep_by_j(const lpair *q, int b) {
  for (int v = 0; v < q->ni; v++)
    if (!out_i(q, v, b)) return 0;
  return 1;
}
static int sep_by_i(const lpair *q, int a) {
  for (int w = 0; w < q->nj; w++)
    if (!out_j(q, w, a)) return 0;
  return 1;
}

/* Some side value is 0 or -0. */
static int any_zero(const lpair *q) {
  for (int v = 0; v < q->ni; v++)
    for (int b = 0; b < q->nj; b++)
      if (side_edge(q->xj, q->yj, q->nj, b, q->xi[v], q->yi[v]) == 0) return 1;
  for (int w = 0; w < q->nj; w++)
    for (int a = 0; a < q->ni; a++)
      if (side_edge(q->xi, q->yi, q->ni, a, q->xj[w], q->yj[w]) == 0) return 1;
  return 0;
}

/* Edge a of i and edge b of j cross: the ends of each on opposite sides of
 * the other's line. */
static int crosses(const lpair *q, int a, int b) {
  return out_i(q, a, b) != out_i(q, next(a, q->ni), b) &&
         out_j(q, b, a) != out_j(q, next(b, q->nj), a);
}

/* The crossings: *ne entries (i's vertex a outside line b) and *nx exits,
 * the last of each in *pE, *pX (8 a + b). */
static void find_crossings(const lpair *q, int *ne, int *nx, int *pE, int *pX) {
  *ne = *nx = 0;
  for (int a = 0; a < q->ni; a++)
    for (int b = 0; b < q->nj; b++) {
      if (!crosses(q, a, b)) continue;
      if (out_i(q, a, b)) ++*ne, *pE = 8 * a + b;
      else ++*nx, *pX = 8 * a + b;
    }
}

/* Lane v of a polygon of n vertices as the fast kernel loads it. */
static double lane(const double *x, int n, int v) { return x[v < n ? v : n - 1]; }
static double lane_next(const double *x, int n, int v) { return v < n - 1 ? x[v + 1] : x[0]; }

/* The two-crossing overlap (kernels/narrow_fast.c, overlap8), lane by lane. */
static int overlap_two(const lpair *q, int aE, int bE, int aX, int bX, dx_overlap *out,
                       size_t k) {
  const int ni = q->ni, nj = q->nj;
  double Ex, Ey, Xx, Xy;
  cross_point(q->xj[bE], q->yj[bE], lane_next(q->xj, nj, bE) - q->xj[bE],
              lane_next(q->yj, nj, bE) - q->yj[bE], q->xi[aE], q->yi[aE],
              lane_next(q->xi, ni, aE), lane_next(q->yi, ni, aE), &Ex, &Ey);
  cross_point(q->xj[bX], q->yj[bX], lane_next(q->xj, nj, bX) - q->xj[bX],
              lane_next(q->yj, nj, bX) - q->yj[bX], q->xi[aX], q->yi[aX],
              lane_next(q->xi, ni, aX), lane_next(q->yi, ni, aX), &Xx, &Xy);
  unsigned Ri, Rj;
  two_crossing_runs(aE, bE, aX, bX, ni, nj, &Ri, &Rj);
  const unsigned EMi = Ri & ~(1u << aX), EMj = Rj & ~(1u << bE);
  const unsigned PMi = Ri | (1u << aE), PMj = Rj | (1u << bX);
  double a2[8], sx[8], sy[8], per[8];
  for (int v = 0; v < 8; v++) {
    const double xi = lane(q->xi, ni, v), yi = lane(q->yi, ni, v);
    const double nxi = lane_next(q->xi, ni, v), nyi = lane_next(q->yi, ni, v);
    const double xj = lane(q->xj, nj, v), yj = lane(q->yj, nj, v);
    const double nxj = lane_next(q->xj, nj, v), nyj = lane_next(q->yj, nj, v);
    const double uxi = xi - Ex, uyi = yi - Ey, wxi = nxi - Ex, wyi = nyi - Ey;
    const double uxj = xj - Ex, uyj = yj - Ey, wxj = nxj - Ex, wyj = nyj - Ey;
    /* fan triangle (E, v, v + 1) on the edges of the runs; +0 elsewhere */
    const double ci = (EMi >> v) & 1u ? uxi * wyi - wxi * uyi : 0.0;
    const double cj = (EMj >> v) & 1u ? uxj * wyj - wxj * uyj : 0.0;
    a2[v] = ci + cj;
    sx[v] = (uxi + wxi) * ci + (uxj + wxj) * cj;
    sy[v] = (uyi + wyi) * ci + (uyj + wyj) * cj;
    const double pi = (PMi >> v) & 1u ? fabs(nxi - xi) + fabs(nyi - yi) : 0.0;
    const double pj = (PMj >> v) & 1u ? fabs(nxj - xj) + fabs(nyj - yj) : 0.0;
    per[v] = pi + pj;
  }
  const double r[4] = {tree8(a2), tree8(sx), tree8(sy), tree8(per)};
  const double hi = Ri != 0 ? 1.0 : 0.0, hj = Rj != 0 ? 1.0 : 0.0;
  return finish_two_crossings(r, Ex, Ey, Xx, Xy, q->xi[aX], q->yi[aX],
                              lane_next(q->xj, nj, bX), lane_next(q->yj, nj, bX), hi, hj,
                              q->ox, q->oy, out, k);
}

/* The full kernel's decisions (kernels/narrow_fast.c, classify8) and the
 * key they teach.  Returns 1 when pair k is written, 0 when dx_narrow_ref
 * must write it. */
static int learn_pair(const lpair *q, dx_overlap *out, size_t k, dx_narrow_key *key) {
  *key = DX_NKEY_NONE;
  for (int b = 0; b < q->nj; b++)
    if (sep_by_j(q, b)) {
      *key = DX_NKEY_SEP_J(b);
      write_zero(out, k);
      return 1;
    }
  for (int a = 0; a < q->ni; a++)
    if (sep_by_i(q, a)) {
      *key = DX_NKEY_SEP_I(a);
      write_zero(out, k);
      return 1;
    }
  if (any_zero(q)) return 0;
  int ne, nx, pE = 0, pX = 0;
  find_crossings(q, &ne, &nx, &pE, &pX);
  if (ne + nx == 0) {
    /* a vertex of one inside the other (outside no line): containment */
    for (int v = 0; v < q->ni; v++) {
      int outside = 0;
      for (int b = 0; b < q->nj; b++) outside |= out_i(q, v, b);
      if (!outside) return 0;
    }
    for (int w = 0; w < q->nj; w++) {
      int outside = 0;
      for (int a = 0; a < q->ni; a++) outside |= out_j(q, w, a);
      if (!outside) return 0;
    }
    write_zero(out, k);
    return 1;
  }
  if (ne != 1 || nx != 1) return 0;
  if (!overlap_two(q, pE >> 3, pE & 7, pX >> 3, pX & 7, out, k)) return 0;
  *key = DX_NKEY_CROSS(pE, pX);
  return 1;
}

/* The key's check on this step's side values. */
static int key_holds(const lpair *q, dx_narrow_key key) {
  const unsigned kind = DX_NKEY_KIND(key), a = DX_NKEY_A(key);
  if (kind == 1) return (int)a < q->nj && sep_by_j(q, (int)a);
  if (kind == 2) return (int)a < q->ni && sep_by_i(q, (int)a);
  if (kind != 3) return 0;
  for (int b = 0; b < q->nj; b++)
    if (sep_by_j(q, b)) return 0;
  for (int e = 0; e < q->ni; e++)
    if (sep_by_i(q, e)) return 0;
  if (any_zero(q)) return 0;
  const int pE = (int)a, pX = (int)DX_NKEY_B(key);
  int ne, nx, fE = -1, fX = -1;
  find_crossings(q, &ne, &nx, &fE, &fX);
  return ne == 1 && nx == 1 && fE == pE && fX == pX;
}

/* Pair k alone, as a one-pair output. */
static dx_overlap one(const dx_overlap *out, size_t k) {
  const int ends = out->ax != NULL;
  dx_overlap o = {out->area + k, out->cx + k, out->cy + k, ends ? out->ax + k : NULL,
                  ends ? out->ay + k : NULL, ends ? out->bx + k : NULL, ends ? out->by + k : NULL,
                  out->chord + k, out->nx + k, out->ny + k};
  return o;
}

size_t dx_narrow_cached_ref(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                            size_t n, dx_narrow_key *key, dx_overlap *out) {
  size_t hits = 0;
  for (size_t k = 0; k < n; k++) {
    dx_overlap o = one(out, k);
    if (polys->count[pi[k]] > 8 || polys->count[pj[k]] > 8) {
      key[k] = DX_NKEY_NONE;
      dx_narrow_fast(polys, pi + k, pj + k, 1, &o);
      continue;
    }
    assert(polys->count[pi[k]] >= 3 && polys->count[pj[k]] >= 3);
    lpair q;
    load(polys, pi[k], pj[k], &q);
    const unsigned kind = DX_NKEY_KIND(key[k]);
    if (key_holds(&q, key[k])) {
      if (kind != 3) {
        write_zero(out, k);
        hits++;
        continue;
      }
      const int pE = (int)DX_NKEY_A(key[k]), pX = (int)DX_NKEY_B(key[k]);
      if (overlap_two(&q, pE >> 3, pE & 7, pX >> 3, pX & 7, out, k)) {
        hits++;
        continue;
      }
    }
    if (!learn_pair(&q, out, k, &key[k])) dx_narrow_ref(polys, pi + k, pj + k, 1, &o);
  }
  return hits;
}
