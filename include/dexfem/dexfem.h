/* dexfem: DEM of breakable convex polygons with XFEM fracture.  Public API.
 *
 * Conventions: every function that can fail returns a dx_status and, when the
 * caller passes a dx_error, fills it with a message that names what was wrong
 * (file, key, particle id, value).  The library never prints to stdout and
 * never exits.  Objects come in create/destroy pairs; destroy accepts NULL.
 * All physical quantities are SI (m, kg, s, N, Pa); 2D bodies have a unit
 * out-of-plane thickness unless the scene says otherwise. */
#ifndef DEXFEM_DEXFEM_H
#define DEXFEM_DEXFEM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define DX_VERSION_MAJOR 0
#define DX_VERSION_MINOR 1
#define DX_VERSION_PATCH 0
#define DX_VERSION_STRING "0.1.0"
/* The version of this interface: bumped whenever a declaration or a public
 * struct changes incompatibly.  It is the shared library's soversion
 * (libdexfem.so.DX_API_VERSION, read from this line by meson.build), so a
 * program built against one interface never loads another. */
#define DX_API_VERSION 2

typedef enum dx_status {
  DX_OK = 0,
  DX_ERR_IO,          /* a file could not be opened, read or written */
  DX_ERR_PARSE,       /* malformed JSON or text */
  DX_ERR_SCENE,       /* a scene value broke a rule (range, type, unknown key) */
  DX_ERR_GEOMETRY,    /* non-convex, degenerate or overlapping polygons */
  DX_ERR_NOMEM,       /* allocation failed */
  DX_ERR_NUMERIC,     /* NaN/inf appeared, or a factorization failed */
  DX_ERR_CHECKPOINT,  /* damaged, truncated or mismatched checkpoint */
  DX_ERR_UNSUPPORTED, /* a feature this build does not have */
  DX_ERR_INTERRUPTED, /* the run was stopped by a signal */
  DX_ERR_INTERNAL,    /* a bug: please report */
  DX_ERR_ARGUMENT     /* a caller's argument was invalid (NULL object, negative count) */
} dx_status;

#define DX_ERROR_MESSAGE_MAX 1024

/* Filled by failing calls.  message is always NUL-terminated. */
typedef struct dx_error {
  dx_status status;
  char message[DX_ERROR_MESSAGE_MAX];
} dx_error;

const char *dx_status_name(dx_status s);
const char *dx_version(void);
/* DX_API_VERSION of the library actually loaded (a program loading the
 * library at run time, e.g. through ctypes, checks it against its own). */
int dx_api_version(void);

/* SIMD level used by the fast kernels.  DX_SIMD_AUTO picks the best the CPU
 * has; the environment variable DX_SIMD=none|avx2|avx512 overrides it. */
typedef enum dx_simd_level {
  DX_SIMD_AUTO = -1,
  DX_SIMD_NONE = 0, /* fast kernels with one lane (scalar fallback) */
  DX_SIMD_AVX2 = 1,
  DX_SIMD_AVX512 = 2
} dx_simd_level;

/* Selects the SIMD level; a level the CPU or the build lacks is refused.
 * The level is the one process-wide setting of the library: it applies to
 * every simulation at once (each level gives the same results bit for bit,
 * so changing it between steps changes speed, not trajectories). */
dx_status dx_simd_set(dx_simd_level level, dx_error *err);
dx_simd_level dx_simd_get(void);
const char *dx_simd_name(dx_simd_level level);

/* ---- scenes --------------------------------------------------------- */
typedef struct dx_scene dx_scene;

/* Loads and validates a scene file (JSON, comments allowed).  overrides are
 * "key.path=value" strings applied before validation, as with --set. */
dx_status dx_scene_load(const char *path, const char *const *overrides,
                        int n_overrides, dx_scene **out, dx_error *err);
void dx_scene_destroy(dx_scene *scene);
/* The resolved scene (every default filled in) as a JSON text, malloc'ed;
 * the caller frees it. */
dx_status dx_scene_to_json(const dx_scene *scene, char **json, dx_error *err);

/* ---- world ---------------------------------------------------------- */
typedef struct dx_world dx_world;

/* The bare DEM world of a scene without a protocol or breakage (those need
 * dx_sim_create: DX_ERR_UNSUPPORTED here). */
dx_status dx_world_create(const dx_scene *scene, dx_world **out, dx_error *err);
void dx_world_destroy(dx_world *world);
/* Advances n steps of the pipeline. */
dx_status dx_world_step(dx_world *world, int64_t n, dx_error *err);
/* FNV-1a hash of the dynamic state (poses, velocities, contact history):
 * equal hashes mean bitwise-equal states. */
