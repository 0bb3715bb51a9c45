/* relativistic-merge: combines renders of one frame split by samples into the image one render
 * of all their samples gives, compares two renders, and shows what a render's OpenEXR holds.
 *
 *   relativistic-merge OUT.exr PIECE.exr...       merge pieces rendered with sample_offset
 *   relativistic-merge --compare A.exr B.exr [--tolerance T]
 *   relativistic-merge --info FILE.exr...
 *
 * The pieces are Blender's OpenEXR outputs (single or multilayer) of the Relativistic engine,
 * whose header records each view layer's sample range (relativistic.<layer>.sample_offset and
 * .samples) and seed. A layer's Combined channels average the pieces weighted by their sample
 * counts: every sample weighs the same in the film, so the weighted mean of the pieces' means is
 * the mean over all their samples. The other passes (Depth, Normal, Doppler, Emission Time) hold
 * the first sample of a render, so they are taken from the piece whose range starts first. The
 * ranges must not overlap and must leave no gap: then the result is, within float rounding, the
 * render of their union made on one machine. Everything else in the header (resolution, windows,
 * compression, Blender's metadata) is the first piece's.
 *
 * Exit status: 0 done (compare: the images agree within the tolerance), 1 they differ, 2 an
 * error, reported on stderr with the file and the problem. */
#include <openexr.h>

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { EXIT_DIFFERENT = 1, EXIT_ERROR = 2 };

#define FIELD_PREFIX "relativistic."
#define NAME_MAX_LEN 256

typedef struct channel {
    char name[NAME_MAX_LEN];
    exr_pixel_type_t type;
    exr_perceptual_treatment_t linear;
    float *plane; /* width * height values, row by row */
} channel;

/* One view layer's record in a header: relativistic.<layer>.samples and the rest. */
typedef struct layer_range {
    char name[NAME_MAX_LEN];
    unsigned long long offset, samples;
    char seed[64];
    int adaptive; /* rendered with adaptive sampling that could stop pixels */
} layer_range;

typedef struct image {
    const char *path;
    exr_attr_box2i_t data_window, display_window;
    int32_t width, height;
    float pixel_aspect, screen_width;
    exr_attr_v2f_t screen_center;
    exr_lineorder_t line_order;
    exr_compression_t compression;
    int channel_count;
    channel *channels;
    int layer_count;
    layer_range *layers;
    exr_context_t ctxt; /* kept open: the merged file copies its header attributes */
} image;

static void fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("relativistic-merge: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void quiet_errors(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    (void)code;
    (void)msg; /* each failure is reported once, with its file, by the caller */
}

static void image_free(image *im)
{
    if (im->channels)
        for (int c = 0; c < im->channel_count; c++)
            free(im->channels[c].plane);
    free(im->channels);
    free(im->layers);
    if (im->ctxt)
        exr_finish(&im->ctxt);
    memset(im, 0, sizeof *im);
}

static int parse_count(const char *text, unsigned long long *out)
{
    char *end;
    errno = 0;
    if (text[0] < '0' || text[0] > '9')
        return -1;
    unsigned long long v = strtoull(text, &end, 10);
    if (errno || *end)
        return -1;
    *out = v;
    return 0;
}

static layer_range *find_layer(image *im, const char *name, size_t len)
{
    for (int l = 0; l < im->layer_count; l++)
        if (strlen(im->layers[l].name) == len && !memcmp(im->layers[l].name, name, len))
            return &im->layers[l];
    return NULL;
}

/* Reads the relativistic.<layer>.<key> string attributes. A layer name may itself hold dots,
 * so the key is what follows the last one. */
