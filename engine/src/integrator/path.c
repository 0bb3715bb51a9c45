/* The relativistic path tracer (the seed's path integrator, recursive multiple-frame
 * intersection): each hit event becomes, in the rest frame of the surface hit, the origin of the
 * next backward ray, which is traced across all motion groups again. What a surface does is its
 * closures (shade/closure.h); what emits is the emitters and the background (light/). This file
 * holds the transport only: which rays to trace, how their weights combine, and how colour
 * crosses frames at every change of frame (the Doppler shift and the searchlight effect, as
 * the colour mode says; physics/colour.h). */
#include "../render/integrator.h"
#include "../light/background.h"
#include "../light/distant.h"
#include "../light/emitters.h"
#include "../shade/material.h"
#include "../shade/surface.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Russian roulette starts once a path has bounced this many times. With it from the second
 * bounce our noise equals Cycles'; from the fifth, the closed boxes of the equal-time bench
 * leave 23-39% less error for about a third more time per sample, and scenes where paths
 * escape (a sun, an HDRI sky, 500 lights over a floor) are not changed: few of their paths
 * last that long (docs/performance.md). */
enum { ROULETTE_AFTER = 5 };

static double power_heuristic(double a, double b)
{
    return a * a / (a * a + b * b);
}

/* Whether shading events of `group` sample the World. A World of one colour seen from a
 * surface at rest in the lab (or in the classical snapshot, where nothing is boosted) is left
 * to the closures' own sampling: nothing is better matched to a uniform radiance, and drawing
 * its directions uniformly over the sphere besides cost a shadow ray per shading event for no
 * less noise. Seen from a moving surface it is not uniform (aberrated forwards, and brighter
 * there with the searchlight effect), and the lab's uniform directions, mapped into the
 * surface's frame, crowd where it is bright. */
static int samples_world(const rel_integrator_ctx *ic, uint32_t group)
{
    if (!ic->env.enabled)
        return 0;
    if (ic->env.width > 0)
        return 1;
    return !ic->tracer.classical && !ic->scene->accel->groups[group].at_rest;
}

/* Light the path found by bouncing (an emitter, the World, a distant light), into the
 * camera-frame radiance L, and also into what the denoiser is shown while its features are
 * still gathered. */
static void add_found(const rel_colour_mode *mode, const rel_colour_frame *cf,
                      const rel_weights *beta, double doppler, const rel_emitter_colour *e,
                      double w, double L[REL_MAX_CHANNELS], rel_feature_path *fp)
{
    rel_colour_add_seen(mode, cf, beta, doppler, e, w, L);
    if (fp->active)
        rel_colour_add_seen(mode, cf, beta, doppler, e, w, fp->seen);
}

/* Radiance from the distant lights seen along an escaping ray, with its MIS weight. */
static void add_distant(const rel_integrator_ctx *ic, const rel_boost *lab_from_source,
                        rel_vec3 dir, double prev_bsdf_pdf, double chain_stretch,
                        const rel_colour_frame *cf, const rel_weights *wt,
                        double L[REL_MAX_CHANNELS], rel_feature_path *fp)
{
    const struct rel_scene_s *scene = ic->scene;
    for (uint32_t i = 0; i < scene->distant_count; i++) {
        const rel_distant_light *l = &scene->distant[i];
        double st;
        rel_vec3 dl = rel_distant_from_source(lab_from_source, l, dir, &st);
        if (!rel_distant_covers(l, dl))
            continue;
        double w = 1.0;
        if (ic->desc->light_sampling && !isinf(prev_bsdf_pdf))
            w = power_heuristic(prev_bsdf_pdf,
                                rel_distant_pdf(l, scene->distant_count, chain_stretch * st));
        rel_emitter_colour e = rel_emitter_rgb(l->radiance);
        add_found(&ic->colour, cf, wt, 1.0 / st, &e, w, L, fp);
    }
}

/* Follows a shadow ray of group `from`'s frame through transparent surfaces, as Cycles does:
 * each multiplies the light by its transparent tint, evaluated in its own rest frame; any other
 * surface blocks. Returns 1 when the ray reaches point y of emitter `target` (its
 * lit side), or, with target NULL, when it escapes (a distant light is seen). With a target,
 * s_end is where the ray would meet y (its parameter in this frame), or INFINITY: a ray that
 * meets nothing before just short of it has reached it, and the traversal stops there instead
 * of finding the emitter itself (for an emitter whose lit side the sampler has already made
 * sure of). trans receives the product of the tints per channel. */
