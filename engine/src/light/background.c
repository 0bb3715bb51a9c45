/* The World: a background at rest in the lab, a colour times an optional equirectangular image. */
#include "background.h"
#include "../shade/program.h"
#include "../shade/surface.h"

#include <math.h>
#include <string.h>

rel_vec3 rel_background_dir_in_lab(const rel_tracer *tracer, rel_vec3 dir)
{
    if (tracer->classical)
        return dir;
    double stretch;
    return rel_boost_backward_dir(&tracer->lab_from_source, dir, &stretch);
}

void rel_background_lab(const struct rel_scene_s *scene, const rel_render_desc *d,
                        rel_vec3 lab, const rel_path_kind *kind, float out[3])
{
    memcpy(out, d->background, 3 * sizeof(float));
    if (scene->world.register_count) {
        float regs[REL_MAX_REGISTERS];
        rel_program_run_direction(&scene->world, scene, lab, kind, regs);
        for (int c = 0; c < 3; c++) {
            float v = regs[scene->world_color + (uint32_t)c];
            out[c] *= isfinite(v) && v > 0.0f ? v : 0.0f;
        }
        return;
    }
    if (!d->background_image)
        return;
    /* Blender's equirectangular mapping: u from the azimuth, v = 1/2 + asin(z) / pi. */
    double u = 0.5 - atan2(lab.y, lab.x) / (2.0 * REL_PI);
    double v = 0.5 + asin(lab.z < -1.0 ? -1.0 : (lab.z > 1.0 ? 1.0 : lab.z)) / REL_PI;
    float texel[3];
    rel_image_lookup(&scene->images[d->background_image - 1], u, v, texel);
    for (int c = 0; c < 3; c++)
        out[c] *= texel[c];
}

void rel_background(const struct rel_scene_s *scene, const rel_render_desc *d,
                    const rel_tracer *tracer, rel_vec3 dir, const rel_path_kind *kind,
                    float out[3])
{
    /* The background is at rest in the lab: look it up along the lab direction. */
    if (!d->background_image && !scene->world.register_count) {
        memcpy(out, d->background, 3 * sizeof(float));
        return;
    }
    rel_background_lab(scene, d, rel_background_dir_in_lab(tracer, dir), kind, out);
}
