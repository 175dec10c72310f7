/* The fracture module: XFEM of one convex polygon (a particle or a test
 * specimen) in its body frame.  Internal API, called by the DEM coupling, the
 * `sif` and `brazilian` commands and the fracture benchmark.
 *
 * Model (docs/xfem.md): linear triangles (CST), plane stress by default;
 * cracks are polylines; nodes whose support a crack cuts get the shifted
 * Heaviside enrichment, nodes near a tip the four shifted branch functions;
 * cut elements are integrated on sub-triangles; the system is assembled as
 * the upper triangle of a symmetric matrix and factored by CHOLMOD
 * (simplicial) — after a crack step only the Schur complement of the
 * enriched DOFs on the cached factor of the standard block (see Ls).  SIFs come from the interaction integral (domain form,
 * Westergaard auxiliary fields), propagation from the maximum circumferential
 * tensile stress criterion, initiation from Hoek-Brown.
 *
 * Units SI: m, N, Pa, Pa sqrt(m).  Stress is tension positive inside the
 * solver; the Hoek-Brown functions take compression positive, as rock
 * mechanics does.
 *
 * Ownership: a dx_xfem_worker owns one cholmod_common and is used by one
 * thread at a time; a dx_xfem_body owns its mesh, cracks, loads, matrix and
 * factor.  Any worker may solve any body (the factors are simplicial, the
 * Schur blocks plain arrays, and none keeps a pointer to the common). */
#ifndef DX_ENGINE_XFEM_H
#define DX_ENGINE_XFEM_H

#include <stdbool.h>
#include <stddef.h>

#include <suitesparse/cholmod.h>

#include "dexfem/dexfem.h"

/* ---- material and numerical options ------------------------------------ */
typedef struct dx_xfem_material {
  double E;           /* Young's modulus, Pa */
  double nu;          /* Poisson's ratio, in [0, 0.5) */
  double K_IC;        /* mode I fracture toughness, Pa sqrt(m) */
  double sigma_ci;    /* Hoek-Brown uniaxial compressive strength of intact rock, Pa */
  double m_i;         /* Hoek-Brown constant of intact rock */
  double thickness;   /* out-of-plane thickness, m */
  bool plane_strain;  /* false: plane stress (default) */
} dx_xfem_material;

typedef struct dx_xfem_options {
  double h;            /* target element size, m */
  double q_radius;     /* interaction-integral radius r_q in units of h (default 2.5) */
  double tip_radius;   /* branch enrichment of all nodes within tip_radius*h of a tip;
                          0 (default) = the nodes of the tip element only */
  double small_area;   /* drop a Heaviside node when one side of its cut support is
                          below this fraction of it (default 1e-4) */
  int tip_order;       /* Gauss points per direction on sub-triangles at a tip (default 6) */
  double growth;       /* crack increment in units of h (default 1) */
  double init_length;  /* length of an initiated crack, m; 0 (default) = one element, h.
                          A physical flaw length makes the split load of a Brazilian
                          disc independent of h (docs/xfem.md) */
  double q_crack;      /* the q radius of a tip is at most q_crack times the length of
                          its crack when the other end is a tip too, so the q domain
                          never holds the other tip (default 0.5; 0 = no limit) */
} dx_xfem_options;

void dx_xfem_options_default(dx_xfem_options *o);
/* Checks a material and options; the message names the field. */
dx_status dx_xfem_check_input(const dx_xfem_material *m, const dx_xfem_options *o,
                              dx_error *err);

/* ---- mesh (engine/xfem/xfem_mesh.c) ----------------------------------------- */
typedef struct dx_xfem_mesh {
  int nn, ne;
  double *x, *y;        /* node coordinates, m */
  int *tri;             /* 3 node indices per element, counter-clockwise */
  double *area;         /* element areas, m^2 */
  int *n2e_ptr, *n2e;   /* elements around each node (CSR) */
  /* point-location bins (dx_xfem_mesh_locate with tol DX_XFEM_LOCATE_TOL):
   * gnx x gny cells over the padded bounding boxes, each listing in
   * increasing order the elements whose padded box meets it; NULL: none
   * (the scan over all elements decides) */
  int gnx, gny;
  double gx0, gy0, gx1, gy1;  /* the box of all padded element boxes, m */
  double gsx, gsy;            /* cells per metre */
  int *gptr, *gidx;
} dx_xfem_mesh;

