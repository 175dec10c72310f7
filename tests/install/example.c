/* A program outside the tree that uses the installed library through
 * pkg-config: load a scene, step, print the state hash. */
#include <stdio.h>

#include <dexfem/dexfem.h>

int main(int argc, char **argv) {
  if (argc < 2) return 2;
  dx_scene *scene = NULL;
  dx_world *world = NULL;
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
  return 0;
}
