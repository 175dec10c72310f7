/* The read-only views of the public API: pointers into the simulation's
 * own arrays with their length and generation, no copies (the crack lines
 * excepted: they exist in world coordinates only as the cache here). */
#include <string.h>

#include "base/error.h"
#include "engine/sim/sim.h"

void dx_sim_particles(const dx_sim *sim, dx_particles_view *out) {
  memset(out, 0, sizeof *out);
  if (!sim) return;
  const dx_particles *p = &sim->w->p;
  const dx_vertices *v = &sim->w->v;
  out->generation = sim->generation;
  out->count = p->count;
  out->x = p->x, out->y = p->y, out->theta = p->theta;
  out->vx = p->vx, out->vy = p->vy, out->omega = p->omega;
  out->fx = p->fx, out->fy = p->fy, out->torque = p->torque;
  out->mass = p->mass, out->inertia = p->inertia;
  out->area = p->area, out->radius = p->radius;
  out->id = p->id, out->parent = p->parent, out->material = p->material, out->group = p->group;
  out->flags = p->flags;
  out->vert_begin = p->vert_begin, out->vert_count = p->vert_count;
  out->vertex_count = v->count;
  out->lx = v->lx, out->ly = v->ly, out->wx = v->wx, out->wy = v->wy;
}

void dx_sim_contacts(const dx_sim *sim, dx_contacts_view *out) {
  memset(out, 0, sizeof *out);
  if (!sim) return;
  const dx_contacts *c = &sim->w->c;
  out->generation = sim->generation;
  out->count = c->count;
  out->i = c->i, out->j = c->j;
  out->nx = c->nx, out->ny = c->ny, out->px = c->px, out->py = c->py;
  out->area = c->area, out->chord = c->chord;
  out->fn = c->fn, out->ft = c->ft;
  out->age = c->age, out->slip = c->slip;
}

dx_status dx_sim_cracks(dx_sim *sim, dx_cracks_view *out, dx_error *err) {
  memset(out, 0, sizeof *out);
  if (!sim) return dx_error_set(err, DX_ERR_ARGUMENT, "dx_sim_cracks: the simulation is NULL");
  if (sim->cracks_generation != sim->generation) {
    /* the lines of an older generation go now: views of them were stale */
    dx_crack_lines_free(&sim->cracks);
    sim->cracks_generation = 0;
    DX_CHECK(dx_breakage_crack_lines(sim->bk, sim->w, &sim->cracks, err));
    sim->cracks_generation = sim->generation;
  }
  const dx_crack_lines *l = &sim->cracks;
  out->generation = sim->generation;
  out->count = l->nlines;
  out->point_count = l->npoints;
  out->offset = l->offset, out->particle = l->particle;
  out->x = l->x, out->y = l->y;
  return DX_OK;
}

void dx_sim_fragments(const dx_sim *sim, dx_fragments_view *out) {
  memset(out, 0, sizeof *out);
  if (!sim) return;
  const dx_particles *p = &sim->w->p;
  out->generation = sim->generation;
  out->count = p->count;
  out->id = p->id, out->parent = p->parent, out->flags = p->flags;
  dx_breakage_stats(sim->bk, sim->w, &out->cracked_pct, &out->broken_pct, &out->fragments);
}
