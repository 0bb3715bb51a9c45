/* Instances: placements of one mesh's geometry, each with its own pose and velocity, placed by
 * transform over one shared acceleration structure. They must render what copies of the mesh
 * render, be seen with their own light delay, and count as stored once. */
#include "test.h"
#include "render_util.h"
#include "scene_kit.h"
#include "accel/groups.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double unit(uint64_t *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(*s >> 11) * (1.0 / 9007199254740992.0);
}

/* The pose of rock i: turned about a random axis, scaled unevenly, placed in a field. */
static void rock_pose(uint64_t *s, double w[16])
{
    double axis[3] = {unit(s) - 0.5, unit(s) - 0.5, unit(s) - 0.5};
    double n = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    for (int k = 0; k < 3; k++)
        axis[k] /= n;
    double a = 6.283 * unit(s), c = cos(a), sn = sin(a), C = 1.0 - c;
    double x = axis[0], y = axis[1], z = axis[2];
    double r[3][3] = {{c + x * x * C, x * y * C - z * sn, x * z * C + y * sn},
                      {y * x * C + z * sn, c + y * y * C, y * z * C - x * sn},
                      {z * x * C - y * sn, z * y * C + x * sn, c + z * z * C}};
    double scale[3] = {0.3 + 0.5 * unit(s), 0.3 + 0.5 * unit(s), 0.3 + 0.5 * unit(s)};
    double centre[3] = {24.0 * (unit(s) - 0.5), 16.0 * (unit(s) - 0.5), -8.0 - 24.0 * unit(s)};
    memset(w, 0, 16 * sizeof(double));
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            w[4 * i + j] = r[i][j] * scale[j];
        w[4 * i + 3] = centre[i];
    }
    w[15] = 1.0;
}

/* A field of `count` rocks (one checkered cube, posed `count` times, fleets of `fleet` sharing
 * a velocity) and two lamps (one cube posed twice): as copies (instanced = 0) or as one mesh
 * and instances of it. */
static rel_scene_t field(rel_context_t ctx, int count, int fleet, int instanced)
{
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    uint32_t rock, rock_b, lamp;
    rel_material_desc a = {.name = "rock", .base_color = {0.7f, 0.6f, 0.5f}};
    rel_material_desc b = {.name = "rock b", .base_color = {0.2f, 0.3f, 0.4f},
                           .mirror = {0.5f, 0.5f, 0.5f}, .roughness = 0.3f};
    rel_material_desc l = {.name = "lamp", .emission = {20.0f, 18.0f, 15.0f}};
    rel_scene_add_material(scene, &a, &rock);
    rel_scene_add_material(scene, &b, &rock_b);
    rel_scene_add_material(scene, &l, &lamp);
    double zero[3] = {0.0, 0.0, 0.0};
    rel_mesh_desc cube, lamp_cube;
    scene_kit_checkered_cube(&cube, zero, 1.0, 3, rock, rock_b);
    scene_kit_checkered_cube(&lamp_cube, zero, 0.6, 1, lamp, lamp);
    uint64_t s = 7;
    double v[3] = {0.0, 0.0, 0.0};
    uint32_t first = 0;
    for (int i = 0; i < count; i++) {
        double w[16];
        rock_pose(&s, w);
        if (i % fleet == 0) {
            for (int k = 0; k < 3; k++)
                v[k] = 0.5 * (unit(&s) - 0.5);
        }
        if (instanced && i > 0) {
            rel_instance_desc d;
            rel_instance_desc_default(&d);
            d.name = "Rock instance";
            d.mesh = first;
            memcpy(d.matrix_world, w, sizeof d.matrix_world);
            memcpy(d.velocity, v, sizeof d.velocity);
            rel_scene_add_instance(scene, &d, NULL);
        } else {
            cube.name = "Rock";
            memcpy(cube.matrix_world, w, sizeof cube.matrix_world);
            memcpy(cube.velocity, v, sizeof cube.velocity);
            rel_scene_add_mesh(scene, &cube, i == 0 ? &first : NULL);
        }
    }
    double lamps[2][3] = {{-4.0, 6.0, -12.0}, {5.0, 5.0, -20.0}};
    uint32_t lamp_mesh = 0;
    for (int i = 0; i < 2; i++) {
        if (instanced && i == 1) {
            rel_instance_desc d;
            rel_instance_desc_default(&d);
            d.name = "Lamp instance";
            d.mesh = lamp_mesh;
            for (int k = 0; k < 3; k++)
                d.matrix_world[4 * k + 3] = lamps[i][k];
            d.velocity[0] = 0.3;
            rel_scene_add_instance(scene, &d, NULL);
        } else {
            lamp_cube.name = "Lamp";
            for (int k = 0; k < 3; k++)
                lamp_cube.matrix_world[4 * k + 3] = lamps[i][k];
            lamp_cube.velocity[0] = i == 1 ? 0.3 : 0.0;
            rel_scene_add_mesh(scene, &lamp_cube, &lamp_mesh);
        }
    }
    scene_kit_mesh_free(&cube);
    scene_kit_mesh_free(&lamp_cube);
    return scene;
}

