/* World-lines in pieces: a mesh alive only over a span of lab times is met only by light that
 * left it then. An accelerated object is a chain of such inertial pieces; the chain must render
 * as the world-line it tiles, without cracks or doubled hits where the pieces meet. */
#include "test.h"
#include "render_util.h"
#include "scene_kit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A sphere of radius 2 at 0.8c (and 0.1c across), as one mesh or as `pieces` placements of it
 * (the mesh and instances) with the same pose and velocity, alive over spans that tile time at
 * `cuts`. */
static rel_result split_sphere(rel_context_t ctx, int pieces, const double *cuts, int light_delay,
                               int integrator, test_film *f)
{
    rel_scene_t scene;
    rel_result r = rel_scene_create(ctx, &scene);
    if (r != REL_OK)
        return r;
    uint32_t mat, lamp, first;
    rel_material_desc md = {.name = "white", .base_color = {0.8f, 0.7f, 0.6f}, .ior = 1.45f};
    rel_material_desc lm = {.name = "lamp", .emission = {3.0f, 3.0f, 3.0f}};
    rel_scene_add_material(scene, &md, &mat);
    rel_scene_add_material(scene, &lm, &lamp);
    const double centre[3] = {-3.0, 0.5, -8.0}, origin[3] = {0.0, 0.0, 0.0};
    const double v[3] = {0.8, 0.0, 0.1};
    rel_mesh_desc m;
    scene_kit_uv_sphere(&m, origin, 2.0, 256, mat);
    m.name = "Sphere";
    for (int k = 0; k < 3; k++) {
        m.matrix_world[4 * k + 3] = centre[k];
        m.velocity[k] = v[k];
    }
    r = rel_scene_add_mesh(scene, &m, &first);
    scene_kit_mesh_free(&m);
    for (int p = 1; p < pieces && r == REL_OK; p++) {
        rel_instance_desc d;
        rel_instance_desc_default(&d);
        d.name = "Sphere piece";
        d.mesh = first;
        for (int k = 0; k < 3; k++) {
            d.matrix_world[4 * k + 3] = centre[k];
            d.velocity[k] = v[k];
        }
        uint32_t placed;
        r = rel_scene_add_instance(scene, &d, &placed);
        if (r == REL_OK)
            r = rel_scene_set_mesh_lifetime(scene, placed, cuts[p - 1],
                                            p + 1 < pieces ? cuts[p] : INFINITY);
    }
    if (pieces > 1 && r == REL_OK)
        r = rel_scene_set_mesh_lifetime(scene, first, -INFINITY, cuts[0]);
    /* A lamp overhead at rest, for the path tracer. */
    rel_mesh_desc l;
    const double above[3] = {0.0, 12.0, -8.0};
    scene_kit_checkered_cube(&l, above, 3.0, 1, lamp, lamp);
    l.name = "Lamp";
    if (r == REL_OK)
        r = rel_scene_add_mesh(scene, &l, NULL);
    scene_kit_mesh_free(&l);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.observation_time = 8.0;
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rd.light_delay = light_delay;
    rd.integrator = (rel_integrator)integrator;
    if (integrator == REL_INTEGRATOR_PATH) {
        rd.samples = 4;
        rd.max_bounces = 2;
    }
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    return r;
}