/* The tolerance every locate of the engine uses (relative to an element's
 * size), the one the bins are built for. */
#define DX_XFEM_LOCATE_TOL 1e-6

/* Fan from the centroid of a convex counter-clockwise polygon, each fan
 * triangle split regularly into m^2 triangles, m chosen so that no edge of
 * a fan triangle is cut into pieces longer than h. */
dx_status dx_xfem_mesh_polygon(const double *px, const double *py, int n, double h,
                               dx_xfem_mesh **out, dx_error *err);
/* Tensor-product grid through the given x lines and y lines (increasing),
 * each cell cut into two triangles along alternating diagonals, mirrored
 * about the middle lines so that a symmetric problem has a symmetric mesh
 * (exactly so when the cell counts are even). */
dx_status dx_xfem_mesh_grid(const double *xs, int nxs, const double *ys, int nys,
                            dx_xfem_mesh **out, dx_error *err);
/* Lines from a to b: spacing h_min inside [c - half, c + half], growing by
 * `ratio` per cell outside up to h_max.  Writes at most cap values to out,
 * returns the count (or -1 when cap is too small). */
int dx_xfem_graded_lines(double a, double b, double c, double half, double h_min,
                         double ratio, double h_max, double *out, int cap);
/* Rotates by angle (rad, about the origin), then translates. */
void dx_xfem_mesh_transform(dx_xfem_mesh *m, double angle, double tx, double ty);
dx_status dx_xfem_mesh_copy(const dx_xfem_mesh *m, dx_xfem_mesh **out, dx_error *err);
void dx_xfem_mesh_destroy(dx_xfem_mesh *m);
/* Element containing (x, y) within a relative tolerance tol (of the element
 * size), with its barycentric coordinates; -1 when outside the mesh. */
int dx_xfem_mesh_locate(const dx_xfem_mesh *m, double x, double y, double tol, double bary[3]);

/* ---- cracks and enrichment (engine/xfem/xfem_enrich.c) ----------------------- */
typedef struct dx_xfem_crack {
  int n, cap;
  double *x, *y;        /* polyline vertices, m (body frame) */
  bool tip[2];          /* end 0 / end n-1 is a tip inside the body;
                           false: that end lies on the boundary */
  bool held[2];         /* that tip met its own crack's path and may not grow (it is
                           kept, just short of it: closing the loop would cut off an
                           island, a part of the body with nothing holding it) */
} dx_xfem_crack;
/* Room for n vertices (DX_ERR_NOMEM leaves the crack as it was). */
dx_status dx_xfem_crack_reserve(dx_xfem_crack *k, int n);

enum { DX_ENR_HEAVISIDE = 1, DX_ENR_BRANCH = 2 };

typedef struct dx_xfem_enr {
  int kind;             /* DX_ENR_HEAVISIDE (2 DOFs) or DX_ENR_BRANCH (8 DOFs) */
  int crack, end;       /* which crack (and which end, for a branch) */
  int dof;              /* first of its DOFs */
} dx_xfem_enr;

/* Local frame of a crack tip: x1 along the crack, pointing out of it. */
typedef struct dx_xfem_tipframe {
  double x, y, c, s;    /* position, cos and sin of the direction */
} dx_xfem_tipframe;

/* One integration point of an element. */
typedef struct dx_xfem_gp {
  double x, y, w;       /* position, weight (area, m^2) */
} dx_xfem_gp;

/* ---- loads ------------------------------------------------------------- */
typedef struct dx_xfem_pload { double x, y, fx, fy; } dx_xfem_pload;         /* N */
typedef struct dx_xfem_traction { double x0, y0, x1, y1, tx, ty; } dx_xfem_traction; /* Pa */
typedef struct dx_xfem_fixed { int node; int comp; double value; } dx_xfem_fixed; /* comp 0 x, 1 y */

