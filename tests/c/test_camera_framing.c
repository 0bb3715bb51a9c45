/* The camera model against Blender itself. tests/blender/camera_framing.py runs inside a headless
 * Blender and writes, for a set of camera configurations, world points with the raster positions
 * Blender's own projection gives them, and Cycles renders of a few emissive quads. Here the
 * engine's camera must send rays through those points, and its renders of the same quads must
 * match Cycles' alpha pixel by pixel. The reference directory comes from the environment
 * variable REL_CAMERA_REFERENCE (set by CMake, which runs the Blender script as a fixture). */
#define _POSIX_C_SOURCE 200809L

#include "test.h"

#include "relativistic.h"
#include "render/camera.h"

#include <errno.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum {
    MAX_CONFIGS = 32,
    MAX_POINTS = 64,
    MAX_QUADS = 16,
    LINE_CHARS = 8192,
    /* The reference covers perspective and orthographic cameras, the three sensor fits, three
     * image shapes, shift, pixel aspect and a scaled, rotated camera; fewer configurations
     * means the reference is not the one this test was written for. */
    MIN_CONFIGS = 8
};

/* The script computes the expected raster positions in double precision from Blender's stored
 * matrix_world and view_frame (checked there against world_to_camera_view), so what remains is
 * Blender's single-precision view frame: measured worst 3.4e-8 rad. One pixel is 3e-3 to 1e-2
 * rad in these configurations, so 1e-6 rad is a framing error of under 0.001 px. */
#define PERSPECTIVE_ANGLE_TOL 1e-6
/* The same bound for orthographic cameras, as a fraction of the frame (ortho_scale); measured
 * worst 2.8e-8. */
#define ORTHO_DISTANCE_TOL 1e-6

/* Mask comparison. Away from the quads' edges both renderers give exactly 0 or 1; at an edge
 * each estimates the filtered coverage from a finite number of samples. Measured at 256 samples:
 * Cycles against itself (seeds 1 and 2) differs by at most 0.043 in one pixel, 4.0e-4 on
 * average and 0.0065 px in centroid; the engine against Cycles, with the same filter, by at
 * most 0.031, 5.0e-4 and 0.012 px. Shifting the engine's image by half a pixel raises these to
 * at least 0.31, 5.9e-3 and 0.27 px in every configuration (one pixel: 0.75 and 1.0e-2), so
 * the bounds below sit between the noise and a framing error.
 *
 * The filter is given as Cycles' own default, Blackman-Harris of width 1.5: the engine's
 * rel_render_desc.filter_width is meant to take Cycles' value unchanged. Cycles doubles the
 * width for this filter (filter_table() in its film.cpp), so its window spans offsets in
 * [-1.5, 1.5] px; a filter that spans only [-0.75, 0.75] shows here as edges that are too sharp
 * (max difference about 0.25). */
#define MASK_SAMPLES 256
#define MASK_FILTER_WIDTH 1.5
#define MASK_MAX_DIFF_TOL 0.1
#define MASK_MEAN_DIFF_TOL 2e-3
#define MASK_CENTROID_TOL 0.05

typedef struct ref_point {
    double world[3];
    double raster[2]; /* pixels from the top-left corner, x right, y down */
} ref_point;

typedef struct ref_config {
    char name[128];
    rel_camera_desc camera;
    uint32_t width, height;
    double pixel_aspect_x, pixel_aspect_y;
    ref_point points[MAX_POINTS];
    size_t point_count;
    double quads[MAX_QUADS][12]; /* four world-space corners each */
    size_t quad_count;
    char alpha_file[256];
} ref_config;

typedef struct reference {
    char dir[4096];
    ref_config configs[MAX_CONFIGS];
    size_t count;
} reference;

