/* The Box2D side of tools/box2d_compare.py: the pyramid of `bench step
 * --scene pyramid` and scenes/examples/pyramid-20.json (rows of 1 m boxes,
 * 1 cm apart in a row, 1 mm between rows, on a static ground box) stepped
 * by Box2D v3, timed, with its penetration.  Our code, compiled against the
 * user's Box2D checkout; nothing of Box2D is kept in this repository.
 *
 * usage: box2d_pyramid ROWS DURATION_S HZ SUBSTEPS [CONTACT_HERTZ]
 * One line of key=value on stdout:
 *   wall_s      seconds of b2World_Step calls only (the world's creation is
 *               not timed, as dexfem's run.json wall_s of a run with no
 *               output is nearly all stepping)
 *   steps       b2World_Step calls (each does SUBSTEPS substeps)
 *   pen_mean, pen_max   penetration in m: -separation of the manifold points
 *               with separation < 0, mean and largest, over the second half of
 *               the run sampled every step (settled state)
 *   top_drop    how far the top box sank from its start, m (a toppled
 *               pyramid shows as metres)
 * Box2D units are its own (m, kg, s); its density is per m^2, and the
 * penetration of its soft contact does not depend on the mass: 2500 kg/m^2 is
 * used to match dexfem's 2500 kg/m^3 x 1 m slice. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "box2d/box2d.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: box2d_pyramid ROWS DURATION_S HZ SUBSTEPS [CONTACT_HERTZ]\n");
    return 2;
  }
  const int rows = atoi(argv[1]);
  const double duration = atof(argv[2]);
  const float hz = (float)atof(argv[3]);
  const int substeps = atoi(argv[4]);
  b2WorldDef wd = b2DefaultWorldDef();
  wd.gravity = (b2Vec2){0.0f, -9.81f};
  wd.enableSleep = false; /* every box is stepped, as in dexfem */
  wd.workerCount = 1;
  if (argc > 5) wd.contactHertz = (float)atof(argv[5]);
  b2WorldId world = b2CreateWorld(&wd);

  const float pitch = 1.01f, lift = 1.001f;
  {
    b2BodyDef bd = b2DefaultBodyDef();
    float x1 = pitch * (float)rows + 2.0f;
    bd.position = (b2Pos){0.5f * (x1 - 2.0f), -0.5f};
    b2BodyId ground = b2CreateBody(world, &bd);
    b2Polygon box = b2MakeBox(0.5f * (x1 + 2.0f), 0.5f);
    b2ShapeDef sd = b2DefaultShapeDef();
    sd.material.friction = 0.6f;
    b2CreatePolygonShape(ground, &sd, &box);
  }
  const int n = rows * (rows + 1) / 2;
  b2BodyId *bodies = malloc(sizeof *bodies * (size_t)n);
  b2BodyDef bd = b2DefaultBodyDef();
  bd.type = b2_dynamicBody;
  b2ShapeDef sd = b2DefaultShapeDef();
  sd.density = 2500.0f;
  sd.material.friction = 0.6f; /* dexfem's mu */
  /* b2MakeBox rounds nothing (radius 0): a sharp 1 m square, as ours */
  b2Polygon box = b2MakeBox(0.5f, 0.5f);
  int nb = 0;
  float top_y0 = 0;
  for (int k = 0; k < rows; k++)
    for (int q = 0; q < rows - k; q++) {
      bd.position = (b2Pos){pitch * ((float)q + 0.5f * (float)k), 0.5005f + lift * (float)k};
      bodies[nb] = b2CreateBody(world, &bd);
      b2CreatePolygonShape(bodies[nb], &sd, &box);
      top_y0 = bd.position.y;
      nb++;
    }

  const int steps = (int)(duration * hz + 0.5);
  const float dt = 1.0f / hz;
  b2ContactData *cd = malloc(sizeof *cd * 64);
  double wall = 0, pen_sum = 0, pen_max = 0;
  long pen_n = 0;
  for (int s = 0; s < steps; s++) {
    double t0 = now();
    b2World_Step(world, dt, substeps);
    wall += now() - t0;
    if (2 * s < steps) continue;
    for (int b = 0; b < nb; b++) {
      int m = b2Body_GetContactData(bodies[b], cd, 64);
      for (int c = 0; c < m; c++) {
        /* each box-box contact is seen from both bodies: count it from A */
        b2BodyId a = b2Shape_GetBody(cd[c].shapeIdA);
        b2BodyId other = b2Shape_GetBody(cd[c].shapeIdB);
        if (!B2_ID_EQUALS(a, bodies[b]) && !B2_ID_EQUALS(other, bodies[b])) continue;
        if (!B2_ID_EQUALS(a, bodies[b]) && b2Body_GetType(a) == b2_dynamicBody) continue;
        for (int p = 0; p < cd[c].manifold.pointCount; p++) {
          double sep = cd[c].manifold.points[p].separation;
          if (sep < 0) {
            pen_sum += -sep, pen_n++;
            if (-sep > pen_max) pen_max = -sep;
          }
        }
      }
    }
  }
  b2Pos top = b2Body_GetPosition(bodies[nb - 1]);
  printf("rows=%d boxes=%d hz=%g substeps=%d contact_hertz=%g steps=%d wall_s=%.6f "
         "pen_mean=%.6g pen_max=%.6g top_drop=%.6g\n",
         rows, nb, (double)hz, substeps, (double)wd.contactHertz, steps, wall,
         pen_n ? pen_sum / (double)pen_n : 0.0, pen_max, (double)(top_y0 - (float)top.y));
  free(cd);
  free(bodies);
  b2DestroyWorld(world);
  return 0;
}
