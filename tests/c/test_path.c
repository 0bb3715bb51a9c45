/* The relativistic path tracer against closed forms and against the principle of relativity. */
#include "test.h"
#include "scene/scene.h"
#include "render_util.h"
#include "scene_kit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A closed sphere of radius 5 around the camera, emitting E and reflecting diffusely with albedo
 * a, both moving at `velocity` (the camera too). Returns the image's mean colour. */
static rel_result furnace(const double velocity[3], uint32_t bounces, const float albedo[3],
                          double mean[3])
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    rel_material_desc md = {.name = "glowing wall",
                            .base_color = {albedo[0], albedo[1], albedo[2]},
                            .emission = {1.0f, 1.0f, 1.0f}, .ior = 1.45f};
    rel_scene_add_material(scene, &md, &mat);
    const double c[3] = {0.0, 0.0, 0.0};
    rel_mesh_desc m;
    scene_kit_uv_sphere(&m, c, 5.0, 96, mat);
    /* Flat facets: the cosine lobe then follows the geometric normal exactly. */
    free((void *)m.corner_normals);
    m.corner_normals = NULL;
    m.name = "Enclosure";
    memcpy(m.velocity, velocity, sizeof m.velocity);
    r = rel_scene_add_mesh(scene, &m, NULL);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    memcpy(cam.velocity, velocity, sizeof cam.velocity);
    cam.observation_time = 3.0;
    rel_render_desc rd;
    test_render_desc(&rd, 64, 48);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = 24;
    rd.max_bounces = bounces;
    test_film f;
    test_film_alloc(&f, 64, 48);
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f.film, NULL);
    test_film_mean(&f, mean);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* Inside a uniformly emitting, uniformly reflecting enclosure every path gathers the emission
 * seen, the direct light and N indirect bounces (max_bounces N, as Cycles counts them):
 * E (1 + a + ... + a^(N+1)) = E (1 - a^(N+2)) / (1 - a): the classic furnace test. */
REL_TEST(path, furnace_closed_form)
{
    const float albedo[3] = {0.3f, 0.5f, 0.8f};
    const double rest[3] = {0.0, 0.0, 0.0};
    const uint32_t bounces[] = {0, 1, 4, 12};
    for (size_t k = 0; k < sizeof bounces / sizeof bounces[0]; k++) {
        double mean[3];
        CHECK(furnace(rest, bounces[k], albedo, mean) == REL_OK);
        for (int c = 0; c < 3; c++) {
            double a = albedo[c];
            double expect = (1.0 - pow(a, bounces[k] + 2.0)) / (1.0 - a);
            /* 73 728 samples; the per-sample spread is below 2, so 5 sigma < 0.04. */
            CHECK_NEAR(mean[c], expect, 0.04);
        }
    }
}

/* The same enclosure and camera moving together at 0.8c: one inertial frame, so the same image
 * statistics (radiance is carried unchanged when Doppler and searchlight are off). */
REL_TEST(path, furnace_comoving)
{
    const float albedo[3] = {0.5f, 0.5f, 0.5f};
    const double v[3] = {0.48, 0.0, -0.64};
    double mean[3];
    CHECK(furnace(v, 6, albedo, mean) == REL_OK);
    double expect = (1.0 - pow(0.5, 8.0)) / 0.5;
    for (int c = 0; c < 3; c++)
        CHECK_NEAR(mean[c], expect, 0.04);
}

typedef struct lit_object {
    double centre[3];
    double half;
    float albedo[3];
    float emission[3];
} lit_object;

/* Renders cubes (some emitting) with the path tracer; each cube moves at velocity and passes its
 * centre at the given reference time. */
