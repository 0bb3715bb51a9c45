/* The denoiser's data (Denoising Albedo and Denoising Normal) against what each scene's
 * geometry and colours say they must be. */
#include "test.h"
#include "render_util.h"

#include <math.h>
#include <string.h>

enum { W = 24, H = 18 };

/* What stands in front of the camera (at the origin, looking down -z): a wall at z = -6 and,
 * behind the camera, one at z = +6 with base colour `back`. */
typedef struct wall_case {
    rel_material_desc front;
    double front_velocity;    /* along z, in c */
    rel_doppler_mode doppler;
    int searchlight;
} wall_case;

static void set_rgb(float out[3], float r, float g, float b)
{
    out[0] = r;
    out[1] = g;
    out[2] = b;
}

static rel_result render_walls(const wall_case *wc, test_film *f)
{
    rel_context_t ctx;
    rel_scene_t scene;
    rel_result r = rel_context_create(test_print_error, NULL, &ctx);
    if (r != REL_OK)
        return r;
    rel_scene_create(ctx, &scene);
    uint32_t front, back;
    rel_material_desc bd;
    rel_material_desc_default(&bd);
    bd.name = "back wall";
    set_rgb(bd.base_color, 0.5f, 0.25f, 1.0f);
    r = rel_scene_add_material(scene, &wc->front, &front);
    if (r == REL_OK)
        r = rel_scene_add_material(scene, &bd, &back);
    if (r == REL_OK)
        r = test_add_wall(scene, "Front", front, -6.0, wc->front_velocity);
    if (r == REL_OK)
        r = test_add_wall(scene, "Back", back, 6.0, 0.0);
    rel_camera_desc cam;
    test_camera_desc(&cam, 0.5);
    cam.observation_time = 0.0;
    rel_render_desc rd;
    test_render_desc(&rd, W, H);
    rd.integrator = REL_INTEGRATOR_PATH;
    rd.samples = 8;
    rd.filter_width = 1.5;
    rd.doppler = wc->doppler;
    rd.searchlight = wc->searchlight;
    rd.film_transparent = 0;
    rd.background[0] = rd.background[1] = rd.background[2] = 0.3f;
    if (r == REL_OK)
        r = rel_render(scene, &cam, &rd, &f->film, NULL);
    rel_scene_destroy(scene);
    rel_context_destroy(ctx);
    return r;
}

/* The largest difference of a 3-float pass from the same value everywhere. */
static double worst_from(const float *pass, const double want[3])
{
    double worst = 0.0;
    for (size_t i = 0; i < (size_t)W * H; i++)
        for (int c = 0; c < 3; c++)
            worst = fmax(worst, fabs(pass[3 * i + c] - want[c]));
    return worst;
}

static void front_material(rel_material_desc *md, const char *name)
{
    rel_material_desc_default(md);
    md->name = name;
}

/* A diffuse wall: its colour and its normal, facing the camera; the same when the wall comes
 * at 0.6c with spectral Doppler and the searchlight effect, which change the image, not the
 * surface's colour in its rest frame. */
REL_TEST(denoising, a_diffuse_wall_shows_its_colour_and_normal)
{
    for (int moving = 0; moving < 2; moving++) {
        wall_case wc;
        memset(&wc, 0, sizeof wc);
        front_material(&wc.front, "diffuse");
        set_rgb(wc.front.base_color, 0.6f, 0.3f, 0.2f);
        wc.front_velocity = moving ? 0.6 : 0.0;
        wc.doppler = moving ? REL_DOPPLER_SPECTRAL : REL_DOPPLER_OFF;
        wc.searchlight = moving;
        test_film f;
        CHECK(test_film_alloc(&f, W, H) == 0);
        CHECK(render_walls(&wc, &f) == REL_OK);
        const double colour[3] = {0.6, 0.3, 0.2}, facing[3] = {0.0, 0.0, -1.0};
        double ea = worst_from(f.film.denoising_albedo, colour);
        double en = worst_from(f.film.denoising_normal, facing);
        fprintf(stderr, "diffuse wall%s: albedo off by %.2g, normal by %.2g\n",
                moving ? " at 0.6c" : "", ea, en);
        CHECK(ea < 1e-6);
        CHECK(en < 1e-6);
        CHECK(test_film_finite(&f));
        test_film_free(&f);
    }
}

