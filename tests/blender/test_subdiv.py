"""Subdivision surfaces: the engine refines the control cage with OpenSubdiv and must reproduce
Blender's own Subdivision Surface modifier. Run inside headless Blender (see harness)."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, clear_scene, material, read_image, render_to, tmpdir  # noqa: E402

from relativistic import export  # noqa: E402


def nearest_distances(a, b, cell=1e-2):
    """For every point of a, the distance to the nearest point of b (a hash grid of cubes of
    side `cell`, searched over the 27 cells around each point; points farther than `cell` count
    as `cell`)."""
    grid = {}
    for j, key in enumerate(map(tuple, np.floor(b / cell).astype(np.int64).tolist())):
        grid.setdefault(key, []).append(j)
    out = np.full(len(a), cell)
    keys = np.floor(a / cell).astype(np.int64).tolist()
    for i, (x, y, z) in enumerate(keys):
        cand = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                for j in grid.get((x + dx, y + dy, z + dz), ())]
        if cand:
            out[i] = min(out[i], np.linalg.norm(b[cand] - a[i], axis=1).min())
    return out


def refined_vs_blender(obj, level):
    """Exports obj (its last modifier a Subdivision Surface at `level`) and returns Blender's
    evaluated vertices and the engine's refined ones, both in object coordinates."""
    mod = obj.modifiers[-1]
    mod.levels = mod.render_levels = level
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph).data
    ref = np.empty(len(evaluated.vertices) * 3, np.float32)
    evaluated.vertices.foreach_get("co", ref)
    ex = export.Export(depsgraph)
    assert ex.subdivided == 1, "the cage path was not taken"
    ours = np.frombuffer(ex.bridge.mesh_vertices(ex.mesh_indices[obj.name]), np.float32)
    return ref.reshape(-1, 3).astype(np.float64), ours.reshape(-1, 3).astype(np.float64)


def check_levels(make, name):
    for level in (1, 2, 3):
        clear_scene()
        obj = make()
        add_camera()
        ref, ours = refined_vs_blender(obj, level)
        assert len(ref) == len(ours), (name, level, len(ref), len(ours))
        worst = max(nearest_distances(ref, ours).max(), nearest_distances(ours, ref).max())
        print(f"{name} level {level}: {len(ours)} vertices, largest distance {worst:.2e}")
        assert worst < 1e-5, (name, level, worst)


def creased_cube():
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    obj = bpy.context.object
    creases = [1.0, 0.5, 0.2, 0.0, 0.8, 0.0, 0.35, 1.0, 0.0, 0.6, 0.0, 0.1]
    harness.set_edge_creases(obj.data, creases)
    obj.modifiers.new("Subdivision", 'SUBSURF')
    return obj


def suzanne():
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.object
    obj.modifiers.new("Subdivision", 'SUBSURF')
    return obj


def test_creased_cube_matches_blender():
    check_levels(creased_cube, "creased cube")


def test_suzanne_matches_blender():
    check_levels(suzanne, "Suzanne")


def test_settings_change_the_surface_like_blender():
    """Boundary smoothing, creases switched off, and the limit surface off each change the shape
    as they change Blender's."""
    variants = [("boundary_smooth", 'PRESERVE_CORNERS'), ("use_creases", False),
                ("use_limit_surface", False)]
    for attr, value in variants:
        clear_scene()
        bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=3, size=2.0)
        obj = bpy.context.object  # an open surface: boundaries and corners matter
        harness.set_edge_creases(obj.data, [0.7 if i % 3 == 0 else 0.0
                                            for i in range(len(obj.data.edges))])
        mod = obj.modifiers.new("Subdivision", 'SUBSURF')
        setattr(mod, attr, value)
        add_camera()
        ref, ours = refined_vs_blender(obj, 2)
        worst = max(nearest_distances(ref, ours).max(), nearest_distances(ours, ref).max())
        print(f"{attr} = {value}: largest distance {worst:.2e}")
        assert worst < 1e-5, (attr, value, worst)


