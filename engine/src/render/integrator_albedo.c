/* The albedo integrator (the seed's first-hit integrator), relativistic: the colour is the base
 * colour of the surface the backward light cone of the observation event meets first. */
#include "integrator.h"

#include <string.h>

/* Shading normal of a hit in the surface's rest frame (world axes), facing the incoming ray. */
static rel_vec3 hit_normal(const rel_mesh *m, const rel_hit *hit)
{
    const uint32_t *ix = &m->indices[3 * hit->prim];
    const float *p0 = &m->positions[3 * ix[0]], *p1 = &m->positions[3 * ix[1]],
                *p2 = &m->positions[3 * ix[2]];
    rel_vec3 e1 = rel_v3((double)p1[0] - p0[0], (double)p1[1] - p0[1], (double)p1[2] - p0[2]);
    rel_vec3 e2 = rel_v3((double)p2[0] - p0[0], (double)p2[1] - p0[1], (double)p2[2] - p0[2]);
    rel_vec3 ng = rel_v3_normalize(rel_mesh_normal_to_world(m, rel_v3_cross(e1, e2)));
    rel_vec3 ns = ng;
    if (m->corner_normals) {
        const float *n = &m->corner_normals[9 * hit->prim];
        double w0 = 1.0 - (double)hit->u - (double)hit->v, w1 = hit->u, w2 = hit->v;
        rel_vec3 s = rel_v3(w0 * n[0] + w1 * n[3] + w2 * n[6], w0 * n[1] + w1 * n[4] + w2 * n[7],
                            w0 * n[2] + w1 * n[5] + w2 * n[8]);
        s = rel_mesh_normal_to_world(m, s);
        if (rel_v3_length(s) > 0.0)
            ns = rel_v3_normalize(s);
    } else if (m->vertex_normals) {
        const float *n0 = &m->vertex_normals[3 * ix[0]], *n1 = &m->vertex_normals[3 * ix[1]],
                    *n2 = &m->vertex_normals[3 * ix[2]];
        double w0 = 1.0 - (double)hit->u - (double)hit->v, w1 = hit->u, w2 = hit->v;
        rel_vec3 s = rel_v3(w0 * n0[0] + w1 * n1[0] + w2 * n2[0], w0 * n0[1] + w1 * n1[1] + w2 * n2[1],
                            w0 * n0[2] + w1 * n1[2] + w2 * n2[2]);
        s = rel_mesh_normal_to_world(m, s);
        if (rel_v3_length(s) > 0.0)
            ns = rel_v3_normalize(s);
    }
    /* Like Cycles, a back-facing hit reports the flipped normal. */
    if (rel_v3_dot(ng, hit->dir_group) > 0.0)
        ns = rel_v3_scale(ns, -1.0);
    return ns;
}

void rel_albedo_sample(const rel_integrator_ctx *ic, double px, double py, float rgba[4],
                       rel_sample_passes *passes, uint64_t *traversals)
{
    const rel_camera *cam = &ic->camera;
    rel_camera_ray cr = rel_camera_generate(cam, px, py);
    rel_ray ray;
    ray.origin.x = cr.origin;
    /* In the classical snapshot time is Galilean: the camera's clock reads lab time. */
    ray.origin.t = ic->tracer.classical ? cam->observation_time - cam->frame.origin.t : cam->tau;
    ray.dir = cr.dir;
    ray.s_min = cr.s_min;
    ray.s_max = cr.s_max;
    rel_hit hit;
    double lab_stretch;
    if (!rel_trace(&ic->tracer, &ray, &hit, &lab_stretch, traversals)) {
        const rel_render_desc *d = ic->desc;
        if (d->film_transparent) {
            rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0.0f;
        } else {
            memcpy(rgba, d->background, 3 * sizeof(float));
            rgba[3] = 1.0f;
        }
        if (passes) {
            passes->depth = 1e10f;
            passes->normal[0] = passes->normal[1] = passes->normal[2] = 0.0f;
            /* The background is at rest in the lab: a moving camera sees it shifted. */
            passes->doppler = (float)(1.0 / lab_stretch);
            passes->emission_time = 0.0f;
        }
        return;
    }
    const rel_mesh *m = &ic->scene->meshes[hit.mesh];
    const rel_material *mat = &ic->scene->materials[m->material_indices[hit.prim]];
    memcpy(rgba, mat->base_color, 3 * sizeof(float));
    rgba[3] = 1.0f;
    if (passes) {
        rel_vec3 n = hit_normal(m, &hit);
        passes->depth = (float)(hit.s * cr.depth_scale);
        passes->normal[0] = (float)n.x;
        passes->normal[1] = (float)n.y;
        passes->normal[2] = (float)n.z;
        passes->doppler = (float)(1.0 / hit.stretch);
        passes->emission_time = (float)hit.t_lab;
    }
}
