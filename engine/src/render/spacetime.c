/* The spacetime hierarchy over motion groups: one leaf per group, median splits in the
 * six-dimensional space of centres and velocities. */
#include "spacetime.h"
#include "../api/context.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Velocities are weighed against positions for splits as lengths over this fraction of the
 * scene's light-crossing time (0.25 measured fastest of 0.05, 0.25, 1 and 4 in bench_groups). */
#define REL_ST_VELOCITY_SCALE 0.25

typedef struct item {
    double a[3];      /* the centre at lab time 0 (the observation event's) */
    double u[3];
    double r;         /* the padded radius */
    double t_seen;    /* the retarded time: light from the centre then reaches the observer */
    double key[6];    /* where the observer sees it, and the velocity scaled to a length */
    uint32_t group;
} item;

/* The lab time, relative to the observer's, at which light from the centre's worldline
 * w + u t (w: the centre at the observer's time, relative to the observer) leaves for the
 * observer: -tau with tau >= 0 and |w - u tau| = tau, written without cancellation. */
static double retarded_time(rel_vec3 w, rel_vec3 u, double one_minus_beta2)
{
    double uw = rel_v3_dot(u, w), w2 = rel_v3_dot(w, w);
    double root = sqrt(uw * uw + one_minus_beta2 * w2);
    double q = uw + root;
    return q > 0.0 ? -w2 / q : -(root - uw) / one_minus_beta2;
}

static void swap_items(item *items, uint32_t i, uint32_t j)
{
    item t = items[i];
    items[i] = items[j];
    items[j] = t;
}

/* Partially orders items[lo, hi) so that the median along `axis` sits at mid: quickselect with
 * a three-way partition, so runs of equal keys cost no more than distinct ones. */
static void select_median(item *items, uint32_t lo, uint32_t hi, uint32_t mid, int axis)
{
    while (hi - lo > 1) {
        double pivot = items[lo + (hi - lo) / 2].key[axis];
        uint32_t lt = lo, i = lo, gt = hi; /* [lo, lt) < pivot, [lt, i) == pivot, [gt, hi) > */
        while (i < gt) {
            double c = items[i].key[axis];
            if (c < pivot)
                swap_items(items, lt++, i++);
            else if (c > pivot)
                swap_items(items, i, --gt);
            else
                i++;
        }
        if (mid < lt)
            hi = lt;
        else if (mid >= gt)
            lo = gt;
        else
            return;
    }
}

/* The box of items [lo, hi) with their centres at lab time t. */
static void node_box(const item *items, uint32_t lo, uint32_t hi, double t, rel_st_box *box)
{
    for (int k = 0; k < 3; k++) {
        box->a_lo[k] = box->u_lo[k] = INFINITY;
        box->a_hi[k] = box->u_hi[k] = -INFINITY;
    }
    for (uint32_t i = lo; i < hi; i++)
        for (int k = 0; k < 3; k++) {
            const item *it = &items[i];
            double c = it->a[k] + it->u[k] * t;
            double pad = it->r + 1e-9 * (1.0 + fabs(c));
            box->a_lo[k] = c - pad < box->a_lo[k] ? c - pad : box->a_lo[k];
            box->a_hi[k] = c + pad > box->a_hi[k] ? c + pad : box->a_hi[k];
            box->u_lo[k] = it->u[k] < box->u_lo[k] ? it->u[k] : box->u_lo[k];
            box->u_hi[k] = it->u[k] > box->u_hi[k] ? it->u[k] : box->u_hi[k];
        }
}

/* Builds node `index` over items [lo, hi); returns the next free node index. */
static uint32_t build_node(rel_st_node *nodes, item *items, uint32_t index, uint32_t next,
                           uint32_t lo, uint32_t hi)
{
    rel_st_node *node = &nodes[index];
    /* Anchored at the mean time its groups are seen at. */
    double t = 0.0;
    for (uint32_t i = lo; i < hi; i++)
        t += items[i].t_seen / (hi - lo);
    node->t_anchor = t;
    node_box(items, lo, hi, t, &node->box);
    if (hi - lo == 1) {
        node->first = items[lo].group;
        node->leaf = 1;
        return next;
    }
    double klo[6], khi[6];
    memcpy(klo, items[lo].key, sizeof klo);
    memcpy(khi, items[lo].key, sizeof khi);
    for (uint32_t i = lo + 1; i < hi; i++) {
        for (int k = 0; k < 6; k++) {
            klo[k] = items[i].key[k] < klo[k] ? items[i].key[k] : klo[k];
            khi[k] = items[i].key[k] > khi[k] ? items[i].key[k] : khi[k];
        }
    }
    int axis = 0;
    for (int k = 1; k < 6; k++)
        if (khi[k] - klo[k] > khi[axis] - klo[axis])
            axis = k;
    uint32_t mid = lo + (hi - lo) / 2;
    select_median(items, lo, hi, mid, axis);
    uint32_t left = next;
    node->first = left;
    node->leaf = 0;
    next = build_node(nodes, items, left, next + 2, lo, mid);
    return build_node(nodes, items, left + 1, next, mid, hi);
}