/* A mirror shows the surface it reflects: the back wall's colour times the mirror's, and the
 * back wall's normal (facing the reflected ray, so away from the camera: +z in its axes). A
 * rough glossy lobe (roughness 0.5, alpha 0.25) is diffuse-like: it shows its own colour and
 * normal; a sharp one (roughness 0.2, alpha 0.04) is still specular-like. */
REL_TEST(denoising, a_mirror_shows_what_it_reflects)
{
    const float roughness[3] = {0.0f, 0.2f, 0.5f};
    for (int k = 0; k < 3; k++) {
        wall_case wc;
        memset(&wc, 0, sizeof wc);
        front_material(&wc.front, "mirror");
        set_rgb(wc.front.mirror, 0.8f, 0.9f, 0.5f);
        wc.front.roughness = roughness[k];
        test_film f;
        CHECK(test_film_alloc(&f, W, H) == 0);
        CHECK(render_walls(&wc, &f) == REL_OK);
        const double seen[3] = {0.8 * 0.5, 0.9 * 0.25, 0.5 * 1.0}, away[3] = {0.0, 0.0, 1.0};
        const double own[3] = {0.8, 0.9, 0.5}, facing[3] = {0.0, 0.0, -1.0};
        int sharp = roughness[k] < 0.3f;
        const double *want = sharp ? seen : own;
        double mean_nz = 0.0;
        int exact = 0;
        for (size_t i = 0; i < (size_t)W * H; i++) {
            mean_nz += f.film.denoising_normal[3 * i + 2] / (W * H);
            double e = 0.0;
            for (int c = 0; c < 3; c++)
                e = fmax(e, fabs(f.film.denoising_albedo[3 * i + c] - want[c]));
            exact += e < 1e-6;
        }
        fprintf(stderr, "glossy wall of roughness %.1f: albedo exact in %d of %d pixels, mean "
                "normal z %.4f\n", roughness[k], exact, W * H, mean_nz);
        if (k == 0) {
            CHECK(exact == W * H);
            CHECK(worst_from(f.film.denoising_normal, away) < 1e-6);
        } else if (!sharp) {
            CHECK(exact == W * H);
            CHECK(worst_from(f.film.denoising_normal, facing) < 1e-6);
        } else {
            /* (the lobe's tail sends a few rays past the back wall's edges, to the sky) */
            CHECK(exact >= 0.9 * W * H);
            CHECK(mean_nz > 0.98);
        }
        test_film_free(&f);
    }
}

/* An emitter (nothing reflected) seen directly: the denoiser is shown its light as the image
 * shows it, moving at 0.5c away with spectral Doppler and the searchlight effect. A pane of
 * transparent film before it passes its light on, tinted. */
REL_TEST(denoising, an_emitter_shows_its_light_as_seen)
{
    for (int tinted = 0; tinted < 2; tinted++) {
        wall_case wc;
        memset(&wc, 0, sizeof wc);
        front_material(&wc.front, "glow");
        set_rgb(wc.front.emission, 2.0f, 1.0f, 0.5f);
        if (tinted) {
            set_rgb(wc.front.transparent, 0.5f, 0.5f, 0.5f);
        }
        wc.front_velocity = -0.5;
        wc.doppler = REL_DOPPLER_SPECTRAL;
        wc.searchlight = 1;
        test_film f;
        CHECK(test_film_alloc(&f, W, H) == 0);
        CHECK(render_walls(&wc, &f) == REL_OK);
        double worst = 0.0, peak = 0.0, shift = 0.0;
        for (size_t i = 0; i < (size_t)W * H; i++)
            for (int c = 0; c < 3; c++) {
                double image = f.film.rgba[4 * i + c];
                worst = fmax(worst, fabs(f.film.denoising_albedo[3 * i + c] - image));
                peak = fmax(peak, image);
                shift = fmax(shift, fabs(image - wc.front.emission[c]));
            }
        fprintf(stderr, "emitter%s at -0.5c: albedo vs image %.2g of a peak %.3g (the shift "
                "moved the image by up to %.3g)\n", tinted ? " behind its own film" : "", worst,
                peak, shift);
        CHECK(shift > 0.3);   /* the physics is in the image */
        CHECK(worst <= 1e-6 * peak);
        test_film_free(&f);
    }
}
