/* Helpers for the render tests. */
#include "render_util.h"
#include "scene_kit.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int test_film_alloc(test_film *f, uint32_t width, uint32_t height)
{
    size_t n = (size_t)width * height;
    memset(f, 0, sizeof *f);
    f->width = width;
    f->height = height;
    f->film.rgba = calloc(n * 4, sizeof(float));
    f->film.depth = calloc(n, sizeof(float));
    f->film.normal = calloc(n * 3, sizeof(float));
    f->film.doppler = calloc(n, sizeof(float));
    f->film.emission_time = calloc(n, sizeof(float));
    f->film.denoising_albedo = calloc(n * 3, sizeof(float));
    f->film.denoising_normal = calloc(n * 3, sizeof(float));
    if (!f->film.rgba || !f->film.depth || !f->film.normal || !f->film.doppler ||
        !f->film.emission_time || !f->film.denoising_albedo || !f->film.denoising_normal) {
        test_film_free(f);
        return -1;
    }
    return 0;
}

void test_film_free(test_film *f)
{
    free(f->film.rgba);
    free(f->film.depth);
    free(f->film.normal);
    free(f->film.doppler);
    free(f->film.emission_time);
    free(f->film.denoising_albedo);
    free(f->film.denoising_normal);
    memset(f, 0, sizeof *f);
}

void test_print_error(void *user, rel_result code, const char *message)
{
    (void)user;
    fprintf(stderr, "engine: %s (%s)\n", message, rel_result_string(code));
}

void test_error_callback(void *user, rel_result code, const char *message)
{
    test_errors *e = user;
    e->count++;
    e->last_code = code;
    snprintf(e->last, sizeof e->last, "%s", message);
}

void test_camera_desc(rel_camera_desc *cam, double tan_half_fov)
{
    rel_camera_desc_default(cam);
    cam->sensor_fit = REL_SENSOR_FIT_HORIZONTAL;
    cam->sensor_width = 36.0;
    cam->focal_length = 18.0 / tan_half_fov;
    cam->clip_start = 1e-3;
    cam->clip_end = 1e9;
}

void test_render_desc(rel_render_desc *rd, uint32_t width, uint32_t height)
{
    rel_render_desc_default(rd);
    rd->width = width;
    rd->height = height;
    rd->samples = 1;
    rd->filter_width = 0.0;
    rd->film_transparent = 1;
}

void test_pixel_dir(uint32_t x, uint32_t y, uint32_t width, uint32_t height, double tan_half_fov,
                    double dir[3])
{
    double pix = 2.0 * tan_half_fov / width;
    double px = ((double)x + 0.5 - 0.5 * width) * pix;
    double py = (0.5 * height - ((double)y + 0.5)) * pix;
    double len = sqrt(px * px + py * py + 1.0);
    dir[0] = px / len;
    dir[1] = py / len;
    dir[2] = -1.0 / len;
}

/* Renders a sphere of radius r (UV sphere, `segments` longitudes) with the test camera. */
rel_result render_sphere(const sphere_case *c, double r, int segments, double t0,
                                double tan_half, test_film *f, uint32_t *groups)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result res = rel_context_create(test_print_error, NULL, &ctx);
    if (res != REL_OK)
        return res;
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    rel_material_desc md = {.name = "white", .base_color = {1.0f, 1.0f, 1.0f}, .ior = 1.45f};
    rel_scene_add_material(scene, &md, &mat);
    rel_mesh_desc m;
    scene_kit_uv_sphere(&m, c->centre, r, segments, mat);
    m.name = "Sphere";
    memcpy(m.velocity, c->velocity, sizeof m.velocity);
    res = rel_scene_add_mesh(scene, &m, NULL);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, tan_half);
    cam.observation_time = t0;
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rel_render_stats st;
    if (res == REL_OK)
        res = rel_render(scene, &cam, &rd, &f->film, &st);
    if (groups)
        *groups = st.motion_groups;
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return res;
}

/* The closed-form outline (Penrose 1959, Terrell 1959): in the sphere's rest frame the observer
 * sees a circle of angular radius asin(R / distance) around the direction to the centre; the
 * aberration between the frames maps circles on the sky to circles. Computes the lab circle's
 * centre direction and angular radius. Written independently of the engine's formulas. */
