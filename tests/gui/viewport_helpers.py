"""What the viewport tests share: a clean 3D view, a session's progress, the camera's frame in
the window and the pixels inside it, F12's image, resampling."""
import os

import bpy
import numpy as np
from bpy_extras import view3d_utils

import gui_harness as gui
from relativistic import viewport


def clean_view(area):
    """The 3D view without overlays, gizmos or side regions: only the engine's image."""
    space = area.spaces.active
    space.overlay.show_overlays = False
    space.show_gizmo = False
    space.show_region_toolbar = False
    space.show_region_ui = False
    return space


def rendered_view(camera_view=False):
    """The 3D view, cleaned (clean_view), in camera view when asked, switched to Rendered
    shading; returns its area."""
    area = gui.find_area('VIEW_3D')
    space = clean_view(area)
    if camera_view:
        space.region_3d.view_perspective = 'CAMERA'
    gui.set_shading('RENDERED', area)
    return area


def against_f12(area, scene, name):
    """The viewport's camera frame (a full-window screenshot) and F12's render of the same
    frame resampled to it, without their 3-pixel edges (the frame's outline): the per-pixel
    mean absolute difference of RGB, and where F12 shows the bright cube."""
    inside = window_pixels(gui.screenshot(), camera_frame(area, scene))
    ref = resample(f12(scene, name + "-f12"), *inside.shape[:2])
    m = 3
    diff = np.abs(inside[m:-m, m:-m] - ref[m:-m, m:-m]).mean(axis=2)
    cube = ref[m:-m, m:-m].mean(axis=2) > ref.mean() + 0.1
    print(f"{name}: frame {inside.shape[1]}x{inside.shape[0]} px, mean difference "
          f"{diff.mean():.4f}, 95th percentile {np.percentile(diff, 95):.4f}, cube covers "
          f"{int(cube.sum())} px")
    return diff, cube


def refined(samples):
    """Whether a viewport session has finished refining to `samples`."""
    for s in list(viewport._sessions):
        image = s.image()
        if image is not None and not image.coarse and image.samples >= samples and \
                not s.running():
            return True
    return False


def camera_frame(area, scene):
    """The scene camera's frame in the 3D view, in window pixels: (x0, y0, x1, y1)."""
    region = gui.region_of(area)
    rv3d = area.spaces.active.region_3d
    cam = scene.camera
    corners = [cam.matrix_world @ v for v in cam.data.view_frame(scene=scene)]
    pts = [view3d_utils.location_3d_to_region_2d(region, rv3d, c) for c in corners]
    xs, ys = [p.x + region.x for p in pts], [p.y + region.y for p in pts]
    return min(xs), min(ys), max(xs), max(ys)


def window_pixels(path, box):
    """The pixels of a full-window screenshot inside box (window coordinates, y up), row 0 on
    top."""
    img = gui.read_png(path)
    h = img.shape[0]
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    return img[h - y1:h - y0, x0:x1, :3]


def f12(scene, name):
    """Renders the frame with F12's operator and saves the result as the display shows it."""
    bpy.ops.render.render()
    path = os.path.join(gui.shots_dir(), name + ".png")
    scene.render.image_settings.file_format = 'PNG'
    bpy.data.images["Render Result"].save_render(path, scene=scene)
    return gui.read_png(path)[..., :3]


def resample(img, height, width):
    """Nearest-neighbour resampling of an image to height x width."""
    rows = ((np.arange(height) + 0.5) * img.shape[0] / height).astype(int)
    cols = ((np.arange(width) + 0.5) * img.shape[1] / width).astype(int)
    return img[rows][:, cols]
