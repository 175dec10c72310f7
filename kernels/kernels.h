/* The hot loops, each as a pair: a scalar reference (name_ref) written for
 * clarity, and the fast version (name_fast: SIMD across items, OpenMP across
 * chunks) that tests compare against it.  name_fast dispatches at run time to
 * the compiled variant for the selected SIMD level (kernels/dispatch.c).
 * What a pair computes per item (the reference's loop body, the fast
 * version's scalar tail and its scalar variant) is written once, static
 * inline in an internal header both include: kernels/transform_common.h,
 * narrow_common.h, forces_common.h, reduce_common.h, integrate_common.h. */
#ifndef DX_KERNELS_KERNELS_H
#define DX_KERNELS_KERNELS_H

#include <stddef.h>
#include <stdint.h>

#include "dexfem/dexfem.h"
#include "soa.h"

/* Below this many items a cheap kernel (a few ns an item: forces,
 * integration) runs on one thread: a parallel region costs microseconds,
 * and far more when the cores are shared, which would dominate a small
 * scene's step (a 1000-particle shear test has ~4000 candidate pairs). */
#define DX_OMP_MIN_CHEAP 16384
/* Above this many particles the per-particle kernels that cost tens of ns
 * an item (the vertex transform: a sincos and the vertices; the force
 * reduction: a gather of ~6 contacts) run on the thread team.  On the
 * 1000-particle shear tests they were serial (the threshold was 4096) and
 * were a third of the calling thread's step while the other waited:
 * docs/benchmarks.md, "Small worlds on two threads". */
#define DX_OMP_MIN_PARTICLES 512

/* ---- SIMD dispatch -------------------------------------------------- */
/* The level the fast kernels run at now (resolved, never AUTO). */
dx_simd_level dx_simd_active(void);
/* Best level this CPU and this build support. */
dx_simd_level dx_simd_best(void);

/* ---- 1. vertex transform: body frame -> world frame ------------------ */
void dx_transform_ref(const dx_particles *p, dx_vertices *v);
void dx_transform_fast(const dx_particles *p, dx_vertices *v);

/* ---- 3. narrow phase: convex polygon overlap ------------------------- */
/* A set of convex polygons, counter-clockwise, in one frame.  Polygon k has
 * vertices x[begin[k] .. begin[k]+count[k]-1]. */
typedef struct dx_polys {
  const double *x, *y;
  const int32_t *begin, *count;
} dx_polys;

/* Overlap geometry of pair k (arrays of length n, written by the kernel).
 * A pair that does not overlap (area <= 0) gets area = 0 and every other
 * field 0.  Otherwise:
 *   area           overlap area A (m^2)
 *   cx, cy         centroid of the overlap polygon (m): the `poly` law's
 *                  application point
 *   ax, ay, bx, by the chord: the two points where the boundaries cross (m);
 *                  its midpoint is the `energy` law's application point.
 *                  Optional: when ax is NULL the four are not written (the
 *                  `poly` law does not need them; 32 bytes a candidate)
 *   chord          L = |b - a| (m), never 0 for a positive area (see the
 *                  degenerate cases in kernels/narrow_ref.c)
 *   nx, ny         unit normal perpendicular to the chord, pointing from
 *                  polygon i into polygon j */
typedef struct dx_overlap {
  double *area, *cx, *cy, *ax, *ay, *bx, *by, *chord, *nx, *ny;
} dx_overlap;

void dx_narrow_ref(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                   size_t n, dx_overlap *out);
void dx_narrow_fast(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                    size_t n, dx_overlap *out);

