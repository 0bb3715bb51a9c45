/* Emitters for next-event estimation: every emissive triangle, in its group's rest frame, chosen
 * with probability proportional to proper area times emitted power. */
#ifndef REL_LIGHT_EMITTERS_H
#define REL_LIGHT_EMITTERS_H

#include "../accel/groups.h"

typedef struct rel_light_tri {
    uint32_t mesh, prim, group;
    rel_vec3 p0, e1, e2;  /* vertex 0 and the two edges, group coordinates */
    rel_vec3 normal;      /* unit normal */
    double area;          /* proper area */
    double weight;        /* area times the sum of the emission's channels */
} rel_light_tri;

typedef struct rel_lights {
    rel_light_tri *tris;
    double *cdf;          /* cdf[i]: total weight of triangles 0..i */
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

#endif