/* How the field is rendered: path tracing over a grey background. */
static void field_render_desc(rel_render_desc *rd, uint32_t w, uint32_t h, uint32_t samples,
                              uint32_t max_bounces, int light_delay)
{
    test_render_desc(rd, w, h);
    rd->integrator = REL_INTEGRATOR_PATH;
    rd->samples = samples;
    rd->max_bounces = max_bounces;
    rd->film_transparent = 0;
    rd->background[0] = rd->background[1] = rd->background[2] = 0.2f;
    rd->light_delay = light_delay;
}

static void check_like_copies(rel_test_state *ts, int light_delay, double camera_speed)
{
    const uint32_t w = 96, h = 72;
    const int count = 60, fleet = 4;
    rel_context_t ctx;
    rel_context_create(test_print_error, NULL, &ctx);
    rel_scene_t copies = field(ctx, count, fleet, 0), instances = field(ctx, count, fleet, 1);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.velocity[2] = -camera_speed;
    cam.observation_time = 4.0;
    rel_render_desc rd;
    field_render_desc(&rd, w, h, 8, 3, light_delay);
    test_film a, b;
    test_film_alloc(&a, w, h);
    test_film_alloc(&b, w, h);
    rel_render_stats sa, sb;
    rel_scene_stats before, after_copies, after_both;
    CHECK(rel_scene_get_stats(copies, &before) == REL_OK);
    CHECK(rel_render(copies, &cam, &rd, &a.film, &sa) == REL_OK);
    CHECK(rel_scene_get_stats(copies, &after_copies) == REL_OK);
    CHECK(rel_render(instances, &cam, &rd, &b.film, &sb) == REL_OK);
    CHECK(rel_scene_get_stats(instances, &after_both) == REL_OK);
    /* The backend's bytes (the process's): the instanced field's structures are a fraction of
     * the copied field's. */
    uint64_t copy_bytes = after_copies.accel_bytes - before.accel_bytes;
    uint64_t inst_bytes = after_both.accel_bytes - after_copies.accel_bytes;
    fprintf(stderr, "acceleration structures: %llu bytes for copies, %llu for instances\n",
            (unsigned long long)copy_bytes, (unsigned long long)inst_bytes);
    CHECK(after_copies.accel_bytes > before.accel_bytes);
    CHECK(inst_bytes * 3 < copy_bytes);
    /* The same motion groups: instances join their velocity's group like any mesh. */
    CHECK(sa.motion_groups == sb.motion_groups);
    CHECK(sa.motion_groups == (uint32_t)((count + fleet - 1) / fleet + 2));
    /* Single-precision placement differs from single-precision copies only in the last bits of
     * a hit: a silhouette pixel may flip, shading changes by rounding, and paths that take other
     * branches after such a change make the rest. */
    size_t rocks = 0, flipped = 0, far = 0;
    double sum_a = 0.0, sum_b = 0.0, diff = 0.0;
    for (size_t i = 0; i < (size_t)w * h; i++) {
        int ha = a.film.depth[i] < 1e9f, hb = b.film.depth[i] < 1e9f;
        rocks += ha;
        flipped += ha != hb;
        for (int c = 0; c < 3; c++) {
            double x = a.film.rgba[4 * i + c], y = b.film.rgba[4 * i + c];
            sum_a += x;
            sum_b += y;
            diff += fabs(x - y);
            far += fabs(x - y) > 0.05 * (0.1 + fabs(x));
        }
    }
    double mean = sum_a / (3.0 * w * h);
    fprintf(stderr, "instances (delay %d, camera %.1fc): %zu pixels see a rock, %zu flip; mean "
            "%.5f vs %.5f, mean |difference| %.2e; %zu channels differ by > 5%%\n", light_delay,
            camera_speed, rocks, flipped, mean, sum_b / (3.0 * w * h), diff / (3.0 * w * h),
            far);
    CHECK(rocks > 500);
    CHECK(flipped <= 2);
    CHECK_REL(sum_b, sum_a, 1e-4);
    CHECK(diff / (3.0 * w * h) < 1e-4 * mean);
    CHECK(far <= 6);
    /* The scene knows what is shared. */
    rel_scene_stats ca, cb;
    CHECK(rel_scene_get_stats(copies, &ca) == REL_OK);
    CHECK(rel_scene_get_stats(instances, &cb) == REL_OK);
    uint64_t rock_tris = 6 * 3 * 3 * 2, lamp_tris = 6 * 2;
    CHECK(ca.meshes == (uint64_t)count + 2 && cb.meshes == ca.meshes);
    CHECK(ca.instances == 0 && cb.instances == (uint64_t)count);
    CHECK(ca.placed_triangles == count * rock_tris + 2 * lamp_tris);
    CHECK(cb.placed_triangles == ca.placed_triangles);
    CHECK(ca.stored_triangles == ca.placed_triangles);
    CHECK(cb.stored_triangles == rock_tris + lamp_tris);
    fprintf(stderr, "description: %llu bytes as copies, %llu as instances\n",
            (unsigned long long)ca.description_bytes, (unsigned long long)cb.description_bytes);
    CHECK(cb.description_bytes * 5 < ca.description_bytes);
    /* Copies store the rock's arrays `count` times and the lamp's twice; instances once each:
     * ca = count R + 2 L and cb = R + L for whole, positive R and L. */
    uint64_t rock_bytes = (ca.geometry_bytes - 2 * cb.geometry_bytes) / (uint64_t)(count - 2);
    CHECK(rock_bytes * (uint64_t)(count - 2) == ca.geometry_bytes - 2 * cb.geometry_bytes);
    CHECK(rock_bytes > 0 && cb.geometry_bytes > rock_bytes);
    test_film_free(&a);
    test_film_free(&b);
    rel_scene_destroy(copies);
    rel_scene_destroy(instances);
    rel_context_destroy(ctx);
}