uint64_t dx_world_hash(const dx_world *world);
double dx_world_time(const dx_world *world);     /* s */
double dx_world_dt(const dx_world *world);       /* s */
size_t dx_world_particle_count(const dx_world *world);
size_t dx_world_contact_count(const dx_world *world);

/* ---- simulation ----------------------------------------------------- */
/* A world with what acts on it from above: the scene's loading protocol
 * (the shear box) and the breakage state.  This is what `dexfem run` runs;
 * a scene with a shear box or breakage needs it (dx_world_create refuses
 * such a scene, whose walls would never move).
 *
 * Threads: a simulation is used by one thread at a time (any thread; calls
 * on one simulation must not overlap), except dx_sim_request_stop, which
 * any thread or a signal handler may call at any time.  Two simulations
 * share no state and may run on two threads at once; each gives the
 * trajectory it would give alone.  The one process-wide setting is the
 * SIMD level (dx_simd_set).  The steps use OpenMP with the calling thread's
 * setting (OMP_NUM_THREADS, omp_set_num_threads); the results do not depend
 * on the thread count.  The scene's `threads` key sizes the fracture
 * workers; `dexfem run` also applies it to OpenMP, the library does not.
 * Scenes may be loaded on several threads at once; cJSON, the parser,
 * records its last parse error in a process-wide variable then (dexfem
 * never reads it: its messages come from its own parse state). */
typedef struct dx_sim dx_sim;

/* Creates the simulation of a scene (the shear box's walls and generated
 * sample, the breakage state); the scene must outlive it.  Nothing has
 * stepped yet (step 0); the generation (below) starts at 1.  Errors:
 * DX_ERR_SCENE (e.g. the generator cannot place its particles),
 * DX_ERR_GEOMETRY (bodies overlapping at the start), DX_ERR_NOMEM. */
dx_status dx_sim_create(const dx_scene *scene, dx_sim **out, dx_error *err);
void dx_sim_destroy(dx_sim *sim);

/* The phases of a loading protocol, in order; a scene without a shear box
 * is in DX_PHASE_FREE throughout, and a shear test ends in it. */
typedef enum dx_phase {
  DX_PHASE_GENERATION = 0,
  DX_PHASE_COMPACTION = 1,
  DX_PHASE_RELAXATION = 2,
  DX_PHASE_CONFINEMENT = 3,
  DX_PHASE_SHEARING = 4,
  DX_PHASE_FREE = 5
} dx_phase;

/* Advances n >= 0 steps (each one dx_sim_step_once of the engine: the
 * protocol, the DEM step, fracture when due), whatever the protocol's
 * phase; the row callback (below) is called for every row that falls due.
 * Errors: DX_ERR_INTERRUPTED when a stop was requested (the steps before it
 * are kept), DX_ERR_NUMERIC for an unstable state, DX_ERR_ARGUMENT for n < 0. */
dx_status dx_sim_step(dx_sim *sim, int64_t n, dx_error *err);

/* dx_sim_run's until_rld meaning "to the end of the protocol". */
#define DX_RLD_END (-1.0)
/* Runs the protocol until the first step at which the shearing phase has
 * reached the relative lateral displacement until_rld (a fraction of the
 * box length: 0.05 = 5 %), or to its end (until_rld < 0: DX_RLD_END, or an
 * RLD past shear_box.rld_end).  These are the very steps of `dexfem run`,
 * so a run to the end has its final state (dx_world_hash) and its series
 * rows; a call after the end returns DX_OK at once.  A scene without a
 * shear box runs to time.steps (or time.duration) with DX_RLD_END, and
 * refuses any other until_rld (DX_ERR_UNSUPPORTED).  Other errors as
 * dx_sim_step's. */
dx_status dx_sim_run(dx_sim *sim, double until_rld, dx_error *err);

/* Asks the running (or the next) dx_sim_step, dx_sim_run or
 * dx_sim_run_results of sim to stop: each checks at every step (the first
 * two before it, the results run after it and its row) and returns
 * DX_ERR_INTERRUPTED, and the request is used up then.  Safe from any
 * thread and from a signal handler (one lock-free atomic store). */
void dx_sim_request_stop(dx_sim *sim);

/* Counts the calls that may reallocate the engine's buffers: every step
 * (contacts are rebuilt, particles split) and dx_sim_restore.  A view
 * (below) made at generation g is valid while dx_sim_generation is still
 * g; after that its pointers may point to freed memory. */
