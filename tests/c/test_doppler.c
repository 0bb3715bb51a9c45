/* Doppler colour and the searchlight effect in whole renders, against Planck's law, the
 * broadband D^4 law and RGB transport at rest. */
#include "test.h"
#include "physics/spectrum.h"
#include "render_util.h"
#include "scene_kit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A square emitter 40 units wide at z = -5 facing an orthographic camera at the origin, moving
 * along the view axis at `beta_z` (positive: towards the camera). Every camera ray meets it with
 * the same Doppler factor. Returns the image's mean colour, and the film in *keep when keep is
 * not NULL (the caller frees it). */
static rel_result emitter_render_as(double beta_z, float kelvin, rel_doppler_mode doppler,
                                    int searchlight, uint32_t samples, int programmed,
                                    double mean[3], test_film *keep)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    rel_material_desc md = {.name = "glow", .emission = {1.0f, 1.0f, 1.0f},
                            .emission_temperature = kelvin};
    /* Programmed: the temperature from a node program (Blender's Blackbody node fed by nodes)
     * instead of the material's. */
    float data[1] = {kelvin};
    rel_node_op bind;
    memset(&bind, 0, sizeof bind);
    bind.op = REL_OP_BIND;
    bind.mode = REL_BIND_TEMPERATURE;
    if (programmed) {
        md.emission_temperature = 0.0f;
        md.program = &bind;
        md.program_length = 1;
        md.program_data = data;
        md.register_count = md.program_data_count = 1;
    }
    if (kelvin == 0.0f) {
        md.emission[0] = 0.9f; /* a colour, lifted with the white illuminant */
        md.emission[1] = 0.5f;
        md.emission[2] = 0.2f;
    }
    rel_scene_add_material(scene, &md, &mat);
    r = test_add_wall(scene, "Panel", mat, -5.0, beta_z);
    rel_camera_desc cam;
    test_ortho_camera(&cam);
    rel_render_desc rd;
    test_render_desc(&rd, 32, 32);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = samples;
    rd.max_bounces = 0;
    rd.doppler = doppler;
    rd.searchlight = searchlight;
    rd.wavelengths = 8;
    test_film f;
    test_film_alloc(&f, 32, 32);
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f.film, NULL);
    test_film_mean(&f, mean);
    if (keep)
        *keep = f;
    else
        test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

static rel_result emitter_render(double beta_z, float kelvin, rel_doppler_mode doppler,
                                 int searchlight, uint32_t samples, double mean[3])
{
    return emitter_render_as(beta_z, kelvin, doppler, searchlight, samples, 0, mean, NULL);
}

/* A blackbody whose temperature a node program gives keeps the exact Planck spectrum: under
 * spectral Doppler and the searchlight effect it renders as the material's own temperature
 * does (itself checked against Planck's law below), at rest, approaching and receding, within
 * its table's interpolation; in RGB it is the same colour. */
REL_TEST(doppler, programmed_blackbody_keeps_the_exact_spectrum)
{
    const double betas[3] = {0.0, 0.5, -0.5};
    const float kelvins[3] = {1500.0f, 4000.0f, 9000.0f};
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            for (int spectral = 0; spectral < 2; spectral++) {
                rel_doppler_mode mode = spectral ? REL_DOPPLER_SPECTRAL : REL_DOPPLER_OFF;
                double fixed[3], programmed[3];
                CHECK(emitter_render_as(betas[i], kelvins[k], mode, spectral, 4, 0, fixed,
                                        NULL) == REL_OK);
                CHECK(emitter_render_as(betas[i], kelvins[k], mode, spectral, 4, 1, programmed,
                                        NULL) == REL_OK);
                double top = fmax(fixed[0], fmax(fixed[1], fixed[2]));
                CHECK(top > 0.0);
                for (int c = 0; c < 3; c++)
                    CHECK_NEAR(programmed[c], fixed[c], 2e-3 * top);
            }
}

/* Rec.709 to XYZ: the inverse of the engine's matrix, by Cramer's rule. */
static void rgb_to_xyz(const double rgb[3], double xyz[3])
{
    double m[3][3];
    for (int c = 0; c < 3; c++) {
        double e[3] = {0.0, 0.0, 0.0}, col[3];
        e[c] = 1.0;
        rel_xyz_to_rgb(e, col);
        for (int r = 0; r < 3; r++)
            m[r][c] = col[r];
    }
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                 m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                 m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    for (int k = 0; k < 3; k++) {
        double a[3][3];
        memcpy(a, m, sizeof a);
        for (int r = 0; r < 3; r++)
            a[r][k] = rgb[r];
        xyz[k] = (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                  a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                  a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])) /
                 det;
    }
}