static int shadow_through(const rel_integrator_ctx *ic, uint32_t from, rel_event origin,
                          rel_vec3 dir, const rel_path_kind *kind,
                          const rel_emitter *target, const rel_vec3 *y, double s_end,
                          const rel_colour_frame *cf, double trans[REL_MAX_CHANNELS],
                          uint64_t *traversals)
{
    const struct rel_scene_s *scene = ic->scene;
    const rel_colour_mode *mode = &ic->colour;
    for (uint32_t c = 0; c < mode->channels; c++)
        trans[c] = 1.0;
    /* (short of y by far more than single precision's rounding of the hit, 1e-7) */
    rel_ray ray = {.origin = origin, .dir = dir, .s_min = 0.0,
                   .s_max = isinf(s_end) ? INFINITY : s_end * (1.0 - 1e-5), .index = 0.0};
    double tol = target ? 1e-4 * (scene->accel->groups[target->group].rest.radius + 1.0) : 0.0;
    /* Lights cast no shadow: the ray does not meet them, unless it must find its target itself
     * (no end given). Where it meets one, crossing it uses up none of the 16 transparent
     * surfaces a shadow ray may pass (a ray crosses each light at most twice). */
    ray.lights_unseen = !(target && isinf(s_end));
    size_t lights_left = 2 * (size_t)scene->mesh_count;
    for (int pass = 0; pass < 16; pass++) {
        rel_hit sh;
        double unused;
        if (!rel_trace(&ic->group_tracers[from], &ray, &sh, &unused, traversals))
            return target == NULL || !isinf(s_end);
        /* A shadow ray, as Blender's Light Path node sees it (its length as traced). */
        float length = sh.kind.length;
        sh.kind = *kind;
        sh.kind.flags = REL_RAY_SHADOW;
        sh.kind.length = length;
        const rel_mesh *m = &scene->meshes[sh.mesh];
        if (target && sh.group == target->group && sh.mesh == target->mesh &&
            rel_v3_length(rel_v3_sub(sh.event_group.x, *y)) <= tol)
            return !m->one_sided_emission || rel_hit_front(m, &sh);
        if (m->camera_invisible && lights_left > 0) {
            lights_left--;
            pass--;
            ray.s_min = rel_beyond(ic, &sh);
            continue;
        }
        float kt[3];
        if (!rel_material_transparency(scene, m, &sh, kt))
            return 0;
        /* The tint at the channels' wavelengths in the transparent surface's frame (the
         * point's own, where the surface turns). */
        rel_surface_frame sf;
        rel_hit_surface_frame(scene, ic->tracer.classical, &sh, &sf);
        rel_colour_frame there = *cf;
        if (mode->spectral)
            for (uint32_t c = 0; c < mode->channels; c++)
                there.lambda[c] = cf->lambda[c] / (sh.stretch * sf.stretch);
        double tint[REL_MAX_CHANNELS];
        rel_colour_reflectance(mode, &there, kt, tint);
        for (uint32_t c = 0; c < mode->channels; c++)
            trans[c] *= tint[c];
        ray.s_min = rel_beyond(ic, &sh);
    }
    return 0;
}

/* The dielectrics a path is inside: closed meshes refracted into and not yet out of,
 * innermost last. */
enum { MAX_MEDIA = 8 };

typedef struct path_media {
    struct {
        uint32_t mesh, group;
        double ior;
    } m[MAX_MEDIA];
    uint32_t count;
} path_media;

/* A scatter bs by closure c at the hit on mesh m: where it refracts through a dielectric whose
 * mesh is closed, the path goes into that medium or out of it. */
static void cross_medium(path_media *pm, const rel_mesh *m, const rel_closure *c,
                         const rel_scatter *bs, const rel_hit *hit)
{
    if (!bs->transmits || bs->straight || !m->closed ||
        (c->kind != REL_BSDF_DIELECTRIC && c->kind != REL_BSDF_GGX_DIELECTRIC))
        return;
    if (c->enters) {
        if (pm->count < MAX_MEDIA) {
            pm->m[pm->count].mesh = hit->mesh;
            pm->m[pm->count].group = hit->group;
            pm->m[pm->count].ior = c->ior;
            pm->count++;
        }
        return;
    }
    for (uint32_t i = pm->count; i-- > 0;)
        if (pm->m[i].mesh == hit->mesh) {
            for (uint32_t j = i; j + 1 < pm->count; j++)
                pm->m[j] = pm->m[j + 1];
            pm->count--;
            return;
        }
}

/* The index of refraction that slows a ray traced in the rest frame of `group`: the innermost
 * medium's, when that medium is at rest in the frame (every mesh of a group shares its
 * velocity); 0 (vacuum) otherwise, or outside every medium. */
static double medium_index(const path_media *pm, uint32_t group)
{
    if (pm->count == 0 || pm->m[pm->count - 1].group != group)
        return 0.0;
    return pm->m[pm->count - 1].ior;
}

/* The event the next rays leave a hit from, in its group's coordinates: offset along the
 * geometric normal ng (towards the side they leave by; `through`: the other side) by a margin
 * far above single-precision rounding at the group's scale, so that they cannot hit their own
 * triangle again. */
static rel_event leaving_event(const struct rel_scene_s *scene, const rel_hit *hit, rel_vec3 ng,
                               int through)
{
    double eps = 1e-5 * scene->accel->groups[hit->group].rest.radius + 1e-9;
    rel_event e = {rel_v3_madd(hit->event_group.x, ng, through ? -eps : eps),
                   hit->event_group.t};
    return e;
}

enum { SEE_THROUGH_MAX = 16 };