/* ---- 3b. narrow phase with a memory: persistent contacts are cheap ----
 * key[k] is what the last step learned about pair k (16 bits, 0: nothing):
 *   DX_NKEY_SEP_J(b)      edge line b of j had every vertex of i strictly
 *                         outside (a separating axis: no overlap);
 *   DX_NKEY_SEP_I(a)      the same with edge line a of i and j's vertices;
 *   DX_NKEY_CROSS(pE, pX) two crossings: i enters j where its edge aE
 *                         crosses j's edge bE (pE = 8 aE + bE) and leaves
 *                         where edge aX crosses bX (pX = 8 aX + bX).
 * The kernels check the key on this step's geometry before using it (the
 * side values it rests on, computed as the full kernel computes them) and
 * run the full kernel when the check fails, so the outputs are bitwise
 * those of dx_narrow_fast on the same pairs whatever key holds (a stale,
 * reset or garbage key costs time only); key[k] is then rewritten with what
 * this step learned.  Only pairs of polygons of at most 8 vertices each are
 * remembered (every generated particle); larger ones get key 0 and the full
 * kernel.  dx_narrow_cached_ref is the scalar reference of the check, the
 * reuse and the learning (kernels/narrow_cached_ref.c); both write the same
 * keys. */
typedef uint16_t dx_narrow_key;
#define DX_NKEY_NONE 0
#define DX_NKEY_SEP_J(b) ((dx_narrow_key)(0x1000u | (unsigned)(b)))
#define DX_NKEY_SEP_I(a) ((dx_narrow_key)(0x2000u | (unsigned)(a)))
#define DX_NKEY_CROSS(pE, pX) ((dx_narrow_key)(0x3000u | (unsigned)(pE) | (unsigned)(pX) << 6))
#define DX_NKEY_KIND(key) ((unsigned)(key) >> 12)      /* 0 none, 1 sep j, 2 sep i, 3 cross */
#define DX_NKEY_A(key) ((unsigned)(key) & 63u)         /* b, a or pE */
#define DX_NKEY_B(key) (((unsigned)(key) >> 6) & 63u)  /* pX */

/* Both return the number of pairs whose key passed its check (the hits). */
size_t dx_narrow_cached_ref(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                            size_t n, dx_narrow_key *key, dx_overlap *out);
size_t dx_narrow_cached_fast(const dx_polys *polys, const int32_t *pi, const int32_t *pj,
                             size_t n, dx_narrow_key *key, dx_overlap *out);
/* ---- 4. contact forces ----------------------------------------------- */
typedef enum dx_contact_law { DX_LAW_POLY = 0, DX_LAW_ENERGY = 1 } dx_contact_law;

/* The poly law's elastic normal force (N): kn A / L, the mean depth A/L
 * capped at dmax, the smaller bounding radius of the two particles (m).
 * Without the cap the force is unbounded as a particle sinks whole into a
 * neighbour (A its whole area, the chord L where it pokes out -> 0): a
 * 9 cm fragment inside a 1 m particle at Table 3's stiffness read 3.2e8 N
 * from a 0.4 mm chord and left the box at 4 700 m/s.  Depths below the cap
 * (every contact of a sound packing: at K_N / (sigma_v t) = 10 the deepest
 * are 41 % of a size) give kn A / L to the bit, as before the cap. */
static inline double dx_poly_fn(double kn, double A, double L, double dmax) {
  return A > L * dmax ? kn * dmax : kn * A / L;
}

/* Per-contact parameters resolved from the two materials (engine does it). */
typedef struct dx_contact_params {
  dx_contact_law law;
  double dt;            /* s */
  const double *kn;     /* per contact, N/m (per unit thickness as in Table 3) */
  const double *ks;     /* N/m */
  const double *mu;     /* Coulomb coefficient (mu or mu' for walls) */
  const double *cn;     /* viscous normal damping coefficient, N s/m; NULL: none */
  int32_t release;      /* steps (of contact age) over which c->hold is released; used only
                           when c->hold is not NULL, then > 0 */
} dx_contact_params;

/* From the overlap geometry in c (area, chord, nx, ny, and the chord and
 * centroid in ov), computes fn, ft (history in c->ft), slip, px, py, fx, fy.
 * Velocities are read from p.  ov is indexed like c.  With c->hold, a
 * contact holding H0 > 0 at age a < release has its elastic force lowered by
 * H0 (release - a) / release (never below 0); at a >= release, or when the
 * overlap is gone, its hold is set to 0 (the inherited overlap of a fragment,
 * docs/breakage.md, "Newborn contacts"). */
