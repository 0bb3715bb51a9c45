/* Hard cases stay numerically stable: extreme speeds along and across the view, Doppler factors
 * from 1e-6 to 1e6, watertight fast meshes, the first bounce off a surface at 0.99c, and
 * degenerate input. Every render is checked finite and against a closed form or a reference.
 * The figures are described in docs/stability.md. */
#include "test.h"
#include "render_util.h"
#include "scene_kit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double speeds[] = {0.0, 1e-15, 1e-8, 0.5, 0.99, 0.999999, 1.0 - 1e-9};
enum { SPEEDS = sizeof speeds / sizeof speeds[0] };

/* Compares a rendered sphere's coverage with the Penrose-Terrell circle: returns the number of
 * pixels more than `margin` pixels inside the circle that miss (cracks) plus those more than
 * `margin` outside that hit; *inside receives the pixels well inside. */
static int outline_mismatch(const test_film *f, const sphere_case *c, double r, double t0,
                            double tan_half, double margin, int *inside)
{
    double centre[3], radius, pixel = 2.0 * tan_half / f->width;
    predicted_outline(c, r, t0, centre, &radius);
    int bad = 0;
    *inside = 0;
    for (uint32_t y = 0; y < f->height; y++)
        for (uint32_t x = 0; x < f->width; x++) {
            double d[3];
            test_pixel_dir(x, y, f->width, f->height, tan_half, d);
            double cosang = d[0] * centre[0] + d[1] * centre[1] + d[2] * centre[2];
            double ang = acos(fmax(-1.0, fmin(1.0, cosang)));
            float alpha = f->film.rgba[4 * ((size_t)y * f->width + x) + 3];
            /* Aberration magnifies the tessellation's inset; scale the margin with the circle. */
            double m = margin * pixel + 2e-3 * radius;
            if (ang < radius - m) {
                (*inside)++;
                bad += alpha != 1.0f;
            } else if (ang > radius + m) {
                bad += alpha != 0.0f;
            }
        }
    return bad;
}

/* A sphere moving at each hard speed, along the line of sight (towards and away) and obliquely
 * away: the image is finite, the outline is the closed-form circle, and no pixel inside it misses
 * (the 512 x 256 mesh is watertight at every speed). An approaching sphere shrinks on the sky by
 * up to sqrt((1 - beta) / (1 + beta)) = 2e-5: the camera zooms onto its predicted circle. */
REL_TEST(stability, sphere_at_every_speed)
{
    const double dirs[3][3] = {{0, 0, 1}, {0, 0, -1}, {0.6, 0.48, -0.64}};
    const uint32_t w = 200, h = 200;
    const double r = 2.0;
    test_film f;
    CHECK(test_film_alloc(&f, w, h) == 0);
    int worst = 0;
    for (int di = 0; di < 3; di++)
        for (int si = 0; si < SPEEDS; si++) {
            sphere_case c = {{0, 0, -8}, {0, 0, 0}};
            for (int k = 0; k < 3; k++)
                c.velocity[k] = speeds[si] * dirs[di][k];
            /* Observed at t0 = 2: the approaching sphere (at nearly c) is then still 6 units
             * off, so the camera is outside it. */
            double t0 = 2.0, centre[3], radius;
            predicted_outline(&c, r, t0, centre, &radius);
            if (di == 0 && speeds[si] > 0.9999999) {
                /* Approaching at 1 - 1e-9 c the sphere subtends about 3e-10 rad, below what
                 * the reference (and any test image) resolves: finite, and at most a dot. */
                CHECK(render_sphere(&c, r, 512, t0, 0.8, &f, NULL) == REL_OK);
                CHECK(test_film_finite(&f));
                int covered = 0;
                for (uint32_t i = 0; i < w * h; i++)
                    covered += f.film.rgba[4 * i + 3] > 0.0f;
                CHECK(covered <= 4);
                continue;
            }
            double tan_half = fmin(0.8, 2.5 * tan(radius));
            CHECK(render_sphere(&c, r, 512, t0, tan_half, &f, NULL) == REL_OK);
            CHECK(test_film_finite(&f));
            int inside;
            int bad = outline_mismatch(&f, &c, r, t0, tan_half, 1.0, &inside);
            worst = bad > worst ? bad : worst;
            fprintf(stderr, "speed %.12g direction %d: %d pixels inside the circle, %d "
                    "disagree\n", speeds[si], di, inside, bad);
            CHECK(bad == 0);
            CHECK(inside > 100); /* the sphere is in view: the comparison is not empty */
        }
    fprintf(stderr, "sphere at every speed: worst %d disagreeing pixels\n", worst);
    test_film_free(&f);
}

