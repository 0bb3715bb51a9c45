"""What animated world-lines cost: the time per sample of an accelerated object against the same
object at constant velocity, and the export time an animated object adds to a frame. Run through
the launcher:

    relativistic-blender -b --factory-startup --python bench/worldlines_bench.py -- OUT.md

Scenes from `make demo` (scenes/build_scenes.py), at 240 x 135, path tracing, 32 samples:
- the accelerating ship (constant proper acceleration from rest to 0.9c, a driver), against
  the same ship moving at 0.45c by its `velocity` property and against the ship at rest;
- the wheel turning with its rim at 0.7c (a driver), against the same wheel standing still.
Each frame is rendered three times and the fastest render counts. The engine's log gives the split
(export, before sampling, sampling) and the world-lines line the pieces and the evaluations.
Writes a Markdown section."""
import contextlib
import io
import os
import re
import sys
import tempfile

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "scenes"))
from benchlib import emit, script_args  # noqa: E402
import build_scenes  # noqa: E402

FRAME = re.compile(r"Relativistic: frame (\d+): (?:scene kept|export ([0-9.]+) s), "
                   r"before sampling ([0-9.]+) s, sampling ([0-9.]+) s")
LINES = re.compile(r"world-lines: (\d+) animated objects as (\d+) inertial pieces, (\d+) "
                   r"evaluations over ([0-9.]+) s of lab time, ([0-9.]+) s")
WIDTH, HEIGHT, SAMPLES = 240, 135, 32


def render(frame):
    """(export, before sampling, sampling, pieces, evaluations, history, world-line seconds)
    of the fastest of three renders of `frame`."""
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    scene.render.resolution_percentage = 100
    scene.relativistic.samples = SAMPLES
    scene.relativistic.threads = 0
    scene.render.filepath = os.path.join(tempfile.mkdtemp(prefix="relativistic-bench-"), "f")
    scene.frame_set(frame)
    best = None
    for _ in range(3):
        log = io.StringIO()
        with contextlib.redirect_stdout(log):
            bpy.ops.render.render(write_still=False)
        text = log.getvalue()
        m = FRAME.search(text)
        w = LINES.search(text)
        row = (float(m.group(2) or 0.0), float(m.group(3)), float(m.group(4)),
               int(w.group(2)) if w else 1, int(w.group(3)) if w else 0,
               float(w.group(4)) if w else 0.0, float(w.group(5)) if w else 0.0)
        if best is None or row[2] < best[2]:
            best = row
    return best


def remove_drivers(obj):
    if obj.animation_data is not None:
        for fc in list(obj.animation_data.drivers):
            obj.animation_data.drivers.remove(fc)


def main():
    args = script_args()
    out = args[0] if args else None
    outdir = tempfile.mkdtemp(prefix="relativistic-bench-scenes-")
    rows = []
    build_scenes.accelerating_ship_scene(outdir, "ship")
    ship = bpy.data.objects["Ship"]
    for frame in (36, 60):
        rows.append((f"ship accelerating to 0.9c (frame {frame})", render(frame)))
    # What accuracy costs: the same frame at other world-line tolerances.
    sweep = []
    for tol in (0.05, 0.25, 1.0, 4.0):
        bpy.context.scene.relativistic.worldline_tolerance = tol
        sweep.append((tol, render(36)))
    bpy.context.scene.relativistic.property_unset("worldline_tolerance")
    remove_drivers(ship)
    ship.location.x = -8.0
    ship["velocity"] = (0.45, 0.0, 0.0)
    rows.append(("the same ship at 0.45c (velocity property)", render(36)))
    del ship["velocity"]
    rows.append(("the same ship at rest", render(36)))
    build_scenes.wheel_scene(outdir, "wheel")
    rows.append(("wheel turning, rim at 0.7c (frame 12)", render(12)))
    wheel = bpy.data.objects["Wheel"]
    remove_drivers(wheel)
    rows.append(("the same wheel standing still", render(12)))
    # The same wheel, not turning, gliding slowly: one piece, but the shading a moving surface
    # needs (light delay, aberration and spectral Doppler on), which the turning one needs too.
    wheel["velocity"] = (0.05, 0.0, 0.0)
    rows.append(("the same wheel gliding at 0.05c, not turning", render(12)))
    lines = [
        "## Animated world-lines",
        "",
        f"The demo's accelerating ship and turning wheel (`scenes/build_scenes.py`) at {WIDTH} x "
        f"{HEIGHT}, path tracing, {SAMPLES} samples, 2 bounces, against the same objects moving "
        "inertially or standing still (`bench/worldlines_bench.py`; the fastest of three renders). "
        "Per sample: the sampling time over the samples. World-lines: the inertial pieces the "
        "animation became, the depsgraph evaluations, the lab time sampled back from the "
        "frame, and the time the sampling of the world-lines took (part of the export).",
        "",
        "| scene | pieces | evaluations | history | world-lines | export | sampling | per "
        "sample | per sample / inertial |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    base = {"ship": rows[2][1][2], "wheel": rows[5][1][2]}
    for name, r in rows:
        ref = base["wheel" if "wheel" in name else "ship"]
        lines.append(f"| {name} | {r[3]} | {r[4]} | {r[5]:.2f} s | {r[6]:.2f} s | {r[0]:.2f} s "
                     f"| {r[2]:.2f} s | {1000 * r[2] / SAMPLES:.0f} ms | {r[2] / ref:.2f} |")
    lines += [
        "",
        "What accuracy costs: the accelerating ship's frame 36 at other World-line Tolerances "
        f"(the default is {bpy.context.scene.relativistic.worldline_tolerance:g} pixel):",
        "",
        "| tolerance | pieces | evaluations | world-lines | sampling | per sample / inertial |",
        "|---|---|---|---|---|---|",
    ]
    for tol, r in sweep:
        lines.append(f"| {tol:g} px | {r[3]} | {r[4]} | {r[6]:.2f} s | {r[2]:.2f} s | "
                     f"{r[2] / base['ship']:.2f} |")
    accel = max(rows[0][1][2], rows[1][1][2]) / base["ship"]
    spin = rows[4][1][2] / base["wheel"]
    spin_moving = rows[4][1][2] / rows[6][1][2]
    lines += [
        "",
        f"Target: a smoothly accelerated object costs at most 1.5x the same object at constant "
        f"velocity per sample: the ship, {accel:.2f}x "
        f"({'met' if accel <= 1.5 else 'MISSED'}). The turning wheel (whose pieces all stand in "
        f"the same place, one after another in time) costs {spin:.2f}x the still wheel, and "
        f"{spin_moving:.2f}x the same wheel gliding (whose shading needs what a moving surface "
        f"needs, as the turning wheel's does). The "
        f"export time an animated object adds to a frame is its world-lines time: "
        f"{rows[0][1][6]:.2f} s for the ship, {rows[4][1][6]:.2f} s for the wheel.",
        "",
    ]
    emit(lines, out)


main()