static rel_result render_lit(const lit_object *objs, size_t n, const double velocity[3],
                             const double *centres, const double *times, const rel_camera_desc *cam,
                             rel_doppler_mode doppler, test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    for (size_t i = 0; i < n && r == REL_OK; i++) {
        uint32_t mat;
        rel_material_desc md = {.name = "paint",
                                .base_color = {objs[i].albedo[0], objs[i].albedo[1], objs[i].albedo[2]},
                                .emission = {objs[i].emission[0], objs[i].emission[1], objs[i].emission[2]},
                                .ior = 1.45f};
        rel_scene_add_material(scene, &md, &mat);
        rel_mesh_desc m;
        scene_kit_checkered_cube(&m, &centres[3 * i], objs[i].half, 2, mat, mat);
        m.name = "Block";
        memcpy(m.velocity, velocity, sizeof m.velocity);
        m.reference_time = times[i];
        r = rel_scene_add_mesh(scene, &m, NULL);
        scene_kit_mesh_free(&m);
    }
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = 16;
    rd.max_bounces = 6;
    rd.doppler = doppler;
    rd.searchlight = doppler != REL_DOPPLER_OFF;
    /* The background is at rest in the lab, so it would tell the two set-ups apart: black. */
    rd.background[0] = rd.background[1] = rd.background[2] = 0.0f;
    if (r == REL_OK)
        r = rel_render(scene, cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* The principle of relativity for global illumination: a camera moving at v through a lit room at
 * rest sees what a camera at rest sees of the room moving at -v from the Lorentz-transformed
 * events. Light bounces between the room's surfaces in the room's frame in both. With Doppler
 * colour and the searchlight effect the light is shifted and brightened the same way in both. */
static void check_principle(rel_test_state *ts, rel_doppler_mode doppler)
{
    const lit_object objs[] = {
        {{0, -3, -8}, 2.5, {0.7f, 0.7f, 0.7f}, {0, 0, 0}},   /* floor block */
        {{0, 4, -8}, 1.0, {0.0f, 0.0f, 0.0f}, {6, 5, 4}},    /* lamp */
        {{-2, 0, -9}, 0.8, {0.8f, 0.2f, 0.2f}, {0, 0, 0}},   /* red block */
        {{2.2, 0.3, -7}, 0.7, {0.2f, 0.3f, 0.9f}, {0, 0, 0}},/* blue block */
        {{0, 0, -30}, 16.0, {0.6f, 0.6f, 0.5f}, {0, 0, 0}},  /* back wall */
    };
    const size_t n = sizeof objs / sizeof objs[0];
    const double v[3] = {0.35, 0.1, -0.5};
    double b2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2], gamma = 1.0 / sqrt(1.0 - b2);
    double centres[15], times[5] = {0, 0, 0, 0, 0}, moved[15], moved_t[5];
    const double rest[3] = {0, 0, 0}, minus_v[3] = {-v[0], -v[1], -v[2]};
    for (size_t i = 0; i < n; i++) {
        memcpy(&centres[3 * i], objs[i].centre, 3 * sizeof(double));
        const double *x = objs[i].centre;
        double vx = v[0] * x[0] + v[1] * x[1] + v[2] * x[2];
        for (int k = 0; k < 3; k++)
            moved[3 * i + k] = x[k] + (gamma - 1.0) / b2 * vx * v[k];
        moved_t[i] = -gamma * vx;
    }
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.9);
    memcpy(cam.velocity, v, sizeof cam.velocity);
    cam.observation_time = 4.0;
    test_film a, b;
    test_film_alloc(&a, 80, 60);
    test_film_alloc(&b, 80, 60);
    CHECK(render_lit(objs, n, rest, centres, times, &cam, doppler, &a) == REL_OK);
    rel_camera_desc still = cam;
    memset(still.velocity, 0, sizeof still.velocity);
    still.observation_time = 4.0 / gamma;
    CHECK(render_lit(objs, n, minus_v, moved, moved_t, &still, doppler, &b) == REL_OK);
    double sum_a = 0.0, sum_diff = 0.0;
    size_t close = 0, lit = 0;
    for (size_t i = 0; i < 80 * 60; i++) {
        double la = a.film.rgba[4 * i] + a.film.rgba[4 * i + 1] + a.film.rgba[4 * i + 2];
        double lb = b.film.rgba[4 * i] + b.film.rgba[4 * i + 1] + b.film.rgba[4 * i + 2];
        sum_a += la;
        sum_diff += fabs(la - lb);
        lit += la > 0.0;
        close += fabs(la - lb) <= 1e-3 * (1.0 + la);
    }
    fprintf(stderr, "path principle: %zu of %zu lit pixels within 1e-3, mean |difference| %.3g of "
            "mean %.3g\n", close, lit, sum_diff / (80 * 60), sum_a / (80 * 60));
    CHECK(lit > 1500);
    /* The same random numbers drive both renders, so paths coincide but for rounding that
     * occasionally sends a ray past an edge the other way. */
    CHECK(close >= (size_t)(0.97 * 80 * 60));
    CHECK(sum_diff < 0.02 * sum_a);
    test_film_free(&a);
    test_film_free(&b);
}

REL_TEST(path, principle_of_relativity)
{
    check_principle(ts, REL_DOPPLER_OFF);
}

REL_TEST(path, principle_of_relativity_spectral)
{
    check_principle(ts, REL_DOPPLER_SPECTRAL);
}

REL_TEST(path, principle_of_relativity_hue_shift)
{
    check_principle(ts, REL_DOPPLER_RGB_HUE);
}

/* A square of side 2h centred on `c`, normal +z (or -z when down), as a mesh at velocity v. */
static rel_result add_square(rel_scene_t scene, const char *name, const double c[3], double h,
                             int down, uint32_t mat, const double v[3])
{
    const float pos[12] = {(float)-h, (float)-h, 0, (float)h, (float)-h, 0,
                           (float)h,  (float)h,  0, (float)-h, (float)h, 0};
    const uint32_t up_idx[6] = {0, 1, 2, 0, 2, 3}, down_idx[6] = {0, 2, 1, 0, 3, 2};
    rel_mesh_desc m;
    rel_mesh_desc_default(&m);
    m.name = name;
    m.positions = pos;
    m.vertex_count = 4;
    m.indices = down ? down_idx : up_idx;
    m.triangle_count = 2;
    m.material_index = mat;
    for (int i = 0; i < 3; i++)
        m.matrix_world[4 * i + 3] = c[i];
    memcpy(m.velocity, v, sizeof m.velocity);
    return rel_scene_add_mesh(scene, &m, NULL);
}

