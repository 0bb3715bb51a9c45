"""What the node program costs: the artist scene (tests/blender/artist_scene.py: image, noise,
ramp, normal map, checker-mixed shaders, a rotated HDRI) path traced with its node graphs and
with the same shaders at constant inputs, equal samples, the renders alternating, best of each.
Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/nodes_bench.py -- OUT.md
"""
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                                "blender"))
from benchlib import emit, script_args  # noqa: E402

import artist_scene  # noqa: E402

WIDTH, HEIGHT, SAMPLES, BOUNCES, ROUNDS = 320, 224, 32, 8, 3


def render_seconds(plain):
    scene = artist_scene.build(WIDTH, HEIGHT, plain=plain)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', SAMPLES, BOUNCES
    scene.render.filepath = os.path.join(bpy.app.tempdir or "/tmp", "nodes_bench.exr")
    t = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    return time.perf_counter() - t


def main():
    out = script_args()[0] if script_args() else None
    best = {True: float("inf"), False: float("inf")}
    for _ in range(ROUNDS):
        for plain in (True, False):
            best[plain] = min(best[plain], render_seconds(plain))
    per_sample = {k: v / (WIDTH * HEIGHT * SAMPLES) * 1e6 for k, v in best.items()}
    ratio = best[False] / best[True]
    verdict = "Reached" if ratio <= 1.3 else "Not reached"
    emit(["## Node programs: what textures cost",
          "",
          "`bench/nodes_bench.py`: the artist scene of `path.artist_scene_matches_cycles` (an "
          "image behind a Mapping node mixed with a ColorRamp of noise, noise into roughness, a "
          "normal map, a Mix shader by a checker, a rotated HDRI sky, a sun and an area light "
          f"with a spread), {WIDTH} x {HEIGHT} pixels, {SAMPLES} samples, {BOUNCES} bounces, "
          f"path traced with its node graphs and with the same shaders at constant inputs; the "
          f"renders alternate, best of {ROUNDS} (export and render, as an artist waits for "
          "them).",
          "",
          "| materials | seconds | us per sample |",
          "|---|---|---|",
          f"| constant inputs | {best[True]:.2f} | {per_sample[True]:.2f} |",
          f"| node graphs | {best[False]:.2f} | {per_sample[False]:.2f} |",
          "",
          f"Node graphs over constant inputs: {ratio:.2f} times. Target (node issue): at most "
          f"1.3 times per sample. {verdict} in this run."], out)


main()
