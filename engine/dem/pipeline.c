/* One bare DEM time step as a pipeline of stages.  Stages the scene does not
 * call for are skipped entirely (gravity when g = 0), and every stage's time
 * is recorded in the world's profile.  The fracture stage and the protocol
 * run around this step, from the simulation (engine/sim/sim.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/dem/contacts.h"
#include "base/error.h"
#include "engine/dem/world.h"

#define STAGE(w, name, body) DX_TIMED(&(w)->prof, name, body)

/* The wall group of kinematic particle k (NULL: none).  Wall groups are
 * few (<= 16): a linear search is cheapest. */
static dx_wall_group *group_of(dx_world *w, size_t k) {
  for (int g = 0; g < w->ngroups; g++)
    if ((uint32_t)w->p.group[k] == w->groups[g].id) return &w->groups[g];
  return NULL;
}

/* Kinematic particles take their group's prescribed velocity (set by the
 * protocol after the last step; nothing in this step's force stages reads
 * it, so it may be set before or after them). */
static void boundary_velocities(dx_world *w) {
  dx_particles *p = &w->p;
  for (size_t r = 0; r < w->nkin; r++) {
    const size_t k = (size_t)w->kin[r];
    const dx_wall_group *gr = group_of(w, k);
    if (!gr) continue;
    p->vx[k] = gr->vel[0];
    p->vy[k] = gr->vel[1];
    p->omega[k] = gr->vel[2];
  }
}

/* The contact force on each group, summed for the servo and the boundary
 * stress in id order (w->kin, the walls in id order, valid since the
 * step's contact check).  The integrator does not change forces, so this
 * may run before or after it. */
static void boundary_forces(dx_world *w) {
  for (int g = 0; g < w->ngroups; g++) w->groups[g].force[0] = w->groups[g].force[1] = 0;
  for (size_t r = 0; r < w->nkin; r++) {
    const size_t k = (size_t)w->kin[r];
    dx_wall_group *gr = group_of(w, k);
    if (!gr) continue;
    gr->force[0] += w->p.fx[k];
    gr->force[1] += w->p.fy[k];
  }
}

static void boundary(dx_world *w) {
  boundary_velocities(w);
  boundary_forces(w);
}

static dx_status check_finite(const dx_world *w, dx_error *err) {
  const dx_particles *p = &w->p;
  for (size_t k = 0; k < p->count; k++)
    if (!isfinite(p->x[k]) || !isfinite(p->y[k]) || !isfinite(p->vx[k]) || !isfinite(p->vy[k]) ||
        !isfinite(p->theta[k]) || !isfinite(p->omega[k]))
      return dx_error_set(err, DX_ERR_NUMERIC,
                          "particle %d: non-finite state at step %lld (x %g, y %g, vx %g, vy %g): "
                          "dt %g s may be too large for the stiffness",
                          p->id[k], (long long)w->step, p->x[k], p->y[k], p->vx[k], p->vy[k],
                          w->dt);
  /* A particle that moves by more than its bounding radius in one step
   * tunnels through walls and neighbours: the results would be finite but
   * meaningless, so the run stops. */
  for (size_t k = 0; k < p->count; k++) {
    if (p->flags[k] & DX_PF_KINEMATIC) continue;
    double step_len = hypot(p->vx[k], p->vy[k]) * w->dt;
    if (!(step_len > p->radius[k])) continue;
    /* what pushed it: its contact of largest normal force, as the force
     * kernel left it (a newborn contact's hold, an overlap with a short
     * chord under the poly law's K A / L, ...) */
    const dx_contacts *c = &w->c;
    int32_t best = -1;
    for (int32_t q = w->inc_off ? w->inc_off[k] : 0; w->inc_off && q < w->inc_off[k + 1]; q++) {
      int32_t m = w->inc_idx[q];
      if (best < 0 || c->fn[m] > c->fn[best]) best = m;
    }
    if (best < 0)
      return dx_error_set(err, DX_ERR_NUMERIC,
                          "particle %d moved %.3g m in one step at step %lld, more than its size "
                          "(%.3g m; area %.3g m^2): the state is unstable, non-finite soon (dt %g "
                          "s too large for the stiffness?); it has no contact",
                          p->id[k], step_len, (long long)w->step, p->radius[k], p->area[k], w->dt);
    int32_t o = c->i[best] == (int32_t)k ? c->j[best] : c->i[best];
    return dx_error_set(err, DX_ERR_NUMERIC,
                        "particle %d moved %.3g m in one step at step %lld, more than its size "
                        "(%.3g m; area %.3g m^2): the state is unstable, non-finite soon (dt %g s "
                        "too large for the stiffness?); its largest contact force: %.3g N with "
                        "particle %d (overlap %.3g m^2, chord %.3g m, age %d steps, held %.3g N)",
                        p->id[k], step_len, (long long)w->step, p->radius[k], p->area[k], w->dt,
                        c->fn[best], p->id[o], c->area[best], c->chord[best], c->age[best],
                        c->hold ? c->hold[best] : 0.0);
  }
  return DX_OK;
}

