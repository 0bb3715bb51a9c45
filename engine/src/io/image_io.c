/* Image files: OpenEXR (through the OpenEXRCore C API) and PNG (through libpng's simplified API).
 *
 * Every function here reports failure through a return code and a caller-supplied message buffer;
 * nothing is printed and nothing aborts, because this code runs inside a library whose host
 * application owns the terminal and decides how to react to errors. All state lives on the stack
 * or in heap blocks owned by a single call, so the functions are safe to call from several threads
 * at once on different files. */
#include "image_io.h"

#include <openexr.h>
#include <png.h>

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__) || defined(__clang__)
#define REL_PRINTF_LIKE(fmt_index, args_index) \
    __attribute__((format(printf, fmt_index, args_index)))
#else
#define REL_PRINTF_LIKE(fmt_index, args_index)
#endif

/* Bytes in one 32-bit float sample, kept as a named constant so the stride arithmetic below reads
 * as "samples times bytes" rather than as bare fours. */
#define REL_FLOAT_BYTES 4

/* Longest channel name the EXR header accepts without the long-name extension; beyond this the
 * file has to be flagged as using long names (supported by OpenEXR 1.7 and later). */
#define REL_EXR_SHORT_NAME_MAX 31
#define REL_EXR_LONG_NAME_MAX 255

/* ------------------------------------------------------------------------------------------------
 * Error message helpers
 * --------------------------------------------------------------------------------------------- */

/* Replaces the contents of err with a formatted message. A NULL or zero-sized buffer is accepted
 * so that callers who only care about the return code can pass nothing. */
static void set_error(char *err, size_t err_size, const char *fmt, ...) REL_PRINTF_LIKE(3, 4);

static void set_error(char *err, size_t err_size, const char *fmt, ...)
{
    va_list args;

    if (err == NULL || err_size == 0) {
        return;
    }
    va_start(args, fmt);
    vsnprintf(err, err_size, fmt, args);
    va_end(args);
}

/* ------------------------------------------------------------------------------------------------
 * OpenEXR error handlers
 * --------------------------------------------------------------------------------------------- */

/* Error handler for write contexts. It only exists to stop the library printing to stderr; for
 * the mutex reason explained above it cannot reach any per-call state, so write failures are
 * described from the failing call and its result code instead. */
static void exr_discard_write_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    (void)code;
    (void)msg;
}

static void set_exr_write_error(char *err, size_t err_size, const char *path, const char *what,
                                exr_result_t rv)
{
    set_error(err, err_size, "EXR write '%s': %s: %s", path, what,
              exr_get_default_error_message(rv));
}

/* ------------------------------------------------------------------------------------------------
 * EXR writing
 * --------------------------------------------------------------------------------------------- */

/* Finds which layer and which of its interleaved channels supplies the EXR channel called name.
 * The encoder lists channels in the file's order, which OpenEXR requires to be sorted by name
 * (exr_add_channel inserts in sorted order), so the caller's layer order cannot be used to pair
 * encoder channels with source data; matching by name is the only correct pairing. */
static int find_source_channel(const rel_exr_layer *layers, size_t layer_count, const char *name,
                               size_t *layer_index, uint32_t *channel_index)
{
    for (size_t l = 0; l < layer_count; ++l) {
        for (uint32_t c = 0; c < layers[l].channel_count; ++c) {
            if (strcmp(layers[l].channel_names[c], name) == 0) {
                *layer_index = l;
                *channel_index = c;
                return 1;
            }
        }
    }
    return 0;
}

/* Checks the caller's layer descriptions before any file is touched, so that mistakes are
 * reported with a precise message instead of a generic library error. On success
 * *needs_long_names says whether any name is too long for the classic header format. */
