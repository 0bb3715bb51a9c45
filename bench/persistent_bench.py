"""What each frame of an animation costs beyond its samples, with Persistent Data on and off.
Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/persistent_bench.py -- OUT.md [FRAMES]

A scene of about two million triangles (a million-triangle ground grid, a smooth sphere of a
million triangles) with boxes moving at their own velocities and a moving camera, rendered as
an animation (`bpy.ops.render.render(animation=True)`, FRAMES frames, 24 by default) at
480 x 270, path tracing, 8 samples: once with Persistent Data off (every frame exports the
scene and builds its structures) and once with it on. Per frame: Blender's wall time from
render_pre to render_post, and the engine's own split (export, before sampling, sampling) from
its log. The overhead of a frame is its wall time less its sampling time. Writes a Markdown
section."""
import contextlib
import io
import os
import re
import statistics
import sys
import tempfile
import time

import bmesh
import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_object, emit, empty_scene, scene_triangles, script_args  # noqa: E402,E501


def build_scene(frames):
    scene = empty_scene(480, 270, 8, 4)
    scene.render.image_settings.file_format = 'PNG'
    scene.relativistic.light_speed = 5.0
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=708, y_subdivisions=708, size=40.0)
    mesh = bpy.data.meshes.new("Sphere")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=1000, v_segments=500, radius=3.0)
    bm.to_mesh(mesh)
    bm.free()
    mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
    sphere = bpy.data.objects.new("Sphere", mesh)
    sphere.location = (0, 6, 3)
    scene.collection.objects.link(sphere)
    for i, v in enumerate(((0.6, 0, 0), (-0.5, 0.2, 0), (0, -0.4, 0.1))):
        bpy.ops.mesh.primitive_cube_add(size=1.5, location=(-6 + 6 * i, 0, 1))
        bpy.context.object["velocity"] = v
    add_object(scene, "Sun", bpy.data.lights.new("Sun", 'SUN'), rotation=(0.5, 0.3, 0.4))
    scene.camera = add_object(scene, "Camera", bpy.data.cameras.new("Camera"),
                              location=(0, -18, 8), rotation=(1.2, 0, 0))
    scene.camera["velocity"] = (0.1, 0.0, 0.0)
    scene.frame_start, scene.frame_end = 1, frames
    return scene, scene_triangles(scene)


FRAME_LINE = re.compile(r"Relativistic: frame (\d+): (?:scene kept|export ([0-9.]+) s), "
                        r"before sampling ([0-9.]+) s, sampling ([0-9.]+) s")


def animation(scene, persistent):
    """Per frame: (wall, export, before sampling, sampling) seconds."""
    scene.render.use_persistent_data = persistent
    scene.render.filepath = os.path.join(tempfile.mkdtemp(prefix="relativistic-bench-"), "f_")
    walls = {}

    def pre(sc, *_):
        walls[sc.frame_current] = [time.perf_counter(), None]

    def post(sc, *_):
        walls[sc.frame_current][1] = time.perf_counter()

    bpy.app.handlers.render_pre.append(pre)
    bpy.app.handlers.render_post.append(post)
    log = io.StringIO()
    try:
        with contextlib.redirect_stdout(log):
            bpy.ops.render.render(animation=True)
    finally:
        bpy.app.handlers.render_pre.remove(pre)
        bpy.app.handlers.render_post.remove(post)
    frames = {}
    for m in FRAME_LINE.finditer(log.getvalue()):
        f = int(m.group(1))
        t0, t1 = walls[f]
        frames[f] = (t1 - t0, float(m.group(2) or 0.0), float(m.group(3)), float(m.group(4)))
    return [frames[f] for f in sorted(frames)]


def main():
    args = script_args()
    out = args[0] if args else None
    count = int(args[1]) if len(args) > 1 else 24
    scene, triangles = build_scene(count)
    results = {}
    for persistent in (False, True):
        results[persistent] = animation(scene, persistent)
    lines = [
        "## Animations: Persistent Data",
        "",
        f"A scene of {triangles / 1e6:.2f} million triangles (a flat ground grid, a smooth "
        "sphere) with three boxes at their own velocities and a camera at 0.1c, rendered as an "
        f"animation of {count} frames at 480 x 270, path tracing, 8 samples, 4 bounces "
        "(`bench/persistent_bench.py`). A frame's overhead is its wall time (Blender's "
        "render_pre to render_post) less the engine's sampling time; the mean is over the "
        "frames after the first.",
        "",
        "| Persistent Data | first frame: wall / export / before sampling / sampling | later "
        "frames: wall | export | before sampling | sampling | overhead | overhead / sampling |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for persistent in (False, True):
        frames = results[persistent]
        first, later = frames[0], frames[1:]

        def mean(k):
            return statistics.mean(f[k] for f in later)
        over = statistics.mean(f[0] - f[3] for f in later)
        lines.append(
            f"| {'on' if persistent else 'off'} | {first[0]:.2f} / {first[1]:.2f} / "
            f"{first[2]:.2f} / {first[3]:.2f} s | {mean(0):.2f} s | {mean(1):.3f} s | "
            f"{mean(2):.3f} s | {mean(3):.2f} s | {over:.3f} s | "
            f"{100 * over / mean(3):.1f}% |")
    on = results[True][1:]
    over_on = statistics.mean(f[0] - f[3] for f in on) / statistics.mean(f[3] for f in on)
    lines += [
        "",
        f"Target: beyond the first frame, under 5% of the render time with Persistent Data on: "
        f"{100 * over_on:.1f}% ({'met' if over_on < 0.05 else 'MISSED'}). What remains is "
        "Blender's own work per frame (evaluating the frame, writing the image) and what "
        "every render builds for its observation time (the culling hierarchy, the light "
        "tables).",
        "",
    ]
    emit(lines, out)


main()
