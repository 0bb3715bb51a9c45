"""What accuracy costs in time: renders the seed's scenes (scenes/build_scenes.py) with each
accuracy knob turned, measures render time and error against a converged reference, and writes
the measurements as JSON (and a few images as .npy) for bench/accuracy_report.py.

Run through the launcher (`make accuracy` does):
    relativistic-blender -b --factory-startup --python-exit-code 1 --python bench/accuracy.py -- OUTDIR
"""
import json
import math
import os
import sys
import time

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "scenes"))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "blender"))
import build_scenes  # noqa: E402
import harness  # noqa: E402

OUT = os.path.abspath(sys.argv[sys.argv.index("--") + 1])
SCENES = os.path.join(OUT, "scenes")
FRAME = 24
PERCENT = 40  # of the scenes' 480 x 270: 192 x 108 pixels


def prepare(scene):
    scene.render.resolution_percentage = PERCENT
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = 'OPEN_EXR'
    scene.render.image_settings.color_depth = '32'
    scene.render.image_settings.color_mode = 'RGBA'
    scene.view_settings.view_transform = 'Standard'
    scene.frame_set(FRAME)


def render(scene, name, **settings):
    """Renders the current scene with the given scene.relativistic settings; returns the linear
    RGB image and the wall time of the render (export included)."""
    s = scene.relativistic
    for key, value in settings.items():
        setattr(s, key, value)
    path = os.path.join(OUT, "renders", name + ".exr")
    scene.render.filepath = path
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t
    return harness.read_image(path)[..., :3].astype(np.float64), seconds


def rel_mse(img, ref):
    """Relative mean squared error on linear colour (per channel, eps 1e-2 against division by
    dark reference pixels)."""
    return float(np.mean((img - ref) ** 2 / (ref ** 2 + 1e-2)))


_RGB_TO_XYZ = np.array([[0.4123908, 0.3575843, 0.1804808],
                        [0.2126390, 0.7151687, 0.0721923],
                        [0.0193308, 0.1191948, 0.9505322]])
_WHITE = _RGB_TO_XYZ.sum(axis=1)


def lab(img):
    """CIELAB (D65) of scene-linear Rec.709, the white point being RGB (1, 1, 1)."""
    xyz = img @ _RGB_TO_XYZ.T / _WHITE
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(np.maximum(xyz, 0.0)),
                 xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], axis=-1)


def delta_e(img, ref, mask=None):
    """Mean CIE76 colour difference (over the mask's pixels)."""
    d = np.linalg.norm(lab(img) - lab(ref), axis=-1)
    return float(d[mask].mean() if mask is not None else d.mean())


def save_image(name, img):
    np.save(os.path.join(OUT, name + ".npy"), img.astype(np.float32))


def knob_samples(results):
    """Samples per pixel, with light sampling (next-event estimation with MIS) on and off, on the
    Cornell box with the mirror ball approaching and the glass ball receding at 0.5c."""
    scene = bpy.context.scene
    build_scenes.cornell_scene(SCENES, "cornell_balls")
    prepare(scene)
    ref, t_ref = render(scene, "cornell_ref", samples=2048, max_bounces=16, light_sampling=True,
                        seed=7)
    save_image("cornell_ref", ref)
    rows = []
    for ls in (True, False):
        for spp in (1, 2, 4, 8, 16, 32, 64, 128, 256):
            img, t = render(scene, f"cornell_{'ls' if ls else 'bsdf'}_{spp}", samples=spp,
                            max_bounces=8, light_sampling=ls, seed=0)
            rows.append({"light_sampling": ls, "samples": spp, "seconds": t,
                         "rel_mse": rel_mse(img, ref)})
            if spp == 16:
                save_image(f"cornell_{'ls' if ls else 'bsdf'}_16", img)
    results["samples"] = {"reference_seconds": t_ref, "reference_samples": 2048, "rows": rows}
    bounce_rows = []
    for bounces in (0, 1, 2, 3, 4, 6, 8, 12):
        img, t = render(scene, f"cornell_b{bounces}", samples=256, max_bounces=bounces,
                        light_sampling=True, seed=0)
        bounce_rows.append({"max_bounces": bounces, "seconds": t, "rel_mse": rel_mse(img, ref)})
    results["bounces"] = {"samples": 256, "rows": bounce_rows}
    # The classical snapshot of the same frame: what a non-relativistic renderer shows.
    img, t = render(scene, "cornell_classical", samples=256, max_bounces=8, light_delay=False)
    results["cornell_classical"] = {"seconds": t, "rel_mse": rel_mse(img, ref)}
    scene.relativistic.light_delay = True


