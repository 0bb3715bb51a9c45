/* Spacetime culling must not change a single pixel: a swarm of small objects, each with its own
 * velocity up to 0.9c, rendered with the hierarchy over the motion groups and with every ray
 * trying every group. */
#include "test.h"
#include "render_util.h"
#include "scene_kit.h"
#include "accel/seen_grid.h"
#include "accel/spacetime.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double unit(uint64_t *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(*s >> 11) * (1.0 / 9007199254740992.0);
}

/* `count` cubes in a field, in fleets of `fleet` scattered cubes sharing a velocity (each fleet
 * a motion group); one of them a lamp. */
static rel_scene_t swarm(rel_context_t ctx, int count, int fleet, double max_speed)
{
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    uint32_t rock, lamp;
    rel_material_desc a = {.name = "rock", .base_color = {0.7f, 0.6f, 0.5f}};
    rel_material_desc l = {.name = "lamp", .emission = {20.0f, 18.0f, 15.0f}};
    rel_scene_add_material(scene, &a, &rock);
    rel_scene_add_material(scene, &l, &lamp);
    uint64_t s = 5;
    double v[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < count; i++) {
        double c[3] = {30.0 * (unit(&s) - 0.5), 20.0 * (unit(&s) - 0.5), -8.0 - 30.0 * unit(&s)};
        rel_mesh_desc m;
        scene_kit_checkered_cube(&m, c, 0.4 + 0.6 * unit(&s), 1, i == 0 ? lamp : rock,
                                 i == 0 ? lamp : rock);
        m.name = "Rock";
        if (i % fleet == 0) {
            double n2;
            do {
                for (int k = 0; k < 3; k++)
                    v[k] = 2.0 * unit(&s) - 1.0;
                n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            } while (n2 > 1.0 || n2 < 1e-6);
            double speed = max_speed * unit(&s) / sqrt(n2);
            for (int k = 0; k < 3; k++)
                v[k] *= speed;
        }
        for (int k = 0; k < 3; k++)
            m.velocity[k] = v[k];
        rel_scene_add_mesh(scene, &m, NULL);
        scene_kit_mesh_free(&m);
    }
    return scene;
}