/* The keys every configuration block must give, one bit each. */
enum {
    KEY_TYPE = 1 << 0,
    KEY_MATRIX = 1 << 1,
    KEY_FOCAL = 1 << 2,
    KEY_SENSOR_W = 1 << 3,
    KEY_SENSOR_H = 1 << 4,
    KEY_FIT = 1 << 5,
    KEY_SHIFT_X = 1 << 6,
    KEY_SHIFT_Y = 1 << 7,
    KEY_ORTHO = 1 << 8,
    KEY_CLIP_START = 1 << 9,
    KEY_CLIP_END = 1 << 10,
    KEY_WIDTH = 1 << 11,
    KEY_HEIGHT = 1 << 12,
    KEY_ASPECT_X = 1 << 13,
    KEY_ASPECT_Y = 1 << 14,
    KEY_ALPHA = 1 << 15,
    KEY_ALL = (1 << 16) - 1
};

/* Parses exactly n numbers from s; anything else on the line is an error. */
static int parse_numbers(const char *s, double *out, int n)
{
    char *end;
    for (int i = 0; i < n; i++) {
        errno = 0;
        out[i] = strtod(s, &end);
        if (end == s || errno != 0)
            return -1;
        s = end;
    }
    while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n')
        s++;
    return *s == '\0' ? 0 : -1;
}

/* Parses one positive integer no larger than 65536 (a resolution). */
static int parse_size(const char *s, uint32_t *out)
{
    double v;
    if (parse_numbers(s, &v, 1) != 0 || !(v >= 1.0 && v <= 65536.0) || v != (double)(uint32_t)v)
        return -1;
    *out = (uint32_t)v;
    return 0;
}

/* Copies a single word (no spaces) into out; fails if it does not fit. */
static int parse_word(const char *s, char *out, size_t size)
{
    size_t n = strcspn(s, " \t\r\n");
    if (n == 0 || n >= size || s[n + strspn(s + n, " \t\r\n")] != '\0')
        return -1;
    memcpy(out, s, n);
    out[n] = '\0';
    return 0;
}

/* Applies one "key values" line to the configuration being read. Returns the key's bit (0 for
 * repeatable keys), or -1 if the line is malformed. */
static int apply_key(ref_config *c, const char *key, const char *v)
{
    rel_camera_desc *d = &c->camera;
    char word[64];
    double x[12];
    if (strcmp(key, "type") == 0) {
        if (parse_word(v, word, sizeof word) != 0)
            return -1;
        if (strcmp(word, "perspective") == 0)
            d->type = REL_CAMERA_PERSPECTIVE;
        else if (strcmp(word, "orthographic") == 0)
            d->type = REL_CAMERA_ORTHOGRAPHIC;
        else
            return -1;
        return KEY_TYPE;
    }
    if (strcmp(key, "sensor_fit") == 0) {
        if (parse_word(v, word, sizeof word) != 0)
            return -1;
        if (strcmp(word, "AUTO") == 0)
            d->sensor_fit = REL_SENSOR_FIT_AUTO;
        else if (strcmp(word, "HORIZONTAL") == 0)
            d->sensor_fit = REL_SENSOR_FIT_HORIZONTAL;
        else if (strcmp(word, "VERTICAL") == 0)
            d->sensor_fit = REL_SENSOR_FIT_VERTICAL;
        else
            return -1;
        return KEY_FIT;
    }
    if (strcmp(key, "matrix_world") == 0)
        return parse_numbers(v, d->matrix_world, 16) == 0 ? KEY_MATRIX : -1;
    if (strcmp(key, "width") == 0)
        return parse_size(v, &c->width) == 0 ? KEY_WIDTH : -1;
    if (strcmp(key, "height") == 0)
        return parse_size(v, &c->height) == 0 ? KEY_HEIGHT : -1;
    if (strcmp(key, "alpha") == 0)
        return parse_word(v, c->alpha_file, sizeof c->alpha_file) == 0 ? KEY_ALPHA : -1;
    if (strcmp(key, "exr") == 0)
        return 0; /* the full render, for people; the test reads the alpha grid */
    if (strcmp(key, "point") == 0) {
        if (c->point_count == MAX_POINTS || parse_numbers(v, x, 5) != 0)
            return -1;
        ref_point *p = &c->points[c->point_count++];
        memcpy(p->world, x, sizeof p->world);
        memcpy(p->raster, x + 3, sizeof p->raster);
        return 0;
    }
    if (strcmp(key, "quad") == 0) {
        if (c->quad_count == MAX_QUADS || parse_numbers(v, c->quads[c->quad_count], 12) != 0)
            return -1;
        c->quad_count++;
        return 0;
    }
    static const struct {
        const char *key;
        size_t offset; /* into ref_config */
        int bit;
    } scalars[] = {
        {"focal_length", offsetof(ref_config, camera.focal_length), KEY_FOCAL},
        {"sensor_width", offsetof(ref_config, camera.sensor_width), KEY_SENSOR_W},
        {"sensor_height", offsetof(ref_config, camera.sensor_height), KEY_SENSOR_H},
        {"shift_x", offsetof(ref_config, camera.shift_x), KEY_SHIFT_X},
        {"shift_y", offsetof(ref_config, camera.shift_y), KEY_SHIFT_Y},
        {"ortho_scale", offsetof(ref_config, camera.ortho_scale), KEY_ORTHO},
        {"clip_start", offsetof(ref_config, camera.clip_start), KEY_CLIP_START},
        {"clip_end", offsetof(ref_config, camera.clip_end), KEY_CLIP_END},
        {"pixel_aspect_x", offsetof(ref_config, pixel_aspect_x), KEY_ASPECT_X},
        {"pixel_aspect_y", offsetof(ref_config, pixel_aspect_y), KEY_ASPECT_Y},
    };
    for (size_t i = 0; i < sizeof scalars / sizeof scalars[0]; i++)
        if (strcmp(key, scalars[i].key) == 0)
            return parse_numbers(v, (double *)((char *)c + scalars[i].offset), 1) == 0
                       ? scalars[i].bit
                       : -1;
    return -1;
}

