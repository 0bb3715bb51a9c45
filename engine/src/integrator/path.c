/* The relativistic path tracer (the seed's path integrator, recursive multiple-frame
 * intersection): each hit event becomes, in the rest frame of the surface hit, the origin of the
 * next backward ray, which is traced across all motion groups again. Surfaces combine a
 * diffuse lobe (Lambert's, or Burley's for the Principled BSDF), a mirror (ideal or GGX, its
 * colour blended by Fresnel for the Principled BSDF), a dielectric (smooth or GGX) and a
 * transparent lobe, and emit their emission radiance; the background lights the scene.
 *
 * Colour travels as channels (RGB, or hero wavelengths) that cross frames at every change of
 * frame: the Doppler shift and the searchlight effect as the colour mode says (colour.h). */
#include "../render/integrator.h"
#include "../light/background.h"
#include "../shade/surface.h"
#include "../light/emitters.h"

#include <math.h>
#include <string.h>

enum { ROULETTE_AFTER = 3 };

/* A cosine-distributed direction about the unit normal n (pdf cos(theta) / pi). */
static rel_vec3 cosine_direction(rel_vec3 n, double u1, double u2)
{
    rel_vec3 t = fabs(n.x) < 0.9 ? rel_v3(1.0, 0.0, 0.0) : rel_v3(0.0, 1.0, 0.0);
    rel_vec3 b1 = rel_v3_normalize(rel_v3_cross(n, t)), b2 = rel_v3_cross(n, b1);
    double r = sqrt(u1), phi = 2.0 * REL_PI * u2;
    double z = sqrt(1.0 - u1 > 0.0 ? 1.0 - u1 : 0.0);
    return rel_v3_normalize(rel_v3_add(rel_v3_add(rel_v3_scale(b1, r * cos(phi)),
                                                  rel_v3_scale(b2, r * sin(phi))),
                                       rel_v3_scale(n, z)));
}

/* Maps an event given in group `from`'s coordinates into group `to`'s. */
static rel_event event_between(const rel_integrator_ctx *ic, uint32_t from, uint32_t to,
                               rel_event e)
{
    return rel_tracer_event_in_group(&ic->group_tracers[from], to, e);
}

/* Maps a backward-ray direction from group `from`'s frame into group `to`'s; *stretch receives
 * the ray-parameter scale of the map. */
static rel_vec3 direction_between(const rel_integrator_ctx *ic, uint32_t from, uint32_t to,
                                  rel_vec3 d, double *stretch)
{
    return rel_tracer_dir_in_group(&ic->group_tracers[from], to, d, stretch);
}

static double power_heuristic(double a, double b)
{
    return a * a / (a * a + b * b);
}

/* The solid-angle density, in the shading frame, with which light sampling picks the emitter
 * point y of triangle `light` (group coordinates of the emitter) from the shading event x_e
 * (the same event, mapped into the emitter's group):
 *     p_e = P(triangle) r^2 / (A |cos theta_y|)          in the emitter's rest frame,
 *     p_s = p_e * stretch_es^2                            in the shading surface's frame,
 * where stretch_es is the ray-parameter scale of the map from the emitter's frame to the shading
 * frame: solid angles change by dOmega_e / dOmega_s = stretch_es^2 (docs/physics.md). */
static double light_pdf(double select_prob, double area, rel_vec3 light_normal, rel_vec3 x_e,
                        rel_vec3 y, double stretch_es)
{
    rel_vec3 d = rel_v3_sub(y, x_e);
    double r2 = rel_v3_dot(d, d);
    double cos_y = fabs(rel_v3_dot(light_normal, d)) / sqrt(r2);
    if (!(cos_y > 1e-12) || !(area > 0.0))
        return 0.0;
    return select_prob * r2 / (area * cos_y) * stretch_es * stretch_es;
}

/* The GGX (Trowbridge-Reitz) microfacet lobe, as Cycles' Glossy BSDF evaluates it: normal
 * distribution D, separable Smith shadowing G1(i) G1(o), no Fresnel (the colour tints it). */
static double ggx_d(double cos_h, double a2)
{
    double c2 = cos_h * cos_h, t = c2 * (a2 - 1.0) + 1.0;
    return a2 / (REL_PI * t * t);
}

static double ggx_g1(double cos_w, double a2)
{
    double c2 = cos_w * cos_w;
    double tan2 = (1.0 - c2) / c2;
    return 2.0 / (1.0 + sqrt(1.0 + a2 * tan2));
}

