/* Spectra for Doppler-shifted colour: the CIE 1931 observer, Planck's law, the lift of RGB
 * colours to spectra, wavelength sampling, and the seed's hue-shift approximation. Pure
 * functions; wavelengths in nanometres.
 *
 * Colorimetry: a spectrum's colour is its CIE XYZ (integrals over wavelength in nm of the
 * colour-matching functions times the spectrum), in units where the white illuminant has Y = 1,
 * converted to scene-linear Rec.709 (Blender's working space, D65 white). */
#ifndef REL_PHYSICS_SPECTRUM_H
#define REL_PHYSICS_SPECTRUM_H

/* Where the colour-matching functions are sampled: outside, they are negligible. */
#define REL_VISIBLE_MIN_NM 360.0
#define REL_VISIBLE_MAX_NM 830.0

/* The CIE 1931 2-degree colour-matching functions at lambda (the multi-lobe Gaussian fit of
 * Wyman, Sloan and Shirley 2013; within about 1% of the tabulated observer). */
void rel_cie_xyz(double lambda, double xyz[3]);

/* Planck's spectral radiance B_lambda(T) in W sr^-1 m^-2 nm^-1; 0 for T <= 0. Finite for every
 * positive lambda and T: no overflow deep in the Wien tail. */
double rel_planck(double lambda, double kelvin);

/* Scene-linear Rec.709 from CIE XYZ. */
void rel_xyz_to_rgb(const double xyz[3], double rgb[3]);

/* The three reflectance spectra RGB colours are lifted to (tools/spectral_basis.py): each in
 * [0, 1], summing to 1, smooth, and each of Rec.709 colour e_i under the white illuminant.
 * Constant beyond the visible range. */
void rel_rgb_basis(double lambda, double basis[3]);

/* The spectrum of an RGB colour at lambda: r B_r + g B_g + b B_b (clamped at 0), a reflectance
 * in [0, 1] for a colour in [0, 1]^3, of exactly that colour under the white illuminant. */
double rel_rgb_spectrum(const float rgb[3], double lambda);

/* The white illuminant: RGB (1, 1, 1) as emitted light, a Planck spectrum near 6540 K with a
 * slight green lift that puts it exactly on the D65 white point, normalised to Y = 1. Defined at
 * every wavelength (a blackbody's tails beyond the visible range). */
double rel_white_illuminant(double lambda);

/* The factor that gives a Planck spectrum at T luminance Y = 1, as Blender normalises the
 * colour of its Blackbody node. */
double rel_blackbody_normalization(double kelvin);

/* The Rec.709 colour of a blackbody at T with luminance Y = 1 (negative channels clamped to 0,
 * as Blender's Blackbody node does); below 800 K, 800 K's (a pure red). */
void rel_blackbody_rgb(double kelvin, float rgb[3]);

/* Maps u in [0, 1) to a wavelength in the visible range with density rel_wavelength_pdf,
 * concentrated where the eye is sensitive (Radziszewski et al. 2009). */
double rel_sample_wavelength(double u);
double rel_wavelength_pdf(double lambda);

/* Tables of the functions the renderer evaluates for every sample: the colour-matching functions
 * and the white illuminant, linear between 0.5 nm nodes (measured: the illuminant within 1.5e-5
 * relative, the matching functions within 3e-4 of peaks of 1 to 1.8), and the inverse
 * distribution of wavelength sampling. */
enum {
    REL_CMF_NODES = 941,     /* 360..830 nm */
    REL_WHITE_NODES = 3601,  /* 200..2000 nm; the closed form outside */
    REL_SAMPLE_NODES = 1024  /* intervals of the inverse distribution */
};
typedef struct rel_spectral_tables {
    double cmf[REL_CMF_NODES][3];
    double white[REL_WHITE_NODES];
    double sample_lambda[REL_SAMPLE_NODES + 1]; /* the wavelength at u = i / REL_SAMPLE_NODES */
} rel_spectral_tables;

void rel_spectral_tables_init(rel_spectral_tables *t);

/* A wavelength for u in [0, 1): rel_sample_wavelength's distribution, linear within each of the
 * table's intervals. *pdf receives the exact density of this sampling at the result. */
double rel_tables_sample(const rel_spectral_tables *t, double u, double *pdf);

/* rel_cie_xyz and rel_white_illuminant from the tables. */
void rel_tables_cmf(const rel_spectral_tables *t, double lambda, double xyz[3]);
double rel_tables_white(const rel_spectral_tables *t, double lambda);

/* The seed's Doppler approximation as a linear map of RGB radiance: each channel alone is a
 * colour of hue 0, 120 or 240 degrees, taken to a wavelength by the hue-wavelength table, shifted
 * to lambda / doppler, moved only `strength` of the way there, clamped to the table's range and
 * taken back to a fully saturated hue of the channel's value. Column c of m is the received
 * colour of unit source channel c. */
void rel_hue_shift_matrix(double doppler, double strength, double m[3][3]);

/* The hue-wavelength table of the seed's method, derived from the colour-matching functions: the
 * HSV hue (degrees) of monochromatic light at lambda, and its inverse. Monotonic on
 * [rel_hue_min_nm(), rel_hue_max_nm()], clamped outside. */
double rel_wavelength_to_hue(double lambda);
double rel_hue_to_wavelength(double hue);
double rel_hue_min_nm(void);
double rel_hue_max_nm(void);

#endif
