/* Narrow phase, scalar reference: overlap of two convex polygons.
 *
 * Method, per pair (i, j):
 *   1. Work in a local frame whose origin is polygon i's first vertex, so
 *      that pairs 1e4 m from the world origin keep the precision of pairs
 *      at the origin (the differences, not the absolute coordinates, carry
 *      the geometry).
 *   2. Sutherland-Hodgman: clip i by each edge line of j in turn (inside =
 *      left of the counter-clockwise edge, side >= 0).  Every vertex of the
 *      clipped polygon carries the label of the edge that leaves it: ON_I
 *      when that edge is a piece of an edge of i, ON_J when it runs along an
 *      edge line of j (it was created between an exit and the next entry).
 *   3. Shoelace area and centroid, relative to the clip polygon's first
 *      vertex (no cancellation against the origin).
 *   4. The crossing points are found directly on the clipped polygon: they
 *      are its vertices where the label changes (the boundary of the overlap
 *      switches from i's boundary to j's).  Zero-length edges (a vertex lying
 *      exactly on a clip line emits the same point twice) are dropped first
 *      so that they cannot create spurious switches.
 *
 * Sign rule of the normal.  With exactly two switches, a is the point where
 * i's part of the overlap boundary ends (I -> J, walking counter-clockwise)
 * and b the point where it starts (J -> I).  Then
 *     n = rot90(b - a) / L,  rot90(x, y) = (-y, x),  L = |b - a|,
 * which puts i's boundary part of the overlap on the +n side of the chord.
 * Equivalently n L = the integral of i's outward unit normal over i's
 * boundary inside j, i.e. dA/d(translation of j) = -L n: moving j along n
 * reduces the overlap, which is the "from i into j" direction and the exact
 * gradient the energy law uses.
 *
 * Degenerate cases (each keeps every output finite):
 *   - no overlap, touching (area 0), or an area that is pure rounding noise:
 *     area <= 1e-12 * w * h, with w, h the bounding box of the clipped
 *     polygon, is treated as no contact (all fields 0).  A real sliver of
 *     depth d and length l has area / (w h) ~ d / l, so only slivers thinner
 *     than 1e-12 of their length are dropped.
 *   - coincident or parallel edges: Sutherland-Hodgman keeps an edge of i
 *     lying on an edge line of j (side 0 is inside), so a shared edge belongs
 *     to i's part.  Two unit squares shifted by d along x thus get the chord
 *     along j's left edge (length 1, n = +x), not a diagonal.  Where the
 *     overlap is not differentiable (a shared edge whose endpoints slide past
 *     each other) n jumps by O(depth / length), as the true gradient does.
 *   - more than two switches: two convex boundaries can cross 4, 6, ...
 *     times (a square and the same square turned 45 degrees cross 8 times;
 *     about 0.3 % of the pairs of ../shared/bench/pairs-50k.txt), and
 *     touching or coincident pieces add switches too.  Then a and b are the
 *     two switch points farthest apart (the first pair in the clip polygon's
 *     order on a tie), which is make_pairs.py's chord; n = +-rot90(b - a)/L
 *     with the sign that makes n . g > 0, where g = the sum of i's outward
 *     edge normals over the ON_I edges (the vector n L of the two-switch
 *     case, i.e. minus the area gradient).  When g . n is exactly 0 (a
 *     symmetric configuration), the sign follows the difference of the
 *     vertex centroids of j and i.
 *   - containment (no switch): n is the minimum-gap axis.  If j lies inside
 *     i, n is the outward normal of the edge of i that j is closest to
 *     leaving by (smallest distance from j's farthest vertex to that edge
 *     line); if i lies inside j, n is minus the outward normal of the edge of
 *     j that i is closest to leaving by.  This is the limit of the normal of
 *     the crossing configuration just before the inner polygon poked out
 *     through that edge, so n is continuous there (L is not: it jumps from
 *     the poking chord to the full width, no choice can avoid that).  The
 *     chord is the extent of the overlap along t = (ny, -nx), placed through
 *     the overlap centroid: a = c + (tmin - t.c) t, b = c + (tmax - t.c) t.
 *     The same fallback serves any case where the rules above give L = 0.
 *   - vertex on vertex, polygons 1000x different in size: no special case;
 *     the clip is exact up to rounding there.
 *
 * All lengths in m, areas in m^2. */
#include <assert.h>
#include <math.h>
#include <string.h>

#include "kernels.h"
#include "narrow_common.h"

enum { ON_I = 0, ON_J = 1 };

/* Clip polygons: a convex n-gon clipped by a half-plane has at most n + 1
 * vertices, so 2 * DX_MAX_VERTS suffice mathematically; rounding near
 * collinear vertices can add a few, hence the margin.  A pass that could
 * overflow is not made (see clip_by). */
#define CLIP_CAP (4 * DX_MAX_VERTS + 8)

typedef struct clip_poly {
  int n;
  double x[CLIP_CAP], y[CLIP_CAP];
  unsigned char lab[CLIP_CAP];
} clip_poly;