/* XYZ of a Planck spectrum by the test's own quadrature (0.25 nm over the visible range). */
static void planck_xyz(double kelvin, double xyz[3])
{
    xyz[0] = xyz[1] = xyz[2] = 0.0;
    for (double l = REL_VISIBLE_MIN_NM; l <= REL_VISIBLE_MAX_NM; l += 0.25) {
        double c[3], b = rel_planck(l, kelvin) * 0.25;
        rel_cie_xyz(l, c);
        for (int k = 0; k < 3; k++)
            xyz[k] += b * c[k];
    }
}

/* The Doppler factor of a source approaching head-on at beta: sqrt((1 + beta) / (1 - beta)). */
static double head_on_doppler(double beta)
{
    return sqrt((1.0 + beta) / (1.0 - beta));
}

/* Planck's law maps onto itself: a blackbody at T seen with Doppler factor D is a blackbody at
 * D T, at the luminance the shifted spectrum integrates to (and D^-5 of it without the
 * searchlight effect). */
REL_TEST(doppler, blackbody_temperature)
{
    const double kelvin = 4000.0;
    const double betas[] = {0.0, 1.25 / 3.25, -1.25 / 3.25, 0.6};
    double rest_xyz[3];
    planck_xyz(kelvin, rest_xyz);
    for (int i = 0; i < 4; i++) {
        double d = head_on_doppler(betas[i]);
        CHECK_REL(d, i == 0 ? 1.0 : (i == 1 ? 1.5 : (i == 2 ? 1.0 / 1.5 : 2.0)), 1e-12);
        double expect[3];
        planck_xyz(d * kelvin, expect);
        double ex = expect[0] / (expect[0] + expect[1] + expect[2]);
        double ey = expect[1] / (expect[0] + expect[1] + expect[2]);
        double ratio = expect[1] / rest_xyz[1];
        for (int searchlight = 0; searchlight < 2; searchlight++) {
            double mean[3], xyz[3];
            CHECK(emitter_render(betas[i], (float)kelvin, REL_DOPPLER_SPECTRAL, searchlight, 16,
                                 mean) == REL_OK);
            rgb_to_xyz(mean, xyz);
            double sum = xyz[0] + xyz[1] + xyz[2];
            fprintf(stderr, "D = %.3f searchlight %d: xy (%.4f, %.4f) expect (%.4f, %.4f); "
                    "Y %.5g expect %.5g\n", d, searchlight, xyz[0] / sum, xyz[1] / sum, ex, ey,
                    xyz[1], searchlight ? ratio : ratio * pow(d, -5.0));
            CHECK_NEAR(xyz[0] / sum, ex, 0.002);
            CHECK_NEAR(xyz[1] / sum, ey, 0.002);
            CHECK_REL(xyz[1], searchlight ? ratio : ratio * pow(d, -5.0), 0.01);
        }
    }
}

/* Without a Doppler mode colours keep their chromaticity; with the searchlight effect the
 * broadband radiance scales by D^4 exactly (no colour noise in RGB). */
REL_TEST(doppler, off_keeps_colour)
{
    double rest[3], moving[3], bright[3];
    CHECK(emitter_render(0.0, 0.0f, REL_DOPPLER_OFF, 0, 2, rest) == REL_OK);
    CHECK(emitter_render(0.6, 0.0f, REL_DOPPLER_OFF, 0, 2, moving) == REL_OK);
    CHECK(emitter_render(0.6, 0.0f, REL_DOPPLER_OFF, 1, 2, bright) == REL_OK);
    const double expect[3] = {0.9, 0.5, 0.2};
    for (int c = 0; c < 3; c++) {
        CHECK_NEAR(rest[c], expect[c], 1e-6);
        CHECK_NEAR(moving[c], expect[c], 1e-6);
        CHECK_REL(bright[c], expect[c] * 16.0, 1e-5); /* D = 2 */
    }
}

/* Spectral transport at rest reproduces the RGB colour of an emitter (the uplift round-trips);
 * moving, the image is the lifted spectrum shifted, L_r(lambda) = D^5 L_s(lambda D), integrated
 * here by quadrature. */