static int read_ranges(image *im)
{
    int32_t count = 0;
    if (exr_get_attribute_count(im->ctxt, 0, &count) != EXR_ERR_SUCCESS)
        return -1;
    im->layers = calloc((size_t)count + 1, sizeof *im->layers);
    if (!im->layers) {
        fail("%s: out of memory", im->path);
        return -1;
    }
    for (int32_t i = 0; i < count; i++) {
        const exr_attribute_t *attr = NULL;
        if (exr_get_attribute_by_index(im->ctxt, 0, EXR_ATTR_LIST_FILE_ORDER, i, &attr) !=
                EXR_ERR_SUCCESS || !attr || attr->type != EXR_ATTR_STRING)
            continue;
        const char *name = attr->name;
        if (strncmp(name, FIELD_PREFIX, strlen(FIELD_PREFIX)) != 0)
            continue;
        const char *layer = name + strlen(FIELD_PREFIX);
        const char *dot = strrchr(layer, '.');
        if (!dot || dot == layer || (size_t)(dot - layer) >= NAME_MAX_LEN)
            continue;
        const char *key = dot + 1;
        size_t len = (size_t)(dot - layer);
        layer_range *r = find_layer(im, layer, len);
        if (!r) {
            r = &im->layers[im->layer_count++];
            memcpy(r->name, layer, len);
            r->name[len] = '\0';
            r->offset = r->samples = ~0ULL;
        }
        const char *value = attr->string->str ? attr->string->str : "";
        if (!strcmp(key, "seed")) {
            snprintf(r->seed, sizeof r->seed, "%s", value);
        } else if (!strcmp(key, "adaptive")) {
            r->adaptive = strcmp(value, "0") != 0;
        } else if (!strcmp(key, "samples") || !strcmp(key, "sample_offset")) {
            unsigned long long v;
            if (parse_count(value, &v) != 0) {
                fail("%s: header field %s is '%s', not a sample count", im->path, name, value);
                return -1;
            }
            *(strcmp(key, "samples") == 0 ? &r->samples : &r->offset) = v;
        }
    }
    for (int l = 0; l < im->layer_count; l++) {
        if (im->layers[l].samples == ~0ULL || im->layers[l].offset == ~0ULL) {
            fail("%s: view layer '%s' records no %s", im->path, im->layers[l].name,
                 im->layers[l].samples == ~0ULL ? "sample count" : "sample offset");
            return -1;
        }
    }
    return 0;
}

/* The caller's side of a coding channel: float values, one plane per channel, rows of width
 * values (OpenEXRCore converts from and to the file's half or float). */
static void use_float_rows(exr_coding_channel_info_t *ch, int32_t width)
{
    ch->user_bytes_per_element = sizeof(float);
    ch->user_data_type = EXR_PIXEL_FLOAT;
    ch->user_pixel_stride = sizeof(float);
    ch->user_line_stride = (int32_t)(sizeof(float) * (size_t)width);
}

static int read_pixels(image *im)
{
    int32_t lines = 0;
    exr_result_t rv = exr_get_scanlines_per_chunk(im->ctxt, 0, &lines);
    if (rv != EXR_ERR_SUCCESS || lines <= 0) {
        fail("%s: cannot read its scanline layout: %s", im->path,
             exr_get_default_error_message(rv));
        return -1;
    }
    size_t n = (size_t)im->width * (size_t)im->height;
    for (int c = 0; c < im->channel_count; c++) {
        im->channels[c].plane = malloc(n * sizeof(float));
        if (!im->channels[c].plane) {
            fail("%s: out of memory for %zu pixels", im->path, n);
            return -1;
        }
    }
    exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
    int ready = 0, status = -1;
    for (int64_t y = im->data_window.min.y; y <= im->data_window.max.y; y += lines) {
        exr_chunk_info_t cinfo;
        rv = exr_read_scanline_chunk_info(im->ctxt, 0, (int)y, &cinfo);
        if (rv == EXR_ERR_SUCCESS)
            rv = ready ? exr_decoding_update(im->ctxt, 0, &cinfo, &dec)
                       : exr_decoding_initialize(im->ctxt, 0, &cinfo, &dec);
        if (rv != EXR_ERR_SUCCESS) {
            fail("%s: cannot read scanline %lld: %s", im->path, (long long)y,
                 exr_get_default_error_message(rv));
            goto out;
        }
        int first = !ready;
        ready = 1;
        /* The decoder lists the channels in the header's (sorted) order, as ours. */
        for (int16_t c = 0; c < dec.channel_count; c++) {
            exr_coding_channel_info_t *ch = &dec.channels[c];
            size_t row = (size_t)(cinfo.start_y - im->data_window.min.y);
            ch->decode_to_ptr = (uint8_t *)(im->channels[c].plane + row * (size_t)im->width);
            use_float_rows(ch, im->width);
        }
        if (first && (rv = exr_decoding_choose_default_routines(im->ctxt, 0, &dec)) !=
                         EXR_ERR_SUCCESS) {
            fail("%s: cannot decode its pixels: %s", im->path, exr_get_default_error_message(rv));
            goto out;
        }
        rv = exr_decoding_run(im->ctxt, 0, &dec);
        if (rv != EXR_ERR_SUCCESS) {
            fail("%s: damaged pixels at scanline %lld: %s", im->path, (long long)y,
                 exr_get_default_error_message(rv));
            goto out;
        }
    }
    status = 0;
out:
    if (ready)
        exr_decoding_destroy(im->ctxt, &dec);
    return status;
}