def knob_wavelengths(results):
    """Hero wavelengths per camera sample, with spectral Doppler and the searchlight effect on the
    same Cornell box (the balls' light is Doppler shifted)."""
    scene = bpy.context.scene
    build_scenes.cornell_scene(SCENES, "cornell_balls")
    prepare(scene)
    common = dict(doppler='SPECTRAL', searchlight=True, max_bounces=8, light_sampling=True)
    ref, t_ref = render(scene, "spectral_ref", samples=1024, wavelengths=8, seed=7, **common)
    rows = []
    for wl in (1, 4, 8):
        for spp in (4, 16, 64, 256):
            img, t = render(scene, f"spectral_w{wl}_{spp}", samples=spp, wavelengths=wl, seed=0,
                            **common)
            rows.append({"wavelengths": wl, "samples": spp, "seconds": t,
                         "rel_mse": rel_mse(img, ref), "delta_e": delta_e(img, ref)})
    rgb, t_rgb = render(scene, "spectral_as_rgb", samples=64, doppler='OFF', searchlight=False,
                        seed=0)
    results["wavelengths"] = {"reference_seconds": t_ref, "rows": rows,
                              "rgb_no_doppler": {"samples": 64, "seconds": t_rgb,
                                                 "delta_e": delta_e(rgb, ref),
                                                 "rel_mse": rel_mse(rgb, ref)}}


def knob_doppler(results):
    """The seed's hue shift (and no Doppler at all) against converged spectral Doppler, on the
    seed's ship at 0.1c ... 0.9c (albedo integrator, as the seed's figures)."""
    scene = bpy.context.scene
    rows = []
    for speed in (0.1, 0.3, 0.5, 0.7, 0.9):
        name = f"ship_{speed:.1f}c"
        build_scenes.ship_scene(SCENES, name, speed)
        prepare(scene)
        ref, _ = render(scene, name + "_spectral", samples=512, wavelengths=8, seed=7,
                        doppler='SPECTRAL', searchlight=False, integrator='ALBEDO')
        mask = np.linalg.norm(ref - ref[0, 0], axis=-1) > 1e-3  # the hull, not the sky
        row = {"speed": speed, "pixels": int(mask.sum())}
        for mode in ('RGB_HUE', 'OFF'):
            img, t = render(scene, f"{name}_{mode}", samples=16, doppler=mode, seed=0,
                            searchlight=False, integrator='ALBEDO')
            row[mode] = {"delta_e": delta_e(img, ref, mask), "seconds": t}
            if speed == 0.5:
                save_image(f"ship_0.5c_{mode}", img)
        for spp in (16, 64):
            img, t = render(scene, f"{name}_spectral{spp}", samples=spp, wavelengths=4, seed=0,
                            doppler='SPECTRAL', searchlight=False, integrator='ALBEDO')
            row[f"SPECTRAL_{spp}"] = {"delta_e": delta_e(img, ref, mask), "seconds": t}
        if speed == 0.5:
            save_image("ship_0.5c_SPECTRAL", ref)
        rows.append(row)
    results["doppler"] = {"rows": rows}


def knob_classical(results):
    """The classical approximation (light delay off) against full relativity, on the seed's
    checkered cube moving right at 0.2c ... 0.9c."""
    scene = bpy.context.scene
    right = (9.5 / math.hypot(7.0, 9.5), 7.0 / math.hypot(7.0, 9.5), 0.0)
    rows = []
    for speed in (0.2, 0.4, 0.6, 0.8, 0.9):
        name = f"cube_right_{speed:.1f}c"
        build_scenes.cube_scene(SCENES, name, tuple(speed * c for c in right))
        prepare(scene)
        rel, t_rel = render(scene, name + "_rel", samples=16, light_delay=True)
        cls, t_cls = render(scene, name + "_classical", samples=16, light_delay=False)
        changed = float((np.abs(cls - rel).max(axis=-1) > 0.05).mean())
        rows.append({"speed": speed, "rel_mse": rel_mse(cls, rel), "changed_pixels": changed,
                     "seconds": t_rel, "classical_seconds": t_cls})
        if speed == 0.8:
            save_image("cube_0.8c_relativistic", rel)
            save_image("cube_0.8c_classical", cls)
    results["classical"] = {"rows": rows}


def main():
    os.makedirs(os.path.join(OUT, "renders"), exist_ok=True)
    os.makedirs(SCENES, exist_ok=True)
    results = {"resolution": [int(480 * PERCENT / 100), int(270 * PERCENT / 100)],
               "frame": FRAME}
    t = time.perf_counter()
    for knob in (knob_samples, knob_wavelengths, knob_doppler, knob_classical):
        knob(results)
        print(f"accuracy: {knob.__name__} done after {time.perf_counter() - t:.0f} s",
              flush=True)
    results["total_seconds"] = time.perf_counter() - t
    with open(os.path.join(OUT, "accuracy.json"), "w") as f:
        json.dump(results, f, indent=1)


main()
