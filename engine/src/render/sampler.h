/* Deterministic sample points: a hash per pixel, and an Owen-scrambled Sobol' sequence for
 * the pixel filter and the paths. */
#ifndef REL_RENDER_SAMPLER_H
#define REL_RENDER_SAMPLER_H

#include <stdint.h>

/* A 32-bit integer hash with good avalanche (a "lowbias" xorshift-multiply construction). */
static inline uint32_t rel_hash_u32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

/* Hash of a pixel and a seed, independent of tiles and threads, so frames are deterministic. */
static inline uint32_t rel_hash_pixel(uint32_t x, uint32_t y, uint32_t seed)
{
    return rel_hash_u32(x ^ rel_hash_u32(y ^ rel_hash_u32(seed + 0x9e3779b9u)));
}

/* Maps 32 random bits to a double in [0, 1). */
static inline double rel_unit_from_bits(uint32_t bits)
{
    return (double)bits * (1.0 / 4294967296.0);
}

/* A camera sample's numbers. Planned dimensions (rel_rng_dim) come from an Owen-scrambled
 * Sobol' sequence, padded in pairs: dimensions 2k and 2k + 1 are the first two Sobol'
 * dimensions of the sample index shuffled by a nested uniform scramble of its own, each
 * component scrambled again (Burley 2020, "Practical hash-based Owen scrambling"), so every
 * pair is a randomised (0, 2)-sequence over a pixel's samples and pairs are decorrelated from
 * each other and from other pixels. Anything outside the plan draws from PCG32 (O'Neill's
 * permuted congruential generator). All of it depends on the pixel, the seed and the sample
 * index only: frames are the same whatever the tiles, threads and sample ranges. */
typedef struct rel_rng {
    uint64_t state, inc;  /* PCG32 */
    uint32_t index;       /* the pixel's sample number */
    uint32_t scramble;    /* the pixel's scramble seed */
    uint32_t base;        /* the first dimension of the current bounce */
} rel_rng;

/* The dimension plan: a path's own dimensions, then REL_DIMS_PER_BOUNCE per bounce, laid out
 * so that each 2-D decision (a lens point, an emitter point, a direction) is one pair. */
enum {
    REL_DIM_PIXEL = 0,         /* 2: the point in the pixel filter */
    REL_DIM_LENS = 2,          /* 2: the lens point */
    REL_DIM_SHUTTER = 4,       /* the instant of the exposure */
    REL_DIM_WAVELENGTHS = 5,   /* the hero wavelengths */
    REL_DIM_FIRST_BOUNCE = 6,
    REL_DIMS_PER_BOUNCE = 14
};
enum {
    REL_SLOT_EMITTER_PICK = 0, /* pair (0, 1): which emitter, which distant light */
    REL_SLOT_DISTANT_PICK = 1,
    REL_SLOT_EMITTER_POINT = 2, /* 2: a point on it */
    REL_SLOT_DISTANT_POINT = 4, /* 2: a direction in the sun's disk */
    REL_SLOT_WORLD = 6,         /* 2: a direction of the World */
    REL_SLOT_LOBE = 8,          /* 3: which closure, then (the first number rescaled) its own
                                   numbers (8, 9, 10); 11 is unused */
    REL_SLOT_ROULETTE = 12
};

