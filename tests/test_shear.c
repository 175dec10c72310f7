/* The direct shear protocol end to end on the small scene
 * (scenes/direct-shear-small.json, ~200 particles): preparation to the
 * target void ratio, confinement, shearing.  Checks against independent
 * expectations: the servo holds sigma_v, the average stress from the
 * contacts equals the boundary stress (equilibrium), the sample contracts
 * then dilates, the shear stress peaks then softens, mass and count are
 * conserved, nothing is NaN.  The run is shared by the cases (one run). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <inttypes.h>
#include <unistd.h>

#include "engine/output/run_row.h"
#include "engine/protocol/protocol.h"
#include "engine/sim/checkpoint.h"
#include "engine/sim/run.h"
#include "engine/dem/world.h"
#include "fixtures.h"
#include "harness.h"

#define MAXROWS 4096

typedef struct row {
  double rld, sv_mean, tau_mean, sv_inst, h;
  double c11, c22, c12;      /* stress from contacts (Pa, compression +) */
  double b11, b22, b12;      /* stress from the wall contact forces */
  double inertial;
} row;

static struct {
  int done, failed;
  int nrows;
  row rows[MAXROWS];
  double mass0, mass1;
  size_t n0, n1;
  double e_start, target_e, tol_e, sigma_target;
  int attempts, nonfinite;
  double mu_c;               /* friction of the accepted preparation */
  double *x_start;           /* free particles' x, y at the start of shearing (2 per particle) */
  size_t nx_start;
  row confined;              /* the stresses at the end of confinement (equilibrated) */
  int64_t steps[6];
  double sv_inst_max_err;
  double tensor_inst_max;    /* worst single-step contact vs wall tensor difference (reported) */
  /* hydrostatic compaction: the first preparation whose three walls held the
   * compaction stress before the side walls reached their stops */
  int hydro_seen;
  double hydro_len, hydro_mean[3], hydro_target;
  row hydro_contacts;        /* contact stress tensor at the end of that hold window */
  double hydro_sh_last[2];   /* sigma_h of the last step of the window, from the info */
  double hydro_sh_contacts[2]; /* the same from the contact list: sum of f_x on the side walls / h */
  double len_start, L;       /* box length at the start of shearing, nominal L */
  double wall_face_err;      /* worst |inner face - stop| of the side walls at the start of shearing (m) */
  int side_groups_left;      /* wall particles still in the compaction groups when shearing starts */
  double end_compaction[3];  /* sigma_h left, right, sigma_v at the end of the accepted compaction */
  double L_max_compaction;   /* widest box seen in compaction (m) */
  char confined_path[128];   /* the confined state written as a checkpoint ("" if the write failed) */
} R;

/* Average stress over the box area A = L h, -(1/A) sum over the contacts of
 * each free particle of f_on_particle (x) (x_contact - x_particle); and the
 * same from the wall contacts alone with absolute contact points (they agree
 * when every particle is in equilibrium). */
static void stresses(const dx_world *w, double L, double h, row *r) {
  const double A = L * h, o[2] = {0.5 * L, 0.5 * h}; /* moments about the box centre */
  double c[2][2] = {{0}}, b[2][2] = {{0}};
  const dx_particles *p = &w->p;
  for (size_t k = 0; k < w->c.count; k++) {
    if (!(w->c.area[k] > 0)) continue;
    int32_t i = w->c.i[k], j = w->c.j[k];
    double f[2] = {dx_contact_fx(&w->c, k), dx_contact_fy(&w->c, k)}; /* on j; i gets -f */
    double pc[2] = {w->c.px[k], w->c.py[k]};
    int wi = (p->flags[i] & DX_PF_KINEMATIC) != 0, wj = (p->flags[j] & DX_PF_KINEMATIC) != 0;
    for (int a = 0; a < 2; a++)
      for (int q = 0; q < 2; q++) {
        double xi = q ? p->y[i] : p->x[i], xj = q ? p->y[j] : p->x[j];
        if (!wj) c[a][q] += f[a] * (pc[q] - xj);
        if (!wi) c[a][q] -= f[a] * (pc[q] - xi);
        if (wi && !wj) b[a][q] += f[a] * (pc[q] - o[q]);
        if (wj && !wi) b[a][q] -= f[a] * (pc[q] - o[q]);
      }
  }
  r->c11 = -c[0][0] / A, r->c22 = -c[1][1] / A, r->c12 = -0.5 * (c[0][1] + c[1][0]) / A;
  r->b11 = -b[0][0] / A, r->b22 = -b[1][1] / A, r->b12 = -0.5 * (b[0][1] + b[1][0]) / A;
}

static int finite_state(const dx_world *w) {
  for (size_t k = 0; k < w->p.count; k++)
    if (!isfinite(w->p.x[k] + w->p.y[k] + w->p.theta[k] + w->p.vx[k] + w->p.vy[k] + w->p.omega[k] +
                  w->p.fx[k] + w->p.fy[k]))
      return 0;
  for (size_t k = 0; k < w->c.count; k++)
    if (!isfinite(w->c.fn[k] + w->c.ft[k] + w->c.nx[k] + w->c.ny[k])) return 0;
  return 1;
}

/* Where the side walls' inner faces are, from their vertices (independent of
 * the protocol's bookkeeping): the walls that are neither the bottom (below
 * y = 0) nor the top (group 103) must end at x = 0 (left of the centre) or
 * start at x = L (right of it). */
static double side_face_error(const dx_world *w, double L, int *in_compaction_groups) {
  double worst = 0;
  *in_compaction_groups = 0;
  for (size_t k = 0; k < w->p.count; k++) {
    if (!(w->p.flags[k] & DX_PF_KINEMATIC)) continue;
    if (w->p.group[k] == 104 || w->p.group[k] == 105) ++*in_compaction_groups;
    if (w->p.group[k] == 103) continue;
    int32_t b = w->p.vert_begin[k], n = w->p.vert_count[k];
    double x0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int32_t q = b; q < b + n; q++) {
      /* the vertex world positions from the particle pose (the vertex array
       * is refreshed only at the next step's transform) */
      double c = cos(w->p.theta[k]), sn = sin(w->p.theta[k]);
      double x = w->p.x[k] + c * w->v.lx[q] - sn * w->v.ly[q];
      double y = w->p.y[k] + sn * w->v.lx[q] + c * w->v.ly[q];
      x0 = fmin(x0, x), x1 = fmax(x1, x), y1 = fmax(y1, y);
    }
    if (y1 <= 1e-9) continue; /* the bottom */
    double d = w->p.x[k] < 0.5 * L ? fabs(x1) : fabs(x0 - L);
    worst = fmax(worst, d);
  }
  return worst;
}

