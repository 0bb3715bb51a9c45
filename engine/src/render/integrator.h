/* Integrators: what one camera sample returns. */
#ifndef REL_RENDER_INTEGRATOR_H
#define REL_RENDER_INTEGRATOR_H

#include "camera.h"
#include "trace.h"

/* Everything an integrator reads; shared read-only by all worker threads. */
typedef struct rel_integrator_ctx {
    const struct rel_scene_s *scene;
    const rel_render_desc *desc;
    rel_camera camera;
    rel_tracer tracer;
} rel_integrator_ctx;

/* Per-sample auxiliary values written to the passes. */
typedef struct rel_sample_passes {
    float depth;
    float normal[3];
    float doppler;
    float emission_time;
} rel_sample_passes;

/* The albedo integrator: traces the camera ray through raster position (px, py) and returns the
 * first hit's base colour with alpha 1, or the background. passes may be NULL. */
void rel_albedo_sample(const rel_integrator_ctx *ic, double px, double py, float rgba[4],
                       rel_sample_passes *passes, uint64_t *traversals);

#endif
