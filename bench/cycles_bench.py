"""Path tracing time against Cycles (CPU) on the same Cornell box, same resolution, samples and
bounces, one process, side by side. Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/cycles_bench.py -- OUT.md

Also times Relativistic with one and with three moving motion groups."""
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                                "blender"))
from benchlib import emit, script_args  # noqa: E402

# The test scene builders (the test module runs its harness only when executed).
import harness  # noqa: E402
exec(compile(open(os.path.join(os.path.dirname(harness.__file__), "test_path.py")).read()
             .replace("harness.run(globals())", ""), "test_path.py", "exec"))

WIDTH, HEIGHT, SAMPLES, BOUNCES = 320, 240, 64, 8


def timed_render(scene):
    scene.render.filepath = os.path.join(harness.tmpdir(), "frame.exr")
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    return time.perf_counter() - t


def main():
    args = script_args()
    out = args[0] if args else None
    scene = clear_scene(WIDTH, HEIGHT)  # noqa: F821 (from test_path)
    scene.render.film_transparent = False
    cornell_box()  # noqa: F821
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', SAMPLES, BOUNCES
    c = scene.cycles
    c.samples, c.use_denoising, c.use_adaptive_sampling = SAMPLES, False, False
    c.max_bounces = c.diffuse_bounces = BOUNCES
    c.device = 'CPU'
    results = []
    for engine_name in ('RELATIVISTIC', 'CYCLES', 'RELATIVISTIC', 'CYCLES'):
        scene.render.engine = engine_name
        results.append((engine_name, timed_render(scene)))
    ours = min(t for e, t in results if e == 'RELATIVISTIC')
    theirs = min(t for e, t in results if e == 'CYCLES')
    # Motion groups: the block moving (2 groups), then block and lamp moving separately (3).
    bpy.data.objects["Block"]["velocity"] = (0.0, 0.0, 0.3)
    scene.render.engine = 'RELATIVISTIC'
    two = timed_render(scene)
    bpy.data.objects["Lamp"]["velocity"] = (0.2, 0.0, 0.0)
    three = timed_render(scene)
    per = WIDTH * HEIGHT * SAMPLES
    lines = [
        "## Path tracing against Cycles",
        "",
        f"The diffuse Cornell box of `tests/blender/test_path.py` (5 walls, a lamp, a block), "
        f"{WIDTH} x {HEIGHT} pixels, {SAMPLES} samples, {BOUNCES} bounces, light sampling on in "
        "both, rendered through Blender in one process (wall time of `render.render`, including "
        "export and scene build; best of 2).",
        "",
        "| renderer | seconds | microseconds per sample |",
        "|---|---|---|",
        f"| Relativistic, all at rest (1 motion group) | {ours:.2f} | {ours / per * 1e6:.2f} |",
        f"| Cycles (CPU) | {theirs:.2f} | {theirs / per * 1e6:.2f} |",
        f"| Relativistic, block moving (2 motion groups) | {two:.2f} | {two / per * 1e6:.2f} |",
        f"| Relativistic, block and lamp moving (3 motion groups) | {three:.2f} | "
        f"{three / per * 1e6:.2f} |",
        "",
        f"Ratio Relativistic / Cycles at rest: **{ours / theirs:.2f}** (target: at most 1.0). "
        "Both render the same Diffuse and Emission nodes; Relativistic's material model is "
        "simpler than Cycles' shader machinery, which evaluates node graphs.",
        "",
    ]
    emit(lines, out)


main()
