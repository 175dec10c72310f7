/* Breakage, job 2 of 4: contact loads (breakage.h, dx_breakage_lump and
 * dx_breakage_set_loads): each contact force on a particle spread over the
 * part of its boundary inside the neighbour, as point loads on the
 * particle's XFEM body, in its body frame. */
#include <math.h>

#include "engine/breakage/breakage.h"
#include "engine/breakage/breakage_internal.h"
#include "engine/dem/contacts.h"

/* True when (x, y) lies within r of a crack segment; (nx, ny) gets the
 * segment's unit normal. */
static bool near_crack(const dx_xfem_body *b, double x, double y, double r, double *nx,
                       double *ny) {
  for (int c = 0; c < b->ncrack; c++) {
    const dx_xfem_crack *k = &b->cracks[c];
    for (int q = 0; q + 1 < k->n; q++) {
      double ex = k->x[q + 1] - k->x[q], ey = k->y[q + 1] - k->y[q], l = hypot(ex, ey);
      if (!(l > 0) || seg_dist(x, y, k->x[q], k->y[q], k->x[q + 1], k->y[q + 1]) >= r) continue;
      *nx = -ey / l, *ny = ex / l;
      return true;
    }
  }
  return false;
}

/* ---- contact loads on the particle's boundary ------------------------------
 *
 * A contact's force acts at the overlap centroid, which lies inside both
 * particles (deep inside when the overlap is deep).  Applied there as a point
 * load it is Kelvin's interior load: tension of order F/(2 pi r) behind it,
 * above the Hoek-Brown tensile cut-off of Table 3 at the forces of a 2 MPa
 * assembly.  The physical load is a pressure on the particle's surface where
 * the neighbour presses it, so the force is spread over the part of the
 * particle's boundary that lies inside the neighbour: point loads at the
 * midpoints of pieces of at most h of that boundary (a uniform pressure,
 * lumped), all parallel to the contact force, with weights tilted so that
 * their resultant and moment about the centroid equal those of the force at
 * the overlap centroid (dx_breakage_lump). */

/* Pose (x, y, theta) of particle k from its world vertices: the frame in
 * which the contact points and forces of the last narrow phase were found
 * (the stage runs after integration, before the next vertex transform). */
static void world_pose(const dx_world *w, int32_t k, double *x0, double *y0, double *th) {
  int32_t vb = w->p.vert_begin[k], n = w->p.vert_count[k];
  const double *lx = w->v.lx + vb, *ly = w->v.ly + vb, *wx = w->v.wx + vb, *wy = w->v.wy + vb;
  double lmx = 0, lmy = 0, wmx = 0, wmy = 0;
  for (int q = 0; q < n; q++) lmx += lx[q], lmy += ly[q], wmx += wx[q], wmy += wy[q];
  lmx /= n, lmy /= n, wmx /= n, wmy /= n;
  double sc = 0, ss = 0; /* sum of dot and cross of (l - lm) and (w - wm) */
  for (int q = 0; q < n; q++) {
    double ax = lx[q] - lmx, ay = ly[q] - lmy, bx = wx[q] - wmx, by = wy[q] - wmy;
    sc += ax * bx + ay * by;
    ss += ax * by - ay * bx;
  }
  *th = atan2(ss, sc);
  double cs = cos(*th), sn = sin(*th);
  *x0 = wmx - (cs * lmx - sn * lmy);
  *y0 = wmy - (sn * lmx + cs * lmy);
}

/* Pieces of the boundary of the convex ccw polygon (px, py, n) inside the
 * convex ccw polygon (qx, qy, m) (Cyrus-Beck clipping of each edge): piece
 * r runs from (ax[r], ay[r]) to (bx[r], by[r]).  Returns the count. */
static int boundary_inside(const double *px, const double *py, int n, const double *qx,
                           const double *qy, int m, double *ax, double *ay, double *bx,
                           double *by) {
  int np = 0;
  for (int e = 0; e < n; e++) {
    double x0 = px[e], y0 = py[e], x1 = px[(e + 1) % n], y1 = py[(e + 1) % n];
    double t0 = 0, t1 = 1;
    for (int f = 0; f < m && t0 < t1; f++) {
      double ex = qx[(f + 1) % m] - qx[f], ey = qy[(f + 1) % m] - qy[f];
      /* inside: cross(e, p - q_f) >= 0, linear in t along the edge */
      double s0 = ex * (y0 - qy[f]) - ey * (x0 - qx[f]);
      double s1 = ex * (y1 - qy[f]) - ey * (x1 - qx[f]);
      if (s0 < 0 && s1 < 0) t1 = -1;
      else if (s0 < 0) t0 = fmax(t0, s0 / (s0 - s1));
      else if (s1 < 0) t1 = fmin(t1, s0 / (s0 - s1));
    }
    if (!(t1 > t0)) continue;
    ax[np] = x0 + t0 * (x1 - x0), ay[np] = y0 + t0 * (y1 - y0);
    bx[np] = x0 + t1 * (x1 - x0), by[np] = y0 + t1 * (y1 - y0);
    np++;
  }
  return np;
}

