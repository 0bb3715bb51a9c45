/* Deterministic sample points: a hash per pixel and a rank-1 lattice per sample. */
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

/* The i-th point of the R2 sequence (the 2-D golden-ratio lattice), shifted by a per-pixel
 * rotation (ox, oy) so that neighbouring pixels decorrelate while each pixel stays well
 * stratified. */
static inline void rel_r2_point(uint32_t i, double ox, double oy, double *u, double *v)
{
    /* 1/g and 1/g^2 for the plastic number g, the root of x^3 = x + 1. */
    const double a1 = 0.7548776662466927, a2 = 0.5698402909980532;
    double x = ox + a1 * (double)i;
    double y = oy + a2 * (double)i;
    *u = x - (double)(int64_t)x;
    *v = y - (double)(int64_t)y;
}

/* PCG32 (O'Neill's permuted congruential generator): a small, fast stream of random numbers per
 * camera sample, seeded from the pixel, the seed and the sample index. */
typedef struct rel_rng {
    uint64_t state, inc;
} rel_rng;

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

/* A double in [0, 1). */
static inline double rel_rng_unit(rel_rng *r)
{
    return rel_unit_from_bits(rel_rng_u32(r));
}

#endif