/* ---- the body ------------------------------------------------------------ */
typedef struct dx_xfem_body {
  int npoly;
  double *px, *py;              /* the convex polygon, counter-clockwise, body frame */
  dx_xfem_material mat;
  dx_xfem_options opt;
  dx_xfem_mesh *mesh;
  int ncrack, crack_cap;
  dx_xfem_crack *cracks;

  /* enrichment and quadrature: rebuilt when the cracks change */
  int *enr_ptr;                 /* nn+1: enrichments of each node */
  dx_xfem_enr *enr;
  int nenr_cap;
  int ndof;
  int *gp_ptr;                  /* ne+1 */
  dx_xfem_gp *gp;
  int ngp_cap;
  int *elem_cut;                /* per element: 1 if a crack cuts or touches it */

  /* loads */
  int npl, pl_cap; dx_xfem_pload *pl;
  int ntr, tr_cap; dx_xfem_traction *tr;
  int nfx, fx_cap; dx_xfem_fixed *fx;
  bool relief;                  /* inertia relief plus three minimal constraints */
  int hold[2];                  /* relief: node a (both components) and b (one); -1 auto */

  /* linear algebra */
  bool enr_valid;               /* enrichment matches the cracks */
  bool factor_valid;            /* L is the factor of the current K */
  bool bc_valid;                /* constrained DOF set matches the loads */
  int *dof_fix;                 /* per DOF: -1 free, else index into fix_val */
  double *fix_val;
  int nfix;
  double diag_scale;
  int ncpl, cpl_cap;            /* K_fc coupling (free row, fixed index, value) */
  int *cpl_i, *cpl_j; double *cpl_v;
  cholmod_sparse *K;
  cholmod_factor *L;
  double *u;                    /* displacement DOFs after a solve */
  double *f;                    /* load vector of the last solve, before inertia relief
                                   (dx_xfem_load_change compares with it) */
  int f_n;                      /* its length; 0: none for the current enrichment */
  bool quiet;                   /* the caller's mark (engine/breakage): its last solved
                                   check under f changed nothing (the skip may apply) */
  int uf_cap;                   /* capacity of u and f (DOFs) */
  bool solved;

  /* counters and last timings (s) */
  long n_analyze, n_factor, n_solve;
  double t_assemble, t_analyze, t_factor, t_solve;

  /* assembly caches, built on the first assembly for the mesh's geometry
   * (the mesh must not move afterwards; the body frame never does) */
  double *ke_plain;             /* 36 per element: stiffness of the unenriched element */
  int *kss_p, *kss_i;           /* the standard-DOF block of K (upper, CSC, 2nn columns):
                                   it never changes, since every element's standard
                                   block integrates a constant over the whole element */
  double *kss_x;
  int *nadj_ptr, *nadj;         /* nodes sharing an element with each node (itself too), CSR */
  int *node_order;              /* fill-reducing order of the nodes (AMD on the node graph) */
  int *perm;                    /* DOF order given to CHOLMOD (node order, a node's DOFs
                                   together), ndof of perm_cap */
  int perm_cap;
  int *scratch;                 /* assembly scratch, scratch_cap ints */
  size_t scratch_cap;
  double t_enrich;              /* last enrichment update (part of t_assemble), s */

  /* Schur-complement factorization (engine/xfem/xfem_assemble.c, docs/xfem.md).
   * The standard block K_ss never changes with the cracks (see kss_x), so it
   * is factored once per constraint set (Ls, the node order) and a crack step
   * only forms the dense Schur complement S = K_ee - K_es K_ss^-1 K_se of the
   * enriched DOFs.  Used when the enriched DOFs are few (else L, the plain
   * factorization of the whole K). */
  bool plain_factor;            /* always factor the whole K with CHOLMOD (tests, bench) */
  bool schur;                   /* the current factor is (Ls, S), not L */
  bool ls_valid;                /* Ls is the factor of the current K_ss */
  cholmod_factor *Ls;           /* simplicial LDL' of K_ss (constraints applied) */
  int *ls_pinv;                 /* 2nn: position of a standard DOF in Ls */
  int sch_ne;                   /* enriched DOFs (ndof - 2nn) of the Schur factor */
  int sch_nr;                   /* rows of Ls reached from K_se (ancestors in the etree) */
  int *sch_rows;                /* sch_nr positions in Ls, ascending; 2nn capacity */
  int *sch_pos;                 /* 2nn: index into sch_rows, or -1 */
  double *sch_Z;                /* sch_nr x sch_ne row-major, row stride sch_ld:
                                   L^-1 P K_se on those rows */
  int sch_ld;
  double *sch_rv;               /* factor work: L's rows on the reach, 1/d */
  size_t sch_rvcap;
  double *sch_S;                /* sch_ne x sch_ne row-major: Cholesky factor (lower) of S */
  double *sch_w;                /* solve work: 2nn + 2 sch_ne */
  size_t sch_zcap, sch_scap, sch_wcap;
  /* K's storage (engine/xfem/xfem_assemble.c, take_matrix): the matrix of the
   * step before is kept and reused, so a crack step writes to memory it owns */
  cholmod_sparse *K_spare;
  int K_cap, K_spare_cap, K_cap_new; /* allocated columns of K, K_spare, the new one */
} dx_xfem_body;

