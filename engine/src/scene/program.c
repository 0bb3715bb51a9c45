/* Node programs as they are given: checked operation by operation and copied with the material
 * (shade/program.c runs them). */
#include "scene.h"
#include "context.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Registers each operation reads (per input) and writes, for the checks. */
typedef struct op_shape {
    const char *name;
    uint8_t in[6];
    uint8_t out;
} op_shape;

static const op_shape shapes[] = {
    [REL_OP_MATH] = {"math", {1, 1, 1}, 1},
    [REL_OP_VECTOR_MATH] = {"vector math", {3, 3, 3, 1}, 4},
    [REL_OP_MIX] = {"mix", {1, 3, 3}, 3},
    [REL_OP_MIX_VECTOR] = {"vector mix", {3, 3, 3}, 3},
    [REL_OP_COORD] = {"texture coordinate", {0}, 3},
    [REL_OP_MAPPING] = {"mapping", {3, 3, 3, 3}, 3},
    [REL_OP_IMAGE] = {"image texture", {3}, 4},
    [REL_OP_CHECKER] = {"checker texture", {3, 3, 3, 1}, 4},
    [REL_OP_GRADIENT] = {"gradient texture", {3}, 4},
    [REL_OP_NOISE] = {"noise texture", {3, 1, 1, 1, 1, 1}, 4},
    [REL_OP_VORONOI] = {"voronoi texture", {3, 1, 1, 1}, 7},
    [REL_OP_RAMP] = {"color ramp", {1}, 4},
    [REL_OP_CURVES] = {"RGB curves", {1, 3}, 3},
    [REL_OP_COLOR] = {"colour adjustment", {3, 1, 1, 1, 1}, 3},
    [REL_OP_CONVERT] = {"conversion", {3}, 3},
    [REL_OP_MAP_RANGE] = {"map range", {1, 1, 1, 1, 1, 1}, 1},
    [REL_OP_CLAMP] = {"clamp", {1, 1, 1}, 1},
    [REL_OP_FRESNEL] = {"fresnel", {1, 3}, 1},
    [REL_OP_LAYER_WEIGHT] = {"layer weight", {1, 3}, 2},
    [REL_OP_BIND] = {"closure input", {3}, 0},
    [REL_OP_NORMAL_MAP] = {"normal map", {3, 1}, 3},
    [REL_OP_WAVE] = {"wave texture", {3, 1, 1, 1, 1, 1}, 1},
    [REL_OP_MAGIC] = {"magic texture", {3, 1, 1}, 3},
    [REL_OP_BRICK] = {"brick texture", {3, 3, 3, 3, 1, 5}, 4},
    [REL_OP_ENVIRONMENT] = {"environment texture", {3}, 4},
    [REL_OP_BUMP] = {"bump", {1, 1, 1, 1, 1, 3}, 3},
    [REL_OP_LIGHT_PATH] = {"light path", {0}, 1},
    [REL_OP_BLACKBODY] = {"blackbody", {1}, 3},
    [REL_OP_WAVELENGTH] = {"wavelength", {1}, 3},
};

static const uint32_t mode_counts[] = {
    [REL_OP_MATH] = REL_MATH_COUNT,          [REL_OP_VECTOR_MATH] = REL_VMATH_COUNT,
    [REL_OP_MIX] = REL_BLEND_COUNT,          [REL_OP_MIX_VECTOR] = 2,
    [REL_OP_COORD] = REL_COORD_COUNT,        [REL_OP_MAPPING] = REL_MAPPING_COUNT,
    [REL_OP_IMAGE] = REL_INTERP_COUNT | (REL_EXTEND_COUNT << 4),
    [REL_OP_CHECKER] = 1,                    [REL_OP_GRADIENT] = REL_GRADIENT_COUNT,
    [REL_OP_NOISE] = 2,                      [REL_OP_VORONOI] = REL_VORONOI_COUNT,
    [REL_OP_RAMP] = 0,                       [REL_OP_CURVES] = 0,
    [REL_OP_COLOR] = REL_COLOR_COUNT,        [REL_OP_CONVERT] = REL_CONVERT_COUNT,
    [REL_OP_MAP_RANGE] = REL_MAP_COUNT,      [REL_OP_CLAMP] = 2,
    [REL_OP_FRESNEL] = 1,                    [REL_OP_LAYER_WEIGHT] = 1,
    [REL_OP_BIND] = REL_BIND_COUNT,
    [REL_OP_NORMAL_MAP] = REL_NORMAL_COUNT,
    [REL_OP_WAVE] = 0, [REL_OP_MAGIC] = 11, [REL_OP_BRICK] = 0,
    [REL_OP_ENVIRONMENT] = 0, [REL_OP_BUMP] = 2,
    [REL_OP_LIGHT_PATH] = REL_LP_COUNT, [REL_OP_BLACKBODY] = 1, [REL_OP_WAVELENGTH] = 1,
};

