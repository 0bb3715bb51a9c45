"""Equal-time quality against Cycles (CPU) in five set-ups: an area light in a Cornell box, a
point light of small radius in the same box, a sun over an open scene, an HDRI sky with a small
bright sun in it (how most artists light), and 500 small coloured point lights over a floor. In
each, both engines render the same scene at 16, 64 and 256 samples; each image's relative mean
squared error against a converged Cycles reference, times its render time, is the figure to
compare (lower is better), and the ratio of Cycles' to ours is the table's last column.

Two moving set-ups follow, where Cycles cannot go: lights and the camera at 0.5c over the open
scene, and the camera at 0.5c under the HDRI sky, with spectral Doppler and the searchlight
effect. There the reference is ours, converged (another seed), and the comparison is with our
own bounce-only sampling (light sampling off): what the light, sky and light-tree samplers buy
once every frame moves. Run through the launcher (set-ups by name, all when none are given):

    relativistic-blender -b --factory-startup --python bench/equal_time_bench.py -- OUT.md [area point sun hdri lights500 moving_lights moving_hdri adaptive_area ...]

A third table, for the set-ups named adaptive_NAME, has both engines with adaptive sampling.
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
# Each image is rendered this many times, the engines in turn, and its median time kept: the
# errors are the same from run to run (fixed seeds), the times on a shared machine are not.
TIMING_RUNS = 5
# Adaptive sampling: both engines' Noise Threshold at Cycles' default, up to these samples.
ADAPTIVE_THRESHOLD, ADAPTIVE_SAMPLES = 0.01, (256, 1024)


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


def settings(scene):
    scene.render.film_transparent = False
    c = scene.cycles
    c.use_denoising = c.use_adaptive_sampling = False
    scene.relativistic.use_adaptive_sampling = False
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = BOUNCES
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    # Unbiased, as ours: Filter Glossy (on by default) widens glossy lobes after the first
    # bounce, which darkened Cycles' Principled box by 3.4%.
    c.blur_glossy = 0.0
    c.device = 'CPU'
    s = scene.relativistic
    s.integrator, s.max_bounces = 'PATH', BOUNCES
    return scene


def world_colour(scene, colour):
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (*colour, 1.0)
    scene.world = world


def add_light(name, kind, location, rotation=(0.0, 0.0, 0.0), **props):
    data = bpy.data.lights.new(name, kind)
    for key, value in props.items():
        setattr(data, key, value)
    obj = bpy.data.objects.new(name, data)
    obj.location, obj.rotation_euler = location, rotation
    bpy.context.scene.collection.objects.link(obj)
    return obj


def block_and_ball():
    verts = [(x, y, z) for x in (-1.5, 0.5) for y in (-0.5, 1.5) for z in (0.0, 2.0)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    harness.add_mesh_object("Block", verts, faces,
                            mats=(harness.material("Red", (0.7, 0.2, 0.1)),))
    ball = harness.add_uv_sphere("Ball", 1.0, (2.0, -1.0, 1.0), segments=48)
    for p in ball.data.polygons:
        p.use_smooth = True


def open_floor():
    grey = harness.material("Grey", (0.6, 0.6, 0.6))
    harness.add_mesh_object("Floor", [(-20, -20, 0), (20, -20, 0), (20, 20, 0), (-20, 20, 0)],
                            [(0, 1, 2, 3)], mats=(grey,))
    block_and_ball()
    harness.add_camera(location=(0.0, -9.0, 4.0), rotation=(1.15, 0.0, 0.0), lens=30.0)


def box():
    """A closed 10 x 10 x 10 box of Diffuse BSDF walls (red left, green right) and a block,
    seen from inside; lit by what the set-up adds under the ceiling."""
    def diffuse(name, colour):
        return harness.shader(name, "ShaderNodeBsdfDiffuse", colour)
    white = diffuse("White", (0.7, 0.7, 0.7))
    red, green = diffuse("Left", (0.7, 0.1, 0.1)), diffuse("Right", (0.15, 0.6, 0.15))
    h = 5.0
    quads = {
        "Floor": ([(-h, -h, -h), (h, -h, -h), (h, h, -h), (-h, h, -h)], white),
        "Ceiling": ([(-h, -h, h), (-h, h, h), (h, h, h), (h, -h, h)], white),
        "Back": ([(-h, h, -h), (h, h, -h), (h, h, h), (-h, h, h)], white),
        "Front": ([(-h, -h, -h), (-h, -h, h), (h, -h, h), (h, -h, -h)], white),
        "Left": ([(-h, -h, -h), (-h, h, -h), (-h, h, h), (-h, -h, h)], red),
        "Right": ([(h, -h, -h), (h, -h, h), (h, h, h), (h, h, -h)], green),
    }
    for name, (verts, mat) in quads.items():
        harness.add_mesh_object(name, verts, [(0, 1, 2, 3)], mats=(mat,))
    verts = [(x, y, z) for x in (-1.5, 0.5) for y in (-0.5, 1.5) for z in (-h, -h + 3.0)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    harness.add_mesh_object("Block", verts, faces, mats=(white,))
    harness.add_camera(location=(0.0, -4.5, 0.0), rotation=(1.5708, 0.0, 0.0), lens=18.0)


def area_scene(scene):
    box()
    add_light("Panel", 'AREA', (0.0, 0.0, 4.9), shape='RECTANGLE', size=3.0, size_y=2.0,
              energy=600.0, color=(1.0, 0.9, 0.8))


def point_scene(scene):
    box()
    add_light("Bulb", 'POINT', (0.5, 0.5, 3.5), shadow_soft_size=0.05, energy=400.0,
              color=(1.0, 0.9, 0.8))


def sun_scene(scene):
    world_colour(scene, (0.02, 0.025, 0.035))
    open_floor()
    add_light("Sun", 'SUN', (0.0, 0.0, 10.0), rotation=(0.6, 0.2, 0.8), angle=0.0, energy=3.0)


def hdri_scene(scene):
    world = bpy.data.worlds.new("HDRI")
    world.use_nodes = True
    scene.world = world
    tree = world.node_tree
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = sky_image()
    tree.links.new(env.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    open_floor()


def lights500_scene(scene):
    """500 point lights of radius 0.02 in a 20 x 20 grid of 25 x 20 cells, 0.3 to 1.5 above
    the floor, of six colours, over the floor, the block and the ball."""
    world_colour(scene, (0.0, 0.0, 0.0))
    open_floor()
    rng = np.random.default_rng(5)
    colours = [(1.0, 0.3, 0.2), (0.3, 1.0, 0.3), (0.3, 0.4, 1.0), (1.0, 0.9, 0.4),
               (1.0, 0.4, 1.0), (0.4, 1.0, 1.0)]
    for i in range(500):
        x, y = -10.0 + 20.0 * (i % 25 + 0.5) / 25, -10.0 + 20.0 * (i // 25 + 0.5) / 20
        add_light(f"Light {i}", 'POINT', (x, y, float(rng.uniform(0.3, 1.5))),
                  shadow_soft_size=0.02, energy=float(rng.uniform(5.0, 20.0)),
                  color=colours[i % len(colours)])


def moving(obj, velocity):
    obj["velocity"] = velocity
    return obj


def relativistic_look(scene):
    """What the add-on's defaults simulate: light delay, spectral Doppler, the searchlight."""
    s = scene.relativistic
    s.light_delay, s.doppler, s.searchlight = True, 'SPECTRAL', True


