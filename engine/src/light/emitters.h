/* Emitters for next-event estimation, in their groups' rest frames: every emissive triangle,
 * every sphere light and every rectangle light (its two triangles as one), chosen with
 * probability proportional to proper area times emitted power; how a point on each is drawn as
 * seen from a shading event, with its density; and the emission profiles. */
#ifndef REL_LIGHT_EMITTERS_H
#define REL_LIGHT_EMITTERS_H

#include "../accel/groups.h"

typedef enum rel_emitter_kind {
    REL_EMITTER_TRIANGLE = 0, /* a direction uniform in its spherical triangle where the
                                 shading point is near (closer to its plane than its longest
                                 edge is long), else a point uniform in its area */
    REL_EMITTER_SPHERE,       /* a direction uniform in the cone the sphere fills */
    REL_EMITTER_RECTANGLE     /* a direction uniform in its spherical rectangle (by area where
                                 that is too small to measure) */
} rel_emitter_kind;

typedef struct rel_emitter {
    uint32_t mesh, prim, group; /* prim: the triangle (0 for a sphere or a rectangle) */
    rel_emitter_kind kind;
    rel_vec3 p0, e1, e2;  /* group coordinates: a triangle's vertex 0 and two edges; a
                             rectangle's corner and its two (perpendicular) sides; a sphere's
                             centre (p0) */
    rel_vec3 normal;      /* unit normal of the lit side (triangle, rectangle) */
    double radius;        /* sphere */
    double area;          /* proper area */
    double weight;        /* area times the sum of the emission's channels (a node
                             program's averaged over the triangle) */
    int facing;           /* a flat emitter that emits from one side only: +1 the side
                             `normal` points to, -1 the other; 0 both sides (or a sphere) */
} rel_emitter;

/* A node of a motion group's light tree: the box of its emitters (group coordinates), the cone
 * of the directions their lit sides face (axis and half-angle; pi or more: every way), and their
 * total weight; an inner node has two children, a leaf one emitter. */
typedef struct rel_light_node {
    double lo[3], hi[3];
    double axis[3], theta;
    double weight;
    int32_t child[2];     /* -1 -1: a leaf */
    int32_t parent;       /* -1: a root */
    uint32_t emitter;     /* a leaf's */
} rel_light_node;

/* The emitters, and per motion group a light tree over the group's emitters: a group is chosen
 * by its emitters' total weight, then an emitter by descending its tree, each child in
 * proportion to its importance seen from the shading point: weight over squared distance to
 * its box (no less than the box's half-diagonal), times the cosine by which the shading point
 * may lie off its emitters' cone of facing directions (zero beyond a right angle: one-sided
 * emitters all facing away). The light-BVH of Conty Estevez and Kulla 2018. */
typedef struct rel_lights {
    rel_emitter *emitters;
    uint32_t *mesh_first; /* mesh_count + 1: where each mesh's emitters start (they are listed
                             by mesh, then triangle) */
    uint32_t count;
    double total;
    rel_light_node *nodes;
    uint32_t node_count;
    uint32_t *leaf;       /* per emitter: its leaf node */
    uint32_t group_count; /* the scene's motion groups: */
    int32_t *group_root;  /* per group: its tree's root node, or -1 (no emitter) */
    double *group_weight; /* per group: its emitters' total weight */
    uint32_t lit_count;   /* the groups with emitters, */
    uint32_t *lit_groups; /* in order, */
    double *lit_cdf;      /* and the running total of their weights */
} rel_lights;

/* Collects the emitters of a prepared scene. */
rel_result rel_lights_build(rel_lights *lights, const struct rel_scene_s *scene, int classical);
void rel_lights_release(rel_lights *lights);

/* Picks a motion group for xi in [0, 1), by its emitters' weight; *prob receives the
 * probability and *xi is rescaled to [0, 1) for the next choice. */
uint32_t rel_lights_pick_group(const rel_lights *lights, double *xi, double *prob);

/* Picks an emitter of group g as seen from point x of the group's coordinates, for xi in
 * [0, 1); *prob receives its probability within the group. */
const rel_emitter *rel_lights_pick(const rel_lights *lights, uint32_t g, rel_vec3 x, double xi,
                                   double *prob);

/* The selection probability (group and emitter) of the emitter that triangle prim of mesh
 * belongs to, seen from point x of its group's coordinates (0 for a non-emitter); *em receives
 * that emitter. */
double rel_lights_prob(const rel_lights *lights, const struct rel_scene_s *scene, uint32_t mesh,
                       uint32_t prim, int classical, rel_vec3 x, rel_emitter *em);

/* Draws a point *y of the emitter seen from x (both in the emitter's rest frame) for (u1, u2)
 * in [0, 1)^2, with *pdf its solid-angle density at x in that frame (the selection not
 * included); *u, *v receive the point's surface parameters: a triangle's barycentrics (0 on
 * a sphere or rectangle light, whose materials read none).
 * Returns 0 where x cannot see the emitter's lit side (nothing drawn). */
int rel_emitter_sample(const rel_emitter *em, rel_vec3 x, double u1, double u2, rel_vec3 *y,
                       double *pdf, float *u, float *v);

/* The solid-angle density, in the emitter's rest frame, with which rel_emitter_sample draws
 * point y of the emitter from x (0 where it cannot). Light sampling's density in the shading
 * surface's frame is that times the selection probability times stretch_es^2, stretch_es the
 * ray-parameter scale of the map from the emitter's frame to the shading frame: solid angles
 * change by dOmega_e / dOmega_s = stretch_es^2 (docs/physics.md). */
double rel_emitter_pdf(const rel_emitter *em, rel_vec3 x, rel_vec3 y);

/* How much of its emission a mesh sends along `emitted` (a unit direction in its rest frame,
 * away from it): 1, or the spot cone's attenuation as Cycles computes it. */
double rel_emission_factor(const rel_mesh *m, rel_vec3 emitted);

#endif
