/* Camera framing follows Blender's view plane (BKE_camera_params_compute_viewplane), which
 * Cycles reproduces: the sensor width (or height, for vertical fit) spans the fitted image
 * dimension, lens shift is in units of that dimension, and the view plane is uniform in pixels. */
#include "camera.h"

#include <math.h>
#include <stdio.h>

static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

rel_result rel_camera_init(rel_camera *cam, const rel_camera_desc *d, uint32_t width,
                           uint32_t height, double aspx, double aspy, char *err, size_t err_size)
{
    if (d->type != REL_CAMERA_PERSPECTIVE && d->type != REL_CAMERA_ORTHOGRAPHIC) {
        snprintf(err, err_size, "camera: unknown projection type %d", (int)d->type);
        return REL_ERROR_INVALID_ARGUMENT;
    }
    if (d->sensor_fit != REL_SENSOR_FIT_AUTO && d->sensor_fit != REL_SENSOR_FIT_HORIZONTAL &&
        d->sensor_fit != REL_SENSOR_FIT_VERTICAL) {
        snprintf(err, err_size, "camera: unknown sensor fit %d", (int)d->sensor_fit);
        return REL_ERROR_INVALID_ARGUMENT;
    }
    /* Each parameter by name, so that a message says which is wrong. */
    const struct {
        const char *name;
        double value;
    } scalars[] = {{"focal length", d->focal_length}, {"sensor width", d->sensor_width},
                   {"sensor height", d->sensor_height}, {"shift x", d->shift_x},
                   {"shift y", d->shift_y}, {"orthographic scale", d->ortho_scale},
                   {"clip start", d->clip_start}, {"clip end", d->clip_end},
                   {"velocity x", d->velocity[0]}, {"velocity y", d->velocity[1]},
                   {"velocity z", d->velocity[2]}, {"reference time", d->reference_time},
                   {"observation time", d->observation_time}, {"pixel aspect x", aspx},
                   {"pixel aspect y", aspy}};
    if (!all_finite(d->matrix_world, 16)) {
        snprintf(err, err_size, "camera: matrix_world is NaN or infinite");
        return REL_ERROR_NOT_FINITE;
    }
    for (size_t i = 0; i < sizeof scalars / sizeof scalars[0]; i++)
        if (!isfinite(scalars[i].value)) {
            snprintf(err, err_size, "camera: the %s is NaN or infinite (%g)", scalars[i].name,
                     scalars[i].value);
            return REL_ERROR_NOT_FINITE;
        }
    if (d->type == REL_CAMERA_PERSPECTIVE &&
        !(d->focal_length > 0.0 && d->sensor_width > 0.0 && d->sensor_height > 0.0)) {
        snprintf(err, err_size, "camera: focal length and sensor size must be positive");
        return REL_ERROR_INVALID_ARGUMENT;
    }
    if (d->type == REL_CAMERA_ORTHOGRAPHIC && !(d->ortho_scale > 0.0)) {
        snprintf(err, err_size, "camera: orthographic scale must be positive");
        return REL_ERROR_INVALID_ARGUMENT;
    }
    if (!(d->clip_start >= 0.0 && d->clip_end > d->clip_start)) {
        snprintf(err, err_size, "camera: clipping needs 0 <= start < end (start %g, end %g)",
                 d->clip_start, d->clip_end);
        return REL_ERROR_INVALID_ARGUMENT;
    }
    if (!(aspx > 0.0 && aspy > 0.0)) {
        snprintf(err, err_size, "render: pixel aspect must be positive");
        return REL_ERROR_INVALID_ARGUMENT;
    }
    const double *m = d->matrix_world;
    /* Columns of the rotation-and-scale block are the local axes; the scale is removed. */
    cam->axis_x = rel_v3(m[0], m[4], m[8]);
    cam->axis_y = rel_v3(m[1], m[5], m[9]);
    cam->axis_z = rel_v3(m[2], m[6], m[10]);
    if (!(rel_v3_length(cam->axis_x) > 0.0 && rel_v3_length(cam->axis_y) > 0.0 &&
          rel_v3_length(cam->axis_z) > 0.0)) {
        snprintf(err, err_size, "camera: matrix_world has a zero scale");
        return REL_ERROR_INVALID_ARGUMENT;
    }
    cam->axis_x = rel_v3_normalize(cam->axis_x);
    cam->axis_y = rel_v3_normalize(cam->axis_y);
    cam->axis_z = rel_v3_normalize(cam->axis_z);
    cam->position = rel_v3(m[3], m[7], m[11]);
    cam->type = d->type;
    cam->width = width;
    cam->height = height;
    cam->clip_start = d->clip_start;
    cam->clip_end = d->clip_end;

    double winx = (double)width, winy = (double)height;
    cam->ycor = aspy / aspx;
    rel_sensor_fit fit = d->sensor_fit;
    if (fit == REL_SENSOR_FIT_AUTO)
        fit = aspx * winx >= aspy * winy ? REL_SENSOR_FIT_HORIZONTAL : REL_SENSOR_FIT_VERTICAL;
    double sensor = d->sensor_fit == REL_SENSOR_FIT_VERTICAL ? d->sensor_height : d->sensor_width;
    double extent = d->type == REL_CAMERA_ORTHOGRAPHIC ? d->ortho_scale : sensor / d->focal_length;
    double viewfac = fit == REL_SENSOR_FIT_HORIZONTAL ? winx : cam->ycor * winy;
    cam->pixsize = extent / viewfac;
    cam->plane_x0 = (-0.5 * winx + d->shift_x * viewfac) * cam->pixsize;
    cam->plane_y0 = (-0.5 * cam->ycor * winy + d->shift_y * viewfac) * cam->pixsize;

    cam->velocity = rel_v3(d->velocity[0], d->velocity[1], d->velocity[2]);
    double speed = rel_v3_length(cam->velocity);
    if (!(speed < 1.0)) {
        snprintf(err, err_size, "camera: speed %.17g c is not below the speed of light", speed);
        return REL_ERROR_SUPERLUMINAL;
    }
    rel_boost_init(&cam->frame.boost, cam->velocity);
    cam->frame.origin.x = cam->position;
    cam->frame.origin.t = d->reference_time;
    cam->observation_time = d->observation_time;
    /* The camera rests at its frame's spatial origin; lab time t0 on its worldline is proper
     * time (t0 - t_ref) / gamma there. */
    cam->tau = (d->observation_time - d->reference_time) / cam->frame.boost.gamma;
    return REL_OK;
}