typedef struct dx_xfem_worker {
  cholmod_common c;
  /* solve workspaces, reused from one body to the next (capacity grows to
   * the largest body): no allocation in a cached-factor check */
  cholmod_dense *B, *X, *Y, *E;
  double *lv;                   /* a load vector (dx_xfem_worker_loads) */
  int lv_cap;
} dx_xfem_worker;

dx_status dx_xfem_worker_create(dx_xfem_worker **out, dx_error *err);
void dx_xfem_worker_destroy(dx_xfem_worker *w);

/* A body meshed by the centroid fan (engine/xfem/xfem_body.c). */
dx_status dx_xfem_body_create(const double *px, const double *py, int n,
                              const dx_xfem_material *mat, const dx_xfem_options *opt,
                              dx_xfem_body **out, dx_error *err);
/* A body on a given mesh (taken over, also on failure); the polygon is its outline. */
dx_status dx_xfem_body_create_mesh(const double *px, const double *py, int n,
                                   dx_xfem_mesh *mesh, const dx_xfem_material *mat,
                                   const dx_xfem_options *opt, dx_xfem_body **out,
                                   dx_error *err);
/* Deep copy of geometry, material, cracks and loads (not the factor). */
dx_status dx_xfem_body_copy(const dx_xfem_body *b, dx_xfem_body **out, dx_error *err);
void dx_xfem_body_destroy(dx_xfem_body *b);

/* Adds a crack polyline.  An end outside or on the boundary (within 1e-9 of
 * the size) is clipped to the boundary and is not a tip. */
dx_status dx_xfem_body_add_crack(dx_xfem_body *b, const double *x, const double *y, int n,
                                 dx_error *err);
void dx_xfem_body_clear_cracks(dx_xfem_body *b);
/* Total number of crack tips. */
int dx_xfem_tip_count(const dx_xfem_body *b);
dx_xfem_tipframe dx_xfem_tip_frame(const dx_xfem_body *b, int crack, int end);

/* Loads: cleared together; the constraint set is part of the topology. */
void dx_xfem_body_clear_loads(dx_xfem_body *b);
/* Clears point loads and tractions only: constraints and relief stay, so a
 * cached factorization stays valid (a new load case is one solve). */
void dx_xfem_body_clear_forces(dx_xfem_body *b);
dx_status dx_xfem_body_point_load(dx_xfem_body *b, double x, double y, double fx, double fy,
                                  dx_error *err);
/* Uniform traction (Pa) on the part of the boundary lying on segment p0-p1. */
dx_status dx_xfem_body_traction(dx_xfem_body *b, double x0, double y0, double x1, double y1,
                                double tx, double ty, dx_error *err);
/* Prescribes a displacement component (0 x, 1 y) at the node nearest (x, y). */
dx_status dx_xfem_body_fix(dx_xfem_body *b, double x, double y, int comp, double value,
                           dx_error *err);
/* Free body: inertia relief plus three minimal constraints at nodes a and b
 * (-1: chosen automatically as two far-apart nodes). */
void dx_xfem_body_free(dx_xfem_body *b, int node_a, int node_b);

/* ---- enrichment, quadrature, fields (engine/xfem/xfem_enrich.c) --------------- */
/* Rebuilds the enrichment and quadrature if the cracks changed. */
dx_status dx_xfem_update_enrichment(dx_xfem_body *b, dx_error *err);
/* Number of enrichment entries of each kind. */
void dx_xfem_enrichment_counts(const dx_xfem_body *b, int *n_heaviside, int *n_branch);

#define DX_XFEM_MAXLOC 96   /* most DOFs one element may carry */
/* Shape functions of element e at (x, y): the element's DOFs and for each
 * the value N and its gradient (dNx, dNy).  Returns the DOF count. */
