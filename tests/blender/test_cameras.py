"""Blender's cameras through the engine against Cycles at rest: the four panoramas, depth of
field and the motion blur of a slowly moving object. Emitters on a black World, so that both
engines show the same radiance whatever their lighting. Run inside headless Blender (see
harness)."""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, render_to, tmpdir  # noqa: E402

CUBE_V = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
CUBE_F = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def emitter(name, color):
    return harness.shader(name, "ShaderNodeEmission", color, Strength=1.0)


def cube(name, location, size, color):
    obj = add_mesh_object(name, [tuple(size * c for c in v) for v in CUBE_V], CUBE_F,
                          mats=(emitter(name, color),), location=location)
    return obj


def ours_and_cycles(scene, samples, label):
    """The scene rendered by us (path tracing, direct emission only) and by Cycles, RGBA."""
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', samples, 0
    scene.render.film_transparent = True
    d = tmpdir()
    scene.render.engine = 'RELATIVISTIC'
    ours = render_to(os.path.join(d, f"{label}_ours.exr"))
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.samples = samples
    c.use_denoising = c.use_adaptive_sampling = False
    c.max_bounces = 0
    theirs = render_to(os.path.join(d, f"{label}_cycles.exr"))
    scene.render.engine = 'RELATIVISTIC'
    return ours, theirs


def panorama_scene():
    """Coloured emitting cubes all around a camera at the origin looking along +X."""
    scene = clear_scene(96, 48)
    for i, (x, y, z, col) in enumerate(((6, 0, 0, (1, 0.2, 0.1)), (3, 4, 1, (0.1, 1, 0.2)),
                                        (-2, -5, -1, (0.2, 0.3, 1)), (-6, 1, 2, (1, 1, 0.2)),
                                        (1, -3, -3, (0.9, 0.2, 0.9)))):
        cube(f"Cube {i}", (x, y, z), 0.8, col)
    cam = add_camera(location=(0, 0, 0), rotation=(math.pi / 2, 0, -math.pi / 2))
    cam.data.type = 'PANO'
    return scene, cam


def panorama_settings(cam):
    return cam.data if hasattr(cam.data, "panorama_type") else cam.data.cycles


def test_panoramas_match_cycles():
    """Equirectangular (full and a latitude/longitude range), fisheye equidistant and
    equisolid, and mirror ball: the coverage of every emitter and its colour agree with Cycles
    pixel by pixel, but for the edges' filtering."""
    scene, cam = panorama_scene()
    pano = panorama_settings(cam)
    cases = [("equirectangular", 'EQUIRECTANGULAR', {}),
             ("equirectangular range", 'EQUIRECTANGULAR',
              {"latitude_min": -0.6, "latitude_max": 1.0, "longitude_min": -2.0,
               "longitude_max": 2.5}),
             ("fisheye equidistant", 'FISHEYE_EQUIDISTANT', {"fisheye_fov": math.radians(230)}),
             ("fisheye equisolid", 'FISHEYE_EQUISOLID', {"fisheye_lens": 8.0,
                                                          "fisheye_fov": math.radians(200)}),
             ("mirror ball", 'MIRRORBALL', {})]
    failures = []
    for label, kind, settings in cases:
        pano.panorama_type = kind
        for key, value in settings.items():
            setattr(pano, key, value)
        ours, theirs = ours_and_cycles(scene, 16, label.replace(" ", "_"))
        cover_ours, cover_theirs = ours[..., 3] > 0.5, theirs[..., 3] > 0.5
        differ = np.mean(cover_ours != cover_theirs)
        both = cover_ours & cover_theirs
        colour = np.abs(ours[..., :3][both] - theirs[..., :3][both]).mean() if both.any() else 1
        print(f"{label}: coverage {cover_theirs.mean():.3f} of the image, differing pixels "
              f"{differ:.4f}, mean colour difference where both cover {colour:.4f}")
        if not (differ < 0.02 and colour < 0.03 and cover_theirs.mean() > 0.01):
            failures.append((label, differ, colour))
    assert not failures, failures


def test_depth_of_field_matches_cycles():
    """A thin lens at f/0.4 focused on the middle of three emitting cubes at 3, 6 and 12 units:
    the blur of the near and far ones matches Cycles block by block."""
    scene = clear_scene(80, 60)
    cube("Near", (-1.2, 3.0, -0.3), 0.35, (1.0, 0.3, 0.1))
    cube("Middle", (0.2, 6.0, 0.2), 0.6, (0.2, 1.0, 0.3))
    cube("Far", (2.5, 12.0, 0.8), 1.2, (0.3, 0.4, 1.0))
    cam = add_camera(location=(0, 0, 0), rotation=(math.pi / 2, 0, 0), lens=35.0)
    cam.data.dof.use_dof = True
    cam.data.dof.focus_distance = 6.0
    cam.data.dof.aperture_fstop = 0.4
    ours, theirs = ours_and_cycles(scene, 256, "dof")

    def blocks(img, b=4):
        h, w = img.shape[0] // b, img.shape[1] // b
        return img[:h * b, :w * b].reshape(h, b, w, b, 4).mean(axis=(1, 3))
    bo, bt = blocks(ours), blocks(theirs)
    lit = bt[..., 3] > 0.05
    rel = np.abs(bo[..., :3] - bt[..., :3])[lit].max(axis=-1) / np.maximum(
        bt[..., :3][lit].max(axis=-1), 0.05)
    print(f"depth of field: {lit.sum()} lit blocks, relative difference median "
          f"{np.median(rel):.3f}, 90th percentile {np.percentile(rel, 90):.3f}; alpha sums "
          f"ours {ours[..., 3].sum():.1f}, Cycles {theirs[..., 3].sum():.1f}")
    assert abs(ours[..., 3].sum() - theirs[..., 3].sum()) < 0.03 * theirs[..., 3].sum()
    assert np.median(rel) < 0.06 and np.percentile(rel, 90) < 0.2, rel