uint64_t dx_sim_generation(const dx_sim *sim);

/* The simulation's world, for the dx_world_* queries (dx_world_hash,
 * dx_world_time...); owned by sim, valid until dx_sim_destroy. */
const dx_world *dx_sim_world(const dx_sim *sim);

/* Where the simulation stands, after the last step. */
typedef struct dx_sim_state {
  int64_t step;
  double time, dt;          /* s */
  dx_phase phase;
  double rld;               /* relative lateral displacement, fraction (shearing; 0 before) */
  double tau;               /* shear stress on the shear plane (Pa) */
  double sigma_v;           /* vertical stress on the top wall (Pa, compression +) */
  double box_length, box_height; /* inside of the box (m) */
  bool finished;            /* the protocol (or the free run) has ended */
  uint64_t generation;
  size_t particles, contacts; /* walls included */
} dx_sim_state;
/* Before the first step the protocol's values are 0 and phase is
 * DX_PHASE_FREE (it becomes the first phase with the first step). */
void dx_sim_get_state(const dx_sim *sim, dx_sim_state *out);

/* ---- read-only views of the engine's buffers ---------------------- */
/* A view is a struct of pointers into the simulation's own arrays (no
 * copies), with their length and the generation it was made at.  The
 * arrays are owned by sim and must not be written.  A view is valid until
 * the generation changes (the next step or restore) or sim is destroyed;
 * compare view.generation with dx_sim_generation before reading an old one.
 * An empty array may be NULL. */

/* particle flags (the flags arrays) */
#define DX_PARTICLE_WALL 0x01u      /* kinematic: moved by prescription (walls) */
#define DX_PARTICLE_SERVO 0x02u     /* a wall whose velocity a servo sets */
#define DX_PARTICLE_BREAKABLE 0x04u /* may crack */
#define DX_PARTICLE_CRACKED 0x08u   /* has a crack */
#define DX_PARTICLE_FRAGMENT 0x10u  /* born from a break */
#define DX_PARTICLE_UPPER 0x20u     /* in the moving upper half of the shear box */

/* Particles (walls included: see flags), index k = 0 .. count-1; the order
 * may change when a particle breaks (id is the stable name). */
typedef struct dx_particles_view {
  uint64_t generation;
  size_t count;
  const double *x, *y, *theta;     /* centroid (m), orientation (rad) */
  const double *vx, *vy, *omega;   /* m/s, rad/s */
  const double *fx, *fy, *torque;  /* resultant of the last step's contacts (N, N m) */
  const double *mass, *inertia;    /* kg, kg m^2 (per the scene's thickness) */
  const double *area, *radius;     /* m^2; bounding radius about the centroid (m) */
  const int32_t *id;               /* stable id; fragments get new ones */
  const int32_t *parent;           /* id broken from, -1 for an original */
  const int32_t *material;         /* index into the scene's materials */
  const int32_t *group;            /* wall group (walls moved together), 0 for particles */
  const uint32_t *flags;           /* DX_PARTICLE_* */
  /* vertices of particle k: vert_begin[k] .. vert_begin[k] + vert_count[k] - 1
   * (counter-clockwise) into the vertex arrays; blocks may have gaps */
  const int32_t *vert_begin, *vert_count;
  size_t vertex_count;
  const double *lx, *ly;           /* body frame, centroid at the origin (m): exact with x, y, theta */
  const double *wx, *wy;           /* world frame as the last step's contact detection saw it
                                      (m): the poses before that step's integration */
} dx_particles_view;
void dx_sim_particles(const dx_sim *sim, dx_particles_view *out);

/* Contacts, sorted by (i, j), i < j; n points from i to j, the force on j is
 * fn n + ft t with t = (-ny, nx), i receiving the opposite. */
typedef struct dx_contacts_view {
  uint64_t generation;
  size_t count;
  const int32_t *i, *j;            /* particle indices (of the particles view) */
  const double *nx, *ny;           /* unit normal */
  const double *px, *py;           /* application point of the force (m) */
  const double *area;              /* overlap area (m^2); 0: no overlap this step */
  const double *chord;             /* chord length (m) */
  const double *fn, *ft;           /* normal (>= 0) and tangential force (N) */
  const int32_t *age;              /* steps since the contact formed */
  const uint8_t *slip;             /* 1 when ft hit the Coulomb limit */
} dx_contacts_view;
void dx_sim_contacts(const dx_sim *sim, dx_contacts_view *out);

