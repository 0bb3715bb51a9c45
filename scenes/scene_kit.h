/* Procedural meshes for the demonstration scenes, the tests and the benchmarks. Each builder
 * fills a rel_mesh_desc whose arrays it allocates; scene_kit_mesh_free releases them. */
#ifndef SCENE_KIT_H
#define SCENE_KIT_H

#include "relativistic.h"

/* A cube of half-size `half` centred on `centre` (its origin), each face divided into
 * n x n squares whose material alternates between mat_a and mat_b like a checkerboard. */
int scene_kit_checkered_cube(rel_mesh_desc *m, const double centre[3], double half, int n,
                             uint32_t mat_a, uint32_t mat_b);

/* A UV sphere of radius r centred on `centre` (its origin) with `segments` longitudes and
 * segments / 2 latitudes, with smooth corner normals. */
int scene_kit_uv_sphere(rel_mesh_desc *m, const double centre[3], double r, int segments,
                        uint32_t material);

/* Frees the arrays a builder allocated. */
void scene_kit_mesh_free(rel_mesh_desc *m);

/* A camera matrix (row-major world-from-camera) at `eye` looking at `target`, world +Z up. */
void scene_kit_look_at(double matrix[16], const double eye[3], const double target[3]);

#endif