static int validate_layers(const char *path, uint32_t width, uint32_t height,
                           const rel_exr_layer *layers, size_t layer_count, int *needs_long_names,
                           char *err, size_t err_size)
{
    size_t total = 0;

    *needs_long_names = 0;
    if (layer_count > 0 && layers == NULL) {
        set_error(err, err_size, "EXR write '%s': layer array is NULL", path);
        return 1;
    }
    for (size_t l = 0; l < layer_count; ++l) {
        const rel_exr_layer *layer = &layers[l];

        if (layer->channel_count == 0) {
            continue;
        }
        /* The encoder stores its channel count in an int16_t; checking here also bounds the
         * quadratic duplicate search below. */
        if (total + layer->channel_count > (size_t)INT16_MAX) {
            set_error(err, err_size, "EXR write '%s': more than %d channels in total", path,
                      INT16_MAX);
            return 1;
        }
        if (layer->data == NULL || layer->channel_names == NULL) {
            set_error(err, err_size, "EXR write '%s': layer %zu has no %s", path, l,
                      layer->data == NULL ? "pixel data" : "channel names");
            return 1;
        }
        /* The per-channel strides handed to the encoder are int32 byte counts, and the whole
         * layer must be addressable, so reject layers whose rows or total size would overflow. */
        if ((uint64_t)width * layer->channel_count * REL_FLOAT_BYTES > (uint64_t)INT32_MAX ||
            (uint64_t)width * height > SIZE_MAX / REL_FLOAT_BYTES / layer->channel_count) {
            set_error(err, err_size, "EXR write '%s': layer %zu (%u channels) is too large for %ux%u",
                      path, l, (unsigned)layer->channel_count, (unsigned)width, (unsigned)height);
            return 1;
        }
        for (uint32_t c = 0; c < layer->channel_count; ++c) {
            const char *name = layer->channel_names[c];
            size_t name_len;

            if (name == NULL || name[0] == '\0') {
                set_error(err, err_size, "EXR write '%s': layer %zu channel %u has an empty name",
                          path, l, (unsigned)c);
                return 1;
            }
            name_len = strlen(name);
            if (name_len > REL_EXR_LONG_NAME_MAX) {
                set_error(err, err_size,
                          "EXR write '%s': channel name '%.40s...' is longer than %d characters",
                          path, name, REL_EXR_LONG_NAME_MAX);
                return 1;
            }
            if (name_len > REL_EXR_SHORT_NAME_MAX) {
                *needs_long_names = 1;
            }
            /* Comparing against every channel before this one finds any duplicate, which also
             * guarantees that find_source_channel's name lookup is unambiguous later. */
            for (size_t pl = 0; pl <= l; ++pl) {
                uint32_t limit = (pl == l) ? c : layers[pl].channel_count;
                for (uint32_t pc = 0; pc < limit; ++pc) {
                    if (strcmp(layers[pl].channel_names[pc], name) == 0) {
                        set_error(err, err_size, "EXR write '%s': channel name '%s' is used twice",
                                  path, name);
                        return 1;
                    }
                }
            }
        }
        total += layer->channel_count;
    }
    if (total == 0) {
        set_error(err, err_size, "EXR write '%s': no channels to write", path);
        return 1;
    }
    return 0;
}

