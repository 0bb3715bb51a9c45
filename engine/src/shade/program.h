/* Node programs: a material's shader nodes as operations over registers (checked when the
 * material is added, scene/program.c), run at each hit in the surface's rest frame. */
#ifndef REL_SHADE_PROGRAM_H
#define REL_SHADE_PROGRAM_H

#include "../accel/trace.h"

/* Runs the program at a hit: regs (register_count floats) receive the registers' final
 * values. */
void rel_program_run(const rel_program *p, const struct rel_scene_s *scene, const rel_mesh *m,
                     const rel_hit *hit, float *regs);

/* Runs the World's program along a lab direction (every coordinate is that direction) for a
 * ray of the given kind (NULL: none, as for the World's table). */
void rel_program_run_direction(const rel_program *p, const struct rel_scene_s *scene,
                               rel_vec3 dir, const rel_path_kind *kind, float *regs);

/* The scene's blackbody table (built when a program needs it) at a temperature, clamped to its
 * range (*clamped receives it when not NULL): rgb the colour of luminance 1 (as
 * rel_blackbody_rgb), and the return value the Planck spectrum's normalisation to luminance 1
 * (as rel_blackbody_normalization), both interpolated in log T. */
/* Blender's default tangent at a hit (its Tangent node's Radial about Z): about the object's Z
 * axis through the middle of its texture space, in world axes (not yet perpendicular to the
 * normal). */
rel_vec3 rel_hit_radial_tangent(const rel_mesh *m, const rel_hit *hit);

double rel_program_blackbody(const struct rel_scene_s *scene, float kelvin, float rgb[3],
                             double *clamped);

#endif