REL_TEST(instances, render_as_copies_do)
{
    check_like_copies(ts, 1, 0.0);
}

REL_TEST(instances, render_as_copies_do_moving_camera)
{
    check_like_copies(ts, 1, 0.5);
}

/* The classical snapshot builds its own coordinates of every group: instances too. */
REL_TEST(instances, render_as_copies_do_without_light_delay)
{
    check_like_copies(ts, 0, 0.5);
}

/* An instance moving at 0.8c (and 0.1c across) of a sphere that stands behind the camera: its outline is the
 * closed-form Penrose-Terrell circle of a sphere moving so, and nothing is where the source
 * stands. */
REL_TEST(instances, own_velocity_own_light_delay)
{
    const double r = 2.0, tan_half = 0.8;
    const uint32_t w = 160, h = 160;
    sphere_case c = {{-3.0, 0.5, -8.0}, {0.8, 0.0, 0.1}};
    double t0 = 8.0;
    rel_context_t ctx;
    rel_context_create(test_print_error, NULL, &ctx);
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    uint32_t mat, source;
    rel_material_desc md = {.name = "white", .base_color = {1.0f, 1.0f, 1.0f}};
    rel_scene_add_material(scene, &md, &mat);
    double behind[3] = {0.0, 0.0, 40.0}, origin[3] = {0.0, 0.0, 0.0};
    rel_mesh_desc m;
    scene_kit_uv_sphere(&m, origin, r, 512, mat);
    m.name = "Sphere";
    for (int k = 0; k < 3; k++)
        m.matrix_world[4 * k + 3] = behind[k];
    CHECK(rel_scene_add_mesh(scene, &m, &source) == REL_OK);
    scene_kit_mesh_free(&m);
    rel_instance_desc d;
    rel_instance_desc_default(&d);
    d.name = "Sphere moving";
    d.mesh = source;
    for (int k = 0; k < 3; k++) {
        d.matrix_world[4 * k + 3] = c.centre[k];
        d.velocity[k] = c.velocity[k];
    }
    uint32_t placed;
    CHECK(rel_scene_add_instance(scene, &d, &placed) == REL_OK);
    CHECK(placed == source + 1);
    rel_camera_desc cam;
    test_camera_desc(&cam, tan_half);
    cam.observation_time = t0;
    rel_render_desc rd;
    test_render_desc(&rd, w, h);
    test_film f;
    test_film_alloc(&f, w, h);
    rel_render_stats st;
    CHECK(rel_render(scene, &cam, &rd, &f.film, &st) == REL_OK);
    CHECK(st.motion_groups == 2);
    double centre[3], radius;
    predicted_outline(&c, r, t0, centre, &radius);
    double pixel_angle = 2.0 * tan_half / w;
    int inside = 0, mismatched = 0;
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            double dir[3];
            test_pixel_dir(x, y, w, h, tan_half, dir);
            double ang = acos(fmax(-1.0, fmin(1.0, dir[0] * centre[0] + dir[1] * centre[1] +
                                                       dir[2] * centre[2])));
            float alpha = f.film.rgba[4 * ((size_t)y * w + x) + 3];
            if (ang < radius - pixel_angle) {
                inside++;
                mismatched += alpha != 1.0f;
            } else if (ang > radius + pixel_angle) {
                mismatched += alpha != 0.0f;
            }
        }
    fprintf(stderr, "instance at 0.8c: predicted radius %.4f rad, %d pixels inside, %d "
            "disagree\n", radius, inside, mismatched);
    CHECK(inside > 500);
    CHECK(mismatched == 0);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Bad instances are refused with the instance and the problem named, and nothing is added. */
