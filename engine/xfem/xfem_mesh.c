/* XFEM meshes: the centroid fan of a convex polygon, tensor-product grids,
 * point location. */
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/xfem/xfem.h"

static dx_xfem_mesh *mesh_alloc(int nn, int ne) {
  dx_xfem_mesh *m = calloc(1, sizeof *m);
  if (!m) return NULL;
  m->nn = nn;
  m->ne = ne;
  m->x = malloc(sizeof(double) * (size_t)nn);
  m->y = malloc(sizeof(double) * (size_t)nn);
  m->tri = malloc(sizeof(int) * 3 * (size_t)ne);
  m->area = malloc(sizeof(double) * (size_t)ne);
  m->n2e_ptr = calloc((size_t)nn + 1, sizeof(int));
  m->n2e = malloc(sizeof(int) * 3 * (size_t)ne);
  if (!m->x || !m->y || !m->tri || !m->area || !m->n2e_ptr || !m->n2e) {
    dx_xfem_mesh_destroy(m);
    return NULL;
  }
  return m;
}

void dx_xfem_mesh_destroy(dx_xfem_mesh *m) {
  if (!m) return;
  free(m->x);
  free(m->y);
  free(m->tri);
  free(m->area);
  free(m->n2e_ptr);
  free(m->n2e);
  free(m->gptr);
  free(m->gidx);
  free(m);
}

/* ---- point-location bins ----------------------------------------------------
 *
 * dx_xfem_mesh_locate scans the elements in index order and keeps the first
 * that holds the point (or the least outside one); every element whose
 * padded bounding box misses the point is skipped by a box test.  The bins
 * list, per cell, the elements whose padded box meets the cell, in index
 * order, so scanning a cell's list visits exactly the elements that pass the
 * box test, in the same order: the same answer, bit for bit, at a few
 * elements per point instead of all (a load vector locates every contact
 * point of a particle; a flaw samples its line at up to 512 points).  The
 * cell of a coordinate is floor((x - x0) s), monotone in x, so a point
 * inside an element's padded box falls in a cell between that box's first
 * and last cell. */

static void bbox_padded(const dx_xfem_mesh *m, int e, double tol, double b[4]) {
  const int *t = m->tri + 3 * e;
  double x0 = m->x[t[0]], y0 = m->y[t[0]], x1 = m->x[t[1]], y1 = m->y[t[1]];
  double x2 = m->x[t[2]], y2 = m->y[t[2]];
  /* plain comparisons: fmin/fmax are library calls at -O2 (NaN rules) and
   * this is in every particle check's load vector */
#define MIN3(a, b, c) ((a) < (b) ? ((a) < (c) ? (a) : (c)) : ((b) < (c) ? (b) : (c)))
#define MAX3(a, b, c) ((a) > (b) ? ((a) > (c) ? (a) : (c)) : ((b) > (c) ? (b) : (c)))
  double minx = MIN3(x0, x1, x2), maxx = MAX3(x0, x1, x2);
  double miny = MIN3(y0, y1, y2), maxy = MAX3(y0, y1, y2);
#undef MIN3
#undef MAX3
  double pad = tol * (maxx - minx + maxy - miny);
  b[0] = minx - pad, b[1] = maxx + pad, b[2] = miny - pad, b[3] = maxy + pad;
}

static int cell_of(double v, double v0, double s, int n) {
  double c = floor((v - v0) * s);
  return c < 0 ? 0 : (c >= n ? n - 1 : (int)c);
}

static void index_free(dx_xfem_mesh *m) {
  free(m->gptr);
  free(m->gidx);
  m->gptr = m->gidx = NULL;
  m->gnx = m->gny = 0;
}