/* Crack polylines in world coordinates.  The engine keeps cracks in each
 * particle's body frame; the world-frame lines are computed on the first
 * call of a generation into a buffer sim owns (later calls of the same
 * generation return the same pointers).  All empty without breakage. */
typedef struct dx_cracks_view {
  uint64_t generation;
  size_t count;                    /* lines */
  size_t point_count;
  const size_t *offset;            /* count + 1: line l is points offset[l] .. offset[l+1]-1
                                      (NULL when there are no lines) */
  const int32_t *particle;         /* per line: the cracked particle's id */
  const double *x, *y;             /* points (m) */
} dx_cracks_view;
/* Errors: DX_ERR_NOMEM. */
dx_status dx_sim_cracks(dx_sim *sim, dx_cracks_view *out, dx_error *err);

/* The fragments: the particles whose flags have DX_PARTICLE_FRAGMENT,
 * parent[k] naming the particle they broke from, and the breakage totals
 * of the series (cracked_pct, broken_pct, n_fragments). */
typedef struct dx_fragments_view {
  uint64_t generation;
  size_t count;                    /* particles (the arrays' length) */
  const int32_t *id, *parent;      /* as in dx_particles_view */
  const uint32_t *flags;
  int64_t fragments;               /* fragments in the world now */
  double cracked_pct, broken_pct;  /* % of the original particles cracked, broken */
} dx_fragments_view;
void dx_sim_fragments(const dx_sim *sim, dx_fragments_view *out);

/* ---- series --------------------------------------------------------- */
/* The columns of series.csv (docs/output-format.md): their number and the
 * name of column k (NULL out of range; static strings). */
int dx_series_ncolumns(void);
const char *dx_series_column(int k);
/* The row of the current state (the values series.csv would get now) into
 * values[0 .. n-1]; n >= dx_series_ncolumns() (DX_ERR_ARGUMENT otherwise).
 * Errors: DX_ERR_NOMEM. */
dx_status dx_sim_series_row(const dx_sim *sim, double *values, size_t n, dx_error *err);

/* Called after each step that ends with a series row (every output RLD
 * while shearing, output.interval steps in a free run, and the start row of
 * a free run), by dx_sim_step, dx_sim_run and dx_sim_run_results alike:
 * values (ncolumns of them, valid during the call) is the row, sim the
 * simulation, whose views the callback may read; it may call
 * dx_sim_request_stop, but must not step, restore or destroy sim. */
typedef void (*dx_row_fn)(void *user, dx_sim *sim, const double *values, int ncolumns);
/* Sets (fn NULL: clears) the row callback of sim. */
void dx_sim_set_row_callback(dx_sim *sim, dx_row_fn fn, void *user);

/* ---- checkpoints ---------------------------------------------------- */
/* Writes the whole dynamic state to path (docs/direct-shear.md,
 * "Checkpoints"): PATH.tmp, then renamed, so path is never a partial file.
 * Errors: DX_ERR_IO. */
dx_status dx_sim_checkpoint(const dx_sim *sim, const char *path, dx_error *err);
/* Restores a checkpoint of a simulation of the same scene; the continuation
 * is then bitwise the one of the simulation that wrote it.  A damaged,
 * truncated, foreign, newer or other-scene file is refused
 * (DX_ERR_CHECKPOINT, naming the file and what is wrong) before any state
 * changes.  Advances the generation. */
dx_status dx_sim_restore(dx_sim *sim, const char *path, dx_error *err);

/* ---- a whole run with its results folder (`dexfem run`) -------------- */
typedef struct dx_progress {
  const char *phase;    /* "compaction", "shearing", "run", ..., "done" */
  double rld;           /* shearing only, fraction */
  double fraction;      /* of the whole run, 0..1 (estimate) */
  double steps_per_s;
  double eta_s;         /* estimated seconds left (< 0: unknown) */
  int64_t step;
  /* of the current phase (named by phase), 0..1, never decreasing within
   * it; fraction never decreases either (a new preparation attempt goes
   * back to compaction: phase_fraction restarts, fraction holds) */
  double phase_fraction;
} dx_progress;

typedef void (*dx_progress_fn)(void *user, const dx_progress *p);

