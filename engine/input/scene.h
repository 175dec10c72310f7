/* The validated scene: what dx_scene_load produces and dx_world_create
 * consumes.  Every field has a documented default (docs/scene-format.md);
 * units are SI.  The loader (engine/input/scene.c) fills every field, so the
 * engine never sees a missing value. */
#ifndef DX_ENGINE_SCENE_H
#define DX_ENGINE_SCENE_H

#include <stdbool.h>
#include <stdint.h>

#include "dexfem/dexfem.h"
#include "kernels/kernels.h"

#define DX_MAX_MATERIALS 16
#define DX_MAX_GRADATION 32

typedef struct dx_material {
  char name[32];
  double density;       /* kg/m^3 (default 2500, Table 3) */
  double kn, ks;        /* contact stiffness, N/m (default 2e7, Table 3) */
  double mu;            /* particle-particle friction (default 0.6) */
  double mu_wall;       /* wall-particle friction (default 0.4) */
  double damping;       /* local (Cundall) damping alpha in [0,1) (default 0.7) */
  double viscous;       /* contact viscous damping ratio in [0,1] (default 0) */
  /* fracture (XFEM), used only when breakage is enabled; Table 3 defaults */
  double young;         /* E, Pa (20e9) */
  double poisson;       /* nu (0.2) */
  double sigma_ci;      /* uniaxial compressive strength, Pa (30e6) */
  double m_i;           /* Hoek-Brown m_i (25) */
  double k_ic;          /* fracture toughness, Pa sqrt(m) (0.2e6) */
} dx_material;

/* How a kinematic particle (a wall) moves. */
typedef enum dx_motion {
  DX_MOTION_FIXED = 0,
  DX_MOTION_VELOCITY = 1, /* constant prescribed vx, vy, omega */
  DX_MOTION_SERVO = 2     /* velocity along `axis` set by the stress servo */
} dx_motion;

/* One polygon given explicitly, in world coordinates at t = 0. */
typedef struct dx_scene_body {
  int nverts;
  double vx[DX_MAX_VERTS], vy[DX_MAX_VERTS]; /* world frame, normalized to CCW */
  double vel[3];        /* vx, vy (m/s), omega (rad/s) */
  int material;
  bool kinematic;       /* true for walls */
  dx_motion motion;
  uint32_t group;       /* wall group id: walls moved together (0 = none) */
  char name[32];        /* walls: "bottom", "top", ... (for the protocol) */
} dx_scene_body;

/* Random convex angular polygons (the paper's 20 shapes). */
typedef struct dx_generator {
  bool enabled;
  int64_t count;        /* number of particles */
  int shapes;           /* number of distinct base shapes (20) */
  int min_verts, max_verts; /* vertex count range per shape (4..8) */
  double aspect_min;    /* min ratio of minor to major axis (0.5) */
  /* gradation curve: sizes (m, increasing) and percent passing by mass */
  int ngrad;
  double grad_size[DX_MAX_GRADATION], grad_pass[DX_MAX_GRADATION];
  double region[4];     /* xmin, ymin, xmax, ymax of the placement region (m) */
  uint64_t seed;
  int material;
  /* base shapes the scene gives (generator.shapes_file or shape_polygons):
   * nuser_shapes polygons, counter-clockwise, in the units given (the
   * generator scales each to the sizes it samples); 0 = random shapes.
   * Polygon s is user_x, user_y[user_begin[s] .. user_begin[s + 1] - 1].
   * Owned by the scene (freed by dx_scene_destroy). */
  int nuser_shapes;
  int32_t *user_begin;
  double *user_x, *user_y;
} dx_generator;

/* Servo on a wall group: drives its velocity along axis so that the stress
 * it measures tracks target. */
typedef struct dx_servo {
  bool enabled;
  uint32_t group;
  int axis;             /* 0 = x, 1 = y */
  double target;        /* Pa (2e6) */
  double gain;          /* (m/s)/Pa; 0 = derived from the wall stiffness */
  double vmax;          /* m/s cap on the wall speed */
  double tolerance;     /* relative, for "reached" (0.02) */
} dx_servo;