static void check_identical(rel_test_state *ts, rel_integrator integrator, double camera_speed,
                            int fleet, int light_delay)
{
    rel_context_t ctx;
    rel_context_create(NULL, NULL, &ctx);
    rel_scene_t scene = swarm(ctx, 300, fleet, 0.9);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.velocity[0] = camera_speed;
    cam.observation_time = 3.0;
    rel_render_desc rd;
    test_render_desc(&rd, 64, 48);
    rd.integrator = integrator;
    rd.samples = 4;
    rd.max_bounces = 3;
    rd.film_transparent = 0;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.3f;
    rd.light_delay = light_delay;
    test_film a, b;
    test_film_alloc(&a, 64, 48);
    test_film_alloc(&b, 64, 48);
    rel_render_stats sa, sb;
    rd.spacetime_culling = 1;
    CHECK(rel_render(scene, &cam, &rd, &a.film, &sa) == REL_OK);
    rd.spacetime_culling = 0;
    CHECK(rel_render(scene, &cam, &rd, &b.film, &sb) == REL_OK);
    size_t differ = 0, hits = 0;
    for (size_t i = 0; i < 64 * 48; i++) {
        differ += memcmp(&a.film.rgba[4 * i], &b.film.rgba[4 * i], 4 * sizeof(float)) != 0;
        hits += a.film.depth[i] < 1e9f;
    }
    fprintf(stderr, "culling: %s\n", sa.effects_summary);
    fprintf(stderr, "culling: %zu of %d pixels differ; %zu pixels see a rock; traversals per "
            "ray %.2f with culling, %.2f without\n", differ, 64 * 48, hits,
            (double)sa.group_traversals / sa.camera_rays,
            (double)sb.group_traversals / sb.camera_rays);
    CHECK(hits > 200);
    CHECK(differ == 0);
    /* The log says so, with what it culls over. */
    char expect[96];
    snprintf(expect, sizeof expect, "spacetime culling over 300 meshes (%d groups)",
             (300 + fleet - 1) / fleet);
    CHECK(strstr(sa.effects_summary, expect) != NULL);
    CHECK(strstr(sb.effects_summary, "spacetime culling") == NULL);
    test_film_free(&a);
    test_film_free(&b);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

REL_TEST(culling, albedo_identical)
{
    check_identical(ts, REL_INTEGRATOR_ALBEDO, 0.0, 1, 1);
}

REL_TEST(culling, path_identical_moving_camera)
{
    check_identical(ts, REL_INTEGRATOR_PATH, 0.6, 1, 1);
}

/* Fleets of five scattered cubes per motion group: the hierarchy holds every mesh, and a group
 * is traced once per ray whichever of its meshes is met first. */
REL_TEST(culling, path_identical_fleets)
{
    check_identical(ts, REL_INTEGRATOR_PATH, 0.3, 5, 1);
}

/* The classical snapshot (light delay off) through the hierarchy of the meshes where it has them,
 * from a moving camera, with fleets of three. */
REL_TEST(culling, classical_identical)
{
    check_identical(ts, REL_INTEGRATOR_PATH, 0.5, 3, 0);
}

/* A field of `count` cubes, each on a world-line of `pieces` inertial pieces (a mesh and
 * instances of it) whose lifetimes tile time at cuts spread over the emission times the camera
 * sees: bending (each piece its own velocity, the place continuous at the cuts) or turning on
 * the spot (every piece at rest, each turned a little further, as a spinning wheel's are). */
static rel_scene_t swarm_of_world_lines(rel_context_t ctx, int count, int pieces, int turning,
                                        int long_thin)
{
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    uint32_t rock, lamp;
    rel_material_desc a = {.name = "rock", .base_color = {0.7f, 0.6f, 0.5f}};
    rel_material_desc l = {.name = "lamp", .emission = {20.0f, 18.0f, 15.0f}};
    rel_scene_add_material(scene, &a, &rock);
    rel_scene_add_material(scene, &l, &lamp);
    uint64_t s = 17;
    for (int i = 0; i < count; i++) {
        double c[3] = {30.0 * (unit(&s) - 0.5), 20.0 * (unit(&s) - 0.5), -8.0 - 30.0 * unit(&s)};
        const double origin[3] = {0.0, 0.0, 0.0};
        rel_mesh_desc m;
        scene_kit_checkered_cube(&m, origin, 0.4 + 0.6 * unit(&s), 1, i == 0 ? lamp : rock,
                                 i == 0 ? lamp : rock);
        m.name = "Rock";
        double t = -45.0 + 10.0 * unit(&s), step = 45.0 / pieces;
        uint32_t first = 0;
        /* Long thin rods lie each at an angle of its own, in the lab's plane z = const. */
        double yaw = long_thin ? 6.283185307179586 * unit(&s) : 0.0;
        double sx = long_thin ? 5.0 : 1.0, sy = long_thin ? 0.25 : 1.0;
        for (int p = 0; p < pieces; p++) {
            double v[3] = {0.0, 0.0, 0.0}, w[16];
            double angle = yaw + (turning ? 0.2 * p : 0.0), co = cos(angle), si = sin(angle);
            double rot[16] = {co * sx, -si * sy, 0,  c[0], si * sx, co * sy, 0, c[1],
                              0,       0,        sy, c[2], 0,       0,       0, 1};
            memcpy(w, rot, sizeof w);
            if (!turning) {
                double n2;
                do {
                    for (int k = 0; k < 3; k++)
                        v[k] = 2.0 * unit(&s) - 1.0;
                    n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                } while (n2 > 1.0 || n2 < 1e-6);
                for (int k = 0; k < 3; k++)
                    v[k] *= 0.8 * unit(&s) / sqrt(n2);
            }
            uint32_t index;
            if (p == 0) {
                memcpy(m.matrix_world, w, sizeof w);
                memcpy(m.velocity, v, sizeof v);
                m.reference_time = t;
                rel_scene_add_mesh(scene, &m, &first);
                index = first;
            } else {
                rel_instance_desc d;
                rel_instance_desc_default(&d);
                d.name = "Rock piece";
                d.mesh = first;
                memcpy(d.matrix_world, w, sizeof w);
                memcpy(d.velocity, v, sizeof v);
                d.reference_time = t;
                rel_scene_add_instance(scene, &d, &index);
            }
            rel_scene_set_mesh_lifetime(scene, index, p == 0 ? -INFINITY : t,
                                        p + 1 == pieces ? INFINITY : t + step);
            for (int k = 0; k < 3; k++)
                c[k] += v[k] * step;
            t += step;
        }
        scene_kit_mesh_free(&m);
    }
    return scene;
}

static void check_world_lines_identical(rel_test_state *ts, int turning, int long_thin,
                                        double camera_speed)
{
    rel_context_t ctx;
    rel_context_create(NULL, NULL, &ctx);
    rel_scene_t scene = swarm_of_world_lines(ctx, 60, 24, turning, long_thin);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.velocity[0] = camera_speed;
    cam.observation_time = 3.0;
    rel_render_desc rd;
    test_render_desc(&rd, 64, 48);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = 4;
    rd.max_bounces = 3;
    rd.film_transparent = 0;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.3f;
    test_film a, b;
    test_film_alloc(&a, 64, 48);
    test_film_alloc(&b, 64, 48);
    rel_render_stats sa, sb;
    rd.spacetime_culling = 1;
    CHECK(rel_render(scene, &cam, &rd, &a.film, &sa) == REL_OK);
    rd.spacetime_culling = 0;
    CHECK(rel_render(scene, &cam, &rd, &b.film, &sb) == REL_OK);
    size_t differ = 0, hits = 0;
    for (size_t i = 0; i < 64 * 48; i++) {
        differ += memcmp(&a.film.rgba[4 * i], &b.film.rgba[4 * i], 4 * sizeof(float)) != 0;
        hits += a.film.depth[i] < 1e9f;
    }
    fprintf(stderr, "culling world-lines (turning %d, long and thin %d): %s; %zu of %d pixels "
            "differ; %zu see a rock; traversals per ray %.2f with culling, %.2f without\n",
            turning, long_thin,
            sa.effects_summary, differ, 64 * 48, hits,
            (double)sa.group_traversals / sa.camera_rays,
            (double)sb.group_traversals / sb.camera_rays);
    CHECK(hits > 100);
    CHECK(differ == 0);
    CHECK(strstr(sa.effects_summary, "spacetime culling over 1440 meshes") != NULL);
    /* Rods bounded by their spheres were tried 10.5 times per camera ray, by their boxes 2.0
     * times (11.0 without culling). */
    if (long_thin)
        CHECK(3 * sa.group_traversals < sb.group_traversals);
    test_film_free(&a);
    test_film_free(&b);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Pieces of bent world-lines (1440 pieces of 60 cubes, each its own group): the hierarchy's
 * lifetimes change no pixel. */
REL_TEST(culling, path_identical_bent_world_lines)
{
    check_world_lines_identical(ts, 0, 0, 0.4);
}

/* Long thin rods (5 x 0.25 x 0.25 times a cube) on bent world-lines, each piece bounded by its
 * box contracted along its velocity, faces lying on the bounds: the pieces a ray passing by
 * tries are few, and no pixel changes. */
REL_TEST(culling, path_identical_long_thin_world_lines)
{
    check_world_lines_identical(ts, 0, 1, 0.5);
}

/* Pieces that all stand where their cube stands, turned further each time: the hierarchy
 * splits them by lifetime, and changes no pixel. */
REL_TEST(culling, path_identical_turning_world_lines)
{
    check_world_lines_identical(ts, 1, 0, 0.0);
}

/* The node test against brute force: for random boxes and rays, every parameter s at which
 * some velocity and centre in the box put a sphere centre on the ray lies in the range found. */
REL_TEST(culling, node_range_is_conservative)
{
    uint64_t s = 11;
    int inside = 0;
    for (int trial = 0; trial < 2000; trial++) {
        rel_st_box b;
        for (int k = 0; k < 3; k++) {
            double c = 20.0 * (unit(&s) - 0.5), w = 3.0 * unit(&s);
            b.a_lo[k] = c - w;
            b.a_hi[k] = c + w;
            double u = 1.2 * (unit(&s) - 0.5), du = 0.3 * unit(&s);
            b.u_lo[k] = u - du;
            b.u_hi[k] = u + du;
        }
        double anchor = -30.0 * unit(&s), t_r = -10.0 * unit(&s);
        double x[3] = {4.0 * (unit(&s) - 0.5), 4.0 * (unit(&s) - 0.5), 4.0 * (unit(&s) - 0.5)};
        double d[3] = {unit(&s) - 0.5, unit(&s) - 0.5, unit(&s) - 0.5};
        double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int k = 0; k < 3; k++)
            d[k] /= n;
        double s_in = 0.0, s_out = -1.0;
        int any = rel_st_box_range(&b, anchor, x, t_r, d, 0.0, 200.0, &s_in, &s_out);
        /* For sampled velocities of the box and parameters s, the centre that would put the
         * group on the ray at s: wherever that centre lies in the box, s must be in range. */
        for (int p = 0; p < 20; p++) {
            double u[3];
            for (int k = 0; k < 3; k++)
                u[k] = b.u_lo[k] + (b.u_hi[k] - b.u_lo[k]) * unit(&s);
            for (double sp = 0.0; sp <= 200.0; sp += 0.05) {
                int in_box = 1;
                for (int k = 0; k < 3; k++) {
                    double c = x[k] + sp * d[k] - u[k] * (t_r - sp - anchor);
                    in_box &= c >= b.a_lo[k] && c <= b.a_hi[k];
                }
                if (in_box) {
                    inside++;
                    CHECK(any && sp >= s_in - 1e-9 && sp <= s_out + 1e-9);
                }
            }
        }
    }
    fprintf(stderr, "culling: %d sampled crossings checked\n", inside);
    CHECK(inside > 50);
}

/* A random ray for the lane tests: some parallel to an axis. */
static void random_ray(uint64_t *s, int trial, double scale, rel_st_ray *ray)
{
    for (int k = 0; k < 3; k++) {
        ray->x[k] = scale * 4.0 * (unit(s) - 0.5);
        ray->d[k] = unit(s) - 0.5;
    }
    if (trial % 7 == 0)
        ray->d[trial % 3] = 0.0;
    double n = sqrt(ray->d[0] * ray->d[0] + ray->d[1] * ray->d[1] + ray->d[2] * ray->d[2]);
    for (int k = 0; k < 3; k++)
        ray->d[k] /= n;
    ray->t_r = -scale * 10.0 * unit(s);
    ray->s_min = unit(s) < 0.5 ? 0.0 : scale * 5.0 * unit(s);
    rel_st_ray_prepare(ray);
}

/* The four-lane node tests of the apparent-sphere hierarchy against the scalar code, lane by
 * lane: the same lanes met and the same ranges to rounding, for the static slab test (with
 * axis-parallel rays) and nodes of single groups' moving boxes (with slopes of zero). */
REL_TEST(culling, wide_lanes_match_scalar)
{
    if (!__builtin_cpu_supports("avx2")) {
        fprintf(stderr, "culling: no AVX2 on this processor; the scalar lanes alone are used\n");
        return;
    }
    uint64_t s = 23;
    int met = 0, missed = 0;
    for (int trial = 0; trial < 20000; trial++) {
        int is_static = trial % 2 == 0;
        rel_st_wide w;
        memset(&w, 0, sizeof w);
        w.lanes = 1 + trial % 4;
        w.leaves = !is_static;
        rel_st_ray ray;
        random_ray(&s, trial, 1.0, &ray);
        for (uint32_t i = 0; i < w.lanes; i++) {
            for (int k = 0; k < 3; k++) {
                double c = 20.0 * (unit(&s) - 0.5), hw = 3.0 * unit(&s);
                w.a_lo[k][i] = c - hw;
                w.a_hi[k][i] = c + hw;
                double u = 1.2 * (unit(&s) - 0.5);
                if (trial % 5 == 1)
                    u = -ray.d[k]; /* u + d = 0 */
                w.u_lo[k][i] = w.u_hi[k][i] = is_static ? 0.0 : u;
            }
            w.t_anchor[i] = is_static ? 0.0 : -30.0 * unit(&s);
        }
        /* Some nodes hold pieces of world-lines: lifetimes, some open at one end. */
        w.mortal = trial % 7 == 4;
        for (uint32_t i = 0; w.mortal && i < w.lanes; i++) {
            double from = ray.t_r - 60.0 * unit(&s), until = from + 40.0 * unit(&s);
            w.live_lo[i] = i % 3 == 1 ? -INFINITY : from;
            w.live_hi[i] = i % 3 == 2 ? INFINITY : until;
        }
        double s_max = unit(&s) < 0.3 ? INFINITY : 100.0 * unit(&s);
        double in_a[4], out_a[4], in_b[4], out_b[4];
        unsigned a = rel_st_wide_test(&w, &ray, s_max, 0, in_a, out_a);
        unsigned b = rel_st_wide_test(&w, &ray, s_max, 1, in_b, out_b);
        CHECK(a == b);
        if (a != b) {
            fprintf(stderr, "trial %d static %d lanes %u: scalar %x simd %x\n", trial, is_static,
                    w.lanes, a, b);
            return;
        }
        for (uint32_t i = 0; i < w.lanes; i++) {
            if (!(a & (1u << i))) {
                missed++;
                continue;
            }
            met++;
            double tol = 1e-12 * (1.0 + fabs(in_a[i]) + fabs(out_a[i]));
            CHECK(fabs(in_a[i] - in_b[i]) <= tol);
            CHECK(out_a[i] == out_b[i] || fabs(out_a[i] - out_b[i]) <= tol);
        }
    }
    fprintf(stderr, "culling: %d lanes met and %d missed, alike in both\n", met, missed);
    CHECK(met > 500 && missed > 1000);
}

/* The eight-lane single-precision tests of the six-dimensional hierarchy against the exact
 * scalar range of the same stored boxes: every lane the exact range meets is met, over a range
 * holding it, and the widening stays small. Moving boxes on both sides of the lever's sign
 * change, nodes of single groups (whose two velocity bounds differ by rounding), slopes d + u
 * of zero and near it, axis-parallel rays, and scenes a thousand times larger. */
REL_TEST(culling, wide8_lanes_hold_exact)
{
    if (!__builtin_cpu_supports("avx2")) {
        fprintf(stderr, "culling: no AVX2 on this processor; the scalar lanes alone are used\n");
        return;
    }
    uint64_t s = 29;
    int met = 0, missed = 0, extra = 0, lost = 0, narrow = 0, loose = 0;
    double widest = 0.0;
    for (int trial = 0; trial < 35000; trial++) {
        double scale = trial % 10 == 3 ? 1000.0 : 1.0;
        int generic = trial % 5 != 1 && trial % 5 != 2;
        rel_st_wide8 w;
        memset(&w, 0, sizeof w);
        w.lanes = 1 + trial % 8;
        w.leaves = trial % 3 == 1;
        rel_st_ray ray;
        random_ray(&s, trial, scale, &ray);
        /* Far from the origin, boxes near the ray with shallow slopes: absolute errors. */
        int far = trial % 10 == 7;
        if (far) {
            for (int k = 0; k < 3; k++)
                ray.x[k] += 3000.0 * (unit(&s) - 0.5);
            ray.t_r -= 2000.0;
        }
        for (uint32_t i = 0; i < w.lanes; i++) {
            for (int k = 0; k < 3; k++) {
                double c = scale * 20.0 * (unit(&s) - 0.5), hw = scale * 3.0 * unit(&s);
                if (far)
                    c += ray.x[k];
                w.a_lo[k][i] = (float)(c - hw);
                w.a_hi[k][i] = (float)(c + hw);
                double u = 1.2 * (unit(&s) - 0.5), du = w.leaves ? 0.0 : 0.3 * unit(&s);
                if (trial % 5 == 1)
                    u = -ray.d[k] + du; /* u_lo + d = 0 */
                else if (trial % 5 == 2)
                    u = -ray.d[k] + du + 0.02 * (unit(&s) - 0.5); /* near the flat limit */
                else if (far)
                    u = -ray.d[k] + du + copysign(0.004 + 0.02 * unit(&s), unit(&s) - 0.5);
                w.u_lo[k][i] = (float)(u - du);
                w.u_hi[k][i] = w.leaves && unit(&s) < 0.5 ? nextafterf(w.u_lo[k][i], 1.0f)
                                                         : (float)(u + du);
            }
            w.t_anchor[i] = (float)(-scale * 30.0 * unit(&s) + (far ? ray.t_r : 0.0));
        }
        /* Some nodes hold pieces of world-lines: lifetimes, some open at one end. */
        w.mortal = trial % 7 == 4;
        for (uint32_t i = 0; w.mortal && i < w.lanes; i++) {
            double from = ray.t_r - scale * 60.0 * unit(&s), until = from + scale * 40.0 * unit(&s);
            w.live_lo[i] = i % 3 == 1 ? -INFINITY : (float)from;
            w.live_hi[i] = i % 3 == 2 ? INFINITY : (float)until;
        }
        double magnitude = 0.0, t_max = 0.0;
        for (uint32_t i = 0; i < w.lanes; i++) {
            for (int k = 0; k < 3; k++)
                magnitude = fmax(magnitude, fmax(fabs(w.a_lo[k][i]), fabs(w.a_hi[k][i])));
            t_max = fmax(t_max, fabs(w.t_anchor[i]));
        }
        double s_max = unit(&s) < 0.3 ? INFINITY : scale * 100.0 * unit(&s);
        double in_a[8], out_a[8], in_b[8], out_b[8];
        unsigned a = rel_st_wide8_test(&w, &ray, s_max, magnitude + t_max, 0, in_a, out_a);
        unsigned b = rel_st_wide8_test(&w, &ray, s_max, magnitude + t_max, 1, in_b, out_b);
        for (uint32_t i = 0; i < w.lanes; i++) {
            int ea = (a >> i) & 1, eb = (b >> i) & 1;
            if (!ea) {
                missed++;
                /* Slopes at the flat limit drop their constraints: not counted as loose. */
                extra += eb && generic;
                continue;
            }
            met++;
            if (!eb) {
                lost++;
                continue;
            }
            narrow += !(in_b[i] <= in_a[i] && out_b[i] >= out_a[i]);
            double width = fmax(in_a[i] - in_b[i], out_b[i] - out_a[i]);
            /* Relative to the magnitudes the single-precision values carry. */
            double size = magnitude + t_max + fabs(ray.t_r) + fabs(in_a[i]);
            /* Beyond rounding where a slope under the flat limit lost its constraint. */
            if (generic && !(width <= 2e-3 * size))
                loose++;
            else if (generic)
                widest = fmax(widest, width / size);
        }
    }
    fprintf(stderr, "culling: eight lanes: %d met exactly (%d lost, %d narrower), %d missed (%d "
            "of them met in single precision); %d widened beyond 2e-3 of the magnitudes, the others "
            "by %.2e at most\n", met, lost, narrow, missed, extra, loose, widest);
    CHECK(met > 10000 && missed > 10000);
    CHECK(lost == 0);
    CHECK(narrow == 0);
    /* Still a culling test: few lanes accepted that the exact range rejects. */
    CHECK(extra < missed / 50);
    CHECK(loose < met / 200);
}

/* What the direction grid's leaf callback saw. */
typedef struct grid_visits {
    double *s_in, *s_out; /* per group; s_in NaN when not visited */
} grid_visits;

static double record_visit(void *user, uint32_t group, double s_in, double s_out)
{
    grid_visits *v = user;
    v->s_in[group] = s_in;
    v->s_out[group] = s_out;
    return INFINITY;
}

/* The direction grid against brute force: for rays from the origin, every group whose apparent
 * sphere and moving box the ray meets is visited, over a range holding the exact one. Half the
 * rays graze a sphere just inside its edge; a few groups sit close to or around the origin. */
REL_TEST(culling, seen_grid_is_conservative)
{
    enum { GROUPS = 1500, RAYS = 40000 };
    uint64_t s = 41;
    rel_seen_item *groups = malloc(GROUPS * sizeof *groups);
    rel_seen_item *truth = malloc(GROUPS * sizeof *truth);
    double *s_in = malloc(GROUPS * sizeof *s_in), *s_out = malloc(GROUPS * sizeof *s_out);
    for (uint32_t i = 0; i < GROUPS; i++) {
        rel_seen_item *g = &groups[i];
        double dir[3], n2;
        do {
            for (int k = 0; k < 3; k++)
                dir[k] = 2.0 * unit(&s) - 1.0;
            n2 = dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2];
        } while (n2 > 1.0 || n2 < 1e-6);
        /* Mostly in one half of the sky, as in front of a camera, some close by. */
        if (i % 3)
            dir[2] = -fabs(dir[2]);
        double dist = i < 4 ? 0.5 + 2.0 * unit(&s) : 5.0 + 95.0 * unit(&s);
        g->r = i == 0 ? 3.0 : 0.2 + 2.8 * unit(&s);
        for (int k = 0; k < 3; k++)
            g->p[k] = dir[k] / sqrt(n2) * dist;
        g->near = dist - g->r;
        /* A moving box about the sphere, cutting it on some axes. */
        g->t_anchor = -dist;
        for (int k = 0; k < 3; k++) {
            double u = 0.9 * (unit(&s) - 0.5), half = g->r * (0.6 + 0.6 * unit(&s));
            double c = g->p[k] - u * g->t_anchor;
            g->box.a_lo[k] = c + u * g->t_anchor - half;
            g->box.a_hi[k] = c + u * g->t_anchor + half;
            g->box.u_lo[k] = g->box.u_hi[k] = u;
        }
        g->group = i;
        /* Every fifth a piece of a world-line: alive around the time it is seen (open at one
         * end for some), or (one in ten) long after, never seen from the origin. */
        g->mortal = i % 5 == 2;
        g->live_lo = -INFINITY;
        g->live_hi = INFINITY;
        if (g->mortal) {
            double when = i % 10 == 2 ? -dist + 2.0 * g->r * (unit(&s) - 0.5) : 50.0;
            if (i % 15 != 7)
                g->live_lo = when - g->r * unit(&s);
            if (i % 15 != 12)
                g->live_hi = when + g->r * unit(&s);
        }
    }
    memcpy(truth, groups, GROUPS * sizeof *truth);
    rel_seen_grid grid;
    CHECK(rel_seen_grid_build(&grid, groups, GROUPS) == REL_OK);
    CHECK(grid.n >= 16);
    if (grid.n == 0) {
        rel_seen_grid_release(&grid);
        free(truth);
        free(s_in);
        free(s_out);
        return;
    }
    int served = 0, expected = 0, visited = 0, missing = 0, narrow = 0;
    for (int r = 0; r < RAYS; r++) {
        rel_st_ray ray = {.t_r = 0.0, .s_min = 0.0};
        if (r % 2) {
            /* Just inside the edge of a sphere seen from the origin. */
            const rel_seen_item *g = &truth[4 + r / 2 % (GROUPS - 4)];
            double dist = g->near + g->r, axis[3], side[3], n2;
            for (int k = 0; k < 3; k++)
                axis[k] = g->p[k] / dist;
            do {
                for (int k = 0; k < 3; k++)
                    side[k] = 2.0 * unit(&s) - 1.0;
                double along = side[0] * axis[0] + side[1] * axis[1] + side[2] * axis[2];
                for (int k = 0; k < 3; k++)
                    side[k] -= along * axis[k];
                n2 = side[0] * side[0] + side[1] * side[1] + side[2] * side[2];
            } while (n2 < 1e-6);
            double theta = asin(g->r / dist) * (1.0 - 1e-7);
            for (int k = 0; k < 3; k++)
                ray.d[k] = cos(theta) * axis[k] + sin(theta) * side[k] / sqrt(n2);
        } else {
            double n2;
            do {
                for (int k = 0; k < 3; k++)
                    ray.d[k] = 2.0 * unit(&s) - 1.0;
                n2 = ray.d[0] * ray.d[0] + ray.d[1] * ray.d[1] + ray.d[2] * ray.d[2];
            } while (n2 > 1.0 || n2 < 1e-6);
            for (int k = 0; k < 3; k++)
                ray.d[k] /= sqrt(n2);
        }
        rel_st_ray_prepare(&ray);
        for (uint32_t i = 0; i < GROUPS; i++)
            s_in[i] = NAN;
        grid_visits v = {s_in, s_out};
        if (!rel_seen_grid_trace(&grid, &ray, INFINITY, record_visit, &v))
            continue;
        served++;
        for (uint32_t i = 0; i < GROUPS; i++) {
            visited += !isnan(s_in[i]);
            /* The exact range: sphere, then box (in long double for the sphere). */
            const rel_seen_item *g = &truth[i];
            long double b = 0.0L, q2 = 0.0L;
            for (int k = 0; k < 3; k++)
                b += (long double)g->p[k] * ray.d[k];
            for (int k = 0; k < 3; k++) {
                long double q = g->p[k] - b * ray.d[k];
                q2 += q * q;
            }
            long double disc = (long double)g->r * g->r - q2;
            if (disc < 0.0L)
                continue;
            double lo = (double)(b - sqrtl(disc)), hi = (double)(b + sqrtl(disc));
            lo = lo > 0.0 ? lo : 0.0;
            if (g->mortal) {
                lo = fmax(lo, ray.t_r - g->live_hi);
                hi = fmin(hi, ray.t_r - g->live_lo);
            }
            double in, out;
            if (!(lo <= hi) ||
                !rel_st_box_range(&g->box, g->t_anchor, ray.x, ray.t_r, ray.d, lo, hi, &in, &out))
                continue;
            expected++;
            double tol = 1e-9 * (1.0 + fabs(in) + fabs(out));
            if (isnan(s_in[i])) {
                missing++;
                continue;
            }
            narrow += !(s_in[i] <= in + tol && s_out[i] >= out - tol);
        }
    }
    fprintf(stderr, "seen grid: %d x %d cells per face, %u groups everywhere; %d of %d rays "
            "served; %d ranges expected, %d missing, %d too narrow; %.2f groups visited per ray\n",
            grid.n, grid.n, grid.everywhere_count, served, RAYS, expected, missing, narrow,
            (double)visited / (served ? served : 1));
    CHECK(served > RAYS * 9 / 10);
    CHECK(expected > RAYS / 2);
    CHECK(missing == 0);
    CHECK(narrow == 0);
    /* It culls: far fewer groups than all are tried. */
    CHECK(visited < served * 20);
    rel_seen_grid_release(&grid);
    free(truth);
    free(s_in);
    free(s_out);
}