/* What the moving lamp is: an emissive square mesh, or one of Blender's lights (a sphere, a
 * rectangle), each sampled by its own strategy; or the square on a bent world-line. */
typedef enum lamp_kind {
    LAMP_MESH, LAMP_SPHERE, LAMP_RECTANGLE, LAMP_MANY, LAMP_BENT,
    LAMP_TURNING /* the square turning in its plane, over a turning floor and occluder */
} lamp_kind;

/* Sets the mesh added last turning at omega. */
static rel_result turn_last(rel_scene_t scene, rel_result r, double wx, double wy, double wz)
{
    rel_scene_stats st;
    if (r == REL_OK)
        r = rel_scene_get_stats(scene, &st);
    const double w[3] = {wx, wy, wz};
    return r == REL_OK ? rel_scene_set_mesh_spin(scene, (uint32_t)st.meshes - 1, w) : r;
}

/* The emissive square following three inertial pieces of a world-line through (c, 0): velocity
 * v until lab time -6.6, then turning twice (at -6.6 and -5.9), its place continuous. */
static rel_result add_bent_lamp(rel_scene_t scene, const double c[3], const double v[3],
                                uint32_t lamp_mat)
{
    const double cuts[2] = {-6.6, -5.9};
    const double vel[3][3] = {{v[0], v[1], v[2]}, {-0.3, 0.5, 0.1}, {0.1, -0.6, -0.2}};
    double at[3] = {c[0] + v[0] * cuts[0], c[1] + v[1] * cuts[0], c[2] + v[2] * cuts[0]};
    rel_result r = add_square(scene, "Lamp", c, 1.5, 1, lamp_mat, v);
    rel_scene_stats st;
    if (r == REL_OK)
        r = rel_scene_get_stats(scene, &st);
    uint32_t first = r == REL_OK ? (uint32_t)st.meshes - 1 : 0;
    if (r == REL_OK)
        r = rel_scene_set_mesh_lifetime(scene, first, -INFINITY, cuts[0]);
    for (int p = 1; p < 3 && r == REL_OK; p++) {
        rel_instance_desc d;
        rel_instance_desc_default(&d);
        d.name = "Lamp turned";
        d.mesh = first;
        for (int k = 0; k < 3; k++) {
            d.matrix_world[4 * k + 3] = at[k];
            d.velocity[k] = vel[p][k];
        }
        d.reference_time = cuts[p - 1];
        uint32_t placed;
        r = rel_scene_add_instance(scene, &d, &placed);
        if (r == REL_OK)
            r = rel_scene_set_mesh_lifetime(scene, placed, cuts[p - 1],
                                            p == 1 ? cuts[1] : INFINITY);
        for (int k = 0; k < 3; k++)
            at[k] += vel[p][k] * (cuts[1] - cuts[0]);
    }
    return r;
}

static rel_result add_lamp(rel_scene_t scene, lamp_kind kind, const double c[3],
                           const double v[3], uint32_t lamp_mat)
{
    if (kind == LAMP_MESH)
        return add_square(scene, "Lamp", c, 1.5, 1, lamp_mat, v);
    if (kind == LAMP_TURNING) /* (corners at 0.85c in its frame) */
        return turn_last(scene, add_square(scene, "Lamp", c, 1.5, 1, lamp_mat, v), 0.0, 0.0, 0.4);
    if (kind == LAMP_BENT)
        return add_bent_lamp(scene, c, v, lamp_mat);
    if (kind == LAMP_MANY) {
        /* Twelve sphere lights in a ring, every other one moving with the lamp's velocity and
         * the rest at rest: two motion groups, each with its light tree. */
        rel_result r = REL_OK;
        for (int i = 0; i < 12 && r == REL_OK; i++) {
            rel_light_desc l;
            rel_light_desc_default(&l);
            l.name = "Bulb";
            l.radius = 0.5;
            l.power = 150.0 + 40.0 * (i % 3);
            l.color[0] = i % 2 ? 1.0f : 0.6f;
            l.color[2] = i % 2 ? 0.5f : 1.0f;
            double a = 2.0 * 3.14159265358979323846 * i / 12.0;
            l.matrix_world[3] = c[0] + 3.0 + 3.5 * cos(a);
            l.matrix_world[7] = c[1] + 1.0 + 3.5 * sin(a);
            l.matrix_world[11] = c[2] + 0.5 * (i % 2);
            if (i % 2)
                memcpy(l.velocity, v, sizeof l.velocity);
            r = rel_scene_add_light(scene, &l, NULL);
        }
        return r;
    }
    rel_light_desc l;
    rel_light_desc_default(&l);
    l.name = "Lamp";
    l.color[0] = 1.0f;
    l.color[1] = 0.85f;
    l.color[2] = 0.7f;
    if (kind == LAMP_SPHERE) {
        l.radius = 1.0;
        l.power = 3000.0;
    } else {
        l.type = REL_LIGHT_AREA;
        l.shape = REL_LIGHT_RECTANGLE;
        l.size_x = 1.5;
        l.size_y = 1.0;
        l.power = 600.0;
    }
    for (int i = 0; i < 3; i++)
        l.matrix_world[4 * i + 3] = c[i];
    memcpy(l.velocity, v, sizeof l.velocity);
    return rel_scene_add_light(scene, &l, NULL);
}

