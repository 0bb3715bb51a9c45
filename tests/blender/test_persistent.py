"""Persistent Data (Render > Performance): an animation whose frames differ only in observation
time keeps its export and the engine's structures from frame to frame; one with animated objects
exports anew (their world-lines are sampled for each frame's observation time); every frame
equals the frame rendered from scratch, bit for bit; a frame where anything else changed exports
anew."""
import contextlib
import io
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, material, read_image, tmpdir  # noqa: E402,E501

CUBE_V = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
CUBE_F = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def movers():
    """Three boxes at their own velocities, a lamp, a sky, a camera moving at 0.2c."""
    scene = clear_scene(64, 48)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 4, 2
    s.doppler = 'SPECTRAL'
    s.light_speed = 4.0
    scene.render.film_transparent = False
    world = bpy.data.worlds.new("Sky")
    scene.world = world
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.4, 0.5, 0.6, 1.0)
    boxes = []
    for i, (x, v) in enumerate(((-3.0, (0.6, 0, 0)), (0.0, (0, 0.5, 0.2)), (3.0, (-0.7, 0, 0)))):
        box = add_mesh_object(f"Box {i}", CUBE_V, CUBE_F, location=(x, 0, -8),
                              mats=(material(f"Paint {i}", (0.8, 0.3 + 0.2 * i, 0.2)),))
        box["velocity"] = v
        boxes.append(box)
    lamp = bpy.data.lights.new("Lamp", 'POINT')
    lamp.energy = 800.0
    lamp_obj = bpy.data.objects.new("Lamp", lamp)
    lamp_obj.location = (0, 4, -4)
    scene.collection.objects.link(lamp_obj)
    cam = add_camera(lens=30.0)
    cam["velocity"] = (0.2, 0.0, 0.0)
    scene.frame_start, scene.frame_end = 1, 4
    return scene, boxes


def animation(scene, persistent):
    """Renders the frame range as EXR files; (the frames as arrays, the lines the engine
    printed)."""
    d = tmpdir()
    scene.render.use_persistent_data = persistent
    scene.render.filepath = os.path.join(d, "frame_")
    log = io.StringIO()
    with contextlib.redirect_stdout(log):
        bpy.ops.render.render(animation=True)
    frames = [read_image(os.path.join(d, f"frame_{f:04d}.exr"))
              for f in range(scene.frame_start, scene.frame_end + 1)]
    return frames, log.getvalue()


def kept_frames(log, moved=False):
    """The frames the engine says it rendered from the scene kept (with objects moved)."""
    return [int(line.split("frame ")[1].split()[0]) for line in log.splitlines()
            if "persistent data: frame" in line and ("moved" in line) == moved]


def test_frames_kept_equal_frames_from_scratch():
    """The motion is in the velocities: frames 2-4 keep frame 1's scene, and each frame equals
    the one rendered with Persistent Data off (a fresh export and build every frame)."""
    scene, _ = movers()
    kept, log = animation(scene, True)
    fresh, log_fresh = animation(scene, False)
    print("kept:", kept_frames(log), "fresh:", kept_frames(log_fresh))
    assert kept_frames(log) == [2, 3, 4], log
    assert kept_frames(log_fresh) == [], log_fresh
    for f, (a, b) in enumerate(zip(kept, fresh), start=1):
        assert np.array_equal(a, b), (f, np.abs(a - b).max())
    # The frames do differ from each other (the observation time moves): the comparison can
    # fail.
    assert np.abs(kept[0] - kept[3]).mean() > 1e-3


def test_animated_objects_are_exported_anew():
    """A box whose location is keyframed and a box whose rotation is follow their world-lines,
    which are sampled for each frame's observation time: every frame exports the scene anew
    (nothing is kept), and the frames equal those rendered without Persistent Data, bit for
    bit."""
    scene, boxes = movers()
    for i in (0, 1):
        del boxes[i]["velocity"]  # (an animated transform gives the motion)
    for frame, z in ((1, -8.0), (4, -7.9)):
        boxes[1].location.z = z
        boxes[1].keyframe_insert("location", frame=frame)
    for frame, angle in ((1, 0.0), (4, 0.1)):  # (its corners at up to 0.35c)
        boxes[0].rotation_euler.z = angle
        boxes[0].keyframe_insert("rotation_euler", frame=frame)
    kept, log = animation(scene, True)
    fresh, _ = animation(scene, False)
    print("moved:", kept_frames(log, moved=True), "kept:", kept_frames(log))
    assert kept_frames(log, moved=True) == [] and kept_frames(log) == [], log
    assert log.count("world-lines: 2 animated objects") == 4, log
    for f, (a, b) in enumerate(zip(kept, fresh), start=1):
        assert np.array_equal(a, b), (f, np.abs(a - b).max())


def test_a_changed_frame_exports_anew():
    """A material whose colour is keyframed changes every frame: no frame keeps the previous
    one's scene, and the frames equal those rendered without Persistent Data."""
    scene, boxes = movers()
    paint = boxes[1].data.materials[0]
    color = harness.principled_input(paint.node_tree.nodes["Principled BSDF"], "Base Color")
    for frame, c in ((1, (0.8, 0.5, 0.2, 1.0)), (4, (0.2, 0.4, 0.9, 1.0))):
        color.default_value = c
        color.keyframe_insert("default_value", frame=frame)
    kept, log = animation(scene, True)
    fresh, _ = animation(scene, False)
    print("kept:", kept_frames(log), "moved:", kept_frames(log, moved=True))
    assert kept_frames(log) == [] and kept_frames(log, moved=True) == [], log
    for f, (a, b) in enumerate(zip(kept, fresh), start=1):
        assert np.array_equal(a, b), (f, np.abs(a - b).max())


harness.run(globals())