static void ensure_run(void) {
  if (R.done) {
    if (R.failed) dx_test_fail(__FILE__, __LINE__, "the shared run failed (see the first case)");
    return;
  }
  R.done = 1;
  R.failed = 1;
  dx_scene *s = NULL;
  dx_error e = {0};
  if (dx_scene_load("scenes/direct-shear-small.json", NULL, 0, &s, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "scene: %s", e.message);
    return;
  }
  dx_world *w = NULL;
  if (fx_sim_create(s, &w, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "world: %s", e.message);
    dx_scene_destroy(s);
    return;
  }
  R.target_e = s->shear.target_void_ratio;
  R.tol_e = s->shear.void_ratio_tol;
  R.sigma_target = s->shear.sigma_v;
  R.n0 = w->p.count;
  for (size_t k = 0; k < w->p.count; k++)
    if (!(w->p.flags[k] & DX_PF_KINEMATIC)) R.mass0 += w->p.mass[k];
  R.L = s->shear.length;
  R.hydro_target = s->shear.compaction_stress;
  dx_proto_info in;
  double sv_sum = 0, tau_sum = 0;
  /* contact and wall stress tensors summed over a row's steps: the
   * equilibrium identity holds for their means (single steps carry the
   * particles' inertia, and a one-ulp change of the trajectory moves a
   * single-step difference by several per cent) */
  double tens_sum[6] = {0};
  int64_t nsum = 0;
  for (int64_t k = 0; k < 5000000; k++) {
    if (dx_sim_step_once(fx_sim_of(w), &in, &e) != DX_OK) {
      dx_test_fail(__FILE__, __LINE__, "step: %s", e.message);
      goto out;
    }
    R.steps[in.phase]++;
    if (in.phase == DX_PHASE_COMPACTION) {
      R.L_max_compaction = fmax(R.L_max_compaction, in.box_length);
      if (!R.hydro_seen) {
        dx_proto_stats st;
        dx_protocol_stats(fx_sim_of(w)->protocol, w, &st);
        if (isfinite(st.hydro_length)) {
          /* the hold window ended this step: the sample is loaded by the
           * three servoed walls; compare with the stress of its contacts */
          R.hydro_seen = 1;
          R.hydro_len = st.hydro_length;
          for (int q = 0; q < 3; q++) R.hydro_mean[q] = st.hydro_mean[q];
          R.hydro_sh_last[0] = in.sigma_h[0], R.hydro_sh_last[1] = in.sigma_h[1];
          stresses(w, in.box_length, in.box_height, &R.hydro_contacts);
          double f[2] = {0, 0};
          for (size_t c = 0; c < w->c.count; c++) {
            if (!(w->c.area[c] > 0)) continue;
            int32_t i = w->c.i[c], j = w->c.j[c]; /* the force acts on j, its opposite on i */
            for (int side = 0; side < 2; side++) {
              int32_t gid = 104 + side;
              if ((w->p.flags[i] & DX_PF_KINEMATIC) && w->p.group[i] == gid) f[side] -= dx_contact_fx(&w->c, c);
              if ((w->p.flags[j] & DX_PF_KINEMATIC) && w->p.group[j] == gid) f[side] += dx_contact_fx(&w->c, c);
            }
          }
          R.hydro_sh_contacts[0] = -f[0] / in.box_height;
          R.hydro_sh_contacts[1] = f[1] / in.box_height;
        }
      }
    }
    if (in.phase == DX_PHASE_SHEARING || in.finished) {
      sv_sum += in.sigma_v, tau_sum += in.tau, nsum++;
      row st;
      stresses(w, in.box_length, in.box_height, &st);
      double *acc = tens_sum, v[6] = {st.c11, st.c22, st.c12, st.b11, st.b22, st.b12};
      for (int q = 0; q < 6; q++) acc[q] += v[q];
      R.sv_inst_max_err = fmax(R.sv_inst_max_err, fabs(in.servo_error));
    }
    if (in.checkpoint_due) {
      stresses(w, in.box_length, in.box_height, &R.confined);
      dx_proto_stats st;
      dx_protocol_stats(fx_sim_of(w)->protocol, w, &st);
      R.e_start = st.void_ratio_start;
      R.attempts = st.attempts;
      R.mu_c = st.compaction_friction;
      R.len_start = st.box_length;
      free(R.x_start);
      R.x_start = malloc(2 * w->p.count * sizeof *R.x_start);
      R.nx_start = R.x_start ? w->p.count : 0;
      for (size_t q = 0; q < R.nx_start; q++) R.x_start[2 * q] = w->p.x[q], R.x_start[2 * q + 1] = w->p.y[q];
      for (int q = 0; q < 3; q++) R.end_compaction[q] = st.compaction_end[q];
      R.wall_face_err = side_face_error(w, R.L, &R.side_groups_left);
      snprintf(R.confined_path, sizeof R.confined_path, "/tmp/dexfem-test-confined-%d.dxc", (int)getpid());
      if (dx_checkpoint_write(fx_sim_of(w), R.confined_path, &e) != DX_OK) R.confined_path[0] = 0;
      sv_sum = tau_sum = 0, nsum = 0;
      for (int q = 0; q < 6; q++) tens_sum[q] = 0;
    }
    if ((in.row_due && in.phase == DX_PHASE_SHEARING) || in.finished) {
      if (R.nrows < MAXROWS && nsum > 0) {
        row *r = &R.rows[R.nrows++];
        r->rld = in.rld;
        r->sv_mean = sv_sum / (double)nsum;
        r->tau_mean = tau_sum / (double)nsum;
        r->sv_inst = in.sigma_v;
        r->h = in.box_height;
        r->inertial = in.inertial_number;
        stresses(w, in.box_length, in.box_height, r);
        double p = 0.5 * (r->b11 + r->b22);
        double d = fmax(fabs(r->c11 - r->b11), fmax(fabs(r->c22 - r->b22), fabs(r->c12 - r->b12))) / p;
        R.tensor_inst_max = fmax(R.tensor_inst_max, d);
        double *m = tens_sum, inv = 1.0 / (double)nsum;
        r->c11 = m[0] * inv, r->c22 = m[1] * inv, r->c12 = m[2] * inv;
        r->b11 = m[3] * inv, r->b22 = m[4] * inv, r->b12 = m[5] * inv;
      }
      sv_sum = tau_sum = 0, nsum = 0;
      for (int q = 0; q < 6; q++) tens_sum[q] = 0;
      if (!finite_state(w)) R.nonfinite++;
    }
    if (in.finished) break;
  }
  R.n1 = w->p.count;
  for (size_t k = 0; k < w->p.count; k++)
    if (!(w->p.flags[k] & DX_PF_KINEMATIC)) R.mass1 += w->p.mass[k];
  R.nonfinite += !finite_state(w);
  R.failed = !in.finished;
  fprintf(stderr, "  steps: compaction %lld, relaxation %lld, confinement %lld, shearing %lld; "
          "%d preparations, e at the start of shearing %.4f; %d rows\n",
          (long long)R.steps[1], (long long)R.steps[2], (long long)R.steps[3], (long long)R.steps[4],
          R.attempts, R.e_start, R.nrows);
out:
  fx_destroy(w);
  dx_scene_destroy(s);
}