/* The emitter's colour seen with Doppler factor d and the searchlight effect: its lifted
 * spectrum, shifted, through the colour-matching functions on 0.25 nm. */
static void shifted_colour(const float colour[3], double d, double rgb[3])
{
    double xyz[3] = {0.0, 0.0, 0.0};
    for (double l = REL_VISIBLE_MIN_NM; l <= REL_VISIBLE_MAX_NM; l += 0.25) {
        double c[3], e = rel_white_illuminant(l * d) * rel_rgb_spectrum(colour, l * d);
        rel_cie_xyz(l, c);
        for (int k = 0; k < 3; k++)
            xyz[k] += 0.25 * pow(d, 5.0) * e * c[k];
    }
    rel_xyz_to_rgb(xyz, rgb);
}

REL_TEST(doppler, spectral_rgb_emitter)
{
    const float colour[3] = {0.9f, 0.5f, 0.2f};
    const double betas[] = {0.0, -0.2, 0.3};
    for (int i = 0; i < 3; i++) {
        double d = head_on_doppler(betas[i]), expect[3], got[3];
        shifted_colour(colour, d, expect);
        CHECK(emitter_render(betas[i], 0.0f, REL_DOPPLER_SPECTRAL, 1, 16, got) == REL_OK);
        fprintf(stderr, "D = %.3f: (%.4f %.4f %.4f) expect (%.4f %.4f %.4f)\n", d, got[0],
                got[1], got[2], expect[0], expect[1], expect[2]);
        for (int c = 0; c < 3; c++)
            CHECK_NEAR(got[c], expect[c], 0.01 * (expect[0] + expect[1] + expect[2]));
        if (i == 0)
            for (int c = 0; c < 3; c++)
                CHECK_REL(got[c], colour[c], 0.01);
    }
}

/* The hero wavelengths are stratified: within a sample they are spaced evenly through the
 * sampling distribution, and the first of them is a component of the pixel's Owen-scrambled
 * Sobol' sequence, so over the pixel's samples they stratify again. Each pixel of an emitter
 * seen with one Doppler factor varies only by the wavelengths drawn; its error against the
 * closed form then falls much faster than the 1/sqrt(N) of independent wavelengths (a factor
 * of 4 from 4 to 64 samples). */
REL_TEST(doppler, hero_wavelengths_are_stratified)
{
    const float colour[3] = {0.9f, 0.5f, 0.2f};
    const double beta = -0.3;
    double expect[3], rms[2];
    shifted_colour(colour, head_on_doppler(beta), expect);
    const uint32_t counts[2] = {4, 64};
    for (int k = 0; k < 2; k++) {
        double mean[3], sum = 0.0;
        test_film f;
        CHECK(emitter_render_as(beta, 0.0f, REL_DOPPLER_SPECTRAL, 1, counts[k], 0, mean, &f) ==
              REL_OK);
        /* (the systematic part: the colour table's interpolation, the same at every count) */
        double bias[3];
        for (int c = 0; c < 3; c++)
            bias[c] = mean[c] - expect[c];
        for (size_t i = 0; i < (size_t)f.width * f.height; i++)
            for (int c = 0; c < 3; c++) {
                double e = f.film.rgba[4 * i + c] - mean[c];
                sum += e * e;
            }
        rms[k] = sqrt(sum / (3.0 * f.width * f.height));
        fprintf(stderr, "%u samples: pixel RMS spread %.3g of a colour (%.3f %.3f %.3f); the "
                "mean off the closed form by (%.2g %.2g %.2g)\n", counts[k], rms[k], expect[0],
                expect[1], expect[2], bias[0], bias[1], bias[2]);
        for (int c = 0; c < 3; c++)
            CHECK(fabs(bias[c]) < 0.01 * (expect[0] + expect[1] + expect[2]));
        test_film_free(&f);
    }
    fprintf(stderr, "4 to 64 samples: the spread falls %.1fx (independent wavelengths: 4x)\n",
            rms[0] / rms[1]);
    CHECK(rms[1] > 0.0);
    CHECK(rms[0] > 12.0 * rms[1]);
}

/* A long ship passing the camera sideways at 0.5c: its approaching end (left: light from it
 * arrives from where it moves towards the camera) turns blue, its receding end red, in both
 * Doppler modes; at rest it stays neutral. */
