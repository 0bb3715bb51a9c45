/* The albedo integrator (the seed's first-hit integrator), relativistic: the colour is the base
 * colour of the surface the backward light cone of the observation event meets first. */
#include "integrator.h"

#include <string.h>

void rel_albedo_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                       float rgba[4], rel_sample_passes *passes, uint64_t *traversals)
{
    (void)rng;
    rel_camera_ray cr;
    rel_ray ray = rel_camera_backward_ray(ic, px, py, &cr);
    rel_hit hit;
    double lab_stretch;
    int found = rel_trace_camera(ic, &ray, &hit, &lab_stretch, traversals);
    if (passes)
        rel_write_passes(ic, &cr, found ? &hit : NULL, lab_stretch, passes);
    if (!found) {
        const rel_render_desc *d = ic->desc;
        if (d->film_transparent) {
            rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0.0f;
        } else {
            rel_background(ic, &ic->tracer, ray.dir, rgba);
            rgba[3] = 1.0f;
        }
        return;
    }
    const rel_mesh *m = &ic->scene->meshes[hit.mesh];
    const rel_material *mat = &ic->scene->materials[m->material_indices[hit.prim]];
    /* The surface colour is what its lobes reflect in all (diffuse, mirror and glass tints);
     * a pure emitter reflects nothing and shows its emission, clipped to 1. */
    float reflect[3], base[3];
    int reflects = 0;
    rel_surface_color(ic->scene, m, mat, &hit, base);
    for (int c = 0; c < 3; c++) {
        reflect[c] = base[c] + mat->mirror[c] + mat->glass[c];
        reflects |= reflect[c] > 0.0f;
    }
    for (int c = 0; c < 3; c++) {
        float v = reflects ? reflect[c] : mat->emission[c];
        rgba[c] = reflects ? v : (v < 1.0f ? v : 1.0f);
    }
    rgba[3] = 1.0f;
}