DX_TEST(shear_runs_to_the_end_and_reaches_the_void_ratio) {
  ensure_run();
  DX_EXPECT(R.nrows >= 50);
  DX_EXPECT_NEAR(R.rows[R.nrows - 1].rld, 0.12, 1e-5); /* within a step of the end */
  DX_EXPECT_NEAR(R.e_start, R.target_e, R.tol_e);
  for (int k = 0; k < R.nrows; k++)
    DX_EXPECT_MSG(R.rows[k].inertial < 1e-3, "inertial number %.3g at rld %.4f", R.rows[k].inertial,
                  R.rows[k].rld);
}

DX_TEST(shear_servo_holds_sigma_v_within_2_percent) {
  ensure_run();
  double worst = 0;
  for (int k = 0; k < R.nrows; k++) worst = fmax(worst, fabs(R.rows[k].sv_mean / R.sigma_target - 1));
  fprintf(stderr, "  sigma_v: worst row-mean error %.3g %%, worst single-step error %.3g %%\n",
          100 * worst, 100 * R.sv_inst_max_err);
  DX_EXPECT_MSG(worst <= 0.02, "sigma_v row mean off by %.3g %%", 100 * worst);
}

/* Difference of the contact and wall stress tensors, relative to the mean
 * wall stress, of the means over rows [a, b]. */
static double tensor_gap(int a, int b) {
  double m[6] = {0};
  for (int k = a; k <= b; k++) {
    const row *r = &R.rows[k];
    double v[6] = {r->c11, r->c22, r->c12, r->b11, r->b22, r->b12};
    for (int q = 0; q < 6; q++) m[q] += v[q];
  }
  double p = 0.5 * (m[3] + m[4]);
  return fmax(fabs(m[0] - m[3]), fmax(fabs(m[1] - m[4]), fabs(m[2] - m[5]))) / p;
}

DX_TEST(shear_contact_stress_equals_boundary_stress) {
  ensure_run();
  /* The identity (contact stress = wall stress) holds for a sample in
   * equilibrium; while shearing, the particles' accelerations add
   * sum m a (x) x, which averages out over time but not in every row: a
   * force chain collapsing within a row's 0.1 % RLD gives a few per cent
   * for that row (measured up to 6 %, at local damping 0.7, and it moves
   * with one-ulp changes of the trajectory).  Checked: the means over 1 %
   * RLD windows (11 rows, as the peak test smooths) within 5 %; the worst
   * single row and single step are reported. */
  double worst_t = 0, worst_row = 0, worst_v = 0, worst_v_all = 0, rt = 0, rv = 0;
  const int half = 5;
  for (int k = 0; k < R.nrows; k++) {
    worst_row = fmax(worst_row, tensor_gap(k, k));
    int a = k - half < 0 ? 0 : k - half, b = k + half >= R.nrows ? R.nrows - 1 : k + half;
    double d = tensor_gap(a, b);
    if (d > worst_t) worst_t = d, rt = R.rows[k].rld;
    /* the vertical component against the servo's top-wall stress: equal
     * while the top wall carries the vertical load alone; later the end
     * blocks and the side-wall friction carry part of it (reported) */
    const row *r = &R.rows[k];
    double dv = fabs(r->c22 / r->sv_mean - 1);
    if (dv > worst_v_all) worst_v_all = dv, rv = r->rld;
    if (r->rld <= 0.02) worst_v = fmax(worst_v, dv);
  }
  fprintf(stderr, "  contacts vs wall tensor: worst 1 %% RLD window %.3g %% (rld %.4f), worst row "
          "%.3g %%, worst single step %.3g %%; sigma22 vs top wall: %.3g %% up to 2 %% RLD, "
          "%.3g %% worst (rld %.4f)\n",
          100 * worst_t, rt, 100 * worst_row, 100 * R.tensor_inst_max, 100 * worst_v,
          100 * worst_v_all, rv);
  DX_EXPECT(R.nrows >= 2 * half + 1);
  DX_EXPECT_MSG(worst_t <= 0.05, "contact and boundary stress differ by %.3g %%", 100 * worst_t);
  /* sigma22 against the top wall alone is not an identity: friction on the
   * side walls (mu' = 0.4) and the faces of the end blocks carry part of the
   * vertical load, as in a real box (Janssen).  The full wall tensor above
   * is the equilibrium identity; this ratio is reported only. */
  (void)worst_v;
}

DX_TEST(contact_stress_equals_boundary_stress_at_equilibrium) {
  /* at the end of confinement the sample is in equilibrium (out-of-balance
   * ratio below the tolerance): the contact stress and the stress from the
   * wall forces must agree closely, not only within the 5 % of shearing */
  ensure_run();
  const row *r = &R.confined;
  double p = 0.5 * (r->b11 + r->b22);
  double d = fmax(fabs(r->c11 - r->b11), fmax(fabs(r->c22 - r->b22), fabs(r->c12 - r->b12))) / p;
  fprintf(stderr, "  confined: contact (%.4g, %.4g, %.4g) vs walls (%.4g, %.4g, %.4g) MPa, %.3g %%\n",
          r->c11 / 1e6, r->c22 / 1e6, r->c12 / 1e6, r->b11 / 1e6, r->b22 / 1e6, r->b12 / 1e6, 100 * d);
  DX_EXPECT(p > 1e5);
  DX_EXPECT_MSG(d <= 0.02, "equilibrated contact and boundary stress differ by %.3g %%", 100 * d);
}

DX_TEST(shear_contracts_then_dilates) {
  ensure_run();
  double h0 = R.rows[0].h, hmin = h0, rmin = 0;
  for (int k = 0; k < R.nrows; k++)
    if (R.rows[k].h < hmin) hmin = R.rows[k].h, rmin = R.rows[k].rld;
  double hend = R.rows[R.nrows - 1].h;
  fprintf(stderr, "  height: start %.4f m, min %.4f m at rld %.4f, end %.4f m\n", h0, hmin, rmin, hend);
  DX_EXPECT_MSG(hmin < h0 - 1e-4 * h0, "no contraction: min height %.5f, start %.5f", hmin, h0);
  DX_EXPECT_MSG(hend > hmin + 5e-3 * h0, "no dilation: end height %.5f, min %.5f", hend, hmin);
}

