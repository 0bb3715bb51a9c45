/* Whole renders through the public API, checked against closed forms of special relativity and
 * against independent configurations that physics says must look the same. */
#define _POSIX_C_SOURCE 200809L
#include "test.h"
#include "render_util.h"
#include "scene_kit.h"

#include <math.h>
#include <stdlib.h>
#include <dirent.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

REL_TEST(render, penrose_terrell_sphere)
{
    const double r = 2.0, tan_half = 0.8;
    const uint32_t w = 300, h = 300;
    const sphere_case cases[] = {
        {{0, 0, -8}, {0, 0, 0}},
        {{0, 0, -8}, {0, 0, 0.5}},                      /* toward the camera */
        {{1, -1, -8}, {0.5196, 0.2598, -0.6928}},       /* 0.9c oblique */
        {{-3, 0, -8}, {0.99, 0, 0}},                    /* 0.99c transverse */
        {{0, 2, -20}, {0, -0.3, 0.9}},                  /* 0.95c, mostly toward */
        {{0, 0, -6}, {0, 0, -0.99}},                    /* 0.99c receding */
    };
    test_film f;
    CHECK(test_film_alloc(&f, w, h) == 0);
    double pixel_angle = 2.0 * tan_half / w;
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        const sphere_case *c = &cases[k];
        double t0 = sqrt(c->centre[0] * c->centre[0] + c->centre[1] * c->centre[1] +
                         c->centre[2] * c->centre[2]);
        CHECK(render_sphere(c, r, 512, t0, tan_half, &f, NULL) == REL_OK);
        double centre[3], radius;
        predicted_outline(c, r, t0, centre, &radius);
        CHECK(radius > 0.05); /* the observer is outside the sphere in its rest frame */
        /* Tessellation: the 512-gon silhouette lies inside the sphere by r (1 - cos(pi/512)),
         * an angle of at most ~3e-5 rad in the rest frame, magnified by aberration by at most
         * sqrt((1+beta)/(1-beta)) ~ 14; one pixel of margin covers it. */
        double margin = 1.0 * pixel_angle;
        int inside = 0, mismatched = 0;
        for (uint32_t y = 0; y < h; y++)
            for (uint32_t x = 0; x < w; x++) {
                double d[3];
                test_pixel_dir(x, y, w, h, tan_half, d);
                double cosang = d[0] * centre[0] + d[1] * centre[1] + d[2] * centre[2];
                double ang = acos(fmax(-1.0, fmin(1.0, cosang)));
                float alpha = f.film.rgba[4 * ((size_t)y * w + x) + 3];
                if (ang < radius - margin) {
                    inside++;
                    mismatched += alpha != 1.0f;
                } else if (ang > radius + margin) {
                    mismatched += alpha != 0.0f;
                }
            }
        fprintf(stderr, "case %zu: predicted radius %.4f rad, %d pixels inside, %d disagree\n", k,
                radius, inside, mismatched);
        CHECK(mismatched == 0);
        CHECK(inside > 200); /* the sphere really is in view */
    }
    test_film_free(&f);
}

/* The same predicted circle must NOT match if the light delay is ignored: the classical
 * snapshot puts the sphere elsewhere. This shows the test above can fail. */
REL_TEST(render, penrose_terrell_discriminates)
{
    const double r = 2.0, tan_half = 0.8;
    const uint32_t w = 200, h = 200;
    sphere_case c = {{-3, 0, -8}, {0.9, 0, 0}};
    double t0 = sqrt(73.0);
    double centre[3], radius;
    predicted_outline(&c, r, t0, centre, &radius);
    /* The classical snapshot at t0 has the centre at c + u t0, nowhere near the true image. */
    double snap[3] = {c.centre[0] + c.velocity[0] * t0, c.centre[1], c.centre[2]};
    double sl = sqrt(snap[0] * snap[0] + snap[1] * snap[1] + snap[2] * snap[2]);
    double sep = acos((snap[0] * centre[0] + snap[1] * centre[1] + snap[2] * centre[2]) / sl);
    CHECK(sep > 0.2);
    test_film f;
    CHECK(test_film_alloc(&f, w, h) == 0);
    CHECK(render_sphere(&c, r, 256, t0, tan_half, &f, NULL) == REL_OK);
    /* The rendered centroid direction lies within the predicted circle. */
    double sum[3] = {0, 0, 0};
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++)
            if (f.film.rgba[4 * ((size_t)y * w + x) + 3] > 0.5f) {
                double d[3];
                test_pixel_dir(x, y, w, h, tan_half, d);
                for (int i = 0; i < 3; i++)
                    sum[i] += d[i];
            }
    double len = sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
    double cosang = (sum[0] * centre[0] + sum[1] * centre[1] + sum[2] * centre[2]) / len;
    CHECK(acos(fmin(1.0, cosang)) < 0.5 * radius);
    test_film_free(&f);
}

