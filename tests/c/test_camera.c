/* Panoramic cameras, the thin lens and the shutter against closed forms: aberration seen by a
 * moving equirectangular camera in every direction, the circle of confusion of a defocused
 * point, the streak of a fast object over an exposure with light-travel delay, and the shutter
 * curve's distribution. */
#include "test.h"
#include "render_util.h"
#include "scene_kit.h"
#include "render/camera.h"
#include "render/filter.h"

#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* A scene of small emissive spheres (radius r) at the given lab positions, at rest unless
 * velocity is given; rendered by the path tracer, one bounce, black background. */
typedef struct marker {
    double centre[3], velocity[3], r;
} marker;

static rel_result render_markers(const marker *mk, int n, const rel_camera_desc *cam,
                                 uint32_t w, uint32_t h, uint32_t samples, int light_delay,
                                 test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(test_print_error, NULL, &ctx);
    if (r != REL_OK)
        return r;
    r = rel_scene_create(ctx, &scene);
    rel_material_desc glow;
    rel_material_desc_default(&glow);
    glow.name = "glow";
    glow.emission[0] = glow.emission[1] = glow.emission[2] = 1.0f;
    uint32_t mat = 0;
    if (r == REL_OK)
        r = rel_scene_add_material(scene, &glow, &mat);
    for (int i = 0; i < n && r == REL_OK; i++) {
        rel_mesh_desc m;
        scene_kit_uv_sphere(&m, mk[i].centre, mk[i].r, 32, mat);
        m.name = "marker";
        memcpy(m.velocity, mk[i].velocity, sizeof m.velocity);
        r = rel_scene_add_mesh(scene, &m, NULL);
        scene_kit_mesh_free(&m);
    }
    rel_render_desc rd;
    test_render_desc(&rd, w, h);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = samples;
    rd.max_bounces = 0;
    rd.light_delay = light_delay;
    rd.filter = REL_FILTER_BOX;
    rd.filter_width = samples > 1 ? 1.0 : 0.0;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.0f;
    rd.film_transparent = 1;
    if (r == REL_OK && test_film_alloc(f, w, h) != 0)
        r = REL_ERROR_OUT_OF_MEMORY;
    if (r == REL_OK)
        r = rel_render(scene, cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* The intensity-weighted centroid and second moment (mean squared distance) of the pixels in
 * columns [x0, x1) of the film's first channel. */
static double centroid(const test_film *f, uint32_t x0, uint32_t x1, double *cy, double *m2)
{
    double sw = 0.0, sx = 0.0, sy = 0.0;
    for (uint32_t y = 0; y < f->height; y++)
        for (uint32_t x = x0; x < x1; x++) {
            double v = f->film.rgba[4 * (y * f->width + x)];
            sw += v;
            sx += v * (x + 0.5);
            sy += v * (y + 0.5);
        }
    double cx = sx / sw;
    *cy = sy / sw;
    if (m2) {
        double s2 = 0.0;
        for (uint32_t y = 0; y < f->height; y++)
            for (uint32_t x = x0; x < x1; x++) {
                double v = f->film.rgba[4 * (y * f->width + x)];
                s2 += v * ((x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - *cy) * (y + 0.5 - *cy));
            }
        *m2 = s2 / sw;
    }
    return cx;
}

/* An equirectangular camera looking along +X (Blender's rotation (90, 0, -90) degrees) moving
 * at 0.8c along +X sees markers at rest at lab angles theta from +X (in the XY plane, +Y to the
 * left) at the angles the aberration formula gives, cos(theta') = (cos(theta) + beta) /
 * (1 + beta cos(theta)), in front, aside and behind. */
REL_TEST(camera, moving_panorama_aberration)
{
    enum { W = 720, H = 360 };
    const double beta = 0.8, dist = 100.0;
    const double thetas[4] = {40.0, 90.0, 140.0, 170.0};
    marker mk[4];
    memset(mk, 0, sizeof mk);
    for (int i = 0; i < 4; i++) {
        double t = thetas[i] * PI / 180.0;
        mk[i].centre[0] = dist * cos(t);
        mk[i].centre[1] = dist * sin(t);
        mk[i].r = 1.0;
    }
    rel_camera_desc cam;
    rel_camera_desc_default(&cam);
    cam.type = REL_CAMERA_PANORAMIC;
    cam.panorama = REL_PANORAMA_EQUIRECTANGULAR;
    /* Rotation (90, 0, -90) degrees: local -Z (the view) along +X, local +Y up (+Z). */
    double m[16] = {0, 0, -1, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1};
    memcpy(cam.matrix_world, m, sizeof m);
    cam.velocity[0] = beta;
    cam.clip_start = 1e-3;
    cam.clip_end = 1e6;
    for (int i = 0; i < 4; i++) {
        /* One marker a render, so that each is measured alone. */
        test_film f;
        CHECK(render_markers(&mk[i], 1, &cam, W, H, 4, 1, &f) == REL_OK);
        double t = thetas[i] * PI / 180.0;
        double seen = acos((cos(t) + beta) / (1.0 + beta * cos(t)));
        /* Longitude phi = seen (to the left), u = (pi - phi) / (2 pi). */
        double expect_x = (PI - seen) / (2.0 * PI) * W;
        double cy, cx = centroid(&f, 0, W, &cy, NULL);
        printf("lab %5.1f deg: seen %6.2f deg, predicted column %.2f, rendered %.2f (row %.2f)\n",
               thetas[i], seen * 180.0 / PI, expect_x, cx, cy);
        CHECK_NEAR(cx, expect_x, 0.5);
        CHECK_NEAR(cy, H / 2.0, 0.5);
        test_film_free(&f);
    }
}

/* A defocused point: a small emitter at depth d seen through a lens of radius A focused at f
 * spreads over the circle of confusion, radius A |d - f| / d on the plane of focus, that is
 * A |d - f| / (d f) in tangent units; a uniform disk of radius R has mean squared radius
 * R^2 / 2. In focus it stays as sharp as the pinhole's. */
REL_TEST(camera, depth_of_field_circle_of_confusion)
{
    /* (a 48-pixel view of the middle: the blur circle spans 19 of them) */
    enum { W = 48, H = 48 };
    const double tan_half = 0.075, aperture = 0.1, focus = 2.0;
    rel_camera_desc cam;
    test_camera_desc(&cam, tan_half);
    cam.clip_start = 1e-3;
    cam.aperture_radius = aperture;
    cam.focus_distance = focus;
    const double depths[2] = {5.0, 2.0};
    for (int i = 0; i < 2; i++) {
        marker mk = {{0.0, 0.0, -depths[i]}, {0, 0, 0}, 0.004};
        test_film f;
        CHECK(render_markers(&mk, 1, &cam, W, H, 4096, 1, &f) == REL_OK);
        double cy, m2, cx = centroid(&f, 0, W, &cy, &m2);
        double pix = 2.0 * tan_half / W; /* tangent units per pixel */
        double radius = aperture * fabs(depths[i] - focus) / (depths[i] * focus) / pix;
        double expect_m2 = 0.5 * radius * radius;
        printf("depth %.1f: circle of confusion radius %.2f px, mean r^2 %.2f (predicted %.2f), "
               "centre (%.2f, %.2f)\n", depths[i], radius, m2, expect_m2, cx, cy);
        CHECK_NEAR(cx, W / 2.0, 0.3);
        CHECK_NEAR(cy, H / 2.0, 0.3);
        if (radius > 1.0)
            CHECK_REL(m2, expect_m2, 0.04);
        else
            CHECK(m2 < 0.7); /* in focus: the pinhole's size, within a pixel */
        test_film_free(&f);
    }
}

/* The streak of a fast object over an open shutter: a small emitter at distance D in front of a
 * camera at rest, moving sideways at beta. At observation time t the camera sees it where it was
 * at the emission time t_e with t - t_e = |x(t_e)| (light delay): x(t_e) = x0 + beta c t_e
 * across, solved in closed form. The streak spans the images of t_open and t_close (plus the
 * emitter's own size); the classical snapshot's spans x(t_open)..x(t_close) instead. */
static double seen_across(double x0, double beta, double depth, double t)
{
    /* (t - t_e)^2 = (x0 + beta t_e)^2 + depth^2, the root with t_e < t. */
    double a = 1.0 - beta * beta, b = -2.0 * (t + beta * x0), c = t * t - x0 * x0 - depth * depth;
    double te = (-b - sqrt(b * b - 4.0 * a * c)) / (2.0 * a);
    return x0 + beta * te;
}

REL_TEST(camera, motion_blur_streak_with_light_delay)
{
    enum { W = 600, H = 40 };
    const double tan_half = 1.0, depth = 10.0, beta = 0.6, x0 = -4.5;
    const double open = 0.0, close = 4.0;
    rel_camera_desc cam;
    test_camera_desc(&cam, tan_half);
    cam.clip_start = 1e-3;
    cam.observation_time = 10.0;
    cam.shutter_open = open;
    cam.shutter_close = close;
    marker mk = {{x0, 0.0, -depth}, {beta, 0.0, 0.0}, 0.05};
    for (int delay = 1; delay >= 0; delay--) {
        test_film f;
        CHECK(render_markers(&mk, 1, &cam, W, H, 256, delay, &f) == REL_OK);
        double t_a = cam.observation_time + open, t_b = cam.observation_time + close;
        double xa = delay ? seen_across(x0, beta, depth, t_a) : x0 + beta * t_a;
        double xb = delay ? seen_across(x0, beta, depth, t_b) : x0 + beta * t_b;
        /* The extent of the rendered streak: the columns with light. */
        int first = -1, last = -1;
        for (uint32_t x = 0; x < W; x++) {
            double col = 0.0;
            for (uint32_t y = 0; y < H; y++)
                col += f.film.rgba[4 * (y * W + x) + 3];
            if (col > 0.0) {
                if (first < 0)
                    first = (int)x;
                last = (int)x;
            }
        }
        double px_per_unit = W / (2.0 * tan_half * depth); /* near the axis, at depth D */
        double expect_first = W / 2.0 + (xa - mk.r) * px_per_unit;
        double expect_last = W / 2.0 + (xb + mk.r) * px_per_unit;
        printf("%s: streak columns %d..%d, predicted %.1f..%.1f (x from %.3f to %.3f)\n",
               delay ? "light delay" : "classical", first, last, expect_first, expect_last, xa,
               xb);
        /* (A degree of tolerance for the perspective of a plane at depth D and the pixel
         * grid.) */
        CHECK_NEAR(first, expect_first, 2.5);
        CHECK_NEAR(last, expect_last, 2.5);
        test_film_free(&f);
    }
}

/* The shutter's opening as a curve: observation times are drawn with its density. A ramp
 * rising from 0 to 1 over the exposure has mean 2/3 of the way, and the second half takes 3/4
 * of the samples. */
REL_TEST(camera, shutter_curve_distribution)
{
    rel_camera_desc d;
    rel_camera_desc_default(&d);
    d.shutter_open = -1.0;
    d.shutter_close = 3.0;
    const float ramp[5] = {0.0f, 0.25f, 0.5f, 0.75f, 1.0f};
    d.shutter_curve = ramp;
    d.shutter_curve_count = 5;
    rel_camera cam;
    char err[128];
    CHECK(rel_camera_init(&cam, &d, 16, 16, 1.0, 1.0, err, sizeof err) == REL_OK);
    double sum = 0.0;
    int late = 0, n = 100000;
    for (int i = 0; i < n; i++) {
        double t = rel_camera_shutter_time(&cam, (i + 0.5) / n);
        CHECK(t >= -1.0 && t <= 3.0);
        sum += t;
        late += t > 1.0;
    }
    CHECK_NEAR(sum / n, -1.0 + 4.0 * 2.0 / 3.0, 1e-3);
    CHECK_NEAR((double)late / n, 0.75, 1e-3);
    /* Without a curve: uniform. */
    d.shutter_curve = NULL;
    CHECK(rel_camera_init(&cam, &d, 16, 16, 1.0, 1.0, err, sizeof err) == REL_OK);
    CHECK_NEAR(rel_camera_shutter_time(&cam, 0.25), 0.0, 1e-12);
    /* A shutter closing before it opens, and a curve closed throughout, are refused. */
    d.shutter_close = -2.0;
    CHECK(rel_camera_init(&cam, &d, 16, 16, 1.0, 1.0, err, sizeof err) ==
          REL_ERROR_INVALID_ARGUMENT);
    const float closed[2] = {0.0f, 0.0f};
    d.shutter_close = 3.0;
    d.shutter_curve = closed;
    d.shutter_curve_count = 2;
    CHECK(rel_camera_init(&cam, &d, 16, 16, 1.0, 1.0, err, sizeof err) ==
          REL_ERROR_INVALID_ARGUMENT);
}

/* A pinhole at one instant draws no lens or time numbers: an explicit zero-length shutter with a
 * curve, and a zero aperture with blades, render bit for bit what the defaults render. */
REL_TEST(camera, instant_pinhole_is_unchanged)
{
    marker mk = {{0.3, 0.1, -4.0}, {0.5, 0.0, 0.0}, 0.8};
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    test_film a, b;
    const float curve[3] = {0.0f, 1.0f, 0.0f};
    cam.shutter_open = cam.shutter_close = 0.7;
    cam.shutter_curve = curve;
    cam.shutter_curve_count = 3;
    cam.aperture_blades = 6;
    cam.focus_distance = 3.0;
    cam.observation_time = 0.7;
    rel_camera_desc plain;
    test_camera_desc(&plain, 0.5);
    plain.observation_time = 0.7;
    CHECK(render_markers(&mk, 1, &plain, 32, 24, 8, 1, &a) == REL_OK);
    CHECK(render_markers(&mk, 1, &cam, 32, 24, 8, 1, &b) == REL_OK);
    CHECK(memcmp(a.film.rgba, b.film.rgba, 32 * 24 * 4 * sizeof(float)) == 0);
    test_film_free(&a);
    test_film_free(&b);
}

/* Pixel filters sample offsets with their weight: Cycles' Gaussian exp(-2 (6 x / w)^2) has
 * standard deviation w / 12, the box w / sqrt(12); Blackman-Harris spans twice its width
 * (Cycles' convention) with the window's own variance, computed here by quadrature. The
 * sampling goes through a tabulated inverse distribution of 1024 steps (as Cycles', with the
 * same linear steps, which spread the outermost 1/1024 of the Gaussian over its tail: about 2%
 * more variance). */
REL_TEST(camera, pixel_filter_distributions)
{
    const double w = 1.5;
    const rel_pixel_filter kinds[3] = {REL_FILTER_BOX, REL_FILTER_GAUSSIAN,
                                       REL_FILTER_BLACKMAN_HARRIS};
    double expect[3];
    expect[0] = w * w / 12.0;
    expect[1] = (w / 12.0) * (w / 12.0);
    {
        double num = 0.0, den = 0.0, W = 2.0 * w;
        for (int i = 0; i < 100000; i++) {
            double x = -0.5 * W + W * (i + 0.5) / 100000;
            double a = 2.0 * PI * (x / W + 0.5);
            double f = 0.35875 - 0.48829 * cos(a) + 0.14128 * cos(2 * a) - 0.01168 * cos(3 * a);
            num += f * x * x;
            den += f;
        }
        expect[2] = num / den;
    }
    for (int k = 0; k < 3; k++) {
        rel_filter_table t;
        rel_filter_table_init(&t, kinds[k], w);
        double mean = 0.0, var = 0.0;
        int n = 200000;
        for (int i = 0; i < n; i++) {
            double x = rel_filter_sample(&t, (i + 0.5) / n);
            mean += x / n;
            var += x * x / n;
        }
        printf("filter %d: mean %.5f, variance %.5f (closed form %.5f)\n", (int)kinds[k], mean,
               var, expect[k]);
        CHECK_NEAR(mean, 0.0, 1e-3);
        CHECK_REL(var, expect[k], kinds[k] == REL_FILTER_GAUSSIAN ? 0.03 : 0.01);
    }
}