/* A wall 40 units wide receding from or approaching an orthographic camera along the view axis
 * at gamma = 5e5: every ray meets it with Doppler factor 1e-6 or 1e6 (1 / (gamma (1 -+ beta))).
 * The Doppler pass equals the closed form and the colour stays finite with spectral Doppler and
 * the searchlight effect (D^5 = 1e30). */
REL_TEST(stability, doppler_one_millionth_to_one_million)
{
    const double beta = 1.0 - 2e-12;
    for (int towards = 0; towards < 2; towards++) {
        rel_context_t ctx;
        rel_scene_t scene;
        rel_context_create(NULL, NULL, &ctx);
        rel_scene_create(ctx, &scene);
        uint32_t mat;
        rel_material_desc md = {.name = "glow", .base_color = {0.5f, 0.5f, 0.5f},
                                .emission = {1.0f, 1.0f, 1.0f}};
        rel_scene_add_material(scene, &md, &mat);
        CHECK(test_add_wall(scene, "Wall", mat, -5.0, towards ? beta : -beta) == REL_OK);
        rel_camera_desc cam;
        test_ortho_camera(&cam);
        rel_render_desc rd;
        test_render_desc(&rd, 16, 16);
        rd.integrator = REL_INTEGRATOR_PATH;
        rd.max_bounces = 1;
        rd.samples = 2;
        rd.doppler = REL_DOPPLER_SPECTRAL;
        rd.searchlight = 1;
        test_film f;
        test_film_alloc(&f, 16, 16);
        CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
        CHECK(test_film_finite(&f));
        /* D = sqrt((1 + beta) / (1 - beta)) towards, its inverse away, for the velocity as the
         * double it is (1 - beta is exact in double: Sterbenz). */
        double d = sqrt((1.0 + beta) / (1.0 - beta));
        double expect = towards ? d : 1.0 / d, worst = 0.0;
        for (int i = 0; i < 16 * 16; i++)
            worst = fmax(worst, fabs(f.film.doppler[i] / expect - 1.0));
        fprintf(stderr, "D = %.6g: Doppler pass worst relative error %.2e, colour (%g %g %g)\n",
                expect, worst, f.film.rgba[0], f.film.rgba[1], f.film.rgba[2]);
        CHECK(worst < 1e-6);
        if (!towards)
            for (int c = 0; c < 3; c++)
                CHECK(f.film.rgba[c] == 0.0f); /* all light shifted far beyond the infrared */
        test_film_free(&f);
        rel_scene_destroy(scene);
        rel_context_destroy(ctx);
    }
}

/* The first bounce off a surface moving at 0.99c (gamma 7.1): a closed emitting, reflecting
 * enclosure sweeps past a camera at rest inside it. In the enclosure's frame every path gathers
 * E (1 - a^(N+2)) / (1 - a) (max_bounces N: direct light and N indirect bounces); with Doppler off radiance crosses frames unchanged, so every pixel
 * sees exactly that, although every camera ray and every hit is boosted. A self-intersection
 * offset chosen in the wrong frame would make bounces hit their own triangle: darker pixels. */
REL_TEST(stability, first_bounce_at_099c)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_context_create(NULL, NULL, &ctx);
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    const float a = 0.6f;
    rel_material_desc md = {.name = "wall", .base_color = {a, a, a},
                            .emission = {1.0f, 1.0f, 1.0f}};
    rel_scene_add_material(scene, &md, &mat);
    const double c[3] = {0.0, 0.0, 0.0};
    rel_mesh_desc m;
    scene_kit_uv_sphere(&m, c, 50.0, 96, mat);
    free((void *)m.corner_normals);
    m.corner_normals = NULL;
    m.name = "Enclosure";
    m.velocity[0] = 0.99;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, 1.0);
    cam.observation_time = 0.0;
    rel_render_desc rd;
    test_render_desc(&rd, 48, 36);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = 16;
    rd.max_bounces = 4;
    test_film f;
    test_film_alloc(&f, 48, 36);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    CHECK(test_film_finite(&f));
    double mean[3], expect = (1.0 - pow(a, 6.0)) / (1.0 - a);
    test_film_mean(&f, mean);
    fprintf(stderr, "first bounce at 0.99c: mean %.4f, closed form %.4f\n", mean[0], expect);
    CHECK_REL(mean[0], expect, 0.01);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Degenerate input renders what the sensible part of it shows: zero-area triangles change
 * nothing, an empty mesh is refused by name without harming the scene, a scene without lights is
 * exactly black, and a scene behind the camera leaves every pixel empty. */
