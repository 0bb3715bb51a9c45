"""The scene camera as the engine's camera description."""
from .. import _bridge
from .errors import ExportError
from .motion import matrix_rows, read_velocity


def camera_description(depsgraph, scene, reference_time):
    """The scene camera for the bridge: projection, pose, velocity and reference time."""
    cam_obj = scene.camera
    if cam_obj is None:
        raise ExportError(f"Scene '{scene.name}' has no active camera; add a camera and make "
                          "it active (Scene Properties > Camera)")
    if cam_obj.type != 'CAMERA':
        raise ExportError(f"Object '{cam_obj.name}' is the scene camera but is not a camera")
    cam_eval = cam_obj.evaluated_get(depsgraph)
    cam = cam_eval.data
    if cam.type == 'PANO':
        raise ExportError(f"Camera '{cam_obj.name}': panoramic cameras are not supported; "
                          "use Perspective or Orthographic")
    fit = {'AUTO': _bridge.SENSOR_FIT_AUTO, 'HORIZONTAL': _bridge.SENSOR_FIT_HORIZONTAL,
           'VERTICAL': _bridge.SENSOR_FIT_VERTICAL}[cam.sensor_fit]
    return {
        "type": _bridge.CAMERA_ORTHOGRAPHIC if cam.type == 'ORTHO'
        else _bridge.CAMERA_PERSPECTIVE,
        "matrix_world": matrix_rows(cam_eval.matrix_world),
        "focal_length": cam.lens,
        "sensor_width": cam.sensor_width,
        "sensor_height": cam.sensor_height,
        "sensor_fit": fit,
        "shift_x": cam.shift_x,
        "shift_y": cam.shift_y,
        "ortho_scale": cam.ortho_scale,
        "clip_start": cam.clip_start,
        "clip_end": cam.clip_end,
        "velocity": read_velocity(cam_obj),
        "reference_time": reference_time,
    }