/* One Sutherland-Hodgman pass: out = in clipped by the left half-plane of
 * a -> a + e.  Keeps the edge labels (see the file comment). */
static void clip_by(const clip_poly *in, double ax, double ay, double ex, double ey,
                    clip_poly *out) {
  out->n = 0;
  if (2 * in->n + 2 > CLIP_CAP) { /* cannot happen for convex input; keep in */
    *out = *in;
    return;
  }
  int m = in->n;
  for (int k = 0; k < m; k++) {
    int k1 = k + 1 == m ? 0 : k + 1;
    double px = in->x[k], py = in->y[k], qx = in->x[k1], qy = in->y[k1];
    double sp = side_of(ax, ay, ex, ey, px, py);
    double sq = side_of(ax, ay, ex, ey, qx, qy);
    if (sp >= 0) {
      out->x[out->n] = px;
      out->y[out->n] = py;
      out->lab[out->n] = in->lab[k];
      out->n++;
      if (sq < 0) { /* exit: the next edge runs along the clip line */
        double t = sp / (sp - sq);
        out->x[out->n] = px + t * (qx - px);
        out->y[out->n] = py + t * (qy - py);
        out->lab[out->n] = ON_J;
        out->n++;
      }
    } else if (sq >= 0) { /* entry: the next edge is the rest of p -> q */
      double t = sp / (sp - sq);
      out->x[out->n] = px + t * (qx - px);
      out->y[out->n] = py + t * (qy - py);
      out->lab[out->n] = in->lab[k];
      out->n++;
    }
  }
}

/* Minimum-gap axis for containment: the unit outward normal of the edge of
 * polygon P (local coordinates) that polygon Q (inside P) is closest to
 * leaving by. */
static void min_gap_axis(const double *px, const double *py, int np, const double *qx,
                         const double *qy, int nq, double *mx, double *my) {
  double best = INFINITY;
  *mx = 1;
  *my = 0;
  for (int e = 0; e < np; e++) {
    int e1 = e + 1 == np ? 0 : e + 1;
    double ex = px[e1] - px[e], ey = py[e1] - py[e];
    double len = sqrt(ex * ex + ey * ey);
    if (!(len > 0)) continue;
    double ux = ey / len, uy = -ex / len; /* outward for a ccw polygon */
    double far = -INFINITY;
    for (int v = 0; v < nq; v++) {
      double d = ux * (qx[v] - px[e]) + uy * (qy[v] - py[e]);
      if (d > far) far = d;
    }
    double gap = -far; /* >= 0 when Q is inside this edge line */
    if (gap < best) {
      best = gap;
      *mx = ux;
      *my = uy;
    }
  }
}

