/* The World's background as a light: at rest in the lab, seen along every escaping ray. */
#ifndef REL_LIGHT_BACKGROUND_H
#define REL_LIGHT_BACKGROUND_H

#include "../accel/trace.h"

/* The background's radiance along a ray (of the given kind, for the World's program; NULL:
 * none) escaping with direction dir (of the tracer's source frame): its colour, times the
 * environment image looked up in the lab. */
void rel_background(const struct rel_scene_s *scene, const rel_render_desc *desc,
                    const rel_tracer *tracer, rel_vec3 dir, const rel_path_kind *kind,
                    float out[3]);

/* The same along the lab direction lab (the World is at rest in the lab). */
void rel_background_lab(const struct rel_scene_s *scene, const rel_render_desc *desc,
                        rel_vec3 lab, const rel_path_kind *kind, float out[3]);

/* A backward-ray direction of the tracer's source frame in the lab. */
rel_vec3 rel_background_dir_in_lab(const rel_tracer *tracer, rel_vec3 dir);

#endif
