/* Multiple-frame intersection with double-precision re-centring. */
#include "trace.h"
#include "../api/context.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

rel_result rel_tracer_init(rel_tracer *tr, const struct rel_scene_s *scene, const rel_frame *source,
                           int classical, int source_group)
{
    tr->scene = scene;
    tr->classical = classical;
    tr->source = *source;
    tr->group_count = scene->group_count;
    tr->groups = NULL;
    rel_boost_init(&tr->lab_from_source, rel_v3_scale(source->boost.u, -1.0));
    if (scene->group_count == 0)
        return REL_OK;
    tr->groups = calloc(scene->group_count, sizeof(rel_trace_group));
    if (!tr->groups)
        return rel_report(scene->ctx, REL_ERROR_OUT_OF_MEMORY, "out of memory setting up a render");
    for (uint32_t i = 0; i < scene->group_count; i++) {
        rel_trace_group *tg = &tr->groups[i];
        const rel_group *g = &scene->groups[i];
        tg->group = g;
        tg->geom = classical ? &g->classical : &g->rest;
        tg->map = rel_frame_map_between(source, &g->frame);
        tg->galilean_t = source->origin.t - g->frame.origin.t;
        /* Rays leaving a surface of group i, traced back into group i, stay in its coordinates
         * exactly: the two boosts through the lab would cancel only to rounding. */
        tg->identity = (int)i == source_group;
    }
    return REL_OK;
}

rel_event rel_tracer_event_in_group(const rel_tracer *tr, uint32_t group, rel_event e)
{
    const rel_trace_group *tg = &tr->groups[group];
    if (tg->identity)
        return e;
    if (!tr->classical)
        return rel_frame_map_event(&tg->map, e);
    /* Galilean coordinates of the group at the event's time: the source frame's point x is at
     * x + (O_src - O_grp) + v_src t - v_grp t_grp in the group's coordinates. */
    rel_event og;
    rel_vec3 o = rel_v3_add(e.x, tg->map.shift_x);
    o = rel_v3_madd(o, tr->source.boost.u, e.t);
    og.t = e.t + tg->galilean_t;
    og.x = rel_v3_madd(o, tg->group->frame.boost.u, -og.t);
    return og;
}

void rel_tracer_release(rel_tracer *tr)
{
    free(tr->groups);
    tr->groups = NULL;
}

int rel_trace(const rel_tracer *tr, const rel_ray *ray, rel_hit *hit, double *lab_stretch,
              uint64_t *traversals)
{
    double best = ray->s_max;
    int found = 0;
    /* The first half of every frame map (source to lab) is the same for all groups: do it once
     * per ray. The result equals rel_frame_map_event / rel_frame_map_backward_dir exactly. */
    rel_event lab = ray->origin;
    rel_vec3 d_lab = ray->dir;
    double stretch_lab = 1.0;
    if (!tr->classical) {
        lab = rel_boost_event(&tr->lab_from_source, ray->origin);
        d_lab = rel_boost_backward_dir(&tr->lab_from_source, ray->dir, &stretch_lab);
    }
    *lab_stretch = stretch_lab;
    for (uint32_t gi = 0; gi < tr->group_count; gi++) {
        const rel_trace_group *tg = &tr->groups[gi];
        rel_event og;
        rel_vec3 d;
        double stretch;
        if (tg->identity) {
            og = ray->origin;
            d = ray->dir;
            stretch = 1.0;
        } else if (tr->classical) {
            /* Light is instantaneous: directions and parameters are unchanged. */
            og = rel_tracer_event_in_group(tr, gi, ray->origin);
            d = ray->dir;
            stretch = 1.0;
        } else {
            rel_event e = {rel_v3_add(lab.x, tg->map.shift_x), lab.t + tg->map.shift_t};
            og = rel_boost_event(&tg->map.b_from_lab, e);
            double st;
            d = rel_boost_backward_dir(&tg->map.b_from_lab, d_lab, &st);
            stretch = stretch_lab * st;
        }
        /* Re-centre on the group's bounding sphere in double precision: the closest-approach
         * offset q is formed without the cancellation of |o - c|^2 - r^2. */
        const rel_group_geometry *geom = tg->geom;
        rel_vec3 rel = rel_v3_sub(og.x, geom->centre);
        double b = rel_v3_dot(rel, d);
        rel_vec3 q = rel_v3_madd(rel, d, -b);
        double disc = geom->radius * geom->radius - rel_v3_dot(q, q);
        if (!(disc >= 0.0))
            continue;
        double h = sqrt(disc);
        /* Plain comparisons: every operand is finite here, and fmin/fmax are library calls. */
        double s_lo = -b - h, s_hi = -b + h;
        double clip_lo = ray->s_min * stretch, clip_hi = best * stretch;
        s_lo = s_lo > clip_lo ? s_lo : clip_lo;
        s_hi = s_hi < clip_hi ? s_hi : clip_hi;
        if (!(s_lo <= s_hi))
            continue;
        rel_vec3 start = rel_v3_madd(rel, d, s_lo);
        float org[3] = {(float)start.x, (float)start.y, (float)start.z};
        float dir[3] = {(float)d.x, (float)d.y, (float)d.z};
        /* Widen the far limit by a few single-precision ulps so rounding never culls the hit;
         * the exact comparison with the best hit so far is made in double below. */
        float tfar = (float)(s_hi - s_lo) * (1.0f + 4.0f * FLT_EPSILON) + FLT_MIN;
        rel_bvh_hit bh;
        (*traversals)++;
        if (!rel_bvh_intersect(geom->bvh, org, dir, 0.0f, tfar, &bh))
            continue;
        double s_grp = s_lo + (double)bh.t;
        double s_src = s_grp / stretch;
        if (!(s_src < best) || s_src < ray->s_min)
            continue;
        /* The hit event in the group's coordinates; in the classical snapshot light is
         * instantaneous and the event keeps the ray's time. */
        hit->event_group.x = rel_v3_madd(og.x, d, s_grp);
        hit->event_group.t = tr->classical ? og.t : og.t - s_grp;
        best = s_src;
        found = 1;
        hit->s = s_src;
        hit->group = gi;
        hit->mesh = tg->group->meshes[bh.set];
        hit->prim = bh.prim;
        hit->u = bh.u;
        hit->v = bh.v;
        hit->dir_group = d;
        hit->stretch = stretch;
    }
    if (!found)
        return 0;
    /* The hit event's lab time: in the source frame the event is (x + s d, t - s). */
    rel_event src = {rel_v3_madd(ray->origin.x, ray->dir, hit->s), ray->origin.t - hit->s};
    if (tr->classical)
        hit->t_lab = ray->origin.t + tr->source.origin.t;
    else
        hit->t_lab = rel_frame_to_lab(&tr->source, src).t;
    return 1;
}