/* Renders a floor lit by a moving lamp past a moving occluder, looking down. */
static rel_result lamp_scene_kind(lamp_kind lamp, int light_sampling, uint32_t offset,
                                  uint32_t samples, int light_delay, rel_doppler_mode doppler,
                                  int pane, test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t floor_mat, lamp_mat, block_mat;
    rel_material_desc fm = {.name = "floor", .base_color = {0.8f, 0.8f, 0.8f}, .ior = 1.45f};
    rel_material_desc lm = {.name = "lamp", .emission = {8.0f, 7.0f, 6.0f}, .ior = 1.45f};
    rel_material_desc bm = {.name = "block", .base_color = {0.5f, 0.5f, 0.5f}, .ior = 1.45f};
    rel_scene_add_material(scene, &fm, &floor_mat);
    rel_scene_add_material(scene, &lm, &lamp_mat);
    rel_scene_add_material(scene, &bm, &block_mat);
    const double rest[3] = {0, 0, 0}, lamp_v[3] = {0.6, 0.2, 0.0}, block_v[3] = {-0.5, 0.0, 0.3};
    const double floor_c[3] = {0, 0, -10}, lamp_c[3] = {-3.0, -1.0, -5.5};
    r = add_square(scene, "Floor", floor_c, 8.0, 0, floor_mat, rest);
    if (lamp == LAMP_TURNING) /* (corners at 0.68c) */
        r = turn_last(scene, r, 0.0, 0.0, 0.06);
    if (r == REL_OK)
        r = add_lamp(scene, lamp, lamp_c, lamp_v, lamp_mat);
    rel_mesh_desc blk;
    const double block_c[3] = {1.5, 0.5, -8.0};
    scene_kit_checkered_cube(&blk, block_c, 0.8, 1, block_mat, block_mat);
    blk.name = "Occluder";
    memcpy(blk.velocity, block_v, sizeof blk.velocity);
    if (r == REL_OK)
        r = rel_scene_add_mesh(scene, &blk, NULL);
    if (lamp == LAMP_TURNING) /* about a slanted axis: its faces move across themselves */
        r = turn_last(scene, r, 0.3, 0.2, 0.0);
    scene_kit_mesh_free(&blk);
    if (pane && r == REL_OK) {
        /* A tinted transparent pane moving at 0.5c between the lamp and the floor: light
         * sampling sees through it (tinted in its own frame), bouncing passes through it. */
        uint32_t pane_mat;
        rel_material_desc pm = {.name = "pane", .transparent = {0.8f, 0.5f, 0.3f}};
        rel_scene_add_material(scene, &pm, &pane_mat);
        const double pane_c[3] = {-1.0, 0.0, -8.0}, pane_v[3] = {0.0, 0.4, -0.3};
        r = add_square(scene, "Pane", pane_c, 7.0, 0, pane_mat, pane_v);
    }
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.7);
    cam.observation_time = 10.0;
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.sample_offset = offset;
    rd.samples = samples;
    rd.max_bounces = 3;
    rd.light_sampling = light_sampling;
    rd.light_delay = light_delay;
    rd.seed = light_sampling ? 7u : 11u;
    rd.doppler = doppler;
    rd.searchlight = doppler != REL_DOPPLER_OFF;
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

static rel_result lamp_scene_range(int light_sampling, uint32_t offset, uint32_t samples,
                                   int light_delay, rel_doppler_mode doppler, int pane,
                                   test_film *f)
{
    return lamp_scene_kind(LAMP_MESH, light_sampling, offset, samples, light_delay, doppler,
                           pane, f);
}

/* Samples rendered in pieces (as progressive refinement and split frames render them) are the
 * samples of the whole: the pieces' images weighted by their sample counts average to the
 * single render within float rounding, through path tracing with spectral Doppler, light
 * sampling and a moving transparent pane (every random dimension of a path). The passes hold the
 * first sample of each piece: the first piece's equal the whole render's. */