static void check_split(rel_test_state *ts, int light_delay, int integrator)
{
    const uint32_t w = 120, h = 90;
    rel_context_t ctx;
    CHECK(rel_context_create(test_print_error, NULL, &ctx) == REL_OK);
    test_film whole, split;
    CHECK(test_film_alloc(&whole, w, h) == 0 && test_film_alloc(&split, w, h) == 0);
    CHECK(split_sphere(ctx, 1, NULL, light_delay, integrator, &whole) == REL_OK);
    /* The seen part of the sphere left it between lab times -2.6 and 0.3 (light delay on);
     * without it the snapshot is at t0 = 8. The cuts fall inside what is seen. */
    const double delayed[3] = {-1.0, -0.5, 0.0}, snapshot[3] = {-1.0, 8.0, 9.0};
    CHECK(split_sphere(ctx, 4, light_delay ? delayed : snapshot, light_delay, integrator,
                       &split) == REL_OK);
    size_t n = (size_t)w * h;
    int covered = 0, alpha_differs = 0, per_piece[4] = {0, 0, 0, 0};
    double worst = 0.0, worst_time = 0.0;
    for (size_t i = 0; i < n; i++) {
        float a = whole.film.rgba[4 * i + 3];
        covered += a > 0.0f;
        alpha_differs += a != split.film.rgba[4 * i + 3];
        for (int c = 0; c < 3; c++)
            worst = fmax(worst, fabs(whole.film.rgba[4 * i + c] - split.film.rgba[4 * i + c]));
        if (a > 0.0f && whole.film.depth[i] < 1e9f) {
            double t = whole.film.emission_time[i];
            worst_time = fmax(worst_time, fabs(t - split.film.emission_time[i]));
            int p = 0;
            while (p < 3 && t >= delayed[p])
                p++;
            per_piece[p]++;
        }
    }
    fprintf(stderr, "split world-line (light delay %d, integrator %d): %d pixels covered "
            "(%d %d %d %d per piece), %d alphas differ, colour %.3g, emission time %.3g\n",
            light_delay, integrator, covered, per_piece[0], per_piece[1], per_piece[2],
            per_piece[3], alpha_differs, worst, worst_time);
    CHECK(covered > 800);
    if (light_delay)
        for (int p = 0; p < 4; p++)
            CHECK(per_piece[p] > 50);
    CHECK(alpha_differs == 0);
    CHECK(worst <= 2e-6);
    CHECK(worst_time <= 1e-5);
    test_film_free(&whole);
    test_film_free(&split);
    rel_context_destroy(ctx);
}

/* A world-line cut into four pieces (one mesh and three instances, the same inertial motion,
 * lifetimes meeting where the seen emission times are) renders the whole world-line: the same
 * coverage pixel for pixel, the same colour and emission times. */
REL_TEST(worldlines, a_cut_world_line_renders_as_the_whole)
{
    check_split(ts, 1, REL_INTEGRATOR_ALBEDO);
}

/* The same for the path tracer, whose bounces and shadow rays start from each piece. */
REL_TEST(worldlines, a_cut_world_line_renders_as_the_whole_path_traced)
{
    check_split(ts, 1, REL_INTEGRATOR_PATH);
}

/* Without light delay the snapshot at t0 shows only the piece alive at t0. */
REL_TEST(worldlines, a_cut_world_line_renders_as_the_whole_without_light_delay)
{
    check_split(ts, 0, REL_INTEGRATOR_ALBEDO);
}

/* A wall receding at 0.5c alive only for lab times in [-6, -4): seen exactly where the light
 * reaching the camera left it then. The closed form: the pixel's ray from the origin at t0 meets
 * the wall plane z = z0 - 0.5 t at s = (z0 - 0.5 t0) / (d_z - 0.5)... written out below. */
