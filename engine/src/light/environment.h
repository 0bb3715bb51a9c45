/* The World as a light to sample: directions drawn in the lab, where the World is at rest, in
 * proportion to its radiance (an equirectangular image's luminance over the sphere, or uniformly
 * for a constant colour, which only moving surfaces sample), for next-event estimation combined
 * with BSDF sampling by MIS. */
#ifndef REL_LIGHT_ENVIRONMENT_H
#define REL_LIGHT_ENVIRONMENT_H

#include "../scene/scene.h"

/* A piecewise-constant distribution over cells of the sphere: columns in Blender's azimuth u,
 * rows in v (z = sin(pi (v - 1/2)), rows from the nadir), uniform in solid angle inside a cell. */
typedef struct rel_environment {
    int enabled;          /* the World gives light */
    uint32_t width, height; /* cells; 0 x 0: uniform over the sphere (a constant colour) */
    double *row_cdf;      /* height + 1: cumulative row weights, from 0 to 1 */
    double *cell_cdf;     /* height * (width + 1): cumulative weights within each row */
    double *density;      /* width * height: the lab solid-angle density inside each cell */
} rel_environment;

/* Builds the distribution of the render's World (desc->background times its image). */
rel_result rel_environment_build(rel_environment *env, const struct rel_scene_s *scene,
                                 const rel_render_desc *desc);
void rel_environment_release(rel_environment *env);

/* A lab direction from two uniform numbers; *pdf receives its lab solid-angle density. */
rel_vec3 rel_environment_sample(const rel_environment *env, double u1, double u2, double *pdf);

/* The lab solid-angle density with which rel_environment_sample draws the lab direction d. */
double rel_environment_pdf(const rel_environment *env, rel_vec3 d);

#endif
