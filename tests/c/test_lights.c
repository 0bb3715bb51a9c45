/* Blender's lights through rel_scene_add_light, against closed forms of the irradiance they give
 * a white Lambertian floor (radiance = E / pi), in Blender's watts as Cycles interprets them:
 * a point light of power P has intensity P / (4 pi); an area light of world area A radiance
 * P / (4 A). The camera sits at the light (lights are invisible to it and transparent) and looks
 * straight down; only direct light reaches it (one bounce, nothing else in the scene). */
#include "test.h"
#include "render_util.h"
#include "light/emitters.h"
#include "scene_kit.h"
#include "light/environment.h"

#include <math.h>
#include <string.h>

#define REL_PI_TEST 3.14159265358979323846

enum { W = 32, H = 32 };
static const double TAN_HALF = 0.25, DEPTH = 2.0;

/* Renders a floor of grey `albedo` at z = -DEPTH lit by `count` lights, from a camera at the
 * origin looking down -Z, with `bounces` bounces; f receives the image. */
static rel_result render_floor(const rel_light_desc *lights, int count, uint32_t samples,
                               uint32_t bounces, float albedo, test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(test_print_error, NULL, &ctx);
    if (r != REL_OK)
        return r;
    r = rel_scene_create(ctx, &scene);
    uint32_t white;
    rel_closure_desc lambert = {.type = REL_CLOSURE_DIFFUSE, .color = {albedo, albedo, albedo}};
    rel_material_desc md;
    rel_material_desc_default(&md);
    md.name = "white";
    md.closures = &lambert;
    md.closure_count = 1;
    if (r == REL_OK)
        r = rel_scene_add_material(scene, &md, &white);
    if (r == REL_OK)
        r = test_add_wall(scene, "floor", white, -DEPTH, 0.0);
    for (int i = 0; i < count && r == REL_OK; i++)
        r = rel_scene_add_light(scene, &lights[i], NULL);
    rel_camera_desc cam;
    test_camera_desc(&cam, TAN_HALF);
    cam.clip_start = 1e-3;
    rel_render_desc rd;
    test_render_desc(&rd, W, H);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = samples;
    rd.max_bounces = bounces;
    rd.filter = REL_FILTER_BOX;
    rd.filter_width = 1.0;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.0f;
    if (r == REL_OK && test_film_alloc(f, W, H) != 0)
        r = REL_ERROR_OUT_OF_MEMORY;
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* Renders a white floor at z = -DEPTH lit by the light, from a camera at the origin looking
 * down -Z; f receives the image. (A small sphere light is noisy under light sampling today,
 * which samples its triangles by area: point lights need more samples.) */
static rel_result render_lit_floor(const rel_light_desc *light, uint32_t samples, test_film *f)
{
    return render_floor(light, 1, samples, 1, 1.0f, f);
}

/* The cosine from straight down, and the offset on the floor, of pixel (x, y)'s centre. */
static double pixel_cos(uint32_t x, uint32_t y, double *fx, double *fy)
{
    double d[3];
    test_pixel_dir(x, y, W, H, TAN_HALF, d);
    double c = -d[2] / sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    *fx = d[0] / -d[2] * DEPTH;
    *fy = d[1] / -d[2] * DEPTH;
    return c;
}

/* Compares the central 16 x 16 pixels with the prediction E(x, y) / pi (per unit colour), in
 * blocks of 4 x 4 (a small light's noise averages out there); returns the largest relative
 * difference of a block's mean ratio to the prediction. */
static double worst_block(const test_film *f, double (*irradiance)(double fx, double fy,
                                                                     const rel_light_desc *),
                          const rel_light_desc *light)
{
    double worst = 0.0, all = 0.0;
    for (uint32_t by = H / 4; by < 3 * H / 4; by += 4)
        for (uint32_t bx = W / 4; bx < 3 * W / 4; bx += 4) {
            double ratio = 0.0;
            for (uint32_t y = by; y < by + 4; y++)
                for (uint32_t x = bx; x < bx + 4; x++) {
                    double fx, fy;
                    pixel_cos(x, y, &fx, &fy);
                    double expect = irradiance(fx, fy, light) / REL_PI_TEST;
                    for (int c = 0; c < 3; c++)
                        ratio += f->film.rgba[4 * (y * W + x) + c] / light->color[c] / expect;
                }
            ratio /= 48.0;
            all += ratio / 16.0;
            worst = fmax(worst, fabs(ratio - 1.0));
        }
    printf("mean ratio to the closed form %.4f, ", all);
    return worst;
}

/* A point light of intensity I = P / (4 pi): E = I cos(theta) / d^2 at distance d, exactly for
 * its sphere of any radius (a uniform sphere wholly above the horizon gives L pi (r/d)^2 cos). */
static double point_irradiance(double fx, double fy, const rel_light_desc *l)
{
    double d2 = fx * fx + fy * fy + DEPTH * DEPTH;
    return l->power / (4.0 * REL_PI_TEST) * (DEPTH / sqrt(d2)) / d2;
}

REL_TEST(lights, point_light_irradiance_closed_form)
{
    rel_light_desc l;
    rel_light_desc_default(&l);
    l.name = "Point";
    l.power = 50.0;
    l.radius = 0.2;
    l.color[0] = 1.0f;
    l.color[1] = 0.8f;
    l.color[2] = 0.5f;
    /* The object's scale does not size a point light (Blender's rule). */
    l.matrix_world[0] = l.matrix_world[5] = l.matrix_world[10] = 3.0;
    test_film f;
    CHECK(render_lit_floor(&l, 2048, &f) == REL_OK);
    double worst = worst_block(&f, point_irradiance, &l);
    printf("point light: largest block difference %.4f\n", worst);
    CHECK(worst < 0.02);
    test_film_free(&f);
}

/* A rectangle of half-sizes a, b and radiance L parallel to the floor at height h, centred
 * above the origin, at the floor point (x, y): the sum over its four corner rectangles of the
 * corner formula E = L/2 [A/sqrt(A^2+h^2) atan(B/sqrt(A^2+h^2)) + B/sqrt(B^2+h^2)
 * atan(A/sqrt(B^2+h^2))], signed where the point lies outside. */
static double corner(double a, double b, double h)
{
    double sa = sqrt(a * a + h * h), sb = sqrt(b * b + h * h);
    return 0.5 * (a / sa * atan(b / sa) + b / sb * atan(a / sb));
}

static double rectangle_irradiance(double fx, double fy, const rel_light_desc *l)
{
    /* The light's world sizes: size_x scaled by the matrix's x column, size_y by its y. */
    double ax = 0.5 * l->size_x * l->matrix_world[0], by = 0.5 * l->size_y * l->matrix_world[5];
    double radiance = l->power / (4.0 * (2.0 * ax) * (2.0 * by));
    double e = 0.0;
    double xs[2] = {ax - fx, ax + fx}, ys[2] = {by - fy, by + fy};
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++)
            e += corner(xs[i], ys[j], DEPTH);
    return radiance * e;
}

