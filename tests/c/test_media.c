/* Light is slower in glass: c / n in the medium's rest frame. An orthographic camera looks down
 * -z through a glass slab at an emitting half-plane; where the half-plane's edge appears shows
 * when its light left it (the half-plane moving) or where the light went inside the slab (the
 * slab moving), and the Emission Time pass, which sees through clear glass, says when. Each case is compared with the same slab of index 1, and the shift with the
 * closed forms of special relativity (docs/physics.md, "Light in moving media"). */
#include "test.h"
#include "render_util.h"

#include <math.h>
#include <string.h>

enum { MW = 400, MH = 8 };

/* A box x, y in [-w, w], z in [z_front - depth, z_front], moving at v; with depth 0 only its
 * front face (an open surface, a pane of one face: no medium). */
static rel_result add_box(rel_scene_t scene, const char *name, uint32_t material, double w,
                          double z_front, double depth, const double v[3])
{
    float pos[24];
    for (int i = 0; i < 8; i++) {
        pos[3 * i + 0] = (float)((i & 1) ? w : -w);
        pos[3 * i + 1] = (float)((i & 2) ? w : -w);
        pos[3 * i + 2] = (i & 4) ? (float)z_front : (float)(z_front - depth);
    }
    /* Outward-facing triangles of the six faces, the face at z_front second. */
    const uint32_t idx[36] = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4,
                              2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
    rel_mesh_desc m;
    rel_mesh_desc_default(&m);
    m.name = name;
    m.positions = pos;
    m.vertex_count = 8;
    m.indices = depth > 0.0 ? idx : idx + 6;
    m.triangle_count = depth > 0.0 ? 12 : 2;
    m.material_index = material;
    memcpy(m.velocity, v, sizeof m.velocity);
    return rel_scene_add_mesh(scene, &m, NULL);
}

/* The emitting half-plane x >= x0 (at reference time 0) at depth z, moving at v. */
static rel_result add_half_plane(rel_scene_t scene, uint32_t material, double x0, double z,
                                 const double v[3])
{
    const float pos[12] = {0, -20, 0, 40, -20, 0, 40, 20, 0, 0, 20, 0};
    const uint32_t idx[6] = {0, 1, 2, 0, 2, 3};
    rel_mesh_desc m;
    rel_mesh_desc_default(&m);
    m.name = "Edge";
    m.positions = pos;
    m.vertex_count = 4;
    m.indices = idx;
    m.triangle_count = 2;
    m.material_index = material;
    m.matrix_world[3] = x0;
    m.matrix_world[11] = z;
    memcpy(m.velocity, v, sizeof m.velocity);
    return rel_scene_add_mesh(scene, &m, NULL);
}

/* Renders the scene (slab of index n and velocity slab_v with its front at z_front at reference
 * time 0, half-plane at z = -8 moving at edge_v, its edge where it is seen about x = 0) and
 * returns the edge's apparent x. */
static double depth = 1.0; /* the slab's thickness */
static double seen_time;   /* the Emission Time pass at the film's right end, averaged */
static double seen_rgb[3]; /* the colour there */
static int spectral;       /* 1: spectral Doppler with the searchlight effect */
static double inner_n;     /* > 0: a box of this index inside the slab, half its thickness */