DX_TEST(shear_stress_peaks_then_softens) {
  ensure_run();
  /* a 1 % RLD moving average of the row means removes the rattle */
  int n = R.nrows, half = 5, kp = 0;
  double sm[MAXROWS], peak = -INFINITY;
  for (int k = 0; k < n; k++) {
    double s = 0;
    int m = 0;
    for (int q = k - half; q <= k + half; q++)
      if (q >= 0 && q < n) s += R.rows[q].tau_mean, m++;
    sm[k] = s / m;
    if (sm[k] > peak) peak = sm[k], kp = k;
  }
  double end = sm[n - 1];
  fprintf(stderr, "  tau: peak %.4g Pa (tau/sigma %.3f) at rld %.4f, end %.4g Pa (%.3f of the peak)\n",
          peak, peak / R.sigma_target, R.rows[kp].rld, end, end / peak);
  DX_EXPECT(sm[0] < 0.5 * peak);
  DX_EXPECT_MSG(R.rows[kp].rld < R.rows[n - 1].rld - 0.01, "no peak before the end (peak at %.4f)",
                R.rows[kp].rld);
  DX_EXPECT_MSG(end < 0.97 * peak, "no softening: end %.4g, peak %.4g", end, peak);
}

DX_TEST(shear_conserves_mass_and_count_and_stays_finite) {
  ensure_run();
  DX_EXPECT_INT(R.n1, R.n0);
  DX_EXPECT_REL(R.mass1, R.mass0, 1e-15);
  DX_EXPECT(R.mass0 > 0);
  DX_EXPECT_INT(R.nonfinite, 0);
}

DX_TEST(shear_hydrostatic_compaction_holds_the_stress_on_the_side_walls) {
  ensure_run();
  const double tc = R.hydro_target;
  fprintf(stderr, "  hydrostatic hold at box length %.4f m (L %.4f, widest %.4f): sigma_h %.4g / %.4g, "
          "sigma_v %.4g MPa (target %.4g); wall contacts s11 %.4g s22 %.4g MPa; particle contacts "
          "s11 %.4g s22 %.4g MPa\n",
          R.hydro_len, R.L, R.L_max_compaction, R.hydro_mean[0] / 1e6, R.hydro_mean[1] / 1e6,
          R.hydro_mean[2] / 1e6, tc / 1e6, R.hydro_contacts.b11 / 1e6, R.hydro_contacts.b22 / 1e6,
          R.hydro_contacts.c11 / 1e6, R.hydro_contacts.c22 / 1e6);
  fprintf(stderr, "  accepted preparation, end of compaction: sigma_h %.4g / %.4g, sigma_v %.4g MPa\n",
          R.end_compaction[0] / 1e6, R.end_compaction[1] / 1e6, R.end_compaction[2] / 1e6);
  /* the sides started wider than L (the scene's widening 1.4; measured
   * after the first step, when they have moved by at most 0.3 H/s x dt) */
  DX_EXPECT_NEAR(R.L_max_compaction, 1.4 * R.L, 1e-3 * R.L);
  /* some preparation (full friction jams first) reached the hydrostatic
   * target while the sides were still moving */
  DX_EXPECT_MSG(R.hydro_seen, "no preparation held the hydrostatic compaction stress");
  DX_EXPECT(R.hydro_len > R.L && R.hydro_len < 1.4 * R.L);
  for (int q = 0; q < 3; q++) DX_EXPECT_REL(R.hydro_mean[q], tc, 0.02);
  DX_EXPECT_REL(R.hydro_sh_last[0], tc, 0.02);
  DX_EXPECT_REL(R.hydro_sh_last[1], tc, 0.02);
  /* the servo's stress is the normal traction of the contact list on the
   * side walls over the sample height (recomputed here from the contacts) */
  DX_EXPECT_REL(R.hydro_sh_contacts[0], R.hydro_sh_last[0], 1e-9);
  DX_EXPECT_REL(R.hydro_sh_contacts[1], R.hydro_sh_last[1], 1e-9);
  /* the sample is loaded quasi-statically: the average stress from the
   * particle contacts equals the one from the wall contacts.  Both are below
   * the walls' normal tractions (reported above): the wall friction mu' acts
   * on the moving walls' faces and its lever arms take part of s11 and s22 */
  const row *r = &R.hydro_contacts;
  double pm = 0.5 * (r->b11 + r->b22);
  DX_EXPECT(pm > 0.25 * tc);
  DX_EXPECT_NEAR(r->c11, r->b11, 0.05 * pm);
  DX_EXPECT_NEAR(r->c22, r->b22, 0.05 * pm);
}

DX_TEST(shear_box_is_exactly_L_long_when_shearing_starts) {
  ensure_run();
  fprintf(stderr, "  start of shearing: box length - L = %.3g m, worst side-wall face offset %.3g m\n",
          R.len_start - R.L, R.wall_face_err);
  DX_EXPECT_NEAR(R.len_start, R.L, 1e-12 * R.L);
  DX_EXPECT_MSG(R.wall_face_err <= 1e-12 * R.L, "a side wall face is %.3g m off its stop",
                R.wall_face_err);
  /* all side walls were regrouped into the lower and upper halves */
  DX_EXPECT_INT(R.side_groups_left, 0);
}

/* Width (m) of the end blocks over which the other half slides: the upper
 * left wall (group 102, left of the middle) and the lower right one (group
 * 101, right of the middle, above the bottom). */
static void end_block_widths(const dx_world *w, double L, double *ul, double *lr) {
  *ul = *lr = NAN;
  for (size_t k = 0; k < w->p.count; k++) {
    if (!(w->p.flags[k] & DX_PF_KINEMATIC)) continue;
    int32_t b = w->p.vert_begin[k], n = w->p.vert_count[k];
    double x0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int32_t q = b; q < b + n; q++)
      x0 = fmin(x0, w->v.lx[q]), x1 = fmax(x1, w->v.lx[q]), y1 = fmax(y1, w->p.y[k] + w->v.ly[q]);
    if (w->p.group[k] == 102 && w->p.x[k] < 0.5 * L) *ul = x1 - x0;
    if (w->p.group[k] == 101 && w->p.x[k] > 0.5 * L && y1 > 1e-9) *lr = x1 - x0;
  }
}