/* Every first-hit event lies on the camera's backward light cone and on the sphere's worldline
 * tube: boosted into the sphere's rest frame it is at distance r from the centre. The emission
 * time pass is t0 - s and the Doppler pass is 1 / (gamma (1 + u.d)). */
REL_TEST(render, hit_events_and_doppler)
{
    const double r = 1.5, tan_half = 0.6;
    const uint32_t w = 160, h = 160;
    sphere_case c = {{0.5, -0.5, -7}, {0.3, 0.6, 0.5}};
    double t0 = 6.0;
    test_film f;
    CHECK(test_film_alloc(&f, w, h) == 0);
    CHECK(render_sphere(&c, r, 512, t0, tan_half, &f, NULL) == REL_OK);
    const double *u = c.velocity;
    double b2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2], gamma = 1.0 / sqrt(1.0 - b2);
    int hits = 0;
    double worst_r = 0.0, worst_t = 0.0, worst_d = 0.0;
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            if (f.film.rgba[4 * i + 3] != 1.0f)
                continue;
            hits++;
            double d[3];
            test_pixel_dir(x, y, w, h, tan_half, d);
            double s = f.film.depth[i] / -d[2];
            double ev[3] = {s * d[0], s * d[1], s * d[2]}, te = t0 - s;
            worst_t = fmax(worst_t, fabs(f.film.emission_time[i] - te));
            /* Rest-frame position of the event relative to the sphere's reference event. */
            double x0[3] = {ev[0] - c.centre[0], ev[1] - c.centre[1], ev[2] - c.centre[2]};
            double ux = u[0] * x0[0] + u[1] * x0[1] + u[2] * x0[2], rr = 0.0;
            for (int k = 0; k < 3; k++) {
                double xp = x0[k] + (gamma - 1.0) / b2 * ux * u[k] - gamma * u[k] * te;
                rr += xp * xp;
            }
            worst_r = fmax(worst_r, fabs(sqrt(rr) - r));
            double dop = 1.0 / (gamma * (1.0 + u[0] * d[0] + u[1] * d[1] + u[2] * d[2]));
            worst_d = fmax(worst_d, fabs(f.film.doppler[i] - dop) / dop);
        }
    CHECK(hits > 1000);
    /* The mesh is inscribed: faces lie up to r (1 - cos(pi/256)) ~ 1.1e-4 inside; float depth
     * adds ~1e-6 relative. */
    CHECK(worst_r < 2.5e-4 * r + 1e-5);
    CHECK(worst_t < 1e-5 * t0);
    CHECK(worst_d < 1e-6);
    test_film_free(&f);
}

typedef struct cube_scene {
    double centre[3];
    double velocity[3];
    double reference_time;
} cube_scene;

/* Renders checkered cubes with a camera description; all passes. */
/* Extra settings for render_cubes (the priority test sets them). */
static uint32_t cubes_worker_nice;
static rel_progress_fn cubes_progress;
static void *cubes_progress_user;

static rel_result render_cubes(const cube_scene *cubes, size_t n, const rel_camera_desc *cam,
                               test_film *f, int light_delay, uint32_t threads,
                               rel_render_stats *st)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result res = rel_context_create(NULL, NULL, &ctx);
    if (res != REL_OK)
        return res;
    rel_scene_create(ctx, &scene);
    uint32_t ma, mb;
    rel_material_desc a = {.name = "light", .base_color = {0.9f, 0.9f, 0.9f}, .ior = 1.45f};
    rel_material_desc b = {.name = "dark", .base_color = {0.1f, 0.3f, 0.8f}, .ior = 1.45f};
    rel_scene_add_material(scene, &a, &ma);
    rel_scene_add_material(scene, &b, &mb);
    for (size_t i = 0; i < n && res == REL_OK; i++) {
        rel_mesh_desc m;
        scene_kit_checkered_cube(&m, cubes[i].centre, 1.0, 6, ma, mb);
        m.name = "Cube";
        memcpy(m.velocity, cubes[i].velocity, sizeof m.velocity);
        m.reference_time = cubes[i].reference_time;
        res = rel_scene_add_mesh(scene, &m, NULL);
        scene_kit_mesh_free(&m);
    }
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rd.light_delay = light_delay;
    rd.threads = threads;
    rd.worker_nice = cubes_worker_nice;
    rd.progress = cubes_progress;
    rd.progress_user = cubes_progress_user;
    rel_render_stats local;
    if (res == REL_OK)
        res = rel_render(scene, cam, &rd, &f->film, st ? st : &local);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return res;
}

