/* Spectra: the observer, Planck's law, RGB lifting, wavelength sampling, the seed's hue shift. */
#include "spectrum.h"

#include <math.h>

#include "spectral_basis.inc"

/* Planck's constant, the speed of light and Boltzmann's constant (SI, exact since 2019). */
#define PLANCK_H 6.62607015e-34
#define LIGHT_C 299792458.0
#define BOLTZMANN_K 1.380649e-23

/* Wavelength sampling: density proportional to sech^2(a (lambda - centre)). */
#define SAMPLE_A 0.0072
#define SAMPLE_CENTRE 538.0

static double lobe(double lambda, double mu, double below, double above)
{
    double t = (lambda - mu) / (lambda < mu ? below : above);
    return exp(-0.5 * t * t);
}

void rel_cie_xyz(double lambda, double xyz[3])
{
    xyz[0] = 1.056 * lobe(lambda, 599.8, 37.9, 31.0) + 0.362 * lobe(lambda, 442.0, 16.0, 26.7) -
             0.065 * lobe(lambda, 501.1, 20.4, 26.2);
    xyz[1] = 0.821 * lobe(lambda, 568.8, 46.9, 40.5) + 0.286 * lobe(lambda, 530.9, 16.3, 31.1);
    xyz[2] = 1.217 * lobe(lambda, 437.0, 11.8, 36.0) + 0.681 * lobe(lambda, 459.0, 26.0, 13.8);
}

double rel_planck(double lambda, double kelvin)
{
    if (!(kelvin > 0.0) || !(lambda > 0.0))
        return 0.0;
    double m = lambda * 1e-9;
    double x = PLANCK_H * LIGHT_C / (m * BOLTZMANN_K * kelvin);
    if (x > 700.0)
        return 0.0; /* below the smallest double: the Wien tail has vanished */
    /* Per metre of wavelength, written as (2hc^2 / m^5) / expm1(x) with m^5 formed in two steps
     * so that neither very short nor very long wavelengths overflow. */
    double m2 = m * m;
    double b = 2.0 * PLANCK_H * LIGHT_C * LIGHT_C / (m2 * m2 * m) / expm1(x);
    return b * 1e-9;
}

void rel_xyz_to_rgb(const double xyz[3], double rgb[3])
{
    for (int i = 0; i < 3; i++)
        rgb[i] = rel_xyz_to_rec709[i][0] * xyz[0] + rel_xyz_to_rec709[i][1] * xyz[1] +
                 rel_xyz_to_rec709[i][2] * xyz[2];
}

void rel_rgb_basis(double lambda, double basis[3])
{
    double pos = (lambda - REL_VISIBLE_MIN_NM) / 5.0;
    if (!(pos > 0.0))
        pos = 0.0; /* also catches NaN */
    if (pos > REL_BASIS_NODES - 1)
        pos = REL_BASIS_NODES - 1;
    int i = (int)pos;
    if (i > REL_BASIS_NODES - 2)
        i = REL_BASIS_NODES - 2;
    double t = pos - i;
    for (int c = 0; c < 3; c++)
        basis[c] = (1.0 - t) * rel_basis_table[i][c] + t * rel_basis_table[i + 1][c];
}

double rel_rgb_spectrum(const float rgb[3], double lambda)
{
    double b[3];
    rel_rgb_basis(lambda, b);
    double s = rgb[0] * b[0] + rgb[1] * b[1] + rgb[2] * b[2];
    return s > 0.0 ? s : 0.0;
}

double rel_white_illuminant(double lambda)
{
    double t = (lambda - 540.0) / 45.0;
    return REL_WHITE_NORM * rel_planck(lambda, REL_WHITE_KELVIN) *
           (1.0 + REL_WHITE_BUMP * exp(-0.5 * t * t));
}

/* The XYZ of a Planck spectrum, by the trapezoidal rule on 0.5 nm steps over the visible range
 * (the integrand is smooth: the error is far below 1e-6). */