static double edge_seen(rel_test_state *ts, double n, const double slab_v[3], double z_front,
                        const double edge_v[3])
{
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_print_error, NULL, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    rel_closure_desc glass = {.type = REL_CLOSURE_GLASS, .color = {1, 1, 1}, .ior = (float)n};
    rel_material_desc gm = {.name = "Glass", .closures = &glass, .closure_count = 1};
    rel_material_desc lm = {.name = "Glow", .emission = {1.0f, 1.0f, 1.0f}};
    uint32_t gi, li;
    CHECK(rel_scene_add_material(scene, &gm, &gi) == REL_OK);
    CHECK(rel_scene_add_material(scene, &lm, &li) == REL_OK);
    CHECK(add_box(scene, "Slab", gi, 10.0, z_front, depth, slab_v) == REL_OK);
    if (inner_n > 0.0) {
        /* (inside it: x, y in [-5, 5], the middle half of the slab's depth) */
        rel_closure_desc water = {.type = REL_CLOSURE_GLASS, .color = {1, 1, 1},
                                  .ior = (float)inner_n};
        rel_material_desc wm = {.name = "Water", .closures = &water, .closure_count = 1};
        uint32_t wi;
        CHECK(rel_scene_add_material(scene, &wm, &wi) == REL_OK);
        CHECK(add_box(scene, "Inner", wi, 5.0, z_front - 0.25 * depth, 0.5 * depth, slab_v) ==
              REL_OK);
    }
    /* (its light leaves it about t = -8) */
    CHECK(add_half_plane(scene, li, 8.0 * edge_v[0], -8.0, edge_v) == REL_OK);
    rel_camera_desc cam;
    test_ortho_camera(&cam);
    rel_render_desc rd;
    test_render_desc(&rd, MW, MH);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = 256;
    rd.filter = REL_FILTER_BOX;
    rd.filter_width = 1.0;
    rd.max_bounces = 6;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.0f;
    if (spectral) {
        rd.doppler = REL_DOPPLER_SPECTRAL;
        rd.searchlight = 1;
    }
    test_film f;
    CHECK(test_film_alloc(&f, MW, MH) == 0);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    double row[MW];
    for (int x = 0; x < MW; x++) {
        row[x] = 0.0;
        for (int y = 0; y < MH; y++)
            row[x] += f.film.rgba[4 * (y * MW + x)] / MH;
    }
    /* Box-filtered pixels each hold the share of their width that is bright: within a window
     * about the edge, the edge is as far from the window's left side as the dark shares add up
     * to (the bright level from every column well beyond it). */
    double top = 0.0;
    for (int x = 0; x < MW; x++)
        top = row[x] > top ? row[x] : top;
    int k = 0;
    while (k < MW && row[k] < 0.5 * top)
        k++;
    double bright = 0.0;
    int count = 0;
    for (int x = k + 25; x < MW; x++, count++)
        bright += row[x];
    bright /= count > 0 ? count : 1;
    int lo = k - 20 > 0 ? k - 20 : 0, hi = k + 20 < MW ? k + 20 : MW;
    double dark = 0.0;
    for (int x = lo; x < hi; x++)
        dark += 1.0 - row[x] / bright;
    double seen = -2.0 + 4.0 * (lo + dark) / MW; /* 4 units wide */
    seen_time = seen_rgb[0] = seen_rgb[1] = seen_rgb[2] = 0.0;
    for (int y = 0; y < MH; y++)
        for (int x = MW - 100; x < MW; x++) {
            seen_time += f.film.emission_time[y * MW + x] / (100.0 * MH);
            for (int c = 0; c < 3; c++)
                seen_rgb[c] += f.film.rgba[4 * (y * MW + x) + c] / (100.0 * MH);
        }
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return seen;
}

static const double REST[3] = {0.0, 0.0, 0.0};

/* The half-plane moves sideways at v behind a slab at rest: its light spends n d in the slab
 * instead of d, so the edge is seen where it was (n - 1) d earlier: shifted by -v (n - 1) d. */
REL_TEST(media, light_in_glass_at_rest_is_late_by_n_minus_one_d)
{
    const double v[3] = {0.5, 0.0, 0.0};
    const double n = 1.5, d = 1.0;
    double vacuum = edge_seen(ts, 1.0, REST, -2.0, v), t_vacuum = seen_time;
    double glass = edge_seen(ts, n, REST, -2.0, v), t_glass = seen_time;
    double predicted = -v[0] * (n - 1.0) * d;
    fprintf(stderr, "edge behind glass at rest: shift %.5f, predicted %.5f; Emission Time "
            "%.6f, %.6f through index 1\n", glass - vacuum, predicted, t_glass, t_vacuum);
    CHECK(fabs((glass - vacuum) - predicted) <= 0.01 * fabs(predicted));
    /* The Emission Time pass sees through clear glass: the light left the half-plane at
     * t0 - 8 through index 1 (the camera at z = 0 observing at t0 = 0), (n - 1) d earlier
     * through the glass (to 1e-3: rays leave each surface 1e-5 of the slab's size beyond it). */
    CHECK_NEAR(t_vacuum, -8.0, 1e-3);
    CHECK_NEAR(t_glass - t_vacuum, -(n - 1.0) * d, 1e-3);
}

