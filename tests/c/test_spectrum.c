/* The spectral module against textbook values and independent integrations. */
#include "test.h"
#include "physics/spectrum.h"

#include <stdint.h>

/* The XYZ of spectrum f (times the colour-matching functions) by the trapezoidal rule on 0.25 nm,
 * independent of the engine's own quadrature. */
typedef double (*spectrum_fn)(const void *user, double lambda);

static void integrate_xyz(spectrum_fn f, const void *user, double xyz[3])
{
    const double step = 0.25;
    const int n = (int)((REL_VISIBLE_MAX_NM - REL_VISIBLE_MIN_NM) / step);
    xyz[0] = xyz[1] = xyz[2] = 0.0;
    for (int i = 0; i <= n; i++) {
        double lambda = REL_VISIBLE_MIN_NM + i * step, c[3];
        double w = (i == 0 || i == n ? 0.5 : 1.0) * step * f(user, lambda);
        rel_cie_xyz(lambda, c);
        for (int k = 0; k < 3; k++)
            xyz[k] += w * c[k];
    }
}

static double lit_reflectance(const void *user, double lambda)
{
    return rel_rgb_spectrum(user, lambda) * rel_white_illuminant(lambda);
}

static double white(const void *user, double lambda)
{
    (void)user;
    return rel_white_illuminant(lambda);
}

static double unit_random(uint64_t *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(*s >> 11) * (1.0 / 9007199254740992.0);
}

REL_TEST(spectrum, white_is_d65)
{
    double xyz[3], rgb[3];
    integrate_xyz(white, NULL, xyz);
    double sum = xyz[0] + xyz[1] + xyz[2];
    CHECK_NEAR(xyz[1], 1.0, 1e-5);
    CHECK_NEAR(xyz[0] / sum, 0.3127, 1e-5);
    CHECK_NEAR(xyz[1] / sum, 0.3290, 1e-5);
    rel_xyz_to_rgb(xyz, rgb);
    for (int c = 0; c < 3; c++)
        CHECK_NEAR(rgb[c], 1.0, 1e-4);
    /* Defined well outside the visible range, finite and positive from 100 nm to 20 um. */
    for (double lambda = 100.0; lambda <= 20000.0; lambda *= 1.01)
        CHECK(rel_white_illuminant(lambda) > 0.0 && isfinite(rel_white_illuminant(lambda)));
}

REL_TEST(spectrum, uplift_round_trip)
{
    uint64_t s = 7;
    double worst = 0.0;
    for (int i = 0; i < 300; i++) {
        float rgb[3];
        for (int c = 0; c < 3; c++)
            rgb[c] = (float)unit_random(&s);
        if (i < 8) /* the cube's corners: black, white and the primaries */
            for (int c = 0; c < 3; c++)
                rgb[c] = (float)((i >> c) & 1);
        double xyz[3], back[3];
        integrate_xyz(lit_reflectance, rgb, xyz);
        rel_xyz_to_rgb(xyz, back);
        for (int c = 0; c < 3; c++)
            worst = fmax(worst, fabs(back[c] - rgb[c]));
        /* Bounded and smooth reflectances, everywhere. */
        for (double lambda = 100.0; lambda <= 20000.0; lambda *= 1.05) {
            double r = rel_rgb_spectrum(rgb, lambda);
            CHECK(r >= 0.0 && r <= 1.0 + 1e-6);
        }
    }
    fprintf(stderr, "uplift round trip: worst channel error %.2e\n", worst);
    CHECK_NEAR(worst, 0.0, 1e-6);
    /* Grey is flat. */
    const float grey[3] = {0.5f, 0.5f, 0.5f};
    for (double lambda = 300.0; lambda <= 900.0; lambda += 7.0)
        CHECK_NEAR(rel_rgb_spectrum(grey, lambda), 0.5, 1e-6);
}

REL_TEST(spectrum, planck_textbook)
{
    /* Wien's displacement law: the peak at b / T, b = 2.897771955e6 nm K. */
    const double temps[] = {1000.0, 3000.0, 5772.0, 10000.0};
    for (int i = 0; i < 4; i++) {
        double t = temps[i], best = 0.0, at = 0.0;
        for (double lambda = 100.0; lambda < 5000.0; lambda += 0.01) {
            double b = rel_planck(lambda, t);
            if (b > best) {
                best = b;
                at = lambda;
            }
        }
        CHECK_REL(at, 2.897771955e6 / t, 2e-5 * t / 1000.0 + 1e-5);
        /* Stefan-Boltzmann: pi times the integral of B over wavelength is sigma T^4. Integrated
         * in log-wavelength from 10 nm to 1 mm. */
        double sum = 0.0, lo = log(10.0), hi = log(1e6);
        const int n = 200000;
        for (int k = 0; k <= n; k++) {
            double l = exp(lo + (hi - lo) * k / n), w = (k == 0 || k == n) ? 0.5 : 1.0;
            sum += w * rel_planck(l, t) * l;
        }
        sum *= (hi - lo) / n;
        CHECK_REL(3.14159265358979323846 * sum, 5.670374419e-8 * t * t * t * t, 1e-4);
    }
    /* Finite and zero, not NaN, far in the tails and for tiny or huge arguments. */
    CHECK(rel_planck(1e-6, 300.0) == 0.0);
    CHECK(isfinite(rel_planck(1e12, 300.0)) && rel_planck(1e12, 300.0) > 0.0);
    CHECK(rel_planck(500.0, 0.0) == 0.0);
}

