/* Motion groups: the meshes that share a velocity, and their geometry in the group's rest frame
 * (and, for the classical snapshot, in Galilean coordinates), built from the scene's description
 * before rendering and kept until the description changes. */
#ifndef REL_ACCEL_GROUPS_H
#define REL_ACCEL_GROUPS_H

#include "../scene/scene.h"
#include "../backend/bvh.h"

/* The triangles of one motion group in one set of coordinates, stored in single precision
 * relative to `centre` so that traversal happens near the origin whatever the coordinates. */
typedef struct rel_group_geometry {
    rel_bvh *bvh;        /* set i of the bvh is the group's i-th mesh */
    rel_vec3 centre;     /* centre of the bounding sphere, in the group's coordinates */
    double radius;       /* bounding-sphere radius, padded to cover single-precision rounding */
    double (*mesh_spheres)[7]; /* per mesh of the group: the centre of its box, the radius of
                                  the sphere about it that holds the box, and the box's half
                                  extents on the three axes, all padded alike */
} rel_group_geometry;

typedef struct rel_group {
    rel_frame frame;          /* rest frame: boost by the velocity, origin at the first anchor */
    uint32_t *meshes;         /* scene mesh indices */
    uint32_t mesh_count;
    int at_rest;              /* velocity exactly zero: the rest frame is the lab, translated */
    double alive_from, alive_until; /* its meshes' lifetime (lab times; they share it) */
    int mortal;               /* the lifetime is not all of time: hits outside it are dropped */
    rel_group_geometry rest;  /* coordinates of the rest frame */
    rel_group_geometry classical; /* Galilean coordinates (proper shape moved rigidly); built on
                                     first use; equal to `rest` for a group at rest */
    int classical_built;
} rel_group;

/* The render-time structures of a scene (scene->accel). */
typedef struct rel_accel {
    rel_group *groups;
    uint32_t group_count;
    uint32_t *mesh_group;     /* per scene mesh: its motion group */
    rel_bvh **protos;         /* per scene mesh: NULL, or its object-space structure, which
                                 its instances place (built on first use) */
    uint32_t proto_count;
    uint64_t revision;        /* the scene revision the groups were built for */
    uint64_t placements;      /* and its count of meshes placed anew */
    int built;
} rel_accel;

/* Groups the meshes by velocity and lifetime and builds every group's rest-frame geometry, unless already
 * built for the scene's current revision; after meshes were only placed anew, rebuilds just
 * their groups (all, when one changed group). */
rel_result rel_accel_prepare(rel_scene_t scene);

/* Builds the classical geometry of every group, if not yet built. Requires a prepared scene. */
rel_result rel_accel_prepare_classical(rel_scene_t scene);

/* Whether a group exists at lab time t. */
static inline int rel_group_alive(const rel_group *g, double t)
{
    return !g->mortal || (t >= g->alive_from && t < g->alive_until);
}

/* Frees a scene's render-time structures (NULL is a no-op). */
void rel_accel_destroy(struct rel_accel *accel);

/* The motion group of a scene mesh. Requires a prepared scene. */
static inline uint32_t rel_mesh_group(const struct rel_scene_s *scene, const rel_mesh *m)
{
    return scene->accel->mesh_group[m - scene->meshes];
}

/* A mesh vertex in its motion group's coordinates (rest frame, or Galilean for classical), in
 * double precision, exactly as the group's geometry stores it before rounding. Requires a
 * prepared scene. */
rel_vec3 rel_mesh_vertex_in_group(const struct rel_scene_s *scene, const rel_mesh *m,
                                  uint32_t vertex, int classical);

/* A sphere light's unit outward normal at a hit (world axes), from the parameters u, v its
 * intersection reports. */
rel_vec3 rel_sphere_hit_normal(float u, float v);

/* The mesh's object origin in its motion group's coordinates (a sphere light's centre). */
rel_vec3 rel_mesh_origin_in_group(const struct rel_scene_s *scene, const rel_mesh *m,
                                  int classical);

#endif