/* A microfacet normal about n drawn from the GGX distribution of alpha squared a2, with density
 * D(h) (n . h). */
static rel_vec3 ggx_sample_normal(rel_vec3 n, double a2, double u1, double u2)
{
    double tan2 = a2 * u1 / (1.0 - u1 > 1e-12 ? 1.0 - u1 : 1e-12);
    double ch = 1.0 / sqrt(1.0 + tan2), sh = sqrt(fmax(0.0, 1.0 - ch * ch));
    rel_vec3 t = fabs(n.x) < 0.9 ? rel_v3(1, 0, 0) : rel_v3(0, 1, 0);
    rel_vec3 b1 = rel_v3_normalize(rel_v3_cross(n, t)), b2 = rel_v3_cross(n, b1);
    double phi = 2.0 * REL_PI * u2;
    return rel_v3_normalize(rel_v3_add(rel_v3_scale(n, ch),
                                       rel_v3_add(rel_v3_scale(b1, sh * cos(phi)),
                                                  rel_v3_scale(b2, sh * sin(phi)))));
}

/* A microfacet normal about n visible from the direction v (unit, on n's side), drawn from
 * GGX's distribution of visible normals for alpha (Heitz 2018): density
 * G1(v) max(0, v.h) D(h) / (v.n). In the hemisphere stretched by alpha, the visible normals are
 * uniform over the projected disc, half of which is folded to follow the view. */
static rel_vec3 ggx_sample_visible_normal(rel_vec3 n, rel_vec3 v, double alpha, double u1,
                                          double u2)
{
    rel_vec3 t = fabs(n.x) < 0.9 ? rel_v3(1, 0, 0) : rel_v3(0, 1, 0);
    rel_vec3 b1 = rel_v3_normalize(rel_v3_cross(n, t)), b2 = rel_v3_cross(n, b1);
    rel_vec3 vh = rel_v3_normalize(rel_v3(alpha * rel_v3_dot(v, b1), alpha * rel_v3_dot(v, b2),
                                          rel_v3_dot(v, n)));
    double len2 = vh.x * vh.x + vh.y * vh.y;
    rel_vec3 t1 = len2 > 0.0 ? rel_v3_scale(rel_v3(-vh.y, vh.x, 0.0), 1.0 / sqrt(len2))
                             : rel_v3(1.0, 0.0, 0.0);
    rel_vec3 t2 = rel_v3_cross(vh, t1);
    double r = sqrt(u1), phi = 2.0 * REL_PI * u2;
    double p1 = r * cos(phi), p2 = r * sin(phi), s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(fmax(0.0, 1.0 - p1 * p1)) + s * p2;
    double p3 = sqrt(fmax(0.0, 1.0 - p1 * p1 - p2 * p2));
    rel_vec3 nh = rel_v3_add(rel_v3_add(rel_v3_scale(t1, p1), rel_v3_scale(t2, p2)),
                             rel_v3_scale(vh, p3));
    /* Unstretched, back in the surface's axes. */
    rel_vec3 local = rel_v3_normalize(rel_v3(alpha * nh.x, alpha * nh.y, fmax(1e-12, nh.z)));
    return rel_v3_add(rel_v3_add(rel_v3_scale(b1, local.x), rel_v3_scale(b2, local.y)),
                      rel_v3_scale(n, local.z));
}

/* The unpolarised Fresnel reflectance of a dielectric of relative index eta for the cosine c
 * of the angle of incidence (1 under total internal reflection). */
static double fresnel_dielectric(double c, double eta)
{
    c = fabs(c);
    double g2 = eta * eta - 1.0 + c * c;
    if (g2 < 0.0)
        return 1.0;
    double g = sqrt(g2), a = (g - c) / (g + c), b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    return 0.5 * a * a * (1.0 + b * b);
}

/* How far the Principled BSDF's specular colour has moved from its normal-incidence value
 * towards its grazing one at the cosine c between light and half vector: the dielectric
 * Fresnel of index eta, rescaled to run from 0 at normal incidence to 1 at grazing. */
static double fresnel_blend(double c, double eta)
{
    double f0 = (eta - 1.0) / (eta + 1.0);
    f0 *= f0;
    return f0 < 1.0 ? (fresnel_dielectric(c, eta) - f0) / (1.0 - f0) : 0.0;
}