/* Reads OUTDIR/reference.txt (format documented in tests/blender/camera_framing.py). Returns 0
 * on success; on failure prints why and returns -1. */
static int load_reference(reference *ref)
{
    const char *dir = getenv("REL_CAMERA_REFERENCE");
    if (!dir || !*dir) {
        fprintf(stderr, "REL_CAMERA_REFERENCE is not set; run through ctest, which renders the "
                        "reference with Blender first\n");
        return -1;
    }
    if (strlen(dir) >= sizeof ref->dir) {
        fprintf(stderr, "REL_CAMERA_REFERENCE is too long\n");
        return -1;
    }
    strcpy(ref->dir, dir);
    char path[sizeof ref->dir + 32];
    snprintf(path, sizeof path, "%s/reference.txt", dir);
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "%s: %s\n", path, strerror(errno));
        return -1;
    }
    int status = -1, version = 0, line_no = 0;
    long declared = -1;
    ref_config *cur = NULL;
    unsigned seen = 0;
    char line[LINE_CHARS];
    while (fgets(line, sizeof line, f)) {
        line_no++;
        if (!strchr(line, '\n') && !feof(f)) {
            fprintf(stderr, "%s:%d: line too long\n", path, line_no);
            goto out;
        }
        char *key = line + strspn(line, " \t");
        if (*key == '#' || *key == '\n' || *key == '\0')
            continue;
        size_t key_len = strcspn(key, " \t\r\n");
        char *values = key + key_len;
        values += strspn(values, " \t");
        key[key_len] = '\0';
        if (strcmp(key, "relativistic_camera_reference") == 0) {
            double v;
            if (parse_numbers(values, &v, 1) != 0 || v != 1.0) {
                fprintf(stderr, "%s:%d: unsupported reference version\n", path, line_no);
                goto out;
            }
            version = 1;
        } else if (strcmp(key, "config_count") == 0) {
            double v;
            if (parse_numbers(values, &v, 1) != 0 || v < 0.0 || v > MAX_CONFIGS) {
                fprintf(stderr, "%s:%d: bad config_count\n", path, line_no);
                goto out;
            }
            declared = (long)v;
        } else if (strcmp(key, "config") == 0) {
            if (cur || ref->count == MAX_CONFIGS) {
                fprintf(stderr, "%s:%d: unexpected 'config'\n", path, line_no);
                goto out;
            }
            cur = &ref->configs[ref->count];
            memset(cur, 0, sizeof *cur);
            /* Velocity, reference and observation time stay zero: everything is at rest. */
            rel_camera_desc_default(&cur->camera);
            if (parse_word(values, cur->name, sizeof cur->name) != 0) {
                fprintf(stderr, "%s:%d: bad configuration name\n", path, line_no);
                goto out;
            }
            seen = 0;
        } else if (strcmp(key, "end") == 0) {
            if (!cur || seen != KEY_ALL) {
                fprintf(stderr, "%s:%d: configuration incomplete (keys 0x%x of 0x%x)\n", path,
                        line_no, seen, (unsigned)KEY_ALL);
                goto out;
            }
            ref->count++;
            cur = NULL;
        } else {
            int bit = cur ? apply_key(cur, key, values) : -1;
            if (bit < 0 || (seen & (unsigned)bit)) {
                fprintf(stderr, "%s:%d: bad or repeated line '%s'\n", path, line_no, key);
                goto out;
            }
            seen |= (unsigned)bit;
        }
    }
    if (version != 1 || cur || declared != (long)ref->count) {
        fprintf(stderr, "%s: truncated or malformed (%zu configurations, %ld declared)\n", path,
                ref->count, declared);
        goto out;
    }
    status = 0;