int dx_xfem_shape(const dx_xfem_body *b, int e, double x, double y, int *dofs, double *N,
                  double *dNx, double *dNy);
/* dx_xfem_shape split in two for a quadrature loop: the per-element part
 * (node values of the enrichment functions, tip frames) once, then the
 * values at each point, identical to dx_xfem_shape's. */
#define DX_XFEM_MAXENR 48   /* most enrichments on the three nodes of an element */
typedef struct dx_xfem_shape_elem {
  int e, nen;
  int first[4];         /* enrichments of node a: en[first[a] .. first[a+1]) */
  struct dx_xfem_shape_enr {
    int kind, crack, end, dof;
    double hn;            /* Heaviside: side of the node */
    double Fn[4];         /* branch: F1..F4 at the node */
    dx_xfem_tipframe f;   /* branch: the tip frame */
  } en[DX_XFEM_MAXENR];
} dx_xfem_shape_elem;
void dx_xfem_shape_prep(const dx_xfem_body *b, int e, dx_xfem_shape_elem *p);
int dx_xfem_shape_eval(const dx_xfem_body *b, const dx_xfem_shape_elem *p, double x, double y,
                       int *dofs, double *N, double *dNx, double *dNy);
/* Sub-triangles of element e cut along every crack (3 vertices each, and a
 * flag: vertex 0 is a crack tip).  Returns the count (at most cap). */
int dx_xfem_partition(const dx_xfem_body *b, int e, double (*tris)[6], int *tipflag, int cap);
/* Collapsed-Gauss rule of n x n points on a triangle (a = vertex 0 where the
 * 1/r singularity sits); writes n*n points. */
int dx_xfem_tri_rule(const double t[6], int n, dx_xfem_gp *out);

/* Plane elasticity matrix D (3x3, row-major, Voigt with engineering shear). */
void dx_xfem_elasticity(const dx_xfem_material *m, double D[9]);

/* ---- assembly and solve (engine/xfem/xfem_assemble.c, engine/xfem/xfem_solve.c) ---- */
dx_status dx_xfem_assemble(dx_xfem_worker *w, dx_xfem_body *b, dx_error *err);
/* Solves for the current loads: enrichment, assembly, analysis and
 * factorization are redone only when out of date. */
dx_status dx_xfem_solve(dx_xfem_worker *w, dx_xfem_body *b, dx_error *err);

/* ---- load vectors and load changes (engine/xfem/xfem_solve.c) ---------------
 * The solution is linear in the load vector f (the point loads and tractions
 * through the shape functions, before inertia relief): equal vectors give
 * equal stresses, and f scaled by s scales every stress and SIF by s.  So a
 * caller can tell from the vectors alone how far a new load case is from the
 * last solved one (the fracture stage's skip, docs/breakage.md). */
/* *f: a worker-owned buffer of b->ndof doubles holding the load vector of
 * the current loads, valid until the worker's next call (the enrichment must
 * be up to date: b->enr_valid). */
dx_status dx_xfem_worker_loads(dx_xfem_worker *w, const dx_xfem_body *b, const double **f,
                               dx_error *err);
/* |f - f_last| / |f_last| (Euclidean norms) against the load vector of the
 * body's last solve; INFINITY when there is none for the current enrichment
 * or it is zero. */
double dx_xfem_load_change(const dx_xfem_body *b, const double *f);
/* dx_xfem_solve with the load vector of the current loads given (from
 * dx_xfem_worker_loads), so it is not computed twice; f NULL: computed. */
dx_status dx_xfem_solve_loads(dx_xfem_worker *w, dx_xfem_body *b, const double *f, dx_error *err);
/* Installs f (n doubles) as the load vector of the last solve (a checkpoint's
 * saved one): n must equal b->ndof of the up-to-date enrichment. */
dx_status dx_xfem_set_last_loads(dx_xfem_body *b, const double *f, int n, dx_error *err);
/* Stress (sxx, syy, sxy; Pa, tension positive) and displacement at a point of element e. */
void dx_xfem_stress_at(const dx_xfem_body *b, int e, double x, double y, double sig[3]);
void dx_xfem_displacement_at(const dx_xfem_body *b, int e, double x, double y, double u[2]);

