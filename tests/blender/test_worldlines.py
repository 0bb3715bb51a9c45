"""Animated world-lines: objects and cameras that Blender's animation moves (keyframes, drivers)
follow it relativistically: light delay, aberration and contraction along the world-line the
animation describes, against closed forms of special relativity."""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402
from harness import (add_camera, add_uv_sphere, clear_scene, expect_render_error,  # noqa: E402
                     pixel_direction, predicted_outline, render_to, tmpdir)

C = 10.0  # light_speed, scene units per second
FPS = 24.0


def pass_reader(scene, name):
    """Routes a render pass to an EXR of its own; returns a function reading it."""
    directory = tmpdir()
    tree = harness.compositor_tree(scene)
    rl = tree.nodes.new("CompositorNodeRLayers")
    out = harness.FileOutput(tree, directory)
    file = name.replace(" ", "_")
    out.add(rl.outputs[name], file)
    out.finish(rl.outputs["Image"])
    return lambda frame: harness.read_image(out.path(directory, file, frame))[..., 0]


def emission_time_pass(scene):
    return pass_reader(scene, "Emission Time")


def ray_hits(path, radius, t0, width, height, lens, s_range):
    """For each pixel centre of the test camera (at the origin, looking down -Z, at rest,
    observing at t0 seconds), where its backward ray first meets a sphere of proper radius
    `radius` whose centre follows path(t) -> (position (n, 3), velocity (n, 3) as fractions of
    c), contracted along its velocity by its gamma at that moment: (covered, emission time in
    seconds). Found by scanning the ray and bisecting, independently of the engine."""
    dirs = np.array([[pixel_direction(x, y, width, height, lens) for x in range(width)]
                     for y in range(height)]).reshape(-1, 3)

    def distance2(s, idx):
        """For the pixels idx at ray parameters s: the squared distance from the centre with
        the part along v stretched by gamma (< radius^2 inside the sphere), and beta^2."""
        t = t0 - s / C
        p, v = path(t)
        rel = s[:, None] * dirs[idx] - p
        b2 = np.sum(v * v, axis=1)
        gamma = 1.0 / np.sqrt(1.0 - b2)
        along = np.where(b2 > 0, np.sum(rel * v, axis=1) / np.maximum(b2, 1e-300), 0.0)
        # The lab shape: the proper sphere contracted by 1/gamma along v.
        perp = rel - along[:, None] * v
        return np.sum(perp * perp, axis=1) + (gamma * along) ** 2 * b2, b2

    def inside(s, idx):
        """For the pixels idx at ray parameters s: < 0 inside the sphere."""
        return distance2(s, idx)[0] - radius * radius

    n = len(dirs)
    covered = np.zeros(n, bool)
    s_hit = np.full(n, np.nan)
    # Only rays that come near the sphere are scanned finely. Along a ray the stretched
    # distance changes by at most gamma (1 + beta) per unit of s (the ray point moves by 1, the
    # centre by beta; the stretch, gamma, along a velocity of fixed direction, as both paths
    # here have), plus what gamma's own change adds, a few percent of that here. A ray that
    # enters the sphere comes within half a coarse step of a coarse point, so the margin of two
    # whole steps' reach is four times what it needs.
    every = np.arange(n)
    nearest, fastest = np.full(n, np.inf), 0.0
    coarse = 0.05
    for s in np.arange(s_range[0], s_range[1] + coarse, coarse):
        q, b2 = distance2(np.full(n, s), every)
        nearest = np.minimum(nearest, q)
        fastest = max(fastest, float(b2.max()))
    reach = (1.0 + math.sqrt(fastest)) / math.sqrt(1.0 - fastest) * coarse
    # The pixels not yet covered, scanned along their rays; each entry found is bisected.
    active = np.flatnonzero(np.sqrt(nearest) <= radius + 2.0 * reach)
    f_prev = inside(np.full(len(active), float(s_range[0])), active)
    prev_s = s_range[0]
    for s in np.arange(s_range[0] + 0.005, s_range[1], 0.005):
        f = inside(np.full(len(active), s), active)
        new = (f <= 0.0) & (f_prev > 0.0)
        if np.any(new):
            idx = active[new]
            lo, hi = np.full(len(idx), prev_s), np.full(len(idx), s)
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                fm = inside(mid, idx)
                lo = np.where(fm > 0.0, mid, lo)
                hi = np.where(fm > 0.0, hi, mid)
            covered[idx] = True
            s_hit[idx] = 0.5 * (lo + hi)
            active, f = active[~new], f[~new]
        prev_s, f_prev = s, f
    return covered.reshape(height, width), (t0 - s_hit / C).reshape(height, width)