/* One pair in local coordinates (origin ox, oy added back on output). */
static void narrow_pair(const double *xi, const double *yi, int ni, const double *xj,
                        const double *yj, int nj, double ox, double oy, dx_overlap *out,
                        size_t k) {
  clip_poly bufa, bufb;
  clip_poly *cur = &bufa, *nxt = &bufb;
  cur->n = ni;
  for (int v = 0; v < ni; v++) {
    cur->x[v] = xi[v];
    cur->y[v] = yi[v];
    cur->lab[v] = ON_I;
  }
  for (int e = 0; e < nj && cur->n > 0; e++) {
    int e1 = e + 1 == nj ? 0 : e + 1;
    clip_by(cur, xj[e], yj[e], xj[e1] - xj[e], yj[e1] - yj[e], nxt);
    clip_poly *t = cur;
    cur = nxt;
    nxt = t;
  }
  int m = cur->n;
  if (m < 3) {
    write_zero(out, k);
    return;
  }

  /* area and centroid relative to the first clip vertex */
  double area, cx, cy;
  if (!fan_area_centroid(cur->x, cur->y, m, &area, &cx, &cy)) {
    write_zero(out, k);
    return;
  }

  /* drop zero-length edges: vertex v goes if it coincides with v + 1 (the
   * copy at v + 1 keeps the label of the edge that really leaves there) */
  double px[CLIP_CAP], py[CLIP_CAP];
  unsigned char lab[CLIP_CAP];
  int np = 0;
  for (int v = 0; v < m; v++) {
    int v1 = v + 1 == m ? 0 : v + 1;
    if (cur->x[v] == cur->x[v1] && cur->y[v] == cur->y[v1]) continue;
    px[np] = cur->x[v];
    py[np] = cur->y[v];
    lab[np] = cur->lab[v];
    np++;
  }

  /* the switches of the boundary between i and j */
  int nsw = 0, ia = -1, ib = -1;
  for (int v = 0; v < np; v++) {
    unsigned char prev = lab[v == 0 ? np - 1 : v - 1];
    if (prev != lab[v]) {
      nsw++;
      if (prev == ON_I) ia = v;
      else ib = v;
    }
  }

  double ax = 0, ay = 0, bx = 0, by = 0, L = 0, nx = 0, ny = 0;
  if (nsw == 2) {
    ax = px[ia];
    ay = py[ia];
    bx = px[ib];
    by = py[ib];
    double dx = bx - ax, dy = by - ay;
    L = sqrt(dx * dx + dy * dy);
    if (L > 0) {
      nx = -dy / L;
      ny = dx / L;
    }
  } else if (nsw > 2) {
    /* g = n L of the two-crossing case: i's outward normals over its parts
     * inside j (the exact area gradient direction) */
    double gx = 0, gy = 0;
    for (int v = 0; v < np; v++) {
      if (lab[v] != ON_I) continue;
      int v1 = v + 1 == np ? 0 : v + 1;
      gx += py[v1] - py[v];
      gy -= px[v1] - px[v];
    }
    /* the chord: the two switch points farthest apart (first pair found on
     * a tie), as ../shared/bench/make_pairs.py defines it */
    double best = 0;
    for (int v = 0; v < np; v++) {
      if (lab[v == 0 ? np - 1 : v - 1] == lab[v]) continue;
      for (int w = v + 1; w < np; w++) {
        if (lab[w - 1] == lab[w]) continue;
        double dx = px[w] - px[v], dy = py[w] - py[v];
        double d2 = dx * dx + dy * dy;
        if (d2 > best) {
          best = d2;
          ax = px[v];
          ay = py[v];
          bx = px[w];
          by = py[w];
        }
      }
    }
    double dx = bx - ax, dy = by - ay;
    L = sqrt(best);
    if (L > 0) {
      nx = -dy / L;
      ny = dx / L;
      double orient = nx * gx + ny * gy;
      if (orient == 0) { /* symmetric: fall back on the centroid difference */
        orient = 0;
        for (int v = 0; v < nj; v++) orient += (nx * xj[v] + ny * yj[v]) / nj;
        for (int v = 0; v < ni; v++) orient -= (nx * xi[v] + ny * yi[v]) / ni;
      }
      if (orient < 0) { /* swap a and b */
        double t;
        t = ax, ax = bx, bx = t;
        t = ay, ay = by, by = t;
        nx = -nx;
        ny = -ny;
      }
    }
  }

  if (!(L > 0)) {
    /* containment or nothing usable above: minimum-gap axis */
    int all_j = 1;
    for (int v = 0; v < np; v++) all_j &= lab[v] == ON_J;
    if (nsw == 0 && all_j) { /* j inside i */
      min_gap_axis(xi, yi, ni, xj, yj, nj, &nx, &ny);
    } else if (nsw == 0) { /* i inside j */
      min_gap_axis(xj, yj, nj, xi, yi, ni, &nx, &ny);
      nx = -nx;
      ny = -ny;
    } else { /* degenerate switches: centroid difference of the vertices */
      double gx = 0, gy = 0;
      for (int v = 0; v < nj; v++) {
        gx += xj[v] / nj;
        gy += yj[v] / nj;
      }
      for (int v = 0; v < ni; v++) {
        gx -= xi[v] / ni;
        gy -= yi[v] / ni;
      }
      double g = sqrt(gx * gx + gy * gy);
      if (g > 0) {
        nx = gx / g;
        ny = gy / g;
      } else {
        nx = 1;
        ny = 0;
      }
    }
    double tx = ny, ty = -nx;
    double tc = tx * cx + ty * cy;
    double tmin = INFINITY, tmax = -INFINITY;
    for (int v = 0; v < m; v++) {
      double s = tx * cur->x[v] + ty * cur->y[v];
      tmin = s < tmin ? s : tmin;
      tmax = s > tmax ? s : tmax;
    }
    ax = cx + (tmin - tc) * tx;
    ay = cy + (tmin - tc) * ty;
    bx = cx + (tmax - tc) * tx;
    by = cy + (tmax - tc) * ty;
    L = tmax - tmin;
    if (!(L > 0)) {
      write_zero(out, k);
      return;
    }
  }

  write_overlap(out, k, ox, oy, area, cx, cy, ax, ay, bx, by, L, nx, ny);
}

void dx_narrow_ref(const dx_polys *polys, const int32_t *pi, const int32_t *pj, size_t n,
                   dx_overlap *out) {
  double xi[DX_MAX_VERTS], yi[DX_MAX_VERTS], xj[DX_MAX_VERTS], yj[DX_MAX_VERTS];
  for (size_t k = 0; k < n; k++) {
    int32_t bi = polys->begin[pi[k]], ni = polys->count[pi[k]];
    int32_t bj = polys->begin[pj[k]], nj = polys->count[pj[k]];
    assert(ni >= 3 && ni <= DX_MAX_VERTS && nj >= 3 && nj <= DX_MAX_VERTS);
    double ox = polys->x[bi], oy = polys->y[bi];
    for (int v = 0; v < ni; v++) {
      xi[v] = polys->x[bi + v] - ox;
      yi[v] = polys->y[bi + v] - oy;
    }
    for (int v = 0; v < nj; v++) {
      xj[v] = polys->x[bj + v] - ox;
      yj[v] = polys->y[bj + v] - oy;
    }
    narrow_pair(xi, yi, ni, xj, yj, nj, ox, oy, out, k);
  }
}