/* The confined checkpoint sheared with another shear_box.rld_end, a key it
 * may differ in (docs/direct-shear.md, Checkpoints).  Its end blocks were
 * built for the shared run (block_travel 0.25 covers its rld_end 0.12:
 * 0.25 L + t = 1.8 m wide; before 2026-12-18 rld_end L + t, 1.02 m).  Before
 * 2026-12-17 the protocol measured the box from the face offsets of the
 * blocks the new scene builds: loaded for rld_end 0.5 (3.3 m blocks) the right
 * face was taken 1.14 m inside the box, so the box measured 4.86 m instead of
 * L = 6 m, the void ratio came out 0.23 lower (-0.02 for 0.206), the servo
 * held F / 4.86 m at sigma_v (the real stress 19 % low), and the 1.02 m
 * blocks opened the box at the corners after 17 % RLD.  Now the box is
 * measured from the walls loaded, and blocks narrower than the travel are
 * widened outwards; wider ones (rld_end 0.01) are kept. */
/* The prepared sample does not depend on how far the run will shear: the
 * end blocks are built for block_travel (0.25), not for rld_end, so a scene
 * prepared to rld_end 0.001 (the breakage study's preparations) or 0.25
 * reaches the start of shearing in the same state, to the bit, as at 0.12.
 * Before 2026-12-18 the blocks were rld_end L + t wide and each rld_end
 * prepared another sample.  Another block_travel is another box: a
 * different state (the hash sees the walls). */
static uint64_t confined_hash(const char *rld_end, const char *travel, int64_t *step) {
  const char *ov[] = {"generator.count=60", "shear_box.length=3", "shear_box.height=1.5",
                      "shear_box.target_void_ratio=0", rld_end, travel};
  dx_scene *s = NULL;
  dx_world *w = NULL;
  dx_error e = {0};
  uint64_t h = 0;
  *step = -1;
  if (dx_scene_load("scenes/direct-shear-small.json", ov, travel ? 6 : 5, &s, &e) != DX_OK ||
      fx_sim_create(s, &w, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "%s", e.message);
    dx_scene_destroy(s);
    return 0;
  }
  for (int64_t k = 0; k < 2000000; k++) {
    dx_proto_info in;
    if (dx_sim_step_once(fx_sim_of(w), &in, &e) != DX_OK) {
      dx_test_fail(__FILE__, __LINE__, "step: %s", e.message);
      break;
    }
    if (in.checkpoint_due) {
      h = dx_world_hash(w);
      *step = w->step;
      break;
    }
  }
  fx_destroy(w);
  dx_scene_destroy(s);
  return h;
}

DX_TEST(the_prepared_sample_does_not_depend_on_rld_end) {
  int64_t s12, s0, s25, sb;
  uint64_t h12 = confined_hash("shear_box.rld_end=0.12", NULL, &s12);
  uint64_t h0 = confined_hash("shear_box.rld_end=0.001", NULL, &s0);
  uint64_t h25 = confined_hash("shear_box.rld_end=0.25", NULL, &s25);
  uint64_t hb = confined_hash("shear_box.rld_end=0.12", "shear_box.block_travel=0.3", &sb);
  fprintf(stderr, "  confined at step %lld (rld_end 0.12), %lld (0.001), %lld (0.25), %lld (block_travel 0.3)\n",
          (long long)s12, (long long)s0, (long long)s25, (long long)sb);
  DX_EXPECT(s12 > 0 && h12 != 0);
  DX_EXPECT_MSG(h0 == h12 && s0 == s12, "rld_end 0.001 prepared another sample");
  DX_EXPECT_MSG(h25 == h12 && s25 == s12, "rld_end 0.25 prepared another sample");
  DX_EXPECT_MSG(hb != h12, "another block width gave the same state: the hash does not see the walls");
}

DX_TEST(a_confined_checkpoint_sheared_to_another_rld_end_keeps_its_box) {
  ensure_run();
  DX_EXPECT_MSG(R.confined_path[0], "the shared run wrote no confined checkpoint");
  if (!R.confined_path[0]) return;
  const double t = 0.3;          /* the small scene's wall_thickness (m) */
  const double old_width = 0.25 * R.L + t;
  const char *rld_end[] = {"shear_box.rld_end=0.5", "shear_box.rld_end=0.01"};
  const double want_width[] = {0.5 * R.L + t, old_width};
  for (int c = 0; c < 2; c++) {
    dx_scene *s = NULL;
    dx_world *w = NULL;
    dx_error e = {0};
    DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", &rld_end[c], 1, &s, &e) == DX_OK);
    if (!s) return;
    DX_EXPECT(fx_sim_create(s, &w, &e) == DX_OK);
    if (!w) {
      dx_scene_destroy(s);
      return;
    }
    DX_EXPECT_MSG(dx_checkpoint_read(fx_sim_of(w), R.confined_path, &e) == DX_OK, "%s: %s",
                  rld_end[c], e.message);
    dx_proto_stats st;
    dx_protocol_stats(fx_sim_of(w)->protocol, w, &st);
    fprintf(stderr, "  %s: box %.6f m, e %.6f (at the start of shearing %.6f)\n", rld_end[c],
            st.box_length, st.void_ratio, R.e_start);
    DX_EXPECT_NEAR(st.box_length, R.L, 1e-12 * R.L);
    DX_EXPECT_NEAR(st.void_ratio, R.e_start, 1e-12);
    double ul, lr;
    end_block_widths(w, R.L, &ul, &lr);
    DX_EXPECT_NEAR(ul, want_width[c], 1e-9 * R.L);
    DX_EXPECT_NEAR(lr, want_width[c], 1e-9 * R.L);
    /* the inner faces stay on their stops, to the bit of the confined run's */
    int left = 0;
    DX_EXPECT_MSG(side_face_error(w, R.L, &left) <= 1e-12 * R.L, "a side wall face moved");
    /* shearing on, the servo's stress is the top wall's force over L */
    int gt = -1;
    for (int g = 0; g < w->ngroups; g++)
      if (w->groups[g].id == 103) gt = g;
    DX_EXPECT(gt >= 0);
    double len_err = 0, sv_err = 0;
    int shearing = 0;
    for (int k = 0; k < 200 && gt >= 0; k++) {
      dx_proto_info in;
      if (dx_sim_step_once(fx_sim_of(w), &in, &e) != DX_OK) {
        dx_test_fail(__FILE__, __LINE__, "step: %s", e.message);
        break;
      }
      shearing += in.phase == DX_PHASE_SHEARING;
      len_err = fmax(len_err, fabs(in.box_length - R.L));
      sv_err = fmax(sv_err, fabs(in.sigma_v - w->groups[gt].force[1] / R.L) / in.sigma_v);
    }
    DX_EXPECT_INT(shearing, 200);
    DX_EXPECT_MSG(len_err <= 1e-12 * R.L, "box length off L by %.3g m while shearing", len_err);
    DX_EXPECT_MSG(sv_err <= 1e-9, "sigma_v off F_top / L by %.3g (relative)", sv_err);
    fx_destroy(w);
    dx_scene_destroy(s);
  }
  remove(R.confined_path);
}

