/* Shared helpers for render tests: a film with every pass, an independent pinhole model for the
 * default test camera, and a quiet error callback that counts messages. */
#ifndef REL_TEST_RENDER_UTIL_H
#define REL_TEST_RENDER_UTIL_H

#include "relativistic.h"

#include <stddef.h>

typedef struct test_film {
    uint32_t width, height;
    rel_film film;
} test_film;

/* Allocates a film with every pass; returns 0 on success. */
int test_film_alloc(test_film *f, uint32_t width, uint32_t height);
void test_film_free(test_film *f);

/* Collects the last error message of a context. */
typedef struct test_errors {
    int count;
    rel_result last_code;
    char last[512];
} test_errors;
void test_error_callback(void *user, rel_result code, const char *message);

/* Prints engine errors to stderr. */
void test_print_error(void *user, rel_result code, const char *message);

/* A perspective camera at the world origin looking down -Z (+Y up) with the given horizontal
 * field-of-view tangent (half width / distance), square pixels. */
void test_camera_desc(rel_camera_desc *cam, double tan_half_fov);

/* Render settings: one sample through each pixel centre, transparent film, light delay on. */
void test_render_desc(rel_render_desc *rd, uint32_t width, uint32_t height);

/* The direction of pixel (x, y)'s centre for test_camera_desc, computed independently of the
 * engine's camera code. */
void test_pixel_dir(uint32_t x, uint32_t y, uint32_t width, uint32_t height, double tan_half_fov,
                    double dir[3]);

/* The mean colour of a film. */
void test_film_mean(const test_film *f, double mean[3]);

/* A square wall 40 units wide, facing +z at depth z, moving along z at velocity_z. */
rel_result test_add_wall(rel_scene_t scene, const char *name, uint32_t material, double z,
                         double velocity_z);

/* An orthographic camera at the origin looking down -Z, 4 units wide, clipping nothing: every
 * ray has the same direction, so every hit on a wall seen head-on has one Doppler factor. */
void test_ortho_camera(rel_camera_desc *cam);

/* 1 when every value of every pass of the film is finite (the depth of a miss is 1e10). */
int test_film_finite(const test_film *f);

/* A sphere's centre at reference time 0 and its velocity. */
typedef struct sphere_case {
    double centre[3];   /* position at reference time 0 */
    double velocity[3];
} sphere_case;

/* Renders a sphere of radius r (UV sphere, `segments` longitudes) with the test camera observing
 * at t0; *groups (may be NULL) receives the motion group count. */
rel_result render_sphere(const sphere_case *c, double r, int segments, double t0,
                         double tan_half, test_film *f, uint32_t *groups);

/* The closed-form outline (Penrose 1959, Terrell 1959) of that sphere: the lab circle's centre
 * direction and angular radius, computed independently of the engine. */
void predicted_outline(const sphere_case *c, double r, double t0, double centre[3],
                       double *radius);

#endif
