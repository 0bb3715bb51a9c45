"""How many unique triangles render on this machine. Run through the launcher, once per size:

    relativistic-blender -b --factory-startup --python bench/largest_bench.py -- OUT.md MILLIONS

Builds MILLIONS million unique triangles as tiles of two million (ground grids of 1000 x 1000
quads, each with heights of its own, so that no two are equal and nothing is instanced), then
renders one F12 frame at 640 x 360 (path tracing, 4 samples, 2 bounces, a sun and a sky) and
reads the process's peak resident memory. Writes one Markdown table row:
| million triangles | export s | F12 s | peak GiB | peak bytes per triangle |."""
import contextlib
import io
import os
import re
import resource
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_object, emit, empty_scene, scene_triangles, script_args  # noqa: E402,E501


def tiles(count):
    rng = np.random.default_rng(1)
    side = int(np.ceil(np.sqrt(count)))
    for i in range(count):
        bpy.ops.mesh.primitive_grid_add(x_subdivisions=1000, y_subdivisions=1000, size=10.0,
                                        location=(10.0 * (i % side), 10.0 * (i // side), 0.0))
        mesh = bpy.context.object.data
        co = np.empty(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", co)
        co[2::3] = rng.random(len(mesh.vertices), dtype=np.float32) * 0.05
        mesh.vertices.foreach_set("co", co)
        mesh.update()
    return side


def main():
    args = script_args()
    out = args[0] if args else None
    millions = float(args[1]) if len(args) > 1 else 4.0
    scene = empty_scene(640, 360, 4, 2)
    count = max(1, int(round(millions / 2.0)))
    side = tiles(count)
    add_object(scene, "Sun", bpy.data.lights.new("Sun", 'SUN'), rotation=(0.6, 0.2, 0.8))
    scene.camera = add_object(scene, "Camera", bpy.data.cameras.new("Camera"),
                              location=(5.0 * side - 5.0, -10.0, 4.0 * side),
                              rotation=(0.8, 0.0, 0.0))
    tris = scene_triangles(scene)
    # The render's own export (its time from the engine's log): the peak is F12's alone.
    log = io.StringIO()
    t = time.perf_counter()
    with contextlib.redirect_stdout(log):
        bpy.ops.render.render()
    t_render = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    found = re.search(r"frame \d+: export ([0-9.]+) s", log.getvalue())
    assert found and "instanced" not in log.getvalue(), log.getvalue()
    t_export = float(found.group(1))
    emit([f"| {tris / 1e6:.0f} | {t_export:.1f} | {t_render:.1f} | {peak / 2 ** 30:.1f} | "
          f"{peak / tris:.0f} |"], out)


main()