/* The ranges a traversal visited, per group (the union over its meshes). */
typedef struct visit_log {
    double *s_in, *s_out; /* NaN s_in: not visited */
    int visits;
} visit_log;

static double log_visit(void *user, uint32_t group, double s_in, double s_out)
{
    visit_log *v = user;
    if (isnan(v->s_in[group]) || s_in < v->s_in[group])
        v->s_in[group] = s_in;
    if (isnan(v->s_out[group]) || s_out > v->s_out[group])
        v->s_out[group] = s_out;
    v->visits++;
    return INFINITY;
}

/* The scalar traversal (processors without AVX2) against the vector one on the hierarchies of a
 * real scene: with no hit to stop them, both visit every mesh their node tests let through. The
 * scalar ranges are exact for the stored boxes, so every group it visits the vector traversal
 * visits too, over a range holding the scalar one (to rounding, in the double-precision lanes of
 * the apparent spheres), and the vector one visits few more. Rays of both hierarchies, some from
 * the observation event. */
REL_TEST(culling, scalar_traversal_agrees)
{
    if (!__builtin_cpu_supports("avx2")) {
        fprintf(stderr, "culling: no AVX2 on this processor; the scalar traversal alone is used\n");
        return;
    }
    rel_context_t ctx;
    rel_context_create(NULL, NULL, &ctx);
    rel_scene_t scene = swarm(ctx, 400, 2, 0.9);
    CHECK(rel_accel_prepare(scene) == REL_OK);
    rel_event origin = {{0.3, -0.2, 0.5}, 3.0};
    rel_spacetime st;
    CHECK(rel_spacetime_build(&st, scene, origin, 0) == REL_OK);
    uint32_t n = scene->accel->group_count;
    double *buf = malloc(4 * n * sizeof *buf);
    visit_log a = {buf, buf + n, 0}, b = {buf + 2 * n, buf + 3 * n, 0};
    uint64_t s = 77;
    int missing = 0, narrower = 0, visits_a = 0, visits_b = 0, rays = 0;
    for (int r = 0; r < 4000; r++) {
        int seen = r % 2;
        rel_st_ray ray;
        random_ray(&s, r, 1.0, &ray);
        if (seen && r % 4 == 1)
            ray.x[0] = ray.x[1] = ray.x[2] = 0.0; /* from the observer: the grid serves */
        ray.t_r = seen ? 0.0 : -20.0 * unit(&s);
        ray.s_min = 0.0;
        for (uint32_t i = 0; i < 4 * n; i++)
            buf[i] = NAN;
        a.visits = b.visits = 0;
        st.simd = 0;
        CHECK(rel_spacetime_trace(&st, seen, &ray, INFINITY, log_visit, &a) == 0);
        st.simd = 1;
        CHECK(rel_spacetime_trace(&st, seen, &ray, INFINITY, log_visit, &b) == 0);
        rays++;
        for (uint32_t g = 0; g < n; g++) {
            if (isnan(a.s_in[g]))
                continue;
            visits_a++;
            if (isnan(b.s_in[g])) {
                missing++;
                continue;
            }
            /* The apparent-sphere lanes are double precision in both: equal to rounding. */
            double tol = seen ? 1e-12 * (1.0 + fabs(a.s_in[g]) + fabs(a.s_out[g])) : 0.0;
            narrower += !(b.s_in[g] <= a.s_in[g] + tol && b.s_out[g] >= a.s_out[g] - tol);
        }
        for (uint32_t g = 0; g < n; g++)
            visits_b += !isnan(b.s_in[g]);
    }
    fprintf(stderr, "culling: %d rays through %u groups: scalar traversal %.2f groups per ray, "
            "vector %.2f; %d missing from the vector one, %d over a narrower range\n", rays, n,
            (double)visits_a / rays, (double)visits_b / rays, missing, narrower);
    /* Enough visits to compare (0.24 groups per ray, since the boxes hold the cubes' own
     * extents rather than their spheres). */
    CHECK(visits_a > rays / 8);
    /* And they cull: nodes of single meshes in the apparent-sphere hierarchy test the meshes'
     * moving boxes (with the spheres there instead, 1.37 groups per ray). */
    CHECK(visits_a < rays);
    CHECK(missing == 0);
    CHECK(narrower == 0);
    CHECK(visits_b <= visits_a + visits_a / 5);
    free(buf);
    rel_spacetime_release(&st);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}