/* Builds the bins (out of memory: none, the full scan still answers). */
static void index_build(dx_xfem_mesh *m) {
  index_free(m);
  if (m->ne < 16) return; /* a handful of elements: the scan is as fast */
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY}, b[4];
  for (int e = 0; e < m->ne; e++) {
    bbox_padded(m, e, DX_XFEM_LOCATE_TOL, b);
    lo[0] = fmin(lo[0], b[0]), hi[0] = fmax(hi[0], b[1]);
    lo[1] = fmin(lo[1], b[2]), hi[1] = fmax(hi[1], b[3]);
  }
  double wx = hi[0] - lo[0], wy = hi[1] - lo[1];
  if (!(wx > 0) || !(wy > 0)) return;
  /* about one element per cell */
  double cells = m->ne, r = wx / wy;
  int nx = (int)ceil(sqrt(cells * r)), ny = (int)ceil(sqrt(cells / r));
  nx = nx < 1 ? 1 : (nx > 1024 ? 1024 : nx);
  ny = ny < 1 ? 1 : (ny > 1024 ? 1024 : ny);
  m->gx0 = lo[0], m->gy0 = lo[1], m->gx1 = hi[0], m->gy1 = hi[1];
  m->gsx = nx / wx, m->gsy = ny / wy;
  m->gptr = calloc((size_t)nx * ny + 1, sizeof *m->gptr);
  if (!m->gptr) return;
  for (int pass = 0; pass < 2; pass++) {
    for (int e = 0; e < m->ne; e++) {
      bbox_padded(m, e, DX_XFEM_LOCATE_TOL, b);
      int i0 = cell_of(b[0], m->gx0, m->gsx, nx), i1 = cell_of(b[1], m->gx0, m->gsx, nx);
      int j0 = cell_of(b[2], m->gy0, m->gsy, ny), j1 = cell_of(b[3], m->gy0, m->gsy, ny);
      for (int j = j0; j <= j1; j++)
        for (int i = i0; i <= i1; i++) {
          int c = j * nx + i;
          if (pass == 0) m->gptr[c + 1]++;
          else m->gidx[m->gptr[c]++] = e;
        }
    }
    if (pass == 0) {
      for (int c = 0; c < nx * ny; c++) m->gptr[c + 1] += m->gptr[c];
      m->gidx = malloc(sizeof *m->gidx * (size_t)(m->gptr[nx * ny] > 0 ? m->gptr[nx * ny] : 1));
      if (!m->gidx) {
        free(m->gptr);
        m->gptr = NULL;
        return;
      }
    } else {
      /* the fill advanced each start to the next cell's: shift back */
      for (int c = nx * ny; c > 0; c--) m->gptr[c] = m->gptr[c - 1];
      m->gptr[0] = 0;
    }
  }
  m->gnx = nx, m->gny = ny;
}

/* Areas, orientation (made counter-clockwise) and node-to-element lists. */
static dx_status mesh_finish(dx_xfem_mesh *m, dx_error *err) {
  memset(m->n2e_ptr, 0, sizeof(int) * ((size_t)m->nn + 1));
  for (int e = 0; e < m->ne; e++) {
    int *t = m->tri + 3 * e;
    double a = 0.5 * ((m->x[t[1]] - m->x[t[0]]) * (m->y[t[2]] - m->y[t[0]]) -
                      (m->x[t[2]] - m->x[t[0]]) * (m->y[t[1]] - m->y[t[0]]));
    if (a < 0) {
      int s = t[1];
      t[1] = t[2];
      t[2] = s;
      a = -a;
    }
    if (!(a > 0))
      return dx_error_set(err, DX_ERR_GEOMETRY, "xfem mesh: element %d has zero area", e);
    m->area[e] = a;
    for (int k = 0; k < 3; k++) m->n2e_ptr[t[k] + 1]++;
  }
  for (int i = 0; i < m->nn; i++) m->n2e_ptr[i + 1] += m->n2e_ptr[i];
  int *fill = calloc((size_t)m->nn, sizeof(int));
  if (!fill) return dx_error_set(err, DX_ERR_NOMEM, "xfem mesh: out of memory");
  for (int e = 0; e < m->ne; e++)
    for (int k = 0; k < 3; k++) {
      int n = m->tri[3 * e + k];
      m->n2e[m->n2e_ptr[n] + fill[n]++] = e;
    }
  free(fill);
  index_build(m);
  return DX_OK;
}