REL_TEST(path, sample_ranges_merge_into_the_whole)
{
    const uint32_t w = 40, h = 30, n = 7, cuts[] = {0, 1, 3, 7};
    test_film whole, part;
    CHECK(test_film_alloc(&whole, w, h) == 0 && test_film_alloc(&part, w, h) == 0);
    CHECK(lamp_scene_range(1, 0, n, 1, REL_DOPPLER_SPECTRAL, 1, &whole) == REL_OK);
    /* The colour and the denoiser's data (means over the samples, like the colour). */
    size_t count = (size_t)w * h * 4, fcount = (size_t)w * h * 3;
    double *sum = calloc(count + 2 * fcount, sizeof *sum);
    CHECK(sum != NULL);
    for (int k = 0; k < 3 && sum; k++) {
        uint32_t m = cuts[k + 1] - cuts[k];
        CHECK(lamp_scene_range(1, cuts[k], m, 1, REL_DOPPLER_SPECTRAL, 1, &part) == REL_OK);
        for (size_t i = 0; i < count; i++)
            sum[i] += (double)part.film.rgba[i] * m;
        for (size_t i = 0; i < fcount; i++) {
            sum[count + i] += (double)part.film.denoising_albedo[i] * m;
            sum[count + fcount + i] += (double)part.film.denoising_normal[i] * m;
        }
        if (k == 0)
            CHECK(memcmp(part.film.depth, whole.film.depth, (size_t)w * h * sizeof(float)) == 0);
    }
    double worst = 0.0, peak = 0.0, worst_f = 0.0, moved_f = 0.0;
    for (size_t i = 0; sum && i < count; i++) {
        double merged = sum[i] / n, single = whole.film.rgba[i];
        worst = fmax(worst, fabs(merged - single));
        peak = fmax(peak, fabs(single));
    }
    for (size_t i = 0; sum && i < 2 * fcount; i++) {
        double single = i < fcount ? whole.film.denoising_albedo[i]
                                   : whole.film.denoising_normal[i - fcount];
        worst_f = fmax(worst_f, fabs(sum[count + i] / n - single));
        moved_f = fmax(moved_f, fabs(single));
    }
    fprintf(stderr, "sample ranges: worst difference %.3g of a peak %.3g; denoising data %.3g "
            "of %.3g\n", worst, peak, worst_f, moved_f);
    CHECK(peak > 0.1);
    CHECK(worst <= 4e-7 * peak);
    CHECK(moved_f > 0.1);
    CHECK(worst_f <= 1e-6 * moved_f);
    /* The pieces are other samples, not repeats: the first piece alone differs. */
    CHECK(lamp_scene_range(1, 0, 1, 1, REL_DOPPLER_SPECTRAL, 1, &part) == REL_OK);
    double moved = 0.0;
    for (size_t i = 0; i < count; i++)
        moved = fmax(moved, fabs(part.film.rgba[i] - whole.film.rgba[i]));
    CHECK(moved > 0.01);
    free(sum);
    test_film_free(&whole);
    test_film_free(&part);
}

/* Light sampling proves itself: with a lamp moving at 0.63c and an occluder at 0.58c, sampling
 * the lamp on the past light cone of each shading point (with the solid-angle Jacobian between
 * the lamp's frame and the floor's) converges to the image that bouncing alone converges to. */
static void check_kind_convergence(rel_test_state *ts, lamp_kind lamp, int light_delay,
                                   rel_doppler_mode doppler, int pane)
{
    const uint32_t w = 48, h = 36, bw = 6;
    test_film a, b;
    test_film_alloc(&a, w, h);
    test_film_alloc(&b, w, h);
    CHECK(lamp_scene_kind(lamp, 1, 0, 256, light_delay, doppler, pane, &a) == REL_OK);
    /* Bouncing finds Blender's lights (the sphere shines up as well as down) seldom in the
     * blocks the occluder shadows: their references need more samples there. The ring of
     * twelve spheres lights every block from many sides: 4096 leave its worst block 2.5%. */
    uint32_t reference = lamp == LAMP_SPHERE ? 12288 : lamp == LAMP_RECTANGLE ? 8192 : 4096;
    CHECK(lamp_scene_kind(lamp, 0, 0, reference, light_delay, doppler, pane, &b) == REL_OK);
    /* Compare 6 x 6 pixel blocks of the red channel: noise averages out, structure stays. */
    double worst = 0.0, sum_a = 0.0, sum_b = 0.0;
    int blocks = 0, lit = 0;
    for (uint32_t by = 0; by < h / bw; by++)
        for (uint32_t bx = 0; bx < w / bw; bx++) {
            double ma = 0.0, mb = 0.0;
            for (uint32_t y = by * bw; y < (by + 1) * bw; y++)
                for (uint32_t x = bx * bw; x < (bx + 1) * bw; x++) {
                    ma += a.film.rgba[4 * (y * w + x)] / (bw * bw);
                    mb += b.film.rgba[4 * (y * w + x)] / (bw * bw);
                }
            sum_a += ma;
            sum_b += mb;
            blocks++;
            if (mb > 0.05) {
                lit++;
                worst = fmax(worst, fabs(ma - mb) / mb);
            }
        }
    fprintf(stderr, "light sampling vs bouncing: mean %.4f vs %.4f, worst lit block %.3f (%d of "
            "%d blocks lit)\n", sum_a / blocks, sum_b / blocks, worst, lit, blocks);
    CHECK(lit > blocks / 2);
    CHECK(fabs(sum_a - sum_b) <= 0.02 * sum_b);
    CHECK(worst < 0.12);
    test_film_free(&a);
    test_film_free(&b);
}

