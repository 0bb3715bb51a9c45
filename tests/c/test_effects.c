/* Scene analysis: the render simulates what the scene calls for, says so, and the cheaper
 * pipeline gives the image the full one gives. */
#include "test.h"
#include "render_util.h"
#include "scene_kit.h"

#include <math.h>
#include <string.h>

/* Two cubes (one emitting) moving at `v`, seen by a camera moving at `cam_v`. */
static rel_result render_two(const double v[3], const double cam_v[3], rel_render_desc *rd,
                             test_film *f, rel_render_stats *st)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t paint, glow;
    rel_material_desc a = {.name = "paint", .base_color = {0.8f, 0.3f, 0.2f}};
    rel_material_desc b = {.name = "glow", .emission = {4.0f, 4.0f, 3.0f}};
    rel_scene_add_material(scene, &a, &paint);
    rel_scene_add_material(scene, &b, &glow);
    const double c1[3] = {-1.5, 0.0, -6.0}, c2[3] = {1.5, 0.5, -7.0};
    rel_mesh_desc m;
    scene_kit_checkered_cube(&m, c1, 1.0, 2, paint, paint);
    memcpy(m.velocity, v, sizeof m.velocity);
    m.name = "Block";
    rel_scene_add_mesh(scene, &m, NULL);
    scene_kit_mesh_free(&m);
    scene_kit_checkered_cube(&m, c2, 0.7, 1, glow, glow);
    memcpy(m.velocity, v, sizeof m.velocity);
    m.name = "Lamp";
    rel_scene_add_mesh(scene, &m, NULL);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.7);
    memcpy(cam.velocity, cam_v, sizeof cam.velocity);
    cam.observation_time = 2.0;
    r = rel_render(scene, &cam, rd, &f->film, st);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

static void path_desc(rel_render_desc *rd, uint32_t w, uint32_t h)
{
    test_render_desc(rd, w, h);
    rd->integrator = REL_INTEGRATOR_PATH;
    rd->samples = 4;
    rd->max_bounces = 3;
    rd->background[0] = rd->background[1] = rd->background[2] = 0.0f;
}

/* Nothing moves: light delay costs nothing (the classical tracer renders the same image) and the
 * Emission Time pass still says when the light left: t0 - distance. */
REL_TEST(effects, nothing_moves)
{
    const double zero[3] = {0, 0, 0};
    rel_render_desc rd;
    path_desc(&rd, 40, 30);
    test_film a, b;
    test_film_alloc(&a, 40, 30);
    test_film_alloc(&b, 40, 30);
    rel_render_stats sa, sb;
    CHECK(render_two(zero, zero, &rd, &a, &sa) == REL_OK);
    rd.light_delay = 0;
    CHECK(render_two(zero, zero, &rd, &b, &sb) == REL_OK);
    fprintf(stderr, "effects: %s | %s\n", sa.effects_summary, sb.effects_summary);
    CHECK(sa.effects == REL_EFFECT_LIGHT_DELAY);
    CHECK(sb.effects == 0);
    CHECK(strstr(sa.effects_summary, "nothing moves") != NULL);
    CHECK(memcmp(a.film.rgba, b.film.rgba, 40 * 30 * 4 * sizeof(float)) == 0);
    size_t hits = 0;
    for (uint32_t y = 0; y < 30; y++)
        for (uint32_t x = 0; x < 40; x++) {
            size_t i = (size_t)y * 40 + x;
            if (!(a.film.depth[i] < 1e9f))
                continue;
            hits++;
            /* The ray parameter is depth / cos(angle to the view axis). */
            double d[3];
            test_pixel_dir(x, y, 40, 30, 0.7, d);
            double s = a.film.depth[i] / -d[2];
            CHECK_NEAR(a.film.emission_time[i], 2.0 - s, 1e-4 * (1.0 + s));
        }
    CHECK(hits > 100);
    test_film_free(&a);
    test_film_free(&b);
}

/* Everything moving together at 0.6c (camera included) under a black sky: no Doppler shift can
 * occur, so spectral Doppler and the searchlight effect fall back to RGB transport, exactly the
 * image with Doppler off. With a lit sky (at rest in the lab) the shift is real and kept. */
REL_TEST(effects, comoving_scene_needs_no_doppler)
{
    const double v[3] = {0.36, 0.0, -0.48};
    rel_render_desc rd;
    path_desc(&rd, 40, 30);
    test_film a, b;
    test_film_alloc(&a, 40, 30);
    test_film_alloc(&b, 40, 30);
    rel_render_stats sa, sb;
    rd.doppler = REL_DOPPLER_SPECTRAL;
    rd.searchlight = 1;
    CHECK(render_two(v, v, &rd, &a, &sa) == REL_OK);
    rd.doppler = REL_DOPPLER_OFF;
    rd.searchlight = 0;
    CHECK(render_two(v, v, &rd, &b, &sb) == REL_OK);
    fprintf(stderr, "effects: %s\n", sa.effects_summary);
    CHECK(sa.effects == REL_EFFECT_LIGHT_DELAY);
    CHECK(strstr(sa.effects_summary, "RGB transport") != NULL);
    CHECK(memcmp(a.film.rgba, b.film.rgba, 40 * 30 * 4 * sizeof(float)) == 0);
    rd.doppler = REL_DOPPLER_SPECTRAL;
    rd.searchlight = 1;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.2f;
    CHECK(render_two(v, v, &rd, &a, &sa) == REL_OK);
    fprintf(stderr, "effects with a lit sky: %s\n", sa.effects_summary);
    CHECK(sa.effects == (REL_EFFECT_LIGHT_DELAY | REL_EFFECT_ABERRATION |
                         REL_EFFECT_DOPPLER_SPECTRAL | REL_EFFECT_SEARCHLIGHT));
    test_film_free(&a);
    test_film_free(&b);
}

/* Objects moving relative to the camera: every requested effect is simulated. */
REL_TEST(effects, relative_motion_simulates_all)
{
    const double v[3] = {0.5, 0.0, 0.0}, zero[3] = {0, 0, 0};
    rel_render_desc rd;
    path_desc(&rd, 16, 12);
    rd.doppler = REL_DOPPLER_RGB_HUE;
    rd.searchlight = 1;
    test_film a;
    test_film_alloc(&a, 16, 12);
    rel_render_stats st;
    CHECK(render_two(v, zero, &rd, &a, &st) == REL_OK);
    CHECK(st.effects == (REL_EFFECT_LIGHT_DELAY | REL_EFFECT_ABERRATION |
                         REL_EFFECT_DOPPLER_HUE | REL_EFFECT_SEARCHLIGHT));
    CHECK(strstr(st.effects_summary, "aberration") != NULL);
    test_film_free(&a);
}
