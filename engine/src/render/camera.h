/* Blender's camera models: raster position to a ray in the camera's rest frame. */
#ifndef REL_RENDER_CAMERA_H
#define REL_RENDER_CAMERA_H

#include "relativistic.h"
#include "../physics/lorentz.h"

enum { REL_CAMERA_CURVE_MAX = 257 };

typedef struct rel_camera {
    rel_camera_type type;
    rel_vec3 axis_x, axis_y, axis_z; /* the camera's local axes in world axes (unit) */
    rel_vec3 position;               /* world position at reference_time */
    double pixsize;                  /* size of one pixel (x extent) on the plane at distance 1,
                                        or in scene units for orthographic */
    double ycor;                     /* pixel_aspect_y / pixel_aspect_x */
    double plane_x0, plane_y0;       /* plane position of raster (0, 0) = bottom-left corner */
    uint32_t width, height;
    double clip_start, clip_end;
    rel_frame frame;                 /* rest frame: boost by velocity, origin at the pose event */
    double observation_time;         /* lab time t0 */
    double tau;                      /* camera-frame time of the observation event */
    rel_vec3 velocity;
    /* Panoramas (type REL_CAMERA_PANORAMIC). */
    rel_panorama_type panorama;
    double shift_x, shift_y;
    double lat_min, lat_max, lon_min, lon_max, fisheye_fov, fisheye_lens;
    double sensor_w, sensor_h;       /* equisolid fisheye: the fitted sensor, mm */
    /* The thin lens: a pinhole when aperture is 0. */
    double aperture, focus_distance, blade_rotation, inv_ratio;
    uint32_t blades;
    /* The shutter: offsets in camera proper time; a piecewise-linear opening when curve_count
     * is non-zero (its cumulative areas in curve_cdf). */
    double shutter_open, shutter_close;
    uint32_t curve_count;
    double curve[REL_CAMERA_CURVE_MAX], curve_cdf[REL_CAMERA_CURVE_MAX];
} rel_camera;

/* A camera ray in the camera's rest frame (world axes, camera at the spatial origin). */
typedef struct rel_camera_ray {
    rel_vec3 origin;  /* spatial origin (0 for perspective, on the image plane for orthographic) */
    rel_vec3 dir;     /* unit direction into the scene */
    double s_min, s_max; /* clipping range of the ray parameter */
    double depth_scale;  /* view-axis distance per unit of ray parameter */
    int valid;           /* 0: the raster position sees nothing (outside a fisheye's circle) */
} rel_camera_ray;

/* Checks a camera description and derives the model. Writes a message into err on failure. */
rel_result rel_camera_init(rel_camera *cam, const rel_camera_desc *desc, uint32_t width,
                           uint32_t height, double pixel_aspect_x, double pixel_aspect_y,
                           char *err, size_t err_size);

/* The ray through raster position (px, py), measured in pixels from the image's top-left
 * corner (pixel centres at half-integers), through the lens point of the two uniform numbers
 * `lens` (NULL, or ignored, for a pinhole). */
rel_camera_ray rel_camera_generate(const rel_camera *cam, double px, double py,
                                   const double *lens);

/* 1 when rays start away from the observation event: a lens, or a shutter open for a while. */
int rel_camera_needs_lens(const rel_camera *cam);
int rel_camera_needs_time(const rel_camera *cam);

/* The offset, in camera proper time, of an observation drawn from the shutter's opening with
 * the uniform number u. */
double rel_camera_shutter_time(const rel_camera *cam, double u);

#endif
