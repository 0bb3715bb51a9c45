"""Equal-time quality against Cycles (CPU) under an HDRI sky with a small bright sun in it (how
most artists light): both engines render the same scene at 16, 64 and 256 samples; each image's
relative mean squared error against a converged Cycles reference, times its render time, is the
figure to compare (lower is better), and the ratio of Cycles' to ours is the table's last column.
Ours is measured with light sampling (the World sampled by its luminance) and, for comparison,
with BSDF sampling alone. Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/equal_time_bench.py -- OUT.md
"""
import os
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                                "blender"))
from benchlib import emit, script_args  # noqa: E402

import harness  # noqa: E402

WIDTH, HEIGHT, BOUNCES, REFERENCE_SAMPLES = 160, 120, 8, 4096
SAMPLES = (16, 64, 256)


def sky_image():
    """A 256 x 128 linear sky: blue-white gradient, dark ground, a 4 x 4 texel sun of radiance
    2000 about 35 degrees up."""
    w, h = 256, 128
    img = bpy.data.images.new("Sky", w, h, float_buffer=True)
    img.colorspace_settings.name = harness.LINEAR
    v = (np.arange(h)[:, None] + 0.5) / h
    px = np.ones((h, w, 4), np.float32)
    up = np.clip((v - 0.5) * 2.0, 0.0, 1.0)
    px[..., 0] = np.where(v > 0.5, 0.6 + 0.2 * (1 - up), 0.08)
    px[..., 1] = np.where(v > 0.5, 0.75 + 0.1 * (1 - up), 0.07)
    px[..., 2] = np.where(v > 0.5, 1.0, 0.06)
    px[88:92, 40:44, :3] = (2000.0, 1900.0, 1700.0)
    img.pixels.foreach_set(px.reshape(-1))
    return img


def build_scene():
    scene = harness.clear_scene(WIDTH, HEIGHT)
    scene.render.film_transparent = False
    world = bpy.data.worlds.new("HDRI")
    world.use_nodes = True
    scene.world = world
    tree = world.node_tree
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = sky_image()
    tree.links.new(env.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    grey = harness.material("Grey", (0.6, 0.6, 0.6))
    harness.add_mesh_object("Floor", [(-20, -20, 0), (20, -20, 0), (20, 20, 0), (-20, 20, 0)],
                            [(0, 1, 2, 3)], mats=(grey,))
    verts = [(x, y, z) for x in (-1.5, 0.5) for y in (-0.5, 1.5) for z in (0.0, 2.0)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    harness.add_mesh_object("Block", verts, faces, mats=(harness.material("Red", (0.7, 0.2, 0.1)),))
    ball = harness.add_uv_sphere("Ball", 1.0, (2.0, -1.0, 1.0), segments=48)
    for p in ball.data.polygons:
        p.use_smooth = True
    harness.add_camera(location=(0.0, -9.0, 4.0), rotation=(1.15, 0.0, 0.0), lens=30.0)
    c = scene.cycles
    c.use_denoising = c.use_adaptive_sampling = False
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = BOUNCES
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.device = 'CPU'
    s = scene.relativistic
    s.integrator, s.max_bounces = 'PATH', BOUNCES
    return scene


def render(scene, engine, samples, light_sampling=True):
    scene.render.engine = engine
    scene.cycles.samples = samples
    scene.relativistic.samples = samples
    scene.relativistic.light_sampling = light_sampling
    path = os.path.join(harness.tmpdir(), "frame.exr")
    scene.render.filepath = path
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t
    return harness.read_image(path)[..., :3], seconds


def main():
    args = script_args()
    out = args[0] if args else None
    scene = build_scene()
    # The reference must not share samples with the images it judges: another seed.
    scene.cycles.seed = 7919
    ref, ref_seconds = render(scene, 'CYCLES', REFERENCE_SAMPLES)
    scene.cycles.seed = 0
    norm = float((ref ** 2).mean())
    rows = []
    for spp in SAMPLES:
        row = {"samples": spp}
        for key, engine, ls in (("cycles", 'CYCLES', True), ("ours", 'RELATIVISTIC', True),
                                ("bsdf", 'RELATIVISTIC', False)):
            img, seconds = render(scene, engine, spp, ls)
            rel_mse = float(((img - ref) ** 2).mean()) / norm
            row[key] = (seconds, rel_mse, rel_mse * seconds)
        rows.append(row)
    mean_ours = float(render(scene, 'RELATIVISTIC', 1024)[0].mean())
    lines = [
        "## Equal-time quality against Cycles: an HDRI sky with a small sun",
        "",
        f"{WIDTH}x{HEIGHT}, {BOUNCES} bounces, a 256x128 sky whose 4x4-texel sun gives most of the "
        f"light, a floor, a block and a ball; reference: Cycles at {REFERENCE_SAMPLES} samples "
        f"({ref_seconds:.1f} s, another seed than the images it judges). Error: mean squared difference to the reference over the "
        "reference's mean square; error-time: error times render time (lower is better). "
        "(`bench/equal_time_bench.py`)",
        "",
        "| samples | Cycles time | Cycles error | ours time | ours error | ratio Cycles/ours "
        "error-time | ours, BSDF sampling only: error | its ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c, o, b = r["cycles"], r["ours"], r["bsdf"]
        lines.append(f"| {r['samples']} | {c[0]:.2f} s | {c[1]:.4f} | {o[0]:.2f} s | {o[1]:.4f} | "
                     f"{c[2] / o[2]:.2f} | {b[1]:.4f} | {c[2] / b[2]:.2f} |")
    lines += ["", f"Mean of ours at 1024 samples {mean_ours:.4f}, of the reference "
              f"{float(ref.mean()):.4f}.", ""]
    emit(lines, out)


main()