static void planck_xyz(double kelvin, double xyz[3])
{
    const double step = 0.5;
    const int n = (int)((REL_VISIBLE_MAX_NM - REL_VISIBLE_MIN_NM) / step);
    xyz[0] = xyz[1] = xyz[2] = 0.0;
    for (int i = 0; i <= n; i++) {
        double lambda = REL_VISIBLE_MIN_NM + i * step, w = (i == 0 || i == n) ? 0.5 : 1.0;
        double c[3], b = rel_planck(lambda, kelvin) * w * step;
        rel_cie_xyz(lambda, c);
        for (int k = 0; k < 3; k++)
            xyz[k] += c[k] * b;
    }
}

double rel_blackbody_normalization(double kelvin)
{
    double xyz[3];
    planck_xyz(kelvin, xyz);
    return xyz[1] > 0.0 ? 1.0 / xyz[1] : 0.0;
}

void rel_blackbody_rgb(double kelvin, float rgb[3])
{
    double xyz[3], out[3];
    /* Colder, the visible glow is the far red end of the spectrum, which the matching
     * functions' fit does not resolve (at 100 K it came out green): 800 K's colour, pure red
     * in Rec.709 as Blender's below 965 K. */
    planck_xyz(kelvin > 800.0 ? kelvin : 800.0, xyz);
    double y = xyz[1];
    for (int k = 0; k < 3; k++)
        xyz[k] = y > 0.0 ? xyz[k] / y : 0.0;
    rel_xyz_to_rgb(xyz, out);
    for (int k = 0; k < 3; k++)
        rgb[k] = out[k] > 0.0 ? (float)out[k] : 0.0f;
}

static double tanh_at(double lambda)
{
    return tanh(SAMPLE_A * (lambda - SAMPLE_CENTRE));
}

double rel_sample_wavelength(double u)
{
    double lo = tanh_at(REL_VISIBLE_MIN_NM), hi = tanh_at(REL_VISIBLE_MAX_NM);
    double lambda = SAMPLE_CENTRE + atanh(lo + u * (hi - lo)) / SAMPLE_A;
    /* Rounding can put the ends a hair outside. */
    return lambda < REL_VISIBLE_MIN_NM ? REL_VISIBLE_MIN_NM
                                       : (lambda > REL_VISIBLE_MAX_NM ? REL_VISIBLE_MAX_NM : lambda);
}

double rel_wavelength_pdf(double lambda)
{
    if (!(lambda >= REL_VISIBLE_MIN_NM && lambda <= REL_VISIBLE_MAX_NM))
        return 0.0;
    double lo = tanh_at(REL_VISIBLE_MIN_NM), hi = tanh_at(REL_VISIBLE_MAX_NM);
    double c = cosh(SAMPLE_A * (lambda - SAMPLE_CENTRE));
    return SAMPLE_A / ((hi - lo) * c * c);
}

void rel_spectral_tables_init(rel_spectral_tables *t)
{
    for (int i = 0; i < REL_CMF_NODES; i++)
        rel_cie_xyz(REL_VISIBLE_MIN_NM + 0.5 * i, t->cmf[i]);
    for (int i = 0; i < REL_WHITE_NODES; i++)
        t->white[i] = rel_white_illuminant(200.0 + 0.5 * i);
    for (int i = 0; i <= REL_SAMPLE_NODES; i++)
        t->sample_lambda[i] = rel_sample_wavelength((double)i / REL_SAMPLE_NODES);
    t->sample_lambda[0] = REL_VISIBLE_MIN_NM;
    t->sample_lambda[REL_SAMPLE_NODES] = REL_VISIBLE_MAX_NM;
}

double rel_tables_sample(const rel_spectral_tables *t, double u, double *pdf)
{
    double pos = u * REL_SAMPLE_NODES;
    int i = (int)pos;
    i = i < 0 ? 0 : (i >= REL_SAMPLE_NODES ? REL_SAMPLE_NODES - 1 : i);
    double lo = t->sample_lambda[i], width = t->sample_lambda[i + 1] - lo;
    *pdf = 1.0 / (REL_SAMPLE_NODES * width);
    return lo + (pos - i) * width;
}

