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

/* The rest frame of the surface point hit. A point of a mesh that turns
 * (rel_scene_set_mesh_spin) moves in its group's frame; its light is shaded in its own frame. */
typedef struct rel_surface_frame {
    int moving;          /* 0: the point is at rest in its group's frame (the maps are the
                            identity) */
    rel_boost to_local;  /* the boost by the point's velocity: group frame to the point's */
    rel_boost to_group;  /* the boost by minus it: the point's frame to the group's */
    double stretch;      /* the ray's stretch from the group frame to the point's */
    rel_vec3 dir;        /* the ray's direction in the point's frame */
} rel_surface_frame;

/* The frame of point x (group coordinates) of mesh m in group g (moving only where the mesh
 * turns and light has a speed: `classical` 0), and the backward-ray direction dir of the group
 * frame in it. */
void rel_point_surface_frame(const struct rel_scene_s *scene, int classical, const rel_mesh *m,
                             uint32_t g, rel_vec3 x, rel_vec3 dir, rel_surface_frame *f);

/* The same for the point hit and the hit ray's direction. */
void rel_hit_surface_frame(const struct rel_scene_s *scene, int classical, const rel_hit *hit,
                           rel_surface_frame *f);

/* A backward-ray direction of the group frame in the point's frame (*stretch: its stretch). */
rel_vec3 rel_surface_dir_in(const rel_surface_frame *f, rel_vec3 d, double *stretch);

/* A backward-ray direction of the point's frame in the group frame (*stretch: its stretch). */
rel_vec3 rel_surface_dir_out(const rel_surface_frame *f, rel_vec3 d, double *stretch);

/* A unit normal of the surface at the point, in the point's frame: the plane that moves with
 * the point, as it is where the point is at rest. */
rel_vec3 rel_surface_normal_in(const rel_surface_frame *f, rel_vec3 n);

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