def interior(mask):
    """Pixels whose eight neighbours agree with them (away from the outline)."""
    m = mask.astype(int)
    same = np.ones_like(mask, bool)
    h, w = mask.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            sh = np.roll(np.roll(m, dy, 0), dx, 1)
            same &= sh == m
    same[0, :] = same[-1, :] = same[:, 0] = same[:, -1] = False
    return same


def compare(img, etime, covered, t_hit, label):
    alpha = img[..., 3]
    sure = interior(covered)
    wrong = int(np.sum(sure & ((alpha > 0.5) != covered)))
    inside = sure & covered
    err = float(np.max(np.abs(etime[inside] - t_hit[inside]))) if inside.any() else 0.0
    print(f"{label}: {int(np.sum(covered))} pixels covered, {int(np.sum(sure))} away from the "
          f"outline, {wrong} disagree; emission times within {err:.2e} s")
    assert int(np.sum(inside)) > 150, int(np.sum(inside))
    assert wrong == 0, wrong
    assert err < 2e-4, err


def hyperbola(x0, a):
    """Constant proper acceleration a (units/s^2) along +x from rest at t = 0 at x0: the centre
    and velocity (fractions of c) at lab times t (s)."""
    def path(t):
        t = np.asarray(t, float)
        k = a * t / C
        root = np.sqrt(1.0 + k * k)
        p = np.zeros((len(t), 3))
        p[:, 0] = x0[0] + C * C / a * (root - 1.0)
        p[:, 1] = x0[1]
        p[:, 2] = x0[2]
        v = np.zeros((len(t), 3))
        v[:, 0] = k / root
        return p, v
    return path


def test_hyperbolic_motion_by_a_driver():
    """A sphere given constant proper acceleration by a driver on its x location: every pixel's
    ray meets it where the hyperbola puts it when the light left (the retarded event found by
    solving the ray against the world-tube, contracted by the speed there), its emission time is
    that event's, and its outline is the Penrose-Terrell circle of a sphere moving inertially
    with the velocity it had then."""
    width, height, lens, radius = 128, 96, 30.0, 1.0
    scene = clear_scene(width, height)
    scene.render.filter_size = 0.0
    scene.relativistic.samples = 1
    scene.relativistic.light_speed = C
    # A hundredth of a pixel: the emission times below hold to a thousandth of a second.
    scene.relativistic.worldline_tolerance = 0.01
    x0, a = (-14.0, 0.0, -12.0), 5.0
    ball = add_uv_sphere("Rocket", radius, x0, segments=128)
    drv = ball.driver_add("location", 0).driver
    drv.type = 'SCRIPTED'
    # (A simple expression, which Blender evaluates without Python: Python drivers do not run
    # in a factory-startup Blender.)
    k = f"({a / C} * frame / {FPS})"
    drv.expression = f"{x0[0]} + {C * C / a} * (sqrt(1 + {k} * {k}) - 1)"
    add_camera(lens=lens)
    frame = 95
    scene.frame_set(frame)
    read_etime = emission_time_pass(scene)
    img = render_to(os.path.join(tmpdir(), "hyperbola.exr"))
    etime = read_etime(frame)
    t0 = frame / FPS
    path = hyperbola(x0, a)
    covered, t_hit = ray_hits(path, radius, t0, width, height, lens, (6.0, 24.0))
    compare(img, etime, covered, t_hit, "hyperbolic motion")
    # The retarded event of the centre, and the circle of the sphere moving as it moved then.
    lo, hi = t0 - 3.0, t0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        p, _v = path([mid])
        if np.linalg.norm(p[0]) > C * (t0 - mid):
            hi = mid
        else:
            lo = mid
    p, v = path([lo])
    beta = float(np.linalg.norm(v[0]))
    print(f"retarded event of the centre: t = {lo:.4f} s at x = {p[0][0]:.3f}, speed {beta:.3f}c")
    assert 0.6 < beta < 0.9
    centre = p[0] - v[0] * lo * C  # the tangent world-line at its engine time 0
    axis, alpha = predicted_outline(centre, v[0], radius, t0 * C)
    pixel = 2.0 * (0.5 * 36.0 / lens) / width
    mismatched = inside = 0
    for y in range(height):
        for x in range(width):
            ang = math.acos(np.clip(pixel_direction(x, y, width, height, lens) @ axis, -1, 1))
            if ang < alpha - pixel:
                inside += 1
                mismatched += img[y, x, 3] != 1.0
            elif ang > alpha + pixel:
                mismatched += img[y, x, 3] != 0.0
    print(f"tangent Penrose-Terrell circle: {inside} pixels inside, {mismatched} disagree")
    assert inside > 150 and mismatched == 0, (inside, mismatched)