void rel_tables_cmf(const rel_spectral_tables *t, double lambda, double xyz[3])
{
    double pos = (lambda - REL_VISIBLE_MIN_NM) * 2.0;
    if (!(pos >= 0.0 && pos <= REL_CMF_NODES - 1)) {
        rel_cie_xyz(lambda, xyz);
        return;
    }
    int i = (int)pos;
    i = i > REL_CMF_NODES - 2 ? REL_CMF_NODES - 2 : i;
    double f = pos - i;
    for (int k = 0; k < 3; k++)
        xyz[k] = (1.0 - f) * t->cmf[i][k] + f * t->cmf[i + 1][k];
}

double rel_tables_white(const rel_spectral_tables *t, double lambda)
{
    double pos = (lambda - 200.0) * 2.0;
    if (!(pos >= 0.0 && pos <= REL_WHITE_NODES - 1))
        return rel_white_illuminant(lambda);
    int i = (int)pos;
    i = i > REL_WHITE_NODES - 2 ? REL_WHITE_NODES - 2 : i;
    double f = pos - i;
    return (1.0 - f) * t->white[i] + f * t->white[i + 1];
}

double rel_hue_min_nm(void)
{
    return REL_HUE_LO_NM;
}

double rel_hue_max_nm(void)
{
    return REL_HUE_LO_NM + (REL_HUE_NODES - 1) * REL_HUE_STEP_NM;
}

double rel_wavelength_to_hue(double lambda)
{
    double pos = (lambda - REL_HUE_LO_NM) / REL_HUE_STEP_NM;
    if (!(pos > 0.0))
        return rel_hue_table[0];
    if (pos >= REL_HUE_NODES - 1)
        return rel_hue_table[REL_HUE_NODES - 1];
    int i = (int)pos;
    double t = pos - i;
    return (1.0 - t) * rel_hue_table[i] + t * rel_hue_table[i + 1];
}

double rel_hue_to_wavelength(double hue)
{
    /* The table falls from blue-violet to red. */
    if (!(hue < rel_hue_table[0]))
        return rel_hue_min_nm();
    if (!(hue > rel_hue_table[REL_HUE_NODES - 1]))
        return rel_hue_max_nm();
    int i = 0;
    while (rel_hue_table[i + 1] > hue)
        i++;
    double t = (rel_hue_table[i] - hue) / (rel_hue_table[i] - rel_hue_table[i + 1]);
    return REL_HUE_LO_NM + (i + t) * REL_HUE_STEP_NM;
}

/* The fully saturated colour of value 1 at a hue (degrees), by the HSV formulas. */
static void hue_rgb(double hue, double rgb[3])
{
    double h = fmod(hue, 360.0) / 60.0;
    if (h < 0.0)
        h += 6.0;
    double x = 1.0 - fabs(fmod(h, 2.0) - 1.0);
    int sector = (int)h;
    static const int idx[6][3] = {{0, 1, 2}, {1, 0, 2}, {2, 0, 1}, {2, 1, 0}, {1, 2, 0}, {0, 2, 1}};
    /* idx[s] gives, for each channel, 0: full, 1: x, 2: zero. */
    const double v[3] = {1.0, x, 0.0};
    if (sector > 5)
        sector = 5;
    for (int c = 0; c < 3; c++)
        rgb[c] = v[idx[sector][c]];
}

void rel_hue_shift_matrix(double doppler, double strength, double m[3][3])
{
    static const double channel_hue[3] = {0.0, 120.0, 240.0};
    for (int c = 0; c < 3; c++) {
        double lambda0 = rel_hue_to_wavelength(channel_hue[c]);
        double lambda = lambda0 / doppler;
        double shifted = lambda0 + strength * (lambda - lambda0);
        /* The hue moves by what the table says the shift moves it; written as a difference so
         * that no shift is exactly the identity even for red, whose hue lies just past the
         * table's end. */
        double col[3];
        hue_rgb(channel_hue[c] + rel_wavelength_to_hue(shifted) - rel_wavelength_to_hue(lambda0),
                col);
        for (int r = 0; r < 3; r++)
            m[r][c] = col[r];
    }
}