static inline uint32_t rel_rng_u32(rel_rng *r)
{
    uint64_t old = r->state;
    r->state = old * 6364136223846793005ull + r->inc;
    uint32_t xorshifted = (uint32_t)(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = (uint32_t)(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((-rot) & 31u));
}

static inline void rel_rng_seed(rel_rng *r, uint64_t seed, uint64_t stream)
{
    r->state = 0u;
    r->inc = (stream << 1u) | 1u;
    rel_rng_u32(r);
    r->state += seed;
    rel_rng_u32(r);
}

/* A double in [0, 1) outside the plan. */
static inline double rel_rng_unit(rel_rng *r)
{
    return rel_unit_from_bits(rel_rng_u32(r));
}

static inline uint32_t rel_reverse_bits(uint32_t x)
{
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
    return (x >> 16) | (x << 16);
}

/* The hash of a nested uniform (Owen) scramble, applied to a bit-reversed value: every step
 * carries information only from lower bits to higher ones (adding, multiplying by odd numbers,
 * xoring with a product by an even number), so on the reversed value each bit is flipped by a
 * function of the bits above it in the original. */
static inline uint32_t rel_owen_hash(uint32_t x, uint32_t seed)
{
    x += seed;
    x ^= x * 0x6a3d2e44u;
    x *= 0x9e3779b9u;
    x ^= x * 0x1b8735e2u;
    x += rel_hash_u32(seed);
    x ^= x * 0x47e1c5a8u;
    x *= (seed << 1) | 1u;
    return x;
}

/* Sobol's second dimension before its final bit reversal: the base-2 digits of i summed over
 * the direction numbers of the primitive polynomial x + 1 (v_1 = 1/2, v_k = v_(k-1) xor
 * v_(k-1) / 2, whose bit p is set where p is a submask of k by Lucas' theorem), which is the
 * superset-sum transform of i's bits over GF(2), five shifts and masks. */
static inline uint32_t rel_sobol2_reversed(uint32_t i)
{
    i ^= (i >> 1) & 0x55555555u;
    i ^= (i >> 2) & 0x33333333u;
    i ^= (i >> 4) & 0x0f0f0f0fu;
    i ^= (i >> 8) & 0x00ff00ffu;
    i ^= (i >> 16) & 0x0000ffffu;
    return i;
}

/* Sets a camera sample's numbers: pixel hash, sample index, and the PCG stream beyond the plan. */
static inline void rel_rng_start(rel_rng *r, uint32_t pixel_hash, uint32_t index, uint64_t stream)
{
    rel_rng_seed(r, ((uint64_t)pixel_hash << 32) | index, stream);
    r->index = index;
    r->scramble = rel_hash_u32(pixel_hash ^ 0x5bd1e995u);
    r->base = REL_DIM_FIRST_BOUNCE;
}

/* Moves the plan to bounce b (0: the shading event the camera ray hits). */
static inline void rel_rng_bounce(rel_rng *r, uint32_t b)
{
    r->base = REL_DIM_FIRST_BOUNCE + b * REL_DIMS_PER_BOUNCE;
}

/* A pair's scramble seed and the sample index it shuffles to (a nested uniform scramble). */
static inline uint32_t rel_rng_pair_index(const rel_rng *r, uint32_t pair, uint32_t *seed)
{
    *seed = rel_hash_u32(r->scramble + pair * 0x9e3779b9u);
    return rel_reverse_bits(rel_owen_hash(rel_reverse_bits(r->index), *seed));
}

/* Component 0 or 1 of a pair at shuffled index j: Sobol's first dimension (the bit reversal of
 * j, which the scramble's own reversal undoes) or second, scrambled again. */
static inline double rel_rng_component(uint32_t j, uint32_t seed, int second)
{
    uint32_t own = rel_hash_u32(seed + 1u + (uint32_t)second);
    return rel_unit_from_bits(rel_reverse_bits(rel_owen_hash(second ? rel_sobol2_reversed(j) : j,
                                                             own)));
}

/* Planned dimension d of the sample: of pair d / 2, Sobol's first two dimensions at the sample
 * index shuffled by the pair's own scramble, each scrambled again. */
static inline double rel_rng_planned(const rel_rng *r, uint32_t d)
{
    uint32_t seed, j = rel_rng_pair_index(r, d >> 1, &seed);
    return rel_rng_component(j, seed, (int)(d & 1u));
}

/* Planned dimensions d and d + 1 (d even: one pair). */
static inline void rel_rng_planned2(const rel_rng *r, uint32_t d, double *u, double *v)
{
    uint32_t seed, j = rel_rng_pair_index(r, d >> 1, &seed);
    *u = rel_rng_component(j, seed, 0);
    *v = rel_rng_component(j, seed, 1);
}

/* Slot `slot` of the current bounce (REL_SLOT_*). */
static inline double rel_rng_dim(const rel_rng *r, uint32_t slot)
{
    return rel_rng_planned(r, r->base + slot);
}

/* Slots `slot` and `slot` + 1 (slot even: one pair) of the current bounce. */
static inline void rel_rng_dim2(const rel_rng *r, uint32_t slot, double *u, double *v)
{
    rel_rng_planned2(r, r->base + slot, u, v);
}

#endif