def moving_lights_scene(scene):
    """The open scene under a dim sky, lit by three point lights of radius 0.1 and an area
    light, each moving at 0.5c its own way; the camera at 0.5c, forwards and to the right."""
    world_colour(scene, (0.01, 0.012, 0.02))
    open_floor()
    relativistic_look(scene)
    moving(scene.camera, (0.2, 0.458, 0.0))
    for i, (location, velocity, colour) in enumerate((
            ((-3.0, 0.0, 3.0), (0.0, 0.5, 0.0), (1.0, 0.5, 0.3)),
            ((3.0, 1.0, 2.5), (-0.5, 0.0, 0.0), (0.4, 0.6, 1.0)),
            ((0.0, 3.0, 4.0), (0.3, -0.3, 0.2828), (1.0, 1.0, 0.9)))):
        moving(add_light(f"Bulb {i}", 'POINT', location, shadow_soft_size=0.1, energy=300.0,
                         color=colour), velocity)
    moving(add_light("Panel", 'AREA', (0.0, -2.0, 6.0), shape='RECTANGLE', size=2.0,
                     size_y=1.0, energy=400.0), (0.0, 0.0, -0.5))


def moving_hdri_scene(scene):
    """The HDRI set-up seen by a camera moving at 0.5c along its view: the sky aberrated
    towards the front and shifted blue."""
    hdri_scene(scene)
    relativistic_look(scene)
    moving(scene.camera, (0.0, 0.46, -0.2))


SETUPS = {
    "area": ("an area light in a Cornell box", area_scene),
    "point": ("a point light of radius 0.05 in the box", point_scene),
    "sun": ("a sun (angle 0) over an open scene", sun_scene),
    "hdri": ("an HDRI sky with a small sun", hdri_scene),
    "lights500": ("500 small coloured point lights over a floor", lights500_scene),
}
MOVING = {
    "moving_lights": ("four lights and the camera at 0.5c over the open scene",
                      moving_lights_scene),
    "moving_hdri": ("the camera at 0.5c under the HDRI sky", moving_hdri_scene),
}