static size_t count_differences(const test_film *a, const test_film *b, double depth_tol,
                                double *max_depth)
{
    size_t n = (size_t)a->width * a->height, diff = 0;
    *max_depth = 0.0;
    for (size_t i = 0; i < n; i++) {
        int same = memcmp(&a->film.rgba[4 * i], &b->film.rgba[4 * i], 4 * sizeof(float)) == 0;
        if (same && a->film.rgba[4 * i + 3] > 0.0f) {
            double dd = fabs(a->film.depth[i] - b->film.depth[i]);
            *max_depth = fmax(*max_depth, dd);
            same = dd <= depth_tol;
        }
        diff += !same;
    }
    return diff;
}

/* A scene at rest renders bit-identically with relativity on and off. */
REL_TEST(render, static_relativity_on_off)
{
    cube_scene cubes[] = {{{0, 0, -6}, {0, 0, 0}, 0}, {{2.5, 1, -9}, {0, 0, 0}, 0},
                          {{-2, -1.5, -5}, {0, 0, 0}, 3.0}};
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.7);
    cam.observation_time = 12.0;
    test_film on, off;
    CHECK(test_film_alloc(&on, 120, 90) == 0 && test_film_alloc(&off, 120, 90) == 0);
    CHECK(render_cubes(cubes, 3, &cam, &on, 1, 0, NULL) == REL_OK);
    CHECK(render_cubes(cubes, 3, &cam, &off, 0, 0, NULL) == REL_OK);
    size_t n = 120 * 90;
    CHECK(memcmp(on.film.rgba, off.film.rgba, n * 4 * sizeof(float)) == 0);
    CHECK(memcmp(on.film.depth, off.film.depth, n * sizeof(float)) == 0);
    CHECK(memcmp(on.film.normal, off.film.normal, n * 3 * sizeof(float)) == 0);
    int covered = 0;
    for (size_t i = 0; i < n; i++)
        covered += on.film.rgba[4 * i + 3] == 1.0f;
    CHECK(covered > 500);
    test_film_free(&on);
    test_film_free(&off);
}

/* The principle of relativity: a camera moving at v through a scene at rest sees what a camera
 * at rest sees of the scene moving at -v, posed at the Lorentz-transformed events. */
REL_TEST(render, principle_of_relativity)
{
    const double v[3] = {0.3, -0.2, -0.6};
    double b2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2], gamma = 1.0 / sqrt(1.0 - b2);
    cube_scene lab[] = {{{0, 0, -5}, {0, 0, 0}, 0}, {{2.5, 1, -7}, {0, 0, 0}, 0}};
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.velocity[0] = v[0];
    cam.velocity[1] = v[1];
    cam.velocity[2] = v[2];
    cam.observation_time = 4.0;
    test_film a, b;
    CHECK(test_film_alloc(&a, 160, 120) == 0 && test_film_alloc(&b, 160, 120) == 0);
    CHECK(render_cubes(lab, 2, &cam, &a, 1, 0, NULL) == REL_OK);

    /* In the camera's frame each cube's reference event (c, 0) is boosted by v, and the cube
     * moves at -v; the camera is at rest and its clock reads t0 / gamma. */
    cube_scene moving[2];
    for (int k = 0; k < 2; k++) {
        const double *x = lab[k].centre;
        double vx = v[0] * x[0] + v[1] * x[1] + v[2] * x[2];
        for (int i = 0; i < 3; i++) {
            moving[k].centre[i] = x[i] + (gamma - 1.0) / b2 * vx * v[i];
            moving[k].velocity[i] = -v[i];
        }
        moving[k].reference_time = -gamma * vx;
    }
    rel_camera_desc rest = cam;
    rest.velocity[0] = rest.velocity[1] = rest.velocity[2] = 0.0;
    rest.observation_time = 4.0 / gamma;
    CHECK(render_cubes(moving, 2, &rest, &b, 1, 0, NULL) == REL_OK);
    double max_depth;
    size_t diff = count_differences(&a, &b, 1e-4, &max_depth);
    size_t covered = 0;
    for (size_t i = 0; i < 160 * 120; i++)
        covered += a.film.rgba[4 * i + 3] == 1.0f;
    fprintf(stderr, "principle of relativity: %zu of %zu covered pixels differ, max depth "
            "difference %.3g\n", diff, covered, max_depth);
    CHECK(covered > 1000);
    /* Only pixels whose centre grazes a checker edge may flip through rounding. */
    CHECK(diff <= covered / 500);
    test_film_free(&a);
    test_film_free(&b);
}