/* ---- thickness invariance (docs/scene-format.md: kn and ks are per unit
 * out-of-plane thickness) ------------------------------------------------ */

/* The small scene as a slice of thickness t: steps of the simulation and, every
 * 100 steps, the series row (engine/output/run_row.c) as run.c computes it. */
#define TH_STEPS 1000
#define TH_ROWS (TH_STEPS / 100)
static int slice_rows(double t, double rows[TH_ROWS][64], int *ncol, uint64_t *hash) {
  char set[64];
  snprintf(set, sizeof set, "thickness=%.17g", t);
  const char *ov[] = {set};
  dx_scene *s = NULL;
  dx_error e = {0};
  if (dx_scene_load("scenes/direct-shear-small.json", ov, 1, &s, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "scene: %s", e.message);
    return 0;
  }
  dx_world *w = NULL;
  int ok = fx_sim_create(s, &w, &e) == DX_OK;
  DX_EXPECT_MSG(ok, "sim: %s", e.message);
  *ncol = dx_series_ncolumns();
  dx_sim *sim = ok ? fx_sim_of(w) : NULL;
  for (int k = 0; ok && k < TH_STEPS; k++) {
    dx_proto_info in;
    ok = dx_sim_step_once(sim, &in, &e) == DX_OK;
    DX_EXPECT_MSG(ok, "step: %s", e.message);
    if (!ok || (k + 1) % 100) continue;
    dx_proto_stats ps;
    dx_protocol_stats(sim->protocol, w, &ps);
    dx_row_context ctx = {.phase = (int)in.phase, .rld = in.rld, .tau = in.tau,
                          .sigma_v = in.sigma_v, .servo_error = in.servo_error,
                          .inertial_number = in.inertial_number,
                          .area = in.box_length * in.box_height, .void_ratio = ps.void_ratio};
    ok = dx_row_compute(w, &ctx, rows[k / 100], &e) == DX_OK;
  }
  *hash = ok ? dx_world_hash(w) : 0;
  fx_destroy(w);
  dx_scene_destroy(s);
  return ok;
}

/* A preparation depends on its compaction friction alone (each restarts from
 * the generated poses with no velocity or contact history), so starting the
 * search at the friction it accepted must accept the first preparation with
 * the same sample, bit for bit: what makes compaction_friction_start a cost
 * saving and not a change of the sample. */
DX_TEST(search_started_at_its_answer_prepares_the_same_sample_once) {
  ensure_run();
  DX_EXPECT(R.attempts > 1 && R.nx_start > 0);
  if (R.attempts <= 1 || !R.nx_start) return;
  char ov[64];
  snprintf(ov, sizeof ov, "shear_box.compaction_friction_start=%.17g", R.mu_c);
  const char *ovs[] = {ov};
  dx_scene *s = NULL;
  dx_world *w = NULL;
  dx_error e = {0};
  DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", ovs, 1, &s, &e) == DX_OK);
  if (!s) return;
  DX_EXPECT(fx_sim_create(s, &w, &e) == DX_OK);
  dx_proto_info in;
  bool at_start = false;
  for (int64_t k = 0; w && k < 2000000 && !at_start; k++) {
    if (dx_sim_step_once(fx_sim_of(w), &in, &e) != DX_OK) break;
    at_start = in.checkpoint_due;
  }
  DX_EXPECT(at_start);
  if (at_start) {
    dx_proto_stats st;
    dx_protocol_stats(fx_sim_of(w)->protocol, w, &st);
    DX_EXPECT_MSG(st.attempts == 1, "%d preparations", st.attempts);
    DX_EXPECT(st.void_ratio_start == R.e_start);
    DX_EXPECT(w->p.count == R.nx_start);
    size_t differ = 0;
    for (size_t q = 0; q < w->p.count && q < R.nx_start; q++)
      differ += w->p.x[q] != R.x_start[2 * q] || w->p.y[q] != R.x_start[2 * q + 1];
    DX_EXPECT_MSG(differ == 0, "%zu particles elsewhere", differ);
  }
  fx_destroy(w);
  dx_scene_destroy(s);
}

/* compaction_friction_start above the bracket's upper end is refused by name */
DX_TEST(search_start_above_the_bracket_is_refused) {
  const char *ovs[] = {"shear_box.compaction_friction_start=2", "shear_box.compaction_friction_max=1.5"};
  dx_scene *s = NULL;
  dx_world *w = NULL;
  dx_error e = {0};
  DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", ovs, 2, &s, &e) == DX_OK);
  if (!s) return;
  DX_EXPECT(fx_sim_create(s, &w, &e) == DX_ERR_SCENE);
  DX_EXPECT_MSG(strstr(e.message, "compaction_friction_start") != NULL, "%s", e.message);
  fx_destroy(w);
  dx_scene_destroy(s);
}

DX_TEST(a_slice_does_not_depend_on_its_thickness) {
  static double r1[TH_ROWS][64], rl[TH_ROWS][64];
  int nc;
  uint64_t h1, hl;
  if (!slice_rows(1.0, r1, &nc, &h1)) return;
  /* the world's state is per unit thickness (masses, forces): the thickness
   * never enters the dynamics, so any thickness gives the same bits, 10
   * included (the issue asked for 1e-10 there; this is stronger) */
  const double exact[] = {4.0, 0.25, 10.0};
  for (int q = 0; q < 3; q++) {
    if (!slice_rows(exact[q], rl, &nc, &hl)) return;
    DX_EXPECT_MSG(hl == h1, "thickness %g: hash %016llx, thickness 1: %016llx", exact[q],
                  (unsigned long long)hl, (unsigned long long)h1);
    int same = 1;
    for (int r = 0; r < TH_ROWS; r++)
      for (int c = 0; c < nc; c++)
        same &= memcmp(&rl[r][c], &r1[r][c], sizeof(double)) == 0;
    DX_EXPECT_MSG(same, "thickness %g: series rows differ from thickness 1", exact[q]);
  }
  /* the stress is per unit area of the slice: the servo holds the scene's
   * compaction stress whatever the thickness (sigma_v column after 1000 steps
   * is well above zero and the same) */
  DX_EXPECT(r1[TH_ROWS - 1][8] > 0);
}

/* The whole run driver, breakage on, to 1 % RLD: series.csv and the state
 * hash of a slice a quarter as thick are byte for byte those of the unit
 * slice, cracks and splits included. */