def render(scene, engine, samples, light_sampling=True, adaptive=False):
    scene.render.engine = engine
    scene.cycles.use_adaptive_sampling = scene.relativistic.use_adaptive_sampling = adaptive
    scene.cycles.adaptive_threshold = scene.relativistic.adaptive_threshold = ADAPTIVE_THRESHOLD
    scene.cycles.adaptive_min_samples = scene.relativistic.adaptive_min_samples = 0
    scene.cycles.samples = samples
    scene.relativistic.samples = samples
    scene.relativistic.light_sampling = light_sampling
    path = os.path.join(harness.tmpdir(), "frame.exr")
    scene.render.filepath = path
    t = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t
    return harness.read_image(path)[..., :3], seconds


def reference(scene, engine, file_name):
    """The converged reference (REFERENCE_SAMPLES, the seed the caller set) and its render
    time; kept between runs in REL_BENCH_CACHE (a folder) as file_name when that is set, as
    long as the set-up is unchanged (the time is then unknown: nan)."""
    cache = os.environ.get("REL_BENCH_CACHE")
    cached = os.path.join(cache, file_name) if cache else None
    if cached and os.path.exists(cached):
        return np.load(cached), float("nan")
    ref, seconds = render(scene, engine, REFERENCE_SAMPLES)
    if cached:
        os.makedirs(cache, exist_ok=True)
        np.save(cached, ref)
    return ref, seconds


def compare(scene, ref, variants, samples=SAMPLES):
    """Per sample count, for each (key, engine, light sampling, adaptive) of variants:
    (seconds, error, error-time) against ref."""
    norm = float((ref ** 2).mean())
    rows = []
    for spp in samples:
        row = {"samples": spp}
        # The variants take turns, so that the machine's drift falls on each alike.
        runs = {key: [] for key, *_ in variants}
        for _ in range(TIMING_RUNS):
            for key, engine, sampling, adaptive in variants:
                runs[key].append(render(scene, engine, spp, light_sampling=sampling,
                                        adaptive=adaptive))
        for key, *_ in variants:
            img, seconds = runs[key][-1][0], float(np.median([t for _, t in runs[key]]))
            rel_mse = float(((img - ref) ** 2).mean()) / norm
            row[key] = (seconds, rel_mse, rel_mse * seconds)
        rows.append(row)
    return rows


def setup_with_reference(name):
    """A set-up's title, its scene and Cycles' converged reference (with its render time)."""
    title, build = SETUPS[name]
    scene = settings(harness.clear_scene(WIDTH, HEIGHT))
    build(scene)
    # The reference must not share samples with the images it judges: another seed. It may be
    # kept between runs (REL_BENCH_CACHE: a folder) as long as the set-up is unchanged.
    scene.cycles.seed = 7919
    ref, ref_seconds = reference(scene, 'CYCLES',
                                 f"equal-time-{name}-{bpy.app.version_string}-unbiased.npy")
    scene.cycles.seed = 0
    return title, scene, ref, ref_seconds


def measure(name):
    """The set-up's rows: per sample count, (seconds, error, error-time) for Cycles and ours."""
    title, scene, ref, ref_seconds = setup_with_reference(name)
    rows = compare(scene, ref, (("cycles", 'CYCLES', True, False),
                                ("ours", 'RELATIVISTIC', True, False)))
    mean_ours = float(render(scene, 'RELATIVISTIC', 1024)[0].mean())
    print(f"{name}: reference {ref_seconds:.1f} s, means ours {mean_ours:.4f}, "
          f"Cycles {float(ref.mean()):.4f}", flush=True)
    return title, ref_seconds, rows, mean_ours, float(ref.mean())


def measure_adaptive(name):
    """A set-up's rows with adaptive sampling: per most samples, (seconds, error, error-time)
    for both engines with their Noise Threshold, and for ours without it."""
    title, scene, ref, _seconds = setup_with_reference(name)
    rows = compare(scene, ref, (("cycles", 'CYCLES', True, True),
                                ("ours", 'RELATIVISTIC', True, True),
                                ("fixed", 'RELATIVISTIC', True, False)), ADAPTIVE_SAMPLES)
    return title, rows