/* Events far from the origin (t0 = 1e6, objects 1e5 away) render like the same configuration
 * translated near the origin. */
REL_TEST(render, far_from_origin)
{
    const double X[3] = {1e5, -3e4, 2e4}, T = 1e6;
    cube_scene near[] = {{{0, 0, -8}, {0.9, 0, 0}, 0}, {{2, 1, -10}, {0, 0.5, 0.3}, -2}};
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.velocity[2] = -0.3;
    cam.observation_time = 6.0;
    test_film a, b;
    CHECK(test_film_alloc(&a, 160, 120) == 0 && test_film_alloc(&b, 160, 120) == 0);
    CHECK(render_cubes(near, 2, &cam, &a, 1, 0, NULL) == REL_OK);
    cube_scene far[2];
    memcpy(far, near, sizeof far);
    for (int k = 0; k < 2; k++) {
        for (int i = 0; i < 3; i++)
            far[k].centre[i] += X[i];
        far[k].reference_time += T;
    }
    rel_camera_desc fc = cam;
    fc.matrix_world[3] += X[0];
    fc.matrix_world[7] += X[1];
    fc.matrix_world[11] += X[2];
    fc.reference_time += T;
    fc.observation_time += T;
    CHECK(render_cubes(far, 2, &fc, &b, 1, 0, NULL) == REL_OK);
    double max_depth;
    size_t diff = count_differences(&a, &b, 1e-4, &max_depth);
    fprintf(stderr, "far from origin: %zu pixels differ, max depth difference %.3g\n", diff,
            max_depth);
    CHECK(diff <= 4);
    CHECK(max_depth < 1e-4);
    test_film_free(&a);
    test_film_free(&b);
}

/* The image does not depend on the number of threads, and meshes sharing a velocity share one
 * motion group. */
REL_TEST(render, deterministic_and_grouped)
{
    cube_scene cubes[] = {{{0, 0, -8}, {0.5, 0, 0}, 0},
                          {{3, 0, -8}, {0.5, 0, 0}, 0},
                          {{-3, 0, -8}, {0, 0.5, 0}, 0}};
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.observation_time = 8.0;
    test_film a, b;
    CHECK(test_film_alloc(&a, 96, 64) == 0 && test_film_alloc(&b, 96, 64) == 0);
    rel_render_stats sa, sb;
    CHECK(render_cubes(cubes, 3, &cam, &a, 1, 1, &sa) == REL_OK);
    CHECK(render_cubes(cubes, 3, &cam, &b, 1, 2, &sb) == REL_OK);
    CHECK(memcmp(a.film.rgba, b.film.rgba, 96 * 64 * 4 * sizeof(float)) == 0);
    CHECK(memcmp(a.film.depth, b.film.depth, 96 * 64 * sizeof(float)) == 0);
    CHECK(sa.motion_groups == 2);
    CHECK(sa.threads == 1 && sb.threads == 2);
    CHECK(sa.camera_rays == 96 * 64);
    test_film_free(&a);
    test_film_free(&b);
}

typedef struct cancel_probe {
    int calls;
    double last_fraction;
    int monotonic;
    double cancelled_at;
    int cancel_after;
} cancel_probe;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int probe_progress(void *user, double fraction)
{
    cancel_probe *p = user;
    p->calls++;
    if (fraction < p->last_fraction)
        p->monotonic = 0;
    p->last_fraction = fraction;
    if (p->cancel_after && p->calls >= p->cancel_after && p->cancelled_at == 0.0) {
        p->cancelled_at = now();
        return 1;
    }
    return 0;
}

/* Progress is reported in order and ends at 1; a cancel request stops the render within 100 ms
 * and leaves it unfinished. */
