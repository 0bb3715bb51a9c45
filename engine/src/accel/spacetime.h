/* Spacetime culling: a bounding volume hierarchy over the meshes of the motion groups by where
 * they are and how they move.
 *
 * A mesh lies, in its group's rest frame, inside a box of half extents h about a centre whose
 * lab worldline is a + u t (a: the centre at the lab time t = 0 of the hierarchy's origin event).
 * At every lab time the mesh is that box contracted along u about the centre, which lies within
 * half extents h' (h'_j = sum_k |M_jk| h_k, M the contraction) on the lab axes, and within the
 * box's sphere. A backward ray of the lab, events (x + s d, t_r - s), meets the mesh only where
 *     a = x + s d + u (s - t_r) + e,   |e_j| <= h'_j,
 * so a mesh is a point (a, u) of a six-dimensional space (a widened by h'), and a node of the
 * hierarchy is a box [a_lo, a_hi] x [u_lo, u_hi]. On each axis the condition is that the
 * interval of x + s d + u (s - t_r) over the node's velocities meets [a_lo, a_hi]: two linear
 * inequalities in s on each side of s = t_r. Their intersection over three axes is the range of
 * ray parameters at which the ray can meet anything in the node, exact for a single mesh's box
 * and conservative for a node; no time window or horizon is needed, and every mesh is one leaf.
 * Meshes rather than groups are the items, so that a group of scattered objects (a fleet) costs
 * a ray only when it passes near one of them. A long thin mesh (a ship's hull) is met only near
 * its own extents, not its sphere's: for the pieces of a world-line, each alive only briefly, a
 * ray passing by meets a few instead of all those alive while it crosses the sphere.
 *
 * A node is anchored at its own lab time: its box holds its meshes' centres at the time light
 * from them left for the observer (their retarded time), so that for rays from near the observer
 * the velocity's lever (the ray's time minus the anchor) is small and the box is tight. Meshes
 * are split by where the observer sees them and by velocity. */
#ifndef REL_ACCEL_SPACETIME_H
#define REL_ACCEL_SPACETIME_H

#include "groups.h"
#include "st_types.h"


typedef struct rel_st_node {
    rel_st_box box;       /* centres at lab time t_anchor */
    double t_anchor;      /* about when rays from the observer meet the node's meshes */
    uint32_t first; /* leaf: its mesh's group; inner: left child (the right one follows it) */
    uint32_t leaf;  /* 1 for a leaf */
    uint32_t count; /* the items below it */
    uint32_t item;  /* leaf: its item (one mesh of the group) */
    double live_lo, live_hi; /* the lab times (relative to the origin's) its meshes exist in:
                                the union of their lifetimes (-inf, inf: always) */
} rel_st_node;

/* The hierarchies as traversed: binary nodes collapsed into nodes of several children, each
 * child's box and anchor stored lane by lane so that one node's tests run side by side. The
 * apparent-box hierarchy has nodes of four children in double precision (four per vector). */
enum { REL_ST_LANES = 4 };
#define REL_ST_LEAF 0x80000000u /* in a child reference: a mesh (its group), not a node */

typedef struct rel_st_wide {
    _Alignas(32) double a_lo[3][REL_ST_LANES];
    double a_hi[3][REL_ST_LANES];
    double u_lo[3][REL_ST_LANES];
    double u_hi[3][REL_ST_LANES];
    double t_anchor[REL_ST_LANES];
    double live_lo[REL_ST_LANES], live_hi[REL_ST_LANES]; /* with `mortal`: each child's
                                   lifetime (lab times relative to the origin's; -inf, inf for
                                   always); a ray at lab time t_r meets it only for s in
                                   [t_r - live_hi, t_r - live_lo] */
    uint32_t ref[REL_ST_LANES]; /* a wide node's index, or a mesh's group | REL_ST_LEAF */
    uint32_t lanes;             /* children 0 .. lanes - 1 are used */
    uint32_t mortal;            /* 1: some child lives only part of the time (else live_* are
                                   unused) */
    uint32_t leaves;            /* 1: every child is one mesh (u_lo == u_hi in every lane) */
} rel_st_wide;

/* The six-dimensional hierarchy has nodes of up to eight children in single precision (eight per
 * vector): boxes rounded outwards, anchors rounded with the boxes widened for the change, so each
 * lane holds its children. Subtrees of at most eight meshes are single nodes of their meshes, and
 * a node of more than 8^k meshes has children of at most 8^k, so only nodes near the root are
 * less than full. */
