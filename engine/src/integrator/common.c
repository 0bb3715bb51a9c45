/* What integrators share: camera rays as backward light cones, and the passes of first hits. */
#include "../render/integrator.h"
#include "../shade/surface.h"

#include <math.h>

double rel_beyond(const rel_integrator_ctx *ic, const rel_hit *hit)
{
    double size = ic->scene->accel->groups[hit->group].rest.radius;
    return hit->s + 1e-5 * (fabs(hit->s) + size) + 1e-9;
}

int rel_trace_camera(const rel_integrator_ctx *ic, const rel_tracer *tracer, rel_ray *ray,
                     rel_hit *hit, double *lab_stretch, uint64_t *traversals)
{
    /* Camera rays pass through meshes that are invisible to the camera (lights): trace on from
     * just beyond each such hit; a ray crosses each at most twice. */
    for (size_t pass = 0; pass <= 2 * (size_t)ic->scene->mesh_count; pass++) {
        if (!rel_trace(tracer, ray, hit, lab_stretch, traversals))
            return 0;
        if (!ic->scene->meshes[hit->mesh].camera_invisible)
            return 1;
        ray->s_min = rel_beyond(ic, hit);
    }
    return 0;
}

rel_ray rel_camera_backward_ray(const rel_integrator_ctx *ic, double px, double py,
                                rel_rng *rng, rel_camera_ray *cr)
{
    const rel_camera *cam = &ic->camera;
    /* A lens point and an instant of the exposure, drawn only where the camera has them (a
     * pinhole at one instant draws nothing: its images are as before). */
    double lens[2] = {0.0, 0.0}, dt = 0.0;
    if (rel_camera_needs_lens(cam)) {
        rel_rng_planned2(rng, REL_DIM_LENS, &lens[0], &lens[1]);
    }
    if (rel_camera_needs_time(cam))
        dt = rel_camera_shutter_time(cam, rel_rng_planned(rng, REL_DIM_SHUTTER));
    *cr = rel_camera_generate(cam, px, py, lens);
    rel_ray ray;
    ray.origin.x = cr->origin;
    /* In the classical snapshot time is Galilean: the camera's clock reads lab time. The
     * shutter's offsets are the camera's proper time, which is its frame's time. */
    ray.origin.t = (ic->tracer.classical ? cam->observation_time - cam->frame.origin.t : cam->tau) +
                   dt;
    ray.dir = cr->dir;
    ray.s_min = cr->s_min;
    ray.s_max = cr->s_max;
    ray.index = 0.0; /* (a camera inside a medium sees as if from vacuum) */
    return ray;
}

void rel_write_passes(const rel_integrator_ctx *ic, const rel_camera_ray *cr, const rel_hit *hit,
                      double lab_stretch, rel_sample_passes *passes)
{
    if (!hit) {
        passes->depth = 1e10f;
        passes->normal[0] = passes->normal[1] = passes->normal[2] = 0.0f;
        /* The background is at rest in the lab: a moving camera sees it shifted. */
        passes->doppler = (float)(1.0 / lab_stretch);
        passes->emission_time = 0.0f;
        return;
    }
    rel_vec3 ng, n;
    rel_hit_normals(&ic->scene->meshes[hit->mesh], hit, &ng, &n);
    passes->depth = (float)(hit->s * cr->depth_scale);
    passes->normal[0] = (float)n.x;
    passes->normal[1] = (float)n.y;
    passes->normal[2] = (float)n.z;
    passes->doppler = (float)(1.0 / hit->stretch);
    passes->emission_time = (float)hit->t_lab;
}

int rel_camera_ray_sees_nothing(const rel_integrator_ctx *ic, const rel_camera_ray *cr,
                                float rgba[4], rel_sample_passes *passes)
{
    if (cr->valid)
        return 0;
    /* Outside a fisheye's circle or a mirror ball: nothing is seen there; opaque black, as
     * Cycles leaves it (even on a transparent film). */
    if (passes)
        rel_write_passes(ic, cr, NULL, 1.0, passes);
    rgba[0] = rgba[1] = rgba[2] = 0.0f;
    rgba[3] = 1.0f;
    return 1;
}