/* ---- stress intensity factors (engine/xfem/xfem_sif.c) ------------------------ */
typedef struct dx_xfem_tip {
  int crack, end;
  double x, y, dir;     /* position (m), direction (rad) */
  double K_I, K_II;     /* Pa sqrt(m) */
  double K_eq;          /* eq. 15 */
  double angle;         /* propagation angle alpha_c, eq. 14 (rad, from dir, ccw) */
} dx_xfem_tip;

/* SIFs of every tip after a solve; writes at most cap, returns the count. */
int dx_xfem_sif(const dx_xfem_body *b, dx_xfem_tip *tips, int cap);
/* The q radius (m) dx_xfem_sif uses for a tip: q_radius*h, limited by
 * q_crack times the crack length for an interior crack. */
double dx_xfem_q_radius(const dx_xfem_body *b, int crack);
/* One tip with an explicit q radius (m). */
void dx_xfem_sif_tip(const dx_xfem_body *b, int crack, int end, double r_q, double *K_I,
                     double *K_II);
/* The auxiliary (Williams/Westergaard) near-tip fields in local tip
 * coordinates for K_I^aux = kI, K_II^aux = kII: stress (s11, s22, s12) and
 * displacement gradient du[i][j] = d u_i / d x_j; also u. */
void dx_xfem_aux_fields(double r, double th, double kI, double kII, double mu, double kappa,
                        double sig[3], double du[2][2], double u[2]);

/* ---- criteria (engine/xfem/xfem_criteria.c) ------------------------------------ */
/* Maximum circumferential tensile stress: alpha_c (eq. 14) and K_eq (eq. 15). */
void dx_xfem_mcs(double K_I, double K_II, double *alpha, double *K_eq);
/* Hoek-Brown for intact rock, compression positive, s1 >= s3 principal:
 * the ratio of the load at which the state lies on the envelope (<1 inside,
 * 1 on, >1 outside), counting the tensile cut-off s3 = -sigma_ci/m_i.
 * Equivalently 1/lambda where lambda scales the stress onto the envelope. */
double dx_xfem_hb_ratio(double s1, double s3, double sigma_ci, double m_i);
/* Principal stresses (tension positive) s_max >= s_min and the angle of s_max (rad). */
void dx_xfem_principal(const double sig[3], double *s_max, double *s_min, double *angle);

/* ---- initiation and growth (engine/xfem/xfem_grow.c) --------------------------- */
typedef struct dx_xfem_hb_point {
  int elem;
  double x, y;          /* where (m) */
  double ratio;         /* Hoek-Brown ratio there */
  double tension_angle; /* direction of the largest tension (rad) */
} dx_xfem_hb_point;
/* The integration point where Hoek-Brown is most exceeded (largest ratio),
 * after a solve; points within `exclude` (m) of a loaded boundary point or of
 * an existing crack are skipped (exclude 0: none). */
dx_status dx_xfem_hb_worst(const dx_xfem_body *b, double exclude, dx_xfem_hb_point *out,
                           dx_error *err);
/* Starts a crack at p, centred there, normal to the largest tension, of
 * length opt.init_length (h when 0). */
dx_status dx_xfem_initiate(dx_xfem_body *b, const dx_xfem_hb_point *p, dx_error *err);
/* Extends every tip of tips[0..n) whose K_eq * scale >= K_IC (scale: the
 * load multiplier applied to the solved, linear state) by growth*h along
 * dir + angle.  A tip that would end within half an increment of the
 * boundary runs to it and stops.  *grown = number of tips extended. */
dx_status dx_xfem_grow(dx_xfem_body *b, const dx_xfem_tip *tips, int n, double scale,
                       int *grown, dx_error *err);
/* Up to cap integration points of largest Hoek-Brown ratio, at least
 * `min_ratio`, one per element and each farther than `apart` (m) from those
 * before it, best first (the candidates for a flaw); points within ex_load
 * (m) of a load point or traction, or within ex_crack of a crack, are
 * skipped.  Returns the count. */
int dx_xfem_hb_top(const dx_xfem_body *b, double ex_load, double ex_crack, double min_ratio,
                   double apart, dx_xfem_hb_point *out, int cap);

/* True if crack k runs from boundary to boundary; writes its end points. */
bool dx_xfem_through(const dx_xfem_body *b, int k, double p0[2], double p1[2]);