static int run_slice(const char *dir, double t, uint64_t *hash, dx_error *e) {
  char set[64];
  snprintf(set, sizeof set, "thickness=%.17g", t);
  const char *ov[] = {set, "shear_box.rld_end=0.01"};
  dx_scene *s = NULL;
  if (dx_scene_load("scenes/direct-shear-small-be.json", ov, 2, &s, e) != DX_OK) return 0;
  dx_run_options opt = {.out_dir = dir, .progress_interval = 1.0, .command_line = "test"};
  dx_run_summary sum;
  dx_status st = dx_run(s, &opt, &sum, e);
  dx_scene_destroy(s);
  char path[512];
  snprintf(path, sizeof path, "%s/run.json", dir);
  FILE *f = fopen(path, "r");
  char buf[1 << 16];
  size_t n = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
  if (f) fclose(f);
  buf[n] = 0;
  const char *hp = strstr(buf, "\"state_hash\"");
  *hash = 0;
  if (hp) sscanf(strchr(hp, ':') + 1, " \"%" SCNx64, hash);
  return st == DX_OK;
}

static char *slurp(const char *path, size_t *n) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long len = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *b = malloc((size_t)len + 1);
  *n = b ? fread(b, 1, (size_t)len, f) : 0;
  fclose(f);
  if (b) b[*n] = 0;
  return b;
}

DX_TEST(a_breakable_slice_run_does_not_depend_on_its_thickness) {
  char d1[128], d2[128], p1[200], p2[200];
  snprintf(d1, sizeof d1, "/tmp/dexfem-test-thick1-%d", (int)getpid());
  snprintf(d2, sizeof d2, "/tmp/dexfem-test-thick4-%d", (int)getpid());
  dx_error e = {0};
  uint64_t h1, h2;
  DX_EXPECT_MSG(run_slice(d1, 1.0, &h1, &e), "%s", e.message);
  DX_EXPECT_MSG(run_slice(d2, 0.25, &h2, &e), "%s", e.message);
  DX_EXPECT(h1 != 0 && h1 == h2);
  snprintf(p1, sizeof p1, "%s/series.csv", d1);
  snprintf(p2, sizeof p2, "%s/series.csv", d2);
  size_t n1 = 0, n2 = 0;
  char *a = slurp(p1, &n1), *b = slurp(p2, &n2);
  DX_EXPECT(a && b && n1 > 0 && n1 == n2 && memcmp(a, b, n1) == 0);
  /* the run must have broken particles, or it did not exercise XFEM */
  const char *last = a ? strrchr(a, '\n') : NULL;
  while (a && last && last > a && last[-1] != '\n') last--;
  int64_t nfrag = 0;
  if (last) {
    /* n_fragments is column 34 (1-based): skip 33 commas */
    const char *q = last;
    for (int c = 0; c < 33 && q; c++) q = strchr(q, ',') ? strchr(q, ',') + 1 : NULL;
    if (q) nfrag = (int64_t)atof(q);
  }
  DX_EXPECT_MSG(nfrag > 0, "no fragments by 1 %% RLD: the comparison did not exercise breakage");
  free(a), free(b);
  char cmd[400];
  snprintf(cmd, sizeof cmd, "rm -rf %s %s", d1, d2);
  DX_EXPECT(system(cmd) == 0);
}

/* ---- the section 5 columns of series.csv through the run driver ---------- */

/* series.csv as numbers ("nan" reads as NaN) with the header's names. */
typedef struct series_tab {
  int nrow, ncol;
  char name[128][32];
  double *v; /* nrow x ncol */
} series_tab;