/* The slab moves along the line of sight at u, towards the camera: inside it light moves at the
 * relativistic sum w = (1/n + u) / (1 + u/n) through a thickness d / gamma whose far face runs
 * ahead at u, so it crosses in T = (d / gamma) / (w - u) and is late by T (1 - w). */
REL_TEST(media, light_in_glass_moving_along_the_ray_follows_the_velocity_sum)
{
    const double v[3] = {0.5, 0.0, 0.0};
    const double n = 1.5, d = 1.0;
    const double speeds[2] = {0.6, -0.4};
    for (int k = 0; k < 2; k++) {
        double u = speeds[k], gamma = 1.0 / sqrt(1.0 - u * u);
        const double slab[3] = {0.0, 0.0, u};
        /* (the front face well ahead of the camera when the light reaches it) */
        double z_front = -1.5;
        double vacuum = edge_seen(ts, 1.0, slab, z_front, v), t_vacuum = seen_time;
        double glass = edge_seen(ts, n, slab, z_front, v), t_glass = seen_time;
        double w = (1.0 / n + u) / (1.0 + u / n);
        double late = (d / gamma) / (w - u) * (1.0 - w);
        double predicted = -v[0] * late;
        fprintf(stderr, "edge behind glass moving at %.1f along the ray: shift %.5f, predicted "
                "%.5f (at rest %.5f); Emission Time later by %.6f, predicted %.6f\n", u,
                glass - vacuum, predicted, -v[0] * (n - 1.0) * d, t_vacuum - t_glass, late);
        CHECK(fabs((glass - vacuum) - predicted) <= 0.01 * fabs(predicted));
        CHECK_NEAR(t_vacuum - t_glass, late, 1e-3);
    }
}

/* The slab moves sideways at u before a half-plane at rest: light crossing it at normal
 * incidence in the lab is dragged along. In the slab's frame it arrives tilted by asin u,
 * refracts to asin(u / n) and crosses at 1/n; back in the lab it has moved sideways by
 * u (1 - 1/n^2) n gamma d / sqrt(1 - u^2 / n^2) (Fizeau's coefficient 1 - 1/n^2 to first order),
 * so the edge appears shifted by that much along u. */
REL_TEST(media, glass_moving_sideways_drags_light_by_fizeaus_coefficient)
{
    const double n = 1.5, d = 1.0, u = 0.5, gamma = 1.0 / sqrt(1.0 - u * u);
    const double slab[3] = {u, 0.0, 0.0};
    double vacuum = edge_seen(ts, 1.0, slab, -2.0, REST), glass = edge_seen(ts, n, slab, -2.0, REST);
    double predicted = u * (1.0 - 1.0 / (n * n)) * n * gamma * d / sqrt(1.0 - u * u / (n * n));
    fprintf(stderr, "edge behind glass moving sideways: shift %.5f, predicted %.5f (first order "
            "%.5f)\n", glass - vacuum, predicted, u * (1.0 - 1.0 / (n * n)) * n * d);
    CHECK(fabs((glass - vacuum) - predicted) <= 0.01 * fabs(predicted));
    /* At rest the slab shifts nothing at normal incidence. */
    CHECK(fabs(edge_seen(ts, n, REST, -2.0, REST) - edge_seen(ts, 1.0, REST, -2.0, REST)) <= 0.004);
}

/* A dielectric is a medium only where its mesh is closed: one face of glass (a pane modelled as
 * a single surface) bends light as Cycles does but delays nothing beyond it. */