out:
    fclose(f);
    return status;
}

/* Reads a Cycles alpha grid: "width height", then the rows, top row first. */
static float *load_alpha(const reference *ref, const ref_config *c)
{
    char path[sizeof ref->dir + sizeof c->alpha_file + 2];
    snprintf(path, sizeof path, "%s/%s", ref->dir, c->alpha_file);
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "%s: %s\n", path, strerror(errno));
        return NULL;
    }
    size_t count = (size_t)c->width * c->height;
    float *alpha = malloc(count * sizeof *alpha);
    unsigned w = 0, h = 0;
    int ok = alpha && fscanf(f, "%u %u", &w, &h) == 2 && w == c->width && h == c->height;
    for (size_t i = 0; ok && i < count; i++)
        ok = fscanf(f, "%f", &alpha[i]) == 1 && isfinite(alpha[i]);
    /* Nothing may follow the last row. */
    char extra;
    if (ok && fscanf(f, " %c", &extra) == 1)
        ok = 0;
    fclose(f);
    if (!ok) {
        fprintf(stderr, "%s: not a %ux%u alpha grid\n", path, c->width, c->height);
        free(alpha);
        return NULL;
    }
    return alpha;
}

static void print_error(void *user, rel_result code, const char *message)
{
    const char *config = user;
    fprintf(stderr, "relativistic error in '%s' (%s): %s\n", config, rel_result_string(code),
            message);
}

