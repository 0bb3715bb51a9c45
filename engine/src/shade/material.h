/* Materials at a hit: the closures a material yields there, in the path's channels. */
#ifndef REL_SHADE_MATERIAL_H
#define REL_SHADE_MATERIAL_H

#include "closure.h"
#include "../accel/trace.h"

/* The closures of mesh m's material at a hit (textures evaluated, dielectrics oriented by the
 * side hit), their colours in the channels of `mode` at the wavelengths of `frame` (the frame
 * of the surface); mode NULL leaves the channel colours unset (only rgb is filled). Closures
 * with nothing to give are left out. */
void rel_material_closures(const struct rel_scene_s *scene, const rel_mesh *m, const rel_hit *hit,
                           const rel_colour_mode *mode, const rel_colour_frame *frame,
                           rel_closure_list *out);

/* The transparent closures' colour in all at a hit (what a shadow ray lets through). Returns 0
 * when the material has none (the surface blocks light). */
int rel_material_transparency(const struct rel_scene_s *scene, const rel_mesh *m,
                              const rel_hit *hit, float out[3]);

/* What the material of the triangle hit emits there, in its rest frame (a node program's
 * emission evaluated at the hit; `store` holds what the result points to); *emits receives 0
 * when it emits nothing there. */
rel_emitter_colour rel_material_emission(const struct rel_scene_s *scene, const rel_mesh *m,
                                         const rel_hit *hit, float store[6], int *emits);

/* The emission of a mesh triangle's material as light sampling weighs it: the sum of its
 * channels, averaged over a few points of the triangle where a node program drives it (0 for
 * a material that emits nothing). */
double rel_material_emission_estimate(const struct rel_scene_s *scene, const rel_mesh *m,
                                      uint32_t prim);

/* The material of the triangle a hit is on. */
static inline const rel_material *rel_hit_material(const struct rel_scene_s *scene,
                                                   const rel_mesh *m, const rel_hit *hit)
{
    return &scene->materials[m->material_indices[hit->prim]];
}

#endif