REL_TEST(render, progress_and_cancel)
{
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(NULL, NULL, &ctx) == REL_OK);
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    rel_material_desc md = {.name = "white", .base_color = {1, 1, 1}, .ior = 1.45f};
    rel_scene_add_material(scene, &md, &mat);
    const double c[3] = {0, 0, -5};
    rel_mesh_desc m;
    scene_kit_uv_sphere(&m, c, 2.0, 64, mat);
    m.velocity[0] = 0.7;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    cam.observation_time = 5.0;
    rel_render_desc rd;
    test_render_desc(&rd, 64, 64);
    rd.samples = 4;
    cancel_probe p = {0, 0.0, 1, 0.0, 0};
    rd.progress = probe_progress;
    rd.progress_user = &p;
    test_film f;
    test_film_alloc(&f, 64, 64);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    CHECK(p.calls >= 1 && p.monotonic && p.last_fraction == 1.0);
    test_film_free(&f);

    /* A render of several seconds, cancelled at its second progress report. */
    rd.width = rd.height = 1024;
    rd.samples = 256;
    cancel_probe q = {0, 0.0, 1, 0.0, 2};
    rd.progress_user = &q;
    test_film_alloc(&f, 1024, 1024);
    rel_result r = rel_render(scene, &cam, &rd, &f.film, NULL);
    double latency = now() - q.cancelled_at;
    CHECK(r == REL_ERROR_CANCELLED);
    CHECK(q.last_fraction < 0.5);
    fprintf(stderr, "cancel latency %.4f s\n", latency);
    CHECK(latency < 0.1);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* The background is at rest in the lab: a camera moving at v sees it with Doppler factor
 * D = 1 / (gamma (1 - v.d)) in the camera-frame direction d (blue ahead, red behind). */