/* Opens an EXR and reads its header; with pixels, every channel as float. */
static int image_read(image *im, const char *path, int pixels)
{
    memset(im, 0, sizeof *im);
    im->path = path;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = quiet_errors;
    exr_result_t rv = exr_start_read(&im->ctxt, path, &init);
    if (rv != EXR_ERR_SUCCESS) {
        fail("%s: cannot open as OpenEXR: %s", path, exr_get_default_error_message(rv));
        im->ctxt = NULL;
        return -1;
    }
    int parts = 0;
    exr_storage_t storage;
    const exr_attr_chlist_t *chlist = NULL;
    if (exr_get_count(im->ctxt, &parts) != EXR_ERR_SUCCESS || parts != 1 ||
        exr_get_storage(im->ctxt, 0, &storage) != EXR_ERR_SUCCESS ||
        storage != EXR_STORAGE_SCANLINE) {
        fail("%s: not a single-part scanline OpenEXR (as Blender writes renders)", path);
        return -1;
    }
    if (exr_get_data_window(im->ctxt, 0, &im->data_window) != EXR_ERR_SUCCESS ||
        exr_get_display_window(im->ctxt, 0, &im->display_window) != EXR_ERR_SUCCESS ||
        exr_get_pixel_aspect_ratio(im->ctxt, 0, &im->pixel_aspect) != EXR_ERR_SUCCESS ||
        exr_get_screen_window_center(im->ctxt, 0, &im->screen_center) != EXR_ERR_SUCCESS ||
        exr_get_screen_window_width(im->ctxt, 0, &im->screen_width) != EXR_ERR_SUCCESS ||
        exr_get_lineorder(im->ctxt, 0, &im->line_order) != EXR_ERR_SUCCESS ||
        exr_get_compression(im->ctxt, 0, &im->compression) != EXR_ERR_SUCCESS ||
        exr_get_channels(im->ctxt, 0, &chlist) != EXR_ERR_SUCCESS || !chlist) {
        fail("%s: its header lacks a required attribute", path);
        return -1;
    }
    im->width = im->data_window.max.x - im->data_window.min.x + 1;
    im->height = im->data_window.max.y - im->data_window.min.y + 1;
    im->channel_count = chlist->num_channels;
    im->channels = calloc((size_t)im->channel_count + 1, sizeof *im->channels);
    if (!im->channels) {
        fail("%s: out of memory", path);
        return -1;
    }
    for (int c = 0; c < im->channel_count; c++) {
        const exr_attr_chlist_entry_t *e = &chlist->entries[c];
        if (e->x_sampling != 1 || e->y_sampling != 1 || e->pixel_type == EXR_PIXEL_UINT ||
            e->name.length >= NAME_MAX_LEN) {
            fail("%s: channel '%s' is subsampled, integer or too long a name (not a render's)",
                 path, e->name.str);
            return -1;
        }
        snprintf(im->channels[c].name, NAME_MAX_LEN, "%s", e->name.str);
        im->channels[c].type = e->pixel_type;
        im->channels[c].linear = e->p_linear;
    }
    if (read_ranges(im) != 0)
        return -1;
    return pixels ? read_pixels(im) : 0;
}

/* The view layer a channel belongs to: "<layer>.<pass>.<component>" in a multilayer file; a
 * single-layer file ("R", "G", "B", "A", "Z") holds its one layer's Combined and Depth. */
static layer_range *channel_layer(image *im, const char *name, const char **pass)
{
    const char *last = strrchr(name, '.');
    if (!last) {
        *pass = strchr("RGBA", name[0]) && name[1] == '\0' ? "Combined" : name;
        return im->layer_count == 1 ? &im->layers[0] : NULL;
    }
    /* The pass is the part before the component: after the layer's name and a dot. */
    for (int l = 0; l < im->layer_count; l++) {
        size_t len = strlen(im->layers[l].name);
        if (!strncmp(name, im->layers[l].name, len) && name[len] == '.' && name + len < last) {
            *pass = name + len + 1;
            return &im->layers[l];
        }
    }
    return NULL;
}

