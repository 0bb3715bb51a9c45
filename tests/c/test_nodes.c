/* Node programs: what they compute against closed forms, how they drive closures, and how bad
 * programs are refused. Parity with Cycles' nodes is tested through Blender (test_nodes.py). */
#include "test.h"
#include "render_util.h"

#include <math.h>
#include <string.h>

#include "scene/scene.h"
#include "shade/material.h"
#include "shade/noise.h"
#include "shade/program.h"
#include "physics/spectrum.h"

/* A unit quad in the XY plane (two triangles) with UVs equal to its x, y. */
static const float quad_positions[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
static const uint32_t quad_indices[] = {0, 1, 2, 0, 2, 3};
static const float quad_uvs[] = {0, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1};

static rel_hit hit_at(uint32_t prim, float u, float v)
{
    rel_hit h;
    memset(&h, 0, sizeof h);
    h.prim = prim;
    h.u = u;
    h.v = v;
    h.dir_group = rel_v3(0.0, 0.0, -1.0);
    return h;
}

/* A scene of the quad with one material of the given closures and program. */
static rel_result quad_scene(rel_scene_t scene, const rel_closure_desc *closures, uint32_t n,
                             const rel_node_op *ops, uint32_t nops, const float *data,
                             uint32_t regs, uint32_t ndata)
{
    rel_material_desc md;
    rel_material_desc_default(&md);
    md.name = "Nodes";
    md.closures = closures;
    md.closure_count = n;
    md.program = ops;
    md.program_length = nops;
    md.program_data = data;
    md.register_count = regs;
    md.program_data_count = ndata;
    uint32_t mat;
    rel_result r = rel_scene_add_material(scene, &md, &mat);
    if (r != REL_OK)
        return r;
    rel_mesh_desc m;
    rel_mesh_desc_default(&m);
    m.name = "Quad";
    m.positions = quad_positions;
    m.vertex_count = 4;
    m.indices = quad_indices;
    m.triangle_count = 2;
    m.corner_uvs = quad_uvs;
    m.material_index = mat;
    uint32_t mesh;
    return rel_scene_add_mesh(scene, &m, &mesh);
}

static rel_closure_desc diffuse_white(void)
{
    rel_closure_desc c;
    memset(&c, 0, sizeof c);
    c.type = REL_CLOSURE_DIFFUSE;
    c.color[0] = c.color[1] = c.color[2] = 1.0f;
    return c;
}

static rel_node_op op(uint32_t code, uint32_t mode, uint32_t out, uint32_t a, uint32_t b,
                      uint32_t c)
{
    rel_node_op o;
    memset(&o, 0, sizeof o);
    o.op = code;
    o.mode = mode;
    o.out = out;
    o.in[0] = a;
    o.in[1] = b;
    o.in[2] = c;
    return o;
}

/* UV coordinates into the colour, a Math node's product of u and v into the weight of a second
 * closure, a Map Range of u into the glossy closure's roughness: at each hit the closures carry
 * exactly those values. */
REL_TEST(nodes, program_drives_closure_colour_weight_and_roughness)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    rel_closure_desc cl[2] = {diffuse_white(), diffuse_white()};
    cl[1].type = REL_CLOSURE_GLOSSY;
    cl[1].roughness = 0.9f;
    /* Registers: 0..2 UV, 3 product, 4..9 map range arguments (value, from, to), 10 result. */
    float data[11] = {0, 0, 0, 0, 0, 0, 1, 0.2f, 0.6f, 0, 0};
    rel_node_op ops[7] = {
        op(REL_OP_COORD, REL_COORD_UV, 0, 0, 0, 0),
        op(REL_OP_MATH, REL_MATH_MULTIPLY, 3, 0, 1, 0),
        op(REL_OP_MAP_RANGE, REL_MAP_LINEAR, 10, 0, 5, 6),
        op(REL_OP_BIND, REL_BIND_COLOR, 0, 0, 0, 0),
        op(REL_OP_BIND, REL_BIND_WEIGHT, 0, 3, 0, 0),
        op(REL_OP_BIND, REL_BIND_ROUGHNESS, 0, 10, 0, 0),
    };
    ops[2].in[3] = 7;
    ops[2].in[4] = 8;
    ops[2].in[5] = 9;
    ops[3].table = 0;
    ops[4].table = 1;
    ops[5].table = 1;
    CHECK(quad_scene(scene, cl, 2, ops, 6, data, 11, 11) == REL_OK);
    const rel_mesh *m = &scene->meshes[0];
    for (int i = 0; i < 20; i++) {
        float bu = 0.05f * (float)(i % 5), bv = 0.04f * (float)(i / 5) + 0.1f;
        rel_hit h = hit_at((uint32_t)(i & 1), bu, bv);
        /* Triangle 0 is (0,0) (1,0) (1,1); triangle 1 is (0,0) (1,1) (0,1). */
        double x = i & 1 ? bu : bu + bv, y = i & 1 ? bu + bv : bv;
        rel_closure_list list;
        rel_material_closures(scene, m, &h, NULL, NULL, &list);
        CHECK(list.count >= 1);
        CHECK_NEAR(list.c[0].rgb[0], x, 1e-6);
        CHECK_NEAR(list.c[0].rgb[1], y, 1e-6);
        CHECK_NEAR(list.c[0].rgb[2], 0.0, 1e-9);
        if (x * y > 0.0) {
            CHECK(list.count == 2);
            CHECK_NEAR(list.c[1].rgb[0], x * y, 1e-6);
            CHECK_NEAR(list.c[1].roughness, 0.2 + 0.4 * x, 1e-6);
            CHECK_NEAR(list.c[1].alpha, pow(0.2 + 0.4 * x, 2.0), 1e-6);
        }
    }
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Every Math operation against the closed form Blender documents, at a few arguments. */
REL_TEST(nodes, math_operations_match_closed_forms)
{
    const float args[][3] = {{0.7f, 2.5f, 0.3f}, {-1.3f, 0.4f, 1.1f}, {3.0f, -2.0f, 0.5f},
                             {0.25f, 0.0f, -0.5f}};
    for (size_t k = 0; k < sizeof args / sizeof args[0]; k++) {
        double a = args[k][0], b = args[k][1], c = args[k][2];
        double expect[REL_MATH_COUNT] = {
            [REL_MATH_ADD] = a + b,
            [REL_MATH_SUBTRACT] = a - b,
            [REL_MATH_MULTIPLY] = a * b,
            [REL_MATH_DIVIDE] = b != 0 ? a / b : 0,
            [REL_MATH_MULTIPLY_ADD] = a * b + c,
            [REL_MATH_POWER] = (a < 0 && b != floor(b)) ? 0 : pow(a, b),
            [REL_MATH_LOGARITHM] = (a > 0 && b > 0) ? log(a) / log(b) : 0,
            [REL_MATH_SQRT] = a > 0 ? sqrt(a) : 0,
            [REL_MATH_INVERSE_SQRT] = a > 0 ? 1 / sqrt(a) : 0,
            [REL_MATH_ABSOLUTE] = fabs(a),
            [REL_MATH_EXPONENT] = exp(a),
            [REL_MATH_MINIMUM] = fmin(a, b),
            [REL_MATH_MAXIMUM] = fmax(a, b),
            [REL_MATH_LESS_THAN] = a < b,
            [REL_MATH_GREATER_THAN] = a > b,
            [REL_MATH_SIGN] = (a > 0) - (a < 0),
            [REL_MATH_COMPARE] = fabs(a - b) <= fmax(c, 1e-5),
            [REL_MATH_SMOOTH_MIN] = c != 0 ? fmin(a, b) - pow(fmax(c - fabs(a - b), 0) / c, 3) * c / 6
                                           : fmin(a, b),
            [REL_MATH_SMOOTH_MAX] = c != 0 ? fmax(a, b) + pow(fmax(c - fabs(a - b), 0) / c, 3) * c / 6
                                           : fmax(a, b),
            [REL_MATH_ROUND] = floor(a + 0.5),
            [REL_MATH_FLOOR] = floor(a),
            [REL_MATH_CEIL] = ceil(a),
            [REL_MATH_TRUNC] = trunc(a),
            [REL_MATH_FRACT] = a - floor(a),
            [REL_MATH_MODULO] = b != 0 ? fmod(a, b) : 0,
            [REL_MATH_FLOORED_MODULO] = b != 0 ? a - floor(a / b) * b : 0,
            [REL_MATH_WRAP] = b != c ? a - (b - c) * floor((a - c) / (b - c)) : c,
            [REL_MATH_SNAP] = b != 0 ? floor(a / b) * b : 0,
            [REL_MATH_PINGPONG] = b != 0 ? fabs((((a - b) / (2 * b)) - floor((a - b) / (2 * b))) * 2 * b - b) : 0,
            [REL_MATH_SINE] = sin(a),
            [REL_MATH_COSINE] = cos(a),
            [REL_MATH_TANGENT] = tan(a),
            [REL_MATH_ARCSINE] = asin(fmin(fmax(a, -1), 1)),
            [REL_MATH_ARCCOSINE] = acos(fmin(fmax(a, -1), 1)),
            [REL_MATH_ARCTANGENT] = atan(a),
            [REL_MATH_ARCTAN2] = atan2(a, b),
            [REL_MATH_SINH] = sinh(a),
            [REL_MATH_COSH] = cosh(a),
            [REL_MATH_TANH] = tanh(a),
            [REL_MATH_RADIANS] = a * REL_PI / 180,
            [REL_MATH_DEGREES] = a * 180 / REL_PI,
        };
        for (uint32_t m = 0; m < REL_MATH_COUNT; m++) {
            rel_program p;
            memset(&p, 0, sizeof p);
            float data[4] = {args[k][0], args[k][1], args[k][2], 0};
            rel_node_op o = op(REL_OP_MATH, m, 3, 0, 1, 2);
            p.ops = &o;
            p.op_count = 1;
            p.data = data;
            p.register_count = p.data_count = 4;
            float r[4];
            rel_program_run(&p, NULL, NULL, NULL, r);
            if (!(fabs(r[3] - expect[m]) <= 1e-5 * fmax(1.0, fabs(expect[m]))))
                fprintf(stderr, "math op %u at (%g, %g, %g): %.9g, expected %.9g\n", m, a, b, c,
                        (double)r[3], expect[m]);
            CHECK(fabs(r[3] - expect[m]) <= 1e-5 * fmax(1.0, fabs(expect[m])));
        }
    }
}

/* A baked ramp of two entries interpolates linearly; a constant one steps. */
REL_TEST(nodes, ramp_tables_interpolate_and_step)
{
    float data[1 + 4 + 8] = {0};
    const float table[8] = {0.0f, 0.2f, 1.0f, 1.0f, 1.0f, 0.6f, 0.0f, 0.5f};
    memcpy(&data[5], table, sizeof table);
    rel_node_op o = op(REL_OP_RAMP, 2, 1, 0, 0, 0);
    o.table = 5;
    rel_program p = {&o, 1, data, 5, 13, {{0}}, 0};
    for (int interp = 0; interp < 2; interp++) {
        o.param[0] = (float)interp;
        for (int i = -2; i <= 12; i++) {
            float f = 0.1f * (float)i, r[5];
            data[0] = f;
            rel_program_run(&p, NULL, NULL, NULL, r);
            double t = fmin(fmax(f, 0.0), 1.0);
            if (!interp)
                t = t >= 1.0 ? 1.0 : 0.0;
            for (int c = 0; c < 4; c++)
                CHECK_NEAR(r[1 + c], (1 - t) * table[c] + t * table[4 + c], 1e-6);
        }
    }
}

/* Gradient noise is 0 on the lattice, continuous, within Blender's range, and the fractal sum
 * of one octave is 0.5 + 0.5 x the noise. */
REL_TEST(nodes, noise_is_continuous_and_zero_on_the_lattice)
{
    float lo = 1e9f, hi = -1e9f;
    for (int i = 0; i < 4000; i++) {
        float p[3] = {0.37f * (float)i - 700.0f, 0.011f * (float)(i * i % 977), 0.53f * (float)(i % 31)};
        float n = rel_snoise3(p);
        lo = fminf(lo, n);
        hi = fmaxf(hi, n);
        float q[3] = {p[0] + 1e-4f, p[1], p[2]};
        CHECK(fabsf(rel_snoise3(q) - n) < 2e-3f);
        float frac = rel_fractal_noise3(p, 0.0f, 0.5f, 2.0f, 1);
        CHECK_NEAR(frac, 0.5f * n + 0.5f, 1e-6);
        float lattice[3] = {floorf(p[0]), floorf(p[1]), floorf(p[2])};
        CHECK_NEAR(rel_snoise3(lattice), 0.0, 1e-6);
    }
    CHECK(lo > -1.05f && hi < 1.05f);
    CHECK(lo < -0.6f && hi > 0.6f);
}

static float unit_hash(uint32_t h)
{
    return (float)h / (float)0xFFFFFFFFu;
}

static uint32_t float_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

/* Cell c's feature point at randomness 1, as Blender places it. */
static void feature_point(const float c[3], float out[3])
{
    uint32_t x = float_bits(c[0]), y = float_bits(c[1]), z = float_bits(c[2]);
    out[0] = c[0] + unit_hash(rel_hash_uint3(x, y, z));
    out[1] = c[1] + unit_hash(rel_hash_uint4(x, y, z, float_bits(1.0f)));
    out[2] = c[2] + unit_hash(rel_hash_uint4(x, y, z, float_bits(2.0f)));
}

/* The Voronoi cell found is the nearest of the 27 neighbouring feature points: no point of a
 * brute-force search over a wider block is nearer. */
REL_TEST(nodes, voronoi_finds_the_nearest_feature_point)
{
    for (int i = 0; i < 300; i++) {
        float p[3] = {0.173f * (float)i - 20.0f, 0.0917f * (float)(i * 7 % 113), 0.31f * (float)(i % 13)};
        float d, col[3], pos[3];
        rel_voronoi_f1(p, 1.0f, 1.0f, REL_VORONOI_EUCLIDEAN, 0, &d, col, pos);
        float dx = pos[0] - p[0], dy = pos[1] - p[1], dz = pos[2] - p[2];
        CHECK_NEAR(d, sqrtf(dx * dx + dy * dy + dz * dz), 1e-4);
        for (int k = -2; k <= 2; k++)
            for (int j = -2; j <= 2; j++)
                for (int l = -2; l <= 2; l++) {
                    float c[3] = {floorf(p[0]) + (float)l, floorf(p[1]) + (float)j,
                                  floorf(p[2]) + (float)k};
                    float fp[3];
                    feature_point(c, fp);
                    float ex = fp[0] - p[0], ey = fp[1] - p[1], ez = fp[2] - p[2];
                    CHECK(sqrtf(ex * ex + ey * ey + ez * ez) >= d - 1e-4f);
                }
    }
}

/* Programs that read or write outside their registers, name unknown operations, images or
 * closures, or carry NaN are refused with the material named. */
REL_TEST(nodes, bad_programs_are_refused_by_name)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    rel_closure_desc cl = diffuse_white();
    float data[4] = {0, 0, 0, 1};
    rel_node_op good = op(REL_OP_COORD, REL_COORD_UV, 0, 0, 0, 0);
    struct { rel_node_op o; float nan; rel_result code; const char *text; } cases[] = {
        {op(REL_OP_MATH, 0, 3, 0, 1, 4), 0, REL_ERROR_BAD_INDEX, "reads register 4"},
        {op(REL_OP_COORD, 0, 2, 0, 0, 0), 0, REL_ERROR_BAD_INDEX, "writes register 2"},
        {op(99, 0, 0, 0, 0, 0), 0, REL_ERROR_INVALID_ARGUMENT, "unknown opcode"},
        {op(REL_OP_MATH, REL_MATH_COUNT, 3, 0, 0, 0), 0, REL_ERROR_INVALID_ARGUMENT,
         "unknown mode"},
        {op(REL_OP_IMAGE, 0, 0, 0, 0, 0), 0, REL_ERROR_BAD_INDEX, "reads image 0"},
        {op(REL_OP_BIND, REL_BIND_COLOR, 0, 0, 0, 0), 0, REL_OK, ""},
        {good, 1, REL_ERROR_NOT_FINITE, "value 2 is NaN"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        data[2] = cases[i].nan ? NAN : 0.0f;
        e.count = 0;
        e.last[0] = 0;
        rel_result r = quad_scene(scene, &cl, 1, &cases[i].o, 1, data, 4, 4);
        CHECK(r == cases[i].code);
        if (cases[i].code != REL_OK) {
            CHECK(strstr(e.last, "'Nodes'") != NULL);
            CHECK(strstr(e.last, cases[i].text) != NULL);
            if (!strstr(e.last, cases[i].text))
                fprintf(stderr, "message: %s\n", e.last);
        }
    }
    data[2] = 0.0f;
    rel_node_op bind = op(REL_OP_BIND, REL_BIND_WEIGHT, 0, 0, 0, 0);
    bind.table = 1;
    CHECK(quad_scene(scene, &cl, 1, &bind, 1, data, 4, 4) == REL_ERROR_BAD_INDEX);
    CHECK(strstr(e.last, "drives closure 1") != NULL);
    /* The emission is the material's, bound once (table 0), closures or none; never the
     * World's. */
    rel_node_op emit = op(REL_OP_BIND, REL_BIND_EMISSION, 0, 0, 0, 0);
    CHECK(quad_scene(scene, NULL, 0, &emit, 1, data, 4, 4) == REL_OK);
    emit.table = 1;
    CHECK(quad_scene(scene, &cl, 1, &emit, 1, data, 4, 4) == REL_ERROR_BAD_INDEX);
    CHECK(strstr(e.last, "drives the emission of closure 1") != NULL);
    emit.table = 0;
    rel_world_desc w;
    memset(&w, 0, sizeof w);
    w.name = "Sky";
    w.program = &emit;
    w.program_length = 1;
    w.program_data = data;
    w.register_count = w.program_data_count = 4;
    CHECK(rel_scene_set_world(scene, &w) == REL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.last, "World 'Sky'") != NULL && strstr(e.last, "emission") != NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* Hostile values inside a program: infinities and NaN made by its own arithmetic (exp of 100,
 * 0 x inf), huge coordinates into every texture: every operation returns, the closures stay
 * finite and in range. */
REL_TEST(nodes, hostile_values_stay_finite)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    const float px[16] = {1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 1, 1, 0.5f};
    uint32_t image;
    CHECK(rel_scene_add_image(scene, "Tiny", px, 2, 2, 0, &image) == REL_OK);
    rel_closure_desc cl[2] = {diffuse_white(), diffuse_white()};
    cl[1].type = REL_CLOSURE_GLOSSY;
    cl[1].roughness = 0.5f;
    enum { R = 64 };
    float data[R] = {0};
    data[1] = 100.0f;  /* exp(100) overflows to inf */
    data[2] = 1e30f;
    data[3] = 2.0f;    /* detail, randomness, ... */
    data[4] = 0.5f;
    rel_node_op ops[16];
    uint32_t n = 0;
    ops[n++] = op(REL_OP_MATH, REL_MATH_EXPONENT, 5, 1, 0, 0);  /* r5 = inf */
    ops[n++] = op(REL_OP_MATH, REL_MATH_MULTIPLY, 6, 5, 0, 0);  /* r6 = inf * 0 = NaN */
    ops[n++] = op(REL_OP_COORD, REL_COORD_UV, 7, 0, 0, 0);      /* r7..9 */
    ops[n++] = op(REL_OP_CONVERT, REL_CONVERT_COMBINE, 10, 2, 5, 6); /* (1e30, inf, NaN) */
    rel_node_op noise = op(REL_OP_NOISE, 1, 13, 10, 3, 3);
    noise.in[3] = 4;
    noise.in[4] = 4;
    noise.in[5] = 3;
    noise.param[1] = 1.0f;
    ops[n++] = noise;                                            /* r13..16 */
    rel_node_op vor = op(REL_OP_VORONOI, REL_VORONOI_MINKOWSKI | (1u << 4), 17, 10, 3, 4);
    vor.in[3] = 4;
    ops[n++] = vor;                                              /* r17..23 */
    rel_node_op img = op(REL_OP_IMAGE, REL_INTERP_CUBIC | (REL_EXTEND_MIRROR << 4), 24, 10, 0, 0);
    img.table = image;
    ops[n++] = img;                                              /* r24..27 */
    rel_node_op brick = op(REL_OP_BRICK, 2 | (2u << 16), 28, 10, 7, 7);
    brick.in[3] = 7;
    brick.in[4] = 2;
    brick.in[5] = 2;                                             /* five registers from r2 */
    ops[n++] = brick;                                            /* r28..31 */
    ops[n++] = op(REL_OP_WAVE, 0x211, 32, 10, 3, 4);             /* rings, y, triangle */
    ops[n++] = op(REL_OP_MIX, REL_BLEND_DIVIDE, 33, 6, 13, 24);  /* r33..35 */
    rel_node_op bind = op(REL_OP_BIND, REL_BIND_COLOR, 0, 33, 0, 0);
    ops[n++] = bind;
    bind = op(REL_OP_BIND, REL_BIND_ROUGHNESS, 0, 6, 0, 0);
    bind.table = 1;
    ops[n++] = bind;
    bind = op(REL_OP_BIND, REL_BIND_NORMAL, 0, 10, 0, 0);
    ops[n++] = bind;
    CHECK(quad_scene(scene, cl, 2, ops, n, data, R, R) == REL_OK);
    const rel_mesh *m = &scene->meshes[0];
    rel_hit h = hit_at(0, 0.3f, 0.2f);
    rel_closure_list list;
    rel_material_closures(scene, m, &h, NULL, NULL, &list);
    for (uint32_t i = 0; i < list.count; i++) {
        for (int c = 0; c < 3; c++)
            CHECK(isfinite(list.c[i].rgb[c]) && list.c[i].rgb[c] >= 0.0f);
        CHECK(list.c[i].roughness >= 0.0 && list.c[i].roughness <= 1.0);
        CHECK(!list.c[i].own_normal || rel_v3_is_finite(list.c[i].normal));
    }
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* A floor lit by a square lamp whose emission a node program drives (a linear gradient across
 * it, as Blender's Gradient Texture into an Emission shader's colour), looking down from
 * between them; max bounces 0. */
static rel_result gradient_lamp_floor(int light_sampling, uint32_t samples, double tan_half,
                                      test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_context_create(test_print_error, NULL, &ctx);
    rel_scene_create(ctx, &scene);
    rel_material_desc fm;
    rel_material_desc_default(&fm);
    fm.name = "floor";
    fm.base_color[0] = fm.base_color[1] = fm.base_color[2] = 0.8f;
    uint32_t floor_mat, lamp_mat;
    rel_result r = rel_scene_add_material(scene, &fm, &floor_mat);
    /* Registers: 0..2 generated coordinates, 3..6 the gradient's colour and factor. */
    float data[7] = {0};
    rel_node_op ops[3] = {op(REL_OP_COORD, REL_COORD_GENERATED, 0, 0, 0, 0),
                          op(REL_OP_GRADIENT, REL_GRADIENT_LINEAR, 3, 0, 0, 0),
                          op(REL_OP_BIND, REL_BIND_EMISSION, 0, 3, 0, 0)};
    rel_material_desc lm;
    rel_material_desc_default(&lm);
    lm.name = "gradient lamp";
    lm.emission[0] = lm.emission[1] = lm.emission[2] = 3.0f;
    lm.program = ops;
    lm.program_length = 3;
    lm.program_data = data;
    lm.register_count = lm.program_data_count = 7;
    if (r == REL_OK)
        r = rel_scene_add_material(scene, &lm, &lamp_mat);
    const float floor_pos[12] = {-8, -8, -10, 8, -8, -10, 8, 8, -10, -8, 8, -10};
    const float lamp_pos[12] = {-2, -2, -6, 2, -2, -6, 2, 2, -6, -2, 2, -6};
    const uint32_t up[6] = {0, 1, 2, 0, 2, 3}, down[6] = {0, 2, 1, 0, 3, 2};
    for (int k = 0; k < 2 && r == REL_OK; k++) {
        rel_mesh_desc m;
        rel_mesh_desc_default(&m);
        m.name = k ? "Lamp" : "Floor";
        m.positions = k ? lamp_pos : floor_pos;
        m.vertex_count = 4;
        m.indices = k ? down : up;
        m.triangle_count = 2;
        m.material_index = k ? lamp_mat : floor_mat;
        r = rel_scene_add_mesh(scene, &m, NULL);
    }
    rel_camera_desc cam;
    test_camera_desc(&cam, tan_half);
    cam.matrix_world[11] = -8.0;
    rel_render_desc rd;
    test_render_desc(&rd, f->width, f->height);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = samples;
    rd.max_bounces = 0;
    rd.light_sampling = light_sampling;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.0f;
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* Textured emission: the floor under a lamp whose emission runs from 0 at x = -2 to 3 at x = 2
 * has, at each point, the radiance an independent quadrature of that emission gives, by light
 * sampling (which picks the lamp's triangles by what the program gives over them and evaluates
 * it where it lands) and by bouncing alike. A lamp seen as uniform (the program ignored) would
 * light both halves of the view alike (6% off here); one at its full emission, twice as
 * bright. */
REL_TEST(nodes, textured_emission_lights_as_a_quadrature_predicts)
{
    const double tan_half = 0.5;
    test_film f;
    CHECK(test_film_alloc(&f, 24, 18) == 0);
    /* Each half of the view: the expected radiance at its pixels' floor points. */
    double expect[2] = {0.0, 0.0};
    for (uint32_t y = 0; y < f.height; y++)
        for (uint32_t x = 0; x < f.width; x++) {
            double d[3];
            test_pixel_dir(x, y, f.width, f.height, tan_half, d);
            double px = d[0] * 2.0 / -d[2], py = d[1] * 2.0 / -d[2];
            double e = 0.0;
            const int n = 200;
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    double lx = -2.0 + 4.0 * (i + 0.5) / n, ly = -2.0 + 4.0 * (j + 0.5) / n;
                    double dx = lx - px, dy = ly - py, r2 = dx * dx + dy * dy + 16.0;
                    e += 3.0 * (lx + 2.0) / 4.0 * 16.0 / (r2 * r2) * (16.0 / (n * n));
                }
            expect[x >= f.width / 2] += 0.8 / REL_PI * e / (0.5 * f.width * f.height);
        }
    const int sampling[2] = {1, 0};
    const uint32_t samples[2] = {256, 2048};
    for (int k = 0; k < 2; k++) {
        CHECK(gradient_lamp_floor(sampling[k], samples[k], tan_half, &f) == REL_OK);
        double got[2] = {0.0, 0.0};
        for (uint32_t y = 0; y < f.height; y++)
            for (uint32_t x = 0; x < f.width; x++)
                got[x >= f.width / 2] +=
                    f.film.rgba[4 * (y * f.width + x)] / (0.5 * f.width * f.height);
        fprintf(stderr, "%s: left %.5f (quadrature %.5f), right %.5f (%.5f)\n",
                sampling[k] ? "light sampling" : "bouncing", got[0], expect[0], got[1],
                expect[1]);
        for (int h = 0; h < 2; h++)
            CHECK(fabs(got[h] - expect[h]) <= 0.01 * expect[h]);
    }
    CHECK(expect[1] > 1.1 * expect[0]);
    test_film_free(&f);
}

/* The Light Path node's outputs for rays of each kind, as Cycles counts them (a shadow ray and
 * light sampling's look at an emitter are a bounce deeper than their path); Blackbody against
 * the exact Planck colour it tabulates; Wavelength against the observer it scales. */
REL_TEST(nodes, light_path_blackbody_and_wavelength_give_their_closed_forms)
{
    test_errors e = {0, REL_OK, ""};
    rel_context_t ctx;
    rel_scene_t scene;
    CHECK(rel_context_create(test_error_callback, &e, &ctx) == REL_OK);
    CHECK(rel_scene_create(ctx, &scene) == REL_OK);
    /* Registers: 0..12 the Light Path outputs, 13 a temperature, 14..16 its colour, 17 a
     * wavelength, 18..20 its colour. */
    float data[21] = {0};
    rel_node_op ops[REL_LP_COUNT + 2];
    for (uint32_t i = 0; i < REL_LP_COUNT; i++)
        ops[i] = op(REL_OP_LIGHT_PATH, i, i, 0, 0, 0);
    ops[REL_LP_COUNT] = op(REL_OP_BLACKBODY, 0, 14, 13, 0, 0);
    ops[REL_LP_COUNT + 1] = op(REL_OP_WAVELENGTH, 0, 18, 17, 0, 0);
    rel_closure_desc cl = diffuse_white();
    CHECK(quad_scene(scene, &cl, 1, ops, REL_LP_COUNT + 2, data, 21, 21) == REL_OK);
    const rel_mesh *m = &scene->meshes[0];
    const rel_program *p = &scene->materials[0].program;
    CHECK(p->uses_blackbody && scene->blackbody != NULL);
    rel_hit h = hit_at(0, 0.2f, 0.3f);
    h.kind.flags = REL_RAY_GLOSSY | REL_RAY_SINGULAR | REL_RAY_TRANSMIT;
    h.kind.depth = 3;
    h.kind.diffuse_depth = 1;
    h.kind.glossy_depth = 1;
    h.kind.transparent_depth = 2;
    h.kind.transmission_depth = 1;
    h.kind.length = 2.5f;
    float r[21];
    rel_program_run(p, scene, m, &h, r);
    const float want[REL_LP_COUNT] = {0, 0, 0, 1, 1, 0, 1, 2.5f, 3, 1, 1, 2, 1};
    for (uint32_t i = 0; i < REL_LP_COUNT; i++)
        CHECK_NEAR(r[i], want[i], 0.0);
    h.kind.flags = REL_RAY_SHADOW;
    rel_program_run(p, scene, m, &h, r);
    CHECK(r[REL_LP_SHADOW] == 1.0f && r[REL_LP_TRANSMISSION] == 0.0f);
    CHECK_NEAR(r[REL_LP_RAY_DEPTH], 4.0, 0.0);
    h.kind.flags = REL_RAY_CAMERA;
    h.kind.depth = 0;
    rel_program_run(p, scene, m, &h, r);
    CHECK(r[REL_LP_CAMERA] == 1.0f && r[REL_LP_RAY_DEPTH] == 0.0f);
    /* The table interpolates the exact colour within 0.2% of its largest channel. */
    const float kelvin[6] = {100.0f, 850.0f, 1500.0f, 4000.0f, 6504.0f, 25000.0f};
    for (int i = 0; i < 6; i++) {
        data[13] = kelvin[i];
        memcpy(scene->materials[0].program.data, data, sizeof data);
        rel_program_run(p, scene, m, &h, r);
        float exact[3];
        rel_blackbody_rgb(kelvin[i], exact);
        double top = fmax(exact[0], fmax(exact[1], exact[2]));
        for (int c = 0; c < 3; c++)
            CHECK_NEAR(r[14 + c], exact[c], 2e-3 * top);
        /* Luminance 1. */
        /* Luminance 1 (the deepest reds are out of gamut: their negative channels clipped). */
        CHECK_NEAR(0.2126 * r[14] + 0.7152 * r[15] + 0.0722 * r[16], 1.0,
                   kelvin[i] < 1000.0f ? 0.04 : 0.01);
        if (kelvin[i] < 800.0f) /* pure red, as Blender's below 965 K */
            CHECK(r[15] == 0.0f && r[16] == 0.0f && r[14] > 4.5f);
    }
    const float nm[4] = {379.0f, 450.0f, 550.0f, 781.0f};
    for (int i = 0; i < 4; i++) {
        data[17] = nm[i];
        memcpy(scene->materials[0].program.data, data, sizeof data);
        rel_program_run(p, scene, m, &h, r);
        double xyz[3], rgb[3];
        rel_cie_xyz(nm[i], xyz);
        rel_xyz_to_rgb(xyz, rgb);
        int inside = nm[i] >= 380.0f && nm[i] <= 780.0f;
        for (int c = 0; c < 3; c++)
            CHECK_NEAR(r[18 + c], inside ? fmax(rgb[c], 0.0) / 2.52 : 0.0, 1e-6);
    }
    CHECK(r[18] == 0.0f); /* 781 nm is black */
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
}

/* A holdout seen from the camera leaves its share of the pixel uncovered and black, on an opaque
 * film too: a floor of 0.6 white diffuse and 0.4 holdout under a white sky is covered 0.6 and
 * shows 0.6 x the sky; through a pane passing half the light straight through (a Transparent
 * BSDF), a full holdout leaves half the pixel uncovered. */
REL_TEST(nodes, holdout_leaves_its_share_of_the_pixel_uncovered)
{
    for (int pane = 0; pane < 2; pane++) {
        rel_context_t ctx;
        rel_scene_t scene;
        rel_context_create(test_print_error, NULL, &ctx);
        rel_scene_create(ctx, &scene);
        rel_closure_desc cl[2];
        memset(cl, 0, sizeof cl);
        cl[0].type = REL_CLOSURE_DIFFUSE;
        cl[0].color[0] = cl[0].color[1] = cl[0].color[2] = pane ? 0.0f : 0.6f;
        cl[1].type = REL_CLOSURE_HOLDOUT;
        cl[1].color[0] = cl[1].color[1] = cl[1].color[2] = pane ? 1.0f : 0.4f;
        rel_material_desc fm;
        rel_material_desc_default(&fm);
        fm.name = "held floor";
        fm.closures = cl;
        fm.closure_count = 2;
        uint32_t floor_mat, pane_mat;
        CHECK(rel_scene_add_material(scene, &fm, &floor_mat) == REL_OK);
        rel_closure_desc clear;
        memset(&clear, 0, sizeof clear);
        clear.type = REL_CLOSURE_TRANSPARENT;
        clear.color[0] = clear.color[1] = clear.color[2] = 0.5f;
        rel_material_desc pm;
        rel_material_desc_default(&pm);
        pm.name = "pane";
        pm.closures = &clear;
        pm.closure_count = 1;
        CHECK(rel_scene_add_material(scene, &pm, &pane_mat) == REL_OK);
        const float floor_pos[12] = {-8, -8, -10, 8, -8, -10, 8, 8, -10, -8, 8, -10};
        const float pane_pos[12] = {-8, -8, -5, 8, -8, -5, 8, 8, -5, -8, 8, -5};
        const uint32_t up[6] = {0, 1, 2, 0, 2, 3};
        for (int k = 0; k <= pane; k++) {
            rel_mesh_desc m;
            rel_mesh_desc_default(&m);
            m.name = k ? "Pane" : "Floor";
            m.positions = k ? pane_pos : floor_pos;
            m.vertex_count = 4;
            m.indices = up;
            m.triangle_count = 2;
            m.material_index = k ? pane_mat : floor_mat;
            CHECK(rel_scene_add_mesh(scene, &m, NULL) == REL_OK);
        }
        rel_camera_desc cam;
        test_camera_desc(&cam, 0.5);
        rel_render_desc rd;
        test_film f;
        CHECK(test_film_alloc(&f, 16, 12) == 0);
        test_render_desc(&rd, f.width, f.height);
        rd.integrator = REL_INTEGRATOR_PATH;
        rd.samples = 64;
        rd.max_bounces = 0;
        rd.film_transparent = 0;
        rd.background[0] = rd.background[1] = rd.background[2] = 1.0f;
        CHECK(rel_render(scene, &cam, &rd, &f.film, NULL) == REL_OK);
        double alpha = 0.0, red = 0.0;
        for (uint32_t i = 0; i < f.width * f.height; i++) {
            alpha += f.film.rgba[4 * i + 3] / (f.width * f.height);
            red += f.film.rgba[4 * i] / (f.width * f.height);
        }
        fprintf(stderr, "%s: alpha %.4f, red %.4f\n", pane ? "behind a pane" : "floor", alpha,
                red);
        CHECK_NEAR(alpha, pane ? 0.5 : 0.6, 1e-5);
        if (!pane)
            CHECK_NEAR(red, 0.6, 0.02 * 0.6);
        else
            CHECK_NEAR(red, 0.0, 1e-6); /* the pane passes the black holdout and reflects nothing */
        test_film_free(&f);
        rel_scene_destroy(scene);
        rel_context_destroy(ctx);
    }
}