/* Weights w[i] >= 0, sum 1, of the points (x[i], y[i]) such that the
 * weighted mean lies on the line through c along the unit vector u:
 * sum w s = 0 with s the signed offset cross(u, x - c).  The base weights
 * w0 (a uniform pressure) are tilted exponentially, w0 exp(beta s), beta
 * found by Newton on the monotone mean offset, then the last rounding is
 * removed by an exact linear correction.  False when the points do not
 * straddle the line (no such weights). */
static bool tilt_weights(const double *x, const double *y, const double *w0, int n, double cx,
                         double cy, double ux, double uy, double *w) {
  double s[DX_BREAK_MAX_LUMP], smin = INFINITY, smax = -INFINITY;
  for (int i = 0; i < n; i++) {
    s[i] = ux * (y[i] - cy) - uy * (x[i] - cx);
    smin = fmin(smin, s[i]), smax = fmax(smax, s[i]);
  }
  double scale = fmax(smax, -smin);
  if (!(smin < 0 && smax > 0) || !(scale > 0)) return false;
  for (int i = 0; i < n; i++) s[i] /= scale;
  /* mean offset g(beta) = <s>, g' = <s^2> - <s>^2 >= 0 under the tilted weights */
  double beta = 0, lo = -600, hi = 600; /* |s| <= 1: exp stays finite */
  for (int it = 0; it < 100; it++) {
    double sw = 0, sws = 0, swss = 0;
    for (int i = 0; i < n; i++) {
      double e = w0[i] * exp(beta * s[i]);
      sw += e, sws += e * s[i], swss += e * s[i] * s[i];
    }
    double g = sws / sw, v = swss / sw - g * g;
    if (g > 0) hi = beta;
    else lo = beta;
    if (fabs(g) < 1e-15) break;
    double nb = v > 0 ? beta - g / v : 0.5 * (lo + hi);
    beta = (nb > lo && nb < hi) ? nb : 0.5 * (lo + hi);
  }
  double sw = 0;
  for (int i = 0; i < n; i++) sw += (w[i] = w0[i] * exp(beta * s[i]));
  for (int i = 0; i < n; i++) w[i] /= sw;
  /* exact correction: w (1 + a (s - g)) keeps the sum and zeroes the mean */
  double g = 0, v = 0;
  for (int i = 0; i < n; i++) g += w[i] * s[i];
  for (int i = 0; i < n; i++) v += w[i] * (s[i] - g) * (s[i] - g);
  if (v > 0) {
    double a = -g / v;
    for (int i = 0; i < n; i++) w[i] *= 1 + a * (s[i] - g);
  }
  for (int i = 0; i < n; i++)
    if (!(w[i] >= 0)) return false;
  return true;
}

int dx_breakage_lump(const double *px, const double *py, int n, const double *qx,
                     const double *qy, int m, double cx, double cy, double fx, double fy,
                     double h, double *lx, double *ly, double *lw) {
  double ax[DX_MAX_VERTS], ay[DX_MAX_VERTS], bx[DX_MAX_VERTS], by[DX_MAX_VERTS];
  int np = boundary_inside(px, py, n, qx, qy, m, ax, ay, bx, by);
  double f = hypot(fx, fy);
  if (!(f > 0)) return 0;
  double ux = fx / f, uy = fy / f;
  int nl = 0;
  double w0[DX_BREAK_MAX_LUMP];
  double total = 0;
  for (int r = 0; r < np; r++) total += hypot(bx[r] - ax[r], by[r] - ay[r]);
  /* pieces of at most h (a point load on a boundary edge goes to that
   * edge's two nodes, so finer pieces add cost, not resolution), at least
   * two per contact; at most DX_BREAK_MAX_LUMP points in all (a long
   * contact gets longer pieces) */
  double piece = fmax(h, total / (DX_BREAK_MAX_LUMP - np));
  for (int r = 0; r < np && total > 0; r++) {
    double len = hypot(bx[r] - ax[r], by[r] - ay[r]);
    int ns = (int)ceil(len / piece);
    if (np == 1 && ns < 2) ns = 2;
    if (ns < 1) ns = 1;
    for (int q = 0; q < ns && nl < DX_BREAK_MAX_LUMP; q++) {
      double t = (q + 0.5) / ns;
      lx[nl] = ax[r] + t * (bx[r] - ax[r]);
      ly[nl] = ay[r] + t * (by[r] - ay[r]);
      w0[nl++] = len / ns;
    }
  }
  if (nl >= 2 && tilt_weights(lx, ly, w0, nl, cx, cy, ux, uy, lw)) return nl;
  /* no boundary inside the neighbour (it lies inside this particle, or
   * rounding), or the line of action misses it: one point where the line
   * of action leaves the particle on the neighbour's side (-u: the force
   * on this particle points away from the neighbour) */
  double best = INFINITY, hx = 0, hy = 0, tol = 1e-9 * (fabs(px[0] - cx) + fabs(py[0] - cy));
  int hit = -1;
  for (int e = 0; e < n; e++) {
    /* c - t u = p_e + s e_e: t = -cross(r, e)/cross(u, e), s = cross(r, u)/cross(u, e),
     * r = p_e - c; the smallest t >= 0 is where the ray leaves P (c inside) */
    double ex = px[(e + 1) % n] - px[e], ey = py[(e + 1) % n] - py[e];
    double rx = px[e] - cx, ry = py[e] - cy, den = ux * ey - uy * ex;
    if (fabs(den) < 1e-300) continue;
    double t = -(rx * ey - ry * ex) / den, sp = (rx * uy - ry * ux) / den;
    if (sp < -1e-12 || sp > 1 + 1e-12 || t < -tol || t >= best) continue;
    best = t, hit = e;
    sp = fmin(1, fmax(0, sp));
    hx = px[e] + sp * ex, hy = py[e] + sp * ey;
  }
  if (hit < 0) return 0;
  lx[0] = hx, ly[0] = hy, lw[0] = 1;
  return 1;
}

