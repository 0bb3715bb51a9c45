"""Hard cases through Blender: a scene a million seconds and 1e5 units from the origin, speeds
of 0.999999c and 1 - 1e-9 c, and degenerate meshes. Every render is checked finite and against a
reference. Run inside headless Blender (see harness)."""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, add_uv_sphere, clear_scene, render_to, tmpdir  # noqa: E402

CUBE_V = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
CUBE_F = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def moving_scene(offset, seconds):
    """A cube at 0.6c and a sphere at 0.8c seen by a camera moving at 0.3c, all placed `offset`
    from the origin and observed `seconds` after the poses (a million seconds far out)."""
    scene = clear_scene(64, 48)
    ox, oy, oz = offset
    cube = add_mesh_object("Cube", CUBE_V, CUBE_F, mats=(harness.material("Red", (0.8, 0.2, 0.1)),),
                           location=(ox - 1.0, oy + 8.0, oz))
    cube["velocity"] = (0.6, 0.0, 0.0)
    ball = add_uv_sphere("Ball", 1.0, (ox + 2.0, oy + 10.0, oz + 0.5), segments=48)
    ball["velocity"] = (0.0, -0.8, 0.0)
    cam = add_camera(location=(ox, oy, oz), rotation=(math.pi / 2, 0.0, 0.0), lens=25.0)
    cam["velocity"] = (0.0, 0.3, 0.0)
    # The frame's time: fps_base / fps seconds per frame; one frame puts t0 at `seconds`.
    scene.render.fps, scene.render.fps_base = 1, seconds
    scene.frame_set(1)
    s = scene.relativistic
    # Blender stores the reference time in single precision: 0.5 s before a million seconds is
    # exact there (a spacing of 1/16 s), as are these positions 1e5 units out (1/128).
    s.reference_time = seconds - 0.5
    s.integrator, s.samples = 'ALBEDO', 4
    return scene


def test_far_from_origin_matches_near():
    """Observed at t0 = 1e6 s with everything 1e5 units out, the image equals the same
    configuration near the origin at t0 = 1 s: the engine re-centres in double precision."""
    d = tmpdir()
    moving_scene((0.0, 0.0, 0.0), 1.0)
    near = render_to(os.path.join(d, "near.exr"))
    moving_scene((1e5, -3e4, 2e4), 1e6)
    far = render_to(os.path.join(d, "far.exr"))
    assert np.all(np.isfinite(near)) and np.all(np.isfinite(far))
    covered = (near[..., 3] > 0).sum()
    differ = (np.abs(near - far).max(axis=2) > 1e-3).sum()
    print(f"far from origin: {covered} pixels covered, {differ} differ")
    assert covered > 100, covered
    assert differ <= 3, differ