dx_status dx_xfem_mesh_polygon(const double *px, const double *py, int n, double h,
                               dx_xfem_mesh **out, dx_error *err) {
  *out = NULL;
  if (n < 3) return dx_error_set(err, DX_ERR_GEOMETRY, "xfem mesh: polygon has %d vertices", n);
  if (!(h > 0) || !isfinite(h))
    return dx_error_set(err, DX_ERR_SCENE, "xfem mesh: element size h must be > 0, got %g", h);
  /* area centroid */
  double A = 0, cx = 0, cy = 0;
  for (int k = 0; k < n; k++) {
    int l = (k + 1) % n;
    double cr = px[k] * py[l] - px[l] * py[k];
    A += cr;
    cx += (px[k] + px[l]) * cr;
    cy += (py[k] + py[l]) * cr;
  }
  A *= 0.5;
  if (!(A > 0))
    return dx_error_set(err, DX_ERR_GEOMETRY,
                        "xfem mesh: polygon area %g is not positive (must be counter-clockwise)", A);
  cx /= 6 * A;
  cy /= 6 * A;
  for (int k = 0; k < n; k++) {
    int l = (k + 1) % n, j = (k + 2) % n;
    double cr = (px[l] - px[k]) * (py[j] - py[l]) - (py[l] - py[k]) * (px[j] - px[l]);
    if (cr < -1e-12 * A)
      return dx_error_set(err, DX_ERR_GEOMETRY, "xfem mesh: polygon is not convex at vertex %d", l);
  }
  /* one subdivision count for all fan triangles keeps the spokes conforming */
  double lmax = 0;
  for (int k = 0; k < n; k++) {
    int l = (k + 1) % n;
    lmax = fmax(lmax, hypot(px[l] - px[k], py[l] - py[k]));
    lmax = fmax(lmax, hypot(px[k] - cx, py[k] - cy));
  }
  double mm = ceil(lmax / h - 1e-9);
  if (mm < 1) mm = 1;
  if (mm > 2000)
    return dx_error_set(err, DX_ERR_SCENE, "xfem mesh: h = %g is too small for a polygon %g across",
                        h, lmax);
  int m = (int)mm;
  /* nodes: centre, m per spoke, m(m-1)/2 interior per fan triangle */
  int nint = m * (m - 1) / 2;
  int nn = 1 + n * m + n * nint, ne = n * m * m;
  dx_xfem_mesh *M = mesh_alloc(nn, ne);
  if (!M) return dx_error_set(err, DX_ERR_NOMEM, "xfem mesh: out of memory (%d elements)", ne);
  int *idx = malloc(sizeof(int) * (size_t)(m + 1) * (size_t)(m + 1));
  if (!idx) {
    dx_xfem_mesh_destroy(M);
    return dx_error_set(err, DX_ERR_NOMEM, "xfem mesh: out of memory");
  }
  M->x[0] = cx;
  M->y[0] = cy;
  for (int k = 0; k < n; k++)
    for (int l = 1; l <= m; l++) {
      double t = (double)l / m;
      M->x[1 + k * m + l - 1] = cx + t * (px[k] - cx);
      M->y[1 + k * m + l - 1] = cy + t * (py[k] - cy);
    }
  int next = 1 + n * m, e = 0;
  for (int k = 0; k < n; k++) {
    int k1 = (k + 1) % n;
    double ax = px[k] - cx, ay = py[k] - cy, bx = px[k1] - cx, by = py[k1] - cy;
    /* node (i, j) = c + i/m a + j/m b, i + j <= m */
    for (int i = 0; i <= m; i++)
      for (int j = 0; i + j <= m; j++) {
        int id;
        if (i == 0 && j == 0) id = 0;
        else if (j == 0) id = 1 + k * m + i - 1;
        else if (i == 0) id = 1 + k1 * m + j - 1;
        else {
          id = next++;
          M->x[id] = cx + (i * ax + j * bx) / m;
          M->y[id] = cy + (i * ay + j * by) / m;
        }
        idx[i * (m + 1) + j] = id;
      }
    for (int i = 0; i < m; i++)
      for (int j = 0; i + j < m; j++) {
        int *t = M->tri + 3 * e++;
        t[0] = idx[i * (m + 1) + j];
        t[1] = idx[(i + 1) * (m + 1) + j];
        t[2] = idx[i * (m + 1) + j + 1];
        if (i + j + 1 < m) {
          t = M->tri + 3 * e++;
          t[0] = idx[(i + 1) * (m + 1) + j];
          t[1] = idx[(i + 1) * (m + 1) + j + 1];
          t[2] = idx[i * (m + 1) + j + 1];
        }
      }
  }
  free(idx);
  dx_status st = mesh_finish(M, err);
  if (st != DX_OK) {
    dx_xfem_mesh_destroy(M);
    return st;
  }
  *out = M;
  return DX_OK;
}

