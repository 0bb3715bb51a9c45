"""World-lines from Blender's animation.

An object whose world transform Blender's animation changes (keyframes, drivers, constraints,
parents, paths, rigid bodies: whatever the depsgraph evaluates) follows it: at lab time t its
pose is its evaluated transform at Blender time t, its velocity the derivative of its origin's
path in units of light_speed. An object whose `velocity` property is animated (and whose
transform is not) moves by the integral of that velocity from its pose at the reference time.
An object with both an animated transform and a `velocity` property is refused: the two would
each say how it moves.

The engine renders a world-line as a chain of inertial pieces, each alive over its own span of
lab times (rel_scene_set_mesh_lifetime): posed where the world-line is at the span's start, moving
along the chord to where it is at the span's end, so the chain is continuous. A piece of an
object that turns also turns at the rate of its span (rel_scene_set_mesh_spin): each point of
it is shaded with its own velocity, so a wheel's rim is bluer where it comes towards the camera
(its pose steps from piece to piece within the tolerance). The first piece
has been alive since always and the last lives on for ever (the object keeps the motion of the
ends of what was sampled).

The transforms are sampled with RenderEngine.frame_set over the lab times a frame can see: back
from the observation time by the time light takes from the camera to the farthest place an
animated object reaches in that time, and across the scene (as it is at that time) once per
bounce; every frame, halved up to REFINE_DEPTH times where the motion curves; the pieces are then
as long as the world-line allows within the tolerance (a fraction of a pixel at the object's
distance from the camera, growing with how far back a piece lies beyond what the camera sees
directly)."""
import math
import time
from typing import NamedTuple, Optional, Tuple

import numpy as np

from .errors import ExportError
from ..properties import VELOCITY_KEY

# Depsgraph evaluations a frame's first pass may take; longer histories are sampled more
# coarsely than every frame (the render says so).
MAX_SAMPLES = 4096
# Halvings of the sampling step where the motion curves.
REFINE_DEPTH = 5
# Passes that grow the history as the animated objects' paths take them farther from the
# camera (each pass adds the last growth times their speed).
GROW_PASSES = 12


def may_move(obj):
    """Whether Blender's animation may change an object's world transform or its velocity:
    animation data (keyframes, drivers, NLA), constraints or a rigid body on it or on a
    parent. (The samples tell whether it does.)"""
    o = obj
    while o is not None:
        ad = o.animation_data
        if ad is not None and (ad.action is not None or len(ad.drivers) or len(ad.nla_tracks)):
            return True
        if len(o.constraints) or o.rigid_body is not None:
            return True
        o = o.parent
    return False


class Piece(NamedTuple):
    """One inertial piece of a world-line: its pose (matrix rows) at lab time reference_time
    (engine units), its velocity (fractions of c), the span of lab times it exists over, the
    angular velocity it turns at about its origin (radians per engine time unit of its rest
    frame, world axes) and the Blender frames its span covers."""
    rows: tuple
    velocity: Tuple[float, float, float]
    reference_time: float
    alive_from: float = -math.inf
    alive_until: float = math.inf
    spin: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    frames: Optional[Tuple[float, float]] = None


class Track:
    """One object (or instance) sampled over time: its world matrices and `velocity` values."""

    def __init__(self, key, name, radius, has_velocity):
        self.key = key
        self.name = name
        self.radius = radius           # the farthest of its box from its origin (world units)
        self.has_velocity = has_velocity
        self.mats = {}                 # time (s) -> 4x4 world matrix
        self.vels = {}                 # time (s) -> velocity (fraction of c)


class WorldLines:
    """The inertial pieces of every animated object of one frame, keyed as the export keys
    instances; the camera's velocity at the observation event; what it cost."""

    def __init__(self):
        self.pieces = {}    # key -> [Piece]
        self.camera = None  # (matrix rows, velocity) of an animated camera at t0
        self.samples = 0    # depsgraph evaluations
        self.seconds = 0.0
        self.history = 0.0  # seconds of lab time sampled back from t0
        self.notes = []

    @property
    def count(self):
        return sum(len(p) for p in self.pieces.values())


def _radius(obj, matrix):
    corners = np.array([tuple(c) for c in obj.bound_box], float) if obj.type != 'LIGHT' else \
        np.zeros((1, 3))
    m = np.array(matrix)
    world = corners @ m[:3, :3].T
    return float(np.max(np.linalg.norm(world, axis=1))) if len(world) else 0.0