REL_TEST(instances, bad_instances_are_refused_by_name)
{
    test_errors errs = {0};
    rel_context_t ctx;
    rel_context_create(test_error_callback, &errs, &ctx);
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    uint32_t mat, cube, light;
    rel_material_desc md = {.name = "grey", .base_color = {0.5f, 0.5f, 0.5f}};
    rel_scene_add_material(scene, &md, &mat);
    double zero[3] = {0.0, 0.0, -5.0};
    rel_mesh_desc m;
    scene_kit_checkered_cube(&m, zero, 1.0, 1, mat, mat);
    m.name = "Cube";
    CHECK(rel_scene_add_mesh(scene, &m, &cube) == REL_OK);
    scene_kit_mesh_free(&m);
    rel_light_desc ld;
    rel_light_desc_default(&ld);
    ld.name = "Lamp";
    ld.power = 100.0;
    CHECK(rel_scene_add_light(scene, &ld, &light) == REL_OK);
    rel_instance_desc d;
    rel_instance_desc_default(&d);
    d.name = "Stray";
    d.mesh = 99;
    CHECK(rel_scene_add_instance(scene, &d, NULL) == REL_ERROR_BAD_INDEX);
    CHECK(strstr(errs.last, "'Stray'") && strstr(errs.last, "mesh 99"));
    d.mesh = light;
    CHECK(rel_scene_add_instance(scene, &d, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(errs.last, "'Lamp'") && strstr(errs.last, "light"));
    d.mesh = cube;
    d.velocity[0] = 1.0;
    CHECK(rel_scene_add_instance(scene, &d, NULL) == REL_ERROR_SUPERLUMINAL);
    CHECK(strstr(errs.last, "'Stray'") != NULL);
    d.velocity[0] = 0.0;
    d.matrix_world[0] = 0.0;
    CHECK(rel_scene_add_instance(scene, &d, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(errs.last, "singular") != NULL);
    rel_scene_stats st;
    CHECK(rel_scene_get_stats(scene, &st) == REL_OK);
    CHECK(st.meshes == 2 && st.instances == 0);
    /* An instance of an instance places the source's geometry. */
    d.matrix_world[0] = 1.0;
    uint32_t first, second;
    CHECK(rel_scene_add_instance(scene, &d, &first) == REL_OK);
    d.mesh = first;
    CHECK(rel_scene_add_instance(scene, &d, &second) == REL_OK);
    CHECK(rel_scene_get_stats(scene, &st) == REL_OK);
    CHECK(st.instances == 2 && st.stored_triangles == 12 + (st.placed_triangles - 36));
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Moving meshes and instances (rel_scene_set_mesh_placement) renders what a scene built with
 * them there from the start renders, bit for bit: within their groups (only those rebuilt) and
 * into another group (a new velocity: regrouped), with light delay and without. */
/* The pose and velocity `field` gives rock `index` (its sequence replayed). */
static void rock_placement(int index, int fleet, double w[16], double v[3])
{
    uint64_t s = 7;
    double u[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i <= index; i++) {
        rock_pose(&s, w);
        if (i % fleet == 0)
            for (int k = 0; k < 3; k++)
                u[k] = 0.5 * (unit(&s) - 0.5);
    }
    memcpy(v, u, sizeof u);
}

static void check_moves(rel_test_state *ts, int light_delay)
{
    const uint32_t w = 64, h = 48;
    const int count = 24, fleet = 4;
    rel_context_t ctx;
    rel_context_create(test_print_error, NULL, &ctx);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.observation_time = 4.0;
    rel_render_desc rd;
    field_render_desc(&rd, w, h, 2, 2, light_delay);
    for (int regroup = 0; regroup < 2; regroup++) {
        rel_scene_t moved = field(ctx, count, fleet, 1);
        test_film a, b, before;
        test_film_alloc(&a, w, h);
        test_film_alloc(&b, w, h);
        test_film_alloc(&before, w, h);
        rel_render_stats st;
        CHECK(rel_render(moved, &cam, &rd, &before.film, &st) == REL_OK);
        /* Rock 0 (the mesh the instances borrow from) and rock 5 (an instance) shifted. */
        double pose0[16], pose5[16], v0[3], v5[3];
        rock_placement(0, fleet, pose0, v0);
        rock_placement(5, fleet, pose5, v5);
        pose0[3] += 1.5;
        pose5[7] -= 2.0;
        if (regroup)
            v5[0] += 0.05; /* a velocity no group has */
        /* Which structures the move rebuilds: only the moved meshes' groups, unless one
         * changes group. */
        const rel_accel *acc = moved->accel;
        uint32_t g0 = acc->mesh_group[0], g5 = acc->mesh_group[5], other = acc->mesh_group[9];
        const rel_bvh *kept = acc->groups[other].rest.bvh;
        CHECK(rel_scene_set_mesh_placement(moved, 0, pose0, v0, 0.0) == REL_OK);
        CHECK(rel_scene_set_mesh_placement(moved, 5, pose5, v5, 0.0) == REL_OK);
        CHECK(rel_render(moved, &cam, &rd, &a.film, &st) == REL_OK);
        if (!regroup) {
            CHECK(moved->accel->groups == acc->groups);
            CHECK(acc->mesh_group[0] == g0 && acc->mesh_group[5] == g5);
            CHECK(acc->groups[other].rest.bvh == kept);
        }
        /* The same field built with the two there from the start. */
        rel_scene_t fresh = field(ctx, count, fleet, 1);
        CHECK(rel_scene_set_mesh_placement(fresh, 0, pose0, v0, 0.0) == REL_OK);
        CHECK(rel_scene_set_mesh_placement(fresh, 5, pose5, v5, 0.0) == REL_OK);
        CHECK(rel_render(fresh, &cam, &rd, &b.film, &st) == REL_OK);
        size_t differ = 0, changed = 0;
        for (size_t i = 0; i < (size_t)w * h * 4; i++) {
            differ += a.film.rgba[i] != b.film.rgba[i];
            changed += a.film.rgba[i] != before.film.rgba[i];
        }
        fprintf(stderr, "moves (delay %d, regroup %d): %zu values differ from the fresh scene's; "
                "%zu changed by the move\n", light_delay, regroup, differ, changed);
        CHECK(differ == 0);
        CHECK(changed > 20);
        test_film_free(&a);
        test_film_free(&b);
        test_film_free(&before);
        rel_scene_destroy(moved);
        rel_scene_destroy(fresh);
    }
    rel_context_destroy(ctx);
}

REL_TEST(instances, moved_meshes_render_as_if_placed_there)
{
    check_moves(ts, 1);
}

REL_TEST(instances, moved_meshes_render_as_if_placed_there_without_light_delay)
{
    check_moves(ts, 0);
}
