/* Catmull-Clark subdivision: a C interface over OpenSubdiv's Far layer. The implementation,
 * subdiv.cpp, is the only C++ in the engine; it catches every exception. */
#ifndef REL_BACKEND_SUBDIV_H
#define REL_BACKEND_SUBDIV_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A control cage. Arrays are borrowed for the call. */
typedef struct rel_subdiv_input {
    const float *positions;          /* vertex_count * 3 */
    uint32_t vertex_count;
    const uint32_t *face_sizes;      /* face_count, each >= 3 */
    uint32_t face_count;
    const uint32_t *face_vertices;   /* sum of face_sizes */
    const uint32_t *crease_edges;    /* crease_count * 2 vertex indices, or NULL */
    const float *crease_sharpness;   /* crease_count OpenSubdiv sharpnesses (0..10) */
    uint32_t crease_count;
    const float *vertex_sharpness;   /* vertex_count corner sharpnesses, or NULL */
    const float *face_uvs;           /* 2 floats per face corner (sum of face_sizes), or NULL */
    uint32_t level;                  /* uniform refinement level, >= 1 */
    int boundary_corners;            /* 1: sharp boundary corners (Blender "Keep Corners") */
    int uv_interpolation;            /* OpenSubdiv's FVarLinearInterpolation value, 0..5 */
    int limit;                       /* 1: place vertices on the limit surface */
    int quality;                     /* isolation level of the limit patches, 1..10 (Blender's
                                        "Quality") */
} rel_subdiv_input;

/* A refined triangle mesh; every array malloc'ed, released by rel_subdiv_output_free. */
typedef struct rel_subdiv_output {
    float *positions;        /* vertex_count * 3 */
    uint32_t vertex_count;
    uint32_t *triangles;     /* triangle_count * 3 */
    uint32_t triangle_count;
    float *vertex_normals;   /* vertex_count * 3: unit limit-surface normals (averaged face
                                normals without the limit), facing like the faces */
    float *corner_uvs;       /* triangle_count * 6, or NULL without input UVs */
    uint32_t *triangle_face; /* triangle_count: the cage face each triangle comes from */
} rel_subdiv_output;

/* Refines the cage. Returns 0, or non-zero with a message in err (nothing allocated). */
int rel_subdiv_refine(const rel_subdiv_input *in, rel_subdiv_output *out, char *err,
                      size_t err_size);

void rel_subdiv_output_free(rel_subdiv_output *out);

#ifdef __cplusplus
}
#endif

#endif
