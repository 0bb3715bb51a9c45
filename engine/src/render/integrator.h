/* The integrators' interface: what one camera sample returns, and what every integrator reads.
 * The render job (render.c) calls them through it; they live in integrator/. */
#ifndef REL_RENDER_INTEGRATOR_H
#define REL_RENDER_INTEGRATOR_H

#include "camera.h"
#include "../physics/colour.h"
#include "../light/emitters.h"
#include "../light/environment.h"
#include "sampler.h"
#include "../accel/trace.h"

/* Everything an integrator reads; shared read-only by all worker threads. */
typedef struct rel_integrator_ctx {
    const struct rel_scene_s *scene;
    const rel_render_desc *desc;
    rel_camera camera;
    rel_view view;              /* the camera as node programs see it */
    rel_tracer tracer;          /* rays from the camera's frame */
    rel_tracer *group_tracers;  /* path tracing: rays from each group's rest frame */
    rel_lights lights;          /* path tracing with light sampling: the emitters */
    rel_environment env;        /* path tracing with light sampling: the World */
    rel_colour_mode colour;     /* how colour crosses frames */
    rel_spacetime culling;      /* the groups' worldtubes, when culling is worth it */
} rel_integrator_ctx;

/* Per-sample auxiliary values written to the passes. */
typedef struct rel_sample_passes {
    float depth;
    float normal[3];
    float doppler;
    float emission_time;
} rel_sample_passes;

/* One camera sample through raster position (px, py): colour and alpha, and the first hit's
 * passes when passes is not NULL. rng supplies the sample's random numbers. */
typedef void (*rel_sample_fn)(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                              float rgba[4], rel_sample_passes *passes, uint64_t *traversals);

/* The albedo integrator: the first hit's base colour with alpha 1, or the background. */
void rel_albedo_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                       float rgba[4], rel_sample_passes *passes, uint64_t *traversals);

/* The relativistic path tracer: Lambertian surfaces and emitters, each bounce in the rest frame
 * of the surface it leaves. */
void rel_path_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                     float rgba[4], rel_sample_passes *passes, uint64_t *traversals);

/* The camera's backward light cone through (px, py), as a ray of the camera's frame. */
rel_ray rel_camera_backward_ray(const rel_integrator_ctx *ic, double px, double py,
                                rel_rng *rng, rel_camera_ray *cr);

/* The ray parameter from which a ray goes on beyond a surface it passes through (a light, a
 * transparent surface): far enough past the hit that single-precision intersection cannot find
 * the same triangle again (which counted a light's emission twice, or a tint twice, for a
 * share of rays), a hundred thousandth of the distance and of the group's size. */
double rel_beyond(const rel_integrator_ctx *ic, const rel_hit *hit);

/* Traces a camera ray (or one that went on straight through transparent surfaces, with the
 * tracer of the frame it is in), passing through meshes invisible to the camera. */
int rel_trace_camera(const rel_integrator_ctx *ic, const rel_tracer *tracer, rel_ray *ray,
                     rel_hit *hit, double *lab_stretch, uint64_t *traversals);

/* For a camera ray that sees nothing (a panorama's position outside its image), writes the
 * sample (opaque black) and its passes and returns 1; else returns 0. */
int rel_camera_ray_sees_nothing(const rel_integrator_ctx *ic, const rel_camera_ray *cr,
                                float rgba[4], rel_sample_passes *passes);

/* Writes the passes of a camera ray's first hit, or of a miss when hit is NULL. */
void rel_write_passes(const rel_integrator_ctx *ic, const rel_camera_ray *cr, const rel_hit *hit,
                      double lab_stretch, rel_sample_passes *passes);

#endif