/* Burley's diffuse (the Principled BSDF's) relative to Lambert's, for the cosines of the two
 * directions with the normal and with each other: Fresnel-like darkening towards grazing,
 * and retro-reflection growing with roughness (Burley 2015, section 2.3). */
static double burley_factor(double ci, double co, double io, double roughness)
{
    double fi = pow(1.0 - ci, 5.0), fo = pow(1.0 - co, 5.0);
    double r = roughness * (io + 1.0);
    return (1.0 - 0.5 * fi) * (1.0 - 0.5 * fo) + r * (fi + fo + fi * fo * (r - 1.0));
}

/* The non-specular part of a surface: BSDF value (per channel, without the cosine) and sampling
 * density for the pair of directions wi (towards the viewer) and wo (towards the light). */
typedef struct rough_lobes {
    const double *kd, *km; /* per channel */
    uint32_t channels;
    double pd, pg;   /* selection probabilities of the diffuse and glossy lobes */
    double a2;       /* GGX alpha squared; glossy present when pg > 0 */
    rel_vec3 n;
    double burley;   /* 0: Lambert's diffuse; else Burley's, with this roughness (or 1e-300) */
    double eta;      /* 0: the glossy colour is km; else it blends to `grazing` by this index */
    double grazing;
} rough_lobes;

static double rough_eval(const rough_lobes *rl, rel_vec3 wi, rel_vec3 wo,
                         double f[REL_MAX_CHANNELS])
{
    double ci = rel_v3_dot(rl->n, wi), co = rel_v3_dot(rl->n, wo);
    double pdf = 0.0;
    const uint32_t n = rl->channels;
    for (uint32_t c = 0; c < n; c++)
        f[c] = 0.0;
    if (!(co > 0.0) || !(ci > 0.0))
        return 0.0;
    if (rl->pd > 0.0) {
        double k = 1.0 / REL_PI;
        if (rl->burley > 0.0)
            k *= burley_factor(ci, co, rel_v3_dot(wi, wo), rl->burley);
        for (uint32_t c = 0; c < n; c++)
            f[c] += rl->kd[c] * k;
        pdf += rl->pd * co / REL_PI;
    }
    if (rl->pg > 0.0) {
        rel_vec3 h = rel_v3_normalize(rel_v3_add(wi, wo));
        double ch = rel_v3_dot(rl->n, h), oh = rel_v3_dot(wo, h);
        if (ch > 0.0 && oh > 0.0) {
            double dval = ggx_d(ch, rl->a2);
            double g = ggx_g1(ci, rl->a2) * ggx_g1(co, rl->a2);
            double blend = rl->eta > 0.0 ? fresnel_blend(oh, rl->eta) : 0.0;
            for (uint32_t c = 0; c < n; c++)
                f[c] += (rl->km[c] + (rl->grazing - rl->km[c]) * blend) * dval * g /
                        (4.0 * ci * co);
            pdf += rl->pg * dval * ch / (4.0 * oh);
        }
    }
    return pdf;
}

/* How much of its emission a mesh sends along `emitted` (a unit direction in its rest frame,
 * away from it): 1, or the spot cone's attenuation as Cycles computes it. */
static double emission_factor(const rel_mesh *m, rel_vec3 emitted)
{
    if (!m->spot)
        return 1.0;
    double att = rel_v3_dot(emitted, m->spot_axis);
    if (att <= m->spot_cos_half)
        return 0.0;
    double t = att - m->spot_cos_half;
    if (t < m->spot_smooth && m->spot_smooth > 0.0) {
        double x = t / m->spot_smooth;
        att *= x * x * (3.0 - 2.0 * x);
    }
    return att;
}

/* A backward-ray direction of a source frame (given by its boost to the lab) in a distant
 * light's frame; *stretch receives the scale of the map. */
static rel_vec3 to_light_frame(const rel_boost *lab_from_source, const rel_distant_light *l,
                               rel_vec3 d, double *stretch)
{
    double s1, s2;
    if (!lab_from_source) { /* the classical snapshot: no aberration */
        *stretch = 1.0;
        return d;
    }
    rel_vec3 d_lab = rel_boost_backward_dir(lab_from_source, d, &s1);
    rel_vec3 r = rel_boost_backward_dir(&l->frame, d_lab, &s2);
    *stretch = s1 * s2;
    return r;
}

/* The light-sampling density, in the source frame, of a direction inside a distant light's
 * disk: uniform over the disk's solid angle in the light's frame, times the Jacobian. */
