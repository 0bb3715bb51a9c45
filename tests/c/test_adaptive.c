/* Adaptive sampling (rel_render_desc.adaptive_threshold): pixels stop where their noise
 * estimate says they may, by the rule stated in the header, and nowhere else; the image is the
 * one full sampling converges to; calls that continue each other make the single render; the
 * result does not depend on the threads. */
#include "render_util.h"
#include "scene_kit.h"
#include "test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { W = 48, H = 36 };

typedef struct adaptive_case {
    uint32_t offset, samples, threads, min_samples;
    double threshold;
    float *state;
    int *cancel_calls; /* non-NULL: the progress callback cancels, counting its calls */
} adaptive_case;

/* A floor under a sphere light, a block moving at 0.5c between them, the sky black and
 * transparent at the edges of the view: flat pixels, noisy ones and edges. */
static int always_cancel(void *user, double fraction)
{
    (void)fraction;
    ++*(int *)user;
    return 1;
}

static rel_result render_case(const adaptive_case *c, test_film *f, test_errors *errors)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(errors ? test_error_callback : NULL, errors, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t floor_mat, block_mat;
    rel_material_desc fm = {.name = "floor", .base_color = {0.8f, 0.7f, 0.6f}, .ior = 1.45f};
    rel_material_desc bm = {.name = "block", .base_color = {0.3f, 0.5f, 0.8f}, .ior = 1.45f};
    rel_scene_add_material(scene, &fm, &floor_mat);
    rel_scene_add_material(scene, &bm, &block_mat);
    rel_mesh_desc m;
    const double floor_c[3] = {0.0, 0.0, -14.0}, block_c[3] = {1.5, 0.5, -8.0};
    scene_kit_checkered_cube(&m, floor_c, 4.0, 1, floor_mat, floor_mat);
    m.name = "Floor";
    r = rel_scene_add_mesh(scene, &m, NULL);
    scene_kit_mesh_free(&m);
    scene_kit_checkered_cube(&m, block_c, 0.8, 1, block_mat, block_mat);
    m.name = "Block";
    m.velocity[0] = -0.5;
    if (r == REL_OK)
        r = rel_scene_add_mesh(scene, &m, NULL);
    scene_kit_mesh_free(&m);
    rel_light_desc l;
    rel_light_desc_default(&l);
    l.name = "Lamp";
    l.radius = 0.4;
    l.power = 2500.0;
    l.matrix_world[3] = -1.5;
    l.matrix_world[11] = -5.0;
    if (r == REL_OK)
        r = rel_scene_add_light(scene, &l, NULL);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.7);
    cam.observation_time = 10.0;
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.filter_width = 1.5;
    rd.max_bounces = 3;
    rd.seed = 5;
    rd.sample_offset = c->offset;
    rd.samples = c->samples;
    rd.threads = c->threads;
    rd.adaptive_threshold = c->threshold;
    rd.adaptive_min_samples = c->min_samples;
    rd.adaptive_state = c->state;
    if (c->cancel_calls) {
        rd.progress = always_cancel;
        rd.progress_user = c->cancel_calls;
    }
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

static double noise_estimate(const float *rgba, const float *state)
{
    double diff = 0.0, level = 0.0;
    for (int c = 0; c < 3; c++) {
        diff += fabs((double)rgba[c] - state[1 + c]);
        level += rgba[c];
    }
    return diff / (1e-4 + sqrt(fmax(level, 0.0)));
}

static int converged(const test_film *f, const float *state, size_t i, double threshold)
{
    return noise_estimate(&f->film.rgba[4 * i], &state[4 * i]) < 5.0 * threshold;
}

/* The rule, checked independently at every check: a render that ends at a check leaves each
 * pixel that sampled up to it with the film's mean and the state's odd mean as they were at
 * the check, and the engine's decision in the state's sign. A pixel stops there exactly when
 * its noise estimate is under 5 times the threshold and none of its 3 x 3 neighbours that
 * sampled up to the check is over it. The full render's pixels stop where these renders say.
 * Flat pixels (the black sky, away from the floor's edge) stop at the first check: 80 samples,
 * the first multiple of 16 past 64, Cycles' automatic minimum for 0.01. Noisy ones go on. */