def test_uniform_keyframes_render_like_the_velocity_property():
    """Two linear keyframes (extrapolated linearly) move a sphere uniformly: one inertial piece,
    and the same image, pixel for pixel, as the same motion given by `velocity` with the pose at
    the reference time."""
    width, height = 96, 72
    scene = clear_scene(width, height)
    scene.render.filter_size = 0.0
    scene.relativistic.samples = 1
    scene.relativistic.light_speed = C
    start, end = (-6.0, 1.0, -10.0), (-1.0, 0.0, -12.0)
    ball = add_uv_sphere("Probe", 1.2, start, segments=96)
    ball.keyframe_insert("location", frame=1)
    ball.location = end
    ball.keyframe_insert("location", frame=25)
    for fc in harness.fcurves(ball.animation_data.action):
        fc.extrapolation = 'LINEAR'
        for k in fc.keyframe_points:
            k.interpolation = 'LINEAR'
    add_camera(lens=22.0)
    scene.frame_set(30)
    keyed = render_to(os.path.join(tmpdir(), "keyed.exr"))
    ball.animation_data_clear()
    ball.location = start
    v = tuple((e - s) / (24.0 / FPS) / C for s, e in zip(start, end))
    ball["velocity"] = v
    scene.relativistic.reference_time = 1.0 / FPS
    scene.frame_set(30)
    given = render_to(os.path.join(tmpdir(), "given.exr"))
    differ = int(np.sum(keyed[..., 3] != given[..., 3]))
    colour = float(np.max(np.abs(keyed - given)))
    print(f"uniform keyframes vs velocity {tuple(round(x, 4) for x in v)}: "
          f"{int(np.sum(given[..., 3] > 0))} pixels covered, {differ} differ, colour {colour:.2e}")
    assert np.sum(given[..., 3] > 0) > 150
    assert differ == 0 and colour < 1e-5, (differ, colour)