/* The Emission Time pass through clear glass. Where the camera ray's first hit is clear (every
 * closure a smooth dielectric or transparent), the pass follows the light seen through it: the
 * refraction (the reflection past the critical angle), straight on through transparent
 * surfaces, slowed inside closed media as the paths are, up to the first surface that is not
 * clear, whose event's lab time it gives (0 where the light comes from the background). */
static void see_through_clear(const rel_integrator_ctx *ic, const rel_hit *first,
                              rel_sample_passes *passes, uint64_t *traversals)
{
    const struct rel_scene_s *scene = ic->scene;
    rel_hit hit = *first;
    path_media media;
    media.count = 0;
    for (int k = 0; k < SEE_THROUGH_MAX; k++) {
        const rel_mesh *m = &scene->meshes[hit.mesh];
        rel_closure_list list;
        rel_material_closures(scene, m, &hit, NULL, NULL, &list);
        const rel_closure *c = NULL;
        int clear = list.count > 0;
        for (uint32_t i = 0; i < list.count && clear; i++) {
            rel_bsdf_kind kind = list.c[i].kind;
            clear = kind == REL_BSDF_DIELECTRIC || kind == REL_BSDF_TRANSPARENT;
            if (clear && (!c || kind == REL_BSDF_DIELECTRIC))
                c = &list.c[i];
        }
        if (!clear) {
            passes->emission_time = (float)hit.t_lab;
            return;
        }
        rel_vec3 ng, ns;
        rel_hit_normals(m, &hit, &ng, &ns);
        /* (in the point's own frame where the surface turns, as the paths do) */
        rel_surface_frame sf;
        rel_hit_surface_frame(scene, ic->tracer.classical, &hit, &sf);
        rel_vec3 wi = rel_v3_scale(sf.dir, -1.0);
        /* Refraction unless it cannot be (the choice's number above every Fresnel share). */
        const double u[3] = {1.0 - 1e-12, 0.5, 1.0 - 1e-12};
        rel_scatter bs;
        if (!rel_bsdf_sample(c, 3, rel_surface_normal_in(&sf, ns), wi, u, &bs))
            return;
        double st_out;
        bs.wo = rel_surface_dir_out(&sf, bs.wo, &st_out);
        cross_medium(&media, m, c, &bs, &hit);
        rel_ray ray;
        ray.origin = leaving_event(scene, &hit, ng, bs.transmits);
        ray.dir = bs.wo;
        ray.s_min = 0.0;
        ray.s_max = INFINITY;
        ray.index = medium_index(&media, hit.group);
        ray.lights_unseen = 1; /* (traced as a camera ray: lights are invisible to it) */
        double lab_stretch;
        if (!rel_trace_camera(ic, &ic->group_tracers[hit.group], &ray, &hit, &lab_stretch,
                              traversals)) {
            passes->emission_time = 0.0f;
            return;
        }
    }
}

/* What a shading event needs for light sampling. The closures, normals and directions are the
 * surface point's own frame's (its group's, unless its mesh turns); rays are traced in the
 * group's. */
typedef struct shading_point {
    const rel_closure_list *closures;
    rel_vec3 ng, ns, wi;    /* normals and the direction back along the path */
    rel_event origin;       /* where the next rays leave, in the group's coordinates */
    uint32_t group;
    rel_path_kind kind;     /* the kind of the ray that found it */
    const rel_surface_frame *local; /* the point's frame */
    const rel_colour_frame *traced; /* the channels' wavelengths in the group's frame */
} shading_point;

/* The kind of light sampling's look from a shading point at an emitter or the World, as
 * Blender's Light Path node sees it. */
static rel_path_kind emission_kind(const shading_point *sp, double length)
{
    rel_path_kind k = sp->kind;
    k.flags = REL_RAY_EMISSION;
    k.length = (float)length;
    return k;
}

/* The lab time at which light reaching event x (group coordinates) left point y of the same
 * group: in the group's rest frame it travelled |y - x| (in the classical snapshot it took no
 * time, unless it stands in for a scene where nothing moves). */
static double emitted_at(const rel_integrator_ctx *ic, const rel_group *g, rel_event x,
                         rel_vec3 y)
{
    double dist = rel_v3_length(rel_v3_sub(y, x.x));
    if (ic->tracer.classical)
        return x.t + g->frame.origin.t - (ic->tracer.delay_times ? dist : 0.0);
    rel_event e = {y, x.t - dist};
    return rel_frame_to_lab(&g->frame, e).t;
}

/* Next-event estimation of the emitters: a point y on an emitter, drawn in the emitter's rest
 * frame as seen from the shading event there, and the backward ray from the shading event to
 * where y was when its light left, weighted against the closures' sampling by MIS. */
