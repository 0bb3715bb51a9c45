/* Helpers for the render tests. */
#include "render_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int test_film_alloc(test_film *f, uint32_t width, uint32_t height)
{
    size_t n = (size_t)width * height;
    memset(f, 0, sizeof *f);
    f->width = width;
    f->height = height;
    f->film.rgba = calloc(n * 4, sizeof(float));
    f->film.depth = calloc(n, sizeof(float));
    f->film.normal = calloc(n * 3, sizeof(float));
    f->film.doppler = calloc(n, sizeof(float));
    f->film.emission_time = calloc(n, sizeof(float));
    if (!f->film.rgba || !f->film.depth || !f->film.normal || !f->film.doppler ||
        !f->film.emission_time) {
        test_film_free(f);
        return -1;
    }
    return 0;
}

void test_film_free(test_film *f)
{
    free(f->film.rgba);
    free(f->film.depth);
    free(f->film.normal);
    free(f->film.doppler);
    free(f->film.emission_time);
    memset(f, 0, sizeof *f);
}

void test_error_callback(void *user, rel_result code, const char *message)
{
    test_errors *e = user;
    e->count++;
    e->last_code = code;
    snprintf(e->last, sizeof e->last, "%s", message);
}

void test_camera_desc(rel_camera_desc *cam, double tan_half_fov)
{
    rel_camera_desc_default(cam);
    cam->sensor_fit = REL_SENSOR_FIT_HORIZONTAL;
    cam->sensor_width = 36.0;
    cam->focal_length = 18.0 / tan_half_fov;
    cam->clip_start = 1e-3;
    cam->clip_end = 1e9;
}

void test_render_desc(rel_render_desc *rd, uint32_t width, uint32_t height)
{
    rel_render_desc_default(rd);
    rd->width = width;
    rd->height = height;
    rd->samples = 1;
    rd->filter_width = 0.0;
    rd->film_transparent = 1;
}

void test_pixel_dir(uint32_t x, uint32_t y, uint32_t width, uint32_t height, double tan_half_fov,
                    double dir[3])
{
    double pix = 2.0 * tan_half_fov / width;
    double px = ((double)x + 0.5 - 0.5 * width) * pix;
    double py = (0.5 * height - ((double)y + 0.5)) * pix;
    double len = sqrt(px * px + py * py + 1.0);
    dir[0] = px / len;
    dir[1] = py / len;
    dir[2] = -1.0 / len;
}