def adaptive_table(names):
    lines = [
        "## Equal-time quality with adaptive sampling",
        "",
        f"The set-ups above, both engines with their Noise Threshold at {ADAPTIVE_THRESHOLD} "
        "(Cycles' default for renders, automatic Min Samples: 64) up to the samples given, "
        "against the same references. The ratio columns: Cycles' error-time over ours (both "
        "adaptive), and ours without adaptive sampling (every pixel all the samples) over ours "
        "with it: above 1, adaptive sampling pays. (`bench/equal_time_bench.py -- OUT.md "
        "adaptive_NAME ...`)",
        "",
        "| set-up | max samples | Cycles time | Cycles error | ours time | ours error | "
        "ratio Cycles/ours | ours fixed time | ours fixed error | ratio fixed/adaptive |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        title, rows = measure_adaptive(name)
        for r in rows:
            c, o, f = r["cycles"], r["ours"], r["fixed"]
            lines.append(f"| {title} | {r['samples']} | {c[0]:.2f} s | {c[1]:.6f} | "
                         f"{o[0]:.2f} s | {o[1]:.6f} | {c[2] / o[2]:.2f} | {f[0]:.2f} s | "
                         f"{f[1]:.6f} | {f[2] / o[2]:.2f} |")
    return lines + [""]


def measure_moving(name):
    """A moving set-up's rows: per sample count, (seconds, error, error-time) of bounce-only
    sampling and of ours, against ours converged with another seed."""
    title, build = MOVING[name]
    scene = settings(harness.clear_scene(WIDTH, HEIGHT))
    build(scene)
    scene.relativistic.seed = 7919
    ref, ref_seconds = reference(scene, 'RELATIVISTIC', f"equal-time-{name}-ours.npy")
    scene.relativistic.seed = 0
    rows = compare(scene, ref, (("bounce", 'RELATIVISTIC', False, False),
                                ("ours", 'RELATIVISTIC', True, False)))
    print(f"{name}: reference {ref_seconds:.1f} s, mean {float(ref.mean()):.4f}", flush=True)
    return title, ref_seconds, rows


def moving_table(names):
    lines = [
        "## Equal-time quality in moving scenes",
        "",
        f"{WIDTH}x{HEIGHT}, {BOUNCES} bounces, light delay, spectral Doppler and the "
        f"searchlight effect. Reference: ours with every sampler at {REFERENCE_SAMPLES} "
        "samples and another seed. Bounce only: light sampling off (emitters, suns and the "
        "sky found only by bouncing). The last column is bounce-only's error-time over ours. "
        "(`bench/equal_time_bench.py`)",
        "",
        "| set-up | samples | bounce-only time | bounce-only error | ours time | ours error | "
        "ratio bounce-only/ours error-time |",
        "|---|---|---|---|---|---|---|",
    ]
    notes = []
    for name in names:
        title, ref_seconds, rows = measure_moving(name)
        for r in rows:
            b, o = r["bounce"], r["ours"]
            lines.append(f"| {title} | {r['samples']} | {b[0]:.2f} s | {b[1]:.5f} | "
                         f"{o[0]:.2f} s | {o[1]:.5f} | {b[2] / o[2]:.2f} |")
        notes.append(f"- {title}: reference {ref_seconds:.1f} s.")
    return lines + [""] + notes + [""]


def main():
    args = script_args()
    out = args[0] if args else None
    names = args[1:] or list(SETUPS) + list(MOVING) + [
        f"adaptive_{n}" for n in ("sun", "hdri", "area", "point")]
    moving_names = [n for n in names if n in MOVING]
    adaptive_names = [n[len("adaptive_"):] for n in names if n.startswith("adaptive_")]
    names = [n for n in names if n in SETUPS]
    if not names:
        emit((moving_table(moving_names) if moving_names else []) +
             (adaptive_table(adaptive_names) if adaptive_names else []), out)
        return
    lines = [
        "## Equal-time quality against Cycles",
        "",
        f"{WIDTH}x{HEIGHT}, {BOUNCES} bounces, every set-up at rest. Reference: Cycles at "
        f"{REFERENCE_SAMPLES} samples with another seed than the images it judges. Error: mean "
        "squared difference to the reference over the reference's mean square; error-time: "
        "error times render time (export included, as an artist waits for it; the median of "
        f"{TIMING_RUNS} renders; lower is better). "
        "The last column is Cycles' error-time over ours: above 1, ours leaves less error in the "
        "same time. (`bench/equal_time_bench.py`)",
        "",
        "| set-up | samples | Cycles time | Cycles error | ours time | ours error | "
        "ratio Cycles/ours error-time |",
        "|---|---|---|---|---|---|---|",
    ]
    notes = []
    for name in names:
        title, ref_seconds, rows, mean_ours, mean_ref = measure(name)
        for r in rows:
            c, o = r["cycles"], r["ours"]
            lines.append(f"| {title} | {r['samples']} | {c[0]:.2f} s | {c[1]:.5f} | "
                         f"{o[0]:.2f} s | {o[1]:.5f} | {c[2] / o[2]:.2f} |")
        notes.append(f"- {title}: reference {ref_seconds:.1f} s; mean of ours at 1024 samples "
                     f"{mean_ours:.4f}, of the reference {mean_ref:.4f}.")
    lines += [""] + notes + [""]
    if moving_names:
        lines += moving_table(moving_names)
    if adaptive_names:
        lines += adaptive_table(adaptive_names)
    emit(lines, out)


main()
