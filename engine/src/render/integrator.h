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
#include "../shade/closure.h"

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

/* Per-sample data for a denoiser (Blender's Denoise node), as Cycles gathers its Denoising
 * Albedo and Denoising Normal: both are taken at the first surface along the path that is not
 * mostly specular-like, seen through the specular ones before it. */
typedef struct rel_sample_features {
    float albedo[3]; /* that surface's diffuse-like colour times the specular colours before
                        it, plus what emits seen on the way (as the image sees it) */
    float normal[3]; /* its closures' normals, weighted by their shares (not renormalised),
                        in the camera's axes: x right, y up, z along the view */
} rel_sample_features;

/* Gathering them along one path. */
typedef struct rel_feature_path {
    rel_sample_features *out;          /* NULL: nothing is gathered */
    int active;                        /* not yet written */
    float through[3];                  /* the specular colours passed so far */
    double seen[REL_MAX_CHANNELS];     /* camera-frame channel radiance of emitters and the
                                          background found while active */
} rel_feature_path;

void rel_features_begin(rel_feature_path *fp, rel_sample_features *out);

/* A direction of world axes in the features' camera axes. */
void rel_features_normal(const rel_integrator_ctx *ic, rel_vec3 n, float out[3]);

/* At a surface the path shades (closures ready, normals and layers applied), n its shading
 * normal and wi towards the viewer: writes the features there, or passes on through it when
 * three quarters or more of its closures' shares are specular-like. */
void rel_features_surface(const rel_integrator_ctx *ic, rel_feature_path *fp,
                          const rel_closure_list *list, rel_vec3 n, rel_vec3 wi);

/* At the path's end: what emits seen while gathering, added in RGB. */
void rel_features_end(const rel_integrator_ctx *ic, rel_feature_path *fp,
                      const rel_colour_frame *camera);

/* One camera sample through raster position (px, py): colour and alpha, the first hit's passes
 * when passes is not NULL, and the denoiser's features when features is not NULL. rng supplies
 * the sample's random numbers. */
typedef void (*rel_sample_fn)(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                              float rgba[4], rel_sample_passes *passes,
                              rel_sample_features *features, uint64_t *traversals);

/* The albedo integrator: the first hit's base colour with alpha 1, or the background. */
void rel_albedo_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                       float rgba[4], rel_sample_passes *passes, rel_sample_features *features,
                       uint64_t *traversals);

/* The relativistic path tracer: Lambertian surfaces and emitters, each bounce in the rest frame
 * of the surface it leaves. */
void rel_path_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                     float rgba[4], rel_sample_passes *passes, rel_sample_features *features,
                     uint64_t *traversals);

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

/* Writes the passes of a camera ray's first hit, or of a miss when hit is NULL.
 * surface_stretch: the hit ray's stretch from its group's frame into the point's own (1 unless
 * its mesh turns: rel_hit_surface_frame). */
void rel_write_passes(const rel_integrator_ctx *ic, const rel_camera_ray *cr, const rel_hit *hit,
                      double lab_stretch, double surface_stretch, rel_sample_passes *passes);

#endif