static rel_result ship_render(double beta, rel_doppler_mode mode, double left[3], double right[3])
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    rel_material_desc md = {.name = "hull", .base_color = {0.6f, 0.6f, 0.6f}};
    rel_scene_add_material(scene, &md, &mat);
    const double c[3] = {0.0, 0.0, -6.0};
    rel_mesh_desc m;
    scene_kit_checkered_cube(&m, c, 1.0, 1, mat, mat);
    /* Stretched into a hull 16 units long along x. */
    m.matrix_world[0] = 8.0;
    m.name = "Ship";
    m.velocity[0] = beta;
    r = rel_scene_add_mesh(scene, &m, NULL);
    scene_kit_mesh_free(&m);
    rel_camera_desc cam;
    test_camera_desc(&cam, 1.0);
    rel_render_desc rd;
    test_render_desc(&rd, 64, 16);
    rd.integrator = REL_INTEGRATOR_ALBEDO;
    rd.samples = 32;
    rd.doppler = mode;
    rd.wavelengths = 4;
    test_film f;
    test_film_alloc(&f, 64, 16);
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f.film, NULL);
    for (int k = 0; k < 3; k++)
        left[k] = right[k] = 0.0;
    for (uint32_t y = 0; y < 16; y++)
        for (uint32_t x = 0; x < 64; x++) {
            const float *p = &f.film.rgba[4 * (y * 64 + x)];
            if (p[3] < 1.0f)
                continue;
            double *side = x < 16 ? left : (x >= 48 ? right : NULL);
            if (side)
                for (int k = 0; k < 3; k++)
                    side[k] += p[k];
        }
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

REL_TEST(doppler, ship_ends)
{
    const rel_doppler_mode modes[2] = {REL_DOPPLER_SPECTRAL, REL_DOPPLER_RGB_HUE};
    for (int i = 0; i < 2; i++) {
        double l[3], r[3];
        CHECK(ship_render(0.0, modes[i], l, r) == REL_OK);
        CHECK(l[0] > 0.0 && r[0] > 0.0);
        CHECK_REL(l[2] / l[0], 1.0, 0.015);
        CHECK_REL(r[2] / r[0], 1.0, 0.015);
        CHECK(ship_render(0.5, modes[i], l, r) == REL_OK);
        fprintf(stderr, "mode %d: left b/r %.3f, right b/r %.3f\n", (int)modes[i], l[2] / l[0],
                r[2] / r[0]);
        CHECK(l[0] > 0.0 && r[0] > 0.0);
        CHECK(l[2] / l[0] > 1.3); /* blue */
        CHECK(r[2] / r[0] < 0.7); /* red */
    }
}