static int is_combined(const char *pass)
{
    return !strncmp(pass, "Combined", 8) && (pass[8] == '.' || pass[8] == '\0');
}

static int compare_ranges(const void *a, const void *b)
{
    unsigned long long x = (*(image *const *)a)->layers[0].offset;
    unsigned long long y = (*(image *const *)b)->layers[0].offset;
    return x < y ? -1 : x > y;
}

/* Checks that every piece is a render of the same frame with the same layers and channels, and
 * that each layer's ranges tile one run of samples. */
static int check_pieces(image *pieces, int count)
{
    const image *a = &pieces[0];
    if (a->layer_count == 0) {
        fail("%s: records no sample range: not a render of the Relativistic engine saved by "
             "Blender as OpenEXR", a->path);
        return -1;
    }
    for (int k = 0; k < count; k++) {
        const image *b = &pieces[k];
        if (b->width != a->width || b->height != a->height ||
            memcmp(&b->data_window, &a->data_window, sizeof a->data_window)) {
            fail("%s is %dx%d, %s %dx%d: not pieces of one frame", b->path, b->width, b->height,
                 a->path, a->width, a->height);
            return -1;
        }
        if (b->channel_count != a->channel_count) {
            fail("%s has %d channels, %s %d: not pieces of one frame", b->path,
                 b->channel_count, a->path, a->channel_count);
            return -1;
        }
        for (int c = 0; c < a->channel_count; c++) {
            if (strcmp(a->channels[c].name, b->channels[c].name)) {
                fail("%s has channel '%s' where %s has '%s'", b->path, b->channels[c].name,
                     a->path, a->channels[c].name);
                return -1;
            }
        }
        if (b->layer_count != a->layer_count) {
            fail("%s records %d view layers, %s %d", b->path, b->layer_count, a->path,
                 a->layer_count);
            return -1;
        }
        for (int l = 0; l < a->layer_count; l++) {
            const layer_range *ra = &a->layers[l];
            const layer_range *rb = find_layer((image *)b, ra->name, strlen(ra->name));
            if (!rb) {
                fail("%s has no view layer '%s'", b->path, ra->name);
                return -1;
            }
            if (ra->adaptive || rb->adaptive) {
                fail("%s was rendered with Noise Threshold (adaptive sampling): its pixels "
                     "took different numbers of samples, so pieces cannot be weighted by their "
                     "sample counts; render split pieces with it off",
                     ra->adaptive ? a->path : b->path);
                return -1;
            }
            if (strcmp(ra->seed, rb->seed)) {
                fail("%s was rendered with seed %s, %s with seed %s: their samples are not "
                     "parts of one render", b->path, rb->seed, a->path, ra->seed);
                return -1;
            }
            if (rb->offset != b->layers[0].offset || rb->samples != b->layers[0].samples) {
                fail("%s: its view layers hold different sample ranges", b->path);
                return -1;
            }
            if (rb->samples == 0) {
                fail("%s: view layer '%s' holds no samples (a cancelled render?)", b->path,
                     rb->name);
                return -1;
            }
        }
    }
    image **order = malloc((size_t)count * sizeof *order);
    if (!order) {
        fail("out of memory");
        return -1;
    }
    for (int k = 0; k < count; k++)
        order[k] = &pieces[k];
    qsort(order, (size_t)count, sizeof *order, compare_ranges);
    int status = 0;
    for (int k = 1; k < count && status == 0; k++) {
        const layer_range *p = &order[k - 1]->layers[0], *q = &order[k]->layers[0];
        unsigned long long end = p->offset + p->samples;
        if (q->offset < end) {
            fail("%s (samples %llu..%llu) and %s (samples %llu..%llu) overlap: their common "
                 "samples would count twice", order[k - 1]->path, p->offset, end - 1,
                 order[k]->path, q->offset, q->offset + q->samples - 1);
            status = -1;
        } else if (q->offset > end) {
            fail("samples %llu..%llu are missing between %s and %s: render them (sample_offset "
                 "%llu, samples %llu) and merge again", end, q->offset - 1, order[k - 1]->path,
                 order[k]->path, end, q->offset - end);
            status = -1;
        }
    }
    free(order);
    return status;
}