def _world_box(obj, matrix):
    m = np.array(matrix)
    if obj.type == 'LIGHT':
        return m[:3, 3][None, :]
    corners = np.array([tuple(c) for c in obj.bound_box], float)
    return corners @ m[:3, :3].T + m[:3, 3]


def _read_velocity(obj):
    if VELOCITY_KEY not in obj.keys():
        return None
    try:
        v = tuple(float(x) for x in obj[VELOCITY_KEY])
    except (TypeError, ValueError):
        return None  # (read_velocity reports it)
    return v if len(v) == 3 else None


def sample(engine, depsgraph, instances, bounces):
    """The world-lines of a frame's animated objects, or None when nothing may move.
    `instances`: (instance, key) pairs as the export walks them (read once, at this frame)."""
    t_start = time.perf_counter()
    scene = depsgraph.scene
    settings = scene.relativistic
    r = scene.render
    fps = r.fps / r.fps_base
    frame, subframe = scene.frame_current, scene.frame_subframe
    t0 = (frame + subframe) / fps
    c = settings.light_speed
    tracks, lookup, boxes = [], {}, []
    for inst, key in instances:
        obj = inst.object
        boxes.append(_world_box(obj, inst.matrix_world))
        mover = inst.parent.original if inst.is_instance and inst.parent is not None else \
            obj.original
        if not may_move(mover):
            continue
        name = obj.original.name if not inst.is_instance else \
            f"{obj.original.name} (instanced by {inst.parent.original.name})"
        tr = Track(key, name, _radius(obj, inst.matrix_world),
                   _read_velocity(mover) is not None)
        tr.instanced = inst.is_instance
        tr.original = obj.original
        tr.mover = mover
        tracks.append(tr)
        lookup[key] = tr
    cam = scene.camera
    cam_track = None
    if cam is not None and may_move(cam):
        cam_track = Track(("camera", cam.name_full), cam.name, 0.0,
                          _read_velocity(cam) is not None)
        cam_track.instanced = False
        cam_track.original = cam_track.mover = cam
        tracks.append(cam_track)
    if not tracks:
        return None
    lines = WorldLines()
    static_box = np.concatenate(boxes) if boxes else np.zeros((1, 3))
    # The scene's size at t0: each bounce reaches back by about the time light takes across it.
    size = float(np.linalg.norm(static_box.max(axis=0) - static_box.min(axis=0)))
    cam_pos = np.array(cam.evaluated_get(depsgraph).matrix_world)[:3, 3] if cam is not None \
        else static_box.mean(axis=0)
    step = 1.0 / fps
    times = set()

    def evaluate(new_times):
        any_instanced = any(t.instanced for t in tracks)
        for t in sorted(new_times):
            if t in times:
                continue
            f = t * fps
            fi = math.floor(f)
            engine.frame_set(int(fi), subframe=float(f - fi))
            lines.samples += 1
            for tr in tracks:
                if tr.instanced:
                    continue
                ev = tr.original.evaluated_get(depsgraph)
                tr.mats[t] = np.array(ev.matrix_world)
                if tr.has_velocity:
                    mv = tr.mover.evaluated_get(depsgraph)
                    tr.vels[t] = _read_velocity(mv)
            if any_instanced:
                for inst, key in _instances(depsgraph):
                    tr = lookup.get(key)
                    if tr is not None and tr.instanced:
                        tr.mats[t] = np.array(inst.matrix_world)
                        if tr.has_velocity:
                            tr.vels[t] = _read_velocity(tr.mover.evaluated_get(depsgraph))
            times.add(t)

    # The history a frame can see: grown with the box of where the animated objects go.
    t_lo = t0
    try:
        for _ in range(GROW_PASSES):
            pts = [static_box]
            for tr in tracks:
                if tr.mats:
                    p = np.array([m[:3, 3] for m in tr.mats.values()])
                    pts.append(p - tr.radius)
                    pts.append(p + tr.radius)
            box = np.concatenate(pts)
            reach = float(np.max(np.linalg.norm(box - cam_pos, axis=1)))
            need = t0 - (reach + bounces * size) / c
            if any(tr.has_velocity for tr in tracks):
                need = min(need, settings.reference_time)
            if need >= t_lo - 0.5 * step and times:
                break
            count = int(math.ceil((t0 - need) / step)) + 1
            if count > MAX_SAMPLES:
                step = (t0 - need) / (MAX_SAMPLES - 1)
                count = MAX_SAMPLES
            grid = {t0 - k * step for k in range(count)}
            grid.update({t0 + step, need - step})
            evaluate(grid)
            t_lo = min(times)
            # Faster than light anywhere sampled: said now, before a longer history is sought.
            ts = np.array(sorted(times))
            for tr in tracks:
                _check_speed(tr, ts, c, fps)
        if cam_track is not None:
            evaluate({t0 - step / 64.0, t0 + step / 64.0})
        lines.history = t0 - t_lo
        if step > 1.0 / fps * (1 + 1e-9):
            lines.notes.append(f"animated world-lines sampled every {step * fps:.3g} frames over "
                               f"the {lines.history:.3g} s the frame can see")
        tolerance = Tolerance(settings.worldline_tolerance, scene, cam, cam_pos, t0,
                              max(reach / c, step), size)
        # Where the motion curves, halve the steps (every track sampled at every time).
        for depth in range(1, REFINE_DEPTH + 1):
            want = set()
            ts = np.array(sorted(times))
            for tr in tracks:
                if tr is not cam_track:  # (only the camera's velocity at t0 is used)
                    want |= _curving(tr, ts, tolerance, c, step / 2 ** depth)
            if not want:
                break
            evaluate(want)
    finally:
        engine.frame_set(frame, subframe=subframe)
    ts = np.array(sorted(times))
    for tr in tracks:
        pieces = _world_line(tr, ts, tolerance, c, fps, settings.reference_time)
        if pieces is None:
            continue
        if tr is cam_track:
            lines.camera = _camera_at(tr, ts, t0, step / 64.0, c, fps, settings.reference_time)
        else:
            lines.pieces[tr.key] = pieces
    lines.seconds = time.perf_counter() - t_start
    return lines


