/* Pixel reconstruction filters, importance-sampled separably in x and y as Cycles does. */
#ifndef REL_RENDER_FILTER_H
#define REL_RENDER_FILTER_H

#include "relativistic.h"

#define REL_FILTER_TABLE_SIZE 1024

typedef struct rel_filter_table {
    double width;                              /* support in pixels */
    double inverse_cdf[REL_FILTER_TABLE_SIZE + 1]; /* offset in [-width/2, width/2] at xi = i/N */
} rel_filter_table;

/* Tabulates the inverse cumulative distribution of the filter. `width` has Cycles' meaning: the
 * box spans width pixels, the Blackman-Harris window 2 * width (as in Cycles). */
void rel_filter_table_init(rel_filter_table *t, rel_pixel_filter type, double width);

/* Maps xi in [0, 1) to a pixel offset distributed as the filter. */
double rel_filter_sample(const rel_filter_table *t, double xi);

#endif