static void check_lamp_convergence(rel_test_state *ts, int light_delay, rel_doppler_mode doppler,
                                   int pane)
{
    check_kind_convergence(ts, LAMP_MESH, light_delay, doppler, pane);
}

REL_TEST(path, light_sampling_converges_to_bsdf_sampling)
{
    check_lamp_convergence(ts, 1, REL_DOPPLER_OFF, 0);
}

/* With spectral Doppler and the searchlight effect, light sampling shifts the lamp's spectrum
 * and scales it by D^5 across the connection exactly as bouncing into the lamp does. */
REL_TEST(path, light_sampling_converges_with_spectral_doppler)
{
    check_lamp_convergence(ts, 1, REL_DOPPLER_SPECTRAL, 0);
}

/* The same through a large tinted transparent pane moving at 0.5c: shadow rays pass through it,
 * tinted in its own frame, as bouncing does (dropping the tint from shadow rays fails this). */
REL_TEST(path, light_sampling_converges_through_a_moving_pane)
{
    check_lamp_convergence(ts, 1, REL_DOPPLER_SPECTRAL, 1);
}

/* A lamp on a bent world-line (three inertial pieces, each alive over its span of lab times):
 * light sampling draws points on every piece and keeps those whose light left within the
 * piece's span, which converges to what bouncing finds on the pieces alive then. */
REL_TEST(path, light_sampling_converges_on_a_bent_world_line)
{
    check_kind_convergence(ts, LAMP_BENT, 1, REL_DOPPLER_SPECTRAL, 0);
}

/* The same in the classical snapshot (light delay off): connections to the moving lamp are then
 * Galilean, without aberration or Jacobian. */
REL_TEST(path, light_sampling_converges_in_the_classical_snapshot)
{
    check_lamp_convergence(ts, 0, REL_DOPPLER_OFF, 0);
}

/* Turning surfaces: a lamp turning in its plane, a floor turning under it and an occluder
 * turning about a slanted axis. Each point is shaded in its own rest frame (its velocity the
 * turn's, added to its mesh's): light sampling carries the point's frame into the emitter's
 * and back with their Jacobians and Doppler shifts, and converges to what bouncing finds. */
REL_TEST(path, light_sampling_converges_on_turning_surfaces)
{
    check_kind_convergence(ts, LAMP_TURNING, 1, REL_DOPPLER_SPECTRAL, 0);
}

/* Blender's lights moving at 0.63c: a sphere light drawn by the cone it fills and a rectangle
 * light drawn as a spherical rectangle, each in its own rest frame from the shading event
 * mapped there, converge to what bouncing into them finds (exact intersections, one-sided). */
REL_TEST(path, sphere_light_sampling_converges_to_bsdf_sampling)
{
    check_kind_convergence(ts, LAMP_SPHERE, 1, REL_DOPPLER_SPECTRAL, 0);
}

REL_TEST(path, rectangle_light_sampling_converges_to_bsdf_sampling)
{
    check_kind_convergence(ts, LAMP_RECTANGLE, 1, REL_DOPPLER_SPECTRAL, 1);
}

/* Twelve sphere lights in two motion groups (one at 0.63c): the choice of group by power and
 * of light by each group's light tree, seen from the shading event mapped into that group,
 * converges to what bouncing into them finds. */
REL_TEST(path, light_tree_sampling_converges_to_bsdf_sampling)
{
    check_kind_convergence(ts, LAMP_MANY, 1, REL_DOPPLER_SPECTRAL, 0);
}

/* A floor moving at 0.7c under a sun at rest in the lab: the sun's disk is aberrated in the
 * floor's frame. Sampling the disk in the sun's frame and carrying the density across (with the
 * solid-angle Jacobian) converges to what bouncing alone finds. */
/* The floor scenes' view: looking down from the origin at lab time 10, path tracing f's size
 * with the given samples, bounces, light sampling and seed. */
static void floor_view(rel_camera_desc *cam, rel_render_desc *rd, const test_film *f,
                       uint32_t samples, uint32_t bounces, int light_sampling, uint32_t seed)
{
    test_camera_desc(cam, 0.5);
    cam->observation_time = 10.0;
    test_render_desc(rd, f->width, f->height);
    rd->integrator = REL_INTEGRATOR_PATH;
    rd->samples = samples;
    rd->max_bounces = bounces;
    rd->light_sampling = light_sampling;
    rd->seed = seed;
}