REL_TEST(lights, area_light_irradiance_closed_form)
{
    rel_light_desc l;
    rel_light_desc_default(&l);
    l.name = "Panel";
    l.type = REL_LIGHT_AREA;
    l.shape = REL_LIGHT_RECTANGLE;
    l.power = 200.0;
    l.size_x = 0.5;
    l.size_y = 0.8;
    l.matrix_world[0] = 2.0; /* scaled along x: 1 x 0.8 in the world */
    test_film f;
    CHECK(render_lit_floor(&l, 256, &f) == REL_OK);
    double worst = worst_block(&f, rectangle_irradiance, &l);
    printf("rectangular area light: largest block difference %.4f\n", worst);
    CHECK(worst < 0.02);
    test_film_free(&f);
}

/* A disk of radius R and radiance L, centred above: E = L pi R^2 / (R^2 + h^2) below its
 * centre. */
REL_TEST(lights, disk_light_irradiance_below_centre)
{
    rel_light_desc l;
    rel_light_desc_default(&l);
    l.name = "Disk";
    l.type = REL_LIGHT_AREA;
    l.shape = REL_LIGHT_ELLIPSE;
    l.power = 100.0;
    l.size_x = l.size_y = 1.2;
    test_film f;
    CHECK(render_lit_floor(&l, 256, &f) == REL_OK);
    double r = 0.6, radiance = l.power / (4.0 * REL_PI_TEST * r * r);
    double expect = radiance * REL_PI_TEST * r * r / (r * r + DEPTH * DEPTH) / REL_PI_TEST;
    double mean = 0.0;
    for (uint32_t y = H / 2 - 1; y <= H / 2; y++)
        for (uint32_t x = W / 2 - 1; x <= W / 2; x++)
            mean += f.film.rgba[4 * (y * W + x)] / 4.0;
    printf("disk light: below centre %.5f, closed form %.5f\n", mean, expect);
    CHECK_REL(mean, expect, 0.01);
    test_film_free(&f);
}

/* A spot light lights its cone like a point light of its power, and nothing outside it. */
REL_TEST(lights, spot_light_cone)
{
    rel_light_desc l;
    rel_light_desc_default(&l);
    l.name = "Spot";
    l.type = REL_LIGHT_SPOT;
    l.power = 50.0;
    l.radius = 0.02;
    l.spot_angle = 2.0 * atan(0.3 / DEPTH); /* the cone meets the floor at radius 0.3 */
    l.spot_blend = 0.0;
    test_film f;
    CHECK(render_lit_floor(&l, 256, &f) == REL_OK);
    int inside = 0, outside = 0;
    double ratio = 0.0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            double fx, fy, c = pixel_cos(x, y, &fx, &fy);
            double rho = sqrt(fx * fx + fy * fy), v = f.film.rgba[4 * (y * W + x)];
            if (rho < 0.25) {
                /* Inside, the cone's attenuation is the cosine to its axis: Cycles' profile. */
                ratio += v / (point_irradiance(fx, fy, &l) * c / REL_PI_TEST);
                inside++;
            } else if (rho > 0.36) {
                CHECK(v == 0.0f);
                outside++;
            }
        }
    CHECK(inside > 20 && outside > 200);
    ratio /= inside;
    printf("spot light: mean ratio inside the cone %.4f over %d pixels\n", ratio, inside);
    CHECK_NEAR(ratio, 1.0, 0.02);
    test_film_free(&f);
}

