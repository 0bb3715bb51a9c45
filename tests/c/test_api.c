/* Bad input: every call returns a specific code and a message naming the object. */
#include "test.h"
#include "render_util.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const float tri_positions[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
static const uint32_t tri_indices[] = {0, 1, 2};

/* A cube cage of six quads, for the subdivision tests. */
static const float cube[24] = {-1, -1, -1, 1, -1, -1, 1, 1, -1, -1, 1, -1,
                               -1, -1, 1,  1, -1, 1,  1, 1, 1,  -1, 1, 1};
static const uint32_t sizes[6] = {4, 4, 4, 4, 4, 4};
static const uint32_t faces[24] = {0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4,
                                   2, 3, 7, 6, 1, 2, 6, 5, 0, 4, 7, 3};

static void triangle_desc(rel_mesh_desc *m, const char *name)
{
    rel_mesh_desc_default(m);
    m->name = name;
    m->positions = tri_positions;
    m->vertex_count = 3;
    m->indices = tri_indices;
    m->triangle_count = 1;
}

REL_TEST(api, mesh_errors_name_the_object)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    uint32_t mat;
    rel_material_desc md = {.name = "Paint", .base_color = {0.5f, 0.5f, 0.5f}, .ior = 1.45f};
    CHECK(rel_scene_add_material(scene, &md, &mat) == REL_OK);

    rel_mesh_desc m;
    triangle_desc(&m, "Rocket");
    m.velocity[0] = 0.8;
    m.velocity[1] = 0.7; /* |v| = 1.063 c */
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_SUPERLUMINAL);
    CHECK(strstr(e.last, "Rocket") != NULL && strstr(e.last, "speed") != NULL);

    triangle_desc(&m, "Photon");
    m.velocity[2] = 1.0; /* exactly c */
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_SUPERLUMINAL);
    CHECK(strstr(e.last, "Photon") != NULL);

    triangle_desc(&m, "Ghost");
    m.velocity[0] = NAN;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_NOT_FINITE);
    CHECK(strstr(e.last, "Ghost") != NULL);

    float bad_positions[9];
    memcpy(bad_positions, tri_positions, sizeof bad_positions);
    bad_positions[4] = INFINITY;
    triangle_desc(&m, "Spiky");
    m.positions = bad_positions;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_NOT_FINITE);
    CHECK(strstr(e.last, "Spiky") != NULL && strstr(e.last, "vertex 1") != NULL);

    const uint32_t bad_indices[] = {0, 1, 3};
    triangle_desc(&m, "Broken");
    m.indices = bad_indices;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_BAD_INDEX);
    CHECK(strstr(e.last, "Broken") != NULL && strstr(e.last, "vertex 3") != NULL);

    triangle_desc(&m, "Empty");
    m.triangle_count = 0;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_EMPTY_MESH);
    CHECK(strstr(e.last, "Empty") != NULL);

    triangle_desc(&m, "Unpainted");
    m.material_index = 7;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_BAD_INDEX);
    CHECK(strstr(e.last, "Unpainted") != NULL && strstr(e.last, "material 7") != NULL);

    triangle_desc(&m, "Flat");
    m.matrix_world[5] = 0.0; /* zero scale on Y */
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Flat") != NULL && strstr(e.last, "singular") != NULL);

    rel_material_desc bad = {.name = "Glow", .base_color = {NAN, 0, 0}, .ior = 1.45f};
    CHECK(rel_scene_add_material(scene, &bad, &mat) == REL_ERROR_NOT_FINITE);
    CHECK(strstr(e.last, "Glow") != NULL);
    rel_material_desc coat = {.name = "Coat", .base_color = {0.5f, 0.5f, 0.5f}, .ior = 1.45f,
                              .mirror_ior = 0.5f, .mirror_grazing = 1.0f};
    CHECK(rel_scene_add_material(scene, &coat, &mat) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Coat") != NULL && strstr(e.last, "Fresnel index") != NULL);
    coat.mirror_ior = 1.5f;
    coat.mirror_grazing = 1.5f;
    CHECK(rel_scene_add_material(scene, &coat, &mat) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Coat") != NULL && strstr(e.last, "grazing") != NULL);

    /* None of the failures added anything: the scene renders empty. */
    triangle_desc(&m, "Good");
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
    int before = e.count;

    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    cam.velocity[0] = 1.5;
    rel_render_desc rd;
    test_render_desc(&rd, 8, 8);
    test_film f;
    test_film_alloc(&f, 8, 8);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_ERROR_SUPERLUMINAL);
    CHECK(strstr(e.last, "camera") != NULL);
    cam.velocity[0] = 0.0;
    cam.clip_end = cam.clip_start;
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "clip") != NULL);
    test_camera_desc(&cam, 0.5);
    rd.samples = 0;
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "samples") != NULL);
    rd.samples = 1;
    rel_film no_rgba = f.film;
    no_rgba.rgba = NULL;
    CHECK(rel_render(scene, &cam, &rd, &no_rgba, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(e.count == before + 4);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    CHECK(e.count == before + 4);
    test_film_free(&f);

    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    /* Destroying NULL is a no-op. */
    rel_scene_destroy(NULL);
    rel_context_destroy(NULL);
    CHECK(strcmp(rel_result_string(REL_ERROR_SUPERLUMINAL), "speed not below the speed of light") == 0);
}

/* An empty scene, and a camera looking away from everything, give a transparent image; with an
 * opaque film the background colour with alpha 1. */
REL_TEST(api, empty_scene_and_background)
{
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(NULL, NULL, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    rel_render_desc rd;
    test_render_desc(&rd, 16, 8);
    test_film f;
    test_film_alloc(&f, 16, 8);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    float maxv = 0.0f;
    for (size_t i = 0; i < 16 * 8 * 4; i++)
        maxv = fmaxf(maxv, fabsf(f.film.rgba[i]));
    CHECK(maxv == 0.0f);
    CHECK(f.film.depth[5] == 1e10f && f.film.doppler[5] == 1.0f);
    rd.film_transparent = 0;
    rd.background[0] = 0.25f;
    rd.background[1] = 0.5f;
    rd.background[2] = 0.75f;
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    CHECK(f.film.rgba[4 * 9 + 0] == 0.25f && f.film.rgba[4 * 9 + 2] == 0.75f &&
          f.film.rgba[4 * 9 + 3] == 1.0f);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Subdivision through the C API: the refined cube has V + E + F vertices per level, its corner
 * goes to the Catmull-Clark limit point (1/2, 1/2, 1/2) of the cube [-1, 1]^3 (the refined
 * control point is 5/9 without the limit), and a bad cage is refused naming the mesh. */
REL_TEST(api, subdivision_cube_closed_form)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    rel_scene_create(ctx, &scene);
    uint32_t mat;
    rel_material_desc md = {.name = "Paint", .base_color = {0.5f, 0.5f, 0.5f}, .ior = 1.45f};
    rel_scene_add_material(scene, &md, &mat);
    const size_t expect_vertices[3] = {26, 98, 386};
    for (uint32_t level = 1; level <= 3; level++)
        for (int limit = 0; limit <= 1; limit++) {
            rel_subdiv_desc d;
            rel_subdiv_desc_default(&d);
            d.name = "Box";
            d.positions = cube;
            d.vertex_count = 8;
            d.face_sizes = sizes;
            d.face_count = 6;
            d.face_vertices = faces;
            d.level = level;
            d.boundary = REL_SUBDIV_BOUNDARY_SMOOTH_ALL;
            d.use_limit_surface = limit;
            d.material_index = mat;
            uint32_t index;
            CHECK(rel_scene_add_subdiv_mesh(scene, &d, &index) == REL_OK);
            size_t count;
            CHECK(rel_scene_get_mesh_vertices(scene, index, NULL, 0, &count) == REL_OK);
            CHECK(count == expect_vertices[level - 1]);
            float *p = malloc(count * 3 * sizeof(float));
            CHECK(rel_scene_get_mesh_vertices(scene, index, p, count, &count) == REL_OK);
            double corner = 0.0;
            for (size_t i = 0; i < count; i++)
                corner = fmax(corner, (p[3 * i] + p[3 * i + 1] + p[3 * i + 2]) / 3.0);
            free(p);
            /* Uniform refinement moves the corner to 5/9, then 0.509..., 0.5015... (the
             * control points converge to the limit); the limit is 1/2 at every level. */
            if (limit)
                CHECK_NEAR(corner, 0.5, 1e-6);
            else if (level == 1)
                CHECK_NEAR(corner, 5.0 / 9.0, 1e-6);
            else
                CHECK(corner > 0.5 && corner < 5.0 / 9.0);
        }
    rel_subdiv_desc bad;
    rel_subdiv_desc_default(&bad);
    const uint32_t bad_sizes[1] = {2};
    bad.name = "Sliver";
    bad.positions = cube;
    bad.vertex_count = 8;
    bad.face_sizes = bad_sizes;
    bad.face_count = 1;
    bad.face_vertices = faces;
    CHECK(rel_scene_add_subdiv_mesh(scene, &bad, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Sliver") != NULL);
    const uint32_t bad_faces[4] = {0, 1, 2, 9};
    bad.face_sizes = sizes;
    bad.face_vertices = bad_faces;
    CHECK(rel_scene_add_subdiv_mesh(scene, &bad, NULL) == REL_ERROR_BAD_INDEX);
    CHECK(strstr(e.last, "Sliver") != NULL && strstr(e.last, "vertex 9") != NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Descriptors carry their size: a caller built against an older, smaller header gets defaults
 * for the fields it lacks (whatever lies past its struct in memory is never read), one built
 * against a newer, larger header is refused with a message, and 0 means this header's size. */
REL_TEST(api, descriptor_sizes_and_version)
{
    CHECK(rel_version() == REL_VERSION);
    CHECK(rel_version() >> 16 == REL_VERSION_MAJOR && (rel_version() & 0xffff) == REL_VERSION_MINOR);
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    rel_material_desc md;
    rel_material_desc_default(&md);
    CHECK(md.struct_size == sizeof md);
    md.name = "Paint";
    md.base_color[0] = md.base_color[1] = md.base_color[2] = 0.5f;
    uint32_t mat;
    /* An older caller's material: its struct ends before the closure list, so the garbage
     * there must not be read (a list pointer of 1 would crash). */
    md.closures = (const rel_closure_desc *)(uintptr_t)1;
    md.closure_count = 3;
    md.struct_size = (uint32_t)offsetof(rel_material_desc, closures);
    CHECK(rel_scene_add_material(scene, &md, &mat) == REL_OK);
    md.struct_size = sizeof md + 16;
    CHECK(rel_scene_add_material(scene, &md, &mat) == REL_ERROR_UNSUPPORTED);
    CHECK(strstr(e.last, "rel_material_desc") != NULL && strstr(e.last, "newer") != NULL);
    md.struct_size = 2;
    CHECK(rel_scene_add_material(scene, &md, &mat) == REL_ERROR_INVALID_ARGUMENT);

    rel_mesh_desc m;
    triangle_desc(&m, "Tri");
    m.material_index = mat;
    m.vertex_count = 3;
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
    m.struct_size = 0; /* this header's size */
    CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);

    /* A render description that ends before its progress callback and cancel flag: the
     * garbage beyond must be ignored (both would crash if used). */
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    rel_render_desc rd;
    test_render_desc(&rd, 8, 8);
    rd.progress = (rel_progress_fn)(uintptr_t)1;
    rd.cancel = (const volatile int *)(uintptr_t)1;
    rd.struct_size = (uint32_t)offsetof(rel_render_desc, progress);
    test_film f;
    CHECK(test_film_alloc(&f, 8, 8) == 0);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
    CHECK(test_film_finite(&f));
    rd.struct_size = sizeof rd + 8;
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_ERROR_UNSUPPORTED);
    CHECK(strstr(e.last, "rel_render_desc") != NULL);
    cam.struct_size = sizeof cam + 8;
    rd.struct_size = sizeof rd;
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_ERROR_UNSUPPORTED);
    CHECK(strstr(e.last, "rel_camera_desc") != NULL);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Input that used to be accepted silently: NaN vertex creases, creases on vertex pairs that are
 * no edge of the cage, a NaN index of refraction on a material without glass, and a NaN pixel
 * aspect, which must be reported by name. */
REL_TEST(api, silently_accepted_input_is_refused)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    uint32_t mat;
    rel_material_desc md = {.name = "Tinted", .base_color = {0.5f, 0.5f, 0.5f}, .ior = NAN};
    CHECK(rel_scene_add_material(scene, &md, &mat) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Tinted") != NULL && strstr(e.last, "refraction") != NULL);
    rel_closure_desc glossy = {.type = REL_CLOSURE_GLOSSY, .color = {1, 1, 1}, .ior = NAN};
    rel_material_desc listed = {.name = "Listed", .closures = &glossy, .closure_count = 1};
    CHECK(rel_scene_add_material(scene, &listed, &mat) == REL_ERROR_NOT_FINITE);
    CHECK(strstr(e.last, "Listed") != NULL);
    /* Beckmann only for an isotropic glossy lobe that is no layer; flags are 0 or 1. */
    glossy.ior = 1.45f;
    glossy.beckmann = 1;
    glossy.layer = 1;
    CHECK(rel_scene_add_material(scene, &listed, &mat) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Listed") != NULL && strstr(e.last, "beckmann") != NULL);
    glossy.layer = 0;
    glossy.valid_reflection = 2;
    CHECK(rel_scene_add_material(scene, &listed, &mat) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "valid_reflection") != NULL);
    glossy.valid_reflection = 1;
    CHECK(rel_scene_add_material(scene, &listed, &mat) == REL_OK);
    md.ior = 1.45f;
    CHECK(rel_scene_add_material(scene, &md, &mat) == REL_OK);

    rel_subdiv_desc d;
    rel_subdiv_desc_default(&d);
    d.name = "Box";
    d.positions = cube;
    d.vertex_count = 8;
    d.face_sizes = sizes;
    d.face_count = 6;
    d.face_vertices = faces;
    d.material_index = mat;
    float vertex_creases[8] = {0, 0, 0, NAN, 0, 0, 0, 0};
    d.vertex_creases = vertex_creases;
    CHECK(rel_scene_add_subdiv_mesh(scene, &d, NULL) == REL_ERROR_NOT_FINITE);
    CHECK(strstr(e.last, "Box") != NULL && strstr(e.last, "vertex 3") != NULL);
    d.vertex_creases = NULL;
    const uint32_t diagonal[2] = {0, 2}, edge[2] = {0, 1};
    const float sharp = 1.0f;
    d.crease_edges = diagonal; /* a face's diagonal, not an edge */
    d.crease_values = &sharp;
    d.crease_count = 1;
    CHECK(rel_scene_add_subdiv_mesh(scene, &d, NULL) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "Box") != NULL && strstr(e.last, "edge") != NULL);
    d.crease_edges = edge;
    CHECK(rel_scene_add_subdiv_mesh(scene, &d, NULL) == REL_OK);

    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    rel_render_desc rd;
    test_render_desc(&rd, 8, 8);
    rd.pixel_aspect_y = NAN;
    test_film f;
    CHECK(test_film_alloc(&f, 8, 8) == 0);
    CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_ERROR_NOT_FINITE);
    CHECK(strstr(e.last, "pixel aspect y") != NULL);
    test_film_free(&f);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}