rel_camera_ray rel_camera_generate(const rel_camera *cam, double px, double py)
{
    rel_camera_ray r;
    /* Blender's view plane has y up; raster rows count down from the top. */
    double x = cam->plane_x0 + px * cam->pixsize;
    double y = cam->plane_y0 + ((double)cam->height - py) * cam->ycor * cam->pixsize;
    rel_vec3 minus_z = rel_v3_scale(cam->axis_z, -1.0);
    if (cam->type == REL_CAMERA_ORTHOGRAPHIC) {
        r.origin = rel_v3_add(rel_v3_scale(cam->axis_x, x), rel_v3_scale(cam->axis_y, y));
        r.dir = minus_z;
        r.s_min = cam->clip_start;
        r.s_max = cam->clip_end;
        r.depth_scale = 1.0;
        return r;
    }
    double inv_len = 1.0 / sqrt(x * x + y * y + 1.0);
    r.origin = rel_v3(0.0, 0.0, 0.0);
    r.dir = rel_v3_add(rel_v3_add(rel_v3_scale(cam->axis_x, x * inv_len),
                                  rel_v3_scale(cam->axis_y, y * inv_len)),
                       rel_v3_scale(minus_z, inv_len));
    /* Clipping is planar, as in Cycles: the view-axis distance lies in [start, end]. */
    r.depth_scale = inv_len;
    r.s_min = cam->clip_start / inv_len;
    r.s_max = cam->clip_end / inv_len;
    return r;
}
