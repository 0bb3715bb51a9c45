"""Adaptive sampling (Render Properties > Sampling > Noise Threshold) through Blender, against
Cycles' own on the same scene. Run inside headless Blender (see harness)."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, render_to, shader, tmpdir  # noqa: E402,E501

THRESHOLD, SAMPLES = 0.01, 512


def open_scene(width=64, height=48):
    """A diffuse floor with a block on it under a sun and a sky of one colour, seen from above
    the horizon: the sky's pixels have no noise, the floor's shadowed and lit parts have."""
    scene = clear_scene(width, height)
    scene.render.film_transparent = False
    world = bpy.data.worlds.new("Sky")
    scene.world = world
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.3, 0.4, 0.6, 1.0)
    floor = shader("Floor", "ShaderNodeBsdfDiffuse", (0.7, 0.65, 0.6))
    add_mesh_object("Floor", [(-20, -20, 0), (20, -20, 0), (20, 20, 0), (-20, 20, 0)],
                    [(0, 1, 2, 3)], mats=(floor,))
    verts = [(x, y, z) for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (0.0, 2.0)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    add_mesh_object("Block", verts, faces, mats=(shader("Block", "ShaderNodeBsdfDiffuse",
                                                        (0.2, 0.4, 0.8)),))
    sun = bpy.data.lights.new("Sun", 'SUN')
    sun.energy, sun.angle = 3.0, 0.2
    obj = bpy.data.objects.new("Sun", sun)
    obj.rotation_euler = (0.6, 0.3, 0.0)
    scene.collection.objects.link(obj)
    add_camera(location=(0.0, -9.0, 3.0), rotation=(1.35, 0.0, 0.0), lens=30.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', SAMPLES, 4
    s.use_adaptive_sampling, s.adaptive_threshold, s.adaptive_min_samples = True, THRESHOLD, 0
    c = scene.cycles
    c.samples, c.max_bounces, c.device = SAMPLES, 4, 'CPU'
    c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = 4
    c.use_denoising = False
    c.use_adaptive_sampling, c.adaptive_threshold, c.adaptive_min_samples = True, THRESHOLD, 0
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    return scene


def render_with_counts(scene, engine, folder):
    """The image and the samples each pixel took (Cycles' Debug Sample Count, ours Sample
    Count), rows from the top."""
    layer = scene.view_layers[0]
    layer.relativistic.pass_sample_count = True
    layer.cycles.pass_debug_sample_count = True
    scene.render.engine = engine
    layer.update_render_passes()
    tree = harness.compositor_tree(scene)
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    rl = tree.nodes.new("CompositorNodeRLayers")
    name = "Sample Count" if engine == 'RELATIVISTIC' else "Debug Sample Count"
    out = harness.FileOutput(tree, folder)
    out.add(rl.outputs[name], "count")
    out.finish(rl.outputs["Image"])
    image = render_to(os.path.join(folder, "image.exr"))[..., :3]
    counts = harness.read_image(out.path(folder, "count", scene.frame_current))[..., 0]
    return image, counts


def test_noise_threshold_spends_samples_as_cycles_does():
    """With the same Noise Threshold (0.01, Min Samples automatic: 64) both engines stop the
    sky's pixels, which have no noise, at the first check (80 samples, the first multiple of
    16 past the minimum), and spend about as many samples on the floor; the images agree.
    Ours, with its threshold off, takes all the samples."""
    scene = open_scene()
    d = tmpdir()
    ours, ours_n = render_with_counts(scene, 'RELATIVISTIC', os.path.join(d, "ours"))
    theirs, theirs_n = render_with_counts(scene, 'CYCLES', os.path.join(d, "cycles"))
    if theirs_n.max() <= 1.0:
        # Since 4.x the pass holds a fraction of the most samples any pixel took; counts are
        # multiples of 16 (the checks), so the smallest step between values is 16 samples.
        steps = np.diff(np.unique(theirs_n))
        theirs_n = np.round(theirs_n * 16.0 / steps.min())
    sky = np.all(np.abs(ours - np.array([0.3, 0.4, 0.6], np.float32)) < 1e-4, axis=2)
    # The sky away from the horizon: no pixel beside it samples on.
    inner = sky.copy()
    inner[1:] &= sky[:-1]
    inner[:-1] &= sky[1:]
    inner[:, 1:] &= inner[:, :-1].copy()
    inner[:, :-1] &= inner[:, 1:].copy()
    mean_ours, mean_theirs = ours.mean(axis=(0, 1)), theirs.mean(axis=(0, 1))
    print(f"samples per pixel: ours {ours_n.mean():.1f}, Cycles {theirs_n.mean():.1f} (of "
          f"{SAMPLES}); on the floor ours {ours_n[~sky].mean():.1f}, Cycles "
          f"{theirs_n[~sky].mean():.1f}; open sky {inner.sum()} pixels: ours "
          f"{np.unique(ours_n[inner])}, Cycles {np.unique(theirs_n[inner])}; mean colour ours "
          f"{mean_ours}, Cycles {mean_theirs}")
    assert inner.sum() > 200, inner.sum()
    assert np.all(ours_n[inner] == 80) and np.all(theirs_n[inner] == 80), \
        (np.unique(ours_n[inner]), np.unique(theirs_n[inner]))
    assert ours_n.min() == 80 and ours_n.max() <= SAMPLES
    floor_ratio = ours_n[~sky].mean() / theirs_n[~sky].mean()
    assert 0.8 < floor_ratio < 1.25, floor_ratio
    assert np.all(np.abs(mean_ours - mean_theirs) <= 0.02 * mean_theirs), (mean_ours,
                                                                          mean_theirs)
    scene.relativistic.use_adaptive_sampling = False
    _image, fixed_n = render_with_counts(scene, 'RELATIVISTIC', os.path.join(d, "fixed"))
    assert np.all(fixed_n == SAMPLES), np.unique(fixed_n)


def test_sample_offset_with_noise_threshold_is_refused():
    """A frame split by samples cannot go on adaptively (each piece would stop its pixels at
    other samples): Sample Offset with a Noise Threshold that could stop a pixel is refused,
    naming the setting; one that could not (a range before the first check) renders."""
    def build():
        scene = open_scene(16, 12)
        scene.relativistic.sample_offset = 64
        scene.relativistic.samples = 32
    harness.expect_render_error(build, ["Noise Threshold", "Sample Offset"], "adaptive offset")
    scene = open_scene(16, 12)
    scene.relativistic.sample_offset, scene.relativistic.samples = 4, 8
    image = render_to(os.path.join(tmpdir(), "piece.exr"))
    assert image[..., :3].mean() > 0.05


if __name__ == "__main__":
    harness.run(globals())
