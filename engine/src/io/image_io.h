/* Writing image files: the only part of the engine that includes OpenEXR or libpng headers.
 *
 * Buffers are float, row-major, row 0 at the TOP of the image, channels interleaved. */
#ifndef REL_IO_IMAGE_IO_H
#define REL_IO_IMAGE_IO_H

#include <stddef.h>
#include <stdint.h>

/* One named channel layer to write into an EXR file. `data` holds width*height*channel_count
 * floats, interleaved; `channel_names` gives each channel's full EXR name (e.g. "R", "Depth.Z",
 * "Normal.X"). */
typedef struct rel_exr_layer {
    const float *data;
    uint32_t channel_count;
    const char *const *channel_names;
} rel_exr_layer;

/* Writes a scanline EXR (32-bit float channels, ZIP compression) holding every channel of every
 * layer. Returns 0 on success; on failure returns non-zero and writes a message into err. */
int rel_exr_write(const char *path, uint32_t width, uint32_t height, const rel_exr_layer *layers,
                  size_t layer_count, char *err, size_t err_size);

/* Writes an 8-bit RGBA PNG from scene-linear Rec.709 RGBA: colour channels are clamped to [0,1]
 * and encoded with the sRGB transfer function; alpha is stored linearly. Returns 0 on success. */
int rel_png_write(const char *path, uint32_t width, uint32_t height, const float *rgba,
                  char *err, size_t err_size);

#endif
