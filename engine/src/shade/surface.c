/* Surface points: normals, sides and the colours textures give at a hit. */
#include "surface.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Interpolates three per-vertex or per-corner normals with the hit's barycentrics. */
static rel_vec3 interpolate(const float *n0, const float *n1, const float *n2, const rel_hit *hit)
{
    double w0 = 1.0 - (double)hit->u - (double)hit->v, w1 = hit->u, w2 = hit->v;
    return rel_v3(w0 * n0[0] + w1 * n1[0] + w2 * n2[0], w0 * n0[1] + w1 * n1[1] + w2 * n2[1],
                  w0 * n0[2] + w1 * n1[2] + w2 * n2[2]);
}

/* A sphere light's outward normal at a hit, from the parameters its intersection reports. */
static rel_vec3 sphere_normal(const rel_hit *hit)
{
    return rel_sphere_hit_normal(hit->u, hit->v);
}

void rel_hit_normals(const rel_mesh *m, const rel_hit *hit, rel_vec3 *geometric,
                     rel_vec3 *shading)
{
    if (m->sphere_radius > 0.0) {
        rel_vec3 n = sphere_normal(hit);
        if (rel_v3_dot(n, hit->dir_group) > 0.0)
            n = rel_v3_scale(n, -1.0);
        *geometric = *shading = n;
        return;
    }
    const uint32_t *ix = &m->indices[3 * hit->prim];
    const float *p0 = &m->positions[3 * ix[0]], *p1 = &m->positions[3 * ix[1]],
                *p2 = &m->positions[3 * ix[2]];
    rel_vec3 e1 = rel_v3((double)p1[0] - p0[0], (double)p1[1] - p0[1], (double)p1[2] - p0[2]);
    rel_vec3 e2 = rel_v3((double)p2[0] - p0[0], (double)p2[1] - p0[1], (double)p2[2] - p0[2]);
    rel_vec3 ng = rel_v3_normalize(rel_mesh_normal_to_world(m, rel_v3_cross(e1, e2)));
    rel_vec3 ns = ng;
    rel_vec3 s = rel_v3(0.0, 0.0, 0.0);
    if (m->corner_normals) {
        const float *n = &m->corner_normals[9 * hit->prim];
        s = interpolate(n, n + 3, n + 6, hit);
    } else if (m->vertex_normals) {
        s = interpolate(&m->vertex_normals[3 * ix[0]], &m->vertex_normals[3 * ix[1]],
                        &m->vertex_normals[3 * ix[2]], hit);
    }
    s = rel_mesh_normal_to_world(m, s);
    if (rel_v3_length(s) > 0.0)
        ns = rel_v3_normalize(s);
    /* Like Cycles, a back-facing hit reports flipped normals: both face the incoming ray. */
    if (rel_v3_dot(ng, hit->dir_group) > 0.0) {
        ng = rel_v3_scale(ng, -1.0);
        ns = rel_v3_scale(ns, -1.0);
    }
    *geometric = ng;
    *shading = ns;
}

rel_vec3 rel_mesh_winding_normal(const rel_mesh *m, uint32_t prim)
{
    const uint32_t *ix = &m->indices[3 * prim];
    const float *p0 = &m->positions[3 * ix[0]], *p1 = &m->positions[3 * ix[1]],
                *p2 = &m->positions[3 * ix[2]];
    rel_vec3 e1 = rel_v3((double)p1[0] - p0[0], (double)p1[1] - p0[1], (double)p1[2] - p0[2]);
    rel_vec3 e2 = rel_v3((double)p2[0] - p0[0], (double)p2[1] - p0[1], (double)p2[2] - p0[2]);
    return rel_mesh_normal_to_world(m, rel_v3_cross(e1, e2));
}

