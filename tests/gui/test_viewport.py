"""The viewport's Rendered shading and the live render window (F12), in a real Blender window:
the viewport in camera view shows what F12 renders of the same frame, follows edits and the
timeline, ends its thread with the viewport; F12 shows partial images while it renders and
stops on a real Esc. Screenshots go to the build tree's tests/gui-shots/."""
import gc
import os
import sys
import threading
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gui_harness as gui  # noqa: E402
from viewport_helpers import (against_f12, camera_frame, refined, rendered_view,  # noqa: E402
                              window_pixels)

from relativistic import viewport  # noqa: E402  (enabled by the launcher)


def setup(samples=8, integrator='ALBEDO', adaptive=False):
    """Blender's default scene with the engine, its cube moving at 0.6c along x; every pixel
    takes every sample unless `adaptive` (Noise Threshold) is asked for."""
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    s = scene.relativistic
    s.integrator = integrator
    s.samples = s.preview_samples = samples
    s.use_adaptive_sampling = s.use_preview_adaptive_sampling = adaptive
    scene.render.resolution_x, scene.render.resolution_y = 320, 240
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = 'Standard'
    bpy.data.objects["Cube"]["velocity"] = (0.6, 0.0, 0.0)
    # The cube is at its Blender pose one second before the first frame: about when the light
    # that reaches the camera (11 units away, light speed 10) at frame 1 left it.
    s.light_speed = 10.0
    s.reference_time = -1.0
    return scene


def test_viewport_in_camera_view_matches_f12():
    scene = setup()
    area = rendered_view(camera_view=True)
    yield from gui.wait_until(lambda: refined(8), timeout=60, what=lambda: "viewport samples")
    yield 0.3
    diff, cube = against_f12(area, scene, "viewport_in_camera_view_matches_f12")
    assert cube.sum() > 0.02 * cube.size, "the cube is not in the F12 render"
    assert diff.mean() < 0.03 and np.percentile(diff, 95) < 0.12, diff.mean()


def test_panorama_in_camera_view_matches_f12():
    """A panoramic scene camera in camera view: the panorama fills the camera's frame, as F12
    renders it."""
    scene = setup()
    scene.render.resolution_x, scene.render.resolution_y = 320, 160
    cam = scene.camera.data
    cam.type = 'PANO'
    pano = cam if hasattr(cam, "panorama_type") else cam.cycles
    pano.panorama_type = 'EQUIRECTANGULAR'
    area = rendered_view(camera_view=True)
    yield from gui.wait_until(lambda: refined(8), timeout=60, what=lambda: "viewport samples")
    yield 0.3
    diff, cube = against_f12(area, scene, "panorama_in_camera_view_matches_f12")
    assert cube.sum() > 200, "the cube is not in the F12 render"
    assert diff.mean() < 0.03 and np.percentile(diff, 95) < 0.12, diff.mean()


def test_viewport_follows_edits_and_the_timeline():
    scene = setup(samples=4)
    area = rendered_view(camera_view=True)
    yield from gui.wait_until(lambda: refined(4), timeout=60)
    yield 0.3
    box = camera_frame(area, scene)
    before = window_pixels(gui.screenshot("viewport_follows-before"), box)
    session = next(iter(viewport._sessions))
    version = session.version
    edited = time.perf_counter()
    bpy.data.objects["Cube"].location.x += 1.5
    yield from gui.wait_until(lambda: session.version > version and session.image() is not None,
                              timeout=10, interval=0.01)
    first = time.perf_counter() - edited
    yield from gui.wait_until(lambda: refined(4), timeout=60)
    yield 0.3
    moved = window_pixels(gui.screenshot("viewport_follows-moved"), box)
    # Another frame: at 0.6c the cube is elsewhere at the later observation time.
    scene.frame_set(6)
    yield 0.2
    yield from gui.wait_until(lambda: refined(4), timeout=60)
    yield 0.3
    later = window_pixels(gui.screenshot("viewport_follows-frame6"), box)

    def centre_x(img):
        bright = img.mean(axis=2) > img.mean() + 0.1
        cols = np.nonzero(bright.any(axis=0))[0]
        return (cols.min() + cols.max()) / 2.0 / img.shape[1]

    a, b, c = centre_x(before), centre_x(moved), centre_x(later)
    print(f"first image {first * 1000:.0f} ms after the edit; cube centre at {a:.3f}, moved "
          f"{b:.3f}, frame 6 {c:.3f} of the frame's width")
    assert b > a + 0.05, (a, b)
    # 5 frames at 24 fps, 0.6c and light speed 10 units/s: 1.25 units to the right.
    assert c > b + 0.05, (b, c)