/* ---- the sub-element flaw (engine/xfem/xfem_flaw.c, docs/breakage.md) ----------- */
/* The rock's characteristic length l = (1/pi) (K_IC / sigma_t)^2 (m), sigma_t
 * the Hoek-Brown tensile cut-off sigma_ci/m_i: a centre crack of half length
 * l is critical under sigma_t.  Table 3: 8.84 mm. */
double dx_xfem_rock_length(const dx_xfem_material *m);

enum { DX_FLAW_ARREST = 0,   /* no tip has K_eq >= K_IC (at once or after growing) */
       DX_FLAW_RESOLVED = 1, /* grew to the resolve length, or to the distance from its
                                centre to the boundary: hand it to the XFEM */
       DX_FLAW_EDGE = 2 };   /* a tip reached the boundary: hand it to the XFEM */

typedef struct dx_xfem_flaw {
  double cx, cy;        /* initiation point (m, body frame) */
  double ux, uy;        /* unit vector along the flaw */
  double s0, s1;        /* its ends: (cx, cy) + s (ux, uy), s0 < 0 < s1 (m) */
  bool on[2];           /* end 0 / end 1 on the boundary */
  double K_eq[2];       /* K_eq of the ends in the last evaluation, Pa m^0.5 */
  double K_eq0;         /* the larger K_eq at the initial length */
  int steps;            /* growth steps taken */
  int fate;             /* DX_FLAW_* */
} dx_xfem_flaw;

/* A flaw of `length` (m) centred at p, normal to its largest tension, in the
 * solved state times `scale`: tips with K_eq >= K_IC (weight-function SIFs
 * of the uncracked stress on the flaw's line) grow by `step` (m) until
 * arrest, a tip on the boundary, or the flaw is `resolve` (m) long. */
dx_status dx_xfem_flaw_grow(const dx_xfem_body *b, const dx_xfem_hb_point *p, double length,
                            double step, double resolve, double scale, dx_xfem_flaw *out,
                            dx_error *err);
/* The flaw as a crack of the body (an end on the boundary is no tip). */
dx_status dx_xfem_flaw_add(dx_xfem_body *b, const dx_xfem_flaw *f, dx_error *err);
/* The weight-function SIFs (K_I, K_II of ends 0 and 1) of the flaw's
 * current extent in the solved state (tests). */
void dx_xfem_flaw_sif_at(const dx_xfem_body *b, const dx_xfem_flaw *f, double K_I[2],
                         double K_II[2]);

/* ---- polygon helpers (engine/xfem/xfem_body.c) --------------------------------- */
/* Signed distance to the polygon boundary (negative inside). */
double dx_xfem_poly_dist(const dx_xfem_body *b, double x, double y);
/* Parameter t in (0, 1] where the segment p->q leaves the polygon, or 2 if it stays inside. */
double dx_xfem_poly_exit(const dx_xfem_body *b, double x0, double y0, double x1, double y1);

/* ---- Brazilian test (engine/xfem/xfem_brazilian.c) ------------------------------ */
typedef struct dx_xfem_brazilian {
  double D, t;          /* disc diameter and thickness, m (50 mm, 25 mm) */
  int sides;            /* polygon sides (16), an edge centred at the top and bottom */
  dx_xfem_material mat;
  dx_xfem_options opt;
  int max_steps;        /* growth steps before giving up (200) */
  int failure;          /* DX_XFEM_FAIL_*: which load is P_fail (default UNSTABLE) */
} dx_xfem_brazilian;

enum { DX_XFEM_FAIL_UNSTABLE = 0, /* the peak load before the crack runs unstably */
       DX_XFEM_FAIL_MAX = 1 };    /* the largest load on the whole way to the split */

/* Default flaw length of the Brazilian disc's initiated crack, m: D/10 of the
 * standard 50 mm disc, the scale of a coarse rock grain (docs/xfem.md). */
#define DX_XFEM_BRAZILIAN_FLAW 0.005