def test_keyframed_velocity_property():
    """A `velocity` property keyframed from rest to 0.7c: the sphere moves by its integral from
    its pose at the reference time; every pixel against the closed form of that world-line."""
    width, height, lens, radius = 112, 84, 35.0, 1.5
    scene = clear_scene(width, height)
    scene.render.filter_size = 0.0
    scene.relativistic.samples = 1
    scene.relativistic.light_speed = C
    scene.relativistic.worldline_tolerance = 0.01
    x0 = (-5.0, 0.5, -11.0)
    ball = add_uv_sphere("Sled", radius, x0, segments=128)
    ball["velocity"] = (0.0, 0.0, 0.0)
    ball.keyframe_insert('["velocity"]', frame=10)
    ball["velocity"] = (0.7, 0.0, 0.0)
    ball.keyframe_insert('["velocity"]', frame=40)
    for fc in harness.fcurves(ball.animation_data.action):
        for k in fc.keyframe_points:
            k.interpolation = 'LINEAR'
    scene.relativistic.reference_time = 0.0
    add_camera(lens=lens)
    frame = 60
    scene.frame_set(frame)
    read_etime = emission_time_pass(scene)
    img = render_to(os.path.join(tmpdir(), "sled.exr"))
    etime = read_etime(frame)
    t1, t2, vmax = 10 / FPS, 40 / FPS, 0.7

    def path(t):
        t = np.asarray(t, float)
        # v = 0 before t1, rising linearly to vmax at t2, vmax after (constant extrapolation).
        ramp = np.clip((t - t1) / (t2 - t1), 0.0, 1.0)
        dist = np.where(t < t1, 0.0,
                        np.where(t < t2, 0.5 * vmax * (t - t1) * ramp,
                                 0.5 * vmax * (t2 - t1) + vmax * (t - t2)))
        p = np.zeros((len(t), 3))
        p[:, 0] = x0[0] + C * dist
        p[:, 1], p[:, 2] = x0[1], x0[2]
        v = np.zeros((len(t), 3))
        v[:, 0] = vmax * ramp
        return p, v
    covered, t_hit = ray_hits(path, radius, frame / FPS, width, height, lens, (5.0, 25.0))
    compare(img, etime, covered, t_hit, "keyframed velocity")


def test_accelerating_camera_sees_what_a_comoving_camera_sees():
    """A camera accelerated by a driver observes at t0 as an inertial camera with its pose and
    velocity there (its rest frame at that event): the same image, pixel for pixel."""
    width, height = 80, 60
    scene = clear_scene(width, height)
    scene.render.filter_size = 0.0
    scene.relativistic.samples = 1
    scene.relativistic.light_speed = C
    for i, (x, z) in enumerate(((-3, -8), (2, -10), (5, -14), (-6, -16))):
        add_uv_sphere(f"Buoy {i}", 1.0, (x, 0.5 * i - 1, z), segments=64)
    cam = add_camera(lens=24.0)
    a = 6.0
    drv = cam.driver_add("location", 0).driver
    k = f"({a / C} * frame / {FPS})"
    drv.expression = f"{C * C / a} * (sqrt(1 + {k} * {k}) - 1)"
    frame = 30
    scene.frame_set(frame)
    accelerated = render_to(os.path.join(tmpdir(), "accelerated.exr"))
    t0 = frame / FPS
    k = a * t0 / C
    x_now = C * C / a * (math.sqrt(1 + k * k) - 1)
    beta = k / math.sqrt(1 + k * k)
    cam.driver_remove("location", 0)
    cam.location = (x_now, 0.0, 0.0)
    cam["velocity"] = (beta, 0.0, 0.0)
    scene.relativistic.reference_time = t0
    scene.frame_set(frame)
    comoving = render_to(os.path.join(tmpdir(), "comoving.exr"))
    differ = int(np.sum(accelerated[..., 3] != comoving[..., 3]))
    colour = float(np.max(np.abs(accelerated - comoving)))
    print(f"camera at {beta:.3f}c: {int(np.sum(comoving[..., 3] > 0))} pixels covered, {differ} "
          f"differ, colour {colour:.2e}")
    assert np.sum(comoving[..., 3] > 0) > 200
    assert differ <= 2 and colour < 1e-3, (differ, colour)
    # The motion shows: a camera at rest at the same place sees another image.
    del cam["velocity"]
    at_rest = render_to(os.path.join(tmpdir(), "at_rest.exr"))
    assert np.sum(at_rest[..., 3] != comoving[..., 3]) > 50


def add_wheel(name, radius, centre, turns_per_frame, segments=64):
    """A flat disc (a fan of triangles) in the horizontal plane through `centre`, turned about
    the world's +Y by a driver: turns_per_frame radians each frame."""
    verts = [(0.0, 0.0, 0.0)] + [(radius * math.cos(a), 0.0, -radius * math.sin(a))
                                 for a in np.linspace(0, 2 * math.pi, segments, endpoint=False)]
    faces = [(0, i + 1, (i + 1) % segments + 1) for i in range(segments)]
    wheel = harness.add_mesh_object(name, verts, faces,
                                    mats=(harness.material("Tyre", (0.8, 0.8, 0.8)),),
                                    location=centre)
    drv = wheel.driver_add("rotation_euler", 1).driver
    drv.type = 'SCRIPTED'
    drv.expression = f"frame * {turns_per_frame}"
    return wheel