/* Coloured blocks lit by a lamp, all at rest, path traced in RGB or spectrally. */
static rel_result room_render(rel_doppler_mode mode, uint32_t samples, test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(NULL, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    static const struct {
        double centre[3], half;
        float albedo[3], emission[3];
    } blocks[] = {
        {{0, -3.5, -8}, 3.0, {0.75f, 0.75f, 0.75f}, {0, 0, 0}}, /* floor */
        {{-3.2, 0, -8}, 1.0, {0.8f, 0.12f, 0.1f}, {0, 0, 0}},   /* red */
        {{3.2, 0, -8}, 1.0, {0.1f, 0.65f, 0.15f}, {0, 0, 0}},   /* green */
        {{0, 0.2, -9}, 0.8, {0.15f, 0.25f, 0.8f}, {0, 0, 0}},   /* blue */
        {{0, 4.0, -8}, 0.9, {0, 0, 0}, {9.0f, 8.0f, 7.0f}},     /* lamp */
        {{0, 0, -20}, 10.0, {0.7f, 0.6f, 0.4f}, {0, 0, 0}},     /* back wall */
    };
    for (size_t i = 0; i < sizeof blocks / sizeof blocks[0] && r == REL_OK; i++) {
        uint32_t mat;
        rel_material_desc md = {.name = "paint"};
        memcpy(md.base_color, blocks[i].albedo, sizeof md.base_color);
        memcpy(md.emission, blocks[i].emission, sizeof md.emission);
        rel_scene_add_material(scene, &md, &mat);
        rel_mesh_desc m;
        scene_kit_checkered_cube(&m, blocks[i].centre, blocks[i].half, 1, mat, mat);
        m.name = "Block";
        r = rel_scene_add_mesh(scene, &m, NULL);
        scene_kit_mesh_free(&m);
    }
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.8);
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = samples;
    rd.max_bounces = 4;
    rd.doppler = mode;
    rd.wavelengths = 4;
    rd.seed = mode == REL_DOPPLER_SPECTRAL ? 3u : 5u;
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* At rest nothing shifts: spectral and RGB transport agree within noise, block by block and
 * channel by channel, interreflections between coloured surfaces included. */
REL_TEST(doppler, spectral_matches_rgb_at_rest)
{
    const uint32_t w = 48, h = 36, bw = 6;
    test_film a, b;
    test_film_alloc(&a, w, h);
    test_film_alloc(&b, w, h);
    CHECK(room_render(REL_DOPPLER_OFF, 512, &a) == REL_OK);
    CHECK(room_render(REL_DOPPLER_SPECTRAL, 512, &b) == REL_OK);
    double sum_a[3] = {0, 0, 0}, sum_b[3] = {0, 0, 0}, worst = 0.0;
    int lit = 0, blocks = 0;
    for (uint32_t by = 0; by < h / bw; by++)
        for (uint32_t bx = 0; bx < w / bw; bx++, blocks++)
            for (int c = 0; c < 3; c++) {
                double ma = 0.0, mb = 0.0;
                for (uint32_t y = by * bw; y < (by + 1) * bw; y++)
                    for (uint32_t x = bx * bw; x < (bx + 1) * bw; x++) {
                        ma += a.film.rgba[4 * (y * w + x) + c] / (bw * bw);
                        mb += b.film.rgba[4 * (y * w + x) + c] / (bw * bw);
                    }
                sum_a[c] += ma;
                sum_b[c] += mb;
                if (ma > 0.05) {
                    lit++;
                    worst = fmax(worst, fabs(mb - ma) / ma);
                }
            }
    fprintf(stderr, "spectral vs RGB at rest: means (%.4f %.4f %.4f) vs (%.4f %.4f %.4f), worst "
            "block channel %.3f of %d\n", sum_b[0] / blocks, sum_b[1] / blocks, sum_b[2] / blocks,
            sum_a[0] / blocks, sum_a[1] / blocks, sum_a[2] / blocks, worst, lit);
    CHECK(lit > blocks);
    for (int c = 0; c < 3; c++)
        CHECK_REL(sum_b[c], sum_a[c], 0.02);
    CHECK(worst < 0.08);
    test_film_free(&a);
    test_film_free(&b);
}

/* Shifts that move all emitted light out of the visible range give black, not NaN; extreme
 * approach gives a finite, enormous radiance: a 4000 K blackbody at D ~ 1414 looks like one at
 * 5.7 million kelvin, bluish white, about 1.4e5 times brighter. */
REL_TEST(doppler, extreme_shifts_stay_finite)
{
    const double beta = 0.999999;
    double away[3], towards[3], white_away[3];
    CHECK(emitter_render(-beta, 4000.0f, REL_DOPPLER_SPECTRAL, 1, 2, away) == REL_OK);
    CHECK(emitter_render(beta, 4000.0f, REL_DOPPLER_SPECTRAL, 1, 2, towards) == REL_OK);
    CHECK(emitter_render(-beta, 0.0f, REL_DOPPLER_SPECTRAL, 1, 2, white_away) == REL_OK);
    for (int c = 0; c < 3; c++) {
        CHECK(isfinite(away[c]) && fabs(away[c]) < 1e-30);
        CHECK(isfinite(white_away[c]) && fabs(white_away[c]) < 1e-30);
        CHECK(isfinite(towards[c]) && towards[c] > 1e4);
    }
    double d = head_on_doppler(beta), expect[3], xyz[3];
    planck_xyz(d * 4000.0, expect);
    rgb_to_xyz(towards, xyz);
    double sum = xyz[0] + xyz[1] + xyz[2], esum = expect[0] + expect[1] + expect[2];
    CHECK_NEAR(xyz[0] / sum, expect[0] / esum, 0.003);
    CHECK_NEAR(xyz[1] / sum, expect[1] / esum, 0.003);
    double rest[3];
    planck_xyz(4000.0, rest);
    CHECK_REL(xyz[1], expect[1] / rest[1], 0.02);
}
