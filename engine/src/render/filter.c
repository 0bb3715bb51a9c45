/* Pixel filters. The Blackman-Harris window is the four-term one with coefficients
 * 0.35875, 0.48829, 0.14128, 0.01168 over the filter width, the filter Cycles uses by default;
 * the Gaussian is Cycles' too, exp(-2 v^2) with v = 6 x / width over the width. */
#include "filter.h"

#include <math.h>

#include "../physics/vec3.h"

static double filter_weight(rel_pixel_filter type, double width, double x)
{
    if (type == REL_FILTER_BOX)
        return 1.0;
    if (type == REL_FILTER_GAUSSIAN) {
        double v = 6.0 * x / width;
        return exp(-2.0 * v * v);
    }
    double a = 2.0 * REL_PI * (x / width + 0.5);
    return 0.35875 - 0.48829 * cos(a) + 0.14128 * cos(2.0 * a) - 0.01168 * cos(3.0 * a);
}

void rel_filter_table_init(rel_filter_table *t, rel_pixel_filter type, double width)
{
    enum { FINE = 4096 };
    double cdf[FINE + 1];
    /* Cycles gives its Blackman-Harris window twice the nominal width of support (the window
     * falls to almost nothing in its outer quarters), so "1.5 px" spans offsets of -1.5..1.5 px.
     * Matching that is what makes our edges equal Cycles' edges; the box filter spans the
     * nominal width. */
    if (type == REL_FILTER_BLACKMAN_HARRIS)
        width *= 2.0;
    t->width = width;
    if (!(width > 0.0)) {
        for (int i = 0; i <= REL_FILTER_TABLE_SIZE; i++)
            t->inverse_cdf[i] = 0.0;
        return;
    }
    /* Integrate the weight on a fine grid (midpoint rule), then invert by a monotone search. */
    cdf[0] = 0.0;
    for (int i = 0; i < FINE; i++) {
        double x = -0.5 * width + width * ((double)i + 0.5) / FINE;
        double w = filter_weight(type, width, x);
        cdf[i + 1] = cdf[i] + (w > 0.0 ? w : 0.0);
    }
    int j = 0;
    for (int i = 0; i <= REL_FILTER_TABLE_SIZE; i++) {
        double target = cdf[FINE] * (double)i / REL_FILTER_TABLE_SIZE;
        while (j < FINE && cdf[j + 1] < target)
            j++;
        double seg = cdf[j + 1] - cdf[j];
        double f = seg > 0.0 ? (target - cdf[j]) / seg : 0.0;
        if (f > 1.0)
            f = 1.0;
        t->inverse_cdf[i] = -0.5 * width + width * ((double)j + f) / FINE;
    }
}

double rel_filter_sample(const rel_filter_table *t, double xi)
{
    double p = xi * REL_FILTER_TABLE_SIZE;
    int i = (int)p;
    if (i >= REL_FILTER_TABLE_SIZE)
        i = REL_FILTER_TABLE_SIZE - 1;
    if (i < 0)
        i = 0;
    double f = p - (double)i;
    return t->inverse_cdf[i] + f * (t->inverse_cdf[i + 1] - t->inverse_cdf[i]);
}
