/* Rays from the observation event (camera rays of a pinhole camera) by direction.
 *
 * Every such ray starts at the hierarchy's origin, so each item (a mesh of a motion group) is,
 * for all of them, one fixed apparent sphere (see rel_spacetime) in one fixed cone of
 * directions. Directions are binned on the faces of a cube, n x n cells per face; each cell
 * lists the items whose cone overlaps it, nearest first. A camera ray looks up its cell and
 * tries the items listed until the next one starts beyond the nearest hit so far: a few sphere
 * tests instead of a descent through a tree. Items so close that their cones are wide are tried
 * by every ray; cells that would list too many items send their rays to the hierarchy. */
#ifndef REL_ACCEL_SEEN_GRID_H
#define REL_ACCEL_SEEN_GRID_H

#include "st_types.h"
#include "relativistic.h"

/* One item as the observer sees it. */
typedef struct rel_seen_item {
    double p[3];     /* the centre of a sphere holding every point of it the observer can
                        see, relative to the origin: where its centre is seen, or the centre
                        of its apparent box (rel_spacetime) */
    double r;        /* that sphere's radius (r / (1 - beta) about the seen centre, or the
                        apparent box's half diagonal), padded */
    double near;     /* |p| - r: no ray from the origin meets it at a smaller distance */
    rel_st_box box;  /* its moving box (u_lo == u_hi), centres at lab time t_anchor */
    double t_anchor;
    uint32_t group;  /* its motion group */
    int mortal;      /* it exists only for lab times in [live_lo, live_hi] (relative to the
                        origin's) */
    double live_lo, live_hi;
} rel_seen_item;

typedef struct rel_seen_grid {
    uint32_t n;               /* cells per face side */
    uint32_t *first;          /* 6 n^2 + 1 offsets into list */
    uint32_t *list;           /* indices into items, by cell, nearest first */
    uint8_t *overflow;        /* 1: the cell's rays use the hierarchy */
    uint32_t *everywhere;     /* items every ray tries, nearest first */
    uint32_t everywhere_count;
    rel_seen_item *items;
    uint32_t item_count;
    double origin_tol;        /* rays starting farther than this from the origin are not served */
} rel_seen_grid;

/* Builds the grid over `count` items (taking ownership of `items`, malloc'd). Returns
 * REL_OK with g->n == 0 when the scene is not suited to a grid (then the hierarchy serves
 * every ray), or an out-of-memory result. */
rel_result rel_seen_grid_build(rel_seen_grid *g, rel_seen_item *items, uint32_t count);
void rel_seen_grid_release(rel_seen_grid *g);

/* Visits the items the ray can meet within [ray->s_min, s_max] and returns 1, or returns 0
 * without visiting any when the grid does not serve this ray (the caller then traverses the
 * hierarchy). */
int rel_seen_grid_trace(const rel_seen_grid *g, const rel_st_ray *ray, double s_max,
                        rel_st_leaf_fn leaf, void *user);

/* The cell a direction falls in (for tests): face * n * n + row * n + column, or -1 for a
 * direction that is zero or not finite. n is at most 256 (the grid's largest), so the index
 * fits an int. */
int rel_seen_grid_cell(uint32_t n, const double d[3]);

#endif
