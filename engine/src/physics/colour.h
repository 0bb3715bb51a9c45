/* How colour travels along a path and between frames.
 *
 * A path carries channels: the three RGB channels, or (spectral Doppler) the radiance at a few
 * hero wavelengths, given in the frame the path is currently in. Colours of surfaces, emitters
 * and the background are evaluated in their own rest frame at the channel wavelengths shifted
 * into that frame. At a change of frame with Doppler factor D = nu_receiver / nu_source:
 *   spectral:  lambda_source = lambda_receiver * D, and with the searchlight effect the path's
 *              weights gain D^5 (L_lambda,r(lambda_r) = D^5 L_lambda,s(lambda_s));
 *   RGB_HUE:   the seed's hue shift, a linear map M(D) of RGB radiance, so the path's weights
 *              (an adjoint: pixel = weights . radiance) become M(D)^T weights;
 *   searchlight in RGB: weights gain the broadband D^4.
 * The path's throughput is kept as such weights, so every contribution is weights . radiance:
 * one weight per channel, or with the hue shift (which mixes channels) a 3x3 matrix from the
 * channels where the path is to the camera's. */
#ifndef REL_PHYSICS_COLOUR_H
#define REL_PHYSICS_COLOUR_H

#include "relativistic.h"
#include "spectrum.h"

#include <stdint.h>

enum { REL_MAX_CHANNELS = 8 };

typedef struct rel_colour_mode {
    int spectral;         /* 1: hero-wavelength channels */
    int hue;              /* 1: the seed's hue shift between frames (RGB channels) */
    int searchlight;
    double strength;      /* hue shift strength */
    uint32_t channels;    /* 3, or the number of hero wavelengths */
    rel_spectral_tables *tables; /* spectral: owned, see rel_colour_mode_release */
} rel_colour_mode;

/* The wavelengths (nm) of a path's channels in the frame it is in (spectral mode only), and in
 * the camera's frame the Monte Carlo weight of each: 1 / (channels * sampling density). */
typedef struct rel_colour_frame {
    double lambda[REL_MAX_CHANNELS];
    double weight[REL_MAX_CHANNELS];
} rel_colour_frame;

/* A path's throughput (see above). */
typedef struct rel_weights {
    double w[REL_MAX_CHANNELS];  /* per channel; unused with the hue shift */
    double mix[3][3];            /* the hue shift: camera channel r from path channel c */
} rel_weights;

/* What an emitter emits, in its rest frame. */
typedef struct rel_emitter_colour {
    const float *rgb;     /* the emitted colour (RGB modes) */
    const float *filter;  /* spectral: the colour lifted to a spectrum, times... */
    double kelvin;        /* ...a normalised Planck spectrum at this temperature, or the white
                             illuminant when 0 */
    double scale;         /* the Planck spectrum's normalisation */
} rel_emitter_colour;

/* Sets up a render's colour mode; returns non-zero when out of memory. */
int rel_colour_mode_init(rel_colour_mode *mode, const rel_render_desc *desc);
void rel_colour_mode_release(rel_colour_mode *mode);

/* The camera-frame wavelengths of one camera sample, from one uniform number: hero wavelength
 * sampling, the others evenly rotated in the sampling density's primary space. */
void rel_colour_camera_frame(const rel_colour_mode *mode, double u, rel_colour_frame *frame);

/* A reflectance (or tint) colour in [0, 1]^3 per channel. */
void rel_colour_reflectance(const rel_colour_mode *mode, const rel_colour_frame *frame,
                            const float rgb[3], double out[REL_MAX_CHANNELS]);

/* An emitter's radiance per channel, in its rest frame at the frame's wavelengths. */
void rel_colour_emission(const rel_colour_mode *mode, const rel_colour_frame *frame,
                         const rel_emitter_colour *e, double out[REL_MAX_CHANNELS]);

/* An emitter colour that is an RGB radiance lifted with the white illuminant. */
static inline rel_emitter_colour rel_emitter_rgb(const float rgb[3])
{
    rel_emitter_colour e = {rgb, rgb, 0.0, 0.0};
    return e;
}

/* Weights of a new path: one per channel. */
void rel_weights_init(const rel_colour_mode *mode, rel_weights *w);

/* Multiplies the weights of channel c by tint[c] * factor (tint NULL: by factor alone). */
void rel_weights_scale(const rel_colour_mode *mode, rel_weights *w, const double *tint,
                       double factor);

/* The largest weight (for Russian roulette). */
double rel_weights_max(const rel_colour_mode *mode, const rel_weights *w);

/* Crosses into a source frame seen with Doppler factor `doppler` (nu_receiver / nu_source):
 * `to` receives the channel wavelengths there and w_to the path's weights for radiance given
 * there (w_to may be w_from). */
void rel_colour_cross(const rel_colour_mode *mode, const rel_colour_frame *from,
                      const rel_weights *w_from, double doppler, rel_colour_frame *to,
                      rel_weights *w_to);

/* Adds factor * weights . radiance to the camera-frame channel radiance acc. */
void rel_colour_accumulate(const rel_colour_mode *mode, const rel_weights *w,
                           const double radiance[REL_MAX_CHANNELS], double factor,
                           double acc[REL_MAX_CHANNELS]);

/* The radiance a source emits, as the path sees it: crosses from the path's frame into the
 * source's (Doppler factor `doppler`), evaluates the emitter there and adds factor times it. */
void rel_colour_add_seen(const rel_colour_mode *mode, const rel_colour_frame *cf,
                         const rel_weights *w, double doppler, const rel_emitter_colour *e,
                         double factor, double acc[REL_MAX_CHANNELS]);

/* The film colour (scene-linear Rec.709) of the camera-frame channel radiance. */
void rel_colour_to_rgb(const rel_colour_mode *mode, const rel_colour_frame *camera,
                       const double radiance[REL_MAX_CHANNELS], float rgb[3]);

#endif