int rel_hit_front(const rel_mesh *m, const rel_hit *hit)
{
    if (m->sphere_radius > 0.0)
        return rel_v3_dot(sphere_normal(hit), hit->dir_group) < 0.0;
    return rel_v3_dot(rel_mesh_winding_normal(m, hit->prim), hit->dir_group) < 0.0;
}

/* The velocity in its group's frame of the point at x (group coordinates) of mesh m in group g
 * (zero unless the mesh turns). */
static rel_vec3 point_velocity(const struct rel_scene_s *scene, const rel_mesh *m, uint32_t g,
                               rel_vec3 x)
{
    if (!rel_mesh_spins(m))
        return rel_v3(0.0, 0.0, 0.0);
    /* Its origin is at rest in the group's frame, where it is the event of its pose. */
    rel_event o = {m->anchor, m->reference_time};
    rel_vec3 centre = rel_frame_from_lab(&scene->accel->groups[g].frame, o).x;
    return rel_v3_cross(m->spin, rel_v3_sub(x, centre));
}

/* u, or u scaled to just below c where rounding took it to c or beyond. */
static rel_vec3 speed_limit(rel_vec3 u)
{
    /* Every vertex was checked to move slower than light when the mesh was set turning; a hit
     * a rounding outside the vertices' hull may still come out at c or beyond. */
    const double top = 1.0 - 1e-9;
    double speed = rel_v3_length(u);
    return speed < top ? u : rel_v3_scale(u, top / speed);
}

void rel_point_surface_frame(const struct rel_scene_s *scene, int classical, const rel_mesh *m,
                             uint32_t g, rel_vec3 x, rel_vec3 dir, rel_surface_frame *f)
{
    f->moving = 0;
    f->stretch = 1.0;
    f->dir = dir;
    if (classical || !rel_mesh_spins(m))
        return;
    rel_vec3 u = speed_limit(point_velocity(scene, m, g, x));
    if (rel_boost_init(&f->to_local, u) != 0 ||
        rel_boost_init(&f->to_group, rel_v3_scale(u, -1.0)) != 0 || f->to_local.beta == 0.0)
        return;
    f->moving = 1;
    f->dir = rel_boost_backward_dir(&f->to_local, dir, &f->stretch);
}

void rel_hit_surface_frame(const struct rel_scene_s *scene, int classical, const rel_hit *hit,
                           rel_surface_frame *f)
{
    rel_point_surface_frame(scene, classical, &scene->meshes[hit->mesh], hit->group,
                            hit->event_group.x, hit->dir_group, f);
}

rel_vec3 rel_surface_dir_in(const rel_surface_frame *f, rel_vec3 d, double *stretch)
{
    if (!f->moving) {
        *stretch = 1.0;
        return d;
    }
    return rel_boost_backward_dir(&f->to_local, d, stretch);
}

rel_vec3 rel_surface_dir_out(const rel_surface_frame *f, rel_vec3 d, double *stretch)
{
    if (!f->moving) {
        *stretch = 1.0;
        return d;
    }
    return rel_boost_backward_dir(&f->to_group, d, stretch);
}

rel_vec3 rel_surface_normal_in(const rel_surface_frame *f, rel_vec3 n)
{
    if (!f->moving)
        return n;
    /* The plane n.x = (n.u) t of the group frame is n'.x' = 0 in the frame moving at u, with
     * n' = n - gamma / (gamma + 1) (u.n) u. */
    const rel_boost *b = &f->to_local;
    double a = b->gamma / (b->gamma + 1.0) * rel_v3_dot(b->u, n);
    return rel_v3_normalize(rel_v3_sub(n, rel_v3_scale(b->u, a)));
}

/* Bilinear lookup with repeat, texel centres at (i + 0.5) / size, as Cycles' linear
 * interpolation. */
/* Channel c of texel i: stored as floats, or as bytes (b / 255, in Blender's single-precision
 * conversion), decoded here rather than copied to floats so that a byte image costs a quarter of
 * the memory. */