static int write_image(const char *path, const image *head, const channel *channels,
                       unsigned long long offset, unsigned long long samples)
{
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = quiet_errors;
    exr_context_t ctxt = NULL;
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    int part = 0, ready = 0, status = -1;
    char field[NAME_MAX_LEN + 32], value[32];
    /* A temporary file renamed at the end: a failed merge leaves no half-written output and
     * keeps whatever was there before. */
    exr_result_t rv = exr_start_write(&ctxt, path, EXR_INTERMEDIATE_TEMP_FILE, &init);
    if (rv != EXR_ERR_SUCCESS) {
        fail("%s: cannot create: %s", path, exr_get_default_error_message(rv));
        return -1;
    }
    /* Names past 31 characters (relativistic.ViewLayer.sample_offset among them) need the
     * long-name flag, which every OpenEXR reader since 1.7 knows. */
    if ((rv = exr_set_longname_support(ctxt, 1)) != EXR_ERR_SUCCESS ||
        (rv = exr_add_part(ctxt, NULL, EXR_STORAGE_SCANLINE, &part)) != EXR_ERR_SUCCESS ||
        (rv = exr_initialize_required_attr(ctxt, part, &head->display_window,
                                           &head->data_window, head->pixel_aspect,
                                           &head->screen_center, head->screen_width,
                                           head->line_order, head->compression)) !=
            EXR_ERR_SUCCESS)
        goto header_error;
    for (int c = 0; c < head->channel_count; c++) {
        rv = exr_add_channel(ctxt, part, channels[c].name, channels[c].type, channels[c].linear,
                             1, 1);
        if (rv != EXR_ERR_SUCCESS)
            goto header_error;
    }
    /* The merged range, then everything else the first piece's header holds. */
    for (int l = 0; l < head->layer_count; l++) {
        snprintf(field, sizeof field, FIELD_PREFIX "%s.sample_offset", head->layers[l].name);
        snprintf(value, sizeof value, "%llu", offset);
        if ((rv = exr_attr_set_string(ctxt, part, field, value)) != EXR_ERR_SUCCESS)
            goto header_error;
        snprintf(field, sizeof field, FIELD_PREFIX "%s.samples", head->layers[l].name);
        snprintf(value, sizeof value, "%llu", samples);
        if ((rv = exr_attr_set_string(ctxt, part, field, value)) != EXR_ERR_SUCCESS)
            goto header_error;
    }
    if ((rv = exr_copy_unset_attributes(ctxt, part, head->ctxt, 0)) != EXR_ERR_SUCCESS ||
        (rv = exr_write_header(ctxt)) != EXR_ERR_SUCCESS)
        goto header_error;

    int32_t lines = 0;
    if ((rv = exr_get_scanlines_per_chunk(ctxt, part, &lines)) != EXR_ERR_SUCCESS || lines <= 0)
        goto header_error;
    for (int64_t y = head->data_window.min.y; y <= head->data_window.max.y; y += lines) {
        exr_chunk_info_t cinfo;
        rv = exr_write_scanline_chunk_info(ctxt, part, (int)y, &cinfo);
        if (rv == EXR_ERR_SUCCESS)
            rv = ready ? exr_encoding_update(ctxt, part, &cinfo, &enc)
                       : exr_encoding_initialize(ctxt, part, &cinfo, &enc);
        if (rv != EXR_ERR_SUCCESS)
            goto pixel_error;
        int first = !ready;
        ready = 1;
        for (int16_t c = 0; c < enc.channel_count; c++) {
            exr_coding_channel_info_t *ch = &enc.channels[c];
            size_t row = (size_t)(cinfo.start_y - head->data_window.min.y);
            ch->encode_from_ptr =
                (const uint8_t *)(channels[c].plane + row * (size_t)head->width);
            use_float_rows(ch, head->width);
        }
        if (first && (rv = exr_encoding_choose_default_routines(ctxt, part, &enc)) !=
                         EXR_ERR_SUCCESS)
            goto pixel_error;
        if ((rv = exr_encoding_run(ctxt, part, &enc)) != EXR_ERR_SUCCESS)
            goto pixel_error;
    }
    status = 0;
    goto out;
header_error:
    fail("%s: cannot write its header: %s", path, exr_get_default_error_message(rv));
    goto out;
pixel_error:
    fail("%s: cannot write its pixels: %s", path, exr_get_default_error_message(rv));
out:
    if (ready)
        exr_encoding_destroy(ctxt, &enc);
    if (status == 0) {
        if ((rv = exr_finish(&ctxt)) != EXR_ERR_SUCCESS) {
            fail("%s: cannot finish: %s", path, exr_get_default_error_message(rv));
            status = -1;
        }
    } else {
        /* An unfinished write: exr_finish removes its temporary file. */
        exr_finish(&ctxt);
    }
    return status;
}