static double distant_pdf(const rel_distant_light *l, uint32_t count, double stretch_source_light)
{
    double cone = 2.0 * REL_PI * (1.0 - l->cos_half);
    return 1.0 / (count * cone * stretch_source_light * stretch_source_light);
}

/* The colour a mesh's material emits. */
static rel_emitter_colour material_emitter(const rel_material *mat)
{
    rel_emitter_colour e = {mat->emission, mat->emission_filter, mat->emission_kelvin,
                            mat->emission_scale};
    return e;
}

/* Radiance from the distant lights seen along an escaping ray, with its MIS weight. */
static void add_distant(const rel_integrator_ctx *ic, const rel_boost *lab_from_source,
                        rel_vec3 dir, double prev_bsdf_pdf, double chain_stretch,
                        const rel_colour_frame *cf, const rel_weights *wt,
                        double L[REL_MAX_CHANNELS])
{
    const struct rel_scene_s *scene = ic->scene;
    for (uint32_t i = 0; i < scene->distant_count; i++) {
        const rel_distant_light *l = &scene->distant[i];
        double st;
        rel_vec3 dl = to_light_frame(lab_from_source, l, dir, &st);
        if (rel_v3_dot(dl, l->axis) < l->cos_half)
            continue;
        double w = 1.0;
        if (ic->desc->light_sampling && !isinf(prev_bsdf_pdf))
            w = power_heuristic(prev_bsdf_pdf,
                                distant_pdf(l, scene->distant_count, chain_stretch * st));
        rel_emitter_colour e = rel_emitter_rgb(l->radiance);
        rel_colour_add_seen(&ic->colour, cf, wt, 1.0 / st, &e, w, L);
    }
}

/* Follows a shadow ray of group `from`'s frame through transparent surfaces, as Cycles does:
 * each multiplies the light by its transparent tint, evaluated in its own rest frame; any other
 * surface blocks. Returns 1 when the ray reaches point y of emitter triangle `target` (its
 * lit side), or, with target NULL, when it escapes (a distant light is seen). trans receives the
 * product of the tints per channel. */
static int shadow_through(const rel_integrator_ctx *ic, uint32_t from, rel_event origin,
                          rel_vec3 dir, const rel_light_tri *target, const rel_vec3 *y,
                          const rel_colour_frame *cf, double trans[REL_MAX_CHANNELS],
                          uint64_t *traversals)
{
    const struct rel_scene_s *scene = ic->scene;
    const rel_colour_mode *mode = &ic->colour;
    for (uint32_t c = 0; c < mode->channels; c++)
        trans[c] = 1.0;
    rel_ray ray = {origin, dir, 0.0, INFINITY};
    double tol = target ? 1e-4 * (scene->accel->groups[target->group].rest.radius + 1.0) : 0.0;
    for (int pass = 0; pass < 16; pass++) {
        rel_hit sh;
        double unused;
        if (!rel_trace(&ic->group_tracers[from], &ray, &sh, &unused, traversals))
            return target == NULL;
        const rel_mesh *m = &scene->meshes[sh.mesh];
        if (target && sh.group == target->group && sh.mesh == target->mesh &&
            rel_v3_length(rel_v3_sub(sh.event_group.x, *y)) <= tol)
            return !m->one_sided_emission || rel_hit_front(m, &sh);
        const float *kt = scene->materials[m->material_indices[sh.prim]].transparent;
        if (!(kt[0] > 0.0f || kt[1] > 0.0f || kt[2] > 0.0f))
            return 0;
        /* The tint at the channels' wavelengths in the transparent surface's frame. */
        rel_colour_frame there = *cf;
        if (mode->spectral)
            for (uint32_t c = 0; c < mode->channels; c++)
                there.lambda[c] = cf->lambda[c] / sh.stretch;
        double tint[REL_MAX_CHANNELS];
        rel_colour_reflectance(mode, &there, kt, tint);
        for (uint32_t c = 0; c < mode->channels; c++)
            trans[c] *= tint[c];
        ray.s_min = sh.s * (1.0 + 1e-7) + 1e-7;
    }
    return 0;
}

