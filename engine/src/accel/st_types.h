/* What the spacetime hierarchy and the direction grid share: a mesh's moving box, a backward lab
 * ray as both see it, the visitor they call, and the exact range test of a box against a ray.
 * (A header of its own, so that neither structure's header needs the other's.) */
#ifndef REL_ACCEL_ST_TYPES_H
#define REL_ACCEL_ST_TYPES_H

#include <stdint.h>

typedef struct rel_st_box {
    double a_lo[3], a_hi[3]; /* the centres at t = 0, widened by the radii */
    double u_lo[3], u_hi[3]; /* the velocities */
} rel_st_box;

/* One backward lab ray as the hierarchy sees it (coordinates relative to its origin event). */
typedef struct rel_st_ray {
    double x[3], d[3];
    double inv_d[3];  /* 1 / d, or +-1e300 for a zero component (the static hierarchy's slabs) */
    double t_r, s_min;
} rel_st_ray;

/* Called for each mesh the ray can meet, nearest range first, with its group and the lab ray
 * parameters [s_in, s_out] at which it can (a group of several meshes may be called more than
 * once); returns the lab parameter of the nearest hit found so far (the traversal's far limit
 * from then on). */
typedef double (*rel_st_leaf_fn)(void *user, uint32_t group, double s_in, double s_out);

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
