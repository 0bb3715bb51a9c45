/* Defaults, scene destruction and film output. */
#include "../accel/groups.h"
#include "../io/image_io.h"
#include "../scene/context.h"

#define REL_PI_API 3.14159265358979323846

#include <stdlib.h>
#include <string.h>

void rel_camera_desc_default(rel_camera_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    d->type = REL_CAMERA_PERSPECTIVE;
    for (int i = 0; i < 4; i++)
        d->matrix_world[5 * i] = 1.0;
    /* Blender's defaults for a new camera. */
    d->focal_length = 50.0;
    d->sensor_width = 36.0;
    d->sensor_height = 24.0;
    d->sensor_fit = REL_SENSOR_FIT_AUTO;
    d->ortho_scale = 6.0;
    d->clip_start = 0.1;
    d->clip_end = 100.0;
    d->panorama = REL_PANORAMA_EQUIRECTANGULAR;
    d->latitude_min = -0.5 * REL_PI_API;
    d->latitude_max = 0.5 * REL_PI_API;
    d->longitude_min = -REL_PI_API;
    d->longitude_max = REL_PI_API;
    d->fisheye_fov = REL_PI_API;
    d->fisheye_lens = 10.5;
    d->focus_distance = 10.0;
    d->aperture_ratio = 1.0;
}

uint32_t rel_version(void)
{
    return REL_VERSION;
}

void rel_material_desc_default(rel_material_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    d->ior = 1.45f;
}

void rel_distant_light_desc_default(rel_distant_light_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    d->direction[2] = 1.0;
    d->angle = 0.526 * 3.14159265358979323846 / 180.0;
    d->irradiance[0] = d->irradiance[1] = d->irradiance[2] = 1.0f;
}

void rel_light_desc_default(rel_light_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    d->type = REL_LIGHT_POINT;
    d->color[0] = d->color[1] = d->color[2] = 1.0f;
    d->power = 1000.0;
    d->radius = 0.1;
    d->size_x = d->size_y = 1.0;
    d->spot_angle = 0.785398163397448;
    d->spot_blend = 0.15;
    d->spread = 3.14159265358979323846;
    for (int i = 0; i < 4; i++)
        d->matrix_world[5 * i] = 1.0;
}

void rel_mesh_desc_default(rel_mesh_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    for (int i = 0; i < 4; i++)
        d->matrix_world[5 * i] = 1.0;
}

void rel_instance_desc_default(rel_instance_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    for (int i = 0; i < 4; i++)
        d->matrix_world[5 * i] = 1.0;
}

void rel_subdiv_desc_default(rel_subdiv_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    for (int i = 0; i < 4; i++)
        d->matrix_world[5 * i] = 1.0;
    d->level = 1;
    d->boundary = REL_SUBDIV_BOUNDARY_KEEP_CORNERS;
    d->uv_interpolation = REL_SUBDIV_UV_LINEAR_BOUNDARIES;
    d->use_limit_surface = 1;
    d->quality = 3;
}

void rel_render_desc_default(rel_render_desc *d)
{
    memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    d->width = 64;
    d->height = 64;
    d->pixel_aspect_x = 1.0;
    d->pixel_aspect_y = 1.0;
    d->integrator = REL_INTEGRATOR_ALBEDO;
    d->samples = 16;
    d->max_bounces = 8;
    d->max_transparent_bounces = 8;
    d->light_sampling = 1;
    d->filter = REL_FILTER_BLACKMAN_HARRIS;
    d->filter_width = 1.5;
    d->light_delay = 1;
    d->doppler = REL_DOPPLER_OFF;
    d->doppler_strength = 1.0;
    d->wavelengths = 4;
    d->spacetime_culling = 1;
    d->film_transparent = 1;
    d->background[0] = d->background[1] = d->background[2] = 0.05f;
}

rel_result rel_film_write_exr(rel_context_t ctx, const char *path, uint32_t width,
                              uint32_t height, const rel_film *film)
{
    if (!path || !film || !film->rgba || width == 0 || height == 0)
        return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT,
                          "rel_film_write_exr: path, film.rgba and a size are required");
    static const char *const rgba_names[] = {"R", "G", "B", "A"};
    static const char *const depth_names[] = {"Depth.Z"};
    static const char *const normal_names[] = {"Normal.X", "Normal.Y", "Normal.Z"};
    static const char *const doppler_names[] = {"Doppler.Y"};
    static const char *const time_names[] = {"EmissionTime.Y"};
    static const char *const albedo_names[] = {"Denoising Albedo.R", "Denoising Albedo.G",
                                               "Denoising Albedo.B"};
    static const char *const dnormal_names[] = {"Denoising Normal.X", "Denoising Normal.Y",
                                                "Denoising Normal.Z"};
    rel_exr_layer layers[7];
    size_t n = 0;
    layers[n++] = (rel_exr_layer){film->rgba, 4, rgba_names};
    if (film->depth)
        layers[n++] = (rel_exr_layer){film->depth, 1, depth_names};
    if (film->normal)
        layers[n++] = (rel_exr_layer){film->normal, 3, normal_names};
    if (film->doppler)
        layers[n++] = (rel_exr_layer){film->doppler, 1, doppler_names};
    if (film->emission_time)
        layers[n++] = (rel_exr_layer){film->emission_time, 1, time_names};
    if (film->denoising_albedo)
        layers[n++] = (rel_exr_layer){film->denoising_albedo, 3, albedo_names};
    if (film->denoising_normal)
        layers[n++] = (rel_exr_layer){film->denoising_normal, 3, dnormal_names};
    char err[512];
    if (rel_exr_write(path, width, height, layers, n, err, sizeof err) != 0)
        return rel_report(ctx, REL_ERROR_IO, "%s", err);
    return REL_OK;
}

rel_result rel_film_write_png(rel_context_t ctx, const char *path, uint32_t width,
                              uint32_t height, const rel_film *film)
{
    if (!path || !film || !film->rgba || width == 0 || height == 0)
        return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT,
                          "rel_film_write_png: path, film.rgba and a size are required");
    /* The film is premultiplied; PNG stores straight colour. */
    size_t count = (size_t)width * height;
    float *straight = malloc(count * 4 * sizeof(float));
    if (!straight)
        return rel_report(ctx, REL_ERROR_OUT_OF_MEMORY, "out of memory writing '%s'", path);
    for (size_t i = 0; i < count; i++) {
        float a = film->rgba[4 * i + 3];
        float inv = a > 0.0f ? 1.0f / a : 0.0f;
        for (int c = 0; c < 3; c++)
            straight[4 * i + c] = film->rgba[4 * i + c] * inv;
        straight[4 * i + 3] = a;
    }
    char err[512];
    rel_result r = REL_OK;
    if (rel_png_write(path, width, height, straight, err, sizeof err) != 0)
        r = rel_report(ctx, REL_ERROR_IO, "%s", err);
    free(straight);
    return r;
}

void rel_scene_destroy(rel_scene_t scene)
{
    if (!scene)
        return;
    rel_accel_destroy(scene->accel);
    rel_scene_free_description(scene);
}
