"""The 3D viewport's Rendered shading: the observer of the view, and a render session that
refines the view's image on a thread of its own.

The observer is the scene camera in camera view (its velocity, lens and depth of field
included) and a viewer at rest in the lab at the view's eye otherwise. Its projection is read
off the view's own matrices, so the image lines up with what the viewport shows, zoom, lens
shift and camera-view framing included. The observation time is the current frame's.

A session renders a coarse image first (a quarter of the resolution each way, one sample), then
the full view in rounds of samples up to Viewport Samples; a new image is published after every
round. Any change (an edit, a view move, another frame) restarts it: the engine stops within a
few milliseconds of being asked. No thread outlives its session, and sessions end with their
viewport."""
import threading
import time
import weakref

import numpy as np

from . import _bridge
from .progressive import Rounds

# Work per viewport round, in seconds: the image is redrawn about this often while it refines.
ROUND_SECONDS = 0.2
# The coarse first image: each side divided by this, when the view has pixels enough.
COARSE_DIVIDER = 4


def _rows(m):
    return [float(m[i][j]) for i in range(4) for j in range(4)]


def camera_box(region, rv3d, scene):
    """The scene camera's frame in a camera view, in region pixels: (x, y, width, height)."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d
    cam = scene.camera
    corners = [cam.matrix_world @ v for v in cam.data.view_frame(scene=scene)]
    pts = [location_3d_to_region_2d(region, rv3d, c) for c in corners]
    if any(p is None for p in pts):
        return None
    x0, x1 = min(p.x for p in pts), max(p.x for p in pts)
    y0, y1 = min(p.y for p in pts), max(p.y for p in pts)
    w, h = int(round(x1 - x0)), int(round(y1 - y0))
    return (int(round(x0)), int(round(y0)), w, h) if w > 0 and h > 0 else None


def panorama_in_camera_view(rv3d, scene_camera):
    """Whether a camera view looks through a panoramic scene camera: the panorama is then
    rendered into the camera's frame, as F12 renders it."""
    return rv3d.view_perspective == 'CAMERA' and scene_camera is not None and \
        scene_camera.get("type") == _bridge.CAMERA_PANORAMIC


def view_camera(rv3d, space, width, height, scene_camera, observation_time):
    """The engine camera of a viewport region: rv3d (RegionView3D) and space (SpaceView3D)
    give the view; scene_camera is the export's description of the scene camera (used in
    camera view). Returns (camera dict, words naming the observer)."""
    if panorama_in_camera_view(rv3d, scene_camera):
        cam = dict(scene_camera, observation_time=observation_time)
        for key in ("shutter_open", "shutter_close", "shutter_curve"):
            cam.pop(key, None)
        return cam, "the scene camera (a panorama, in its frame)"
    view = np.array(rv3d.view_matrix, dtype=np.float64)
    world_from_view = np.linalg.inv(view)
    # Without scale: the view matrix is a rotation and a translation.
    for k in range(3):
        world_from_view[:3, k] /= np.linalg.norm(world_from_view[:3, k])
    p = np.array(rv3d.window_matrix, dtype=np.float64)
    in_camera = rv3d.view_perspective == 'CAMERA' and scene_camera is not None
    cam = {"sensor_fit": _bridge.SENSOR_FIT_HORIZONTAL, "sensor_width": 36.0,
           "sensor_height": 36.0 * height / max(width, 1)}
    fx, fy = p[0][0], p[1][1]
    if p[3][3] == 0.0:
        # Perspective: x_ndc = fx tan(x) - p02, so the frame spans tan in p02/fx -+ 1/fx.
        cam.update(type=_bridge.CAMERA_PERSPECTIVE, focal_length=18.0 * fx,
                   shift_x=0.5 * p[0][2], shift_y=0.5 * p[1][2] * fx / fy)
        clip_start, clip_end = space.clip_start, space.clip_end
    else:
        # Orthographic: x_ndc = fx x + p03. Blender's orthographic views see objects on both
        # sides of the eye (clipping from -clip_end / 2): the eye steps back by that much.
        cam.update(type=_bridge.CAMERA_ORTHOGRAPHIC, focal_length=50.0, ortho_scale=2.0 / fx,
                   shift_x=-0.5 * p[0][3], shift_y=-0.5 * p[1][3] * fx / fy)
        clip_start, clip_end = 0.0, space.clip_end
        if not in_camera:
            world_from_view[:3, 3] += world_from_view[:3, 2] * (0.5 * space.clip_end)
    cam["matrix_world"] = _rows(world_from_view)
    cam["observation_time"] = observation_time
    if in_camera:
        for key in ("velocity", "reference_time", "aperture_radius", "focus_distance",
                    "aperture_blades", "aperture_rotation", "aperture_ratio", "clip_start",
                    "clip_end"):
            if key in scene_camera:
                cam[key] = scene_camera[key]
        speed = float(np.linalg.norm(scene_camera["velocity"]))
        who = f"the scene camera (|v| = {speed:.3g} c)" if speed > 0 else "the scene camera"
        return cam, who
    cam.update(clip_start=max(clip_start, 1e-6), clip_end=max(clip_end, 2e-6),
               velocity=(0.0, 0.0, 0.0), reference_time=0.0)
    return cam, "a viewer at rest at the view's eye"