def test_viewport_says_it_shows_animated_objects_at_rest():
    """The viewport shows an animated object at its pose of the frame, at rest (F12 follows
    its world-line): its stats line says so, and says nothing of the kind without one."""
    scene = setup(samples=2)
    cube = bpy.data.objects["Cube"]
    del cube["velocity"]
    rendered_view(camera_view=True)
    yield from gui.wait_until(lambda: refined(2), timeout=60)
    session = next(iter(viewport._sessions))
    assert session.note == "", session.note
    for frame, x in ((1, 0.0), (24, 3.0)):
        cube.location.x = x
        cube.keyframe_insert("location", frame=frame)
    scene.frame_set(12)
    yield from gui.wait_until(lambda: session.note != "", timeout=20,
                              what=lambda: session.note)
    print(f"viewport note: {session.note!r}")
    assert "1 animated object at rest here" in session.note, session.note


def test_viewport_renders_without_a_camera():
    """A scene without a camera renders in the viewport from the view (F12 needs a camera)."""
    setup(samples=2)
    del bpy.data.objects["Cube"]["velocity"]
    bpy.data.objects.remove(bpy.data.objects["Camera"])
    rendered_view()
    yield from gui.wait_until(lambda: refined(2), timeout=60,
                              what=lambda: [s.error for s in viewport._sessions])
    session = next(iter(viewport._sessions))
    assert session.error is None, session.error
    image = session.image()
    cube = image.rgba.reshape(-1, 4)[:, :3].mean(axis=1) > 0.2
    print(f"without a camera: {image.width}x{image.height}, the cube covers {int(cube.sum())} px")
    assert cube.sum() > 1000