static void sample_emitters(const rel_integrator_ctx *ic, const shading_point *sp, rel_rng *rng,
                            const rel_colour_frame *cf, const rel_weights *beta,
                            double L[REL_MAX_CHANNELS], uint64_t *traversals)
{
    const struct rel_scene_s *scene = ic->scene;
    const rel_colour_mode *mode = &ic->colour;
    /* A motion group by its emitters' power, then one of its emitters by the light tree, as
     * seen from the shading event mapped into the group's frame. */
    double xi = rel_rng_dim(rng, REL_SLOT_EMITTER_PICK), p_group, p_tree;
    uint32_t g = rel_lights_pick_group(&ic->lights, &xi, &p_group);
    rel_event x_e = rel_tracer_event_in_group(&ic->group_tracers[sp->group], g, sp->origin);
    const rel_emitter *lt = rel_lights_pick(&ic->lights, g, x_e.x, xi, &p_tree);
    double prob = p_group * p_tree;
    double u1, u2;
    rel_rng_dim2(rng, REL_SLOT_EMITTER_POINT, &u1, &u2);
    rel_vec3 y;
    double pdf_e;
    float at_u, at_v;
    if (!rel_emitter_sample(lt, x_e.x, u1, u2, &y, &pdf_e, &at_u, &at_v))
        return;
    const rel_group *lg = &scene->accel->groups[lt->group];
    if (lg->mortal && !rel_group_alive(lg, emitted_at(ic, lg, x_e, y)))
        return; /* the light left y before or after that piece of its world-line */
    rel_vec3 d_e = rel_v3_normalize(rel_v3_sub(y, x_e.x));
    double stretch_es;
    rel_vec3 d_s = rel_tracer_dir_in_group(&ic->group_tracers[lt->group], sp->group, d_e,
                                           &stretch_es);
    /* Into the shading point's own frame (where it turns), and from y's (where the emitter
     * does). */
    double st_l, st_y;
    rel_vec3 d_l = rel_surface_dir_in(sp->local, d_s, &st_l);
    const rel_mesh *lm = &scene->meshes[lt->mesh];
    rel_surface_frame yf;
    rel_point_surface_frame(scene, ic->tracer.classical, lm, lt->group, y, d_e, &yf);
    rel_vec3 d_y = yf.dir;
    st_y = yf.stretch;
    double doppler = stretch_es * st_l / st_y;
    double p_light = prob * pdf_e * (stretch_es * st_l) * (stretch_es * st_l);
    if (!(rel_v3_dot(sp->ng, d_l) > 0.0 && p_light > 0.0))
        return;
    double f[REL_MAX_CHANNELS];
    double p_bsdf = rel_closures_eval(sp->closures, sp->ns, sp->wi, d_l, f);
    if (!(p_bsdf > 0.0))
        return; /* below every closure's normal */
    /* The emitter's point as a hit of the shadow ray, for its material's node program. */
    rel_hit at;
    memset(&at, 0, sizeof at);
    at.group = lt->group;
    at.mesh = lt->mesh;
    at.prim = lt->prim;
    at.u = at_u;
    at.v = at_v;
    at.dir_group = d_y;
    /* The shadow ray's length to y: the distance in the emitter's frame, stretched into this
     * one. */
    double reach = rel_v3_length(rel_v3_sub(y, x_e.x)) * stretch_es;
    at.kind = emission_kind(sp, reach);
    int emits;
    float store[6];
    rel_emitter_colour e = rel_material_emission(scene, lm, &at, store, &emits);
    double trans[REL_MAX_CHANNELS];
    /* It ends at y, but goes the whole way for a one-sided emissive triangle, whose side the
     * hit tells. */
    double s_end = lt->kind == REL_EMITTER_TRIANGLE && lm->one_sided_emission ? INFINITY : reach;
    if (!emits || !shadow_through(ic, sp->group, sp->origin, d_s, &sp->kind, lt, &y, s_end,
                                  sp->traced, trans, traversals))
        return;
    double w = power_heuristic(p_light, p_bsdf);
    w *= rel_emission_factor(lm, rel_v3_scale(d_y, -1.0));
    /* The emitter's light crosses from its frame into this one. */
    rel_weights wf = *beta;
    rel_weights_scale(mode, &wf, f, w / p_light);
    rel_weights_scale(mode, &wf, trans, 1.0);
    rel_colour_add_seen(mode, cf, &wf, doppler, &e, 1.0, L);
}

/* Next-event estimation of one distant light, chosen uniformly: a direction in its disk,
 * uniform in its own frame, aberrated into the surface's frame; visible if the ray escapes. */