REL_TEST(adaptive, pixels_stop_by_the_rule_and_only_by_it)
{
    enum { N = 256 };
    const double threshold = 0.01;
    test_film f, at;
    CHECK(test_film_alloc(&f, W, H) == 0 && test_film_alloc(&at, W, H) == 0);
    size_t n = (size_t)W * H;
    float *state = malloc(n * 4 * sizeof *state), *st = malloc(n * 4 * sizeof *st);
    CHECK(state && st);
    adaptive_case c = {.samples = N, .threshold = threshold, .state = state};
    CHECK(render_case(&c, &f, NULL) == REL_OK);
    size_t decided = 0, stops = 0, mismatches = 0;
    for (uint32_t check = 80; check < N; check += 16) {
        adaptive_case r = {.samples = check, .threshold = threshold, .state = st};
        CHECK(render_case(&r, &at, NULL) == REL_OK);
        for (uint32_t y = 0; y < H; y++)
            for (uint32_t x = 0; x < W; x++) {
                size_t i = (size_t)y * W + x;
                if (fabsf(st[4 * i]) != (float)check)
                    continue;
                int expect = converged(&at, st, i, threshold);
                for (uint32_t yy = y > 0 ? y - 1 : 0; yy <= y + 1 && yy < H; yy++)
                    for (uint32_t xx = x > 0 ? x - 1 : 0; xx <= x + 1 && xx < W; xx++) {
                        size_t j = (size_t)yy * W + xx;
                        if (fabsf(st[4 * j]) == (float)check && !converged(&at, st, j, threshold))
                            expect = 0;
                    }
                int stopped = st[4 * i] < 0.0f;
                /* The full render stops the pixel at the same check. */
                int final_here = fabsf(state[4 * i]) == (float)check;
                mismatches += stopped != expect || final_here != stopped;
                decided++;
                stops += stopped;
            }
    }
    uint32_t sky = 0, sky_at_min = 0, full = 0, fewest = N;
    double spent = 0.0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            uint32_t taken = (uint32_t)fabsf(state[4 * i]);
            spent += taken;
            fewest = taken < fewest ? taken : fewest;
            full += taken == N;
            int open_sky = 1;
            for (uint32_t yy = y > 0 ? y - 1 : 0; yy <= y + 1 && yy < H; yy++)
                for (uint32_t xx = x > 0 ? x - 1 : 0; xx <= x + 1 && xx < W; xx++)
                    open_sky &= f.film.rgba[4 * ((size_t)yy * W + xx) + 3] == 0.0f;
            sky += open_sky;
            sky_at_min += open_sky && taken == 80;
        }
    fprintf(stderr, "adaptive: %zu decisions at checks 80..240, %zu stops, %zu against the "
            "rule; %u pixels took all %d samples; open sky %u, %u of them stopped at 80; "
            "fewest %u; %.1f samples per pixel\n",
            decided, stops, mismatches, full, N, sky, sky_at_min, fewest, spent / (double)n);
    CHECK(mismatches == 0);
    CHECK(stops > n / 2 && full > 0);
    CHECK(fewest == 80);
    CHECK(sky > 100 && sky_at_min == sky);
    CHECK(spent < 0.6 * N * (double)n);
    free(state);
    free(st);
    test_film_free(&f);
    test_film_free(&at);
}

/* The image adaptive sampling leaves is the one full sampling converges to: in 6 x 6 blocks
 * it agrees with 2048 samples everywhere within its noise, while a render of the same samples
 * per pixel on average, spent evenly, leaves more error. */