REL_TEST(camera, blender_projection)
{
    reference *ref = calloc(1, sizeof *ref);
    CHECK(ref != NULL);
    if (!ref)
        return;
    CHECK(load_reference(ref) == 0);
    CHECK(ref->count >= MIN_CONFIGS);
    for (size_t k = 0; k < ref->count; k++) {
        const ref_config *c = &ref->configs[k];
        rel_camera cam;
        char err[256];
        rel_result r = rel_camera_init(&cam, &c->camera, c->width, c->height, c->pixel_aspect_x,
                                       c->pixel_aspect_y, err, sizeof err);
        if (r != REL_OK) {
            fprintf(stderr, "%s: rel_camera_init: %s\n", c->name, err);
            CHECK(r == REL_OK);
            continue;
        }
        CHECK(c->point_count >= 8);
        int ortho = c->camera.type == REL_CAMERA_ORTHOGRAPHIC;
        double worst = 0.0;
        for (size_t i = 0; i < c->point_count; i++) {
            const ref_point *p = &c->points[i];
            rel_camera_ray ray = rel_camera_generate(&cam, p->raster[0], p->raster[1], NULL);
            /* The ray is in the camera's rest frame with the camera at the spatial origin; at
             * rest that is the world translated by the camera position. */
            rel_vec3 to = rel_v3_sub(rel_v3(p->world[0], p->world[1], p->world[2]),
                                     rel_v3_add(cam.position, ray.origin));
            double along = rel_v3_dot(to, ray.dir);
            CHECK(along > 0.0);
            double err_measure;
            if (ortho) {
                /* Perpendicular distance from the point to the ray, per unit of frame. */
                err_measure = rel_v3_length(rel_v3_madd(to, ray.dir, -along)) /
                              c->camera.ortho_scale;
                CHECK_NEAR(err_measure, 0.0, ORTHO_DISTANCE_TOL);
            } else {
                /* The angle between the ray and the direction to the point, robust near 0. */
                err_measure = atan2(rel_v3_length(rel_v3_cross(ray.dir, to)), along);
                CHECK_NEAR(err_measure, 0.0, PERSPECTIVE_ANGLE_TOL);
            }
            if (err_measure > worst)
                worst = err_measure;
        }
        printf("%-40s %zu points, worst %s %.2e\n", c->name, c->point_count,
               ortho ? "distance / ortho_scale" : "angle (rad)", worst);
    }
    free(ref);
}

/* Differences between our alpha and Cycles' over one image. */
typedef struct mask_stats {
    double max_diff, mean_diff;
    double centroid_ours[2], centroid_cycles[2]; /* alpha-weighted, in raster pixels */
    double coverage_ours, coverage_cycles;       /* sum of alpha, in pixels */
} mask_stats;

static mask_stats compare_masks(const float *rgba_ours, const float *alpha_cycles, uint32_t w,
                                uint32_t h)
{
    mask_stats s;
    memset(&s, 0, sizeof s);
    double sum_diff = 0.0, mo[2] = {0.0, 0.0}, mc[2] = {0.0, 0.0};
    for (uint32_t y = 0; y < h; y++) {
        for (uint32_t x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            double a = rgba_ours[4 * i + 3], b = alpha_cycles[i];
            double d = fabs(a - b);
            if (d > s.max_diff)
                s.max_diff = d;
            sum_diff += d;
            /* Pixel centres are at half-integers. */
            double px = x + 0.5, py = y + 0.5;
            s.coverage_ours += a;
            s.coverage_cycles += b;
            mo[0] += a * px;
            mo[1] += a * py;
            mc[0] += b * px;
            mc[1] += b * py;
        }
    }
    s.mean_diff = sum_diff / ((double)w * h);
    for (int k = 0; k < 2; k++) {
        s.centroid_ours[k] = s.coverage_ours > 0.0 ? mo[k] / s.coverage_ours : NAN;
        s.centroid_cycles[k] = s.coverage_cycles > 0.0 ? mc[k] / s.coverage_cycles : NAN;
    }
    return s;
}

