/* Spacetime culling: a bounding volume hierarchy over the meshes of the motion groups by where
 * they are and how they move.
 *
 * A mesh lies, in its group's rest frame, inside a sphere of radius r about a centre whose lab
 * worldline is a + u t (a: the centre at the lab time t = 0 of the hierarchy's origin event).
 * At every lab time all of the mesh lies within r of its centre, since Lorentz contraction only
 * shrinks the sphere. A backward ray of the lab, events (x + s d, t_r - s), meets the mesh only
 * where
 *     a = x + s d + u (s - t_r) + e,   |e| <= r,
 * so a mesh is a point (a, u) of a six-dimensional space (a widened by r), and a node of the
 * hierarchy is a box [a_lo, a_hi] x [u_lo, u_hi]. On each axis the condition is that the
 * interval of x + s d + u (s - t_r) over the node's velocities meets [a_lo, a_hi]: two linear
 * inequalities in s on each side of s = t_r. Their intersection over three axes is the range of
 * ray parameters at which the ray can meet anything in the node, exact for a single mesh and
 * conservative for a node; no time window or horizon is needed, and every mesh is one leaf.
 * Meshes rather than groups are the items, so that a group of scattered objects (a fleet) costs
 * a ray only when it passes near one of them.
 *
 * A node is anchored at its own lab time: its box holds its meshes' centres at the time light
 * from them left for the observer (their retarded time), so that for rays from near the observer
 * the velocity's lever (the ray's time minus the anchor) is small and the box is tight. Meshes
 * are split by where the observer sees them and by velocity. */
#ifndef REL_RENDER_SPACETIME_H
#define REL_RENDER_SPACETIME_H

#include "../scene/scene.h"

typedef struct rel_st_box {
    double a_lo[3], a_hi[3]; /* the centres at t = 0, widened by the radii */
    double u_lo[3], u_hi[3]; /* the velocities */
} rel_st_box;

typedef struct rel_st_node {
    rel_st_box box;       /* centres at lab time t_anchor */
    double t_anchor;      /* about when rays from the observer meet the node's meshes */
    uint32_t first; /* leaf: its mesh's group; inner: left child (the right one follows it) */
    uint32_t leaf;  /* 1 for a leaf */
    uint32_t count; /* the items below it */
    uint32_t item;  /* leaf: its item (one mesh of the group) */
} rel_st_node;

/* The hierarchies as traversed: binary nodes collapsed into nodes of several children, each
 * child's box and anchor stored lane by lane so that one node's tests run side by side. The
 * apparent-sphere hierarchy has nodes of four children in double precision (four per vector). */
enum { REL_ST_LANES = 4 };
#define REL_ST_LEAF 0x80000000u /* in a child reference: a mesh (its group), not a node */

typedef struct rel_st_wide {
    _Alignas(32) double a_lo[3][REL_ST_LANES];
    double a_hi[3][REL_ST_LANES];
    double u_lo[3][REL_ST_LANES];
    double u_hi[3][REL_ST_LANES];
    double t_anchor[REL_ST_LANES];
    uint32_t ref[REL_ST_LANES]; /* a wide node's index, or a mesh's group | REL_ST_LEAF */
    uint32_t lanes;             /* children 0 .. lanes - 1 are used */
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
    uint32_t ref[REL_ST_LANES8];
    uint32_t lanes;
    uint32_t leaves;
} rel_st_wide8;

/* One backward lab ray as the hierarchy sees it (coordinates relative to its origin event). */
typedef struct rel_st_ray {
    double x[3], d[3];
    double inv_d[3];  /* 1 / d, or +-1e300 for a zero component (the static hierarchy's slabs) */
    double t_r, s_min;
} rel_st_ray;

typedef struct rel_spacetime {
    rel_st_wide8 *wide;     /* the six-dimensional hierarchy; wide[0] is the root */
    double magnitude;       /* the largest |coordinate| and |anchor| of its boxes, summed */
    /* For rays from the observation event itself (camera rays of a pinhole camera): every mesh
     * as the observer sees it. Light reaching the observer left mesh points x with
     * |x - c(t)| <= r at t = t0 - |x - x0|; the centre is seen at p = c(t_c), and since
     * |c(t) - p| = beta |t - t_c| <= beta |x - p|, every such x lies within r / (1 - beta) of p.
     * Nodes of the same kind with zero velocities: a plain 3D hierarchy of those spheres. */
    rel_st_wide *wide_seen;
    /* The same apparent spheres binned by direction (seen_grid.h): most camera rays look up a
     * short list there instead of descending the hierarchy. */
    struct rel_seen_grid *grid;
    uint32_t wide_count, wide_seen_count;
    int simd;               /* the processor has AVX2: lanes at once */
    int classical;          /* built for the classical snapshot: every mesh stands still */
    uint32_t item_count;    /* the meshes it holds */
    rel_event origin;     /* the lab event at the hierarchy's coordinate origin */
} rel_spacetime;