static int series_read(const char *path, series_tab *t) {
  memset(t, 0, sizeof *t);
  size_t n = 0;
  char *text = slurp(path, &n);
  if (!text) return 0;
  int cap = 0;
  char *save = NULL;
  for (char *line = strtok_r(text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
    if (!t->ncol) {
      for (char *c = line; c && t->ncol < 128; t->ncol++) {
        char *e = strchr(c, ',');
        snprintf(t->name[t->ncol], sizeof t->name[0], "%.*s", e ? (int)(e - c) : (int)strlen(c), c);
        c = e ? e + 1 : NULL;
      }
      continue;
    }
    if (t->nrow == cap) {
      cap = cap ? 2 * cap : 256;
      double *q = realloc(t->v, (size_t)cap * (size_t)t->ncol * sizeof(double));
      if (!q) break;
      t->v = q;
    }
    char *c = line;
    for (int k = 0; k < t->ncol; k++) {
      t->v[t->nrow * t->ncol + k] = c ? strtod(c, NULL) : NAN;
      c = c && strchr(c, ',') ? strchr(c, ',') + 1 : NULL;
    }
    t->nrow++;
  }
  free(text);
  return t->nrow > 0;
}

static int series_col(const series_tab *t, const char *name) {
  for (int k = 0; k < t->ncol; k++)
    if (!strcmp(t->name[k], name)) return k;
  dx_test_fail(__FILE__, __LINE__, "series.csv has no column %s", name);
  return 0;
}

static double cell(const series_tab *t, int r, int c) { return t->v[r * t->ncol + c]; }

static volatile int s5_stop;
static void s5_stopper(void *user, const dx_progress *p) {
  (void)user;
  if (!strcmp(p->phase, "shearing") && p->rld >= 0.003) s5_stop = 1;
}

static dx_status s5_run(const char *dir, const char *from, bool resume, dx_progress_fn cb,
                        dx_error *e) {
  const char *ov[] = {"shear_box.rld_end=0.006", "output.vtk=false"};
  dx_scene *s = NULL;
  dx_status st = dx_scene_load("scenes/direct-shear-small.json", ov, 2, &s, e);
  if (st != DX_OK) return st;
  dx_run_options opt = {.out_dir = dir, .from = from, .progress = cb, .progress_interval = cb ? 0 : 1.0,
                        .command_line = "test", .resume = resume, .stop = &s5_stop};
  dx_run_summary sum;
  st = dx_run(s, &opt, &sum, e);
  dx_scene_destroy(s);
  return st;
}

static const char *const S5_COLS[] = {"an_eq25", "theta_n_eq25", "at_eq25", "fn_mean0",
                                      "n_strong0", "n_medium0", "n_weak0", "fn_share_strong0",
                                      "fn_share_medium0", "fn_share_weak0"};
#define S5_N (int)(sizeof S5_COLS / sizeof S5_COLS[0])

static int same_value(double x, double y) { return x == y || (isnan(x) && isnan(y)); }

/* The new columns are appended after the existing ones, finite while
 * shearing, with the fixed thresholds of the rld-0 row (where they give the
 * moving classes' counts, the two means being the same); a run started
 * --from the confined checkpoint writes the same shearing rows; a run
 * resumed part way through shearing writes the same rows except that the
 * fixed-threshold columns may be unknown (NaN: <fn>_0 is not in the
 * checkpoint yet), never different. */
DX_TEST(section5_columns_through_the_run_driver) {
  char a[128], b[128], c[128], p[512];
  snprintf(a, sizeof a, "/tmp/dexfem-test-s5a-%d", (int)getpid());
  snprintf(b, sizeof b, "/tmp/dexfem-test-s5b-%d", (int)getpid());
  snprintf(c, sizeof c, "/tmp/dexfem-test-s5c-%d", (int)getpid());
  dx_error e = {0};
  s5_stop = 0;
  DX_EXPECT_MSG(s5_run(a, NULL, false, NULL, &e) == DX_OK, "run: %s", e.message);
  snprintf(p, sizeof p, "%s/checkpoint-confined.dxc", a);
  DX_EXPECT_MSG(s5_run(b, p, false, NULL, &e) == DX_OK, "--from: %s", e.message);
  DX_EXPECT_INT(s5_run(c, NULL, false, s5_stopper, &e), DX_ERR_INTERRUPTED);
  s5_stop = 0;
  DX_EXPECT_MSG(s5_run(c, NULL, true, NULL, &e) == DX_OK, "--resume: %s", e.message);
  series_tab ta, tb, tc;
  snprintf(p, sizeof p, "%s/series.csv", a);
  int ok = series_read(p, &ta);
  snprintf(p, sizeof p, "%s/series.csv", b);
  ok &= series_read(p, &tb);
  snprintf(p, sizeof p, "%s/series.csv", c);
  ok &= series_read(p, &tc);
  DX_EXPECT_MSG(ok, "a series.csv is missing or empty");
  if (ok) {
    /* appended after overlap_max (index 43 on), in this order */
    DX_EXPECT_INT(ta.ncol, dx_series_ncolumns());
    for (int k = 0; k < S5_N; k++)
      DX_EXPECT_MSG(!strcmp(ta.name[43 + k], S5_COLS[k]), "column %d is %s, want %s",
                    43 + k, ta.name[43 + k], S5_COLS[k]);
    int ph = series_col(&ta, "phase"), nc = series_col(&ta, "n_contacts");
    int s0 = series_col(&ta, "n_strong0"), m0 = series_col(&ta, "n_medium0"), w0 = series_col(&ta, "n_weak0");
    int f0 = series_col(&ta, "fn_mean0"), sh = series_col(&ta, "fn_share_strong0");
    /* the rld-0 row: the last confinement row */
    int r0 = -1, nshear = 0;
    for (int r = 0; r < ta.nrow; r++) {
      if (cell(&ta, r, ph) == DX_PHASE_CONFINEMENT) r0 = r;
      nshear += cell(&ta, r, ph) == DX_PHASE_SHEARING;
    }
    DX_EXPECT(r0 >= 0 && nshear >= 5);
    if (r0 >= 0) {
      double fn0 = cell(&ta, r0, f0);
      DX_EXPECT_MSG(fn0 > 0 && isfinite(fn0), "fn_mean0 %g at rld 0", fn0);
      DX_EXPECT(cell(&ta, r0, s0) == cell(&ta, r0, series_col(&ta, "n_strong")));
      DX_EXPECT(cell(&ta, r0, m0) == cell(&ta, r0, series_col(&ta, "n_medium")));
      DX_EXPECT(cell(&ta, r0, w0) == cell(&ta, r0, series_col(&ta, "n_weak")));
      for (int r = 0; r < ta.nrow; r++) {
        if (r < r0) {
          /* before the start of shearing there is no reference yet */
          DX_EXPECT_MSG(isnan(cell(&ta, r, s0)) && isnan(cell(&ta, r, f0)), "row %d: n_strong0 %g", r,
                        cell(&ta, r, s0));
          continue;
        }
        for (int k = 0; k < S5_N; k++)
          DX_EXPECT_MSG(isfinite(cell(&ta, r, 43 + k)), "row %d: %s = %g", r, S5_COLS[k],
                        cell(&ta, r, 43 + k));
        DX_EXPECT(cell(&ta, r, f0) == fn0);
        DX_EXPECT(cell(&ta, r, s0) + cell(&ta, r, m0) + cell(&ta, r, w0) == cell(&ta, r, nc));
        DX_EXPECT_NEAR(cell(&ta, r, sh) + cell(&ta, r, sh + 1) + cell(&ta, r, sh + 2), 1.0, 1e-8);
        double th = cell(&ta, r, series_col(&ta, "theta_n_eq25"));
        DX_EXPECT(th >= 0 && th < 180);
      }
    }
    /* --from the confined checkpoint: the shearing rows of the full run */
    int rb = 0;
    for (int r = 0; r < ta.nrow && ok; r++) {
      if (cell(&ta, r, ph) != DX_PHASE_SHEARING) continue;
      if (rb >= tb.nrow) {
        dx_test_fail(__FILE__, __LINE__, "--from: %d rows, fewer than the full run's", tb.nrow);
        break;
      }
      for (int k = 0; k < ta.ncol; k++)
        if (!same_value(cell(&ta, r, k), cell(&tb, rb, k))) {
          dx_test_fail(__FILE__, __LINE__, "--from: row %d %s = %.10g, the full run's %.10g", rb,
                       ta.name[k], cell(&tb, rb, k), cell(&ta, r, k));
          ok = 0;
          break;
        }
      rb++;
    }
    DX_EXPECT_INT(rb, tb.nrow);
    /* --resume mid-shearing: the same rows, the fixed classes equal or unknown */
    DX_EXPECT_INT(tc.nrow, ta.nrow);
    int unknown = 0;
    for (int r = 0; r < ta.nrow && r < tc.nrow; r++)
      for (int k = 0; k < ta.ncol; k++) {
        double x = cell(&ta, r, k), y = cell(&tc, r, k);
        int fixed = k == f0 || k == s0 || k == m0 || k == w0 || (k >= sh && k < sh + 3);
        if (same_value(x, y)) continue;
        if (fixed && isnan(y)) {
          unknown++;
          continue;
        }
        dx_test_fail(__FILE__, __LINE__, "--resume: row %d %s = %.10g, the straight run's %.10g", r,
                     ta.name[k], y, x);
        r = ta.nrow;
        break;
      }
    if (unknown) fprintf(stderr, "  --resume mid-shearing: %d fixed-threshold values unknown (NaN)\n", unknown);
  }
  free(ta.v), free(tb.v), free(tc.v);
  snprintf(p, sizeof p, "rm -rf %s %s %s", a, b, c);
  DX_EXPECT(system(p) == 0);
}
