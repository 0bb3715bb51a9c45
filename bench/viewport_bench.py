"""How soon the viewport shows an edit: the demo Cornell box (cornell_balls) at 800x600 in camera
view, an object moved, then the time to the first updated image and to 16 samples. Run through
the launcher:

    relativistic-blender -b --factory-startup --python bench/viewport_bench.py -- OUT.md

It takes the viewport's own path without a window: the edit's export (as view_update makes
it), then a viewport session (coarse image first, then rounds of samples) started with the
camera of the view. Drawing is left out: it is Blender's (one texture upload per image). Best
and median of 5 edits. Writes a Markdown section."""
import os
import statistics
import sys
import tempfile
import time

import bpy

from relativistic import viewport
from relativistic.engine import WORKER_NICE, render_settings
from relativistic.export import Export, observation_time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes"))
from benchlib import emit, script_args  # noqa: E402
import build_scenes  # noqa: E402

WIDTH, HEIGHT, SAMPLES = 800, 600, 16


def one_edit(scene, step, pixel_size=1):
    """Moves the mirror ball, then times export, first image and 16 samples (with Viewport
    Pixel Size `pixel_size`: the view's pixels divided by it each way)."""
    ball = bpy.data.objects["Mirror Ball"]
    ball.location.x = -2.0 + 0.1 * step
    t0 = time.perf_counter()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    export = Export(depsgraph)
    exported = time.perf_counter()
    camera = dict(export.camera, observation_time=observation_time(scene) * export.light_speed)
    settings = render_settings(scene, export, WIDTH // pixel_size, HEIGHT // pixel_size, SAMPLES)
    settings["worker_nice"] = WORKER_NICE
    session = viewport.Session()
    session.start(step, export.bridge, camera, settings, SAMPLES)
    first = None
    while True:
        image = session.image()
        if image is not None and first is None:
            first = time.perf_counter()
        if image is not None and not image.coarse and image.samples >= SAMPLES:
            break
        if session.error:
            raise RuntimeError(session.error)
        time.sleep(0.001)
    full = time.perf_counter()
    session.close()
    return exported - t0, first - t0, full - t0


def main():
    out = (script_args() or [None])[0]
    build_scenes.cornell_scene(tempfile.mkdtemp(prefix="relativistic-bench-"), "cornell_balls")
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    runs = [one_edit(scene, k) for k in range(6)][1:]  # the first warms caches up
    export_s = [r[0] for r in runs]
    first_s = [r[1] for r in runs]
    full_s = [r[2] for r in runs]
    half_s = [one_edit(scene, 10 + k, pixel_size=2)[2] for k in range(3)]
    # Cycles on the same scene, resolution, samples and bounces (its F12 time, export included;
    # it ignores the velocities), for scale.
    c = scene.cycles
    c.samples, c.use_denoising, c.use_adaptive_sampling, c.device = SAMPLES, False, False, 'CPU'
    c.max_bounces = scene.relativistic.max_bounces
    scene.render.engine = 'CYCLES'
    t = time.perf_counter()
    bpy.ops.render.render()
    cycles = time.perf_counter() - t
    scene.render.engine = 'RELATIVISTIC'
    s = scene.relativistic
    lines = [
        "### Viewport: from an edit to the image",
        "",
        f"The demo Cornell box (`cornell_balls`: two balls at 0.5c, {s.integrator.lower()} "
        f"tracing, {s.max_bounces} bounces, Doppler {s.doppler.lower()}) in camera view at "
        f"{WIDTH}x{HEIGHT}; an object moved, then the edit's export and a viewport session "
        "(`bench/viewport_bench.py`, best and median of 5 edits, drawing excluded).",
        "",
        "| step | best | median | target |",
        "|---|---|---|---|",
        f"| export of the edit | {min(export_s):.3f} s | {statistics.median(export_s):.3f} s | |",
        f"| first updated image (coarse, {WIDTH // viewport.COARSE_DIVIDER}x"
        f"{HEIGHT // viewport.COARSE_DIVIDER}, 1 sample) | {min(first_s):.3f} s | "
        f"{statistics.median(first_s):.3f} s | 0.15 s |",
        f"| {SAMPLES} samples at {WIDTH}x{HEIGHT} | {min(full_s):.2f} s | "
        f"{statistics.median(full_s):.2f} s | 1.5 s |",
        f"| {SAMPLES} samples with Viewport Pixel Size 2x ({WIDTH // 2}x{HEIGHT // 2} rendered, "
        f"best and median of 3) | {min(half_s):.2f} s | {statistics.median(half_s):.2f} s | |",
        f"| for scale: Cycles (CPU) renders the same frame at {SAMPLES} samples with F12 | "
        f"{cycles:.2f} s | | |",
    ]
    emit(lines, out)


main()