/* The registers input k of op reads (0: none), and those it writes. */
static uint32_t in_width(const rel_node_op *o, int k)
{
    if (o->op == REL_OP_MIX_VECTOR && k == 0)
        return o->mode == 1 ? 3 : 1;
    if (o->op == REL_OP_CONVERT && o->mode == REL_CONVERT_COMBINE)
        return k < 3 ? 1 : 0;
    if (o->op == REL_OP_MAPPING && k == 2)
        return (o->mode & 16u) ? 9 : 3;
    if (o->op == REL_OP_BIND && k == 0)
        return (o->mode == REL_BIND_COLOR || o->mode == REL_BIND_NORMAL ||
                o->mode == REL_BIND_EMISSION || o->mode == REL_BIND_TANGENT) ? 3 : 1;
    return shapes[o->op].in[k];
}

static uint32_t out_width(const rel_node_op *o)
{
    if (o->op == REL_OP_CONVERT && o->mode == REL_CONVERT_RGB_TO_BW)
        return 1;
    return shapes[o->op].out;
}

rel_result rel_program_adopt(rel_context_t ctx, const char *owner, const rel_material_desc *d,
                             uint32_t closure_count, uint32_t image_count, rel_program *out)
{
    const char *material = owner; /* "material 'name'" or "World 'name'", for messages */
    memset(out, 0, sizeof *out);
    for (uint32_t c = 0; c < REL_MAX_MATERIAL_CLOSURES; c++)
        for (uint32_t f = 0; f < REL_BIND_COUNT; f++)
            out->bind[c][f] = REL_NO_REGISTER;
    if (d->program_length == 0)
        return REL_OK;
    if (!d->program || !d->program_data)
        return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT,
                          "%s: a node program needs its operations and data",
                          material);
    if (d->register_count == 0 || d->register_count > REL_MAX_REGISTERS ||
        d->program_data_count < d->register_count)
        return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT,
                          "%s: the node program has %u registers (1 to %d, and at "
                          "most its %u data values)",
                          material, d->register_count, REL_MAX_REGISTERS, d->program_data_count);
    for (uint32_t i = 0; i < d->program_data_count; i++)
        if (!isfinite(d->program_data[i]))
            return rel_report(ctx, REL_ERROR_NOT_FINITE,
                              "%s: node program value %u is NaN or infinite",
                              material, i);
    uint32_t runnable = 0;
    for (uint32_t i = 0; i < d->program_length; i++) {
        const rel_node_op *o = &d->program[i];
        if (o->op > REL_OP_WAVELENGTH)
            return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT,
                              "%s: node program operation %u has an unknown "
                              "opcode (%u)", material, i, o->op);
        const char *what = shapes[o->op].name;
        int mode_ok = (o->op == REL_OP_IMAGE || o->op == REL_OP_ENVIRONMENT)
                          ? (o->mode & 15u) < REL_INTERP_COUNT && (o->mode >> 4) < REL_EXTEND_COUNT
                      : o->op == REL_OP_VORONOI
                          ? (o->mode & 15u) < REL_VORONOI_COUNT && (o->mode >> 4) < 2
                      : o->op == REL_OP_BUMP
                          ? o->mode < 2
                      : o->op == REL_OP_COORD
                          ? o->mode < REL_COORD_COUNT &&
                                (o->param[0] == 0.0f || o->param[0] == 1.0f || o->param[0] == 2.0f)
                      : o->op == REL_OP_MAPPING
                          ? (o->mode & 15u) < REL_MAPPING_COUNT && (o->mode >> 4) < 2
                      : o->op == REL_OP_NORMAL_MAP
                          ? (o->mode & 15u) < REL_NORMAL_COUNT && (o->mode >> 4) < 2
                      : o->op == REL_OP_WAVE
                          ? (o->mode & 15u) < 2 && ((o->mode >> 4) & 15u) < 4 &&
                                ((o->mode >> 8) & 15u) < 3 && (o->mode >> 12) == 0
                      : o->op == REL_OP_BRICK
                          ? (o->mode & 0xffffu) <= 99 && (o->mode >> 16) <= 99
                          : (o->op == REL_OP_RAMP || o->op == REL_OP_CURVES ||
                             o->mode < mode_counts[o->op]);
        if (!mode_ok)
            return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT,
                              "%s: node program operation %u (%s) has an unknown "
                              "mode (%u)", material, i, what, o->mode);
        for (int k = 0; k < 6; k++) {
            uint32_t w = in_width(o, k);
            if (w && (o->in[k] >= d->register_count || d->register_count - o->in[k] < w))
                return rel_report(ctx, REL_ERROR_BAD_INDEX,
                                  "%s: node program operation %u (%s) reads register "
                                  "%u of %u", material, i, what, o->in[k], d->register_count);
        }
        uint32_t w = out_width(o);
        if (w && (o->out >= d->register_count || d->register_count - o->out < w))
            return rel_report(ctx, REL_ERROR_BAD_INDEX,
                              "%s: node program operation %u (%s) writes register "
                              "%u of %u", material, i, what, o->out, d->register_count);
        if (!isfinite(o->param[0]) || !isfinite(o->param[1]))
            return rel_report(ctx, REL_ERROR_NOT_FINITE,
                              "%s: node program operation %u (%s) has a NaN or "
                              "infinite parameter", material, i, what);
        if ((o->op == REL_OP_IMAGE || o->op == REL_OP_ENVIRONMENT) && o->table >= image_count)
            return rel_report(ctx, REL_ERROR_BAD_INDEX,
                              "%s: node program operation %u reads image %u; the "
                              "scene has %u", material, i, o->table, image_count);
        if (o->op == REL_OP_RAMP || o->op == REL_OP_CURVES) {
            uint32_t per = o->op == REL_OP_RAMP ? 4u : 3u;
            uint32_t entries = o->op == REL_OP_RAMP ? o->mode : (o->mode & 0xffffu);
            if (entries < 2 || entries > 4096 || (o->op == REL_OP_CURVES && (o->mode >> 16) > 1) || o->table < d->register_count ||
                o->table > d->program_data_count ||
                (d->program_data_count - o->table) / per < entries)
                return rel_report(ctx, REL_ERROR_BAD_INDEX,
                                  "%s: node program operation %u (%s) has a table of "
                                  "%u entries at %u, outside the data after the registers",
                                  material, i, what, entries, o->table);
            if (o->op == REL_OP_CURVES && !(o->param[1] > o->param[0]))
                return rel_report(ctx, REL_ERROR_INVALID_ARGUMENT,
                                  "%s: node program operation %u (RGB curves) has an "
                                  "empty range", material, i);
        }
        if (o->op == REL_OP_BIND &&
            (o->mode == REL_BIND_EMISSION || o->mode == REL_BIND_TEMPERATURE)) {
            if (o->table != 0)
                return rel_report(ctx, REL_ERROR_BAD_INDEX,
                                  "%s: node program operation %u drives the emission of "
                                  "closure %u; the emission is the material's (closure 0)",
                                  material, i, o->table);
            out->bind[0][o->mode] = o->in[0];
        } else if (o->op == REL_OP_BIND) {
            if (o->table >= closure_count)
                return rel_report(ctx, REL_ERROR_BAD_INDEX,
                                  "%s: node program operation %u drives closure %u; "
                                  "the material has %u", material, i, o->table, closure_count);
            out->bind[o->table][o->mode] = o->in[0];
        } else {
            runnable++;
        }
        out->uses_blackbody |= o->op == REL_OP_BLACKBODY ||
                               (o->op == REL_OP_BIND && o->mode == REL_BIND_TEMPERATURE);
    }
    out->ops = malloc((runnable ? runnable : 1) * sizeof *out->ops);
    out->data = malloc(d->program_data_count * sizeof *out->data);
    if (!out->ops || !out->data) {
        rel_program_free(out);
        return rel_report(ctx, REL_ERROR_OUT_OF_MEMORY, "%s: out of memory", material);
    }
    for (uint32_t i = 0; i < d->program_length; i++)
        if (d->program[i].op != REL_OP_BIND)
            out->ops[out->op_count++] = d->program[i];
    memcpy(out->data, d->program_data, d->program_data_count * sizeof *out->data);
    out->register_count = d->register_count;
    out->data_count = d->program_data_count;
    return REL_OK;
}

void rel_program_free(rel_program *p)
{
    free(p->ops);
    free(p->data);
    p->ops = NULL;
    p->data = NULL;
    p->op_count = 0;
}