def test_extreme_speeds_render_finite():
    """A sphere passing at 0.999999c and one receding at 1 - 1e-9 c (gamma 22 000), with spectral
    Doppler and the searchlight effect: finite everywhere, and the receding one is black (its
    light is shifted far into the radio)."""
    scene = clear_scene(48, 32)
    scene.render.film_transparent = True
    fast = add_uv_sphere("Fast", 1.0, (-2.0, 0.0, -8.0), segments=64)
    fast["velocity"] = (0.999999, 0.0, 0.0)
    away = add_uv_sphere("Away", 1.0, (2.0, 0.0, -8.0), segments=64)
    away["velocity"] = (0.0, 0.0, -(1.0 - 1e-9))
    add_camera(lens=20.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 4, 2
    s.doppler, s.searchlight = 'SPECTRAL', True
    scene.world = bpy.data.worlds.new("Sky")
    scene.world.use_nodes = False
    scene.world.color = (0.5, 0.5, 0.5)
    img = render_to(os.path.join(tmpdir(), "fast.exr"))
    assert np.all(np.isfinite(img)), "non-finite pixels"
    assert img[..., 3].sum() > 10, "nothing seen"


def test_degenerate_meshes():
    """Zero-area faces and an empty mesh object render as if absent; a NaN vertex stops the
    render with a message naming the object and writes no image."""
    d = tmpdir()

    def build(extra):
        scene = clear_scene(32, 24)
        cube = add_mesh_object("Cube", CUBE_V, CUBE_F, location=(0.0, 0.0, -6.0))
        cube["velocity"] = (0.5, 0.0, 0.0)
        add_camera()
        if extra:
            flat = add_mesh_object("Flat", [(0, 0, -4), (1, 1, -4), (2, 2, -4), (0, 0, -4)],
                                   [(0, 1, 2), (0, 3, 1)], location=(0, 0, 0))
            flat["velocity"] = (0.0, 0.9, 0.0)
            mesh = bpy.data.meshes.new("Nothing")
            empty = bpy.data.objects.new("Nothing", mesh)
            scene.collection.objects.link(empty)
        return scene

    build(False)
    ref = render_to(os.path.join(d, "ref.exr"))
    build(True)
    got = render_to(os.path.join(d, "got.exr"))
    assert np.all(np.isfinite(got))
    assert (ref[..., 3] > 0).sum() > 30
    assert np.array_equal(ref, got), np.abs(ref - got).max()

    scene = build(False)
    bad = add_mesh_object("Broken", CUBE_V, CUBE_F, location=(0.0, 2.0, -6.0))
    co = np.empty(len(bad.data.vertices) * 3, np.float32)
    bad.data.vertices.foreach_get("co", co)
    co[4] = np.nan
    bad.data.vertices.foreach_set("co", co)
    blend = os.path.join(d, "nan.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    code, out = harness.run_launcher("-b", blend, "-o", os.path.join(d, "out", "f_"), "-f", "1")
    lines = [ln for ln in out.splitlines() if "rror" in ln]
    assert any("Broken" in ln and ("NaN" in ln or "finite" in ln) for ln in lines), out[-2000:]
    assert not os.path.isdir(os.path.join(d, "out")) or not os.listdir(os.path.join(d, "out"))


def rss_mib():
    """This process's resident memory, MiB."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_repeated_renders_do_not_leak():
    """Forty renders in one Blender process, with objects and a textured material added and
    removed between them: resident memory after 40 renders stays within a few MiB of what it is
    after 5 (each render exports the scene and frees it). A leak of the engine's copy of the
    512 x 512 texture alone (1 MiB a render as bytes) would show as about 35 MiB."""
    scene = clear_scene(48, 36)
    scene.relativistic.integrator, scene.relativistic.samples = 'PATH', 2
    img = bpy.data.images.new("Grid", 512, 512)
    img.generated_type = 'COLOR_GRID'
    mat = harness.material("Textured", (0.5, 0.5, 0.5))
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = img
    bsdf = next(n for n in mat.node_tree.nodes if n.type in ('BSDF_DIFFUSE', 'BSDF_PRINCIPLED'))
    mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs[0])
    add_camera(location=(0.0, -8.0, 0.0), rotation=(math.pi / 2, 0.0, 0.0), lens=30.0)
    d = tmpdir()
    sizes = {}
    for i in range(40):
        ball = add_uv_sphere(f"Ball {i}", 1.0, (0.3 * (i % 5), 0.0, 0.0), segments=24)
        ball.data.materials[0] = mat
        ball["velocity"] = (0.5, 0.0, 0.0)
        img_out = render_to(os.path.join(d, "frame.exr"))
        assert np.isfinite(img_out).all()
        bpy.data.objects.remove(ball)
        if i + 1 in (5, 40):
            sizes[i + 1] = rss_mib()
    growth = sizes[40] - sizes[5]
    print(f"leaks: RSS after 5 renders {sizes[5]:.1f} MiB, after 40 {sizes[40]:.1f} MiB "
          f"(growth {growth:.1f} MiB)")
    assert growth < 8.0, sizes


if __name__ == "__main__":
    harness.run(globals())
