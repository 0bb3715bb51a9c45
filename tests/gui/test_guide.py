"""The effects as the user guide shows them, each a setting of Render Properties > Relativity,
in the viewport's Rendered shading in camera view: Blender's default cube moving at 0.3c
towards the camera's right. Each step must change the image the way the physics says; the
screenshots (tests/gui-shots/guide-*.png in the build tree) are the guide's pictures
(tools/guide_images.sh copies them into docs/images/guide/)."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gui_harness as gui  # noqa: E402
from viewport_helpers import camera_frame, refined, rendered_view, window_pixels  # noqa: E402


def cube_pixels(img):
    """The cube's pixels: brighter than the grey background."""
    return img.mean(axis=2) > img.mean() + 0.08


def test_guide_effects_one_by_one():
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    scene.render.resolution_x, scene.render.resolution_y = 320, 240
    scene.view_settings.view_transform = 'Standard'
    s = scene.relativistic
    s.integrator = 'PATH'
    # Eight samples are plenty for the checks below; the guide's pictures take more
    # (REL_GUIDE_SAMPLES=24, tools/guide_images.sh).
    samples = int(os.environ.get("REL_GUIDE_SAMPLES", "8"))
    s.preview_samples = samples
    s.light_speed = 10.0
    cube = bpy.data.objects["Cube"]
    camera = scene.camera
    # Towards the camera's right and a little towards the camera: 0.3c. Light from the cube takes
    # distance / c to arrive, over which the cube moves 0.3 x distance: its Blender pose is set
    # for half that time before the frame, so the classical snapshot (where the cube is at the
    # frame's time) and the delayed view (where it was when its light left) are both in view.
    right = np.array(camera.matrix_world)[:3, 0]
    toward = np.array(camera.matrix_world)[:3, 2]
    v = 0.3 * (0.8 * right + 0.6 * toward) / np.linalg.norm(0.8 * right + 0.6 * toward)
    distance = float(np.linalg.norm(np.array(camera.matrix_world)[:3, 3]))
    t0 = scene.frame_current * scene.render.fps_base / scene.render.fps
    s.reference_time = t0 - 0.5 * distance / s.light_speed
    cube["velocity"] = tuple(float(x) for x in v)
    area = rendered_view(camera_view=True)
    shots = {}
    steps = [("classical", dict(light_delay=False, doppler='OFF', searchlight=False)),
             ("light_delay", dict(light_delay=True, doppler='OFF', searchlight=False)),
             ("doppler", dict(light_delay=True, doppler='SPECTRAL', searchlight=False)),
             ("searchlight", dict(light_delay=True, doppler='SPECTRAL', searchlight=True))]
    for name, values in steps:
        for key, value in values.items():
            setattr(s, key, value)
        yield 0.3
        yield from gui.wait_until(lambda: refined(samples), timeout=90)
        yield 0.3
        box = camera_frame(area, scene)
        path = gui.screenshot(f"guide-{name}", area)
        full = gui.screenshot(f"guide-{name}-window")
        shots[name] = window_pixels(full, box)
        os.remove(full)
        print(f"{name}: {path}")
    classical, delay, doppler, search = (shots[k] for k in
                                          ("classical", "light_delay", "doppler", "searchlight"))
    # Light delay: the cube is seen where it was when its light left it, to the left of (behind)
    # where the classical snapshot puts it, and rotated (Terrell): a different outline.
    mc, md = cube_pixels(classical), cube_pixels(delay)
    xc = np.nonzero(mc.any(axis=0))[0].mean() / mc.shape[1]
    xd = np.nonzero(md.any(axis=0))[0].mean() / md.shape[1]
    changed = float(np.mean(mc != md))
    print(f"cube centre: classical {xc:.3f}, with light delay {xd:.3f} of the width; outline "
          f"differs on {100 * changed:.1f}% of the frame")
    assert xd < xc - 0.03 and changed > 0.02, (xc, xd, changed)
    # Spectral Doppler: an approaching cube is blue-shifted: blue over red grows.
    def ratio(img, mask):
        rgb = img[mask].mean(axis=0)
        return rgb[2] / max(rgb[0], 1e-3), rgb

    rd, rgb_d = ratio(delay, md)
    rs, rgb_s = ratio(doppler, cube_pixels(doppler) | md)
    print(f"blue/red on the cube: Doppler off {rd:.3f} {rgb_d}, spectral {rs:.3f} {rgb_s}")
    assert rs > 1.1 * rd, (rd, rs)
    # The searchlight effect: light from an approaching source is brighter.
    bs = search[cube_pixels(search) | md].mean()
    bd = doppler[cube_pixels(doppler) | md].mean()
    print(f"cube brightness: without searchlight {bd:.3f}, with {bs:.3f}")
    assert bs > 1.05 * bd, (bd, bs)


gui.run(globals(), timeout=280)