static void sample_distant(const rel_integrator_ctx *ic, const shading_point *sp, rel_rng *rng,
                           const rel_colour_frame *cf, const rel_weights *beta,
                           double L[REL_MAX_CHANNELS], uint64_t *traversals)
{
    const struct rel_scene_s *scene = ic->scene;
    const rel_colour_mode *mode = &ic->colour;
    uint32_t li = (uint32_t)(rel_rng_dim(rng, REL_SLOT_DISTANT_PICK) * scene->distant_count);
    li = li < scene->distant_count ? li : scene->distant_count - 1;
    const rel_distant_light *l = &scene->distant[li];
    double u1, u2;
    rel_rng_dim2(rng, REL_SLOT_DISTANT_POINT, &u1, &u2);
    double st;
    const rel_boost *target =
        ic->tracer.classical ? NULL : &scene->accel->groups[sp->group].frame.boost;
    rel_vec3 d_s = rel_distant_sample(l, target, u1, u2, &st);
    double st_l;
    rel_vec3 d_l = rel_surface_dir_in(sp->local, d_s, &st_l);
    st *= st_l;
    if (!(rel_v3_dot(sp->ng, d_l) > 0.0))
        return;
    double f[REL_MAX_CHANNELS];
    double p_bsdf = rel_closures_eval(sp->closures, sp->ns, sp->wi, d_l, f);
    if (!(p_bsdf > 0.0))
        return;
    /* The map light -> surface has stretch st, so surface -> light 1 / st. */
    double p_light = rel_distant_pdf(l, scene->distant_count, 1.0 / st);
    double trans[REL_MAX_CHANNELS];
    if (!shadow_through(ic, sp->group, sp->origin, d_s, &sp->kind, NULL, NULL, INFINITY,
                        sp->traced, trans, traversals))
        return;
    double w = power_heuristic(p_light, p_bsdf);
    rel_weights wf = *beta;
    rel_weights_scale(mode, &wf, f, w / p_light);
    rel_weights_scale(mode, &wf, trans, 1.0);
    rel_emitter_colour e = rel_emitter_rgb(l->radiance);
    rel_colour_add_seen(mode, cf, &wf, st, &e, 1.0, L);
}

/* Next-event estimation of the World: a direction drawn in the lab in proportion to its
 * radiance (light/environment.h), aberrated into the surface's frame, where its density has the
 * Jacobian of the map (the stretch squared, as for a distant light); seen if the ray escapes. */
static void sample_environment(const rel_integrator_ctx *ic, const shading_point *sp,
                               rel_rng *rng, const rel_colour_frame *cf, const rel_weights *beta,
                               double L[REL_MAX_CHANNELS], uint64_t *traversals)
{
    const struct rel_scene_s *scene = ic->scene;
    const rel_colour_mode *mode = &ic->colour;
    double u1, u2;
    rel_rng_dim2(rng, REL_SLOT_WORLD, &u1, &u2);
    double p_lab, st = 1.0;
    rel_vec3 d_lab = rel_environment_sample(&ic->env, u1, u2, &p_lab);
    rel_vec3 d_s = d_lab;
    if (!ic->tracer.classical)
        d_s = rel_boost_backward_dir(&scene->accel->groups[sp->group].frame.boost, d_lab, &st);
    double st_l;
    rel_vec3 d_l = rel_surface_dir_in(sp->local, d_s, &st_l);
    st *= st_l;
    double p_light = p_lab * st * st;
    if (!(rel_v3_dot(sp->ng, d_l) > 0.0 && p_light > 0.0))
        return;
    double f[REL_MAX_CHANNELS];
    double p_bsdf = rel_closures_eval(sp->closures, sp->ns, sp->wi, d_l, f);
    if (!(p_bsdf > 0.0))
        return;
    double trans[REL_MAX_CHANNELS];
    if (!shadow_through(ic, sp->group, sp->origin, d_s, &sp->kind, NULL, NULL, INFINITY,
                        sp->traced, trans, traversals))
        return;
    float bg[3];
    rel_path_kind look = emission_kind(sp, 0.0);
    rel_background_lab(scene, ic->desc, d_lab, &look, bg);
    double w = power_heuristic(p_light, p_bsdf);
    rel_weights wf = *beta;
    rel_weights_scale(mode, &wf, f, w / p_light);
    rel_weights_scale(mode, &wf, trans, 1.0);
    rel_emitter_colour e = rel_emitter_rgb(bg);
    rel_colour_add_seen(mode, cf, &wf, st, &e, 1.0, L);
}

/* The path's kind after a scatter by a closure of the given kind, as Cycles counts it: straight
 * through keeps the kind (a transparent bounce); any other bounce is a reflection or a
 * transmission, diffuse, glossy or singular (a delta lobe: glossy too). */
static void next_kind(rel_path_kind *k, rel_bsdf_kind closure, const rel_scatter *bs)
{
    if (bs->straight) {
        k->transparent_depth++;
        return;
    }
    /* (the sheens too: Cycles labels both its sheens' bounces diffuse) */
    int diffuse = closure == REL_BSDF_LAMBERT || closure == REL_BSDF_BURLEY ||
                  closure == REL_BSDF_TRANSLUCENT || closure == REL_BSDF_SHEEN ||
                  closure == REL_BSDF_MICROFIBER;
    k->depth++;
    k->flags = bs->transmits ? REL_RAY_TRANSMIT : REL_RAY_REFLECT;
    if (bs->transmits)
        k->transmission_depth++;
    else if (diffuse)
        k->diffuse_depth++;
    else
        k->glossy_depth++;
    k->flags |= diffuse ? REL_RAY_DIFFUSE
                        : (rel_bsdf_has_density(closure) ? REL_RAY_GLOSSY
                                                         : REL_RAY_GLOSSY | REL_RAY_SINGULAR);
}