/* Sets the body's loads from particle k's contacts: each contact's force
 * (on k) lumped onto k's boundary inside the neighbour (dx_breakage_lump),
 * in k's body frame at the pose of the narrow phase that found it.  A load
 * point on a crack (within h/20) is shared by both faces: half to each side
 * along the boundary (one point on the crack line would load one face only,
 * as the Heaviside sign there is arbitrary, and open the crack in shear). */
dx_status dx_breakage_set_loads(const dx_world *w, int32_t k, dx_xfem_body *b, int *nloads,
                                dx_error *err) {
  const dx_particles *p = &w->p;
  const dx_contacts *c = &w->c;
  double x0, y0, th;
  world_pose(w, k, &x0, &y0, &th);
  double cs = cos(th), sn = sin(th), size = 2 * p->radius[k];
  dx_xfem_body_clear_forces(b);
  *nloads = 0;
  double qx[DX_MAX_VERTS], qy[DX_MAX_VERTS];
  double lx[DX_BREAK_MAX_LUMP], ly[DX_BREAK_MAX_LUMP], lw[DX_BREAK_MAX_LUMP];
  for (int32_t q = w->inc_off[k]; q < w->inc_off[k + 1]; q++) {
    int32_t m = w->inc_idx[q], o = c->i[m] == k ? c->j[m] : c->i[m];
    if (!(c->area[m] > 0)) continue;
    double sgn = c->j[m] == k ? 1.0 : -1.0;
    double fx = sgn * dx_contact_fx(c, (size_t)m), fy = sgn * dx_contact_fy(c, (size_t)m);
    double dx = c->px[m] - x0, dy = c->py[m] - y0;
    double bcx = cs * dx + sn * dy, bcy = -sn * dx + cs * dy;
    double lfx = cs * fx + sn * fy, lfy = -sn * fx + cs * fy;
    int32_t ob = p->vert_begin[o], on = p->vert_count[o];
    for (int v = 0; v < on; v++) {
      double ex = w->v.wx[ob + v] - x0, ey = w->v.wy[ob + v] - y0;
      qx[v] = cs * ex + sn * ey, qy[v] = -sn * ex + cs * ey;
    }
    int nl = dx_breakage_lump(b->px, b->py, b->npoly, qx, qy, on, bcx, bcy, lfx, lfy, b->opt.h,
                              lx, ly, lw);
    if (nl == 0) continue; /* zero force */
    for (int i = 0; i < nl; i++) {
      double nx, ny, off = 0.05 * b->opt.h;
      double px_ = lx[i], py_ = ly[i];
      if (near_crack(b, px_, py_, off, &nx, &ny)) {
        /* the boundary tangent at the point: the polygon edge it lies on */
        double tx = 0, ty = 0, bestd = INFINITY;
        for (int e = 0; e < b->npoly; e++) {
          int e1 = (e + 1) % b->npoly;
          double d = seg_dist(px_, py_, b->px[e], b->py[e], b->px[e1], b->py[e1]);
          if (d < bestd) {
            double l = hypot(b->px[e1] - b->px[e], b->py[e1] - b->py[e]);
            bestd = d, tx = (b->px[e1] - b->px[e]) / l, ty = (b->py[e1] - b->py[e]) / l;
          }
        }
        double tn = fmax(fabs(tx * nx + ty * ny), 0.1), del = off / tn;
        for (int side = -1; side <= 1; side += 2) {
          double sx = px_ + side * del * tx, sy = py_ + side * del * ty;
          if (dx_xfem_poly_dist(b, sx, sy) > 1e-7 * size) sx = px_, sy = py_;
          DX_CHECK(dx_xfem_body_point_load(b, sx, sy, 0.5 * lw[i] * lfx, 0.5 * lw[i] * lfy, err));
        }
      } else {
        DX_CHECK(dx_xfem_body_point_load(b, px_, py_, lw[i] * lfx, lw[i] * lfy, err));
      }
    }
    (*nloads)++;
  }
  return DX_OK;
}