enum { REL_ST_LANES8 = 8 };

typedef struct rel_st_wide8 {
    _Alignas(32) float a_lo[3][REL_ST_LANES8];
    float a_hi[3][REL_ST_LANES8];
    float u_lo[3][REL_ST_LANES8];
    float u_hi[3][REL_ST_LANES8];
    float t_anchor[REL_ST_LANES8];
    float live_lo[REL_ST_LANES8], live_hi[REL_ST_LANES8]; /* as in rel_st_wide, rounded out */
    uint32_t ref[REL_ST_LANES8];
    uint32_t lanes;
    uint32_t leaves;
    uint32_t mortal;
} rel_st_wide8;


typedef struct rel_spacetime {
    rel_st_wide8 *wide;     /* the six-dimensional hierarchy; wide[0] is the root */
    double magnitude;       /* the largest |coordinate| and |anchor| of its boxes, summed */
    /* For rays from the observation event itself (camera rays of a pinhole camera): every mesh
     * as the observer sees it. Light reaching the observer left mesh points x with
     * |x - c(t)| <= r at t = t0 - |x - x0|; the centre is seen at p = c(t_c), and since
     * |c(t) - p| = beta |t - t_c| <= beta |x - p|, every such x lies within r / (1 - beta) of p,
     * and on axis j within h'_j + |u_j| r / (1 - beta) of it (a piece of a world-line also
     * within the box it sweeps while alive). Nodes of the same kind with zero velocities: a
     * plain 3D hierarchy of those apparent boxes. */
    rel_st_wide *wide_seen;
    /* Spheres holding the same apparent boxes binned by direction (seen_grid.h): most camera
     * rays look up a short list there instead of descending the hierarchy. */
    struct rel_seen_grid *grid;
    uint32_t wide_count, wide_seen_count;
    int simd;               /* the processor has AVX2: lanes at once */
    int classical;          /* built for the classical snapshot: every mesh stands still */
    uint32_t item_count;    /* the meshes it holds */
    rel_event origin;     /* the lab event at the hierarchy's coordinate origin */
} rel_spacetime;


/* Visits the meshes the ray can meet within [ray->s_min, s_max], nearest first; `seen` selects
 * the hierarchy of apparent boxes (rays from the origin event only). Returns 0, or -1 when
 * the hierarchy is deeper than the traversal stack holds (the traversal stopped, perhaps after
 * some meshes: the caller then tries every group). */
int rel_spacetime_trace(const rel_spacetime *st, int seen, const rel_st_ray *ray, double s_max,
                        rel_st_leaf_fn leaf, void *user);

/* Fills ray->inv_d from ray->d. */
void rel_st_ray_prepare(rel_st_ray *ray);

/* The four child tests of a node of the apparent-box hierarchy (for tests): bit i of the
 * result is set when child i can be met, with its range in s_in[i], s_out[i]. `simd` 0 forces
 * the scalar code. Slabs of zero velocity at anchor 0, except in nodes of single meshes, which
 * hold the meshes' moving boxes. */
unsigned rel_st_wide_test(const rel_st_wide *node, const rel_st_ray *ray, double s_max, int simd,
                          double s_in[REL_ST_LANES], double s_out[REL_ST_LANES]);

/* The eight child tests of a six-dimensional node (for tests), `magnitude` as in
 * rel_spacetime. The scalar code (`simd` 0) gives the exact ranges of the stored boxes; the
 * vector code in single precision gives ranges that hold them. */
unsigned rel_st_wide8_test(const rel_st_wide8 *node, const rel_st_ray *ray, double s_max,
                           double magnitude, int simd, double s_in[REL_ST_LANES8],
                           double s_out[REL_ST_LANES8]);

/* Builds the hierarchy for a prepared scene, in lab coordinates relative to `origin`, the
 * observation event (anchors are the retarded times as seen from it). Requires the rest-frame
 * geometry; with `classical`, the classical geometry instead, for the classical snapshot
 * (light delay off): every ray then lives at the origin's lab time, each mesh stands where the
 * snapshot has it at that time, and the apparent boxes are the meshes' boxes, which serve
 * every ray. */
rel_result rel_spacetime_build(rel_spacetime *st, const struct rel_scene_s *scene,
                               rel_event origin, int classical);
void rel_spacetime_release(rel_spacetime *st);

#endif