/* Called for each mesh the ray can meet, nearest range first, with its group and the lab ray
 * parameters [s_in, s_out] at which it can (a group of several meshes may be called more than
 * once); returns the lab parameter of the nearest hit found so far (the traversal's far limit
 * from then on). */
typedef double (*rel_st_leaf_fn)(void *user, uint32_t group, double s_in, double s_out);

/* Visits the meshes the ray can meet within [ray->s_min, s_max], nearest first; `seen` selects
 * the hierarchy of apparent spheres (rays from the origin event only). Returns 0, or -1 when
 * the hierarchy is deeper than the traversal stack holds (the traversal stopped, perhaps after
 * some meshes: the caller then tries every group). */
int rel_spacetime_trace(const rel_spacetime *st, int seen, const rel_st_ray *ray, double s_max,
                        rel_st_leaf_fn leaf, void *user);

/* Fills ray->inv_d from ray->d. */
void rel_st_ray_prepare(rel_st_ray *ray);

/* The four child tests of a node of the apparent-sphere hierarchy (for tests): bit i of the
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
 * snapshot has it at that time, and the apparent spheres are the meshes' spheres, which serve
 * every ray. */
rel_result rel_spacetime_build(rel_spacetime *st, const struct rel_scene_s *scene,
                               rel_event origin, int classical);
void rel_spacetime_release(rel_spacetime *st);

/* The range of s within [s_lo, s_hi] where, on every axis, the interval of
 * x + s d + u (s - t_rel) over u in [u_lo, u_hi] meets [a_lo, a_hi], for s where s - t_rel has
 * the sign `sign` (+1: u_hi gives the upper end; -1: u_lo does). */
static inline __attribute__((always_inline)) int rel_st_range_signed(const rel_st_box *b, const double x[3], double t_rel,
                                      const double d[3], double s_lo, double s_hi, int sign,
                                      double *s_in, double *s_out)
{
    for (int k = 0; k < 3; k++) {
        double u_up = sign > 0 ? b->u_hi[k] : b->u_lo[k];
        double u_dn = sign > 0 ? b->u_lo[k] : b->u_hi[k];
        /* The interval's upper end x + s d + u_up (s - t_rel) must reach a_lo ... */
        double slope = d[k] + u_up, gap = b->a_lo[k] - (x[k] - u_up * t_rel);
        if (slope > 0.0) {
            double s = gap / slope;
            s_lo = s > s_lo ? s : s_lo;
        } else if (slope < 0.0) {
            double s = gap / slope;
            s_hi = s < s_hi ? s : s_hi;
        } else if (gap > 0.0) {
            return 0;
        }
        /* ... and its lower end x + s d + u_dn (s - t_rel) must not pass a_hi. */
        slope = d[k] + u_dn;
        gap = b->a_hi[k] - (x[k] - u_dn * t_rel);
        if (slope > 0.0) {
            double s = gap / slope;
            s_hi = s < s_hi ? s : s_hi;
        } else if (slope < 0.0) {
            double s = gap / slope;
            s_lo = s > s_lo ? s : s_lo;
        } else if (gap < 0.0) {
            return 0;
        }
        if (!(s_lo <= s_hi))
            return 0;
    }
    *s_in = s_lo;
    *s_out = s_hi;
    return 1;
}

/* The ray parameters [*s_in, *s_out] within [s_lo, s_hi] at which the lab ray from (x, t_r)
 * with direction d can meet something in a node anchored at lab time t_anchor (its box holds
 * the centres at that time). Returns 0 when there are none. */
static inline __attribute__((always_inline)) int rel_st_box_range(const rel_st_box *b, double t_anchor, const double x[3],
                                   double t_r, const double d[3], double s_lo, double s_hi,
                                   double *s_in, double *s_out)
{
    /* The centre at lab time t is a + u (t - t_anchor); the ray is at lab time t_r - s, so the
     * velocity's lever is s - t_rel, t_rel = t_r - t_anchor, which changes sign at s = t_rel. */
    double t_rel = t_r - t_anchor;
    if (s_lo >= t_rel)
        return rel_st_range_signed(b, x, t_rel, d, s_lo, s_hi, 1, s_in, s_out);
    if (s_hi <= t_rel)
        return rel_st_range_signed(b, x, t_rel, d, s_lo, s_hi, -1, s_in, s_out);
    double in1 = 0.0, out1 = 0.0, in2 = 0.0, out2 = 0.0;
    int early = rel_st_range_signed(b, x, t_rel, d, s_lo, t_rel, -1, &in1, &out1);
    int late = rel_st_range_signed(b, x, t_rel, d, t_rel, s_hi, 1, &in2, &out2);
    if (!early && !late)
        return 0;
    *s_in = early ? in1 : in2;
    *s_out = late ? out2 : out1;
    return 1;
}

#endif