def test_subdivided_silhouette_matches_cycles():
    """A subdivided, creased and moved cube at rest renders with the silhouette Cycles renders
    from the same .blend."""
    scene = clear_scene(80, 60)
    scene.relativistic.samples = 256
    obj = creased_cube()
    obj.modifiers[-1].render_levels = 3
    obj.location = (0.3, -0.2, -6.0)
    obj.rotation_euler = (0.6, 0.4, 0.2)
    obj.data.materials.append(material("White", (1, 1, 1)))
    add_camera(lens=35.0)
    d = tmpdir()
    ours = render_to(os.path.join(d, "ours.exr"))
    scene.render.engine = 'CYCLES'
    scene.cycles.samples = 256
    scene.cycles.use_denoising = False
    theirs = render_to(os.path.join(d, "cycles.exr"))
    diff = np.abs(ours[..., 3] - theirs[..., 3])
    print(f"subdivided silhouette vs Cycles: max {diff.max():.4f}, mean {diff.mean():.2e}")
    assert (theirs[..., 3] > 0.5).sum() > 300
    assert diff.mean() < 2e-3 and diff.max() < 0.1, (diff.mean(), diff.max())
    # Without subdivision the silhouette is measurably different: the test can fail.
    scene.render.engine = 'RELATIVISTIC'
    obj.modifiers[-1].show_render = False
    cage = render_to(os.path.join(d, "cage.exr"))
    assert np.abs(cage[..., 3] - theirs[..., 3]).mean() > 5 * diff.mean()


def test_moving_subdivided_object():
    """A subdivided object moves like any mesh: at 0.8c it renders where its unsubdivided twin
    (the same surface shipped as Blender's evaluated mesh) renders."""
    scene = clear_scene(64, 48)
    scene.render.filter_size = 0.0
    scene.relativistic.samples = 1
    obj = suzanne()
    obj.modifiers[-1].render_levels = obj.modifiers[-1].levels = 2
    obj.location = (0.0, 0.0, -5.0)
    obj["velocity"] = (0.8, 0.0, 0.0)
    add_camera(lens=30.0)
    scene.relativistic.reference_time = -0.45
    d = tmpdir()
    cage_path = render_to(os.path.join(d, "cage.exr"))
    # A second modifier disables the cage path: Blender's evaluated mesh is shipped instead.
    obj.modifiers.new("Noop", 'WEIGHTED_NORMAL')
    evaluated = render_to(os.path.join(d, "evaluated.exr"))
    covered = (evaluated[..., 3] > 0.5).sum()
    differ = (cage_path[..., 3] != evaluated[..., 3]).sum()
    print(f"moving subdivided object: {covered} covered, {differ} pixels differ")
    assert covered > 200 and differ <= covered // 100, (covered, differ)


def test_modifier_suspended_only_during_render():
    """During a render Blender skips the modifier (the engine refines the cage), and afterwards
    the user's modifier is exactly as it was."""
    scene = clear_scene(16, 16)
    obj = suzanne()
    obj.modifiers[-1].render_levels = 2
    add_camera()
    seen = []

    def during(scene, *args):
        seen.append(obj.modifiers[-1].show_render)
    bpy.app.handlers.render_pre.append(during)
    try:
        render_to(os.path.join(tmpdir(), "suspended.exr"))
    finally:
        bpy.app.handlers.render_pre.remove(during)
    assert seen == [False], seen
    assert obj.modifiers[-1].show_render is True
    assert not export._suspended
    # Objects the engine cannot refine itself keep their modifiers on.
    obj.modifiers.new("Noop", 'WEIGHTED_NORMAL')
    seen.clear()
    bpy.app.handlers.render_pre.append(during)
    try:
        render_to(os.path.join(tmpdir(), "kept.exr"))
    finally:
        bpy.app.handlers.render_pre.remove(during)
    assert seen == [True], seen


harness.run(globals())