def _instances(depsgraph):
    from . import Export
    return Export._exported_instances(depsgraph)


class Tolerance:
    """How far (scene units) a world-line's pieces may stray from it at each sample: the
    setting's fraction of a pixel, at the distance from the camera (a pixel of an orthographic
    camera is a length), growing in proportion to how far back beyond what the camera sees
    directly a sample lies (seen only through bounces, which blur it)."""

    def __init__(self, pixels, scene, cam, cam_pos, t0, direct, size):
        r = scene.render
        res = max(r.resolution_x, r.resolution_y) * r.resolution_percentage / 100.0
        res = max(res, 1.0)
        self.angle, self.length = 0.0, 0.0
        data = cam.data if cam is not None and cam.type == 'CAMERA' else None
        if data is None:
            self.length = size / res  # (no camera: the scene's size across the image)
        elif data.type == 'ORTHO':
            self.length = data.ortho_scale / res
        elif data.type == 'PANO':
            self.angle = 2.0 * math.pi / res
        else:
            self.angle = 2.0 * math.tan(0.5 * data.angle) / res
        self.pixels = pixels
        self.cam_pos = cam_pos
        self.t0 = t0
        self.direct = direct
        self.floor = 1e-9 * max(size, 1e-9)

    def at(self, ts, p, radius):
        dist = np.maximum(np.linalg.norm(p - self.cam_pos, axis=1) - radius, radius)
        pixel = np.maximum(self.angle * dist, self.length)
        return np.maximum(self.pixels * pixel * np.maximum(1.0, (self.t0 - ts) / self.direct),
                          self.floor)


def _positions(tr, ts, c, t_ref):
    """The origin's path and the linear part at the sampled times: from the matrices (an
    animated transform), or the integral of the velocity from the pose at the reference time."""
    mats = np.array([tr.mats[t] for t in ts])
    if tr.has_velocity and not _moves(mats):
        v = np.array([tr.vels[t] for t in ts], float)
        # Trapezoids from the reference time (interpolated at it).
        cum = np.zeros((len(ts), 3))
        cum[1:] = np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(ts)[:, None] * c, axis=0)
        at_ref = np.array([np.interp(t_ref, ts, cum[:, k]) for k in range(3)])
        p = mats[0][:3, 3] + cum - at_ref
        return p, mats[:, :3, :3], v
    return mats[:, :3, 3], mats[:, :3, :3], None


def _moves(mats):
    ref = mats[0]
    scale = 1.0 + np.abs(ref).max()
    return bool(np.abs(mats - ref).max() > 1e-9 * scale)


def _varies(tr, ts):
    if not tr.has_velocity:
        return False
    v = np.array([tr.vels[t] for t in ts], float)
    return bool(np.abs(v - v[0]).max() > 0.0)