typedef struct dx_xfem_brazilian_result {
  double P_init;        /* load at Hoek-Brown initiation, N */
  double P_fail;        /* the failure load (p->failure: P_unstable or P_max), N */
  double P_max;         /* largest load on the way to the split, N */
  double P_unstable;    /* the other definition, N: the peak of the load needed to grow
                           the crack (K_IC / max K_eq) up to the step where it is
                           smallest (growth unstable from there on, until the platens
                           confine the tips); compared in docs/xfem.md */
  double sigma_t;       /* 2 P_fail / (pi D t), Pa */
  double crack0;        /* length of the initiated crack, m */
  double init_x, init_y;/* where the crack started, m */
  bool split;           /* a through crack formed */
  int steps;            /* growth steps */
  double max_offset;    /* largest |x| of the crack path / R (distance from the loaded diameter) */
  int ndof, ne;
  int npath;            /* crack path (the first crack), m */
  double *path_x, *path_y;
  int nhist;            /* per growth step: the load needed to grow (K_IC / max K_eq, N) */
  double *hist_P;       /* and the crack's extent along y over D (tip to tip) */
  double *hist_len;
} dx_xfem_brazilian_result;

void dx_xfem_brazilian_default(dx_xfem_brazilian *p);
dx_status dx_xfem_brazilian_run(dx_xfem_worker *w, const dx_xfem_brazilian *p,
                                dx_xfem_brazilian_result *r, dx_error *err);
void dx_xfem_brazilian_result_free(dx_xfem_brazilian_result *r);

/* ---- SIF runs with optional growth (engine/xfem/xfem_grow.c) ------------------- */
enum { DX_XFEM_LOAD_CONSTANT = 0, DX_XFEM_LOAD_CRITICAL = 1 };
enum { DX_XFEM_END_NONE = 0,      /* no growth asked for */
       DX_XFEM_END_ARREST,        /* no tip reached K_IC */
       DX_XFEM_END_THROUGH,       /* every crack runs boundary to boundary */
       DX_XFEM_END_MAX_STEPS,     /* max_steps growth steps done */
       DX_XFEM_END_NO_TIPS };     /* nothing to grow (no crack tips) */

typedef struct dx_xfem_run {
  int nstate;           /* solved states: 0 = as given, then one per growth step */
  int *tip_ptr;         /* nstate+1: tips[tip_ptr[s] .. tip_ptr[s+1]) of state s */
  dx_xfem_tip *tips;
  double *scale;        /* per state: load factor applied (1 for constant load) */
  int *ndof;            /* per state: DOF count */
  int end;              /* DX_XFEM_END_* */
  /* timings of the first state (s): analysis, factorization, solve, SIFs */
  double t_analyze, t_factor, t_solve, t_sif;
  /* totals over all states (s) */
  double t_total;
} dx_xfem_run;

/* Solves b and computes the SIFs of every tip; with max_steps > 0 then
 * grows the cracks step by step: under the given load (CONSTANT: tips with
 * K_eq >= K_IC grow, none -> arrest), or with the load scaled each step so
 * that the largest K_eq is K_IC (CRITICAL: quasi-static path, scale
 * recorded; tips within 1e-3 of the largest grow).  r is freed with
 * dx_xfem_run_free. */
dx_status dx_xfem_run_sif(dx_xfem_worker *w, dx_xfem_body *b, int max_steps, int load_mode,
                          dx_xfem_run *r, dx_error *err);
void dx_xfem_run_free(dx_xfem_run *r);

/* ---- scenes of the sif and brazilian commands (engine/xfem/xfem_scene.c) -------- */
enum { DX_XFEM_TEST_SIF = 0, DX_XFEM_TEST_BRAZILIAN = 1 };

typedef struct dx_xfem_scene {
  int test;             /* DX_XFEM_TEST_* ("test" key) */
  dx_xfem_body *body;   /* sif: meshed, with its cracks and loads */
  int max_steps;        /* sif: growth.max_steps */
  int load_mode;        /* sif: growth.load (DX_XFEM_LOAD_*) */
  dx_xfem_brazilian braz; /* brazilian: the disc, material and options */
} dx_xfem_scene;

/* Reads and validates a scene (docs/xfem.md, "Scene keys for sif and
 * brazilian"); messages name file:line:col and the key. */
dx_status dx_xfem_scene_load(const char *path, dx_xfem_scene **out, dx_error *err);
/* Same from text; name stands for the file in messages. */
dx_status dx_xfem_scene_parse(const char *name, const char *text, dx_xfem_scene **out,
                              dx_error *err);
void dx_xfem_scene_destroy(dx_xfem_scene *s);

#endif
