/* Blender's procedural noise: lookup3 hashes of cell coordinates, gradient noise with a quintic
 * fade, fractal sums, and Voronoi cells, computed in single precision as Blender computes them. */
#include "noise.h"

#include <math.h>
#include <string.h>

#include "relativistic.h"

static inline uint32_t rot(uint32_t x, int k)
{
    return (x << k) | (x >> (32 - k));
}

/* lookup3's "final": the last mixing of three words. */
#define REL_HASH_FINAL(a, b, c)                                                                   \
    do {                                                                                          \
        c ^= b; c -= rot(b, 14);                                                                  \
        a ^= c; a -= rot(c, 11);                                                                  \
        b ^= a; b -= rot(a, 25);                                                                  \
        c ^= b; c -= rot(b, 16);                                                                  \
        a ^= c; a -= rot(c, 4);                                                                   \
        b ^= a; b -= rot(a, 14);                                                                  \
        c ^= b; c -= rot(b, 24);                                                                  \
    } while (0)

uint32_t rel_hash_uint2(uint32_t kx, uint32_t ky)
{
    uint32_t a, b, c;
    a = b = c = 0xdeadbeefu + (2u << 2) + 13u;
    b += ky;
    a += kx;
    REL_HASH_FINAL(a, b, c);
    return c;
}

uint32_t rel_hash_uint3(uint32_t kx, uint32_t ky, uint32_t kz)
{
    uint32_t a, b, c;
    a = b = c = 0xdeadbeefu + (3u << 2) + 13u;
    c += kz;
    b += ky;
    a += kx;
    REL_HASH_FINAL(a, b, c);
    return c;
}

uint32_t rel_hash_uint4(uint32_t kx, uint32_t ky, uint32_t kz, uint32_t kw)
{
    uint32_t a, b, c;
    a = b = c = 0xdeadbeefu + (4u << 2) + 13u;
    a += kx;
    b += ky;
    c += kz;
    /* lookup3's "mix", then the fourth word. */
    a -= c; a ^= rot(c, 4); c += b;
    b -= a; b ^= rot(a, 6); a += c;
    c -= b; c ^= rot(b, 8); b += a;
    a -= c; a ^= rot(c, 16); c += b;
    b -= a; b ^= rot(a, 19); a += c;
    c -= b; c ^= rot(b, 4); b += a;
    a += kw;
    REL_HASH_FINAL(a, b, c);
    return c;
}

static inline uint32_t bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

/* A hash as a float in [0, 1]. */
static inline float unit(uint32_t h)
{
    return (float)h / (float)0xFFFFFFFFu;
}

/* A float's integer part as an int, saturated (a conversion out of range would be undefined). */
static inline int to_int(float x)
{
    return x >= 2147483520.0f ? 2147483520 : (x <= -2147483520.0f ? -2147483520 : (int)x);
}

/* Integer part (rounded down, as Blender's floorfrac) and the fraction. */
static inline float floorfrac(float x, int *i)
{
    *i = to_int(x) - (x < 0.0f ? 1 : 0);
    return x - (float)*i;
}

