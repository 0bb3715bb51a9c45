/* Scaling with the number of motion groups: 1000 small asteroids (checkered cubes) in a field in
 * front of the camera, divided into K fleets of neighbours (K = 1 ... 1000), each fleet moving
 * at its own velocity (up to 0.5c): K motion groups. Path traced under a lit sky,
 * with spacetime culling and without. Prints Markdown rows; with a second argument, also a
 * tab-separated file for the plot; with a third, only that K and only with culling (for
 * profiling). Without it, also the ratio of K = 1000 to K = 1 with the renders alternating, and
 * the classical snapshot (light delay off) of K = 1000.
 * Usage: bench_groups [repeats] [data.tsv | -] [K] */
#include "relativistic.h"
#include "scene_kit.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { ASTEROIDS = 1000, WIDTH = 256, HEIGHT = 192, SAMPLES = 4, BOUNCES = 2 };

static void print_error(void *user, rel_result code, const char *message)
{
    (void)user;
    fprintf(stderr, "relativistic: %s (%s)\n", message, rel_result_string(code));
}

static double unit(uint64_t *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(*s >> 11) * (1.0 / 9007199254740992.0);
}

/* Spreads the bits of a 10-bit integer three apart (for Morton codes). */
static uint32_t spread_bits(uint32_t v)
{
    v &= 0x3ff;
    v = (v | (v << 16)) & 0x030000ff;
    v = (v | (v << 8)) & 0x0300f00f;
    v = (v | (v << 4)) & 0x030c30c3;
    v = (v | (v << 2)) & 0x09249249;
    return v;
}

typedef struct asteroid {
    double c[3], half;
    uint32_t morton;
} asteroid;

static int by_morton(const void *a, const void *b)
{
    uint32_t x = ((const asteroid *)a)->morton, y = ((const asteroid *)b)->morton;
    return x < y ? -1 : x > y;
}

/* One timed render of the benchmark; returns its seconds, or a negative value on failure. */
static double render_once(rel_scene_t scene, const rel_camera_desc *cam, rel_film *film,
                          int culling, int light_delay, double *traversals)
{
    rel_render_desc rd;
    rel_render_desc_default(&rd);
    rd.light_delay = light_delay;
    rd.width = WIDTH;
    rd.height = HEIGHT;
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = SAMPLES;
    rd.max_bounces = BOUNCES;
    rd.film_transparent = 0;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.8f;
    rd.spacetime_culling = culling;
    rel_render_stats st;
    if (rel_render(scene, cam, &rd, film, &st) != REL_OK)
        return -1.0;
    *traversals = (double)st.group_traversals / (double)st.camera_rays;
    return st.seconds;
}

/* The best of `repeats` timed renders with culling, and of the renders up to pass `unculled`
 * without it (0: none), in best[culling] with their traversals per ray in trav[culling]. The
 * first pass builds the groups' acceleration structures: not timed. Returns -1 on failure. */
static int best_renders(rel_scene_t scene, const rel_camera_desc *cam, rel_film *film,
                        int repeats, int unculled, int light_delay, double best[2],
                        double trav[2])
{
    best[0] = best[1] = 1e30;
    trav[0] = trav[1] = 0.0;
    for (int rep = 0; rep <= repeats; rep++)
        for (int culling = 1; culling >= (rep <= unculled && unculled > 0 ? 0 : 1); culling--) {
            double tr = 0.0, sec = render_once(scene, cam, film, culling, light_delay, &tr);
            if (sec < 0.0)
                return -1;
            if (rep > 0 && sec < best[culling]) {
                best[culling] = sec;
                trav[culling] = tr;
            }
        }
    return 0;
}

/* The field: 1000 asteroids at fixed places with sizes 0.3 .. 0.8. The K groups are fleets of
 * neighbours (contiguous runs along a Morton curve through the field), each fleet moving at the
 * velocity drawn for it. */
static rel_scene_t build_scene(rel_context_t ctx, int groups)
{
    rel_scene_t scene;
    if (rel_scene_create(ctx, &scene) != REL_OK)
        return NULL;
    uint32_t ma, mb;
    rel_material_desc a = {.name = "rock", .base_color = {0.6f, 0.55f, 0.5f}};
    rel_material_desc b = {.name = "ice", .base_color = {0.3f, 0.4f, 0.6f}};
    rel_scene_add_material(scene, &a, &ma);
    rel_scene_add_material(scene, &b, &mb);
    double *vel = malloc(sizeof(double) * 3 * (size_t)groups);
    if (!vel) {
        rel_scene_destroy(scene);
        return NULL;
    }
    uint64_t vs = 99;
    for (int g = 0; g < groups; g++) {
        double v[3], n2;
        do {
            for (int k = 0; k < 3; k++)
                v[k] = 2.0 * unit(&vs) - 1.0;
            n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        } while (n2 > 1.0 || n2 < 1e-6);
        double speed = 0.5 * unit(&vs) / sqrt(n2);
        for (int k = 0; k < 3; k++)
            vel[3 * g + k] = v[k] * speed;
    }
    uint64_t ps = 7;
    static asteroid field[ASTEROIDS];
    for (int i = 0; i < ASTEROIDS; i++) {
        asteroid *ast = &field[i];
        double f[3] = {unit(&ps), unit(&ps), unit(&ps)};
        ast->c[0] = 60.0 * (f[0] - 0.5);
        ast->c[1] = 40.0 * (f[1] - 0.5);
        ast->c[2] = -20.0 - 60.0 * f[2];
        ast->half = 0.3 + 0.5 * unit(&ps);
        ast->morton = spread_bits((uint32_t)(f[0] * 1023.0)) |
                    spread_bits((uint32_t)(f[1] * 1023.0)) << 1 |
                    spread_bits((uint32_t)(f[2] * 1023.0)) << 2;
    }
    qsort(field, ASTEROIDS, sizeof field[0], by_morton);
    for (int i = 0; i < ASTEROIDS; i++) {
        rel_mesh_desc m;
        if (scene_kit_checkered_cube(&m, field[i].c, field[i].half, 2, ma, mb)) {
            free(vel);
            rel_scene_destroy(scene);
            return NULL;
        }
        m.name = "Asteroid";
        memcpy(m.velocity, &vel[3 * ((size_t)i * groups / ASTEROIDS)], sizeof m.velocity);
        /* Centred in view at the observation time whatever the velocity: posed at t = 0. */
        rel_result r = rel_scene_add_mesh(scene, &m, NULL);
        scene_kit_mesh_free(&m);
        if (r != REL_OK) {
            free(vel);
            rel_scene_destroy(scene);
            return NULL;
        }
    }
    free(vel);
    return scene;
}