dx_status dx_xfem_mesh_grid(const double *xs, int nxs, const double *ys, int nys,
                            dx_xfem_mesh **out, dx_error *err) {
  *out = NULL;
  if (nxs < 2 || nys < 2)
    return dx_error_set(err, DX_ERR_SCENE, "xfem grid: needs at least 2 lines each way");
  for (int i = 1; i < nxs; i++)
    if (!(xs[i] > xs[i - 1])) return dx_error_set(err, DX_ERR_SCENE, "xfem grid: x lines not increasing at %d", i);
  for (int j = 1; j < nys; j++)
    if (!(ys[j] > ys[j - 1])) return dx_error_set(err, DX_ERR_SCENE, "xfem grid: y lines not increasing at %d", j);
  int nx = nxs - 1, ny = nys - 1;
  dx_xfem_mesh *M = mesh_alloc(nxs * nys, 2 * nx * ny);
  if (!M) return dx_error_set(err, DX_ERR_NOMEM, "xfem grid: out of memory");
  for (int j = 0; j < nys; j++)
    for (int i = 0; i < nxs; i++) {
      M->x[j * nxs + i] = xs[i];
      M->y[j * nxs + i] = ys[j];
    }
  int e = 0;
  for (int j = 0; j < ny; j++)
    for (int i = 0; i < nx; i++) {
      int a = j * nxs + i, b = a + 1, c = a + nxs + 1, d = a + nxs;
      int *t = M->tri + 3 * e;
      /* alternating diagonals, mirrored about the middle lines (when the
       * counts are even) so that symmetric problems stay symmetric */
      int ii = i < (nx + 1) / 2 ? i : nx - 1 - i, jj = j < (ny + 1) / 2 ? j : ny - 1 - j;
      int flip = (ii != i) ^ (jj != j);
      if (((ii + jj) % 2 == 0) ^ flip) { /* diagonal a-c */
        t[0] = a; t[1] = b; t[2] = c; t[3] = a; t[4] = c; t[5] = d;
      } else {                /* diagonal b-d */
        t[0] = a; t[1] = b; t[2] = d; t[3] = b; t[4] = c; t[5] = d;
      }
      e += 2;
    }
  dx_status st = mesh_finish(M, err);
  if (st != DX_OK) {
    dx_xfem_mesh_destroy(M);
    return st;
  }
  *out = M;
  return DX_OK;
}

int dx_xfem_graded_lines(double a, double b, double c, double half, double h_min, double ratio,
                         double h_max, double *out, int cap) {
  /* walk from c down to a and from c up to b: h_min within `half` of c, then
   * each cell `ratio` times the previous, capped at h_max */
  double *lo = malloc(sizeof(double) * (size_t)cap);
  if (!lo) return -1;
  int nl = 0, n = 0;
  double x = c, h = h_min;
  while (x > a) {
    if (nl >= cap) { free(lo); return -1; }
    lo[nl++] = x;
    double step = (c - x < half - 1e-12 * h_min) ? h_min : (h = fmin(h * ratio, h_max));
    x = (x - step < a + 0.5 * step) ? a : x - step;
  }
  if (nl + 1 > cap) { free(lo); return -1; }
  out[n++] = a;
  for (int k = nl - 1; k >= 0; k--) out[n++] = lo[k];
  free(lo);
  x = c;
  h = h_min;
  while (x < b) {
    double step = (x - c < half - 1e-12 * h_min) ? h_min : (h = fmin(h * ratio, h_max));
    x = (x + step > b - 0.5 * step) ? b : x + step;
    if (n >= cap) return -1;
    out[n++] = x;
  }
  return n;
}