REL_TEST(adaptive, converges_to_the_image_of_full_sampling)
{
    test_film a, even, ref;
    CHECK(test_film_alloc(&a, W, H) == 0 && test_film_alloc(&even, W, H) == 0 &&
          test_film_alloc(&ref, W, H) == 0);
    float *state = malloc((size_t)W * H * 4 * sizeof *state);
    CHECK(state != NULL);
    adaptive_case c = {.samples = 1024, .threshold = 0.01, .state = state};
    CHECK(render_case(&c, &a, NULL) == REL_OK);
    double spent = 0.0;
    for (size_t i = 0; i < (size_t)W * H; i++)
        spent += fabsf(state[4 * i]);
    uint32_t mean_samples = (uint32_t)(spent / (W * H) + 0.5);
    adaptive_case e = {.samples = mean_samples};
    CHECK(render_case(&e, &even, NULL) == REL_OK);
    adaptive_case full = {.offset = 4096, .samples = 2048};
    CHECK(render_case(&full, &ref, NULL) == REL_OK);
    double worst = 0.0, err_a = 0.0, err_even = 0.0, level = 0.0;
    for (uint32_t by = 0; by < H / 6; by++)
        for (uint32_t bx = 0; bx < W / 6; bx++) {
            double sa = 0.0, sr = 0.0;
            for (uint32_t y = 6 * by; y < 6 * by + 6; y++)
                for (uint32_t x = 6 * bx; x < 6 * bx + 6; x++)
                    for (int ch = 0; ch < 3; ch++) {
                        size_t i = 4 * ((size_t)y * W + x) + (size_t)ch;
                        sa += a.film.rgba[i];
                        sr += ref.film.rgba[i];
                    }
            worst = fmax(worst, fabs(sa - sr) / fmax(sr, 1.0));
        }
    for (size_t i = 0; i < (size_t)W * H * 4; i++) {
        if (i % 4 == 3)
            continue;
        double d = a.film.rgba[i] - ref.film.rgba[i], e2 = even.film.rgba[i] - ref.film.rgba[i];
        err_a += d * d;
        err_even += e2 * e2;
        level += (double)ref.film.rgba[i] * ref.film.rgba[i];
    }
    fprintf(stderr, "adaptive: %u samples per pixel on average (of 1024); worst block %.4f; "
            "relative squared error %.3g adaptive, %.3g spending them evenly\n",
            mean_samples, worst, err_a / level, err_even / level);
    CHECK(mean_samples < 600);
    CHECK(worst < 0.02);
    CHECK(err_a < err_even);
    free(state);
    test_film_free(&a);
    test_film_free(&even);
    test_film_free(&ref);
}

/* Calls that continue each other (a live render window's rounds) make the single render:
 * every pixel stops at the same check and keeps the same colour within float rounding. The
 * calls end between checks and at one (48: a pixel that stopped there must not go on). */
REL_TEST(adaptive, continued_calls_make_the_single_render)
{
    test_film whole, part;
    CHECK(test_film_alloc(&whole, W, H) == 0 && test_film_alloc(&part, W, H) == 0);
    size_t n = (size_t)W * H;
    float *s1 = malloc(n * 4 * sizeof *s1), *s2 = malloc(n * 4 * sizeof *s2);
    CHECK(s1 && s2);
    adaptive_case one = {.samples = 256, .threshold = 0.02, .min_samples = 20, .state = s1};
    CHECK(render_case(&one, &whole, NULL) == REL_OK);
    const uint32_t cuts[] = {0, 1, 23, 48, 100, 256};
    for (int k = 0; k < 5; k++) {
        adaptive_case c = {.offset = cuts[k], .samples = cuts[k + 1] - cuts[k],
                           .threshold = 0.02, .min_samples = 20, .state = s2};
        CHECK(render_case(&c, &part, NULL) == REL_OK);
    }
    size_t differ = 0, early = 0;
    double worst = 0.0, peak = 0.0;
    for (size_t i = 0; i < n; i++) {
        early += fabsf(s1[4 * i]) < 256.0f;
        if (s1[4 * i] != s2[4 * i]) {
            differ++;
            continue;
        }
        for (int c = 0; c < 4; c++) {
            worst = fmax(worst, fabs(whole.film.rgba[4 * i + c] - part.film.rgba[4 * i + c]));
            peak = fmax(peak, fabs(whole.film.rgba[4 * i + c]));
        }
    }
    fprintf(stderr, "adaptive rounds: %zu of %zu pixels stop early, %zu stop elsewhere in "
            "rounds; colour difference %.3g of a peak %.3g\n", early, n, differ, worst, peak);
    CHECK(early > n / 4);
    CHECK(differ <= 2); /* (a decision on the threshold's edge may flip with rounding) */
    CHECK(worst <= 2e-6 * peak);
    free(s1);
    free(s2);
    test_film_free(&whole);
    test_film_free(&part);
}