def test_viewport_pixel_size():
    """Viewport Pixel Size 2x renders a quarter of the pixels, drawn over the whole view."""
    scene = setup(samples=2)
    scene.relativistic.preview_pixel_size = '2'
    area = rendered_view()
    yield from gui.wait_until(lambda: refined(2), timeout=60)
    region = gui.region_of(area)
    image = next(iter(viewport._sessions)).image()
    print(f"pixel size 2x: {image.width}x{image.height} rendered for a "
          f"{region.width}x{region.height} view")
    assert (image.width, image.height) == (region.width // 2, region.height // 2)
    yield 0.3
    shot = gui.screenshot()
    box = (region.x, region.y, region.x + region.width, region.y + region.height)
    drawn = window_pixels(shot, box)
    # The cube is drawn where it is in the view, at the view's full size.
    cube = drawn.mean(axis=2) > 0.5
    assert cube.sum() > 1000, int(cube.sum())


def test_viewport_keeps_refining_through_a_selection():
    """Selecting another object leaves the viewport's render going; excluding the collection
    the cube is in re-exports the scene, and the cube is gone."""
    setup(samples=4096, integrator='PATH')
    del bpy.data.objects["Cube"]["velocity"]
    rendered_view()
    yield from gui.wait_until(lambda: any(s.running() and s.version >= 2
                                          for s in viewport._sessions), timeout=30)
    session = next(iter(viewport._sessions))
    started = session.started
    gui.set_active(bpy.data.objects["Light"])
    yield 1.0
    assert session.started == started and session.running(), "a selection restarted the render"
    bpy.context.scene.relativistic.preview_samples = 2
    bpy.context.view_layer.layer_collection.children["Collection"].exclude = True
    yield from gui.wait_until(lambda: session.started != started and refined(2), timeout=30)
    image = session.image()
    lit = image.rgba.reshape(-1, 4)[:, :3].mean(axis=1) > 0.2
    print(f"after excluding the collection: {int(lit.sum())} bright pixels")
    assert lit.sum() == 0


def test_no_thread_outlives_the_viewport():
    setup(samples=4096, integrator='PATH')
    area = gui.find_area('VIEW_3D')
    gui.set_shading('RENDERED', area)
    yield from gui.wait_until(lambda: any(s.running() for s in viewport._sessions), timeout=20)
    yield 1.0
    assert any(t.name == "Relativistic viewport" for t in threading.enumerate())
    asked = time.perf_counter()
    gui.set_shading('SOLID', area)

    def ended():
        gc.collect()
        return not any(t.name == "Relativistic viewport" for t in threading.enumerate())

    yield from gui.wait_until(ended, timeout=5, interval=0.02)
    print(f"viewport thread ended {1000 * (time.perf_counter() - asked):.0f} ms after Solid "
          "shading was chosen")
    yield from gui.wait_until(lambda: not viewport._sessions, timeout=5)


def render_window():
    wins = bpy.context.window_manager.windows
    return wins[-1] if len(wins) > 1 else None


def window_shot(win, name):
    area = win.screen.areas[0]
    path = os.path.join(gui.shots_dir(), name + ".png")
    with gui.context(area, win=win):
        bpy.ops.screen.screenshot(filepath=path, check_existing=False)
    return gui.read_png(path)[..., :3]


def test_f12_shows_partial_images():
    # (long enough that a screenshot falls inside the render on a busy machine)
    scene = setup(samples=48, integrator='PATH')
    scene.render.resolution_percentage = 150
    area = gui.find_area('VIEW_3D')
    started = time.perf_counter()
    gui.press('F12', area=area)
    yield from gui.wait_until(lambda: bpy.app.is_job_running('RENDER'), timeout=10)
    yield from gui.wait_until(render_window, timeout=10)
    # The render window as it is while the render goes on: the last screenshot taken before
    # the render ended (a render without partial images would still show the window's empty
    # checkerboard then).
    partial = None
    shots = gui.shots_dir()
    while time.perf_counter() - started < 100:
        yield 1.0
        shot = window_shot(render_window(), "f12_shows_partial_images-running")
        if not bpy.app.is_job_running('RENDER'):
            break
        partial, seen = shot, time.perf_counter() - started
        os.replace(os.path.join(shots, "f12_shows_partial_images-running.png"),
                   os.path.join(shots, "f12_shows_partial_images-partial.png"))
    assert partial is not None, "the render ended before a screenshot of it"
    yield from gui.wait_until(lambda: not bpy.app.is_job_running('RENDER'), timeout=120)
    total = time.perf_counter() - started
    yield 0.5
    final = window_shot(render_window(), "f12_shows_partial_images-final")
    # The partial image is the final one with more noise: over 8 x 8 pixel blocks (the noise
    # of a few samples averaged out) strongly correlated; the window's empty (black) image, or
    # another image, would not be.
    def blocks(img):
        img = img[48:-32]  # the image, without the window's header and its stats line
        h, w = (img.shape[0] // 8) * 8, (img.shape[1] // 8) * 8
        grey = img[:h, :w].mean(axis=2)
        return grey.reshape(h // 8, 8, w // 8, 8).mean(axis=(1, 3)).ravel()

    a, b = blocks(partial), blocks(final)
    corr = float(np.corrcoef(a, b)[0, 1])
    print(f"partial image seen {seen:.1f} s into a {total:.1f} s render; its correlation with "
          f"the final image {corr:.3f}")
    assert corr > 0.8, corr


def f12_passes(scene, folder_name, names):
    """F12 in the window, the passes `names` written by a compositor File Output node into
    the shots folder's `folder_name`: {name: image} once the render has ended."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "blender"))
    import harness
    scene.view_layers[0].update_render_passes()
    tree = harness.compositor_tree(scene)
    rl = tree.nodes.new("CompositorNodeRLayers")
    folder = os.path.join(gui.shots_dir(), folder_name)
    out = harness.FileOutput(tree, folder)
    for name in names:
        out.add(rl.outputs[name], name.replace(" ", "_"))
    out.finish(rl.outputs["Image"])
    gui.press('F12', area=gui.find_area('VIEW_3D'))
    yield from gui.wait_until(lambda: bpy.app.is_job_running('RENDER'), timeout=10)
    yield from gui.wait_until(lambda: not bpy.app.is_job_running('RENDER'), timeout=120)
    yield 1.0
    return {name: harness.read_image(out.path(folder, name.replace(" ", "_"),
                                              scene.frame_current)) for name in names}


def test_f12_writes_the_denoising_data():
    """F12 in the window with View Layer > Passes > Denoising Data: the live render's rounds
    fold the Denoising Albedo and Normal into means, and the compositor receives them (written
    here by a File Output node): on the cube its grey and unit-length normals, all of it
    finite."""
    scene = setup(samples=24, integrator='PATH')
    scene.view_layers[0].relativistic.denoising_store_passes = True
    images = yield from f12_passes(scene, "denoising-data",
                                   ("Denoising Albedo", "Denoising Normal"))
    albedo, normal = images["Denoising Albedo"], images["Denoising Normal"]
    length = np.linalg.norm(normal[..., :3], axis=2)
    on_cube = length > 0.5
    grey = albedo[on_cube][:, :3]
    print(f"denoising data from F12: {int(on_cube.sum())} pixels on the cube, their albedo "
          f"{grey.mean(axis=0)}, normal length {length[on_cube].mean():.4f}; elsewhere "
          f"{albedo[~on_cube][:, :3].mean(axis=0)}")
    # The default cube's Principled grey (0.8) seen head-on: 0.8 plus its dielectric coat's
    # few percent; its flat faces' normals have unit length (edges average two of them).
    assert on_cube.sum() > 500, on_cube.sum()
    assert np.all(np.abs(grey.mean(axis=0) - 0.8) < 0.1), grey.mean(axis=0)
    assert abs(float(np.median(length[on_cube])) - 1.0) < 1e-3
    assert np.all(np.isfinite(albedo)) and np.all(np.isfinite(normal))


def test_f12_with_noise_threshold():
    """F12 in the window with Noise Threshold on: the live render's rounds continue the
    engine's adaptive state, and the Sample Count pass (written here by a File Output node)
    says where the samples went: the World's flat grey stops at the first check (16 samples,
    with Min Samples 4), the lit cube takes more, and no pixel more than the samples set."""
    scene = setup(samples=160, integrator='PATH', adaptive=True)
    scene.relativistic.adaptive_min_samples = 4
    scene.view_layers[0].relativistic.pass_sample_count = True
    images = yield from f12_passes(scene, "sample-count", ("Sample Count",))
    counts = images["Sample Count"][..., 0]
    values, number = np.unique(counts, return_counts=True)
    print(f"sample counts from F12: {dict(zip(values.tolist(), number.tolist()))}")
    assert counts.min() == 16 and counts.max() <= 160, (counts.min(), counts.max())
    assert np.all(np.mod(counts[counts < 160], 16) == 0)
    assert (counts == 16).mean() > 0.3 and (counts > 16).mean() > 0.02


def test_escape_stops_f12():
    setup(samples=100000, integrator='PATH')
    area = gui.find_area('VIEW_3D')
    gui.press('F12', area=area)
    yield from gui.wait_until(lambda: bpy.app.is_job_running('RENDER'), timeout=10)
    yield from gui.wait_until(render_window, timeout=10)
    yield 2.0
    win = render_window()
    gui.xdotool("mousemove", win.x + win.width // 2, gui._screen_height() - win.y - win.height // 2)
    yield 0.2
    # How long this Blender takes to handle a key press at all while it renders (window
    # redraws under software OpenGL, both cores rendering): a Shift press over the render
    # window, timed to the next timer tick, median of three.
    waits = []
    for _ in range(3):
        pressed = time.perf_counter()
        gui.xdotool("key", "shift")
        yield 0.0
        waits.append(time.perf_counter() - pressed)
        yield 0.3
    baseline = sorted(waits)[1]
    assert bpy.app.is_job_running('RENDER')
    pressed = time.perf_counter()
    gui.xdotool("key", "Escape")
    yield from gui.wait_until(lambda: not bpy.app.is_job_running('RENDER'), timeout=10,
                              interval=0.01)
    stopped = time.perf_counter() - pressed
    print(f"Esc: the render stopped {stopped * 1000:.0f} ms after the key press; this Blender "
          f"takes {baseline * 1000:.0f} ms to handle a key press at all while it renders")
    # Within half a second of Blender handling the key.
    assert stopped < 0.5 + baseline, (stopped, baseline)


gui.run(globals())