void dx_forces_ref(const dx_particles *p, const dx_overlap *ov,
                   const dx_contact_params *cp, dx_contacts *c);
void dx_forces_fast(const dx_particles *p, const dx_overlap *ov,
                    const dx_contact_params *cp, dx_contacts *c);

/* ---- 3+4. one pass over each contact: narrow phase and law fused ------
 * The narrow phase with its memory (stage 3b, key not NULL) and the contact
 * law (stage 4) on the contacts c->i, c->j: each contact's overlap is
 * computed and read by the law in the same pass (the fast version chunk by
 * chunk, while the chunk's overlaps are in the core's cache), instead of a
 * sweep over every contact writing the overlaps out and a second sweep
 * reading them back.  Every output keeps its place: the overlap in ov (the
 * world's ov aliases the contact arrays: area, normal, chord, centroid),
 * the forces, slip and age in c, the memory in key; bitwise those of
 * dx_narrow_cached_fast followed by dx_forces_fast.  Returns the hits. */
size_t dx_contact_pass_ref(const dx_polys *polys, const dx_particles *p, dx_narrow_key *key,
                           dx_overlap *ov, const dx_contact_params *cp, dx_contacts *c);
size_t dx_contact_pass_fast(const dx_polys *polys, const dx_particles *p, dx_narrow_key *key,
                            dx_overlap *ov, const dx_contact_params *cp, dx_contacts *c);

/* ---- 5. force reduction ---------------------------------------------- */
/* CSR incidence: contacts of particle k are cidx[off[k] .. off[k+1]-1],
 * in increasing order, so the sum order is fixed whatever the threads. */
typedef struct dx_incidence {
  const int32_t *off;   /* count + 1 */
  const int32_t *cidx;
} dx_incidence;

/* Sets p->fx, fy, torque to the resultant of the contact forces (body
 * forces are a separate stage, present only when the scene has them). */
void dx_reduce_ref(dx_particles *p, const dx_contacts *c, const dx_incidence *inc);
void dx_reduce_fast(dx_particles *p, const dx_contacts *c, const dx_incidence *inc);

/* ---- 6. integration --------------------------------------------------- */
/* Leapfrog (central differences) with local non-viscous damping:
 *   a = (F - alpha |F| sign(v)) / m,  v += a dt,  x += v dt
 * per component and for the rotation.  Kinematic particles (inv_mass 0)
 * keep their velocity and only move by it. */
void dx_integrate_ref(dx_particles *p, double dt, double alpha);
void dx_integrate_fast(dx_particles *p, double dt, double alpha);

/* ---- 5+6. one pass over each particle: reduction, gravity, integration -
 * Particle by particle: its resultant (stage 5), gravity m g on it unless
 * it is kinematic (when gravity is set), and its leapfrog step (stage 6),
 * so its forces go to the integrator from the core's cache and the thread
 * that sums a particle also moves it (apart, the integrator of a small
 * world ran serial and read on the calling thread the forces the other
 * thread had just summed: docs/benchmarks.md, "Small worlds on two
 * threads").  The
 * bits are those of dx_reduce_*, dx_gravity_ref and dx_integrate_* in a
 * row.  For a step without forces between the stages (no fragment bonds). */
typedef struct dx_advance_params {
  double dt, alpha; /* s; local damping, dimensionless */
  int gravity;      /* add m (gx, gy) (m/s^2) to the free particles */
  double gx, gy;
} dx_advance_params;

/* The body force alone: fx += m gx, fy += m gy on every particle that is
 * not kinematic (one implementation: it costs ~1 ns a particle). */
void dx_gravity_ref(dx_particles *p, double gx, double gy);
void dx_reduce_advance_ref(dx_particles *p, const dx_contacts *c, const dx_incidence *inc,
                           const dx_advance_params *a);
void dx_reduce_advance_fast(dx_particles *p, const dx_contacts *c, const dx_incidence *inc,
                            const dx_advance_params *a);

#endif
