/* A program outside the tree that uses the installed library through
 * pkg-config alone: a bare world stepped 100 times, then the small direct
 * shear scene run through its protocol to 1 % RLD, with the series rows
 * counted by the row callback and the particle positions read in place
 * through a view.
 * usage: example WORLD_SCENE SHEAR_SCENE */
#include <stdio.h>

#include <dexfem/dexfem.h>

static void count_row(void *user, dx_sim *sim, const double *values, int ncolumns) {
  (void)sim, (void)values, (void)ncolumns;
  ++*(int *)user;
}

int main(int argc, char **argv) {
  if (argc < 3) return 2;
  if (dx_api_version() != DX_API_VERSION) {
    fprintf(stderr, "example: built for API %d, loaded %d\n", DX_API_VERSION, dx_api_version());
    return 1;
  }
  dx_scene *scene = NULL, *shear = NULL;
  dx_world *world = NULL;
  dx_sim *sim = NULL;
  dx_error err = {0};
  if (dx_scene_load(argv[1], NULL, 0, &scene, &err) != DX_OK ||
      dx_world_create(scene, &world, &err) != DX_OK || dx_world_step(world, 100, &err) != DX_OK) {
    fprintf(stderr, "example: %s\n", err.message);
    return 1;
  }
  printf("dexfem %s: %zu particles, t = %g s, hash %016llx\n", dx_version(),
         dx_world_particle_count(world), dx_world_time(world),
         (unsigned long long)dx_world_hash(world));
  dx_world_destroy(world);
  dx_scene_destroy(scene);

  int rows = 0;
  if (dx_scene_load(argv[2], NULL, 0, &shear, &err) != DX_OK || dx_sim_create(shear, &sim, &err) != DX_OK) {
    fprintf(stderr, "example: %s\n", err.message);
    return 1;
  }
  dx_sim_set_row_callback(sim, count_row, &rows);
  if (dx_sim_run(sim, 0.01, &err) != DX_OK) {
    fprintf(stderr, "example: %s: %s\n", dx_status_name(err.status), err.message);
    return 1;
  }
  dx_sim_state st;
  dx_sim_get_state(sim, &st);
  dx_particles_view pv;
  dx_sim_particles(sim, &pv);
  /* the sample's mean height, from the engine's own arrays */
  double ysum = 0;
  size_t n = 0;
  for (size_t k = 0; k < pv.count; k++)
    if (!(pv.flags[k] & DX_PARTICLE_WALL)) ysum += pv.y[k], n++;
  int ok = st.phase == DX_PHASE_SHEARING && st.rld >= 0.01 && rows > 0 && n > 0 &&
           pv.generation == dx_sim_generation(sim);
  printf("shear: %lld steps to RLD %.4f, %d series rows, %zu particles with mean y %.4f m, "
         "tau %.4g Pa, hash %016llx\n",
         (long long)st.step, st.rld, rows, n, n ? ysum / (double)n : 0.0, st.tau,
         (unsigned long long)dx_world_hash(dx_sim_world(sim)));
  dx_sim_destroy(sim);
  dx_scene_destroy(shear);
  return ok ? 0 : 1;
}