void dx_world_bond_forces(dx_world *w) {
  dx_particles *p = &w->p;
  const double n = DX_HOLD_RELEASE_STEPS;
  for (size_t q = 0; q < w->nbonds; q++) {
    const dx_bond *b = &w->bonds[q];
    if (b->age >= DX_HOLD_RELEASE_STEPS) continue;
    double r = (n - b->age) / n, fx = r * b->fx, fy = r * b->fy, m = r * b->m;
    /* on b: (fx, fy) at (px, py) and the couple m; on a the opposite (a
     * rank's share may hold one of the two: the other is -1) */
    if (b->b >= 0) {
      p->fx[b->b] += fx, p->fy[b->b] += fy;
      p->torque[b->b] += (b->px - p->x[b->b]) * fy - (b->py - p->y[b->b]) * fx + m;
    }
    if (b->a >= 0) {
      p->fx[b->a] -= fx, p->fy[b->a] -= fy;
      p->torque[b->a] -= (b->px - p->x[b->a]) * fy - (b->py - p->y[b->a]) * fx + m;
    }
  }
}

dx_status dx_world_add_bond(dx_world *w, const dx_bond *b, dx_error *err) {
  if (w->nbonds == w->bonds_cap) {
    size_t c = w->bonds_cap ? 2 * w->bonds_cap : 16;
    dx_bond *q = realloc(w->bonds, c * sizeof *q);
    if (!q) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (fragment bonds)");
    w->bonds = q, w->bonds_cap = c;
  }
  w->bonds[w->nbonds++] = *b;
  return DX_OK;
}

/* Ages the bonds and drops the spent ones (order kept: the forces are
 * summed in bond order). */
void dx_world_age_bonds(dx_world *w) {
  size_t m = 0;
  for (size_t q = 0; q < w->nbonds; q++) {
    w->bonds[q].age++;
    if (w->bonds[q].age < DX_HOLD_RELEASE_STEPS) w->bonds[m++] = w->bonds[q];
  }
  w->nbonds = m;
}

void dx_world_step_contacts(dx_world *w, size_t n) {
  const int ref = w->use_ref;
  dx_polys polys = {w->v.wx, w->v.wy, w->p.vert_begin, w->p.vert_count};
  dx_contact_params cp = dx_world_contact_params(w);
  /* the kernels run over c.count contacts: a shallow copy that ends at n
   * (the distributed world's own contacts come first) */
  dx_contacts c = w->c;
  c.count = n;
  /* With contact.cache the fast narrow phase starts from what it learned
   * last step, and by default runs in one pass with the law (the stage
   * "contact"; bitwise the same outputs as the two stages: kernels/kernels.h,
   * stages 3b and 3+4).  The reference kernels run as they are. */
  if (!ref && c.nkey && !w->two_pass) {
    STAGE(w, "contact", w->narrow_hits += dx_contact_pass_fast(&polys, &w->p, c.nkey, &w->ov, &cp, &c));
  } else {
    if (ref || !c.nkey)
      STAGE(w, "narrow", (ref ? dx_narrow_ref : dx_narrow_fast)(&polys, c.i, c.j, n, &w->ov));
    else
      STAGE(w, "narrow", w->narrow_hits += dx_narrow_cached_fast(&polys, c.i, c.j, n, c.nkey, &w->ov));
    STAGE(w, "forces", (ref ? dx_forces_ref : dx_forces_fast)(&w->p, &w->ov, &cp, &c));
  }
  w->narrow_pairs += n;
}