typedef struct dx_run_options {
  const char *out_dir;      /* NULL: scene output.dir, or results/<name> */
  const char *from;         /* checkpoint to start from, or NULL */
  dx_progress_fn progress;  /* may be NULL */
  void *progress_user;
  double progress_interval; /* s of wall time between progress calls (0: every step; < 0: 1 s) */
  const char *command_line; /* recorded in run.json; may be NULL */
  /* Continue an interrupted run in out_dir from its checkpoint-last.dxc:
   * series rows and snapshots after the checkpoint are dropped, the rest
   * kept, and the run goes on as if it had not stopped.  Without a
   * checkpoint there yet (stopped before its first one, or no folder) the run
   * starts from the beginning, first removing the files of that run's
   * (dx_run_options.force's list); a folder with run.json and no checkpoint
   * is refused, and so is one whose checkpoint is the end of the test (a
   * finished shear run: DX_ERR_ARGUMENT, nothing in it changed; `from` such
   * a checkpoint is refused the same way). */
  bool resume;
  /* Set (to nonzero) by the caller, e.g. from a signal handler, to stop the
   * run cleanly (as dx_sim_request_stop does): checkpoint-last.dxc is
   * written and the run returns DX_ERR_INTERRUPTED.  May be NULL. */
  volatile int *stop;
  /* out_dir holds another run (run.json, series.csv, checkpoint-*.dxc or
   * snapshots/): false refuses to start (DX_ERR_ARGUMENT, naming the
   * folder); true first removes the files a run writes there (only those:
   * docs/output-format.md, "The results folder"). */
  bool force;
  /* What made the run, recorded in out_dir/run-args.json at a fresh start
   * (so `dexfem run --resume --out DIR` can find them): the scene file and
   * the --set overrides (nsets of them).  May be NULL / 0. */
  const char *scene_path;
  const char *const *sets;
  int nsets;
} dx_run_options;

typedef struct dx_run_summary {
  char out_dir[1024];
  int64_t steps;
  double wall_s;
  size_t rows, snapshots;
  /* steps made by this call (steps counts from step 0: a run started from
   * a checkpoint or resumed began part way) */
  int64_t steps_run;
} dx_run_summary;

/* Runs sim from where it stands (or from opt->from, or resumed) to the end
 * of its protocol or free run, writing the results folder as `dexfem run`
 * does (series.csv, snapshots, checkpoints, gradation.csv, then run.json
 * last; a failed run leaves no run.json).  sum (may be NULL) gets what was
 * written.  Stops on dx_sim_request_stop(sim) or *opt->stop, after writing
 * checkpoint-last.dxc (DX_ERR_INTERRUPTED, naming it).  Errors: DX_ERR_IO
 * for the folder, DX_ERR_CHECKPOINT for opt->from or a resume, and
 * dx_sim_step's; DX_ERR_ARGUMENT for a folder holding another run (see
 * force).  Every check is made before the folder is created or changed, so
 * a failed start leaves an existing folder as it was and no new folder. */
dx_status dx_sim_run_results(dx_sim *sim, const dx_run_options *opt, dx_run_summary *sum,
                             dx_error *err);
/* dx_sim_create, dx_sim_run_results and dx_sim_destroy in one call. */
dx_status dx_run_scene(const dx_scene *scene, const dx_run_options *opt, dx_run_summary *sum,
                       dx_error *err);

/* ---- a job over MPI ranks (docs/scale-out.md) ---------------------------
 * A program run by `mpirun -np N` starts MPI once in main (dx_job_start,
 * then dx_job_end before it returns); every rank then calls the same
 * functions with the same scene.  In a build without MPI (meson option mpi)
 * or a job of one rank these are the one-process calls. */
dx_status dx_job_start(int *argc, char ***argv, dx_error *err);
void dx_job_end(void);
int dx_job_ranks(void); /* ranks of the job (1 without MPI) */
int dx_job_rank(void);  /* this process's, 0 .. dx_job_ranks() - 1 */
/* dx_run_scene over all ranks of the job, the scene's world split by
 * recursive coordinate bisection: rank 0 writes the results folder from the
 * gathered state (series.csv, snapshots, checkpoints, run.json with the
 * state hash and each rank's counters), the same bytes as a one-rank run;
 * opt->from and opt->resume read a checkpoint (of any rank count) on every
 * rank and split it as it lies, so the run ends as the uninterrupted one.
 * The progress callback runs on rank 0.  Collective.  With breakage the
 * fracture stage runs on every rank's copy of the whole world (the same
 * splits everywhere: docs/scale-out.md, "Breakage"). */
dx_status dx_run_scene_ranks(const dx_scene *scene, const dx_run_options *opt, dx_run_summary *sum,
                             dx_error *err);

#ifdef __cplusplus
}
#endif
#endif