REL_TEST(lights, errors_name_the_light)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    rel_light_desc l;
    rel_light_desc_default(&l);
    l.name = "Lamp";
    l.power = -1.0;
    CHECK(rel_scene_add_light(scene, &l, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Lamp") != NULL && strstr(e.last, "power") != NULL);
    rel_light_desc_default(&l);
    l.name = "Flat";
    l.type = REL_LIGHT_AREA;
    l.matrix_world[5] = 0.0; /* scaled to nothing along y */
    CHECK(rel_scene_add_light(scene, &l, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Flat") != NULL && strstr(e.last, "area") != NULL);
    rel_light_desc_default(&l);
    l.name = "Odd";
    l.type = (rel_light_type)7;
    CHECK(rel_scene_add_light(scene, &l, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Odd") != NULL);
    rel_light_desc_default(&l);
    l.name = "Fast";
    l.velocity[0] = 1.0;
    CHECK(rel_scene_add_light(scene, &l, NULL) == REL_ERROR_SUPERLUMINAL);
    CHECK(strstr(e.last, "Fast") != NULL);
    rel_light_desc_default(&l);
    l.name = "Cone";
    l.type = REL_LIGHT_SPOT;
    l.spot_angle = 4.0;
    CHECK(rel_scene_add_light(scene, &l, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Cone") != NULL && strstr(e.last, "spot") != NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Renders the floor (albedo 0.8) lit by a square area light 1.5 above it (facing down), with
 * `dark` black point lights stacked between them on the axis: f receives the image. */
static rel_result render_floor_through_dark_lights(int dark, uint32_t bounces, test_film *f)
{
    rel_light_desc lights[13];
    rel_light_desc_default(&lights[0]);
    lights[0].name = "Panel";
    lights[0].type = REL_LIGHT_AREA;
    lights[0].size_x = lights[0].size_y = 0.6;
    lights[0].power = 30.0;
    lights[0].matrix_world[11] = -0.5;
    for (int i = 1; i <= dark && i < 13; i++) {
        rel_light_desc_default(&lights[i]);
        lights[i].name = "Dark";
        lights[i].power = 0.0;
        lights[i].radius = 0.04;
        lights[i].matrix_world[11] = -0.6 - 0.1 * (i - 1);
    }
    return render_floor(lights, 1 + (dark < 12 ? dark : 12), 64, bounces, 0.8f, f);
}

/* Lights hide nothing, cast no shadow and take no bounce, however many a ray crosses: twelve
 * black point lights stacked under an area light (24 crossings for a ray along the axis: camera
 * rays and shadow rays used to give up after 16) change the floor's image by nothing, with
 * direct light only and with a bounce. */
REL_TEST(lights, dark_lights_neither_shadow_nor_use_up_bounces)
{
    for (uint32_t bounces = 0; bounces <= 1; bounces++) {
        test_film plain, crowded;
        CHECK(render_floor_through_dark_lights(0, bounces, &plain) == REL_OK);
        CHECK(render_floor_through_dark_lights(12, bounces, &crowded) == REL_OK);
        double a[3], b[3];
        test_film_mean(&plain, a);
        test_film_mean(&crowded, b);
        /* The floor's centre, under the stack, and the whole image. */
        double ca = 0.0, cb = 0.0;
        for (uint32_t y = W / 2 - 2; y < W / 2 + 2; y++)
            for (uint32_t x = W / 2 - 2; x < W / 2 + 2; x++) {
                ca += plain.film.rgba[4 * (y * W + x)];
                cb += crowded.film.rgba[4 * (y * W + x)];
            }
        printf("dark lights, %u bounces: mean %.6f vs %.6f, centre %.6f vs %.6f\n", bounces,
               a[0], b[0], ca / 16, cb / 16);
        CHECK(a[0] > 0.01);
        CHECK_REL(b[0], a[0], 1e-4);
        CHECK_REL(cb, ca, 1e-4);
        test_film_free(&plain);
        test_film_free(&crowded);
    }
}

static double uniform01(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

/* The World's light distribution: its density integrates to 1 over the sphere, the density of a
 * drawn direction is the one the sampler reports, and the draws fall into the image's cells in
 * proportion to luminance times solid angle (chi-square). */
REL_TEST(lights, environment_distribution_matches_its_density)
{
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(NULL, NULL, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    enum { IW = 16, IH = 8 };
    float img[IW * IH * 4];
    for (int y = 0; y < IH; y++)
        for (int x = 0; x < IW; x++) {
            float v = 0.2f + 0.1f * (float)x + (x == 5 && y == 6 ? 40.0f : 0.0f);
            float *t = img + 4 * (y * IW + x);
            t[0] = v;
            t[1] = 0.5f * v;
            t[2] = 0.1f;
            t[3] = 1.0f;
        }
    uint32_t index;
    CHECK(rel_scene_add_image(scene, "Sky", img, IW, IH, 0, &index) == REL_OK);
    rel_render_desc rd;
    test_render_desc(&rd, 4, 4);
    rd.background[0] = rd.background[1] = rd.background[2] = 1.0f;
    rd.background_image = index + 1;
    rel_environment env;
    CHECK(rel_environment_build(&env, scene, &rd) == REL_OK);
    /* Four cells per texel each way: the distribution follows the bilinear lookup. */
    CHECK(env.enabled && env.width == 4 * IW && env.height == 4 * IH);
    const uint32_t EW = env.width, EH = env.height;
    /* The density over the sphere, by quadrature in (z, phi). */
    double total = 0.0;
    const int n = 400;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < 2 * n; j++) {
            double z = -1.0 + 2.0 * (i + 0.5) / n, phi = REL_PI * (j + 0.5) / n;
            double s = sqrt(1.0 - z * z);
            total += rel_environment_pdf(&env, rel_v3(s * cos(phi), s * sin(phi), z)) *
                     (2.0 / n) * (REL_PI / n);
        }
    CHECK_NEAR(total, 1.0, 5e-3); /* (the quadrature's cells straddle the spike's edges) */
    /* Draws: their reported density is the density of where they land, and the cells are hit
     * in proportion. */
    uint64_t seed = 99;
    static int hits[16 * IW * IH];
    memset(hits, 0, sizeof hits);
    const int draws = 200000;
    for (int k = 0; k < draws; k++) {
        double p;
        rel_vec3 d = rel_environment_sample(&env, uniform01(&seed), uniform01(&seed), &p);
        CHECK_REL(p, rel_environment_pdf(&env, d), 1e-9);
        double u = 0.5 - atan2(d.y, d.x) / (2.0 * REL_PI), v = 0.5 + asin(d.z) / REL_PI;
        u -= floor(u);
        uint32_t cx = (uint32_t)(u * EW), cy = (uint32_t)(v * EH);
        hits[(cy < EH ? cy : EH - 1) * EW + (cx < EW ? cx : EW - 1)]++;
    }
    double chi2 = 0.0;
    for (uint32_t y = 0; y < EH; y++) {
        double z0 = sin(REL_PI * ((double)y / EH - 0.5)), z1 = sin(REL_PI * ((double)(y + 1) / EH - 0.5));
        for (uint32_t x = 0; x < EW; x++) {
            double expect = draws * env.density[y * EW + x] * (2.0 * REL_PI / EW) * (z1 - z0);
            double d = hits[y * EW + x] - expect;
            chi2 += expect > 0.0 ? d * d / expect : 0.0;
        }
    }
    double dof = EW * EH - 1.0;
    printf("environment: integral %.5f, chi-square %.1f over %u cells\n", total, chi2, EW * EH);
    CHECK(chi2 < dof + 4.0 * sqrt(2.0 * dof)); /* about the 0.9999 quantile */
    rel_environment_release(&env);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* The emitters the sampler tests draw from: a 2 x 1 rectangle in z = 0, lit side up, and a
 * triangle in z = 0 of edges (2, 0, 0) and (0.5, 1.5, 0). */
static rel_emitter test_rectangle(void)
{
    rel_emitter rect;
    memset(&rect, 0, sizeof rect);
    rect.kind = REL_EMITTER_RECTANGLE;
    rect.p0 = rel_v3(-1.0, -0.5, 0.0);
    rect.e1 = rel_v3(2.0, 0.0, 0.0);
    rect.e2 = rel_v3(0.0, 1.0, 0.0);
    rect.normal = rel_v3(0.0, 0.0, 1.0);
    rect.area = 2.0;
    return rect;
}

static rel_emitter test_triangle(void)
{
    rel_emitter tri;
    memset(&tri, 0, sizeof tri);
    tri.kind = REL_EMITTER_TRIANGLE;
    tri.p0 = rel_v3(0.0, 0.0, 0.0);
    tri.e1 = rel_v3(2.0, 0.0, 0.0);
    tri.e2 = rel_v3(0.5, 1.5, 0.0);
    tri.normal = rel_v3(0.0, 0.0, 1.0);
    tri.area = 1.5;
    return tri;
}

/* The emitter samplers against closed forms: from points all round a sphere light and a
 * rectangle light (near, far, grazing, tiny), the mean of cos / pdf over drawn points is the
 * form-factor integral of a receiver there (the integral of the cosine to its normal over the
 * solid angle the light fills), every drawn point lies on the light, and the density reported
 * with it is the density rel_emitter_pdf gives for it (what MIS weighs bounce hits by). */
static double sample_form_factor(const rel_emitter *em, rel_vec3 x, rel_vec3 n, int draws,
                                 uint64_t *seed, double *worst_on, double *worst_pdf)
{
    double sum = 0.0;
    for (int k = 0; k < draws; k++) {
        rel_vec3 y;
        double p;
        float u, v;
        if (!rel_emitter_sample(em, x, uniform01(seed), uniform01(seed), &y, &p, &u, &v))
            continue;
        double off;
        if (em->kind == REL_EMITTER_SPHERE) {
            off = fabs(rel_v3_length(rel_v3_sub(y, em->p0)) - em->radius) / em->radius;
        } else if (em->kind == REL_EMITTER_TRIANGLE) {
            /* The point its barycentrics name, and those inside the triangle. */
            rel_vec3 at = rel_v3_madd(rel_v3_madd(em->p0, em->e1, u), em->e2, v);
            off = rel_v3_length(rel_v3_sub(at, y)) / rel_v3_length(em->e1) +
                  fmax(0.0, -u) + fmax(0.0, -v) + fmax(0.0, u + v - 1.0 - 1e-7);
        } else {
            rel_vec3 q = rel_v3_sub(y, em->p0);
            double a = rel_v3_dot(q, em->e1) / rel_v3_dot(em->e1, em->e1);
            double b = rel_v3_dot(q, em->e2) / rel_v3_dot(em->e2, em->e2);
            off = fabs(rel_v3_dot(q, em->normal)) / rel_v3_length(em->e1) +
                  fmax(0.0, fmax(-a, a - 1.0)) + fmax(0.0, fmax(-b, b - 1.0));
        }
        *worst_on = fmax(*worst_on, off);
        *worst_pdf = fmax(*worst_pdf, fabs(rel_emitter_pdf(em, x, y) / p - 1.0));
        rel_vec3 d = rel_v3_normalize(rel_v3_sub(y, x));
        sum += fmax(0.0, rel_v3_dot(d, n)) / p;
    }
    return sum / draws;
}

REL_TEST(lights, emitter_samplers_integrate_the_form_factor)
{
    uint64_t seed = 5;
    double worst_on = 0.0, worst_pdf = 0.0, worst = 0.0;
    /* A sphere of radius r at the origin, seen from distance d along a direction at angle b to
     * the receiver's normal (the sphere wholly above the receiver's horizon): pi (r/d)^2 cos b. */
    rel_emitter sphere;
    memset(&sphere, 0, sizeof sphere);
    sphere.kind = REL_EMITTER_SPHERE;
    sphere.radius = 0.3;
    sphere.area = 4.0 * REL_PI_TEST * 0.09;
    const double dists[] = {0.31, 0.5, 3.0, 4000.0};
    for (int i = 0; i < 4; i++) {
        double d = dists[i], b = 0.2 + 0.3 * i;
        rel_vec3 x = rel_v3(d * 0.6, -d * 0.8, 0.0);
        rel_vec3 to = rel_v3_normalize(rel_v3_scale(x, -1.0)), side = rel_v3(0.0, 0.0, 1.0);
        rel_vec3 n = rel_v3_add(rel_v3_scale(to, cos(b)), rel_v3_scale(side, sin(b)));
        double expect = REL_PI_TEST * (0.09 / (d * d)) * cos(b);
        if (asin(0.3 / d) + b >= 0.5 * REL_PI_TEST)
            continue; /* (part of it below the horizon: no simple closed form) */
        double got = sample_form_factor(&sphere, x, n, 200000, &seed, &worst_on, &worst_pdf);
        printf("sphere from %g: %.6g, closed form %.6g\n", d, got, expect);
        worst = fmax(worst, fabs(got / expect - 1.0));
    }
    /* Inside the sphere nothing is drawn (its lit side faces away). */
    rel_vec3 y;
    double p;
    float u, v;
    CHECK(!rel_emitter_sample(&sphere, rel_v3(0.1, 0.0, 0.0), 0.5, 0.5, &y, &p, &u, &v));
    CHECK(rel_emitter_pdf(&sphere, rel_v3(0.1, 0.0, 0.0), rel_v3(0.3, 0.0, 0.0)) == 0.0);
    /* A 2 x 1 rectangle in z = 0 lit side up, over receivers facing it at height h: the corner
     * formula of the area-light test, over the four corner rectangles about the foot point. */
    const rel_emitter rect = test_rectangle();
    const double spots[][3] = {{0.0, 0.0, 0.05}, {0.3, 0.2, 1.0}, {2.5, -1.0, 0.7},
                               {0.2, 0.1, 30.0}, {0.0, 0.0, 900.0}};
    for (int i = 0; i < 5; i++) {
        double fx = spots[i][0], fy = spots[i][1], h = spots[i][2];
        double xs[2] = {1.0 - fx, 1.0 + fx}, ys[2] = {0.5 - fy, 0.5 + fy}, e = 0.0;
        for (int a = 0; a < 2; a++)
            for (int b = 0; b < 2; b++)
                e += corner(xs[a], ys[b], h); /* (signed: odd in each side) */
        double expect = e;
        double got = sample_form_factor(&rect, rel_v3(fx, fy, h), rel_v3(0.0, 0.0, -1.0), 200000,
                                        &seed, &worst_on, &worst_pdf);
        printf("rectangle from (%g, %g, %g): %.6g, closed form %.6g\n", fx, fy, h, got, expect);
        worst = fmax(worst, fabs(got / expect - 1.0));
    }
    /* A triangle of an emissive mesh, over receivers facing it: Lambert's formula for a
     * polygon, half the sum over its edges of the edge's angle times the cosine between the
     * receiver's normal and the normal of the plane through the edge and the receiver. Near
     * it (closer to its plane than its longest edge) it is drawn as a spherical triangle. */
    const rel_emitter tri = test_triangle();
    const double tspots[][3] = {{0.8, 0.5, 0.02}, {0.8, 0.5, 1.0}, {3.0, -1.0, 0.7},
                                {0.5, 0.5, 1.9}, {0.5, 0.5, 30.0}, {1.0, 0.3, -0.5}};
    for (int i = 0; i < 6; i++) {
        rel_vec3 x = rel_v3(tspots[i][0], tspots[i][1], tspots[i][2]);
        rel_vec3 n = rel_v3(0.0, 0.0, x.z > 0.0 ? -1.0 : 1.0);
        rel_vec3 r[3] = {rel_v3_sub(tri.p0, x), rel_v3_sub(rel_v3_add(tri.p0, tri.e1), x),
                         rel_v3_sub(rel_v3_add(tri.p0, tri.e2), x)};
        double e = 0.0;
        for (int k = 0; k < 3; k++) {
            rel_vec3 a = rel_v3_normalize(r[k]), b = rel_v3_normalize(r[(k + 1) % 3]);
            double theta = acos(fmax(-1.0, fmin(1.0, rel_v3_dot(a, b))));
            e += 0.5 * theta * rel_v3_dot(n, rel_v3_normalize(rel_v3_cross(a, b)));
        }
        double expect = fabs(e);
        double got = sample_form_factor(&tri, x, n, 200000, &seed, &worst_on, &worst_pdf);
        printf("triangle from (%g, %g, %g): %.6g, closed form %.6g\n", x.x, x.y, x.z, got,
               expect);
        worst = fmax(worst, fabs(got / expect - 1.0));
    }
    /* Where it pays: just above the triangle, the estimate's variance by spherical triangle
     * is a small fraction of drawing by area's (1/r^2 has a spike there). */
    {
        rel_vec3 x = rel_v3(0.8, 0.5, 0.02);
        double m[2] = {0.0, 0.0}, m2[2] = {0.0, 0.0};
        const int draws = 100000;
        for (int k = 0; k < draws; k++) {
            double u1 = uniform01(&seed), u2 = uniform01(&seed), su = sqrt(u1), pdf;
            rel_vec3 ya = rel_v3_madd(rel_v3_madd(tri.p0, tri.e1, 1.0 - su), tri.e2, su * u2);
            rel_vec3 da = rel_v3_sub(ya, x), ys;
            float fu, fv;
            double r2 = rel_v3_dot(da, da), c = -da.z / sqrt(r2);
            double f[2] = {c * c * tri.area / r2, 0.0};
            if (rel_emitter_sample(&tri, x, u1, u2, &ys, &pdf, &fu, &fv))
                f[1] = -rel_v3_normalize(rel_v3_sub(ys, x)).z / pdf;
            for (int j = 0; j < 2; j++) {
                m[j] += f[j] / draws;
                m2[j] += f[j] * f[j] / draws;
            }
        }
        double var_area = m2[0] - m[0] * m[0], var_sph = m2[1] - m[1] * m[1];
        printf("just above the triangle: variance by area %.4g, by spherical triangle %.4g\n",
               var_area, var_sph);
        CHECK(var_sph < 0.05 * var_area);
    }
    /* Behind its lit side a rectangle light gives nothing. */
    CHECK(!rel_emitter_sample(&rect, rel_v3(0.0, 0.0, -1.0), 0.5, 0.5, &y, &p, &u, &v));
    CHECK(rel_emitter_pdf(&rect, rel_v3(0.0, 0.0, -1.0), rel_v3(0.0, 0.0, 0.0)) == 0.0);
    printf("emitter samplers: worst form factor %.2e, point off the light %.2e, density "
           "mismatch %.2e\n", worst, worst_on, worst_pdf);
    CHECK(worst < 0.003);
    CHECK(worst_on < 1e-6);
    CHECK(worst_pdf < 1e-6);
}

/* The solid angle of triangle a, b, c seen from x (Van Oosterom and Strackee 1983). */
static double triangle_solid_angle(rel_vec3 x, rel_vec3 a, rel_vec3 b, rel_vec3 c)
{
    rel_vec3 ra = rel_v3_sub(a, x), rb = rel_v3_sub(b, x), rc = rel_v3_sub(c, x);
    double la = rel_v3_length(ra), lb = rel_v3_length(rb), lc = rel_v3_length(rc);
    double num = fabs(rel_v3_dot(ra, rel_v3_cross(rb, rc)));
    double den = la * lb * lc + rel_v3_dot(ra, rb) * lc + rel_v3_dot(ra, rc) * lb +
                 rel_v3_dot(rb, rc) * la;
    return 2.0 * atan2(num, den);
}

enum { CHI_DRAWS = 100000, CHI_GRID = 8, CHI_TRI = 6 };

/* Chi-square of a flat emitter's draws from x over cells of its surface: a rectangle's
 * CHI_GRID x CHI_GRID cells, a triangle's CHI_TRI^2 sub-triangles. Each cell expects the
 * draws' share that the sampler's density integrates to over it: its solid angle over the
 * emitter's where the sampler draws by solid angle (its reported density is the same
 * everywhere), its area over the emitter's where it draws by area. *cells receives the count. */
static double flat_chi_square(const rel_emitter *em, rel_vec3 x, uint64_t *seed, int *cells)
{
    /* (a triangle's cells: (i, j, upward or downward) for i + j < CHI_TRI, some unused) */
    static int hits[2 * CHI_GRID * CHI_GRID];
    static double expect[2 * CHI_GRID * CHI_GRID];
    int tri = em->kind == REL_EMITTER_TRIANGLE;
    int n = tri ? 2 * CHI_TRI * CHI_TRI : CHI_GRID * CHI_GRID;
    memset(hits, 0, sizeof hits);
    double p_first = 0.0, p_spread = 0.0;
    for (int k = 0; k < CHI_DRAWS; k++) {
        rel_vec3 y;
        double p;
        float u, v;
        if (!rel_emitter_sample(em, x, uniform01(seed), uniform01(seed), &y, &p, &u, &v))
            continue;
        if (k == 0)
            p_first = p;
        p_spread = fmax(p_spread, fabs(p / p_first - 1.0));
        rel_vec3 q = rel_v3_sub(y, em->p0);
        int cell;
        if (tri) {
            double b1 = u * CHI_TRI, b2 = v * CHI_TRI;
            int i = (int)fmin(b1, CHI_TRI - 1), j = (int)fmin(b2, CHI_TRI - 1);
            int down = (b1 - i) + (b2 - j) >= 1.0;
            cell = 2 * (i * CHI_TRI + j) + down;
        } else {
            double a = rel_v3_dot(q, em->e1) / rel_v3_dot(em->e1, em->e1);
            double b = rel_v3_dot(q, em->e2) / rel_v3_dot(em->e2, em->e2);
            int i = (int)fmin(fmax(a * CHI_GRID, 0.0), CHI_GRID - 1);
            int j = (int)fmin(fmax(b * CHI_GRID, 0.0), CHI_GRID - 1);
            cell = i * CHI_GRID + j;
        }
        hits[cell < n ? cell : n - 1]++;
    }
    /* By solid angle (a constant density) or by area. */
    int by_angle = p_spread < 1e-9;
    double total = 0.0;
    for (int c = 0; c < n; c++)
        expect[c] = 0.0;
    if (tri) {
        for (int i = 0; i < CHI_TRI; i++)
            for (int j = 0; i + j < CHI_TRI; j++)
                for (int down = 0; down < 2; down++) {
                    if (down && i + j > CHI_TRI - 2)
                        continue;
                    double c0[2] = {i + (double)down, (double)j}, c1[2] = {i + 1.0, j + (double)down},
                           c2[2] = {(double)i, j + 1.0};
                    rel_vec3 pts[3];
                    const double *cs[3] = {c0, c1, c2};
                    for (int k = 0; k < 3; k++)
                        pts[k] = rel_v3_madd(rel_v3_madd(em->p0, em->e1, cs[k][0] / CHI_TRI),
                                             em->e2, cs[k][1] / CHI_TRI);
                    int cell = 2 * (i * CHI_TRI + j) + down;
                    expect[cell] = by_angle ? triangle_solid_angle(x, pts[0], pts[1], pts[2])
                                            : 1.0;
                }
    } else {
        for (int i = 0; i < CHI_GRID; i++)
            for (int j = 0; j < CHI_GRID; j++) {
                rel_vec3 c00 = rel_v3_madd(rel_v3_madd(em->p0, em->e1, (double)i / CHI_GRID),
                                           em->e2, (double)j / CHI_GRID);
                rel_vec3 c10 = rel_v3_madd(c00, em->e1, 1.0 / CHI_GRID);
                rel_vec3 c01 = rel_v3_madd(c00, em->e2, 1.0 / CHI_GRID);
                rel_vec3 c11 = rel_v3_madd(c10, em->e2, 1.0 / CHI_GRID);
                expect[i * CHI_GRID + j] =
                    by_angle ? triangle_solid_angle(x, c00, c10, c11) +
                                   triangle_solid_angle(x, c00, c11, c01)
                             : 1.0;
            }
    }
    for (int c = 0; c < n; c++)
        total += expect[c];
    double chi2 = 0.0;
    *cells = 0;
    for (int c = 0; c < n; c++) {
        if (!(expect[c] > 0.0)) {
            chi2 += hits[c] > 0 ? INFINITY : 0.0; /* (a draw off the emitter's cells) */
            continue;
        }
        double e = CHI_DRAWS * expect[c] / total, d = hits[c] - e;
        chi2 += d * d / e;
        ++*cells;
    }
    return chi2;
}

/* Chi-square tests of the shape samplers against their densities: a sphere light's draws over
 * cells of its cone (uniform in 1 - cos and in azimuth), and rectangle and triangle draws over
 * cells of their surfaces, from near (by solid angle) and far (a rectangle still by solid
 * angle at 30, by area at 900; a triangle by area at 30). */
REL_TEST(lights, shape_samplers_chi_square)
{
    uint64_t seed = 41;
    double worst = 0.0;
    rel_emitter sphere;
    memset(&sphere, 0, sizeof sphere);
    sphere.kind = REL_EMITTER_SPHERE;
    sphere.radius = 0.3;
    const double dists[] = {0.32, 3.0};
    for (int t = 0; t < 2; t++) {
        rel_vec3 x = rel_v3(dists[t] * 0.6, -dists[t] * 0.8, 0.0);
        rel_vec3 w = rel_v3_normalize(rel_v3_scale(x, -1.0)), a = rel_v3(0.0, 0.0, 1.0);
        rel_vec3 b = rel_v3_cross(w, a);
        double cos_max = sqrt(1.0 - 0.09 / (dists[t] * dists[t]));
        static int hits[CHI_GRID * CHI_GRID];
        memset(hits, 0, sizeof hits);
        for (int k = 0; k < CHI_DRAWS; k++) {
            rel_vec3 y;
            double p;
            float u, v;
            CHECK(rel_emitter_sample(&sphere, x, uniform01(&seed), uniform01(&seed), &y, &p, &u,
                                     &v));
            rel_vec3 d = rel_v3_normalize(rel_v3_sub(y, x));
            double s = (1.0 - rel_v3_dot(d, w)) / (1.0 - cos_max);
            double phi = atan2(rel_v3_dot(d, b), rel_v3_dot(d, a)) / (2.0 * REL_PI_TEST) + 0.5;
            int i = (int)fmin(fmax(s * CHI_GRID, 0.0), CHI_GRID - 1);
            int j = (int)fmin(fmax(phi * CHI_GRID, 0.0), CHI_GRID - 1);
            hits[i * CHI_GRID + j]++;
        }
        double chi2 = 0.0, e = (double)CHI_DRAWS / (CHI_GRID * CHI_GRID);
        for (int c = 0; c < CHI_GRID * CHI_GRID; c++)
            chi2 += (hits[c] - e) * (hits[c] - e) / e;
        printf("sphere from %g: chi-square %.1f over %d cells\n", dists[t], chi2,
               CHI_GRID * CHI_GRID);
        worst = fmax(worst, chi2 / (CHI_GRID * CHI_GRID - 1));
        CHECK(chi2 < 115.0); /* 63 degrees of freedom: the 0.9999 quantile is about 111 */
    }
    const rel_emitter rect = test_rectangle();
    const double rspots[][3] = {{0.3, 0.2, 0.05}, {2.5, -1.0, 0.7}, {0.2, 0.1, 30.0},
                                {0.0, 0.0, 900.0}};
    for (int t = 0; t < 4; t++) {
        int cells;
        double chi2 = flat_chi_square(&rect, rel_v3(rspots[t][0], rspots[t][1], rspots[t][2]),
                                      &seed, &cells);
        printf("rectangle from (%g, %g, %g): chi-square %.1f over %d cells\n", rspots[t][0],
               rspots[t][1], rspots[t][2], chi2, cells);
        CHECK(chi2 < 115.0);
    }
    const rel_emitter tri = test_triangle();
    const double tspots[][3] = {{0.8, 0.5, 0.02}, {3.0, -1.0, 0.7}, {0.5, 0.5, 30.0}};
    for (int t = 0; t < 3; t++) {
        int cells;
        double chi2 = flat_chi_square(&tri, rel_v3(tspots[t][0], tspots[t][1], tspots[t][2]),
                                      &seed, &cells);
        printf("triangle from (%g, %g, %g): chi-square %.1f over %d cells\n", tspots[t][0],
               tspots[t][1], tspots[t][2], chi2, cells);
        CHECK(chi2 < 75.0); /* 35 degrees of freedom: the 0.9999 quantile is about 71 */
    }
    printf("shape samplers: sphere cells' worst chi-square per degree of freedom %.2f\n",
           worst);
}

/* The light tree: from shading points near single lights, between them and far off, the
 * probabilities of picking every emitter (two motion groups: 60 lights at rest, 40 moving at
 * 0.5c, and an emissive mesh's triangles) sum to 1, each pick reports the probability that
 * rel_lights_prob gives the same emitter (what MIS weighs bounce hits by), the picks fall on the
 * emitters in those proportions (chi-square), and a light beside the shading point is picked far
 * more often than by power alone. */
REL_TEST(lights, light_tree_picks_match_their_probabilities)
{
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_print_error, NULL, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    uint64_t seed = 17;
    for (int i = 0; i < 100; i++) {
        rel_light_desc l;
        rel_light_desc_default(&l);
        l.name = "Bulb";
        l.radius = 0.02 + 0.05 * uniform01(&seed);
        l.power = 10.0 + 90.0 * uniform01(&seed);
        l.matrix_world[3] = -10.0 + 20.0 * uniform01(&seed);
        l.matrix_world[7] = -10.0 + 20.0 * uniform01(&seed);
        l.matrix_world[11] = 0.3 + 1.2 * uniform01(&seed);
        if (i >= 60)
            l.velocity[0] = 0.5;
        CHECK(rel_scene_add_light(scene, &l, NULL) == REL_OK);
    }
    uint32_t glow;
    rel_material_desc gm = {.name = "glow", .emission = {2.0f, 1.0f, 0.5f}, .ior = 1.45f};
    CHECK(rel_scene_add_material(scene, &gm, &glow) == REL_OK);
    rel_mesh_desc strip;
    const double c[3] = {0.0, 3.0, 2.0};
    scene_kit_checkered_cube(&strip, c, 0.4, 1, glow, glow);
    strip.name = "Glow";
    CHECK(rel_scene_add_mesh(scene, &strip, NULL) == REL_OK);
    scene_kit_mesh_free(&strip);
    CHECK(rel_accel_prepare(scene) == REL_OK);
    rel_lights lights;
    CHECK(rel_lights_build(&lights, scene, 0) == REL_OK);
    CHECK(lights.count == 100 + 12 && lights.lit_count == 2);
    const rel_vec3 spots[] = {rel_v3(0.0, 0.0, 0.0), rel_v3(5.0, -3.0, 0.5),
                              rel_v3(0.0, 3.0, 2.5), rel_v3(300.0, 40.0, 20.0)};
    double worst_sum = 0.0, worst_report = 0.0, worst_chi = 0.0, best_gain = 0.0;
    static int hits[112];
    for (int s = 0; s < 4; s++) {
        /* (The same coordinates stand for the point in both groups: this checks that picks and
         * probabilities agree, not where the groups are.) */
        rel_vec3 x = spots[s];
        double sum = 0.0, prob[112];
        for (uint32_t e = 0; e < lights.count; e++) {
            rel_emitter em;
            const rel_emitter *le = &lights.emitters[e];
            prob[e] = rel_lights_prob(&lights, scene, le->mesh, le->prim, 0, x, &em);
            sum += prob[e];
        }
        worst_sum = fmax(worst_sum, fabs(sum - 1.0));
        memset(hits, 0, sizeof hits);
        const int draws = 100000;
        for (int k = 0; k < draws; k++) {
            double xi = uniform01(&seed), pg, pt;
            uint32_t g = rel_lights_pick_group(&lights, &xi, &pg);
            const rel_emitter *em = rel_lights_pick(&lights, g, x, xi, &pt);
            uint32_t e = (uint32_t)(em - lights.emitters);
            worst_report = fmax(worst_report, fabs(pg * pt / prob[e] - 1.0));
            hits[e]++;
        }
        double chi2 = 0.0;
        for (uint32_t e = 0; e < lights.count; e++) {
            double expect = draws * prob[e], d = hits[e] - expect;
            chi2 += expect > 0.0 ? d * d / expect : 0.0;
        }
        worst_chi = fmax(worst_chi, chi2);
        /* The emitter nearest the point: how much more often than by power alone. */
        uint32_t near = 0;
        double nd = INFINITY;
        for (uint32_t e = 0; e < lights.count; e++) {
            double d = rel_v3_length(rel_v3_sub(lights.emitters[e].p0, x));
            if (d < nd) {
                nd = d;
                near = e;
            }
        }
        double gain = prob[near] / (lights.emitters[near].weight / lights.total);
        if (s < 2)
            best_gain = fmax(best_gain, gain);
        printf("light tree from (%g, %g, %g): probabilities sum to %.12f, chi-square %.1f over "
               "%u emitters, nearest emitter picked %.1fx as often as by power\n", x.x, x.y, x.z,
               sum, chi2, lights.count, gain);
    }
    CHECK(worst_sum < 1e-9);
    CHECK(worst_report < 1e-9);
    CHECK(worst_chi < 180.0); /* 111 degrees of freedom: the 0.9999 quantile is about 170 */
    CHECK(best_gain > 5.0);
    rel_lights_release(&lights);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* The light tree knows which way lights face: from below a row of area lights (rectangles) and
 * disk lights (one-sided triangles) of equal power, half facing down and half up, the ones
 * facing up (which cannot light the point) are picked far less often than by power alone;
 * probabilities still sum to 1 and match the picks, and from above the roles swap. */
REL_TEST(lights, light_tree_knows_where_lights_face)
{
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_print_error, NULL, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    for (int i = 0; i < 24; i++) {
        rel_light_desc l;
        rel_light_desc_default(&l);
        l.name = i % 2 ? "Up" : "Down";
        l.type = REL_LIGHT_AREA;
        l.shape = i < 12 ? REL_LIGHT_RECTANGLE : REL_LIGHT_ELLIPSE;
        l.power = 100.0;
        l.size_x = l.size_y = 0.4;
        l.matrix_world[3] = -6.0 + 0.5 * i;
        l.matrix_world[11] = 3.0;
        if (i % 2) {
            /* Turned half a turn about x: it emits up (+z). */
            l.matrix_world[5] = -1.0;
            l.matrix_world[10] = -1.0;
        }
        CHECK(rel_scene_add_light(scene, &l, NULL) == REL_OK);
    }
    CHECK(rel_accel_prepare(scene) == REL_OK);
    rel_lights lights;
    CHECK(rel_lights_build(&lights, scene, 0) == REL_OK);
    uint64_t seed = 23;
    const rel_vec3 spots[2] = {rel_v3(0.3, 0.2, 0.0), rel_v3(-0.4, 0.1, 6.0)};
    for (int s = 0; s < 2; s++) {
        /* (world coordinates into the lights' group's: at rest, the lab's less its origin) */
        rel_vec3 x = rel_v3_sub(spots[s], scene->accel->groups[0].frame.origin.x);
        double sum = 0.0, wrong_way = 0.0, wrong_power = 0.0, worst_report = 0.0;
        static double prob[1024];
        CHECK(lights.count <= 1024);
        for (uint32_t e = 0; e < lights.count && e < 1024; e++) {
            rel_emitter em;
            const rel_emitter *le = &lights.emitters[e];
            prob[e] = rel_lights_prob(&lights, scene, le->mesh, le->prim, 0, x, &em);
            sum += prob[e];
            /* Which way it shines: down for the even lights, up for the odd. */
            int up = strcmp(scene->meshes[le->mesh].name, "Up") == 0;
            if (up == (s == 0)) {
                wrong_way += prob[e];
                wrong_power += le->weight / lights.total;
            }
        }
        for (int k = 0; k < 20000; k++) {
            double xi = uniform01(&seed), pg, pt;
            uint32_t g = rel_lights_pick_group(&lights, &xi, &pg);
            const rel_emitter *em = rel_lights_pick(&lights, g, x, xi, &pt);
            uint32_t e = (uint32_t)(em - lights.emitters);
            worst_report = fmax(worst_report, fabs(pg * pt / prob[e] - 1.0));
        }
        printf("from (%g, %g, %g): probabilities sum to %.12f; the lights facing away %.4f of "
               "the picks (%.2f of the power)\n", x.x, x.y, x.z, sum, wrong_way, wrong_power);
        CHECK(fabs(sum - 1.0) < 1e-9);
        CHECK(worst_report < 1e-9);
        CHECK(wrong_power > 0.4);
        CHECK(wrong_way < 0.05);
    }
    rel_lights_release(&lights);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}