class Image:
    """One published image: width x height RGBA floats, rows from the bottom."""

    def __init__(self, width, height, rgba, samples, coarse):
        self.width, self.height = width, height
        self.rgba = rgba
        self.samples = samples
        self.coarse = coarse


class Session:
    """A viewport's background render of one bridge scene."""

    def __init__(self):
        self._thread = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._image = None
        self.version = 0       # bumped with every image published
        self.drawn = -1        # the version last drawn
        self.key = None        # what the running render shows
        self.status = ""
        self.error = None
        self.note = ""         # what the view shows differently from F12, for the stats line
        self.started = 0.0
        _sessions.add(self)
        _ensure_timer()

    def start(self, key, bridge, camera, settings, samples):
        """Renders camera x settings (a dict for the bridge) up to `samples`, replacing any
        render in progress."""
        self.stop()
        self.key = key
        self.error = None
        self.started = time.perf_counter()
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._run, args=(bridge, camera, dict(settings), samples, self._stop),
            name="Relativistic viewport", daemon=True)
        self._thread.start()

    def stop(self):
        """Stops the render in progress and waits for its thread (the engine stops within
        milliseconds of being asked)."""
        thread = self._thread
        if thread is not None:
            self._stop.set()
            thread.join()
            self._thread = None

    def close(self):
        self.stop()
        _sessions.discard(self)

    def image(self):
        with self._lock:
            return self._image

    def running(self):
        return self._thread is not None and self._thread.is_alive()

    def _publish(self, image, status):
        with self._lock:
            self._image = image
            self.status = status
            self.version += 1

    def _run(self, bridge, camera, settings, samples, stop):
        width, height = settings["width"], settings["height"]
        try:
            if width * height >= 64 * 64 * COARSE_DIVIDER * COARSE_DIVIDER:
                cw, ch = max(width // COARSE_DIVIDER, 1), max(height // COARSE_DIVIDER, 1)
                coarse = dict(settings, width=cw, height=ch, samples=1, sample_offset=0)
                rgba = np.empty(cw * ch * 4, np.float32)
                stats = bridge.render(camera, coarse, rgba, progress=lambda f: stop.is_set())
                if stats["cancelled"]:
                    return
                self._publish(Image(cw, ch, rgba, 1, True), "Coarse image")
            rounds = Rounds(bridge, camera, settings, samples, ROUND_SECONDS)
            rgba = np.empty(width * height * 4, np.float32)

            def on_round(mean, done):
                left = rounds.remaining_seconds()
                status = f"Sample {done}/{samples}"
                if done < samples and left is not None:
                    status += f", {left:.1f} s left"
                self._publish(Image(width, height, mean.copy(), done, False), status)

            rounds.run(rgba, on_round=on_round, progress=lambda _fraction: stop.is_set())
            if not rounds.cancelled:
                elapsed = time.perf_counter() - self.started
                with self._lock:
                    mean = rounds.mean_samples()
                    spent = f" ({mean:.1f} per pixel)" if mean is not None else ""
                    self.status = (f"Sample {samples}/{samples}{spent} in {elapsed:.2f} s | "
                                   f"{rounds.stats['effects_summary']}")
                    self.version += 1
        except (_bridge.Error, ValueError, TypeError) as e:
            with self._lock:
                self.error = str(e)
                self.version += 1


# Every live session, for the timer that asks Blender to redraw views with a new image.
_sessions = weakref.WeakSet()
_timer_running = False


def _redraw_tick():
    """Runs on Blender's main thread: redraws the 3D views in Rendered shading when a session
    has published an image that is not drawn yet; stops when no session is left."""
    global _timer_running
    import bpy
    if not _sessions:
        _timer_running = False
        return None
    if any(s.version != s.drawn for s in list(_sessions)):
        wm = bpy.context.window_manager
        for window in (wm.windows if wm else ()):
            for area in window.screen.areas:
                if area.type == 'VIEW_3D' and area.spaces.active.shading.type == 'RENDERED':
                    area.tag_redraw()
    return 0.03


def _ensure_timer():
    global _timer_running
    import bpy
    if not _timer_running:
        _timer_running = True
        bpy.app.timers.register(_redraw_tick, first_interval=0.03, persistent=True)


def stop_all():
    """Stops every session (the add-on is being disabled, or Blender quits)."""
    for s in list(_sessions):
        s.close()