void dx_xfem_mesh_transform(dx_xfem_mesh *m, double angle, double tx, double ty) {
  double c = cos(angle), s = sin(angle);
  for (int i = 0; i < m->nn; i++) {
    double x = m->x[i], y = m->y[i];
    m->x[i] = c * x - s * y + tx;
    m->y[i] = s * x + c * y + ty;
  }
  index_build(m); /* the bins are in the old coordinates */
}

dx_status dx_xfem_mesh_copy(const dx_xfem_mesh *m, dx_xfem_mesh **out, dx_error *err) {
  dx_xfem_mesh *M = mesh_alloc(m->nn, m->ne);
  if (!M) return dx_error_set(err, DX_ERR_NOMEM, "xfem mesh copy: out of memory");
  memcpy(M->x, m->x, sizeof(double) * (size_t)m->nn);
  memcpy(M->y, m->y, sizeof(double) * (size_t)m->nn);
  memcpy(M->tri, m->tri, sizeof(int) * 3 * (size_t)m->ne);
  memcpy(M->area, m->area, sizeof(double) * (size_t)m->ne);
  memcpy(M->n2e_ptr, m->n2e_ptr, sizeof(int) * ((size_t)m->nn + 1));
  memcpy(M->n2e, m->n2e, sizeof(int) * 3 * (size_t)m->ne);
  index_build(M);
  *out = M;
  return DX_OK;
}

/* The box and barycentric test of one element (the scan's body). */
static inline bool locate_try(const dx_xfem_mesh *m, int e, double x, double y, double tol,
                              double bary[3], int *best, double *best_min) {
  double b[4];
  bbox_padded(m, e, tol, b);
  if (x < b[0] || x > b[1] || y < b[2] || y > b[3]) return false;
  const int *t = m->tri + 3 * e;
  double x0 = m->x[t[0]], y0 = m->y[t[0]], x1 = m->x[t[1]], y1 = m->y[t[1]];
  double x2 = m->x[t[2]], y2 = m->y[t[2]];
  double a2 = 2 * m->area[e];
  double l0 = ((x1 - x) * (y2 - y) - (x2 - x) * (y1 - y)) / a2;
  double l1 = ((x2 - x) * (y0 - y) - (x0 - x) * (y2 - y)) / a2;
  double l2 = 1 - l0 - l1;
  double mn = l0 < l1 ? (l0 < l2 ? l0 : l2) : (l1 < l2 ? l1 : l2);
  if (mn > *best_min) {
    *best_min = mn;
    *best = e;
    if (bary) { bary[0] = l0; bary[1] = l1; bary[2] = l2; }
  }
  return mn >= 0;
}

int dx_xfem_mesh_locate(const dx_xfem_mesh *m, double x, double y, double tol, double bary[3]) {
  int best = -1;
  double best_min = -INFINITY;
  if (m->gptr && tol == DX_XFEM_LOCATE_TOL) {
    /* outside the box of all padded element boxes every box test fails */
    if (x < m->gx0 || x > m->gx1 || y < m->gy0 || y > m->gy1) return -1;
    int c = cell_of(y, m->gy0, m->gsy, m->gny) * m->gnx + cell_of(x, m->gx0, m->gsx, m->gnx);
    for (int q = m->gptr[c]; q < m->gptr[c + 1]; q++)
      if (locate_try(m, m->gidx[q], x, y, tol, bary, &best, &best_min)) return m->gidx[q];
    return best_min >= -tol ? best : -1;
  }
  for (int e = 0; e < m->ne; e++)
    if (locate_try(m, e, x, y, tol, bary, &best, &best_min)) return e;
  return best_min >= -tol ? best : -1;
}