def test_spinning_wheel_doppler_pass():
    """A wheel at rest turning (by a driver) with its rim at 0.8c, seen from above at a slant:
    the Doppler pass gives each point the shift of its own velocity u = omega x r, 1 / (gamma
    (1 + u.d)) along the pixel's direction d, computed here where the pixel's ray meets the
    wheel's plane: blue where the rim comes towards the camera, red where it recedes."""
    width, height, lens = 96, 72, 20.0
    scene = clear_scene(width, height)
    scene.render.filter_size = 0.0
    s = scene.relativistic
    s.light_speed, s.samples, s.doppler = C, 1, 'SPECTRAL'
    r, centre, omega = 2.0, np.array([0.0, -2.0, -6.0]), 0.8 * C / 2.0  # rad/s
    add_wheel("Wheel", r, tuple(centre), omega / FPS)
    add_camera(lens=lens)
    scene.frame_set(12)
    doppler = pass_reader(scene, "Doppler")
    render_to(os.path.join(tmpdir(), "wheel.exr"))
    seen = doppler(12)
    worst, lo, hi, inside = 0.0, 10.0, 0.0, 0
    for y in range(height):
        for x in range(width):
            d = pixel_direction(x, y, width, height, lens)
            if d[1] >= 0.0:
                continue
            p = d * (centre[1] / d[1]) - centre
            if math.hypot(p[0], p[2]) > 0.95 * r * math.cos(math.pi / 64):
                continue
            u = np.cross((0.0, omega / C, 0.0), p)
            expected = math.sqrt(1.0 - u @ u) / (1.0 + u @ d)
            worst = max(worst, abs(seen[y, x] - expected) / expected)
            lo, hi, inside = min(lo, seen[y, x]), max(hi, seen[y, x]), inside + 1
    print(f"wheel: {inside} pixels, Doppler {lo:.3f}..{hi:.3f}, worst relative error "
          f"{worst:.2e}")
    assert inside > 300 and lo < 0.6 and hi > 1.5, (inside, lo, hi)
    assert worst < 1e-4, worst


def test_wheel_turning_faster_than_light_is_refused():
    """A wheel whose rim the animation turns faster than light: an error naming it and the
    frames."""
    def build():
        bpy.context.scene.relativistic.light_speed = C
        add_wheel("Flywheel", 2.0, (0.0, -2.0, -6.0), 1.2 * C / 2.0 / FPS)
        add_camera()
    expect_render_error(build, ["Flywheel", "turns it too fast between frames",
                                "slower than light"], "flywheel")


def test_superluminal_animation_is_refused_naming_the_frame():
    """Keyframes that move an object faster than light stop the render with an error naming the
    object and the frames where it happens."""
    def build():
        scene = bpy.context.scene
        scene.relativistic.light_speed = C
        ball = add_uv_sphere("Comet", 0.5, (0, 0, -8), segments=16)
        for frame, x in ((-10, 0.0), (-4, 0.0), (-3, 30.0)):  # 30 units in one frame: 72c
            ball.location.x = x
            ball.keyframe_insert("location", frame=frame)
        add_camera()
    expect_render_error(build, ["Comet", "faster than light", "between frames -4.00 and -3.00"],
                        "comet")


def test_animated_transform_and_velocity_property_are_refused():
    """An object with an animated transform and a `velocity` property: an error naming it and
    saying which to remove."""
    def build():
        ball = add_uv_sphere("Both", 0.5, (0, 0, -8), segments=16)
        ball["velocity"] = (0.2, 0.0, 0.0)
        ball.keyframe_insert("location", frame=1)
        ball.location = (0.1, 0, -8)
        ball.keyframe_insert("location", frame=10)
        add_camera()
    expect_render_error(build, ["Both", "animated transform", "'velocity' property"], "both")


harness.run(globals())