void dx_world_step_resultants(dx_world *w) {
  const int ref = w->use_ref;
  dx_incidence inc = {w->inc_off, w->inc_idx};
  STAGE(w, "reduce", (ref ? dx_reduce_ref : dx_reduce_fast)(&w->p, &w->c, &inc));
  if (w->nbonds) STAGE(w, "bonds", dx_world_bond_forces(w));
  if (w->has_gravity) STAGE(w, "gravity", dx_gravity_ref(&w->p, w->gravity[0], w->gravity[1]));
  STAGE(w, "boundary", boundary(w));
}

/* time, step and the walls' displacement, after the particles moved */
static void advance_clock(dx_world *w) {
  for (int g = 0; g < w->ngroups; g++) {
    w->groups[g].disp[0] += w->groups[g].vel[0] * w->dt;
    w->groups[g].disp[1] += w->groups[g].vel[1] * w->dt;
  }
  if (w->nbonds) dx_world_age_bonds(w);
  w->t += w->dt;
  w->step++;
}

void dx_world_step_advance(dx_world *w) {
  const int ref = w->use_ref;
  STAGE(w, "integrate", (ref ? dx_integrate_ref : dx_integrate_fast)(&w->p, w->dt, w->alpha));
  advance_clock(w);
}

/* Stages 5 and 6 of one world in one pass over each particle (kernels.h,
 * 5+6: the bits of the stages apart), unless fragment bonds add their
 * forces in between.  The walls' velocities are set before the pass and
 * their forces summed after it, which changes nothing (boundary_*). */
static void step_resultants_advance(dx_world *w) {
  if (w->nbonds) {
    dx_world_step_resultants(w);
    dx_world_step_advance(w);
    return;
  }
  dx_incidence inc = {w->inc_off, w->inc_idx};
  dx_advance_params a = {w->dt, w->alpha, w->has_gravity, w->gravity[0], w->gravity[1]};
  boundary_velocities(w);
  STAGE(w, "reduce+integrate",
        (w->use_ref ? dx_reduce_advance_ref : dx_reduce_advance_fast)(&w->p, &w->c, &inc, &a));
  STAGE(w, "boundary", boundary_forces(w));
  advance_clock(w);
}

void dx_world_step_transform(dx_world *w) {
  STAGE(w, "transform", w->use_ref ? dx_transform_ref(&w->p, &w->v) : dx_transform_fast(&w->p, &w->v));
}

dx_status dx_world_step_once(dx_world *w, dx_error *err) {
  dx_world_step_transform(w);
  if (dx_contacts_stale(w)) STAGE(w, "broad", DX_CHECK(dx_contacts_rebuild(w, err)));
  /* the id order the sums below run in (rebuilt with the contacts; this
   * only guards a caller that added particles without a rebuild) */
  if (w->order_n != w->p.count) DX_CHECK(dx_world_sort_ids(w, err));
  dx_world_step_contacts(w, w->c.count);
  step_resultants_advance(w);
  return DX_OK;
}

dx_status dx_world_check_finite(const dx_world *w, dx_error *err) {
  /* a cheap O(n) scan, every 256 steps; NaN must never travel silently
   * into results */
  if ((w->step & 255) == 0) return check_finite(w, err);
  return DX_OK;
}

dx_status dx_world_step(dx_world *w, int64_t n, dx_error *err) {
  for (int64_t k = 0; k < n; k++) {
    DX_CHECK(dx_world_step_once(w, err));
    DX_CHECK(dx_world_check_finite(w, err));
  }
  return check_finite(w, err);
}
