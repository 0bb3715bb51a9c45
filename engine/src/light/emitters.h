/* Emitters for next-event estimation: every emissive triangle, in its group's rest frame, chosen
 * with probability proportional to proper area times emitted power; their densities and
 * emission profiles. */
#ifndef REL_LIGHT_EMITTERS_H
#define REL_LIGHT_EMITTERS_H

#include "../accel/groups.h"

typedef struct rel_light_tri {
    uint32_t mesh, prim, group;
    rel_vec3 p0, e1, e2;  /* vertex 0 and the two edges, group coordinates */
    rel_vec3 normal;      /* unit normal */
    double area;          /* proper area */
    double weight;        /* area times the sum of the emission's channels (a node
                             program's averaged over the triangle) */
} rel_light_tri;

typedef struct rel_lights {
    rel_light_tri *tris;
    double *cdf;          /* cdf[i]: total weight of triangles 0..i */
    uint32_t *mesh_first; /* mesh_count + 1: where each mesh's triangles start in tris (they
                             are listed by mesh, then triangle) */
    uint32_t count;
    double total;
} rel_lights;

/* Collects the emissive triangles of a prepared scene. */
rel_result rel_lights_build(rel_lights *lights, const struct rel_scene_s *scene, int classical);
void rel_lights_release(rel_lights *lights);

/* Picks a triangle for xi in [0, 1); *prob receives its selection probability. */
const rel_light_tri *rel_lights_pick(const rel_lights *lights, double xi, double *prob);

/* The selection probability of triangle prim of mesh (0 for a non-emitter); *tri receives the
 * triangle in its group's coordinates (area and normal included). */
double rel_lights_prob(const rel_lights *lights, const struct rel_scene_s *scene, uint32_t mesh,
                       uint32_t prim, int classical, rel_light_tri *tri);

/* The solid-angle density, in the shading surface's frame, with which light sampling picks
 * point y of an emitter triangle (area `area`, unit normal `light_normal`, both in the emitter's
 * rest frame, chosen with probability select_prob) from the shading event x_e (the same event,
 * in the emitter's coordinates):
 *     p_e = P(triangle) r^2 / (A |cos theta_y|)          in the emitter's rest frame,
 *     p_s = p_e * stretch_es^2                            in the shading surface's frame,
 * where stretch_es is the ray-parameter scale of the map from the emitter's frame to the shading
 * frame: solid angles change by dOmega_e / dOmega_s = stretch_es^2 (docs/physics.md). */
double rel_light_tri_pdf(double select_prob, double area, rel_vec3 light_normal, rel_vec3 x_e,
                         rel_vec3 y, double stretch_es);

/* How much of its emission a mesh sends along `emitted` (a unit direction in its rest frame,
 * away from it): 1, or the spot cone's attenuation as Cycles computes it. */
double rel_emission_factor(const rel_mesh *m, rel_vec3 emitted);

#endif
