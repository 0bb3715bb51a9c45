/* The seed's first demonstration: a checkered cube, first-hit ("albedo") integrator, at rest and
 * at 0.8c toward the camera and to the right. Writes EXR and PNG images into the directory given
 * as the only argument. */
#include "relativistic.h"
#include "scene_kit.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void print_error(void *user, rel_result code, const char *message)
{
    (void)user;
    fprintf(stderr, "relativistic: %s (%s)\n", message, rel_result_string(code));
}

static int render_case(rel_context_t ctx, const char *dir, const char *name, const double v[3])
{
    int status = 1;
    rel_scene_t scene = NULL;
    rel_mesh_desc cube;
    float *rgba = NULL, *depth = NULL, *doppler = NULL, *etime = NULL, *normal = NULL;
    memset(&cube, 0, sizeof cube);
    if (rel_scene_create(ctx, &scene) != REL_OK)
        goto out;
    uint32_t light, dark;
    rel_material_desc a = {.name = "checker light", .base_color = {0.8f, 0.8f, 0.8f}, .ior = 1.45f};
    rel_material_desc b = {.name = "checker dark", .base_color = {0.1f, 0.25f, 0.7f}, .ior = 1.45f};
    if (rel_scene_add_material(scene, &a, &light) || rel_scene_add_material(scene, &b, &dark))
        goto out;
    const double centre[3] = {0.0, 0.0, 0.0};
    if (scene_kit_checkered_cube(&cube, centre, 1.0, 8, light, dark))
        goto out;
    cube.name = "Cube";
    memcpy(cube.velocity, v, sizeof cube.velocity);
    if (rel_scene_add_mesh(scene, &cube, NULL) != REL_OK)
        goto out;

    rel_camera_desc cam;
    rel_camera_desc_default(&cam);
    const double eye[3] = {6.0, -8.0, 4.0}, target[3] = {0.0, 0.0, 0.0};
    scene_kit_look_at(cam.matrix_world, eye, target);
    /* Observe when light that left the cube's centre at its reference time arrives. */
    cam.observation_time = sqrt(eye[0] * eye[0] + eye[1] * eye[1] + eye[2] * eye[2]);

    rel_render_desc rd;
    rel_render_desc_default(&rd);
    rd.width = 640;
    rd.height = 480;
    rd.samples = 16;
    rd.film_transparent = 0;
    size_t n = (size_t)rd.width * rd.height;
    rgba = malloc(n * 4 * sizeof(float));
    depth = malloc(n * sizeof(float));
    normal = malloc(n * 3 * sizeof(float));
    doppler = malloc(n * sizeof(float));
    etime = malloc(n * sizeof(float));
    if (!rgba || !depth || !normal || !doppler || !etime)
        goto out;
    rel_film film = {.rgba = rgba, .depth = depth, .normal = normal, .doppler = doppler,
                     .emission_time = etime};
    rel_render_stats st;
    if (rel_render(scene, &cam, &rd, &film, &st) != REL_OK)
        goto out;
    char path[4096];
    snprintf(path, sizeof path, "%s/%s.exr", dir, name);
    if (rel_film_write_exr(ctx, path, rd.width, rd.height, &film) != REL_OK)
        goto out;
    snprintf(path, sizeof path, "%s/%s.png", dir, name);
    if (rel_film_write_png(ctx, path, rd.width, rd.height, &film) != REL_OK)
        goto out;
    printf("%-24s v = (%.2f, %.2f, %.2f) c  %ux%u x %u samples  %.3f s  -> %s/%s.{exr,png}\n",
           name, v[0], v[1], v[2], rd.width, rd.height, rd.samples, st.seconds, dir, name);
    status = 0;
out:
    free(rgba);
    free(depth);
    free(normal);
    free(doppler);
    free(etime);
    scene_kit_mesh_free(&cube);
    rel_scene_destroy(scene);
    return status;
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : ".";
    rel_context_t ctx;
    if (rel_context_create(print_error, NULL, &ctx) != REL_OK)
        return 1;
    /* The camera looks from (6, -8, 4); "toward" is along the line of sight. */
    const double toward[3] = {0.8 * 0.6, -0.8 * 0.8, 0.0};
    const double rest[3] = {0.0, 0.0, 0.0}, right[3] = {0.8 * 0.8, 0.8 * 0.6, 0.0};
    int status = render_case(ctx, dir, "cube_rest", rest) ||
                 render_case(ctx, dir, "cube_0.8c_toward", toward) ||
                 render_case(ctx, dir, "cube_0.8c_right", right);
    rel_context_destroy(ctx);
    return status;
}