static rel_result sun_scene(int light_sampling, uint32_t samples, int sky, test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t floor_mat;
    rel_material_desc fm = {.name = "floor", .base_color = {0.8f, 0.8f, 0.8f}, .ior = 1.45f};
    rel_scene_add_material(scene, &fm, &floor_mat);
    const double floor_v[3] = {0.7, 0.0, 0.0}, floor_c[3] = {0, 0, -10};
    r = add_square(scene, "Floor", floor_c, 40.0, 0, floor_mat, floor_v);
    rel_distant_light_desc sun = {.name = "Sun", .direction = {0.3, 0.2, 1.0}, .angle = 0.5,
                                  .irradiance = {5.0f, 5.0f, 5.0f}};
    if (r == REL_OK)
        r = rel_scene_add_distant_light(scene, &sun);
    rel_camera_desc cam;
    rel_render_desc rd;
    floor_view(&cam, &rd, f, samples, 2, light_sampling, light_sampling ? 3u : 5u);
    if (sky) {
        /* A bright sky as well. */
        rd.background[0] = 0.3f;
        rd.background[1] = 0.4f;
        rd.background[2] = 0.6f;
    }
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* With a sky as well, sampled beside the sun at every shading event (choosing one of the two
 * by their shares of the light left 12 times the variance of direct light: a sun of angle 0
 * is found by nothing else), each weighted by MIS against bouncing: still the same image as
 * bouncing alone. */
REL_TEST(path, sun_sampling_on_a_moving_floor)
{
    for (int sky = 0; sky < 2; sky++) {
        test_film a, b;
        test_film_alloc(&a, 24, 18);
        test_film_alloc(&b, 24, 18);
        CHECK(sun_scene(1, 64, sky, &a) == REL_OK);
        CHECK(sun_scene(0, 8192, sky, &b) == REL_OK);
        double ma[3] = {0.0, 0.0, 0.0}, mb[3] = {0.0, 0.0, 0.0};
        for (size_t i = 0; i < 24 * 18; i++)
            for (int c = 0; c < 3; c++) {
                ma[c] += a.film.rgba[4 * i + c] / (24.0 * 18.0);
                mb[c] += b.film.rgba[4 * i + c] / (24.0 * 18.0);
            }
        /* At rest the floor would be E rho / pi cos(theta) = 5 * 0.8 / pi * 0.937 = 1.19; the
         * aberrated sun gives a different value, the same with either sampling. */
        fprintf(stderr, "moving floor under the sun%s: light sampling (%.4f %.4f %.4f), "
                "bouncing (%.4f %.4f %.4f)\n", sky ? " and a sky" : "", ma[0], ma[1], ma[2],
                mb[0], mb[1], mb[2]);
        for (int c = 0; c < 3; c++) {
            CHECK(mb[c] > 0.1);
            CHECK(fabs(ma[c] - mb[c]) <= 0.03 * mb[c]);
        }
        if (sky) /* (the sky's blue is in the image) */
            CHECK(mb[2] > 1.1 * mb[0]);
        test_film_free(&a);
        test_film_free(&b);
    }
}

/* An equirectangular sky of radiance 0.3 with a small sun of radiance 300 (a 4 x 4 texel patch,
 * about 1/110 of the sphere, giving most of the light) above the horizon, 64 x 32 texels. */
static void sun_sky_image(float *rgba)
{
    for (uint32_t y = 0; y < 32; y++)
        for (uint32_t x = 0; x < 64; x++) {
            float v = (x >= 20 && x < 24 && y >= 24 && y < 28) ? 300.0f : 0.3f;
            float *t = rgba + 4 * (y * 64 + x);
            t[0] = v;
            t[1] = 0.9f * v;
            t[2] = 0.8f * v;
            t[3] = 1.0f;
        }
}

/* A floor (moving at 0.5c when `moving`, its Doppler shifts spectral) under that sky, looking
 * down; light sampling of the World on or off. */
static rel_result sky_scene(int light_sampling, int moving, uint32_t samples, uint32_t seed,
                            test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    static float sky[64 * 32 * 4];
    sun_sky_image(sky);
    uint32_t image, floor_mat;
    r = rel_scene_add_image(scene, "Sky", sky, 64, 32, 0, &image);
    rel_material_desc fm = {.name = "floor", .base_color = {0.8f, 0.8f, 0.8f}, .ior = 1.45f};
    if (r == REL_OK)
        r = rel_scene_add_material(scene, &fm, &floor_mat);
    const double still[3] = {0.0, 0.0, 0.0}, fast[3] = {0.5, 0.0, 0.0}, floor_c[3] = {0, 0, -10};
    if (r == REL_OK)
        r = add_square(scene, "Floor", floor_c, 40.0, 0, floor_mat, moving ? fast : still);
    rel_camera_desc cam;
    rel_render_desc rd;
    floor_view(&cam, &rd, f, samples, 1, light_sampling, seed);
    rd.background[0] = rd.background[1] = rd.background[2] = 1.0f;
    rd.background_image = image + 1;
    rd.doppler = moving ? REL_DOPPLER_SPECTRAL : REL_DOPPLER_OFF;
    rd.searchlight = moving;
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

static double film_red_mean(const test_film *f)
{
    double m = 0.0;
    for (size_t i = 0; i < (size_t)f->width * f->height; i++)
        m += f->film.rgba[4 * i] / ((double)f->width * f->height);
    return m;
}

static double film_red_mse(const test_film *a, const test_film *ref)
{
    double e = 0.0;
    for (size_t i = 0; i < (size_t)a->width * a->height; i++) {
        double d = a->film.rgba[4 * i] - ref->film.rgba[4 * i];
        e += d * d / ((double)a->width * a->height);
    }
    return e;
}

/* Sampling the World converges to what BSDF sampling alone gives (a floor at rest, and moving
 * at 0.5c with spectral Doppler: the sun aberrated and shifted in the floor's frame), and at 16
 * samples leaves a fraction of BSDF sampling's squared error against the converged image. */
REL_TEST(path, environment_sampling_converges_to_bsdf_sampling)
{
    for (int moving = 0; moving <= 1; moving++) {
        test_film ls, bsdf, ls16, bsdf16;
        test_film_alloc(&ls, 16, 12);
        test_film_alloc(&bsdf, 16, 12);
        test_film_alloc(&ls16, 16, 12);
        test_film_alloc(&bsdf16, 16, 12);
        CHECK(sky_scene(1, moving, 1024, 3, &ls) == REL_OK);
        CHECK(sky_scene(0, moving, 8192, 5, &bsdf) == REL_OK);
        CHECK(sky_scene(1, moving, 16, 7, &ls16) == REL_OK);
        CHECK(sky_scene(0, moving, 16, 7, &bsdf16) == REL_OK);
        double ma = film_red_mean(&ls), mb = film_red_mean(&bsdf);
        double ea = film_red_mse(&ls16, &ls), eb = film_red_mse(&bsdf16, &ls);
        fprintf(stderr, "sky%s: World sampling %.4f, BSDF sampling %.4f; at 16 samples squared "
                "error %.3g vs %.3g\n", moving ? " on a floor at 0.5c" : "", ma, mb, ea, eb);
        CHECK(mb > 0.2);
        CHECK(fabs(ma - mb) <= 0.02 * mb);
        CHECK(ea < 0.25 * eb);
        test_film_free(&ls);
        test_film_free(&bsdf);
        test_film_free(&ls16);
        test_film_free(&bsdf16);
    }
}

/* A floor under one of Blender's area lights (camera-invisible, one-sided), at rest, max bounces
 * 0, no background, seen from camera_z (0: through the light; -8: between it and the floor). */
static double area_light_floor(int light_sampling, uint32_t samples, double camera_z)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_context_create(test_print_error, NULL, &ctx);
    rel_scene_create(ctx, &scene);
    uint32_t floor_mat;
    rel_material_desc fm = {.name = "floor", .base_color = {0.8f, 0.8f, 0.8f}, .ior = 1.45f};
    rel_scene_add_material(scene, &fm, &floor_mat);
    const double rest[3] = {0, 0, 0}, floor_c[3] = {0, 0, -10};
    add_square(scene, "Floor", floor_c, 8.0, 0, floor_mat, rest);
    rel_light_desc ld;
    rel_light_desc_default(&ld);
    ld.name = "Area";
    ld.type = REL_LIGHT_AREA;
    ld.size_x = ld.size_y = 2.0;
    ld.power = 200.0;
    ld.matrix_world[3] = 0.5;
    ld.matrix_world[11] = -7.0;
    rel_scene_add_light(scene, &ld, NULL);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.7);
    cam.matrix_world[11] = camera_z;
    rel_render_desc rd;
    test_film f;
    test_film_alloc(&f, 24, 18);
    test_render_desc(&rd, f.width, f.height);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = samples;
    rd.max_bounces = 0;
    rd.light_sampling = light_sampling;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.0f;
    rel_result r = rel_render(scene, &cam, &rd, &f.film, NULL);
    double sum = 0.0;
    for (uint32_t i = 0; r == REL_OK && i < f.width * f.height; i++)
        sum += f.film.rgba[4 * i];
    double mean = r == REL_OK ? sum / (f.width * f.height) : NAN;
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return mean;
}

/* Bouncing into an area light finds what light sampling finds: a ray that goes on beyond a
 * light must not meet the same triangle again (its emission was counted twice for a share of
 * rays, 0.4% too bright here and 2.4% with the camera looking through the light). */
REL_TEST(path, area_light_found_by_bouncing_as_by_light_sampling)
{
    const double camera_z[2] = {0.0, -8.0};
    for (int k = 0; k < 2; k++) {
        double nee = area_light_floor(1, 512, camera_z[k]);
        double bounce = area_light_floor(0, 4096, camera_z[k]);
        fprintf(stderr, "camera at z %g: light sampling %.5f, bouncing %.5f\n", camera_z[k], nee,
                bounce);
        CHECK(fabs(nee - bounce) <= 0.003 * nee);
    }
}
