/* Procedural meshes and camera helpers. */
#include "scene_kit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The object's origin is its centre: vertices are object coordinates, the centre a translation. */
static void set_common(rel_mesh_desc *m, const double centre[3])
{
    for (int i = 0; i < 3; i++)
        m->matrix_world[4 * i + 3] = centre[i];
}

int scene_kit_checkered_cube(rel_mesh_desc *m, const double centre[3], double half, int n,
                             uint32_t mat_a, uint32_t mat_b)
{
    rel_mesh_desc_default(m);
    size_t verts = 6 * (size_t)(n + 1) * (n + 1), tris = 6 * (size_t)n * n * 2;
    float *pos = malloc(verts * 3 * sizeof(float));
    uint32_t *idx = malloc(tris * 3 * sizeof(uint32_t));
    uint32_t *mat = malloc(tris * sizeof(uint32_t));
    if (!pos || !idx || !mat) {
        free(pos);
        free(idx);
        free(mat);
        return -1;
    }
    /* Each face: normal axis a with sign s; (b, c) span it so that b x c = s * e_a (outward,
     * counter-clockwise winding seen from outside). */
    size_t v = 0, t = 0;
    for (int face = 0; face < 6; face++) {
        int a = face / 2;
        double s = (face % 2) ? -1.0 : 1.0;
        int b = (a + 1) % 3, c = (a + 2) % 3;
        size_t base = v;
        for (int j = 0; j <= n; j++)
            for (int i = 0; i <= n; i++) {
                double p[3];
                p[a] = s * half;
                p[b] = s * half * (2.0 * i / n - 1.0);
                p[c] = half * (2.0 * j / n - 1.0);
                for (int k = 0; k < 3; k++)
                    pos[3 * v + k] = (float)p[k];
                v++;
            }
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                uint32_t q00 = (uint32_t)(base + (size_t)j * (n + 1) + i), q10 = q00 + 1,
                         q01 = q00 + (uint32_t)(n + 1), q11 = q01 + 1;
                uint32_t mi = ((i + j + face) % 2) ? mat_b : mat_a;
                uint32_t tri[6] = {q00, q10, q11, q00, q11, q01};
                memcpy(&idx[3 * t], tri, sizeof tri);
                mat[t] = mat[t + 1] = mi;
                t += 2;
            }
    }
    m->positions = pos;
    m->vertex_count = verts;
    m->indices = idx;
    m->triangle_count = tris;
    m->material_indices = mat;
    set_common(m, centre);
    return 0;
}

int scene_kit_uv_sphere(rel_mesh_desc *m, const double centre[3], double r, int segments,
                        uint32_t material)
{
    rel_mesh_desc_default(m);
    int rings = segments / 2;
    size_t verts = (size_t)(rings + 1) * (segments + 1);
    size_t tris = (size_t)rings * segments * 2;
    float *pos = malloc(verts * 3 * sizeof(float));
    float *nrm = malloc(verts * 3 * sizeof(float));
    uint32_t *idx = malloc(tris * 3 * sizeof(uint32_t));
    float *corner = malloc(tris * 9 * sizeof(float));
    if (!pos || !nrm || !idx || !corner) {
        free(pos);
        free(nrm);
        free(idx);
        free(corner);
        return -1;
    }
    size_t v = 0;
    for (int j = 0; j <= rings; j++) {
        double theta = 3.14159265358979323846 * j / rings;
        for (int i = 0; i <= segments; i++) {
            double phi = 2.0 * 3.14159265358979323846 * i / segments;
            double n[3] = {sin(theta) * cos(phi), sin(theta) * sin(phi), cos(theta)};
            for (int k = 0; k < 3; k++) {
                pos[3 * v + k] = (float)(r * n[k]);
                nrm[3 * v + k] = (float)n[k];
            }
            v++;
        }
    }
    size_t t = 0;
    for (int j = 0; j < rings; j++)
        for (int i = 0; i < segments; i++) {
            uint32_t a = (uint32_t)(j * (segments + 1) + i), b = a + 1,
                     c = a + (uint32_t)(segments + 1), d = c + 1;
            /* Outward winding: (a, c, d) and (a, d, b) with theta growing along j. */
            uint32_t tri[6] = {a, c, d, a, d, b};
            memcpy(&idx[3 * t], tri, sizeof tri);
            t += 2;
        }
    for (size_t k = 0; k < tris * 3; k++)
        memcpy(&corner[3 * k], &nrm[3 * idx[k]], 3 * sizeof(float));
    free(nrm);
    m->positions = pos;
    m->vertex_count = verts;
    m->indices = idx;
    m->triangle_count = tris;
    m->corner_normals = corner;
    m->material_index = material;
    set_common(m, centre);
    return 0;
}

void scene_kit_mesh_free(rel_mesh_desc *m)
{
    free((void *)m->positions);
    free((void *)m->indices);
    free((void *)m->corner_normals);
    free((void *)m->corner_uvs);
    free((void *)m->material_indices);
    rel_mesh_desc_default(m);
}

void scene_kit_look_at(double mtx[16], const double eye[3], const double target[3])
{
    double f[3], len = 0.0;
    for (int k = 0; k < 3; k++) {
        f[k] = target[k] - eye[k];
        len += f[k] * f[k];
    }
    len = sqrt(len);
    for (int k = 0; k < 3; k++)
        f[k] /= len;
    /* Camera -Z looks along f; +X = f x up, +Y = X x f. */
    double up[3] = {0.0, 0.0, 1.0};
    if (fabs(f[2]) > 0.999) {
        up[1] = 1.0;
        up[2] = 0.0;
    }
    double x[3] = {f[1] * up[2] - f[2] * up[1], f[2] * up[0] - f[0] * up[2],
                   f[0] * up[1] - f[1] * up[0]};
    double xl = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int k = 0; k < 3; k++)
        x[k] /= xl;
    double y[3] = {x[1] * f[2] - x[2] * f[1], x[2] * f[0] - x[0] * f[2],
                   x[0] * f[1] - x[1] * f[0]};
    for (int r = 0; r < 3; r++) {
        mtx[4 * r + 0] = x[r];
        mtx[4 * r + 1] = y[r];
        mtx[4 * r + 2] = -f[r];
        mtx[4 * r + 3] = eye[r];
    }
    mtx[12] = mtx[13] = mtx[14] = 0.0;
    mtx[15] = 1.0;
}