static int merge(const char *out_path, char **paths, int count)
{
    image *pieces = calloc((size_t)count, sizeof *pieces);
    channel *merged = NULL;
    float **averaged = NULL; /* the planes merged here (the others are the first piece's) */
    double *sum = NULL;
    int status = EXIT_ERROR, channel_count = 0;
    if (!pieces) {
        fail("out of memory");
        return EXIT_ERROR;
    }
    for (int k = 0; k < count; k++)
        if (image_read(&pieces[k], paths[k], 1) != 0)
            goto out;
    if (check_pieces(pieces, count) != 0)
        goto out;
    /* The piece whose range starts first gives the first-sample passes and the header. */
    int first = 0;
    unsigned long long total = 0;
    for (int k = 0; k < count; k++) {
        total += pieces[k].layers[0].samples;
        if (pieces[k].layers[0].offset < pieces[first].layers[0].offset)
            first = k;
    }
    const image *head = &pieces[first];
    size_t n = (size_t)head->width * (size_t)head->height;
    channel_count = head->channel_count;
    merged = calloc((size_t)channel_count, sizeof *merged);
    averaged = calloc((size_t)channel_count, sizeof *averaged);
    sum = malloc(n * sizeof *sum);
    if (!merged || !averaged || !sum) {
        fail("out of memory for %zu pixels", n);
        goto out;
    }
    int combined = 0;
    for (int c = 0; c < channel_count; c++) {
        const char *pass = NULL;
        const layer_range *layer = channel_layer((image *)head, head->channels[c].name, &pass);
        merged[c] = head->channels[c];
        if (!layer) {
            fail("%s: channel '%s' belongs to no view layer the engine rendered (a "
                 "compositor's output?): save the render layers of split renders without "
                 "compositing", head->path, head->channels[c].name);
            goto out;
        }
        if (!is_combined(pass))
            continue;
        /* Combined: the mean over every sample, each piece's mean weighted by its count. */
        memset(sum, 0, n * sizeof *sum);
        for (int k = 0; k < count; k++) {
            double w = (double)pieces[k].layers[0].samples / (double)total;
            const float *p = pieces[k].channels[c].plane;
            for (size_t i = 0; i < n; i++)
                sum[i] += w * (double)p[i];
        }
        averaged[c] = malloc(n * sizeof(float));
        if (!averaged[c]) {
            fail("out of memory for %zu pixels", n);
            goto out;
        }
        for (size_t i = 0; i < n; i++)
            averaged[c][i] = (float)sum[i];
        merged[c].plane = averaged[c];
        combined++;
    }
    if (combined == 0) {
        fail("%s holds no Combined pass to merge", head->path);
        goto out;
    }
    if (write_image(out_path, head, merged, head->layers[0].offset, total) != 0)
        goto out;
    printf("%s: samples %llu..%llu of %d view layer%s from %d pieces\n", out_path,
           head->layers[0].offset, head->layers[0].offset + total - 1, head->layer_count,
           head->layer_count == 1 ? "" : "s", count);
    status = 0;
out:
    if (averaged)
        for (int c = 0; c < channel_count; c++)
            free(averaged[c]);
    free(averaged);
    free(merged);
    free(sum);
    for (int k = 0; k < count; k++)
        image_free(&pieces[k]);
    free(pieces);
    return status;
}

/* Two renders agree when every value of every channel is within tolerance x the larger of
 * the two magnitudes (0: bit for bit, NaN equal to NaN). */
