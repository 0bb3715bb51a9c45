/* The relativistic path tracer (the seed's path integrator, recursive multiple-frame
 * intersection): each hit event becomes, in the rest frame of the surface hit, the origin of the
 * next backward ray, which is traced across all motion groups again. Surfaces are Lambertian
 * with their base colour and emit their emission radiance; the background lights the scene.
 *
 * Colour is carried unchanged between frames: with the Doppler shift and the searchlight effect
 * off, radiance is not transformed (both come with spectral transport). */
#include "integrator.h"

#include <math.h>
#include <string.h>

enum { ROULETTE_AFTER = 3 };

/* A cosine-distributed direction about the unit normal n (pdf cos(theta) / pi). */
static rel_vec3 cosine_direction(rel_vec3 n, double u1, double u2)
{
    rel_vec3 t = fabs(n.x) < 0.9 ? rel_v3(1.0, 0.0, 0.0) : rel_v3(0.0, 1.0, 0.0);
    rel_vec3 b1 = rel_v3_normalize(rel_v3_cross(n, t)), b2 = rel_v3_cross(n, b1);
    double r = sqrt(u1), phi = 2.0 * REL_PI * u2;
    double z = sqrt(1.0 - u1 > 0.0 ? 1.0 - u1 : 0.0);
    return rel_v3_normalize(rel_v3_add(rel_v3_add(rel_v3_scale(b1, r * cos(phi)),
                                                  rel_v3_scale(b2, r * sin(phi))),
                                       rel_v3_scale(n, z)));
}

void rel_path_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                     float rgba[4], rel_sample_passes *passes, uint64_t *traversals)
{
    const rel_render_desc *d = ic->desc;
    const struct rel_scene_s *scene = ic->scene;
    rel_camera_ray cr;
    rel_ray ray = rel_camera_backward_ray(ic, px, py, &cr);
    const rel_tracer *tracer = &ic->tracer;
    double L[3] = {0.0, 0.0, 0.0}, beta[3] = {1.0, 1.0, 1.0};
    float alpha = 1.0f;
    for (uint32_t bounce = 0;; bounce++) {
        rel_hit hit;
        double lab_stretch;
        int found = rel_trace(tracer, &ray, &hit, &lab_stretch, traversals);
        if (bounce == 0 && passes)
            rel_write_passes(ic, &cr, found ? &hit : NULL, lab_stretch, passes);
        if (!found) {
            /* The background, at rest in the lab; seen directly it is transparent on a
             * transparent film but still lights the scene. */
            if (bounce == 0 && d->film_transparent) {
                alpha = 0.0f;
                break;
            }
            for (int c = 0; c < 3; c++)
                L[c] += beta[c] * d->background[c];
            break;
        }
        const rel_mesh *m = &scene->meshes[hit.mesh];
        const rel_material *mat = &scene->materials[m->material_indices[hit.prim]];
        for (int c = 0; c < 3; c++)
            L[c] += beta[c] * mat->emission[c];
        if (bounce >= d->max_bounces)
            break;
        /* Bounce in the surface's rest frame. */
        rel_vec3 ng, ns;
        rel_hit_normals(m, &hit, &ng, &ns);
        double u1 = rel_rng_unit(rng), u2 = rel_rng_unit(rng);
        rel_vec3 dir = cosine_direction(ns, u1, u2);
        if (!(rel_v3_dot(dir, ng) > 0.0))
            break; /* below the geometric surface: the shading normal leaked */
        for (int c = 0; c < 3; c++)
            beta[c] *= mat->base_color[c];
        if (bounce + 1 >= ROULETTE_AFTER) {
            double q = fmax(beta[0], fmax(beta[1], beta[2]));
            q = q < 0.95 ? q : 0.95;
            if (!(rel_rng_unit(rng) < q))
                break;
            for (int c = 0; c < 3; c++)
                beta[c] /= q;
        }
        /* The next ray leaves the hit event, offset along the geometric normal by a margin far
         * above single-precision rounding at the group's scale, so it cannot hit its own
         * triangle again. */
        const rel_group *g = &scene->groups[hit.group];
        double eps = 1e-5 * g->rest.radius + 1e-9;
        ray.origin.x = rel_v3_madd(hit.event_group.x, ng, eps);
        ray.origin.t = hit.event_group.t;
        ray.dir = dir;
        ray.s_min = 0.0;
        ray.s_max = INFINITY;
        tracer = &ic->group_tracers[hit.group];
    }
    /* Premultiplied: an escaped camera ray on a transparent film contributes nothing. */
    for (int c = 0; c < 3; c++)
        rgba[c] = (float)L[c];
    rgba[3] = alpha;
}