def _curving(tr, ts, tolerance, c, min_step):
    """Times (midpoints of sampled steps no shorter than 2 min_step) where the track's path
    leaves the chord of its neighbours by more than the tolerance."""
    if len(ts) < 3:
        return set()
    mats = np.array([tr.mats[t] for t in ts])
    if not _moves(mats) and not _varies(tr, ts):
        return set()
    p, lin, _ = _positions(tr, ts, c, ts[0])
    f = ((ts[1:-1] - ts[:-2]) / (ts[2:] - ts[:-2]))[:, None]
    dev = np.linalg.norm(p[1:-1] - (p[:-2] + f * (p[2:] - p[:-2])), axis=1)
    turn = np.linalg.norm((lin[2:] - lin[:-2]).reshape(len(ts) - 2, 9), axis=1) * tr.radius
    # The shape's change of contraction across the two steps (as _fits measures it).
    v = np.gradient(p, ts, axis=0) / c
    b2 = np.minimum(np.sum(v[1:-1] ** 2, axis=1), 1.0 - 1e-12)
    shape = 0.5 * tr.radius * np.sqrt(b2 / (1.0 - b2)) * np.linalg.norm(v[2:] - v[:-2], axis=1)
    tol = tolerance.at(ts[1:-1], p[1:-1], tr.radius)
    bad = np.nonzero(dev + turn + shape > tol)[0] + 1
    want = set()
    for k in bad:
        for a, b in ((k - 1, k), (k, k + 1)):
            if ts[b] - ts[a] >= 2.0 * min_step * (1 - 1e-9):
                want.add(0.5 * (ts[a] + ts[b]))
    return want


def _refuse_both(tr):
    what = "Camera" if tr.key[0] == "camera" else "Object"
    raise ExportError(f"{what} '{tr.name}' has both an animated transform and a 'velocity' "
                      "property: the two would each say how it moves. Remove the 'velocity' "
                      "property (Object > Relativistic Motion) to follow the animation, or the "
                      "animation to move at the velocity")


def _refuse_fast_velocity(tr, ts, v, fps):
    """Refuses an animated velocity v (one per sample time ts) that reaches c."""
    speed = np.linalg.norm(v, axis=1)
    bad = np.nonzero(~(speed < 1.0))[0]
    if len(bad):
        k = bad[0]
        raise ExportError(f"Object '{tr.name}': its animated velocity reaches "
                          f"{speed[k]:.6g}c at frame {ts[k] * fps:.2f}; every object must "
                          "move slower than light")


def _check_speed(tr, ts, c, fps):
    """Refuses a track whose animation moves it at or faster than light between two
    samples (an animated velocity: at one), naming the object and the frames."""
    mats = np.array([tr.mats[t] for t in ts])
    if tr.has_velocity and _moves(mats):
        _refuse_both(tr)
    if tr.has_velocity:
        _refuse_fast_velocity(tr, ts, np.array([tr.vels[t] for t in ts], float), fps)
        return
    p = mats[:, :3, 3]
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / (np.diff(ts) * c)
    bad = np.nonzero(~(speed < 1.0))[0]
    if len(bad):
        k = bad[-1]  # the latest: the one nearest the frame rendered
        what = "Camera" if tr.key[0] == "camera" else "Object"
        raise ExportError(f"{what} '{tr.name}': its animation moves it faster than light "
                          f"({speed[k]:.4g}c) between frames {ts[k] * fps:.2f} and "
                          f"{ts[k + 1] * fps:.2f} (light_speed is {c:g} units per second); "
                          "everything must move slower than light")


def _world_line(tr, ts, tolerance, c, fps, t_ref):
    """The track's inertial pieces, or None when it does not move."""
    mats = np.array([tr.mats[t] for t in ts])
    moves = _moves(mats)
    if moves and tr.has_velocity:
        _refuse_both(tr)
    if not moves and not _varies(tr, ts):
        return None
    p, lin, v = _positions(tr, ts, c, t_ref)
    if v is not None:
        _refuse_fast_velocity(tr, ts, v, fps)
    tol = tolerance.at(ts, p, tr.radius)
    spans = _spans(ts, p, lin, tr.radius, tol, c)
    pieces = []
    for n, (i, j) in enumerate(spans):
        dt = ts[j] - ts[i]
        vel = (p[j] - p[i]) / (dt * c)
        speed = float(np.linalg.norm(vel))
        if not speed < 1.0:
            raise ExportError(f"Object '{tr.name}': its animation moves it faster than light "
                              f"({speed:.4g}c) between frames {ts[i] * fps:.2f} and "
                              f"{ts[j] * fps:.2f} (light_speed is {c:g} units per second); "
                              "every object must move slower than light")
        m = np.array(mats[i])
        m[:3, :3] = lin[i]
        m[:3, 3] = p[i]
        # Neighbouring pieces meet where their shapes differ by up to the tolerance: each lives
        # a little longer at both ends, so that no ray passes between them at a seam (where
        # both exist the nearer hit is taken, and either is within the tolerance). A surface
        # moving at speed beta away from the light takes 1 / (1 - beta) longer to cross that.
        overlap = 2.0 * float(max(tol[i], tol[j])) / (1.0 - min(speed, 1.0 - 1e-6))
        pieces.append(Piece([tuple(row) for row in m], tuple(float(x) for x in vel), ts[i] * c,
                            -math.inf if n == 0 else ts[i] * c - overlap,
                            math.inf if n == len(spans) - 1 else ts[j] * c + overlap,
                            _spin(lin[i], lin[j], dt * c, speed),
                            (ts[i] * fps, ts[j] * fps)))
    return pieces


