/* Surface points: the normals of a hit, its side, and texture lookups, in the surface's rest
 * frame. */
#ifndef REL_SHADE_SURFACE_H
#define REL_SHADE_SURFACE_H

#include "../accel/trace.h"

/* Unit geometric and shading normals at a hit, in the surface's rest frame (world axes), both
 * facing the incoming ray. */
void rel_hit_normals(const rel_mesh *m, const rel_hit *hit, rel_vec3 *geometric,
                     rel_vec3 *shading);

/* Triangle prim's normal by its winding (its front's side), world axes, not normalised: the
 * object-space edges' cross product, carried as a normal (so a mirroring transform keeps the
 * front where it was). */
rel_vec3 rel_mesh_winding_normal(const rel_mesh *m, uint32_t prim);

/* 1 when the ray hit the triangle's front (the side its winding's normal points to). */
int rel_hit_front(const rel_mesh *m, const rel_hit *hit);

/* Texel (x, y)'s colour channel c (rows from the bottom), scene-linear (sRGB decoded). */
double rel_image_texel(const rel_image *im, uint32_t x, uint32_t y, int c);

/* Bilinear lookup with repeat, texel centres at (i + 0.5) / size (Cycles' linear interpolation);
 * sRGB images are decoded after filtering. */
void rel_image_lookup(const rel_image *im, double u, double v, float out[3]);

/* A closure's colour at a hit: its constant colour, the checker pattern on the mesh's generated
 * coordinates, or its colour times the image at the hit's UVs. */
void rel_texture_color(const struct rel_scene_s *scene, const rel_mesh *m,
                       const rel_closure_desc *c, const rel_hit *hit, float out[3]);

#endif