void rel_path_sample(const rel_integrator_ctx *ic, double px, double py, rel_rng *rng,
                     float rgba[4], rel_sample_passes *passes, uint64_t *traversals)
{
    const rel_render_desc *d = ic->desc;
    const struct rel_scene_s *scene = ic->scene;
    const int classical = ic->tracer.classical;
    const int nee = d->light_sampling && ic->lights.count > 0;
    rel_camera_ray cr;
    rel_ray ray = rel_camera_backward_ray(ic, px, py, &cr);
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
        rel_colour_camera_frame(mode, rel_rng_unit(rng), &cam_cf);
    cf = cam_cf;
    float alpha = 1.0f;
    /* While the path has only passed straight through transparent surfaces from the camera,
     * the fraction of the camera ray still transmitted: on a transparent film an escape then
     * leaves that much of the pixel uncovered, as in Cycles. */
    int straight = 1;
    double transmitted = 1.0;
    /* The previous shading event, for the light-sampling density of emitters hit by bouncing. */
    rel_event prev_event = {{0.0, 0.0, 0.0}, 0.0};
    uint32_t prev_group = 0;
    /* Camera rays cannot be found by light sampling: full weight, like a specular bounce. Passes
     * straight through transparent surfaces keep the previous shading event and density, and
     * chain_stretch carries the ray-parameter scale from that event's frame to the current
     * tracer's, so the light-sampling density of an emitter found beyond them is the one light
     * sampling (which sees through transparent surfaces) would have used. */
    double prev_bsdf_pdf = INFINITY, chain_stretch = 1.0;
    for (uint32_t bounce = 0;; bounce++) {
        rel_hit hit;
        double lab_stretch;
        /* Still a camera ray while it has only gone straight through transparent surfaces:
         * lights stay invisible to it, as in Cycles. */
        int found = straight ? rel_trace_camera(ic, tracer, &ray, &hit, &lab_stretch, traversals)
                             : rel_trace(tracer, &ray, &hit, &lab_stretch, traversals);
        if (bounce == 0 && passes)
            rel_write_passes(ic, &cr, found ? &hit : NULL, lab_stretch, passes);
        if (!found) {
            /* The background, at rest in the lab; seen directly it is transparent on a
             * transparent film but still lights the scene. */
            if (straight && d->film_transparent) {
                alpha = (float)(1.0 - transmitted);
                break;
            }
            float bg[3];
            rel_background(ic->scene, ic->desc, tracer, ray.dir, bg);
            rel_emitter_colour e = rel_emitter_rgb(bg);
            rel_colour_add_seen(mode, &cf, &beta, 1.0 / lab_stretch, &e, 1.0, L);
            /* Distant lights light the scene but, as in Cycles, are not seen by the camera. */
            if (!straight)
                add_distant(ic, classical ? NULL : &tracer->lab_from_source, ray.dir,
                            prev_bsdf_pdf, chain_stretch, &cf, &beta, L);
            break;
        }
        /* Into the rest frame of the surface hit. */
        rel_colour_cross(mode, &cf, &beta, 1.0 / hit.stretch, &cf, &beta);
        const rel_mesh *m = &scene->meshes[hit.mesh];
        const rel_material *mat = &scene->materials[m->material_indices[hit.prim]];
        const float *le = mat->emission;
        if ((le[0] > 0.0f || le[1] > 0.0f || le[2] > 0.0f) &&
            (!m->one_sided_emission || rel_hit_front(m, &hit))) {
            double w = 1.0;
            if (nee && bounce > 0 && !isinf(prev_bsdf_pdf)) {
                /* Found by bouncing, but light sampling could have found it too (after a
                 * specular bounce it could not: full weight). */
                rel_light_tri t;
                double prob = rel_lights_prob(&ic->lights, scene, hit.mesh, hit.prim, classical,
                                              &t);
                rel_event x_e = event_between(ic, prev_group, hit.group, prev_event);
                double p_light = light_pdf(prob, t.area, t.normal, x_e.x, hit.event_group.x,
                                           1.0 / (chain_stretch * hit.stretch));
                w = power_heuristic(prev_bsdf_pdf, p_light);
            }
            w *= emission_factor(m, rel_v3_scale(hit.dir_group, -1.0));
            rel_emitter_colour e = material_emitter(mat);
            rel_colour_add_seen(mode, &cf, &beta, 1.0, &e, w, L);
        }
        if (bounce >= d->max_bounces)
            break;
        /* The surface's lobes: diffuse, ideal mirror, ideal dielectric, chosen with probability
         * proportional to their largest channel. */
        float base[3];
        rel_surface_color(ic->scene, m, mat, &hit, base);
        const float *kd = base, *km = mat->mirror, *kg = mat->glass, *kt = mat->transparent;
        /* Lobes are chosen by their RGB colours, the same for every wavelength, so one path
         * serves all channels. */
        double wd = fmax(kd[0], fmax(kd[1], kd[2])), wm = fmax(km[0], fmax(km[1], km[2]));
        /* A Fresnel-blended mirror reflects up to its grazing colour: chosen often enough for
         * its highlights. */
        if (mat->mirror_ior > 0.0f)
            wm = fmax(wm, 0.25 * mat->mirror_grazing);
        double wg = fmax(kg[0], fmax(kg[1], kg[2])), wt = fmax(kt[0], fmax(kt[1], kt[2]));
        double wsum = wd + wm + wg + wt;
        /* A rough mirror is a GGX lobe (sampled and light-sampled like the diffuse one); a
         * smooth one stays an ideal reflection. */
        double ggx_alpha = (double)mat->roughness * (double)mat->roughness;
        int glossy = wm > 0.0 && ggx_alpha > 1e-3;
        if (!(wsum > 0.0))
            break; /* a pure emitter reflects nothing */
        /* Bounce in the surface's rest frame. */
        rel_vec3 ng, ns;
        rel_hit_normals(m, &hit, &ng, &ns);
        /* The next rays leave the hit event, offset along the geometric normal (to the side they
         * leave by) by a margin far above single-precision rounding at the group's scale, so they
         * cannot hit their own triangle again. */
        const rel_group *g = &scene->accel->groups[hit.group];
        double eps = 1e-5 * g->rest.radius + 1e-9;
        rel_event origin = {rel_v3_madd(hit.event_group.x, ng, eps), hit.event_group.t};

        /* The lobes' colours in this frame's channels. */
        double kd_ch[REL_MAX_CHANNELS], km_ch[REL_MAX_CHANNELS];
        rel_colour_reflectance(mode, &cf, kd, kd_ch);
        rel_colour_reflectance(mode, &cf, km, km_ch);
        rough_lobes rl = {kd_ch, km_ch, nch, wd / wsum, glossy ? wm / wsum : 0.0,
                          ggx_alpha * ggx_alpha, ns,
                          mat->principled_diffuse ? fmax((double)mat->roughness, 1e-300) : 0.0,
                          mat->mirror_ior, mat->mirror_grazing};
        rel_vec3 wi = rel_v3_scale(hit.dir_group, -1.0);
        int rough = wd > 0.0 || glossy;
        if (nee && rough) {
            /* Next-event estimation for the diffuse lobe: a point y on an emitter, in the
             * emitter's rest frame, and the backward ray from the shading event to where y was
             * when its light left. */
            double prob;
            const rel_light_tri *lt = rel_lights_pick(&ic->lights, rel_rng_unit(rng), &prob);
            double u1 = rel_rng_unit(rng), u2 = rel_rng_unit(rng);
            double su = sqrt(u1);
            rel_vec3 y = rel_v3_madd(rel_v3_madd(lt->p0, lt->e1, 1.0 - su), lt->e2, su * u2);
            rel_event x_e = event_between(ic, hit.group, lt->group, origin);
            rel_vec3 d_e = rel_v3_normalize(rel_v3_sub(y, x_e.x));
            double stretch_es;
            rel_vec3 d_s = direction_between(ic, lt->group, hit.group, d_e, &stretch_es);
            double cos_s = rel_v3_dot(ns, d_s);
            double p_light = light_pdf(prob, lt->area, lt->normal, x_e.x, y, stretch_es);
            double trans[REL_MAX_CHANNELS];
            if (cos_s > 0.0 && rel_v3_dot(ng, d_s) > 0.0 && p_light > 0.0 &&
                shadow_through(ic, hit.group, origin, d_s, lt, &y, &cf, trans, traversals)) {
                const rel_mesh *lm = &scene->meshes[lt->mesh];
                rel_emitter_colour e =
                    material_emitter(&scene->materials[lm->material_indices[lt->prim]]);
                double f[REL_MAX_CHANNELS];
                double p_b = rough_eval(&rl, wi, d_s, f);
                double w = power_heuristic(p_light, p_b);
                w *= emission_factor(lm, rel_v3_scale(d_e, -1.0));
                /* The emitter's light crosses from its frame into this one. */
                rel_weights wf = beta;
                rel_weights_scale(mode, &wf, f, cos_s / p_light * w);
                rel_weights_scale(mode, &wf, trans, 1.0);
                rel_colour_add_seen(mode, &cf, &wf, stretch_es, &e, 1.0, L);
            }
        }

        if (d->light_sampling && rough && scene->distant_count > 0) {
            /* Next-event estimation of a distant light: a direction in its disk, uniform in its
             * own frame, aberrated into the surface's frame; visible if the ray escapes. */
            uint32_t li = (uint32_t)(rel_rng_unit(rng) * scene->distant_count);
            li = li < scene->distant_count ? li : scene->distant_count - 1;
            const rel_distant_light *l = &scene->distant[li];
            double cz = 1.0 - rel_rng_unit(rng) * (1.0 - l->cos_half);
            double sz = sqrt(fmax(0.0, 1.0 - cz * cz)), phi = 2.0 * REL_PI * rel_rng_unit(rng);
            rel_vec3 a = l->axis;
            rel_vec3 t = fabs(a.x) < 0.9 ? rel_v3(1, 0, 0) : rel_v3(0, 1, 0);
            rel_vec3 b1 = rel_v3_normalize(rel_v3_cross(a, t)), b2 = rel_v3_cross(a, b1);
            rel_vec3 dl = rel_v3_add(rel_v3_scale(a, cz), rel_v3_add(rel_v3_scale(b1, sz * cos(phi)),
                                                                     rel_v3_scale(b2, sz * sin(phi))));
            double s1 = 1.0, s2 = 1.0;
            rel_vec3 d_s = dl;
            if (!classical) {
                rel_vec3 d_lab = rel_boost_backward_dir(&l->lab_from, dl, &s1);
                d_s = rel_boost_backward_dir(&scene->accel->groups[hit.group].frame.boost, d_lab, &s2);
            }
            double cos_s = rel_v3_dot(ns, d_s);
            if (cos_s > 0.0 && rel_v3_dot(ng, d_s) > 0.0) {
                /* The map light -> surface has stretch s1 s2, so surface -> light 1 / (s1 s2). */
                double p_light = distant_pdf(l, scene->distant_count, 1.0 / (s1 * s2));
                double trans[REL_MAX_CHANNELS];
                if (shadow_through(ic, hit.group, origin, d_s, NULL, NULL, &cf, trans,
                                   traversals)) {
                    double f[REL_MAX_CHANNELS];
                    double w = power_heuristic(p_light, rough_eval(&rl, wi, d_s, f));
                    rel_weights wf = beta;
                    rel_weights_scale(mode, &wf, f, cos_s / p_light * w);
                    rel_weights_scale(mode, &wf, trans, 1.0);
                    rel_emitter_colour e = rel_emitter_rgb(l->radiance);
                    rel_colour_add_seen(mode, &cf, &wf, s1 * s2, &e, 1.0, L);
                }
            }
        }

        double pick = rel_rng_unit(rng) * wsum;
        rel_vec3 dir, din = hit.dir_group;
        const float *tint;
        float mirror_tint[3];
        double lobe_prob;
        int specular = 1;
        double rough_weight[REL_MAX_CHANNELS] = {0.0}, rough_pdf = 0.0;
        if (pick < wd || (glossy && pick < wd + wm)) {
            /* One of the rough lobes draws the direction; the estimate divides by the mixture
             * density of both, so either choice gives the same weight. */
            double u1 = rel_rng_unit(rng), u2 = rel_rng_unit(rng);
            if (pick < wd) {
                dir = cosine_direction(ns, u1, u2);
            } else {
                rel_vec3 h = ggx_sample_normal(ns, rl.a2, u1, u2);
                dir = rel_v3_madd(rel_v3_scale(wi, -1.0), h, 2.0 * rel_v3_dot(wi, h));
            }
            double f[REL_MAX_CHANNELS];
            rough_pdf = rough_eval(&rl, wi, dir, f);
            if (!(rough_pdf > 0.0))
                break;
            double co = rel_v3_dot(ns, dir);
            for (uint32_t c = 0; c < nch; c++)
                rough_weight[c] = f[c] * co / rough_pdf;
            tint = NULL;
            lobe_prob = 1.0;
            specular = 0;
        } else if (pick < wd + wm) {
            dir = rel_v3_madd(din, ns, -2.0 * rel_v3_dot(din, ns));
            tint = km;
            if (mat->mirror_ior > 0.0f) {
                double blend = fresnel_blend(rel_v3_dot(din, ns), mat->mirror_ior);
                for (int c = 0; c < 3; c++)
                    mirror_tint[c] = (float)(km[c] + (mat->mirror_grazing - km[c]) * blend);
                tint = mirror_tint;
            }
            lobe_prob = wm / wsum;
        } else if (pick >= wd + wm + wg) {
            /* Transparent: straight on, through the surface. */
            dir = din;
            origin.x = rel_v3_madd(hit.event_group.x, ng, -eps);
            tint = kt;
            lobe_prob = wt / wsum;
            transmitted *= (kt[0] + kt[1] + kt[2]) / (3.0 * lobe_prob);
        } else {
            /* A dielectric: reflect with the Fresnel probability, else refract, at the surface
             * normal, or for a rough one at a microfacet normal drawn from GGX's visible
             * normals (Walter et al. 2007 for the microfacet dielectric, Heitz 2018 for the
             * sampling: the sample's weight is then G1(o), whichever way it goes). */
            double eta = rel_hit_front(m, &hit) ? 1.0 / mat->ior : mat->ior;
            rel_vec3 mn = ns;
            int rough_glass = ggx_alpha > 1e-3;
            if (rough_glass)
                mn = ggx_sample_visible_normal(ns, rel_v3_scale(din, -1.0), ggx_alpha,
                                               rel_rng_unit(rng), rel_rng_unit(rng));
            double cosi = -rel_v3_dot(din, mn);
            if (!(cosi > 0.0))
                break; /* the microfacet faces away: no contribution */
            double sin2t = eta * eta * (1.0 - cosi * cosi);
            double fresnel = 1.0, cost = 0.0;
            if (sin2t < 1.0) {
                cost = sqrt(1.0 - sin2t);
                double rs = (eta * cosi - cost) / (eta * cosi + cost);
                double rp = (cosi - eta * cost) / (cosi + eta * cost);
                fresnel = 0.5 * (rs * rs + rp * rp);
            }
            if (rel_rng_unit(rng) < fresnel) {
                dir = rel_v3_madd(din, mn, 2.0 * cosi);
            } else {
                dir = rel_v3_normalize(rel_v3_madd(rel_v3_scale(din, eta), mn, eta * cosi - cost));
                origin.x = rel_v3_madd(hit.event_group.x, ng, -eps); /* through the surface */
            }
            tint = kg;
            lobe_prob = wg / wsum;
            if (rough_glass) {
                /* The outgoing direction's Smith shadowing, on its side of the microfacet. */
                double co = rel_v3_dot(dir, ns), oh = rel_v3_dot(dir, mn);
                if (!(-rel_v3_dot(din, ns) > 0.0) || !(oh * co > 0.0))
                    break;
                double micro = ggx_g1(fabs(co), ggx_alpha * ggx_alpha);
                if (!(micro > 0.0))
                    break;
                lobe_prob /= micro; /* the weight divides by the lobe's probability */
            }
        }
        /* A reflection must leave on the incoming side, a refraction on the other. */
        double side = rel_v3_dot(dir, ng);
        int through = rel_v3_dot(rel_v3_sub(origin.x, hit.event_group.x), ng) < 0.0;
        if (!(through ? side < 0.0 : side > 0.0))
            break;
        if (tint != kt)
            straight = 0;
        if (tint) {
            double tint_ch[REL_MAX_CHANNELS];
            rel_colour_reflectance(mode, &cf, tint, tint_ch);
            rel_weights_scale(mode, &beta, tint_ch, 1.0 / lobe_prob);
        } else {
            rel_weights_scale(mode, &beta, rough_weight, 1.0);
        }
        if (bounce + 1 >= ROULETTE_AFTER) {
            double q = rel_weights_max(mode, &beta);
            q = q < 0.95 ? q : 0.95;
            if (!(rel_rng_unit(rng) < q))
                break;
            rel_weights_scale(mode, &beta, NULL, 1.0 / q);
            transmitted /= q;
        }
        if (tint == kt) {
            /* Straight through: the ray goes on from the same shading event as before. */
            chain_stretch *= hit.stretch;
        } else {
            /* An emitter seen next by a specular bounce cannot be light-sampled: full weight. */
            prev_bsdf_pdf = specular ? INFINITY : rough_pdf;
            prev_event = origin;
            prev_group = hit.group;
            chain_stretch = 1.0;
        }
        ray.origin = origin;
        ray.dir = dir;
        ray.s_min = 0.0;
        ray.s_max = INFINITY;
        tracer = &ic->group_tracers[hit.group];
    }
    /* Premultiplied: an escaped camera ray on a transparent film contributes nothing. */
    rel_colour_to_rgb(mode, &cam_cf, L, rgba);
    rgba[3] = alpha;
}