def _rotation(lin):
    """The rotation of a linear map (its polar factor; for a mirroring map, a reflection)."""
    u, _, vt = np.linalg.svd(lin)
    return u @ vt


def _spin(lin_a, lin_b, dt, speed):
    """The angular velocity that turns pose lin_a into lin_b in dt (engine time units) of lab
    time, in the rest frame of a piece moving at `speed` (whose clocks run 1 / gamma as fast):
    radians per engine time unit, world axes."""
    turn = _rotation(lin_b) @ _rotation(lin_a).T
    if np.linalg.det(turn) < 0.0:
        return (0.0, 0.0, 0.0)  # (mirrored between its ends: not a turn)
    w = 0.5 * np.array([turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]])
    s = float(np.linalg.norm(w))
    if s < 1e-12:
        return (0.0, 0.0, 0.0)
    angle = math.atan2(s, 0.5 * (float(np.trace(turn)) - 1.0))
    gamma = 1.0 / math.sqrt((1.0 - speed) * (1.0 + speed))
    return tuple(float(x) for x in w / s * angle * gamma / dt)


def _spans(ts, p, lin, radius, tol, c):
    """Sample spans [i, j], each as long as the piece along its chord stays within the tolerance
    of the world-line at every sample inside it: the origin's place, the pose (against the
    span's first) and the shape, contracted by the chord's velocity rather than the velocity
    there."""
    n = len(ts)
    # The velocity at each sample (fractions of c), from its neighbours.
    v = np.gradient(p, ts, axis=0) / c
    spans, i = [], 0
    while i < n - 1:
        j = i + 1
        while j + 1 < n and _fits(ts, p, lin, v, radius, tol, c, i, j + 1):
            j += 1
        spans.append((i, j))
        i = j
    return spans


def _fits(ts, p, lin, v, radius, tol, c, i, j):
    f = ((ts[i:j + 1] - ts[i]) / (ts[j] - ts[i]))[:, None]
    dev = np.linalg.norm(p[i:j + 1] - (p[i] + f * (p[j] - p[i])), axis=1)
    turn = np.linalg.norm((lin[i:j + 1] - lin[i]).reshape(j + 1 - i, 9), axis=1) * radius
    # The contraction of a point `radius` out along the motion changes by up to gamma beta
    # times the change of velocity (d(1/gamma)/d(beta) = -gamma beta).
    chord = (p[j] - p[i]) / ((ts[j] - ts[i]) * c)
    b2 = np.minimum(np.sum(v[i:j + 1] ** 2, axis=1), 1.0 - 1e-12)
    shape = radius * np.sqrt(b2 / (1.0 - b2)) * np.linalg.norm(v[i:j + 1] - chord, axis=1)
    return bool(np.all(dev + turn + shape <= tol[i:j + 1]))


def _camera_at(tr, ts, t0, delta, c, fps, t_ref):
    """An animated camera at the observation event: its pose there and its velocity (the
    derivative of its path)."""
    p, lin, v = _positions(tr, ts, c, t_ref)
    k0 = int(np.argmin(np.abs(ts - t0)))
    if v is not None:
        vel = v[k0]
    else:
        a = int(np.argmin(np.abs(ts - (t0 - delta))))
        b = int(np.argmin(np.abs(ts - (t0 + delta))))
        vel = (p[b] - p[a]) / ((ts[b] - ts[a]) * c)
    speed = float(np.linalg.norm(vel))
    if not speed < 1.0:
        raise ExportError(f"Camera '{tr.name}': its animation moves it faster than light "
                          f"({speed:.4g}c) at frame {t0 * fps:.2f}; the camera must move slower "
                          "than light")
    m = np.array(tr.mats[ts[k0]])
    m[:3, 3] = p[k0]
    return [tuple(row) for row in m], tuple(float(x) for x in vel)