static inline float fade(float t)
{
    return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

/* Perlin's twelve gradient directions (and four repeated), chosen by the hash's low bits. */
static inline float grad3(uint32_t hash, float x, float y, float z)
{
    uint32_t h = hash & 15u;
    float u = h < 8u ? x : y;
    float vt = (h == 12u || h == 14u) ? x : z;
    float v = h < 4u ? y : vt;
    return ((h & 1u) ? -u : u) + ((h & 2u) ? -v : v);
}

static inline float lerp(float a, float b, float t)
{
    return (1.0f - t) * a + t * b;
}

float rel_snoise3(const float p[3])
{
    int X, Y, Z;
    float fx = floorfrac(p[0], &X), fy = floorfrac(p[1], &Y), fz = floorfrac(p[2], &Z);
    float u = fade(fx), v = fade(fy), w = fade(fz);
    uint32_t x0 = (uint32_t)X, y0 = (uint32_t)Y, z0 = (uint32_t)Z;
    uint32_t x1 = x0 + 1u, y1 = y0 + 1u, z1 = z0 + 1u;
    float g000 = grad3(rel_hash_uint3(x0, y0, z0), fx, fy, fz);
    float g100 = grad3(rel_hash_uint3(x1, y0, z0), fx - 1.0f, fy, fz);
    float g010 = grad3(rel_hash_uint3(x0, y1, z0), fx, fy - 1.0f, fz);
    float g110 = grad3(rel_hash_uint3(x1, y1, z0), fx - 1.0f, fy - 1.0f, fz);
    float g001 = grad3(rel_hash_uint3(x0, y0, z1), fx, fy, fz - 1.0f);
    float g101 = grad3(rel_hash_uint3(x1, y0, z1), fx - 1.0f, fy, fz - 1.0f);
    float g011 = grad3(rel_hash_uint3(x0, y1, z1), fx, fy - 1.0f, fz - 1.0f);
    float g111 = grad3(rel_hash_uint3(x1, y1, z1), fx - 1.0f, fy - 1.0f, fz - 1.0f);
    float u1 = 1.0f - u, v1 = 1.0f - v, w1 = 1.0f - w;
    float r = w1 * (v1 * (g000 * u1 + g100 * u) + v * (g010 * u1 + g110 * u)) +
              w * (v1 * (g001 * u1 + g101 * u) + v * (g011 * u1 + g111 * u));
    if (!isfinite(r))
        r = 0.0f;
    return 0.9820f * r;
}

float rel_fractal_noise3(const float p[3], float detail, float roughness, float lacunarity,
                         int normalize)
{
    float fscale = 1.0f, amp = 1.0f, maxamp = 0.0f, sum = 0.0f;
    detail = fminf(fmaxf(detail, 0.0f), 15.0f);
    int n = (int)detail;
    for (int i = 0; i <= n; i++) {
        float q[3] = {fscale * p[0], fscale * p[1], fscale * p[2]};
        sum += rel_snoise3(q) * amp;
        maxamp += amp;
        amp *= roughness;
        fscale *= lacunarity;
    }
    float rmd = detail - floorf(detail);
    if (rmd != 0.0f) {
        float q[3] = {fscale * p[0], fscale * p[1], fscale * p[2]};
        float sum2 = sum + rel_snoise3(q) * amp;
        if (normalize)
            return lerp(0.5f * sum / maxamp + 0.5f, 0.5f * sum2 / (maxamp + amp) + 0.5f, rmd);
        return lerp(sum, sum2, rmd);
    }
    return normalize ? 0.5f * sum / maxamp + 0.5f : sum;
}

/* Blender's fixed offsets that decorrelate the noise's channels: 100 + 100 x a hash. */
static void seed_offset(float seed, float out[3])
{
    for (int k = 0; k < 3; k++)
        out[k] = 100.0f + unit(rel_hash_uint2(bits(seed), bits((float)k))) * 100.0f;
}

void rel_noise_texture3(const float p[3], float detail, float roughness, float lacunarity,
                        float distortion, int normalize, int with_color, float *fac,
                        float color[3])
{
    float q[3] = {p[0], p[1], p[2]};
    if (distortion != 0.0f) {
        float d[3];
        for (int k = 0; k < 3; k++) {
            float o[3], s[3];
            seed_offset((float)k, o);
            for (int j = 0; j < 3; j++)
                s[j] = p[j] + o[j];
            d[k] = rel_snoise3(s) * distortion;
        }
        for (int k = 0; k < 3; k++)
            q[k] += d[k];
    }
    *fac = rel_fractal_noise3(q, detail, roughness, lacunarity, normalize);
    color[0] = color[1] = color[2] = *fac;
    for (int c = 1; c < 3 && with_color; c++) {
        float o[3], s[3];
        seed_offset((float)(c + 2), o);
        for (int j = 0; j < 3; j++)
            s[j] = q[j] + o[j];
        color[c] = rel_fractal_noise3(s, detail, roughness, lacunarity, normalize);
    }
}

static void cell_hash(const float k[3], float out[3])
{
    out[0] = unit(rel_hash_uint3(bits(k[0]), bits(k[1]), bits(k[2])));
    out[1] = unit(rel_hash_uint4(bits(k[0]), bits(k[1]), bits(k[2]), bits(1.0f)));
    out[2] = unit(rel_hash_uint4(bits(k[0]), bits(k[1]), bits(k[2]), bits(2.0f)));
}

static float distance(const float a[3], const float b[3], int metric, float exponent)
{
    float d[3] = {fabsf(a[0] - b[0]), fabsf(a[1] - b[1]), fabsf(a[2] - b[2])};
    switch (metric) {
    case REL_VORONOI_MANHATTAN:
        return d[0] + d[1] + d[2];
    case REL_VORONOI_CHEBYCHEV:
        return fmaxf(d[0], fmaxf(d[1], d[2]));
    case REL_VORONOI_MINKOWSKI:
        return powf(powf(d[0], exponent) + powf(d[1], exponent) + powf(d[2], exponent),
                    1.0f / exponent);
    default:
        return sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
}

/* Jarzynski and Olano's PCG3D hash ("Hash Functions for GPU Rendering", 2020) of integer cell
 * coordinates, in the signed form Blender 5 uses (an arithmetic shift), to [0, 1]. */
static void cell_hash_pcg(const float k[3], float out[3])
{
    uint32_t v[3];
    for (int c = 0; c < 3; c++)
        v[c] = (uint32_t)to_int(k[c]) * 1664525u + 1013904223u;
    v[0] += v[1] * v[2];
    v[1] += v[2] * v[0];
    v[2] += v[0] * v[1];
    for (int c = 0; c < 3; c++)
        v[c] ^= (uint32_t)((int32_t)v[c] >> 16);
    v[0] += v[1] * v[2];
    v[1] += v[2] * v[0];
    v[2] += v[0] * v[1];
    for (int c = 0; c < 3; c++)
        out[c] = (float)(int32_t)(v[c] & 0x7fffffffu) * (1.0f / (float)0x7fffffff);
}

void rel_voronoi_f1(const float p[3], float exponent, float randomness, int metric, int pcg,
                    float *out_distance, float color[3], float position[3])
{
    void (*cell_hash_fn)(const float *, float *) = pcg ? cell_hash_pcg : cell_hash;
    float cell[3] = {floorf(p[0]), floorf(p[1]), floorf(p[2])};
    float local[3] = {p[0] - cell[0], p[1] - cell[1], p[2] - cell[2]};
    float best = 8.0f, best_offset[3] = {0, 0, 0}, best_point[3] = {0, 0, 0};
    for (int k = -1; k <= 1; k++)
        for (int j = -1; j <= 1; j++)
            for (int i = -1; i <= 1; i++) {
                float offset[3] = {(float)i, (float)j, (float)k};
                float key[3] = {cell[0] + offset[0], cell[1] + offset[1], cell[2] + offset[2]};
                float h[3], point[3];
                cell_hash_fn(key, h);
                for (int c = 0; c < 3; c++)
                    point[c] = offset[c] + h[c] * randomness;
                float d = distance(point, local, metric, exponent);
                if (d < best) {
                    best = d;
                    memcpy(best_offset, offset, sizeof offset);
                    memcpy(best_point, point, sizeof point);
                }
            }
    *out_distance = best;
    float key[3] = {cell[0] + best_offset[0], cell[1] + best_offset[1], cell[2] + best_offset[2]};
    cell_hash_fn(key, color);
    for (int c = 0; c < 3; c++)
        position[c] = best_point[c] + cell[c];
}