static double texel(const rel_image *im, size_t i, int c)
{
    if (im->rgba)
        return im->rgba[4 * i + (size_t)c];
    return (float)im->rgba8[4 * i + (size_t)c] * (1.0f / 255.0f);
}

static double srgb_decode(double v)
{
    return v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
}

double rel_image_texel(const rel_image *im, uint32_t x, uint32_t y, int c)
{
    double v = texel(im, (size_t)y * im->width + x, c);
    return im->srgb ? srgb_decode(v) : v;
}

void rel_image_lookup(const rel_image *im, double u, double v, float out[3])
{
    double x = u * im->width - 0.5, y = v * im->height - 0.5;
    double fx = floor(x), fy = floor(y), tx = x - fx, ty = y - fy;
    long ix = (long)fx, iy = (long)fy, w = (long)im->width, h = (long)im->height;
    long x0 = ((ix % w) + w) % w, x1 = (x0 + 1) % w, y0 = ((iy % h) + h) % h, y1 = (y0 + 1) % h;
    size_t i00 = (size_t)(y0 * w + x0), i10 = (size_t)(y0 * w + x1), i01 = (size_t)(y1 * w + x0),
           i11 = (size_t)(y1 * w + x1);
    for (int c = 0; c < 3; c++) {
        double val = (1 - ty) * ((1 - tx) * texel(im, i00, c) + tx * texel(im, i10, c)) +
                     ty * ((1 - tx) * texel(im, i01, c) + tx * texel(im, i11, c));
        if (im->srgb)
            val = srgb_decode(val);
        out[c] = (float)val;
    }
}

void rel_texture_color(const struct rel_scene_s *scene, const rel_mesh *m,
                       const rel_closure_desc *c, const rel_hit *hit, float out[3])
{
    memcpy(out, c->color, 3 * sizeof(float));
    if (c->texture == REL_TEXTURE_IMAGE) {
        if (!m->corner_uvs)
            return;
        const float *uv = &m->corner_uvs[6 * hit->prim];
        double w0 = 1.0 - (double)hit->u - (double)hit->v, w1 = hit->u, w2 = hit->v;
        float texel[3];
        rel_image_lookup(&scene->images[c->image], w0 * uv[0] + w1 * uv[2] + w2 * uv[4],
                         w0 * uv[1] + w1 * uv[3] + w2 * uv[5], texel);
        for (int k = 0; k < 3; k++)
            out[k] *= texel[k];
        return;
    }
    if (c->texture != REL_TEXTURE_CHECKER)
        return;
    /* Generated coordinates of the hit: its object-space position within the mesh's bounding
     * box, then Blender's checker: the parity of the cells, with its nudge off exact cell
     * boundaries. */
    const uint32_t *ix = &m->indices[3 * hit->prim];
    double w0 = 1.0 - (double)hit->u - (double)hit->v, w1 = hit->u, w2 = hit->v;
    int cell[3];
    for (int k = 0; k < 3; k++) {
        double p = w0 * m->positions[3 * ix[0] + k] + w1 * m->positions[3 * ix[1] + k] +
                   w2 * m->positions[3 * ix[2] + k];
        /* Blender's texture space: the box about the mesh's middle, its half-size raised to
         * 1e-5 where smaller, and 1 along an axis the mesh is flat in. */
        double half = 0.5 * (double)m->bounds_size[k];
        half = half == 0.0 ? 1.0 : (half < 1e-5 ? 1e-5 : half);
        double g = (p - (m->bounds_lo[k] + 0.5 * (double)m->bounds_size[k])) / (2.0 * half) + 0.5;
        double sc = (g * c->checker_scale + 0.000001) * 0.999999;
        cell[k] = abs((int)floor(sc));
    }
    int first = ((cell[0] % 2) == (cell[1] % 2)) == (cell[2] % 2);
    if (!first)
        memcpy(out, c->checker_color, 3 * sizeof(float));
}