/* The direct shear protocol (paper section 4). */
typedef struct dx_shear {
  bool enabled;
  double length, height;   /* box inside, m (18, 9) */
  double wall_thickness;   /* m */
  double gap;              /* vertical gap between the two halves, m */
  double compaction_stress;/* hydrostatic stress of compaction, Pa */
  double balance_tol;      /* out-of-balance force ratio to end relaxation */
  double sigma_v;          /* confinement, Pa (2e6) */
  double rld_rate;         /* RLD per second of simulated time (the paper's 0.005 is per "cycle"; see docs) */
  double rld_end;          /* 0.18 */
  double block_travel;     /* RLD the end blocks cover at least (0.25): the box's
                              geometry, and so the prepared sample, does not
                              depend on rld_end up to it */
  double target_void_ratio;/* 0.2 (<= 0: do not adjust) */
  double void_ratio_tol;   /* 0.01 */
  double output_rld;       /* row interval in RLD (0.001) */
  double inertial_max;     /* quasi-static limit on the inertial number */
  double compaction_widening;   /* generation box length / L (>= 1): the side walls start this far
                                   apart and close to x = 0 and x = L during compaction */
  double compaction_friction_max; /* upper end of the compaction friction search (>= mu) */
  double compaction_friction_start; /* friction of the first preparation; < 0: mu */
} dx_shear;

/* contact.ghost_margin's default (skins): the scene reader's, and that of
 * the scenes tests and benchmarks build without it */
#define DX_SCENE_GHOST_MARGIN 3.0

typedef struct dx_breakage {
  bool enabled;
  int64_t interval;     /* xfem.interval: steps between fracture checks */
  double mesh_size;     /* target element size, fraction of particle size */
  double min_size;      /* fragments smaller than this (m) are unbreakable */
  double mass_floor_size; /* a fragment of equal-area diameter d below this (m) has density
                             scaled by (this / d)^2, mass and inertia alike; 0: off */
  double flaw_length;   /* xfem.flaw_length: initiated flaw, m; 0 = 2 l of the rock */
  double growth_length; /* xfem.growth_length: crack increment, fraction of particle size */
  double skip_tolerance; /* xfem.skip_tolerance: a check whose load vector moved by at most
                            this fraction since its quiet last solve is skipped; 0: never */
} dx_breakage;

typedef struct dx_output {
  char dir[512];        /* results folder ("" = results/<scene name>) */
  int64_t interval;     /* steps between series rows when no protocol */
  int64_t snapshot_interval; /* steps between snapshots (0 = only at marks) */
  bool vtk;             /* write .vtp/.pvd */
  bool figures;         /* call tools/plot at the end */
} dx_output;

struct dx_scene {
  char path[512];       /* file it came from */
  char name[128];       /* scene name (default: file stem) */
  int nmaterials;
  dx_material materials[DX_MAX_MATERIALS];
  int nbodies;
  dx_scene_body *bodies;  /* explicit particles and walls, malloc'ed */
  dx_generator gen;
  int nservos;
  dx_servo servos[4];
  dx_shear shear;
  dx_breakage breakage;
  dx_output output;
  double gravity[2];      /* m/s^2 (0, 0): no gravity stage when zero */
  double dt_safety;       /* dt = safety * min sqrt(m/k) (0.1) */
  double dt;              /* fixed dt if > 0, else derived */
  double skin;            /* broad phase box inflation, m (0 = 0.1 * mean radius) */
  double ghost_margin;    /* contact.ghost_margin: over MPI ranks, ghosts are chosen with
                             boxes this many skins wider (DX_SCENE_GHOST_MARGIN); results do
                             not depend on it */
  double thickness;       /* out-of-plane, m (1) */
  dx_contact_law law;     /* "poly" (default) | "energy" */
  bool contact_cache;     /* contact.cache: the narrow phase's memory of persisting
                             contacts (true); results are bitwise the same either way */
  double overlap_tol;     /* initial overlap allowed, fraction of area (1e-3) */
  bool resolve_overlaps;  /* push initial overlaps apart instead of failing */
  int64_t steps;          /* steps to run when no protocol (0) */
  double duration;        /* or simulated time to run (s) */
  uint64_t seed;
  int threads;            /* 0 = OpenMP default */
  void *json;             /* the resolved scene as a cJSON tree (owned) */
};

/* dx_scene_load from a text in memory (tests, generated scenes); `name`
 * stands for the file in messages and gives the default scene name. */
dx_status dx_scene_parse(const char *name, const char *text, const char *const *overrides,
                         int n_overrides, dx_scene **out, dx_error *err);

#endif