static int compare(const char *path_a, const char *path_b, double tolerance)
{
    image a, b;
    int status = EXIT_ERROR;
    int read_a = image_read(&a, path_a, 1), read_b = read_a == 0 ? image_read(&b, path_b, 1) : -1;
    if (read_a != 0 || read_b != 0)
        goto out;
    if (a.width != b.width || a.height != b.height || a.channel_count != b.channel_count) {
        fail("%s is %dx%d with %d channels, %s %dx%d with %d", path_a, a.width, a.height,
             a.channel_count, path_b, b.width, b.height, b.channel_count);
        status = EXIT_DIFFERENT;
        goto out;
    }
    status = 0;
    size_t n = (size_t)a.width * (size_t)a.height;
    for (int c = 0; c < a.channel_count; c++) {
        if (strcmp(a.channels[c].name, b.channels[c].name)) {
            fail("%s has channel '%s' where %s has '%s'", path_a, a.channels[c].name, path_b,
                 b.channels[c].name);
            status = EXIT_DIFFERENT;
            goto out;
        }
        double worst = 0.0, worst_abs = 0.0;
        size_t at = 0, different = 0;
        for (size_t i = 0; i < n; i++) {
            float x = a.channels[c].plane[i], y = b.channels[c].plane[i];
            if ((isnan(x) && isnan(y)) || x == y)
                continue;
            double d = fabs((double)x - (double)y);
            double scale = fmax(fabs((double)x), fabs((double)y));
            double rel = isfinite(d) && scale > 0.0 ? d / scale : INFINITY;
            different += rel > tolerance;
            if (rel > worst || (rel == worst && d > worst_abs)) {
                worst = rel;
                worst_abs = d;
                at = i;
            }
        }
        printf("%-32s max relative difference %.3g (absolute %.3g at pixel %zu,%zu)%s\n",
               a.channels[c].name, worst, worst_abs, at % (size_t)a.width,
               at / (size_t)a.width, different ? " DIFFERENT" : "");
        if (different)
            status = EXIT_DIFFERENT;
    }
out:
    if (read_a == 0)
        image_free(&a);
    if (read_b == 0)
        image_free(&b);
    return status;
}

static int info(char **paths, int count)
{
    int status = 0;
    for (int k = 0; k < count; k++) {
        image im;
        if (image_read(&im, paths[k], 0) != 0) {
            image_free(&im);
            status = EXIT_ERROR;
            continue;
        }
        printf("%s: %dx%d, %d channels\n", im.path, im.width, im.height, im.channel_count);
        for (int l = 0; l < im.layer_count; l++)
            printf("  view layer '%s': samples %llu..%llu (%llu), seed %s\n", im.layers[l].name,
                   im.layers[l].offset, im.layers[l].offset + im.layers[l].samples - 1,
                   im.layers[l].samples, im.layers[l].seed[0] ? im.layers[l].seed : "?");
        if (im.layer_count == 0)
            printf("  no sample range recorded (not a Relativistic render, or saved without "
                   "metadata)\n");
        image_free(&im);
    }
    return status;
}

static void usage(FILE *to)
{
    fputs("usage: relativistic-merge OUT.exr PIECE.exr...\n"
          "       relativistic-merge --compare A.exr B.exr [--tolerance T]\n"
          "       relativistic-merge --info FILE.exr...\n"
          "Merges renders of one frame split by samples (scene.relativistic.sample_offset) into\n"
          "the render of all their samples; compares two renders channel by channel (exit 1\n"
          "when a value differs by more than T relative, default 0: bit for bit); shows the\n"
          "sample range each file holds.\n",
          to);
}

int main(int argc, char **argv)
{
    if (argc >= 2 && (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help"))) {
        usage(stdout);
        return 0;
    }
    if (argc >= 3 && !strcmp(argv[1], "--info"))
        return info(argv + 2, argc - 2);
    if (argc >= 4 && !strcmp(argv[1], "--compare")) {
        double tolerance = 0.0;
        if (argc == 6 && !strcmp(argv[4], "--tolerance")) {
            char *end;
            tolerance = strtod(argv[5], &end);
            if (*end || !(tolerance >= 0.0)) {
                fail("--tolerance takes a number >= 0, not '%s'", argv[5]);
                return EXIT_ERROR;
            }
        } else if (argc != 4) {
            usage(stderr);
            return EXIT_ERROR;
        }
        return compare(argv[2], argv[3], tolerance);
    }
    if (argc >= 3 && argv[1][0] != '-')
        return merge(argv[1], argv + 2, argc - 2);
    usage(stderr);
    return EXIT_ERROR;
}