int rel_exr_write(const char *path, uint32_t width, uint32_t height, const rel_exr_layer *layers,
                  size_t layer_count, char *err, size_t err_size)
{
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    exr_context_t ctxt = NULL;
    exr_encode_pipeline_t encoder = EXR_ENCODE_PIPELINE_INITIALIZER;
    int encoder_ready = 0;
    int part = 0;
    int32_t lines_per_chunk = 0;
    int needs_long_names = 0;
    exr_result_t rv;
    int status = 1;

    set_error(err, err_size, "%s", "");
    if (path == NULL || path[0] == '\0') {
        set_error(err, err_size, "EXR write: empty output path");
        return 1;
    }
    if (width == 0 || height == 0 || width > (uint32_t)INT32_MAX ||
        height > (uint32_t)INT32_MAX) {
        set_error(err, err_size, "EXR write '%s': invalid image size %ux%u", path,
                  (unsigned)width, (unsigned)height);
        return 1;
    }
    if (validate_layers(path, width, height, layers, layer_count, &needs_long_names, err,
                        err_size) != 0) {
        return 1;
    }

    init.error_handler_fn = exr_discard_write_error;

    /* Writing through a temporary file that is renamed into place on success means a failed or
     * interrupted write never leaves a truncated file under the requested name (and never
     * destroys a previous good file there); exr_finish removes the temporary file on failure. */
    rv = exr_start_write(&ctxt, path, EXR_INTERMEDIATE_TEMP_FILE, &init);
    if (rv != EXR_ERR_SUCCESS) {
        set_exr_write_error(err, err_size, path, "cannot create file", rv);
        goto out;
    }
    if (needs_long_names) {
        rv = exr_set_longname_support(ctxt, 1);
        if (rv != EXR_ERR_SUCCESS) {
            set_exr_write_error(err, err_size, path, "cannot enable long channel names", rv);
            goto out;
        }
    }

    /* A single-part file needs no part name. */
    rv = exr_add_part(ctxt, NULL, EXR_STORAGE_SCANLINE, &part);
    if (rv != EXR_ERR_SUCCESS) {
        set_exr_write_error(err, err_size, path, "cannot add scanline part", rv);
        goto out;
    }

    /* This sets both windows to (0,0)-(width-1,height-1), increasing-y line order and the other
     * required attributes, so chunk start_y values below are also source row indices. */
    rv = exr_initialize_required_attr_simple(ctxt, part, (int32_t)width, (int32_t)height,
                                             EXR_COMPRESSION_ZIP);
    if (rv != EXR_ERR_SUCCESS) {
        set_exr_write_error(err, err_size, path, "cannot set required header attributes", rv);
        goto out;
    }

    for (size_t l = 0; l < layer_count; ++l) {
        for (uint32_t c = 0; c < layers[l].channel_count; ++c) {
            const char *name = layers[l].channel_names[c];

            /* The perceptual hint only affects lossy codecs; 0 (logarithmic) matches what the
             * OpenEXR C++ library writes by default and is right for scene-linear colour. Full
             * resolution sampling (1,1) because every buffer holds one sample per pixel. */
            rv = exr_add_channel(ctxt, part, name, EXR_PIXEL_FLOAT, EXR_PERCEPTUALLY_LOGARITHMIC,
                                 1, 1);
            if (rv != EXR_ERR_SUCCESS) {
                set_error(err, err_size, "EXR write '%s': cannot add channel '%s': %s", path, name,
                          exr_get_default_error_message(rv));
                goto out;
            }
        }
    }

    rv = exr_write_header(ctxt);
    if (rv != EXR_ERR_SUCCESS) {
        set_exr_write_error(err, err_size, path, "cannot write header", rv);
        goto out;
    }

    /* ZIP stores 16 scanlines per chunk, but asking the library keeps this loop correct for any
     * compression. */
    rv = exr_get_scanlines_per_chunk(ctxt, part, &lines_per_chunk);
    if (rv != EXR_ERR_SUCCESS || lines_per_chunk <= 0) {
        set_exr_write_error(err, err_size, path, "cannot query scanlines per chunk",
                            rv != EXR_ERR_SUCCESS ? rv : EXR_ERR_UNKNOWN);
        goto out;
    }

    for (int64_t y = 0; y < (int64_t)height; y += lines_per_chunk) {
        exr_chunk_info_t cinfo;

        rv = exr_write_scanline_chunk_info(ctxt, part, (int)y, &cinfo);
        if (rv != EXR_ERR_SUCCESS) {
            set_error(err, err_size, "EXR write '%s': cannot prepare chunk at scanline %lld: %s",
                      path, (long long)y, exr_get_default_error_message(rv));
            goto out;
        }

        /* The first chunk creates the pipeline; later chunks reuse its buffers and its choice of
         * packing routine (which depends only on types and strides, identical for every chunk). */
        if (!encoder_ready) {
            rv = exr_encoding_initialize(ctxt, part, &cinfo, &encoder);
            if (rv == EXR_ERR_SUCCESS) {
                encoder_ready = 1;
            }
        } else {
            rv = exr_encoding_update(ctxt, part, &cinfo, &encoder);
        }
        if (rv != EXR_ERR_SUCCESS) {
            set_error(err, err_size, "EXR write '%s': cannot set up encoder at scanline %lld: %s",
                      path, (long long)y, exr_get_default_error_message(rv));
            goto out;
        }

        for (int16_t c = 0; c < encoder.channel_count; ++c) {
            exr_coding_channel_info_t *channel = &encoder.channels[c];
            size_t layer_index = 0;
            uint32_t channel_index = 0;
            const rel_exr_layer *layer;
            size_t first_sample;

            if (channel->channel_name == NULL ||
                !find_source_channel(layers, layer_count, channel->channel_name, &layer_index,
                                     &channel_index)) {
                set_error(err, err_size, "EXR write '%s': encoder channel '%s' has no source data",
                          path, channel->channel_name ? channel->channel_name : "(null)");
                goto out;
            }
            layer = &layers[layer_index];

            /* The source is interleaved: consecutive pixels are channel_count floats apart and
             * consecutive rows width * channel_count floats apart. Point at this channel's
             * sample in the first pixel of the chunk's first row. */
            first_sample = ((size_t)cinfo.start_y * width) * layer->channel_count + channel_index;
            channel->user_bytes_per_element = REL_FLOAT_BYTES;
            channel->user_data_type = EXR_PIXEL_FLOAT;
            channel->user_pixel_stride = (int32_t)(layer->channel_count * REL_FLOAT_BYTES);
            channel->user_line_stride =
                (int32_t)((size_t)width * layer->channel_count * REL_FLOAT_BYTES);
            channel->encode_from_ptr = (const uint8_t *)(layer->data + first_sample);
        }

        if (y == 0) {
            rv = exr_encoding_choose_default_routines(ctxt, part, &encoder);
            if (rv != EXR_ERR_SUCCESS) {
                set_exr_write_error(err, err_size, path, "cannot choose encoding routines", rv);
                goto out;
            }
        }

        rv = exr_encoding_run(ctxt, part, &encoder);
        if (rv != EXR_ERR_SUCCESS) {
            set_error(err, err_size,
                      "EXR write '%s': cannot encode or write chunk at scanline %lld: %s", path,
                      (long long)y, exr_get_default_error_message(rv));
            goto out;
        }
    }

    /* The pipeline must be released while the context still exists. */
    rv = exr_encoding_destroy(ctxt, &encoder);
    encoder_ready = 0;
    if (rv != EXR_ERR_SUCCESS) {
        set_exr_write_error(err, err_size, path, "cannot release encoder", rv);
        goto out;
    }

    /* exr_finish writes the chunk offset table and renames the temporary file, so its result
     * decides whether the file is complete. It clears ctxt either way. */
    rv = exr_finish(&ctxt);
    if (rv != EXR_ERR_SUCCESS) {
        set_exr_write_error(err, err_size, path, "cannot finish file", rv);
        goto out;
    }
    status = 0;

out:
    if (encoder_ready) {
        exr_encoding_destroy(ctxt, &encoder);
    }
    if (ctxt != NULL) {
        /* On this failure path the library sees an unfinished file and deletes it. */
        exr_finish(&ctxt);
    }
    return status;
}