REL_TEST(worldlines, a_lifetime_shows_the_light_that_left_within_it)
{
    const uint32_t w = 160, h = 120;
    const double tan_half = 1.2, t0 = 2.0, z0 = -6.0, vz = -0.5, from = -6.0, until = -4.0;
    rel_context_t ctx;
    CHECK(rel_context_create(test_print_error, NULL, &ctx) == REL_OK);
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    uint32_t mat, wall;
    rel_material_desc md = {.name = "white", .base_color = {1.0f, 1.0f, 1.0f}};
    rel_scene_add_material(scene, &md, &mat);
    /* Tilted about y, so that the emission times vary across the image. */
    rel_mesh_desc m;
    rel_mesh_desc_default(&m);
    const float pos[12] = {-40, -40, 0, 40, -40, 0, 40, 40, 0, -40, 40, 0};
    const uint32_t idx[6] = {0, 1, 2, 0, 2, 3};
    m.name = "Wall";
    m.positions = pos;
    m.vertex_count = 4;
    m.indices = idx;
    m.triangle_count = 2;
    m.material_index = mat;
    const double tilt = 0.6, c = cos(tilt), s = sin(tilt);
    double mw[16] = {c, 0, s, 0, 0, 1, 0, 0, -s, 0, c, z0, 0, 0, 0, 1};
    memcpy(m.matrix_world, mw, sizeof mw);
    m.velocity[2] = vz;
    CHECK(rel_scene_add_mesh(scene, &m, &wall) == REL_OK);
    CHECK(rel_scene_set_mesh_lifetime(scene, wall, from, until) == REL_OK);
    rel_camera_desc cam;
    test_camera_desc(&cam, tan_half);
    cam.observation_time = t0;
    rel_render_desc rd;
    test_render_desc(&rd, w, h);
    test_film f;
    CHECK(test_film_alloc(&f, w, h) == 0);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    /* The wall's plane n . x = n . (0, 0, z0 + vz t) with n = (s, 0, c) (the rotated +z); the
     * ray x = s_ d, t = t0 - s_. Then n.d s_ = c (z0 + vz (t0 - s_)). The plane of a wall moving
     * along z is contracted along z, but a plane stays a plane through the moving origin: its
     * normal tilts. In the lab the proper plane's z-extent shrinks by 1/gamma: the lab normal is
     * (s / gamma, 0, c) up to length (a plane x s + z' c = 0 with z' = gamma (z - ...)). */
    const double gamma = 1.0 / sqrt(1.0 - vz * vz);
    const double nx = s, nz = c * gamma; /* lab plane: nx x + nz (z - z0 - vz t) = 0 */
    int inside = 0, outside = 0, wrong = 0;
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            double d[3];
            test_pixel_dir(x, y, w, h, tan_half, d);
            double denom = nx * d[0] + nz * (d[2] + vz);
            double sp = nz * (z0 + vz * t0) / denom;
            double te = t0 - sp;
            float alpha = f.film.rgba[4 * ((size_t)y * w + x) + 3];
            /* The slope of the emission time across a pixel, for the margin. */
            double margin = 0.05;
            if (!(sp > 0.0))
                continue;
            if (te >= from + margin && te < until - margin) {
                inside++;
                wrong += alpha != 1.0f;
                if (alpha == 1.0f)
                    CHECK_NEAR(f.film.emission_time[(size_t)y * w + x], te, 1e-4 * fabs(te));
            } else if (te < from - margin || te >= until + margin) {
                outside++;
                wrong += alpha != 0.0f;
            }
        }
    fprintf(stderr, "lifetime band: %d pixels inside, %d outside, %d wrong\n", inside, outside,
            wrong);
    CHECK(inside > 2000 && outside > 2000);
    CHECK(wrong == 0);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Bad lifetimes are refused with the mesh named, and the mesh keeps its lifetime. */