/* The same image and the same stops on one thread as on two. */
REL_TEST(adaptive, same_image_on_any_threads)
{
    test_film a, b;
    CHECK(test_film_alloc(&a, W, H) == 0 && test_film_alloc(&b, W, H) == 0);
    size_t n = (size_t)W * H;
    float *s1 = malloc(n * 4 * sizeof *s1), *s2 = malloc(n * 4 * sizeof *s2);
    CHECK(s1 && s2);
    adaptive_case c1 = {.samples = 96, .threshold = 0.05, .threads = 1, .state = s1};
    adaptive_case c2 = {.samples = 96, .threshold = 0.05, .threads = 2, .state = s2};
    CHECK(render_case(&c1, &a, NULL) == REL_OK && render_case(&c2, &b, NULL) == REL_OK);
    CHECK(memcmp(a.film.rgba, b.film.rgba, n * 4 * sizeof(float)) == 0);
    CHECK(memcmp(s1, s2, n * 4 * sizeof(float)) == 0);
    size_t early = 0;
    for (size_t i = 0; i < n; i++)
        early += fabsf(s1[4 * i]) < 96.0f;
    CHECK(early > 0);
    free(s1);
    free(s2);
    test_film_free(&a);
    test_film_free(&b);
}

/* Bad adaptive settings are refused with a message that says what is wrong. */
REL_TEST(adaptive, bad_settings_refused)
{
    test_film f;
    CHECK(test_film_alloc(&f, W, H) == 0);
    test_errors e = {0};
    adaptive_case big = {.samples = 4, .threshold = 1.5};
    CHECK(render_case(&big, &f, &e) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "adaptive threshold") != NULL);
    adaptive_case no_state = {.offset = 16, .samples = 4, .threshold = 0.01};
    CHECK(render_case(&no_state, &f, &e) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "adaptive_state") != NULL);
    float *state = calloc((size_t)W * H * 4, sizeof *state);
    CHECK(state != NULL);
    /* A state that never sampled is not one that continues at 32. */
    adaptive_case fresh = {.offset = 32, .samples = 4, .threshold = 0.01, .state = state};
    CHECK(render_case(&fresh, &f, &e) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "film pixel 0 holds 0 samples") != NULL);
    for (size_t i = 0; i < (size_t)W * H; i++)
        state[4 * i] = 32.0f;
    state[4 * 7] = 40.0f; /* a pixel with more samples than the offset says were taken */
    CHECK(render_case(&fresh, &f, &e) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "film pixel 7 holds 40 samples") != NULL);
    state[4 * 7] = -48.0f; /* stopped after more samples than were taken */
    CHECK(render_case(&fresh, &f, &e) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "film pixel 7 holds 48 samples (stopped)") != NULL);
    state[4 * 7] = -16.0f; /* stopped at the first check: it keeps what it has */
    CHECK(render_case(&fresh, &f, &e) == REL_OK);
    CHECK(state[4 * 7] == -16.0f && state[4 * 8] == 36.0f);
    adaptive_case past = {.offset = 1u << 24, .samples = 4, .threshold = 0.01, .state = state};
    CHECK(render_case(&past, &f, &e) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "2^24") != NULL);
    free(state);
    CHECK(rel_adaptive_first_check(0.01, 0) == 80 && rel_adaptive_first_check(0.1, 0) == 48);
    CHECK(rel_adaptive_first_check(0.01, 4) == 16 && rel_adaptive_first_check(0.01, 16) == 32);
    CHECK(rel_adaptive_first_check(0.0, 16) == 0);
    test_film_free(&f);
}

/* Phases shorter than the progress interval (a few pixels still sampling) still report and
 * see a cancel: a render that asks to stop at its first report stops long before its end. */
REL_TEST(adaptive, short_phases_report_progress_and_stop)
{
    test_film f;
    CHECK(test_film_alloc(&f, 8, 6) == 0);
    float *state = malloc(8 * 6 * 4 * sizeof *state);
    CHECK(state != NULL);
    int calls = 0;
    adaptive_case c = {.samples = 1u << 20, .threshold = 1e-9, .min_samples = 4, .state = state,
                       .cancel_calls = &calls};
    CHECK(render_case(&c, &f, NULL) == REL_ERROR_CANCELLED);
    float most = 0.0f;
    for (size_t i = 0; i < 8 * 6; i++)
        most = fmaxf(most, fabsf(state[4 * i]));
    fprintf(stderr, "adaptive: cancelled after %d progress calls, %g samples of %u at most\n",
            calls, (double)most, 1u << 20);
    CHECK(calls >= 1 && most < (float)(1u << 16));
    free(state);
    test_film_free(&f);
}
