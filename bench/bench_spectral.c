/* Colour transport cost: the same moving scene path traced with RGB transport, the seed's hue
 * shift and spectral transport (1, 4 and 8 hero wavelengths), at equal samples. The scene: a
 * room of coloured blocks, a lamp moving at 0.4c, a block moving at 0.6c, and a camera moving at
 * 0.3c. Prints Markdown. Usage: bench_spectral [repeats] */
#include "relativistic.h"
#include "scene_kit.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { WIDTH = 320, HEIGHT = 240, SAMPLES = 16, BOUNCES = 4 };

static void print_error(void *user, rel_result code, const char *message)
{
    (void)user;
    fprintf(stderr, "relativistic: %s (%s)\n", message, rel_result_string(code));
}

static rel_scene_t build_scene(rel_context_t ctx)
{
    static const struct {
        double centre[3], half, velocity[3];
        float albedo[3], emission[3];
    } blocks[] = {
        {{0, -3.5, -8}, 3.0, {0, 0, 0}, {0.75f, 0.75f, 0.75f}, {0, 0, 0}},
        {{-3.2, 0, -8}, 1.0, {0.0, 0.0, 0.6}, {0.8f, 0.12f, 0.1f}, {0, 0, 0}},
        {{3.2, 0, -8}, 1.0, {0, 0, 0}, {0.1f, 0.65f, 0.15f}, {0, 0, 0}},
        {{0, 0.2, -9}, 0.8, {0, 0, 0}, {0.15f, 0.25f, 0.8f}, {0, 0, 0}},
        {{0, 4.0, -8}, 0.9, {0.4, 0.0, 0.0}, {0, 0, 0}, {9.0f, 8.0f, 7.0f}},
        {{0, 0, -20}, 10.0, {0, 0, 0}, {0.7f, 0.6f, 0.4f}, {0, 0, 0}},
    };
    rel_scene_t scene;
    if (rel_scene_create(ctx, &scene) != REL_OK)
        return NULL;
    for (size_t i = 0; i < sizeof blocks / sizeof blocks[0]; i++) {
        uint32_t mat;
        rel_material_desc md = {.name = "paint"};
        memcpy(md.base_color, blocks[i].albedo, sizeof md.base_color);
        memcpy(md.emission, blocks[i].emission, sizeof md.emission);
        rel_mesh_desc m;
        if (rel_scene_add_material(scene, &md, &mat) != REL_OK ||
            scene_kit_checkered_cube(&m, blocks[i].centre, blocks[i].half, 4, mat, mat)) {
            rel_scene_destroy(scene);
            return NULL;
        }
        m.name = "Block";
        memcpy(m.velocity, blocks[i].velocity, sizeof m.velocity);
        rel_result r = rel_scene_add_mesh(scene, &m, NULL);
        scene_kit_mesh_free(&m);
        if (r != REL_OK) {
            rel_scene_destroy(scene);
            return NULL;
        }
    }
    return scene;
}

int main(int argc, char **argv)
{
    int repeats = argc > 1 ? atoi(argv[1]) : 3;
    rel_context_t ctx;
    if (rel_context_create(print_error, NULL, &ctx) != REL_OK)
        return 1;
    rel_scene_t scene = build_scene(ctx);
    if (!scene)
        return 1;
    float *rgba = malloc(sizeof(float) * 4 * WIDTH * HEIGHT);
    if (!rgba)
        return 1;
    rel_film film = {.rgba = rgba};
    rel_camera_desc cam;
    rel_camera_desc_default(&cam);
    cam.sensor_fit = REL_SENSOR_FIT_HORIZONTAL;
    cam.focal_length = 18.0 / 0.8;
    cam.velocity[0] = 0.3;
    cam.observation_time = 5.0;
    static const struct {
        const char *label;
        rel_doppler_mode mode;
        int searchlight;
        uint32_t wavelengths;
    } modes[] = {
        {"RGB, Doppler off", REL_DOPPLER_OFF, 0, 4},
        {"RGB, searchlight (D^4)", REL_DOPPLER_OFF, 1, 4},
        {"RGB hue shift + searchlight", REL_DOPPLER_RGB_HUE, 1, 4},
        {"spectral, 1 wavelength + searchlight", REL_DOPPLER_SPECTRAL, 1, 1},
        {"spectral, 4 wavelengths + searchlight", REL_DOPPLER_SPECTRAL, 1, 4},
        {"spectral, 8 wavelengths + searchlight", REL_DOPPLER_SPECTRAL, 1, 8},
    };
    enum { MODES = sizeof modes / sizeof modes[0] };
    double best[MODES];
    for (size_t k = 0; k < MODES; k++)
        best[k] = 1e30;
    /* Modes take turns within each repeat, so slow drifts of the machine's speed affect every
     * mode alike; the first pass also builds the scene's acceleration structures. */
    for (int rep = 0; rep <= repeats; rep++)
        for (size_t k = 0; k < MODES; k++) {
            rel_render_desc rd;
            rel_render_desc_default(&rd);
            rd.width = WIDTH;
            rd.height = HEIGHT;
            rd.integrator = REL_INTEGRATOR_PATH;
            rd.samples = SAMPLES;
            rd.max_bounces = BOUNCES;
            rd.film_transparent = 0;
            rd.doppler = modes[k].mode;
            rd.searchlight = modes[k].searchlight;
            rd.wavelengths = modes[k].wavelengths;
            rel_render_stats st;
            if (rel_render(scene, &cam, &rd, &film, &st) != REL_OK)
                return 1;
            if (rep > 0 && st.seconds < best[k])
                best[k] = st.seconds;
        }
    printf("| transport | seconds per render | time per sample per pixel | vs RGB |\n");
    printf("|---|---|---|---|\n");
    for (size_t k = 0; k < MODES; k++)
        printf("| %s | %.3f | %.2f us | %.2f |\n", modes[k].label, best[k],
               1e6 * best[k] / ((double)WIDTH * HEIGHT * SAMPLES), best[k] / best[0]);
    free(rgba);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return 0;
}