/* ------------------------------------------------------------------------------------------------
 * EXR reading
 * --------------------------------------------------------------------------------------------- */

/* Clamps to [0,1], mapping NaN (and negative values) to 0. The comparison is written so that a
 * NaN fails it, which works without relying on isnan under any floating-point mode. */
static double clamp_unit(float value)
{
    if (!(value > 0.0f)) {
        return 0.0;
    }
    if (value > 1.0f) {
        return 1.0;
    }
    return (double)value;
}

/* Rounds a value in [0,1] to the nearest of 256 code values. */
static uint8_t quantize_unit(double value)
{
    double scaled = value * 255.0 + 0.5;

    if (scaled >= 255.0) {
        return 255;
    }
    if (!(scaled > 0.0)) {
        return 0;
    }
    return (uint8_t)scaled;
}

/* Encodes a scene-linear value with the sRGB transfer function (IEC 61966-2-1). */
static uint8_t encode_srgb8(float linear)
{
    double x = clamp_unit(linear);
    double encoded = (x <= 0.0031308) ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055;

    return quantize_unit(encoded);
}

/* The input colour is treated as straight (unassociated) colour and written unchanged next to
 * its alpha, which is what PNG stores. A caller holding premultiplied colour must divide by
 * alpha first, otherwise semi-transparent pixels come out too dark. */
int rel_png_write(const char *path, uint32_t width, uint32_t height, const float *rgba,
                  char *err, size_t err_size)
{
    png_image image;
    uint8_t *bytes = NULL;
    size_t pixel_count;
    int status = 1;

    set_error(err, err_size, "%s", "");
    if (path == NULL || path[0] == '\0') {
        set_error(err, err_size, "PNG write: empty output path");
        return 1;
    }
    if (rgba == NULL) {
        set_error(err, err_size, "PNG write '%s': pixel data is NULL", path);
        return 1;
    }
    /* libpng takes the row stride as a png_int_32 and PNG limits dimensions to 2^31-1. */
    if (width == 0 || height == 0 || (uint64_t)width * 4 > (uint64_t)INT32_MAX ||
        height > (uint32_t)INT32_MAX ||
        (uint64_t)width * height > SIZE_MAX / (4 * sizeof(float))) {
        set_error(err, err_size, "PNG write '%s': invalid image size %ux%u", path,
                  (unsigned)width, (unsigned)height);
        return 1;
    }

    memset(&image, 0, sizeof image);
    image.version = PNG_IMAGE_VERSION;
    image.opaque = NULL;
    image.width = width;
    image.height = height;
    image.format = PNG_FORMAT_RGBA;
    image.flags = 0;

    pixel_count = (size_t)width * height;
    bytes = malloc(pixel_count * 4);
    if (bytes == NULL) {
        set_error(err, err_size, "PNG write '%s': out of memory for %ux%u pixels", path,
                  (unsigned)width, (unsigned)height);
        goto out;
    }
    for (size_t i = 0; i < pixel_count; ++i) {
        const float *src = rgba + i * 4;
        uint8_t *dst = bytes + i * 4;

        dst[0] = encode_srgb8(src[0]);
        dst[1] = encode_srgb8(src[1]);
        dst[2] = encode_srgb8(src[2]);
        /* Alpha is coverage, not light, so it is stored linearly. */
        dst[3] = quantize_unit(clamp_unit(src[3]));
    }

    /* Row stride 0 lets libpng use width * 4; the data is already 8-bit so no conversion is
     * requested. libpng's simplified API records errors in image.message instead of printing,
     * and removes the partial file itself when writing fails. */
    if (!png_image_write_to_file(&image, path, 0, bytes, 0, NULL)) {
        set_error(err, err_size, "PNG write '%s': %s", path,
                  image.message[0] != '\0' ? image.message : "libpng failed");
        goto out;
    }
    status = 0;

out:
    png_image_free(&image);
    free(bytes);
    return status;
}