rel_result rel_spacetime_build(rel_spacetime *st, const struct rel_scene_s *scene,
                               rel_event origin)
{
    memset(st, 0, sizeof *st);
    st->origin = origin;
    uint32_t n = scene->group_count;
    if (n == 0)
        return REL_OK;
    item *items = malloc((size_t)n * sizeof *items);
    st->nodes = malloc((size_t)2 * n * sizeof *st->nodes);
    if (!items || !st->nodes) {
        free(items);
        rel_spacetime_release(st);
        return rel_report(scene->ctx, REL_ERROR_OUT_OF_MEMORY,
                          "out of memory building the spacetime hierarchy");
    }
    double spread = 0.0;
    for (uint32_t gi = 0; gi < n; gi++) {
        const rel_group *g = &scene->groups[gi];
        rel_event centre = {g->rest.centre, 0.0};
        rel_event e = rel_frame_to_lab(&g->frame, centre);
        const rel_boost *b = &g->frame.boost;
        /* The centre at the origin's lab time, relative to the origin. */
        rel_vec3 a = rel_v3_madd(rel_v3_sub(e.x, origin.x), b->u, origin.t - e.t);
        item *it = &items[gi];
        it->group = gi;
        it->r = g->rest.radius;
        it->t_seen = retarded_time(a, b->u, b->one_minus_beta * (1.0 + b->beta));
        rel_vec3 seen = rel_v3_madd(a, b->u, it->t_seen);
        double pa[3] = {a.x, a.y, a.z}, pu[3] = {b->u.x, b->u.y, b->u.z};
        double ps[3] = {seen.x, seen.y, seen.z};
        for (int k = 0; k < 3; k++) {
            it->a[k] = pa[k];
            it->u[k] = pu[k];
            it->key[k] = ps[k];
        }
        spread += it->t_seen * it->t_seen;
    }
    /* Velocities become lengths over a fraction of the time light takes to cross the scene:
     * what a velocity difference moves groups apart by between the rays of one path. */
    double scale = REL_ST_VELOCITY_SCALE * sqrt(spread / n) + 1e-9;
    for (uint32_t gi = 0; gi < n; gi++)
        for (int k = 0; k < 3; k++)
            items[gi].key[3 + k] = items[gi].u[k] * scale;
    st->node_count = build_node(st->nodes, items, 0, 1, 0, n);
    /* The hierarchy of apparent spheres: each group at the position the observer sees its
     * centre, standing still, widened to r / (1 - beta) and padded for rounding of the ray's
     * origin. */
    st->seen = malloc((size_t)2 * n * sizeof *st->seen);
    if (!st->seen) {
        free(items);
        rel_spacetime_release(st);
        return rel_report(scene->ctx, REL_ERROR_OUT_OF_MEMORY,
                          "out of memory building the spacetime hierarchy");
    }
    for (uint32_t i = 0; i < n; i++) {
        item *it = &items[i];
        const rel_boost *b = &scene->groups[it->group].frame.boost;
        double seen[3];
        for (int k = 0; k < 3; k++)
            seen[k] = it->a[k] + it->u[k] * it->t_seen;
        it->r = it->r / b->one_minus_beta + 1e-6 * (1.0 + fabs(it->t_seen));
        for (int k = 0; k < 3; k++) {
            it->a[k] = it->key[k] = seen[k];
            it->u[k] = it->key[3 + k] = 0.0;
        }
        it->t_seen = 0.0;
    }
    st->seen_count = build_node(st->seen, items, 0, 1, 0, n);
    free(items);
    return REL_OK;
}

void rel_spacetime_release(rel_spacetime *st)
{
    free(st->nodes);
    free(st->seen);
    st->nodes = st->seen = NULL;
    st->node_count = st->seen_count = 0;
}