/* Renders one configuration's quads with the engine into a newly allocated RGBA buffer. */
static float *render_quads(const ref_config *c)
{
    rel_context_t ctx = NULL;
    rel_scene_t scene = NULL;
    float *positions = NULL, *rgba = NULL;
    uint32_t *indices = NULL;
    int ok = 0;
    /* The configuration's name reaches the error callback, so messages say which one failed. */
    if (rel_context_create(print_error, (void *)c->name, &ctx) != REL_OK)
        goto out;
    if (rel_scene_create(ctx, &scene) != REL_OK)
        goto out;
    rel_material_desc mat = {.name = "quad", .base_color = {1.0f, 1.0f, 1.0f}, .ior = 1.45f};
    uint32_t mat_index;
    if (rel_scene_add_material(scene, &mat, &mat_index) != REL_OK)
        goto out;
    positions = malloc(c->quad_count * 12 * sizeof *positions);
    indices = malloc(c->quad_count * 6 * sizeof *indices);
    if (!positions || !indices)
        goto out;
    for (size_t q = 0; q < c->quad_count; q++) {
        /* Blender stores vertices in single precision: the cast is exact. */
        for (int j = 0; j < 12; j++)
            positions[12 * q + j] = (float)c->quads[q][j];
        /* Two triangles per quad; the quads are planar, so the diagonal does not matter. */
        static const uint32_t corners[6] = {0, 1, 2, 0, 2, 3};
        for (int j = 0; j < 6; j++)
            indices[6 * q + j] = (uint32_t)(4 * q) + corners[j];
    }
    rel_mesh_desc mesh;
    rel_mesh_desc_default(&mesh); /* identity matrix_world, at rest */
    mesh.name = "quads";
    mesh.positions = positions;
    mesh.vertex_count = 4 * c->quad_count;
    mesh.indices = indices;
    mesh.triangle_count = 2 * c->quad_count;
    mesh.material_index = mat_index;
    uint32_t mesh_index;
    if (rel_scene_add_mesh(scene, &mesh, &mesh_index) != REL_OK)
        goto out;
    rel_render_desc desc;
    rel_render_desc_default(&desc);
    desc.width = c->width;
    desc.height = c->height;
    desc.pixel_aspect_x = c->pixel_aspect_x;
    desc.pixel_aspect_y = c->pixel_aspect_y;
    desc.integrator = REL_INTEGRATOR_ALBEDO;
    desc.samples = MASK_SAMPLES;
    desc.seed = 0;
    desc.filter = REL_FILTER_BLACKMAN_HARRIS;
    desc.filter_width = MASK_FILTER_WIDTH;
    desc.light_delay = 1;
    desc.film_transparent = 1;
    rgba = malloc((size_t)c->width * c->height * 4 * sizeof *rgba);
    if (!rgba)
        goto out;
    rel_film film = {.rgba = rgba};
    if (rel_render(scene, &c->camera, &desc, &film, NULL) != REL_OK)
        goto out;
    ok = 1;
out:
    if (!ok) {
        fprintf(stderr, "%s: could not render the quads\n", c->name);
        free(rgba);
        rgba = NULL;
    }
    free(positions);
    free(indices);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return rgba;
}

REL_TEST(camera, cycles_masks)
{
    reference *ref = calloc(1, sizeof *ref);
    CHECK(ref != NULL);
    if (!ref)
        return;
    CHECK(load_reference(ref) == 0);
    CHECK(ref->count >= MIN_CONFIGS);
    printf("%-40s %9s %9s %19s %9s\n", "configuration", "max diff", "mean diff", "centroid offset",
           "coverage");
    for (size_t k = 0; k < ref->count; k++) {
        const ref_config *c = &ref->configs[k];
        CHECK(c->quad_count > 0);
        float *cycles = load_alpha(ref, c);
        float *ours = cycles ? render_quads(c) : NULL;
        CHECK(cycles != NULL);
        CHECK(ours != NULL);
        if (cycles && ours) {
            mask_stats s = compare_masks(ours, cycles, c->width, c->height);
            double dx = s.centroid_ours[0] - s.centroid_cycles[0];
            double dy = s.centroid_ours[1] - s.centroid_cycles[1];
            printf("%-40s %9.4f %9.2e %+9.4f %+9.4f %9.2f\n", c->name, s.max_diff, s.mean_diff,
                   dx, dy, s.coverage_ours);
            /* An empty image would make every comparison pass vacuously. */
            CHECK(s.coverage_cycles > 10.0);
            CHECK_NEAR(s.max_diff, 0.0, MASK_MAX_DIFF_TOL);
            CHECK_NEAR(s.mean_diff, 0.0, MASK_MEAN_DIFF_TOL);
            CHECK_NEAR(dx, 0.0, MASK_CENTROID_TOL);
            CHECK_NEAR(dy, 0.0, MASK_CENTROID_TOL);
        }
        free(ours);
        free(cycles);
    }
    free(ref);
}