int main(int argc, char **argv)
{
    int repeats = argc > 1 ? atoi(argv[1]) : 3;
    FILE *tsv = argc > 2 && strcmp(argv[2], "-") != 0 ? fopen(argv[2], "w") : NULL;
    int only = argc > 3 ? atoi(argv[3]) : 0;
    rel_context_t ctx;
    if (rel_context_create(print_error, NULL, &ctx) != REL_OK)
        return 1;
    float *rgba = malloc(sizeof(float) * 4 * WIDTH * HEIGHT);
    if (!rgba)
        return 1;
    rel_film film = {.rgba = rgba};
    rel_camera_desc cam;
    rel_camera_desc_default(&cam);
    cam.sensor_fit = REL_SENSOR_FIT_HORIZONTAL;
    cam.focal_length = 18.0 / 0.7;
    cam.clip_end = 1e6;
    static const int ks[] = {1, 3, 10, 30, 100, 300, 1000};
    enum { NK = sizeof ks / sizeof ks[0] };
    printf("| motion groups K | culling: seconds | us per sample | traversals per ray | "
           "no culling: seconds | us per sample | traversals per ray |\n");
    printf("|---|---|---|---|---|---|---|\n");
    if (tsv)
        fprintf(tsv, "groups\tculled_us\tlinear_us\n");
    double base = 0.0, last = 0.0;
    for (int ki = 0; ki < NK; ki++) {
        if (only > 0 && ks[ki] != only)
            continue;
        rel_scene_t scene = build_scene(ctx, ks[ki]);
        if (!scene)
            return 1;
        double best[2], trav[2];
        if (best_renders(scene, &cam, &film, repeats, only > 0 ? 0 : repeats, 1, best, trav))
            return 1;
        double per = 1e6 / ((double)WIDTH * HEIGHT * SAMPLES);
        if (ki == 0)
            base = best[1];
        last = best[1];
        printf("| %d | %.3f | %.2f | %.2f | %.3f | %.2f | %.2f |\n", ks[ki], best[1],
               best[1] * per, trav[1], best[0], best[0] * per, trav[0]);
        if (tsv)
            fprintf(tsv, "%d\t%.4f\t%.4f\n", ks[ki], best[1] * per, best[0] * per);
        rel_scene_destroy(scene);
        fflush(stdout);
    }
    if (only == 0) {
        printf("\nWith culling, K = %d costs %.2f times K = 1 (best of each run above).\n",
               ks[NK - 1], last / base);
        /* The ratio again, with the two scenes' renders alternating so that a drift in the
         * machine's speed falls on both alike. */
        rel_scene_t one = build_scene(ctx, 1), many = build_scene(ctx, ks[NK - 1]);
        if (!one || !many)
            return 1;
        double b1 = 1e30, bk = 1e30, tr = 0.0;
        for (int rep = 0; rep <= 2 * repeats; rep++) {
            double s1 = render_once(one, &cam, &film, 1, 1, &tr);
            double sk = render_once(many, &cam, &film, 1, 1, &tr);
            if (s1 < 0.0 || sk < 0.0)
                return 1;
            if (rep > 0) {
                b1 = s1 < b1 ? s1 : b1;
                bk = sk < bk ? sk : bk;
            }
        }
        double per = 1e6 / ((double)WIDTH * HEIGHT * SAMPLES);
        printf("Alternating the two scenes, best of %d renders each: K = 1 %.2f us, K = %d "
               "%.2f us per sample: %.2f times.\n",
               2 * repeats, b1 * per, ks[NK - 1], bk * per, bk / b1);
        /* The classical snapshot (light delay off) of the same 1000 groups. */
        /* Trying every group is slow and steady: one timed render of it. */
        double snap[2], snap_tr[2];
        if (best_renders(many, &cam, &film, repeats, 1, 0, snap, snap_tr))
            return 1;
        printf("Light delay off (the classical snapshot), K = %d: %.2f us per sample with culling "
               "(%.2f traversals per ray), %.2f trying every group (%.2f).\n",
               ks[NK - 1], snap[1] * per, snap_tr[1], snap[0] * per, snap_tr[0]);
        rel_scene_destroy(one);
        rel_scene_destroy(many);
    }
    if (tsv)
        fclose(tsv);
    free(rgba);
    rel_context_destroy(ctx);
    return 0;
}