REL_TEST(stability, degenerate_input)
{
    rel_context_t ctx;
    rel_context_create(NULL, NULL, &ctx);
    test_film ref, got;
    test_film_alloc(&ref, 32, 24);
    test_film_alloc(&got, 32, 24);
    for (int variant = 0; variant < 2; variant++) {
        rel_scene_t scene;
        rel_scene_create(ctx, &scene);
        uint32_t mat;
        rel_material_desc md = {.name = "paint", .base_color = {0.7f, 0.5f, 0.3f}};
        rel_scene_add_material(scene, &md, &mat);
        const double centre[3] = {0.0, 0.0, -6.0};
        rel_mesh_desc m;
        scene_kit_checkered_cube(&m, centre, 1.5, 2, mat, mat);
        m.name = "Block";
        m.velocity[0] = 0.7;
        CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
        scene_kit_mesh_free(&m);
        if (variant == 1) {
            /* Zero-area triangles (repeated and collinear vertices) in a mesh of their own, and
             * an empty mesh, both moving. */
            const float pos[9] = {0, 0, -5, 1, 1, -5, 2, 2, -5};
            const uint32_t idx[9] = {0, 0, 0, 0, 1, 2, 1, 1, 2};
            rel_mesh_desc z;
            rel_mesh_desc_default(&z);
            z.name = "Flat";
            z.positions = pos;
            z.vertex_count = 3;
            z.indices = idx;
            z.triangle_count = 3;
            z.material_index = mat;
            z.velocity[1] = 0.9;
            CHECK(rel_scene_add_mesh(scene, &z, NULL) == REL_OK);
            /* An empty mesh is refused with its name (the add-on skips empty objects), and
             * the scene is unchanged by the refusal. */
            rel_mesh_desc e;
            rel_mesh_desc_default(&e);
            e.name = "Nothing";
            e.velocity[2] = -0.5;
            e.material_index = mat;
            CHECK(rel_scene_add_mesh(scene, &e, NULL) == REL_ERROR_EMPTY_MESH);
        }
        rel_camera_desc cam;
        test_camera_desc(&cam, 0.8);
        cam.observation_time = 3.0;
        rel_render_desc rd;
        test_render_desc(&rd, 32, 24);
        rd.integrator = REL_INTEGRATOR_PATH;
        rd.samples = 4;
        rd.background[0] = rd.background[1] = rd.background[2] = 0.0f; /* no light at all */
        test_film *f = variant ? &got : &ref;
        CHECK(rel_render(scene, &cam, &rd, &f->film, NULL) == REL_OK);
        CHECK(test_film_finite(f));
        rel_scene_destroy(scene);
    }
    int covered = 0, black = 1;
    for (int i = 0; i < 32 * 24; i++) {
        covered += ref.film.rgba[4 * i + 3] == 1.0f;
        for (int c = 0; c < 3; c++)
            black &= ref.film.rgba[4 * i + c] == 0.0f;
    }
    CHECK(covered > 50);
    CHECK(black); /* no emitter, black sky: exactly black, not NaN */
    CHECK(memcmp(ref.film.rgba, got.film.rgba, 32 * 24 * 4 * sizeof(float)) == 0);
    CHECK(memcmp(ref.film.depth, got.film.depth, 32 * 24 * sizeof(float)) == 0);

    /* Everything behind the camera: no pixel is covered. */
    rel_scene_t scene;
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    rel_material_desc md = {.name = "paint", .base_color = {0.7f, 0.5f, 0.3f}};
    rel_scene_add_material(scene, &md, &mat);
    const double behind[3] = {0.0, 0.0, 6.0};
    rel_mesh_desc m;
    scene_kit_checkered_cube(&m, behind, 1.5, 2, mat, mat);
    m.name = "Behind";
    m.velocity[2] = 0.3; /* moving away, behind */
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    cam.observation_time = 3.0;
    rel_render_desc rd;
    test_render_desc(&rd, 32, 24);
    CHECK(rel_render(scene, &cam, &rd, &ref.film, NULL) == REL_OK);
    CHECK(test_film_finite(&ref));
    int any = 0;
    for (int i = 0; i < 32 * 24; i++)
        any |= ref.film.rgba[4 * i + 3] != 0.0f;
    CHECK(!any);
    rel_scene_destroy(scene);
    test_film_free(&ref);
    test_film_free(&got);
    rel_context_destroy(ctx);
}
