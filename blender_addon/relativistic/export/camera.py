"""The scene camera as the engine's camera description: projection (perspective, orthographic,
Cycles' panoramas), depth of field and the shutter of Blender's motion blur."""
import numpy as np

from .. import _bridge
from .errors import ExportError
from .motion import matrix_rows, read_velocity

PANORAMAS = {'EQUIRECTANGULAR': _bridge.PANORAMA_EQUIRECTANGULAR,
             'FISHEYE_EQUIDISTANT': _bridge.PANORAMA_FISHEYE_EQUIDISTANT,
             'FISHEYE_EQUISOLID': _bridge.PANORAMA_FISHEYE_EQUISOLID,
             'MIRRORBALL': _bridge.PANORAMA_MIRROR_BALL}


def _panorama_settings(cam):
    """The panorama's settings: on the camera itself since Blender 4, in its Cycles settings
    before (3.x)."""
    return cam if hasattr(cam, "panorama_type") else cam.cycles


def _shutter(scene, light_speed):
    """(open, close, curve) of Blender's motion blur in engine time: the shutter's length in
    frames around the frame (Cycles' position: centre, start or end), and its curve sampled."""
    r = scene.render
    if not r.use_motion_blur or not r.motion_blur_shutter > 0.0:
        return 0.0, 0.0, None
    length = r.motion_blur_shutter * r.fps_base / r.fps * light_speed
    position = getattr(r, "motion_blur_position", None) or \
        getattr(getattr(scene, "cycles", None), "motion_blur_position", 'CENTER')
    start = {'START': 0.0, 'END': -length}.get(position, -0.5 * length)
    curve = r.motion_blur_shutter_curve
    curve.initialize()
    xs = np.linspace(0.0, 1.0, 65)
    weights = [max(0.0, float(curve.evaluate(curve.curves[0], float(x)))) for x in xs]
    return start, start + length, weights


def camera_description(depsgraph, scene, reference_time, light_speed):
    """The scene camera for the bridge: projection, pose, velocity, reference time, lens and
    shutter."""
    cam_obj = scene.camera
    if cam_obj is None:
        raise ExportError(f"Scene '{scene.name}' has no active camera; add a camera and make "
                          "it active (Scene Properties > Camera)")
    if cam_obj.type != 'CAMERA':
        raise ExportError(f"Object '{cam_obj.name}' is the scene camera but is not a camera")
    cam_eval = cam_obj.evaluated_get(depsgraph)
    cam = cam_eval.data
    kind = {'ORTHO': _bridge.CAMERA_ORTHOGRAPHIC, 'PANO': _bridge.CAMERA_PANORAMIC}.get(
        cam.type, _bridge.CAMERA_PERSPECTIVE)
    extra = {}
    if cam.type == 'PANO':
        pano = _panorama_settings(cam)
        if pano.panorama_type not in PANORAMAS:
            raise ExportError(f"Camera '{cam_obj.name}': the {pano.panorama_type} panorama is not "
                              "supported; use Equirectangular, a fisheye or Mirror Ball")
        extra.update(panorama=PANORAMAS[pano.panorama_type],
                     latitude_min=pano.latitude_min, latitude_max=pano.latitude_max,
                     longitude_min=pano.longitude_min, longitude_max=pano.longitude_max,
                     fisheye_fov=pano.fisheye_fov, fisheye_lens=pano.fisheye_lens)
    dof = cam.dof
    if dof.use_dof:
        fstop = max(dof.aperture_fstop, 1e-5)
        # Cycles' aperture: the lens in metres over twice the f-stop (1 / (2 f-stop) for an
        # orthographic camera); the focus object's distance along the view axis.
        radius = 1.0 / (2.0 * fstop) if cam.type == 'ORTHO' else cam.lens * 1e-3 / (2.0 * fstop)
        focus = dof.focus_distance
        if dof.focus_object is not None:
            m = np.array(cam_eval.matrix_world)
            axis = m[:3, 2] / np.linalg.norm(m[:3, 2])
            target = np.array(dof.focus_object.evaluated_get(depsgraph).matrix_world)[:3, 3]
            focus = abs(float(np.dot(axis, m[:3, 3] - target)))
        extra.update(aperture_radius=radius, focus_distance=max(focus, 1e-6),
                     aperture_blades=dof.aperture_blades, aperture_rotation=dof.aperture_rotation,
                     aperture_ratio=dof.aperture_ratio)
    shutter_open, shutter_close, curve = _shutter(scene, light_speed)
    if shutter_close > shutter_open:
        extra.update(shutter_open=shutter_open, shutter_close=shutter_close, shutter_curve=curve)
    fit = {'AUTO': _bridge.SENSOR_FIT_AUTO, 'HORIZONTAL': _bridge.SENSOR_FIT_HORIZONTAL,
           'VERTICAL': _bridge.SENSOR_FIT_VERTICAL}[cam.sensor_fit]
    return {
        **extra,
        "type": kind,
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
