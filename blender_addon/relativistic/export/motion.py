"""Motion and time: an object's velocity property, Blender's frame as the observation time, and
matrices as rows."""
import math

from .errors import ExportError
from ..properties import VELOCITY_KEY


def read_velocity(obj):
    """The object's `velocity` custom property as a tuple of 3 floats (c = 1); (0, 0, 0) if absent."""
    if obj is None or VELOCITY_KEY not in obj.keys():
        return (0.0, 0.0, 0.0)
    raw = obj[VELOCITY_KEY]
    try:
        v = tuple(float(x) for x in raw)
    except (TypeError, ValueError):
        raise ExportError(f"Object '{obj.name}': the 'velocity' property must be 3 numbers "
                          f"(a fraction of the speed of light per world axis), not {raw!r}")
    if len(v) != 3:
        raise ExportError(f"Object '{obj.name}': the 'velocity' property has {len(v)} components; "
                          "it needs 3 (x, y, z as fractions of the speed of light)")
    if not all(math.isfinite(x) for x in v):
        raise ExportError(f"Object '{obj.name}': the velocity {v} is not finite (NaN or infinity)")
    speed = math.sqrt(sum(x * x for x in v))
    if not speed < 1.0:
        raise ExportError(f"Object '{obj.name}': speed {speed:.6g}c is not below the speed of "
                          f"light (velocity {tuple(round(x, 6) for x in v)}); every object must "
                          "move slower than light")
    return v


def matrix_rows(m):
    return [tuple(row) for row in m]


def observation_time(scene):
    """Lab time t0 (seconds) of the frame being rendered, as the brief defines it."""
    r = scene.render
    return (scene.frame_current + scene.frame_subframe) * r.fps_base / r.fps
