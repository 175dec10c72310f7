/* The Brazilian test of the paper (section 3.2.2, Table 2) on a regular
 * polygon disc.
 *
 * Load application: the polygon has an edge centred at the top and at the
 * bottom; a uniform pressure on those two edges carries the diametral load
 * P (N), a flattened-platen Brazilian test (loaded arc 2 pi / sides, 22.5 deg
 * for 16 sides).  The body is free: the load is balanced, inertia relief
 * only removes round-off, three minimal constraints hold it.
 *
 * Procedure (linear elasticity, so every state is a multiple of the unit
 * load solution): P_init = the load at which Hoek-Brown is first met at an
 * integration point; a crack of the flaw length opt.init_length (5 mm by
 * default; one element when 0) starts there, normal to the largest tension.
 * Then repeatedly: K at unit load, P_needed = K_IC / max K_eq;
 * P = max(P, P_needed); tips with K_eq P >= K_IC grow by one increment.  A
 * tip that enters the strip under a platen (within max(2h, R/10) of a loaded
 * edge) is run to the boundary along the mean direction of its last R/4:
 * the biaxial compression there would arrest a LEFM tip, but the disc is
 * split.  The disc splits when the crack reaches the boundary at both ends.
 * P_max is the largest P on the way; P_unstable the peak of P_needed up to
 * its minimum (from the peak on the crack runs under a falling load);
 * P_fail is one of them (p->failure, default P_unstable). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"
#include "engine/xfem/xfem.h"

void dx_xfem_brazilian_default(dx_xfem_brazilian *p) {
  p->D = 0.05;
  p->t = 0.025;
  p->sides = 16;
  p->mat = (dx_xfem_material){.E = 51e9, .nu = 0.2, .K_IC = 0.85e6, .sigma_ci = 170.3e6,
                              .m_i = 29, .thickness = 0.025, .plane_strain = false};
  dx_xfem_options_default(&p->opt);
  p->opt.h = p->D / 25;
  p->opt.init_length = DX_XFEM_BRAZILIAN_FLAW;
  p->max_steps = 200;
  p->failure = DX_XFEM_FAIL_UNSTABLE;
}

void dx_xfem_brazilian_result_free(dx_xfem_brazilian_result *r) {
  if (!r) return;
  free(r->path_x);
  free(r->path_y);
  free(r->hist_P);
  free(r->hist_len);
  r->path_x = r->path_y = r->hist_P = r->hist_len = NULL;
  r->nhist = 0;
  r->npath = 0;
}

dx_status dx_xfem_brazilian_run(dx_xfem_worker *w, const dx_xfem_brazilian *p,
                                dx_xfem_brazilian_result *r, dx_error *err) {
  memset(r, 0, sizeof *r);
  if (p->sides < 4 || p->sides > 256 || p->sides % 2)
    return dx_error_set(err, DX_ERR_SCENE, "brazilian: sides must be even in [4, 256], got %d", p->sides);
  if (p->failure != DX_XFEM_FAIL_UNSTABLE && p->failure != DX_XFEM_FAIL_MAX)
    return dx_error_set(err, DX_ERR_SCENE, "brazilian: failure must be DX_XFEM_FAIL_UNSTABLE or _MAX, got %d", p->failure);
  if (!(p->D > 0) || !(p->t > 0))
    return dx_error_set(err, DX_ERR_SCENE, "brazilian: D and t must be > 0, got %g, %g", p->D, p->t);
  int n = p->sides;
  double R = p->D / 2, px[256], py[256];
  for (int k = 0; k < n; k++) {
    double a = 2 * M_PI * (k + 0.5) / n;
    px[k] = R * cos(a);
    py[k] = R * sin(a);
  }
  dx_xfem_material mat = p->mat;
  mat.thickness = p->t;
  dx_xfem_body *b = NULL;
  DX_CHECK(dx_xfem_body_create(px, py, n, &mat, &p->opt, &b, err));
  dx_status st = DX_OK;
  dx_xfem_tip tips[8];
  /* top edge: vertices n/4 - 1 .. n/4 (centred at 90 deg); bottom: 3n/4 - 1 .. 3n/4 */
  int t0 = n / 4 - 1, t1 = n / 4, b0 = 3 * n / 4 - 1, b1 = 3 * n / 4;
  double L = hypot(px[t1] - px[t0], py[t1] - py[t0]);
  double pr = 1.0 / (L * p->t); /* pressure of a unit load, Pa per N */
  DX_GOTO(dx_xfem_body_traction(b, px[t0], py[t0], px[t1], py[t1], 0, -pr, err), done);
  DX_GOTO(dx_xfem_body_traction(b, px[b0], py[b0], px[b1], py[b1], 0, pr, err), done);
  dx_xfem_body_free(b, -1, -1);
  DX_GOTO(dx_xfem_solve(w, b, err), done);
  dx_xfem_hb_point hp;
  /* the strips under the platens are confined (biaxial compression) and
   * carry the contact-edge concentration: initiation is looked for outside
   * one element of them */
  DX_GOTO(dx_xfem_hb_worst(b, p->opt.h, &hp, err), done);
  if (!(hp.ratio > 0)) {
    st = dx_error_set(err, DX_ERR_NUMERIC, "brazilian: no stressed integration point");
    goto done;
  }
  r->P_init = 1 / hp.ratio;
  r->init_x = hp.x;
  r->init_y = hp.y;
  DX_GOTO(dx_xfem_initiate(b, &hp, err), done);
  r->crack0 = p->opt.init_length > 0 ? p->opt.init_length : p->opt.h;
  double P = r->P_init;
  for (int step = 0; step < p->max_steps; step++) {
    DX_GOTO(dx_xfem_solve(w, b, err), done);
    int nt = dx_xfem_sif(b, tips, 8);
    if (nt == 0) break;
    double kmax = 0;
    for (int i = 0; i < nt; i++) kmax = fmax(kmax, tips[i].K_eq);
    if (!(kmax > 0)) {
      st = dx_error_set(err, DX_ERR_NUMERIC, "brazilian: crack closed (K_eq <= 0) at step %d", step);
      goto done;
    }
    double Pn = mat.K_IC / kmax;
    {
      double *gp = realloc(r->hist_P, sizeof(double) * (size_t)(r->nhist + 1));
      if (gp) r->hist_P = gp;
      double *gl = realloc(r->hist_len, sizeof(double) * (size_t)(r->nhist + 1));
      if (gl) r->hist_len = gl;
      if (!gp || !gl) {
        st = dx_error_set(err, DX_ERR_NOMEM, "brazilian: out of memory");
        goto done;
      }
      const dx_xfem_crack *k0 = &b->cracks[0];
      r->hist_P[r->nhist] = Pn;
      r->hist_len[r->nhist++] = fabs(k0->y[k0->n - 1] - k0->y[0]) / p->D;
    }
    if (Pn > P) P = Pn;
    int grown;
    DX_GOTO(dx_xfem_grow(b, tips, nt, P * (1 + 1e-12), &grown, err), done);
    r->steps++;
    /* a tip that enters the crushed strip under a platen (within
     * max(2h, R/10) of a loaded edge) is taken to the boundary: the
     * compression there arrests a LEFM tip, but the disc has split */
    double ylim = R * cos(M_PI / n) - fmax(2 * p->opt.h, 0.1 * R);
    for (int c = 0; c < b->ncrack; c++)
      for (int end = 0; end < 2; end++) {
        dx_xfem_crack *k = &b->cracks[c];
        int a = end ? k->n - 1 : 0;
        if (!k->tip[end] || fabs(k->y[a]) < ylim) continue;
        /* along the mean direction of the last R/4 of the path, not the
         * last segment: a path that zigzags by one element about its line
         * would otherwise be sent off at the angle of its last kink */
        int st = end ? -1 : 1, j = a;
        while (j + st >= 0 && j + st < k->n && hypot(k->x[j] - k->x[a], k->y[j] - k->y[a]) < 0.25 * R)
          j += st;
        double dxm = k->x[a] - k->x[j], dym = k->y[a] - k->y[j], lm = hypot(dxm, dym);
        if (!(lm > 0)) continue;
        dxm /= lm;
        dym /= lm;
        double te = dx_xfem_poly_exit(b, k->x[a], k->y[a], k->x[a] + 2 * R * dxm, k->y[a] + 2 * R * dym);
        if (te > 1) continue;
        k->x[a] += te * 2 * R * dxm;
        k->y[a] += te * 2 * R * dym;
        k->tip[end] = false;
        b->enr_valid = false;
      }
    bool through = true;
    for (int c = 0; c < b->ncrack; c++)
      if (b->cracks[c].tip[0] || b->cracks[c].tip[1]) through = false;
    if (through) {
      r->split = true;
      break;
    }
  }
  r->P_max = P;
  {
    /* failure = the peak before the minimum of the needed load: from there
     * on the crack runs under a falling load (unstable) until the platens
     * confine its tips; P_init when the initiated crack grows at once */
    int kmin = 0;
    for (int i = 1; i < r->nhist; i++)
      if (r->hist_P[i] < r->hist_P[kmin]) kmin = i;
    double pf = r->P_init;
    for (int i = 0; i <= kmin && i < r->nhist; i++) pf = fmax(pf, r->hist_P[i]);
    r->P_unstable = pf;
  }
  r->P_fail = p->failure == DX_XFEM_FAIL_MAX ? r->P_max : r->P_unstable;
  r->sigma_t = 2 * r->P_fail / (M_PI * p->D * p->t);
  r->ndof = b->ndof;
  r->ne = b->mesh->ne;
  const dx_xfem_crack *k = &b->cracks[0];
  r->path_x = malloc(sizeof(double) * (size_t)k->n);
  r->path_y = malloc(sizeof(double) * (size_t)k->n);
  if (!r->path_x || !r->path_y) {
    st = dx_error_set(err, DX_ERR_NOMEM, "brazilian: out of memory");
    goto done;
  }
  r->npath = k->n;
  for (int i = 0; i < k->n; i++) {
    r->path_x[i] = k->x[i];
    r->path_y[i] = k->y[i];
    r->max_offset = fmax(r->max_offset, fabs(k->x[i]) / R);
  }
done:
  dx_xfem_body_destroy(b);
  if (st != DX_OK) dx_xfem_brazilian_result_free(r);
  return st;
}
