/* Procedural textures as Blender defines them: the hashes, Perlin noise and fractal sums of the
 * Noise Texture, the cells of the Voronoi Texture. Single precision where Blender computes in
 * single precision, so that the patterns agree with Cycles' to rounding. */
#ifndef REL_SHADE_NOISE_H
#define REL_SHADE_NOISE_H

#include <stdint.h>

/* Bob Jenkins' lookup3 hash of two, three or four words (its "final" mix), as Blender hashes
 * cell coordinates. */
uint32_t rel_hash_uint2(uint32_t kx, uint32_t ky);
uint32_t rel_hash_uint3(uint32_t kx, uint32_t ky, uint32_t kz);
uint32_t rel_hash_uint4(uint32_t kx, uint32_t ky, uint32_t kz, uint32_t kw);

/* Signed Perlin noise of a 3-D point, scaled to about [-1, 1]. */
float rel_snoise3(const float p[3]);

/* The fractal sum of `detail` octaves (fractional detail blends in the last one), each of
 * `roughness` times the amplitude and `lacunarity` times the frequency of the one before,
 * normalised to [0, 1] (Blender's fBM; lacunarity 2 in Blender 3.x). */
float rel_fractal_noise3(const float p[3], float detail, float roughness, float lacunarity,
                         int normalize);

/* The Noise Texture: factor and (with_color) colour at p (already scaled), with distortion;
 * without colour, color receives the factor thrice. */
void rel_noise_texture3(const float p[3], float detail, float roughness, float lacunarity,
                        float distortion, int normalize, int with_color, float *fac,
                        float color[3]);

/* The Voronoi Texture's F1 at p (already scaled): the distance to the nearest feature point,
 * that cell's colour and the point's position. metric: rel_voronoi_metric; pcg 0: cells hashed
 * by lookup3 of their float coordinates (Blender up to 4.5), 1: by PCG3D of their integer ones
 * (Blender 5). */
void rel_voronoi_f1(const float p[3], float exponent, float randomness, int metric, int pcg,
                    float *distance, float color[3], float position[3]);

#endif
