"""How soon a render returns after it is cancelled (Esc), at frame sizes up to 12000 x 12000.
Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/cancel_bench.py -- OUT.md

Renders Blender's default scene through the bridge with every pass Blender asks for; the
progress callback asks to cancel at its first call (about 20 ms into the render) and notes the
time; the figure is the time from that request to the render call's return, best and worst of 3.
Writes a Markdown section."""
import os
import sys
import time

import bpy
import numpy as np

from relativistic import export

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import emit, script_args  # noqa: E402


def cancel_latency(ex, size):
    camera = dict(ex.camera, observation_time=0.0)
    settings = {"width": size, "height": size, "samples": 1, "integrator": 0}
    n = size * size
    rgba = np.empty(n * 4, np.float32)
    passes = {k: np.empty(n * c, np.float32) for k, c in
              (("depth", 1), ("normal", 3), ("doppler", 1), ("emission_time", 1))}
    asked = []

    def progress(_fraction):
        if not asked:
            asked.append(time.perf_counter())
        return True

    stats = ex.bridge.render(camera, settings, rgba, progress=progress, **passes)
    done = time.perf_counter()
    assert stats["cancelled"] and asked
    return done - asked[0]


def main():
    args = script_args()
    out = args[0] if args else None
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    ex = export.Export(bpy.context.evaluated_depsgraph_get())
    lines = ["## Cancelling a render", "",
             "The time from the cancel request (the progress callback's first answer, about 20 ms "
             "into the render) to the render call's return, through the bridge with every pass; "
             "best and worst of 3.", "",
             "| frame | best (ms) | worst (ms) |", "|---|---|---|"]
    for size in (1000, 4000, 8000, 12000):
        times = [cancel_latency(ex, size) for _ in range(3)]
        lines.append(f"| {size} x {size} | {1e3 * min(times):.1f} | {1e3 * max(times):.1f} |")
    lines += ["", "Target: within 0.1 s at any size."]
    emit(lines, out)


main()