void rel_path_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                     float rgba[4], rel_sample_passes *passes, rel_sample_features *features,
                     uint64_t *traversals)
{
    const rel_render_desc *d = ic->desc;
    const struct rel_scene_s *scene = ic->scene;
    const int classical = ic->tracer.classical;
    const int nee = d->light_sampling && ic->lights.count > 0;
    rel_camera_ray cr;
    rel_ray ray = rel_camera_backward_ray(ic, px, py, rng, &cr);
    rel_feature_path fp;
    rel_features_begin(&fp, features);
    if (rel_camera_ray_sees_nothing(ic, &cr, rgba, passes))
        return;
    const rel_tracer *tracer = &ic->tracer;
    const rel_colour_mode *mode = &ic->colour;
    const uint32_t nch = mode->channels;
    /* Channel radiance in the camera's frame, the path's weights, and the channels' wavelengths
     * in the camera's frame and in the frame the path is in. */
    double L[REL_MAX_CHANNELS] = {0.0};
    rel_weights beta;
    rel_weights_init(mode, &beta);
    rel_colour_frame cam_cf = {{0.0}, {0.0}}, cf;
    if (mode->spectral)
        rel_colour_camera_frame(mode, rel_rng_planned(rng, REL_DIM_WAVELENGTHS), &cam_cf);
    cf = cam_cf;
    float alpha = 1.0f;
    double held = 0.0; /* the share of the pixel holdouts leave uncovered */
    /* While the path has only passed straight through transparent surfaces from the camera,
     * the fraction of the camera ray still transmitted: on a transparent film an escape then
     * leaves that much of the pixel uncovered, as in Cycles. */
    int straight = 1;
    double transmitted = 1.0;
    /* The previous shading event, for the light-sampling density of emitters hit by bouncing. */
    rel_event prev_event = {{0.0, 0.0, 0.0}, 0.0};
    uint32_t prev_group = 0;
    int prev_sampled_world = 0; /* whether light sampling drew the World there */
    /* Camera rays cannot be found by light sampling: full weight, like a specular bounce. Passes
     * straight through transparent surfaces keep the previous shading event and density, and
     * chain_stretch carries the ray-parameter scale from that event's frame to the current
     * tracer's, so the light-sampling density of an emitter found beyond them is the one light
     * sampling (which sees through transparent surfaces) would have used. */
    double prev_bsdf_pdf = INFINITY, chain_stretch = 1.0;
    size_t lights_left = 2 * (size_t)scene->mesh_count;
    /* The kind of ray the path is, for Blender's Light Path node (which counts bounces as
     * Cycles does: transparent ones apart). */
    rel_path_kind kind;
    memset(&kind, 0, sizeof kind);
    kind.flags = REL_RAY_CAMERA;
    kind.view = &ic->view;
    /* Bounces as Cycles counts them, straight passes through transparent surfaces apart; each
     * step of the path draws from its own dimensions. */
    uint32_t bounce = 0, transparent_passes = 0;
    int last_pass = 0; /* the transparent passes are used up: the next surface ends the path */
    /* Light is slower inside dielectrics: c / n in each medium's rest frame. */
    path_media media;
    media.count = 0;
    for (uint32_t step = 0;; step++) {
        rel_rng_bounce(rng, step);
        rel_hit hit;
        double lab_stretch;
        /* Still a camera ray while it has only gone straight through transparent surfaces:
         * lights stay invisible to it, as in Cycles. */
        int found = straight ? rel_trace_camera(ic, tracer, &ray, &hit, &lab_stretch, traversals)
                             : rel_trace(tracer, &ray, &hit, &lab_stretch, traversals);
        /* The frame of the point hit: its group's, or its own where its mesh turns. */
        rel_surface_frame sf;
        if (found)
            rel_hit_surface_frame(scene, classical, &hit, &sf);
        if (step == 0 && passes) {
            rel_write_passes(ic, &cr, found ? &hit : NULL, lab_stretch, found ? sf.stretch : 1.0,
                             passes);
            if (found)
                see_through_clear(ic, &hit, passes, traversals);
        }
        if (found)
            hit.dir_group = sf.dir;
        if (found && last_pass)
            break;
        if (found) {
            float length = hit.kind.length;
            hit.kind = kind;
            hit.kind.length = length;
        }
        if (!found) {
            /* The background, at rest in the lab; seen directly it is transparent on a
             * transparent film but still lights the scene. */
            if (straight && d->film_transparent) {
                alpha = (float)(1.0 - transmitted);
                break;
            }
            rel_vec3 d_lab = rel_background_dir_in_lab(tracer, ray.dir);
            float bg[3];
            rel_path_kind escaped = kind;
            escaped.length = 0.0f;
            rel_background_lab(scene, d, d_lab, &escaped, bg);
            rel_emitter_colour e = rel_emitter_rgb(bg);
            /* Found by bouncing, where sampling the World could have found it too: MIS, with
             * the World's density carried from the lab into the last shading event's frame. */
            double w = 1.0;
            if (!straight && !isinf(prev_bsdf_pdf) && prev_sampled_world) {
                double s = chain_stretch * lab_stretch;
                w = power_heuristic(prev_bsdf_pdf, rel_environment_pdf(&ic->env, d_lab) / (s * s));
            }
            add_found(mode, &cf, &beta, 1.0 / lab_stretch, &e, w, L, &fp);
            /* Distant lights light the scene but, as in Cycles, are not seen by the camera. */
            if (!straight)
                add_distant(ic, classical ? NULL : &tracer->lab_from_source, ray.dir,
                            prev_bsdf_pdf, chain_stretch, &cf, &beta, L, &fp);
            break;
        }
        /* Into the rest frame of the surface hit (kept as it was for a ray that goes on through
         * a light). */
        const rel_colour_frame cf_ray = cf;
        const rel_weights beta_ray = beta;
        rel_colour_cross(mode, &cf, &beta, 1.0 / hit.stretch, &cf, &beta);
        const rel_colour_frame cf_group = cf;
        if (sf.moving)
            rel_colour_cross(mode, &cf, &beta, 1.0 / sf.stretch, &cf, &beta);
        const rel_mesh *m = &scene->meshes[hit.mesh];
        int emits;
        float store[6];
        rel_emitter_colour emission = rel_material_emission(scene, m, &hit, store, &emits);
        if (emits && (!m->one_sided_emission || rel_hit_front(m, &hit))) {
            double w = 1.0;
            if (nee && bounce > 0 && !isinf(prev_bsdf_pdf)) {
                /* Found by bouncing, but light sampling could have found it too (after a
                 * specular bounce it could not: full weight). */
                rel_emitter t;
                rel_event x_e = rel_tracer_event_in_group(&ic->group_tracers[prev_group],
                                                          hit.group, prev_event);
                double prob = rel_lights_prob(&ic->lights, scene, hit.mesh, hit.prim, classical,
                                              x_e.x, &t);
                double st = 1.0 / (chain_stretch * hit.stretch);
                double p_light = prob > 0.0 ? prob * rel_emitter_pdf(&t, x_e.x,
                                                                     hit.event_group.x) * st * st
                                            : 0.0;
                w = power_heuristic(prev_bsdf_pdf, p_light);
            }
            w *= rel_emission_factor(m, rel_v3_scale(hit.dir_group, -1.0));
            add_found(mode, &cf, &beta, 1.0, &emission, w, L, &fp);
        }
        if (m->camera_invisible && lights_left > 0) {
            /* A light casts no shadow and takes no bounce: the ray goes on beyond it, in the
             * frame it was traced in, as if the light were not there (a ray crosses each light
             * at most twice). */
            lights_left--;
            cf = cf_ray;
            beta = beta_ray;
            ray.s_min = rel_beyond(ic, &hit);
            continue;
        }
        /* Bounces as Cycles counts them: light is sampled at every shading event up to
         * max_bounces (0: direct light only), and the ray that continues from the last one
         * still finds emitters (weighted against that light sample), then the path ends. */
        if (bounce > d->max_bounces)
            break;
        /* The surface's closures, in this frame's channels. */
        rel_closure_list closures;
        rel_material_closures(scene, m, &hit, mode, &cf, &closures);
        /* A holdout seen from the camera leaves its share of what still arrives uncovered. */
        if (straight && closures.holdout > 0.0)
            held += transmitted * rel_min(closures.holdout, 1.0);
        if (closures.count == 0) {
            rel_features_surface(ic, &fp, &closures, rel_v3_scale(hit.dir_group, -1.0),
                                 rel_v3_scale(hit.dir_group, -1.0));
            break; /* a pure emitter reflects nothing */
        }
        /* Bounce in the surface's rest frame. */
        shading_point sp;
        sp.closures = &closures;
        sp.wi = rel_v3_scale(hit.dir_group, -1.0);
        sp.group = hit.group;
        sp.kind = hit.kind;
        sp.local = &sf;
        sp.traced = &cf_group;
        /* The mesh's shading normal; a closure the program gives a normal of its own (a
         * normal map's, a clear coat's) shades with that, even where the viewer is below it:
         * as in Cycles, diffuse closures still reflect there and microfacet ones do not
         * (falling back to the mesh's normal there left a normal-mapped floor 1.4% brighter
         * than Cycles'). */
        rel_hit_normals(m, &hit, &sp.ng, &sp.ns);
        if (sf.moving) {
            /* The plane moving with the point, as it is in the point's frame, facing the ray
             * there. (A program's own normals, a normal map's, stay the group frame's.) */
            sp.ng = rel_surface_normal_in(&sf, sp.ng);
            sp.ns = rel_surface_normal_in(&sf, sp.ns);
            if (rel_v3_dot(sp.ng, hit.dir_group) > 0.0) {
                sp.ng = rel_v3_scale(sp.ng, -1.0);
                sp.ns = rel_v3_scale(sp.ns, -1.0);
            }
        }
        rel_closures_keep_reflections(&closures, sp.ng, sp.ns, sp.wi);
        rel_closures_layer(&closures, sp.ns, sp.wi);
        rel_features_surface(ic, &fp, &closures, sp.ns, sp.wi);
        /* The next rays leave the hit event, just off the surface. */
        sp.origin = leaving_event(scene, &hit, sp.ng, 0);
        int has_density = rel_closures_have_density(&closures);
        if (nee && has_density)
            sample_emitters(ic, &sp, rng, &cf, &beta, L, traversals);
        if (d->light_sampling && has_density && scene->distant_count > 0)
            sample_distant(ic, &sp, rng, &cf, &beta, L, traversals);
        /* (a turning surface's point moves even in a group at rest: a World of one colour is
         * not uniform there) */
        int sampled_world = has_density && (samples_world(ic, sp.group) ||
                                            (sf.moving && ic->env.enabled));
        if (sampled_world)
            sample_environment(ic, &sp, rng, &cf, &beta, L, traversals);

        /* One closure draws the next direction, chosen by its share of the first number of
         * the lobe's pair, which then, rescaled, draws the direction with the second. */
        double prob;
        double u[3] = {0.0, 0.0, 0.0};
        rel_rng_dim2(rng, REL_SLOT_LOBE, &u[0], &u[1]);
        const rel_closure *c = rel_closures_pick(&closures, &u[0], &prob);
        if (!c)
            break; /* nothing reflects towards this viewer (a sheen's fit holds no light) */
        uint32_t dims = rel_bsdf_sample_dims(c->kind);
        if (dims == 3)
            u[2] = rel_rng_dim(rng, REL_SLOT_LOBE + 2);
        rel_scatter bs;
        int ok = rel_bsdf_sample(c, nch, sp.ns, sp.wi, u, &bs);
        double weight[REL_MAX_CHANNELS];
        double bsdf_pdf = INFINITY;
        if (rel_bsdf_has_density(c->kind)) {
            /* The estimate divides by the mixture density of every closure with a density, so
             * whichever drew the direction, the weight is the same. */
            double f[REL_MAX_CHANNELS];
            bsdf_pdf = rel_closures_eval(&closures, sp.ns, sp.wi, bs.wo, f);
            if (!(bsdf_pdf > 0.0))
                break;
            for (uint32_t k = 0; k < nch; k++)
                weight[k] = f[k] / bsdf_pdf;
        } else {
            if (!ok)
                break;
            for (uint32_t k = 0; k < nch; k++)
                weight[k] = bs.weight[k] / prob;
        }
        rel_event origin = bs.transmits ? leaving_event(scene, &hit, sp.ng, 1) : sp.origin;
        /* A reflection must leave on the incoming side, a refraction on the other. */
        double side = rel_v3_dot(bs.wo, sp.ng);
        if (!(bs.transmits ? side < 0.0 : side > 0.0))
            break;
        if (bs.straight)
            transmitted *= (c->rgb[0] + c->rgb[1] + c->rgb[2]) / (3.0 * prob);
        else
            straight = 0;
        next_kind(&kind, c->kind, &bs);
        cross_medium(&media, m, c, &bs, &hit);
        rel_weights_scale(mode, &beta, weight, 1.0);
        /* Out of a turning point's frame into its group's, where the next ray is traced: its
         * direction, its channels, and the density light sampling's are compared with. */
        double st_out;
        bs.wo = rel_surface_dir_out(&sf, bs.wo, &st_out);
        if (sf.moving) {
            rel_colour_cross(mode, &cf, &beta, 1.0 / st_out, &cf, &beta);
            bsdf_pdf *= st_out * st_out;
        }
        if (!bs.straight && bounce + 1 >= ROULETTE_AFTER) {
            /* Russian roulette by the square root of the path's weight (as Cycles does): paths
             * live longer than with the weight itself, which costs time per sample but leaves
             * less noise in the same time in scenes lit mostly indirectly. */
            double q = sqrt(rel_weights_max(mode, &beta));
            if (q < 1.0 && !(rel_rng_dim(rng, REL_SLOT_ROULETTE) < q))
                break;
            q = q < 1.0 ? q : 1.0;
            rel_weights_scale(mode, &beta, NULL, 1.0 / q);
            transmitted /= q;
        }
        if (bs.straight) {
            /* Straight through: the ray goes on from the same shading event as before. */
            chain_stretch *= hit.stretch;
            last_pass = ++transparent_passes >= d->max_transparent_bounces;
        } else {
            bounce++;
            /* An emitter seen next by a delta bounce cannot be light-sampled: full weight. */
            prev_bsdf_pdf = bsdf_pdf;
            prev_event = origin;
            prev_group = hit.group;
            prev_sampled_world = sampled_world;
            chain_stretch = 1.0;
        }
        ray.origin = origin;
        ray.dir = bs.wo;
        ray.s_min = 0.0;
        ray.s_max = INFINITY;
        ray.index = medium_index(&media, hit.group);
        /* Past a bounce the ray meets lights (their light, weighed by MIS, and beyond them
         * what they do not hide); still a camera ray, it passes them. */
        ray.lights_unseen = straight;
        tracer = &ic->group_tracers[hit.group];
    }
    /* Premultiplied: an escaped camera ray on a transparent film contributes nothing. */
    rel_colour_to_rgb(mode, &cam_cf, L, rgba);
    rel_features_end(ic, &fp, &cam_cf);
    rgba[3] = (float)rel_max(0.0, alpha - held);
}