REL_TEST(render, background_doppler_moving_camera)
{
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(NULL, NULL, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    const double v[3] = {0.2, 0.1, -0.6}, tan_half = 0.9;
    rel_camera_desc cam;
    test_camera_desc(&cam, tan_half);
    memcpy(cam.velocity, v, sizeof cam.velocity);
    rel_render_desc rd;
    test_render_desc(&rd, 40, 30);
    test_film f;
    test_film_alloc(&f, 40, 30);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    double gamma = 1.0 / sqrt(1.0 - (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])), worst = 0.0;
    for (uint32_t y = 0; y < 30; y++)
        for (uint32_t x = 0; x < 40; x++) {
            double d[3];
            test_pixel_dir(x, y, 40, 30, tan_half, d);
            double expect = 1.0 / (gamma * (1.0 - (v[0] * d[0] + v[1] * d[1] + v[2] * d[2])));
            worst = fmax(worst, fabs(f.film.doppler[y * 40 + x] - expect) / expect);
        }
    CHECK(worst < 1e-6);
    CHECK(f.film.doppler[15 * 40 + 20] > 1.5); /* ahead: strongly blue-shifted */
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* A render region (Blender's Render Region) renders each of its pixels exactly as the whole
 * frame does (the sampler depends on the frame pixel only), in either row order; a region
 * outside the frame is refused. */
REL_TEST(render, region_pixels_equal_the_frame)
{
    enum { W = 40, H = 30, RX = 7, RY = 5, RW = 19, RH = 13 };
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(NULL, NULL, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    uint32_t ma, mb;
    rel_material_desc a = {.name = "light", .base_color = {0.9f, 0.9f, 0.9f}};
    rel_material_desc b = {.name = "lamp", .emission = {3.0f, 2.0f, 1.0f}};
    rel_scene_add_material(scene, &a, &ma);
    rel_scene_add_material(scene, &b, &mb);
    rel_mesh_desc m;
    const double centre[3] = {0.3, -0.2, -5.0};
    scene_kit_checkered_cube(&m, centre, 1.0, 6, ma, mb);
    m.velocity[0] = 0.6;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.4);
    cam.observation_time = 2.0;
    rel_render_desc rd;
    test_render_desc(&rd, W, H);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = 8;
    rd.filter_width = 1.5;
    test_film full, part;
    CHECK(test_film_alloc(&full, W, H) == 0 && test_film_alloc(&part, RW, RH) == 0);
    CHECK(rel_render(scene, &cam, &rd, &full.film, NULL) == REL_OK);
    rd.region_x = RX;
    rd.region_y = RY;
    rd.region_width = RW;
    rd.region_height = RH;
    for (int bottom_up = 0; bottom_up <= 1; bottom_up++) {
        rd.rows_bottom_up = bottom_up;
        CHECK(rel_render(scene, &cam, &rd, &part.film, NULL) == REL_OK);
        size_t differ = 0;
        for (uint32_t y = 0; y < RH; y++)
            for (uint32_t x = 0; x < RW; x++) {
                size_t i = (size_t)(RY + y) * W + RX + x;
                size_t j = (size_t)(bottom_up ? RH - 1 - y : y) * RW + x;
                differ += memcmp(&full.film.rgba[4 * i], &part.film.rgba[4 * j],
                                 4 * sizeof(float)) != 0;
                differ += full.film.depth[i] != part.film.depth[j];
                differ += full.film.doppler[i] != part.film.doppler[j];
            }
        CHECK(differ == 0);
    }
    double mean[3];
    test_film_mean(&part, mean);
    CHECK(mean[0] > 0.01); /* the region sees the cube */
    rd.region_x = W - RW + 1;
    CHECK(rel_render(scene, &cam, &rd, &part.film, NULL) == REL_ERROR_INVALID_ARGUMENT);
    rd.region_x = RX;
    rd.region_height = 0;
    CHECK(rel_render(scene, &cam, &rd, &part.film, NULL) == REL_ERROR_INVALID_ARGUMENT);
    test_film_free(&full);
    test_film_free(&part);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* The nice value of a thread of this process, from /proc (-100 if it cannot be read). */
static int thread_nice(const char *stat_path)
{
    FILE *f = fopen(stat_path, "r");
    if (!f)
        return -100;
    char line[1024];
    size_t got = fread(line, 1, sizeof line - 1, f);
    fclose(f);
    line[got] = 0;
    const char *p = strrchr(line, ')');
    int field = 2, nice = -100;
    for (; p && *p; p++)
        if (*p == ' ' && ++field == 19) {
            nice = atoi(p + 1);
            break;
        }
    return nice;
}

typedef struct nice_probe {
    int base, lowered, calls;
} nice_probe;

/* Counts the threads of this process whose nice value is the caller's plus 7. */
static int probe_nice(void *user, double fraction)
{
    (void)fraction;
    nice_probe *p = user;
    DIR *d = opendir("/proc/self/task");
    int lowered = 0;
    for (struct dirent *e; d && (e = readdir(d));) {
        if (e->d_name[0] == '.')
            continue;
        char path[300];
        snprintf(path, sizeof path, "/proc/self/task/%s/stat", e->d_name);
        lowered += thread_nice(path) == p->base + 7;
    }
    if (d)
        closedir(d);
    if (lowered > p->lowered)
        p->lowered = lowered;
    p->calls++;
    return 0;
}

/* worker_nice lowers the priority of the workers only (two of them here), never the caller's,
 * and changes nothing in the image. */
REL_TEST(render, worker_priority_lowered_image_unchanged)
{
    int base = thread_nice("/proc/thread-self/stat");
    if (base == -100 || base > 12) {
        fprintf(stderr, "skipped: this thread's priority cannot be read or lowered by 7\n");
        return;
    }
    cube_scene cubes[] = {{{0, 0, -8}, {0.5, 0, 0}, 0}, {{3, 0, -8}, {0, 0.5, 0}, 0}};
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.observation_time = 8.0;
    test_film a, b;
    CHECK(test_film_alloc(&a, 1280, 960) == 0 && test_film_alloc(&b, 1280, 960) == 0);
    CHECK(render_cubes(cubes, 2, &cam, &a, 1, 2, NULL) == REL_OK);
    nice_probe probe = {base, 0, 0};
    cubes_worker_nice = 7;
    cubes_progress = probe_nice;
    cubes_progress_user = &probe;
    rel_result r = render_cubes(cubes, 2, &cam, &b, 1, 2, NULL);
    cubes_worker_nice = 0;
    cubes_progress = NULL;
    cubes_progress_user = NULL;
    CHECK(r == REL_OK);
    fprintf(stderr, "worker priority: %d calls, at most %d threads at nice %d\n", probe.calls,
            probe.lowered, base + 7);
    CHECK(probe.calls >= 1);
    CHECK(probe.lowered >= 1 && probe.lowered <= 2);
    CHECK(thread_nice("/proc/thread-self/stat") == base);
    CHECK(memcmp(a.film.rgba, b.film.rgba, (size_t)1280 * 960 * 4 * sizeof(float)) == 0);
    test_film_free(&a);
    test_film_free(&b);
}