REL_TEST(spectrum, planck_doppler_invariance)
{
    /* Under lambda -> lambda / D and L -> D^5 L a Planck spectrum at T becomes one at D T:
     * D^5 B(lambda D, T) = B(lambda, D T). */
    const double dops[] = {1e-3, 0.1, 0.5, 1.0, 3.0, 10.0, 1e3};
    double worst = 0.0;
    for (int i = 0; i < 7; i++)
        for (double lambda = 100.0; lambda <= 20000.0; lambda *= 1.1) {
            double d = dops[i], t = 4000.0;
            double lhs = pow(d, 5.0) * rel_planck(lambda * d, t), rhs = rel_planck(lambda, d * t);
            if (rhs > 1e-300)
                worst = fmax(worst, fabs(lhs / rhs - 1.0));
        }
    CHECK_NEAR(worst, 0.0, 1e-12);
}

REL_TEST(spectrum, cmf_fit)
{
    /* CIE 1931 2-degree observer, tabulated values; the analytic fit is good to a few percent
     * of the peak. */
    const struct {
        double lambda, x, y, z;
    } cie[] = {{450.0, 0.3362, 0.0380, 1.7721}, {500.0, 0.0049, 0.3230, 0.2720},
               {555.0, 0.5121, 1.0000, 0.0057}, {600.0, 1.0622, 0.6310, 0.0008},
               {650.0, 0.2835, 0.1070, 0.0000}};
    for (int i = 0; i < 5; i++) {
        double xyz[3];
        rel_cie_xyz(cie[i].lambda, xyz);
        CHECK_NEAR(xyz[0], cie[i].x, 0.03);
        CHECK_NEAR(xyz[1], cie[i].y, 0.03);
        CHECK_NEAR(xyz[2], cie[i].z, 0.05);
    }
}

REL_TEST(spectrum, wavelength_sampling)
{
    /* The density integrates to 1, and sampling inverts its cumulative distribution. */
    double total = 0.0, step = 0.01;
    for (double l = REL_VISIBLE_MIN_NM; l < REL_VISIBLE_MAX_NM; l += step)
        total += rel_wavelength_pdf(l + 0.5 * step) * step;
    CHECK_NEAR(total, 1.0, 1e-6);
    for (double u = 0.05; u < 1.0; u += 0.1) {
        double lambda = rel_sample_wavelength(u), cdf = 0.0;
        for (double l = REL_VISIBLE_MIN_NM; l < lambda; l += step)
            cdf += rel_wavelength_pdf(fmin(l + 0.5 * step, lambda)) * fmin(step, lambda - l);
        CHECK_NEAR(cdf, u, 1e-5);
    }
    CHECK(rel_sample_wavelength(0.0) >= REL_VISIBLE_MIN_NM);
    CHECK(rel_sample_wavelength(0.999999999) <= REL_VISIBLE_MAX_NM);
}

REL_TEST(spectrum, blackbody_colour)
{
    /* Luminance 1, as Blender normalises the Blackbody node, and near white close to D65's
     * correlated colour temperature. */
    const double temps[] = {2000.0, 4000.0, 6504.0, 12000.0};
    for (int i = 0; i < 4; i++) {
        float rgb[3];
        rel_blackbody_rgb(temps[i], rgb);
        CHECK_NEAR(0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2], 1.0, 2e-3);
        double k = rel_blackbody_normalization(temps[i]);
        CHECK(k > 0.0 && isfinite(k));
    }
    float d65[3];
    rel_blackbody_rgb(6504.0, d65);
    for (int c = 0; c < 3; c++)
        CHECK_NEAR(d65[c], 1.0, 0.06);
    float warm[3];
    rel_blackbody_rgb(2000.0, warm);
    CHECK(warm[0] > warm[1] && warm[1] > warm[2]);
}

REL_TEST(spectrum, hue_shift)
{
    double m[3][3];
    rel_hue_shift_matrix(1.0, 1.0, m);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            CHECK_NEAR(m[r][c], r == c ? 1.0 : 0.0, 1e-9);
    /* Approaching (D > 1) shortens wavelengths: green turns towards blue, red towards yellow. */
    rel_hue_shift_matrix(1.1, 1.0, m);
    CHECK(m[2][1] > 0.1 && m[0][1] < 1e-9);
    CHECK(m[1][0] > 0.1);
    /* Receding: green towards yellow-red, blue towards green; red stays red (clamped). */
    rel_hue_shift_matrix(1.0 / 1.1, 1.0, m);
    CHECK(m[0][1] > 0.1 && m[2][1] < 1e-9);
    CHECK(m[1][2] > 0.1);
    CHECK_NEAR(m[0][0], 1.0, 1e-12);
    CHECK_NEAR(m[1][0], 0.0, 1e-12);
    /* Strength 0 is no shift at all. */
    rel_hue_shift_matrix(3.0, 0.0, m);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            CHECK_NEAR(m[r][c], r == c ? 1.0 : 0.0, 1e-9);
    /* The hue table inverts. */
    for (double h = 10.0; h < 250.0; h += 20.0)
        CHECK_NEAR(rel_wavelength_to_hue(rel_hue_to_wavelength(h)), h, 1e-9);
}