REL_TEST(worldlines, bad_lifetimes_are_refused_by_name)
{
    test_errors errs = {0};
    rel_context_t ctx;
    CHECK(rel_context_create(test_error_callback, &errs, &ctx) == REL_OK);
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    rel_mesh_desc m;
    const double origin[3] = {0.0, 0.0, -5.0};
    scene_kit_uv_sphere(&m, origin, 1.0, 16, 0);
    m.name = "Probe";
    uint32_t mesh;
    uint32_t mat;
    rel_material_desc md = {.name = "white", .base_color = {1.0f, 1.0f, 1.0f}};
    rel_scene_add_material(scene, &md, &mat);
    CHECK(rel_scene_add_mesh(scene, &m, &mesh) == REL_OK);
    scene_kit_mesh_free(&m);
    CHECK(rel_scene_set_mesh_lifetime(scene, mesh, 2.0, 1.0) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(errs.last, "Probe") && strstr(errs.last, "empty"));
    CHECK(rel_scene_set_mesh_lifetime(scene, mesh, 1.0, 1.0) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(rel_scene_set_mesh_lifetime(scene, mesh, NAN, 1.0) == REL_ERROR_NOT_FINITE);
    CHECK(strstr(errs.last, "Probe") != NULL);
    CHECK(rel_scene_set_mesh_lifetime(scene, mesh, INFINITY, INFINITY) == REL_ERROR_NOT_FINITE);
    CHECK(rel_scene_set_mesh_lifetime(scene, mesh + 1, 0.0, 1.0) == REL_ERROR_BAD_INDEX);
    CHECK(rel_scene_set_mesh_lifetime(NULL, mesh, 0.0, 1.0) == REL_ERROR_INVALID_ARGUMENT);
    /* Still alive always: the camera at t0 = 0 sees it. */
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    rel_render_desc rd;
    test_render_desc(&rd, 16, 16);
    test_film f;
    CHECK(test_film_alloc(&f, 16, 16) == 0);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    CHECK(f.film.rgba[4 * (8 * 16 + 8) + 3] == 1.0f);
    /* Dead before the light the camera sees left it (at t = -4): nothing. */
    CHECK(rel_scene_set_mesh_lifetime(scene, mesh, -3.0, INFINITY) == REL_OK);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    CHECK(f.film.rgba[4 * (8 * 16 + 8) + 3] == 0.0f);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

static const double PI = 3.14159265358979323846;

/* A flat disc of radius r about `centre` in the plane y = centre[1] (a fan of n triangles),
 * at rest, turning about +y at omega radians per unit time. */
static rel_result add_turning_disc(rel_scene_t scene, const double centre[3], double r, int n,
                                   double omega, uint32_t mat, uint32_t *index)
{
    float *pos = malloc(sizeof(float) * 3 * (size_t)(n + 1));
    uint32_t *tri = malloc(sizeof(uint32_t) * 3 * (size_t)n);
    if (!pos || !tri) {
        free(pos);
        free(tri);
        return REL_ERROR_OUT_OF_MEMORY;
    }
    pos[0] = pos[1] = pos[2] = 0.0f;
    for (int i = 0; i < n; i++) {
        double a = 2.0 * PI * i / n;
        pos[3 * (i + 1)] = (float)(r * cos(a));
        pos[3 * (i + 1) + 1] = 0.0f;
        pos[3 * (i + 1) + 2] = (float)(-r * sin(a));
        tri[3 * i] = 0;
        tri[3 * i + 1] = (uint32_t)(i + 1);
        tri[3 * i + 2] = (uint32_t)((i + 1) % n + 1);
    }
    rel_mesh_desc m;
    rel_mesh_desc_default(&m);
    m.name = "Wheel";
    m.positions = pos;
    m.vertex_count = (size_t)n + 1;
    m.indices = tri;
    m.triangle_count = (size_t)n;
    m.material_index = mat;
    for (int k = 0; k < 3; k++)
        m.matrix_world[4 * k + 3] = centre[k];
    rel_result res = rel_scene_add_mesh(scene, &m, index);
    free(pos);
    free(tri);
    const double w[3] = {0.0, omega, 0.0};
    return res == REL_OK ? rel_scene_set_mesh_spin(scene, *index, w) : res;
}

/* A wheel at rest turning with its rim at 0.8c, seen from above at a slant: each point's light
 * is shifted by that point's own velocity u = omega x r, D = 1 / (gamma(u) (1 + u.d)) along the
 * pixel's direction d, computed here independently at the point where the pixel's ray meets
 * the disc's plane: blue where the rim comes towards the camera, red where it recedes, and
 * redder than 1 by the transverse shift across the middle. The albedo integrator and the path
 * tracer report it alike; without light delay (the classical snapshot) nothing is shifted. */
REL_TEST(worldlines, a_turning_wheel_shifts_each_points_light_by_its_own_velocity)
{
    const uint32_t w = 128, h = 96;
    const double tan_half = 0.6, r = 2.0, omega = 0.4; /* rim at 0.8c */
    const double centre[3] = {0.0, -2.0, -6.0};
    for (int pass = 0; pass < 3; pass++) {
        rel_context_t ctx;
        CHECK(rel_context_create(test_print_error, NULL, &ctx) == REL_OK);
        rel_scene_t scene;
        CHECK(rel_scene_create(ctx, &scene) == REL_OK);
        uint32_t mat, disc;
        rel_material_desc md = {.name = "white", .base_color = {0.8f, 0.8f, 0.8f}, .ior = 1.45f};
        rel_scene_add_material(scene, &md, &mat);
        CHECK(add_turning_disc(scene, centre, r, 96, omega, mat, &disc) == REL_OK);
        rel_camera_desc cam;
        test_camera_desc(&cam, tan_half);
        cam.observation_time = 3.0;
        rel_render_desc rd;
        test_render_desc(&rd, w, h);
        rd.doppler = REL_DOPPLER_SPECTRAL;
        rd.light_delay = pass != 2;
        if (pass == 1) {
            rd.integrator = REL_INTEGRATOR_PATH;
            rd.max_bounces = 1;
        }
        test_film f;
        CHECK(test_film_alloc(&f, w, h) == 0);
        CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
        int inside = 0;
        double worst = 0.0, lo = 10.0, hi = 0.0;
        for (uint32_t y = 0; y < h; y++)
            for (uint32_t x = 0; x < w; x++) {
                double d[3];
                test_pixel_dir(x, y, w, h, tan_half, d);
                if (d[1] >= 0.0)
                    continue;
                double s = centre[1] / d[1];
                double p[3] = {s * d[0] - centre[0], 0.0, s * d[2] - centre[2]};
                double rho = sqrt(p[0] * p[0] + p[2] * p[2]);
                if (rho > 0.98 * r * cos(PI / 96))
                    continue;
                /* u = omega y^ x p */
                double u[3] = {omega * p[2], 0.0, -omega * p[0]};
                double u2 = u[0] * u[0] + u[2] * u[2];
                double expected = sqrt(1.0 - u2) / (1.0 + u[0] * d[0] + u[2] * d[2]);
                if (pass == 2)
                    expected = 1.0;
                size_t i = (size_t)y * w + x;
                CHECK(f.film.rgba[4 * i + 3] == 1.0f);
                inside++;
                worst = fmax(worst, fabs(f.film.doppler[i] - expected) / expected);
                lo = fmin(lo, f.film.doppler[i]);
                hi = fmax(hi, f.film.doppler[i]);
            }
        fprintf(stderr, "turning wheel (%s): %d pixels, Doppler %.3f..%.3f, worst relative "
                "error %.2e\n", pass == 0 ? "albedo" : pass == 1 ? "path" : "snapshot", inside,
                lo, hi, worst);
        CHECK(inside > 1000);
        CHECK(worst < 2e-5);
        if (pass != 2)
            CHECK(lo < 0.6 && hi > 1.5);
        test_film_free(&f);
        rel_scene_destroy(scene);
        rel_context_destroy(ctx);
    }
}

/* A wheel whose rim would move at or faster than light is refused, by name and speed; a still
 * one (omega 0) renders as a mesh that does not turn. */
REL_TEST(worldlines, a_wheel_turning_faster_than_light_is_refused)
{
    test_errors errors;
    memset(&errors, 0, sizeof errors);
    rel_context_t ctx;
    CHECK(rel_context_create(test_error_callback, &errors, &ctx) == REL_OK);
    rel_scene_t scene;
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    uint32_t mat, disc;
    rel_material_desc md = {.name = "white", .base_color = {0.8f, 0.8f, 0.8f}};
    rel_scene_add_material(scene, &md, &mat);
    const double centre[3] = {0.0, -2.0, -6.0};
    CHECK(add_turning_disc(scene, centre, 2.0, 32, 0.5, mat, &disc) == REL_ERROR_SUPERLUMINAL);
    CHECK(strstr(errors.last, "'Wheel'") != NULL && strstr(errors.last, "1c") != NULL);
    const double nan3[3] = {NAN, 0.0, 0.0}, still[3] = {0.0, 0.0, 0.0};
    CHECK(rel_scene_set_mesh_spin(scene, disc, nan3) == REL_ERROR_NOT_FINITE);
    CHECK(rel_scene_set_mesh_spin(scene, disc + 1, still) == REL_ERROR_BAD_INDEX);
    CHECK(rel_scene_set_mesh_spin(scene, disc, still) == REL_OK);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}
