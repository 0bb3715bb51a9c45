/* Primary-ray throughput: a wall of 192 checkered cubes filling the view, split into K motion
 * groups (K = 1, 4, 16), rendered with the albedo integrator relativistically and as the
 * classical snapshot (light delay off). Every group moves at `speed` in its own direction.
 * Prints Markdown table rows. Usage: bench_primary [repeats] [speed] */
#include "relativistic.h"
#include "scene_kit.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { CUBES_X = 16, CUBES_Y = 12, WIDTH = 800, HEIGHT = 600, SAMPLES = 4 };

static void print_error(void *user, rel_result code, const char *message)
{
    (void)user;
    fprintf(stderr, "relativistic: %s (%s)\n", message, rel_result_string(code));
}

static rel_scene_t build_scene(rel_context_t ctx, int groups, double speed, size_t *triangles)
{
    rel_scene_t scene;
    if (rel_scene_create(ctx, &scene) != REL_OK)
        return NULL;
    uint32_t ma, mb;
    rel_material_desc a = {.name = "light", .base_color = {0.9f, 0.9f, 0.9f}, .ior = 1.45f};
    rel_material_desc b = {.name = "dark", .base_color = {0.1f, 0.3f, 0.8f}, .ior = 1.45f};
    rel_scene_add_material(scene, &a, &ma);
    rel_scene_add_material(scene, &b, &mb);
    *triangles = 0;
    for (int j = 0; j < CUBES_Y; j++)
        for (int i = 0; i < CUBES_X; i++) {
            int k = j * CUBES_X + i, g = k % groups;
            double c[3] = {2.2 * (i - 0.5 * (CUBES_X - 1)), 2.2 * (j - 0.5 * (CUBES_Y - 1)), -30.0};
            rel_mesh_desc m;
            if (scene_kit_checkered_cube(&m, c, 1.0, 6, ma, mb))
                goto fail;
            /* Every group at `speed` in its own direction, so no two groups share a frame. */
            double phi = 2.0 * 3.14159265358979323846 * g / groups;
            m.velocity[0] = speed * cos(phi) * 0.8;
            m.velocity[1] = speed * sin(phi) * 0.8;
            m.velocity[2] = speed * 0.6;
            m.name = "Cube";
            *triangles += m.triangle_count;
            rel_result r = rel_scene_add_mesh(scene, &m, NULL);
            scene_kit_mesh_free(&m);
            if (r != REL_OK)
                goto fail;
        }
    return scene;
fail:
    rel_scene_destroy(scene);
    return NULL;
}

int main(int argc, char **argv)
{
    int repeats = argc > 1 ? atoi(argv[1]) : 3;
    double speed = argc > 2 ? atof(argv[2]) : 0.1;
    if (repeats < 1)
        repeats = 1;
    if (!(speed >= 0.0 && speed < 1.0)) {
        fprintf(stderr, "speed must be in [0, 1)\n");
        return 2;
    }
    rel_context_t ctx;
    if (rel_context_create(print_error, NULL, &ctx) != REL_OK)
        return 1;
    float *rgba = malloc((size_t)WIDTH * HEIGHT * 4 * sizeof(float));
    if (!rgba)
        return 1;
    rel_film film = {.rgba = rgba};
    const int ks[] = {1, 4, 16};
    int status = 0;
    printf("| speed | motion groups K | triangles | mode | coverage | Mrays/s (best of %d) | traversals per ray |\n", repeats);
    printf("|---|---|---|---|---|---|---|\n");
    for (size_t ki = 0; ki < 3 && !status; ki++) {
        size_t tris;
        rel_scene_t scene = build_scene(ctx, ks[ki], speed, &tris);
        if (!scene) {
            status = 1;
            break;
        }
        double rate[2] = {0, 0};
        for (int mode = 1; mode >= 0; mode--) {
            rel_camera_desc cam;
            rel_camera_desc_default(&cam);
            cam.focal_length = 20.0;
            cam.clip_end = 1000.0;
            cam.observation_time = 30.0;
            rel_render_desc rd;
            rel_render_desc_default(&rd);
            rd.width = WIDTH;
            rd.height = HEIGHT;
            rd.samples = SAMPLES;
            rd.light_delay = mode;
            double best = 1e30;
            rel_render_stats st;
            for (int rep = 0; rep < repeats; rep++) {
                if (rel_render(scene, &cam, &rd, &film, &st) != REL_OK) {
                    status = 1;
                    break;
                }
                if (st.seconds < best)
                    best = st.seconds;
            }
            if (status)
                break;
            double covered = 0.0;
            for (size_t i = 0; i < (size_t)WIDTH * HEIGHT; i++)
                covered += rgba[4 * i + 3];
            rate[mode] = (double)st.camera_rays / best;
            printf("| %.2fc | %d | %zu | %s | %.1f%% | %.2f | %.2f |\n", speed, ks[ki], tris,
                   mode ? "relativistic" : "classical", 100.0 * covered / (WIDTH * HEIGHT),
                   rate[mode] * 1e-6, (double)st.group_traversals / (double)st.camera_rays);
        }
        if (!status)
            printf("| %.2fc | %d | | **ratio** relativistic / classical | | **%.2f** | |\n", speed, ks[ki],
                   rate[1] / rate[0]);
        rel_scene_destroy(scene);
    }
    free(rgba);
    rel_context_destroy(ctx);
    return status;
}