void predicted_outline(const sphere_case *c, double r, double t0, double centre[3],
                              double *radius)
{
    const double *u = c->velocity;
    double b2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2], beta = sqrt(b2);
    double gamma = 1.0 / sqrt(1.0 - b2);
    /* Observation event (0, t0) relative to the sphere's reference event (c, 0). */
    double x[3] = {-c->centre[0], -c->centre[1], -c->centre[2]}, t = t0;
    double ux = u[0] * x[0] + u[1] * x[1] + u[2] * x[2];
    double xp[3];
    for (int i = 0; i < 3; i++)
        xp[i] = x[i] + (b2 > 0 ? (gamma - 1.0) / b2 * ux * u[i] : 0.0) - gamma * u[i] * t;
    double dist = sqrt(xp[0] * xp[0] + xp[1] * xp[1] + xp[2] * xp[2]);
    double alpha_rest = asin(r / dist);
    double axis[3] = {-xp[0] / dist, -xp[1] / dist, -xp[2] / dist}; /* observer to centre */
    /* A unit vector perpendicular to the axis in the plane of the axis and u. */
    double n[3];
    double uhat[3] = {0, 0, 0};
    if (beta > 0)
        for (int i = 0; i < 3; i++)
            uhat[i] = u[i] / beta;
    double proj = uhat[0] * axis[0] + uhat[1] * axis[1] + uhat[2] * axis[2];
    for (int i = 0; i < 3; i++)
        n[i] = uhat[i] - proj * axis[i];
    double nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (nl < 1e-9) {
        /* Motion along the axis (or none): any perpendicular will do. */
        double a[3] = {1, 0, 0};
        if (fabs(axis[0]) > 0.9)
            a[0] = 0, a[1] = 1;
        double d = a[0] * axis[0] + a[1] * axis[1] + a[2] * axis[2];
        for (int i = 0; i < 3; i++)
            n[i] = a[i] - d * axis[i];
        nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    }
    for (int i = 0; i < 3; i++)
        n[i] /= nl;
    /* The two extreme rim directions in that plane, mapped to the lab by the textbook
     * aberration of a backward ray under the boost by -u:
     *     cos(theta_lab) = (cos(theta') - beta) / (1 - beta cos(theta')) along u_hat. */
    double rim_lab[2][3];
    for (int k = 0; k < 2; k++) {
        double sgn = k ? -1.0 : 1.0;
        double dr[3];
        for (int i = 0; i < 3; i++)
            dr[i] = cos(alpha_rest) * axis[i] + sgn * sin(alpha_rest) * n[i];
        double mu = uhat[0] * dr[0] + uhat[1] * dr[1] + uhat[2] * dr[2];
        double par = (mu - beta) / (1.0 - beta * mu);
        double len = 0.0;
        for (int i = 0; i < 3; i++) {
            double perp = dr[i] - mu * uhat[i];
            rim_lab[k][i] = par * uhat[i] + perp / (gamma * (1.0 - beta * mu));
            len += rim_lab[k][i] * rim_lab[k][i];
        }
        for (int i = 0; i < 3; i++)
            rim_lab[k][i] /= sqrt(len);
    }
    double cl = 0.0, dot = 0.0;
    for (int i = 0; i < 3; i++) {
        centre[i] = rim_lab[0][i] + rim_lab[1][i];
        cl += centre[i] * centre[i];
        dot += rim_lab[0][i] * rim_lab[1][i];
    }
    for (int i = 0; i < 3; i++)
        centre[i] /= sqrt(cl);
    *radius = 0.5 * acos(fmax(-1.0, fmin(1.0, dot)));
}

int test_film_finite(const test_film *f)
{
    size_t n = (size_t)f->width * f->height;
    for (size_t i = 0; i < n; i++) {
        for (int c = 0; c < 4; c++)
            if (!isfinite(f->film.rgba[4 * i + c]))
                return 0;
        for (int c = 0; c < 3; c++)
            if ((f->film.normal && !isfinite(f->film.normal[3 * i + c])) ||
                (f->film.denoising_albedo && !isfinite(f->film.denoising_albedo[3 * i + c])) ||
                (f->film.denoising_normal && !isfinite(f->film.denoising_normal[3 * i + c])))
                return 0;
        if ((f->film.depth && !isfinite(f->film.depth[i])) ||
            (f->film.doppler && !isfinite(f->film.doppler[i])) ||
            (f->film.emission_time && !isfinite(f->film.emission_time[i])))
            return 0;
    }
    return 1;
}

void test_film_mean(const test_film *f, double mean[3])
{
    size_t n = (size_t)f->width * f->height;
    mean[0] = mean[1] = mean[2] = 0.0;
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            mean[k] += f->film.rgba[4 * i + k] / (double)n;
}

rel_result test_add_wall(rel_scene_t scene, const char *name, uint32_t material, double z,
                         double velocity_z)
{
    const float pos[12] = {-20, -20, 0, 20, -20, 0, 20, 20, 0, -20, 20, 0};
    const uint32_t idx[6] = {0, 1, 2, 0, 2, 3};
    rel_mesh_desc m;
    rel_mesh_desc_default(&m);
    m.name = name;
    m.positions = pos;
    m.vertex_count = 4;
    m.indices = idx;
    m.triangle_count = 2;
    m.material_index = material;
    m.matrix_world[11] = z;
    m.velocity[2] = velocity_z;
    return rel_scene_add_mesh(scene, &m, NULL);
}

void test_ortho_camera(rel_camera_desc *cam)
{
    rel_camera_desc_default(cam);
    cam->type = REL_CAMERA_ORTHOGRAPHIC;
    cam->ortho_scale = 4.0;
    cam->clip_start = 1e-3;
    cam->clip_end = 1e30;
}
