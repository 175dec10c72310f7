/* The same scene gives the same state hash with 1 and 2 threads and with
 * every SIMD level: every kernel's per-item arithmetic is fixed, sums run in
 * a fixed order (CSR incidence), and the broad phase output is sorted. */
#include <omp.h>
#include <stdio.h>

#include "engine/dem/world.h"
#include "fixtures.h"
#include "harness.h"

/* ~600 mixed polygons dropped in a box under gravity: many contacts form,
 * slide and break within the run. */
static dx_scene *assembly(void) {
  dx_scene *s = fx_scene();
  s->gravity[1] = -9.81;
  s->materials[0].damping = 0.3;
  s->materials[0].viscous = 0.1;
  fx_wall(s, -1, -1, 15.5, 0, 1);
  fx_wall(s, -1, 0, 0, 30, 2);
  fx_wall(s, 14.5, 0, 15.5, 30, 3);
  uint64_t r = 7;
  for (int i = 0; i < 30; i++)
    for (int j = 0; j < 20; j++) {
      r = r * 6364136223846793005ull + 1442695040888963407ull;
      double u = (double)(r >> 11) * 0x1.0p-53;
      dx_scene_body *b = fx_ngon(s, 3 + (int)(u * 6), 0.25 + 0.1 * u, 0.5 + 0.7 * j, 0.4 + 0.7 * i, 6 * u);
      b->vel[0] = u - 0.5;
    }
  return s;
}

static uint64_t run_hash(int threads, dx_simd_level level, int steps, uint64_t *mid) {
  dx_scene *s = assembly();
  dx_error e = {0};
  dx_simd_set(level, NULL);
  omp_set_num_threads(threads);
  dx_world *w = NULL;
  if (fx_sim_create(s, &w, &e) != DX_OK) {
    dx_test_fail(__FILE__, __LINE__, "%s", e.message);
    fx_scene_free(s);
    return 0;
  }
  dx_world_step(w, steps / 2, &e);
  *mid = dx_world_hash(w);
  dx_world_step(w, steps - steps / 2, &e);
  uint64_t h = dx_world_hash(w);
  size_t nc = dx_world_contact_count(w);
  DX_EXPECT_MSG(nc > 400, "only %zu contacts: the case does not exercise contacts", nc);
  fx_destroy(w);
  fx_scene_free(s);
  return h;
}

DX_TEST(same_hash_for_threads_and_simd_levels) {
  uint64_t m0, m;
  uint64_t h0 = run_hash(1, DX_SIMD_NONE, 4000, &m0);
  for (int level = DX_SIMD_NONE; level <= (int)dx_simd_best(); level++)
    for (int t = 1; t <= 2; t++) {
      uint64_t h = run_hash(t, (dx_simd_level)level, 4000, &m);
      DX_EXPECT_MSG(h == h0 && m == m0, "simd %s, %d threads: hash %016llx, expected %016llx",
                    dx_simd_name((dx_simd_level)level), t, (unsigned long long)h, (unsigned long long)h0);
    }
  dx_simd_set(DX_SIMD_AUTO, NULL);
}

DX_TEST(hash_sees_a_different_state) {
  /* the hash must distinguish states: fewer steps give another hash */
  uint64_t m1, m2;
  uint64_t a = run_hash(2, DX_SIMD_AUTO, 4000, &m1);
  uint64_t b = run_hash(2, DX_SIMD_AUTO, 3998, &m2);
  DX_EXPECT(a != b);
  DX_EXPECT(m1 != a);
}