REL_TEST(media, an_open_surface_of_glass_is_no_medium)
{
    const double v[3] = {0.5, 0.0, 0.0};
    depth = 0.0;
    double vacuum = edge_seen(ts, 1.0, REST, -2.0, v), glass = edge_seen(ts, 1.5, REST, -2.0, v);
    depth = 1.0;
    fprintf(stderr, "edge behind one face of glass: shift %.5f\n", glass - vacuum);
    CHECK(fabs(glass - vacuum) <= 0.004);
}

/* Frequency is invariant across an interface in the interface's rest frame: an emitter and a
 * camera at rest see each other through glass moving along the line of sight at 0.6c (a
 * Doppler factor of 2 into the glass's frame and back) in the colour and brightness they see
 * through the same glass at rest, with spectral Doppler and the searchlight effect (normal
 * incidence in both frames: the same Fresnel transmission). */
REL_TEST(media, colour_through_moving_glass_is_unchanged)
{
    spectral = 1;
    const double slab[3] = {0.0, 0.0, 0.6};
    edge_seen(ts, 1.5, REST, -1.5, REST);
    double still[3] = {seen_rgb[0], seen_rgb[1], seen_rgb[2]};
    edge_seen(ts, 1.5, slab, -1.5, REST);
    spectral = 0;
    fprintf(stderr, "through glass at rest %.5f %.5f %.5f, moving at 0.6c %.5f %.5f %.5f\n",
            still[0], still[1], still[2], seen_rgb[0], seen_rgb[1], seen_rgb[2]);
    for (int c = 0; c < 3; c++)
        CHECK(fabs(seen_rgb[c] - still[c]) <= 0.01 * still[c] && still[c] > 0.5);
}

/* Nested media (a glass of water): each segment is slowed by the medium it is in. A box of
 * index 1.33 fills the middle half of a slab of index 1.5: the light is late by
 * (1.5 - 1) d / 2 + (1.33 - 1) d / 2. */
REL_TEST(media, nested_media_each_slow_their_own_segment)
{
    const double v[3] = {0.5, 0.0, 0.0};
    const double d = 1.0;
    double vacuum = edge_seen(ts, 1.0, REST, -2.0, v);
    inner_n = 1.33;
    double nested = edge_seen(ts, 1.5, REST, -2.0, v), t_nested = seen_time;
    inner_n = 0.0;
    double late = 0.5 * d * (1.5 - 1.0) + 0.5 * d * (1.33 - 1.0);
    fprintf(stderr, "edge behind glass holding water: shift %.5f, predicted %.5f\n",
            nested - vacuum, -v[0] * late);
    CHECK(fabs((nested - vacuum) + v[0] * late) <= 0.01 * v[0] * late);
    CHECK_NEAR(t_nested, -8.0 - late, 1e-3);
}

/* An emitter moving through a medium at rest: the edge of a half-plane moving sideways at 0.5c
 * inside a box of water (index 1.33, from z = -2 to -12; the half-plane at z = -8) is reached
 * along the light's world-line through the water, mapped into the half-plane's own frame: it is
 * seen where it was (n - 1) 6 earlier than through a box of index 1. */
REL_TEST(media, a_moving_emitter_inside_water_is_seen_late)
{
    const double v[3] = {0.5, 0.0, 0.0};
    const double n = 1.33;
    depth = 10.0;
    double vacuum = edge_seen(ts, 1.0, REST, -2.0, v), t_vacuum = seen_time;
    double water = edge_seen(ts, n, REST, -2.0, v), t_water = seen_time;
    depth = 1.0;
    double late = (n - 1.0) * 6.0;
    fprintf(stderr, "edge moving inside water: shift %.5f, predicted %.5f; Emission Time "
            "earlier by %.6f, predicted %.6f\n", water - vacuum, -v[0] * late, t_vacuum - t_water,
            late);
    CHECK(fabs((water - vacuum) + v[0] * late) <= 0.01 * v[0] * late);
    CHECK_NEAR(t_vacuum - t_water, late, 1e-3);
}