def test_bokeh_shapes_and_focus_object_match_cycles():
    """A polygonal aperture (6 blades, turned 0.3 rad), an anamorphic ratio of 2 and the focus
    set by an object rather than a distance: the defocused highlights' shapes match Cycles'."""
    scene = clear_scene(96, 72)
    for i, (x, z) in enumerate(((-1.6, 0.8), (0.0, -0.6), (1.7, 0.5))):
        cube(f"Spark {i}", (x, 9.0, z), 0.12, (1.0, 0.9, 0.6))
    target = bpy.data.objects.new("Focus", None)
    target.location = (0.0, 3.0, 5.0)  # 3 units along the view axis, off to the side
    scene.collection.objects.link(target)
    cam = add_camera(location=(0, 0, 0), rotation=(math.pi / 2, 0, 0), lens=50.0)
    dof = cam.data.dof
    dof.use_dof, dof.focus_object, dof.aperture_fstop = True, target, 0.1
    dof.aperture_blades, dof.aperture_rotation, dof.aperture_ratio = 6, 0.3, 2.0
    ours, theirs = ours_and_cycles(scene, 512, "bokeh")
    cover_ours, cover_theirs = ours[..., 3] > 0.02, theirs[..., 3] > 0.02
    differ = (cover_ours != cover_theirs).sum() / max(cover_theirs.sum(), 1)
    print(f"bokeh: {cover_theirs.sum()} covered pixels in Cycles, {cover_ours.sum()} in ours, "
          f"{differ:.3f} of them differ; alpha sums ours {ours[..., 3].sum():.2f}, Cycles "
          f"{theirs[..., 3].sum():.2f}")
    assert cover_theirs.sum() > 200  # the highlights are wide: the focus object was used
    assert differ < 0.15, differ  # (edge pixels of faint, noisy rims)
    assert abs(ours[..., 3].sum() - theirs[..., 3].sum()) < 0.03 * theirs[..., 3].sum()


def test_slow_motion_blur_matches_cycles():
    """An emitter moving at 30 units a second (light speed 1e6: no relativity to speak of)
    blurs over a shutter of 0.8 frames as Cycles blurs the same motion keyframed."""
    scene = clear_scene(96, 32)
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.relativistic.light_speed = 1e6
    scene.relativistic.reference_time = 1.0
    bar = cube("Bar", (0.0, 8.0, 0.0), 0.4, (1.0, 0.8, 0.3))
    add_camera(location=(0, 0, 0), rotation=(math.pi / 2, 0, 0), lens=50.0)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = 0.8
    scene.frame_set(24)  # t0 = 1 s = the reference time: the bar is where its transform says
    # Ours: the velocity property, 30 units a second = 30 / light_speed c along +X.
    speed = 30.0
    bar["velocity"] = (speed / scene.relativistic.light_speed, 0.0, 0.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 256, 0
    scene.render.film_transparent = True
    d = tmpdir()
    ours = render_to(os.path.join(d, "blur_ours.exr"))
    # Cycles: the same motion as keyframes, linear through the frame.
    del bar["velocity"]
    for frame, x in ((23, -speed / 24), (25, speed / 24)):
        bar.location.x = x
        bar.keyframe_insert("location", index=0, frame=frame)
    for fc in harness.fcurves(bar.animation_data.action):
        for k in fc.keyframe_points:
            k.interpolation = 'LINEAR'
    scene.frame_set(24)
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.samples, c.use_denoising, c.use_adaptive_sampling, c.max_bounces = 256, False, False, 0
    theirs = render_to(os.path.join(d, "blur_cycles.exr"))
    scene.render.engine = 'RELATIVISTIC'
    # The blur profile along the motion: column sums of alpha.
    po, pt = ours[..., 3].sum(axis=0), theirs[..., 3].sum(axis=0)
    width_ours, width_theirs = (po > 0.05 * po.max()).sum(), (pt > 0.05 * pt.max()).sum()
    diff = np.abs(po - pt).sum() / pt.sum()
    print(f"motion blur: streak {width_ours} px (Cycles {width_theirs} px), profile difference "
          f"{diff:.3f}")
    assert abs(width_ours - width_theirs) <= 2, (width_ours, width_theirs)
    assert diff < 0.08, diff
    # Without motion blur the bar is sharp: the streak is its own width.
    scene.render.use_motion_blur = False
    bar.animation_data_clear()
    bar.location.x = 0.0
    bar["velocity"] = (speed / scene.relativistic.light_speed, 0.0, 0.0)
    sharp = render_to(os.path.join(d, "sharp.exr"))[..., 3].sum(axis=0)
    assert (sharp > 0.05 * sharp.max()).sum() < width_ours - 5


harness.run(globals())
