/* The emitter table for light sampling. */
#include "emitters.h"
#include "../scene/context.h"
#include "../shade/material.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double emission_weight(const float e[3])
{
    return (double)e[0] + (double)e[1] + (double)e[2];
}

/* A triangle in group coordinates, with its proper area (the mesh is static in its group). */
static void triangle_in_group(const struct rel_scene_s *scene, const rel_mesh *m, uint32_t prim,
                              int classical, rel_light_tri *t)
{
    const uint32_t *ix = &m->indices[3 * prim];
    rel_vec3 a = rel_mesh_vertex_in_group(scene, m, ix[0], classical);
    rel_vec3 b = rel_mesh_vertex_in_group(scene, m, ix[1], classical);
    rel_vec3 c = rel_mesh_vertex_in_group(scene, m, ix[2], classical);
    t->p0 = a;
    t->e1 = rel_v3_sub(b, a);
    t->e2 = rel_v3_sub(c, a);
    rel_vec3 n = rel_v3_cross(t->e1, t->e2);
    t->area = 0.5 * rel_v3_length(n);
    t->normal = rel_v3_normalize(n);
}

rel_result rel_lights_build(rel_lights *lights, const struct rel_scene_s *scene, int classical)
{
    memset(lights, 0, sizeof *lights);
    size_t n = 0;
    for (uint32_t mi = 0; mi < scene->mesh_count; mi++) {
        const rel_mesh *m = &scene->meshes[mi];
        for (size_t t = 0; t < m->triangle_count; t++)
            n += emission_weight(scene->materials[m->material_indices[t]].emission) > 0.0;
    }
    if (n == 0)
        return REL_OK;
    lights->tris = malloc(n * sizeof(rel_light_tri));
    lights->cdf = malloc(n * sizeof(double));
    lights->mesh_first = malloc((scene->mesh_count + 1) * sizeof(uint32_t));
    if (!lights->tris || !lights->cdf || !lights->mesh_first) {
        rel_lights_release(lights);
        return rel_report(scene->ctx, REL_ERROR_OUT_OF_MEMORY, "out of memory listing emitters");
    }
    for (uint32_t mi = 0; mi < scene->mesh_count; mi++) {
        const rel_mesh *m = &scene->meshes[mi];
        lights->mesh_first[mi] = lights->count;
        for (size_t t = 0; t < m->triangle_count; t++) {
            if (!(emission_weight(scene->materials[m->material_indices[t]].emission) > 0.0))
                continue;
            /* A textured emission weighs what its program gives over the triangle. */
            double w = rel_material_emission_estimate(scene, m, (uint32_t)t);
            if (!(w > 0.0))
                continue; /* (found by bouncing only, where it emits after all) */
            rel_light_tri *lt = &lights->tris[lights->count];
            lt->mesh = mi;
            lt->prim = (uint32_t)t;
            lt->group = rel_mesh_group(scene, m);
            triangle_in_group(scene, m, (uint32_t)t, classical, lt);
            lt->weight = w * lt->area;
            lights->total += lt->weight;
            lights->cdf[lights->count] = lights->total;
            lights->count++;
        }
    }
    lights->mesh_first[scene->mesh_count] = lights->count;
    return REL_OK;
}

void rel_lights_release(rel_lights *lights)
{
    free(lights->tris);
    free(lights->cdf);
    free(lights->mesh_first);
    memset(lights, 0, sizeof *lights);
}

const rel_light_tri *rel_lights_pick(const rel_lights *lights, double xi, double *prob)
{
    if (lights->count == 0 || !(lights->total > 0.0))
        return NULL;
    double target = xi * lights->total;
    uint32_t lo = 0, hi = lights->count - 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (lights->cdf[mid] > target)
            hi = mid;
        else
            lo = mid + 1;
    }
    *prob = lights->tris[lo].weight / lights->total;
    return &lights->tris[lo];
}

double rel_lights_prob(const rel_lights *lights, const struct rel_scene_s *scene, uint32_t mesh,
                       uint32_t prim, int classical, rel_light_tri *tri)
{
    const rel_mesh *m = &scene->meshes[mesh];
    triangle_in_group(scene, m, prim, classical, tri);
    if (!(lights->total > 0.0) || !lights->mesh_first)
        return 0.0;
    /* The mesh's emitters are listed by triangle. */
    uint32_t lo = lights->mesh_first[mesh], hi = lights->mesh_first[mesh + 1];
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (lights->tris[mid].prim < prim)
            lo = mid + 1;
        else
            hi = mid;
    }
    if (lo == lights->mesh_first[mesh + 1] || lights->tris[lo].prim != prim)
        return 0.0;
    return lights->tris[lo].weight / lights->total;
}

double rel_light_tri_pdf(double select_prob, double area, rel_vec3 light_normal, rel_vec3 x_e,
                         rel_vec3 y, double stretch_es)
{
    rel_vec3 d = rel_v3_sub(y, x_e);
    double r2 = rel_v3_dot(d, d);
    double cos_y = fabs(rel_v3_dot(light_normal, d)) / sqrt(r2);
    if (!(cos_y > 1e-12) || !(area > 0.0))
        return 0.0;
    return select_prob * r2 / (area * cos_y) * stretch_es * stretch_es;
}

double rel_emission_factor(const rel_mesh *m, rel_vec3 emitted)
{
    if (m->spread) {
        /* Cycles' soft-box grid: the share of the light the slats let through at an angle a
         * to the axis, falling with tan a to 0 at half the spread, normalised to keep the
         * power. */
        double c = rel_v3_dot(emitted, m->spread_axis);
        if (!(c > 0.0))
            return 0.0;
        double tan_a = sqrt(fmax(0.0, 1.0 - c * c)) / c;
        return fmax((m->spread_tan - tan_a) * m->spread_norm, 0.0);
    }
    if (!m->spot)
        return 1.0;
    double att;
    if (m->spot_scaled) {
        /* Cycles 4: the direction's cosine to the axis in the frame the scale stretches; the
         * cone cuts or fades, with no cosine factor inside it. */
        rel_vec3 s = rel_v3(rel_v3_dot(emitted, m->spot_u), rel_v3_dot(emitted, m->spot_v),
                            rel_v3_dot(emitted, m->spot_w));
        double len = rel_v3_length(s);
        double z = len > 0.0 ? s.z / len : -1.0;
        if (z <= m->spot_cos_half)
            return 0.0;
        double t = z - m->spot_cos_half;
        if (!(t < m->spot_smooth && m->spot_smooth > 0.0))
            return 1.0;
        double x = t / m->spot_smooth;
        return x * x * (3.0 - 2.0 * x);
    }
    att = rel_v3_dot(emitted, m->spot_axis);
    if (att <= m->spot_cos_half)
        return 0.0;
    double t = att - m->spot_cos_half;
    if (t < m->spot_smooth && m->spot_smooth > 0.0) {
        double x = t / m->spot_smooth;
        att *= x * x * (3.0 - 2.0 * x);
    }
    return att;
}
