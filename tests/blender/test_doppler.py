"""Doppler colour through Blender: the Blackbody node at rest against Cycles, a moving blackbody
against Planck's law, and the Doppler settings reaching the engine. Run inside headless Blender
(see harness)."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, render_to, tmpdir  # noqa: E402

# Rec.709 (D65) from XYZ, from the primaries' chromaticities.
_PRIM = np.array([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]])
_WHITE = np.array([0.3127, 0.3290])


def _rgb_to_xyz():
    cols = np.array([[x / y, 1.0, (1 - x - y) / y] for x, y in _PRIM]).T
    w = np.array([_WHITE[0] / _WHITE[1], 1.0, (1 - _WHITE.sum()) / _WHITE[1]])
    return cols * np.linalg.solve(cols, w)


def _cmf(lam):
    """CIE 1931 colour matching, the multi-lobe Gaussian fit of Wyman, Sloan and Shirley."""
    def g(mu, s1, s2):
        s = np.where(lam < mu, s1, s2)
        return np.exp(-0.5 * ((lam - mu) / s) ** 2)
    return np.stack([1.056 * g(599.8, 37.9, 31.0) + 0.362 * g(442.0, 16.0, 26.7)
                     - 0.065 * g(501.1, 20.4, 26.2),
                     0.821 * g(568.8, 46.9, 40.5) + 0.286 * g(530.9, 16.3, 31.1),
                     1.217 * g(437.0, 11.8, 36.0) + 0.681 * g(459.0, 26.0, 13.8)])


def planck_xyz(kelvin):
    lam = np.arange(360.0, 830.0, 0.25)
    m = lam * 1e-9
    b = 1.0 / (m ** 5 * np.expm1(6.62607015e-34 * 299792458.0 / (m * 1.380649e-23 * kelvin)))
    return _cmf(lam) @ b


def black_world(scene):
    scene.world = bpy.data.worlds.new("Black")
    scene.world.use_nodes = False
    scene.world.color = (0.0, 0.0, 0.0)


def blackbody_material(name, kelvin, strength=1.0):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out = nodes.new("ShaderNodeOutputMaterial")
    em = nodes.new("ShaderNodeEmission")
    bb = nodes.new("ShaderNodeBlackbody")
    bb.inputs["Temperature"].default_value = kelvin
    em.inputs["Strength"].default_value = strength
    mat.node_tree.links.new(bb.outputs[0], em.inputs["Color"])
    mat.node_tree.links.new(em.outputs[0], out.inputs["Surface"])
    return mat


def panel(name, x, mat, size=1.0, z=-5.0):
    s = size
    return add_mesh_object(name, [(x - s, -s, z), (x + s, -s, z), (x + s, s, z), (x - s, s, z)],
                           [(0, 1, 2, 3)], mats=(mat,))


def three_blackbodies():
    """Panels at 2500 K, 4000 K and 8000 K side by side, seen by an orthographic camera."""
    scene = clear_scene(48, 16)
    scene.render.film_transparent = False
    black_world(scene)
    temps = (2500.0, 4000.0, 8000.0)
    for i, t in enumerate(temps):
        panel(f"Glow {int(t)}", 2.0 * (i - 1), blackbody_material(f"Blackbody {int(t)}", t))
    add_camera(ortho_scale=6.0)
    return scene, temps


def panel_means(img, count=3):
    """Mean colour of the middle of each of `count` panels across the image."""
    h, w = img.shape[:2]
    cell = w // count
    return [img[h // 4:3 * h // 4, i * cell + cell // 4:(i + 1) * cell - cell // 4, :3]
            .reshape(-1, 3).mean(axis=0) for i in range(count)]


def test_blackbody_matches_cycles_at_rest():
    """The Blackbody node's colour (luminance 1, as Blender normalises it) in RGB and in spectral
    transport, against Cycles on the same .blend."""
    scene, temps = three_blackbodies()
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 16, 0
    d = tmpdir()
    s.doppler = 'OFF'
    rgb = panel_means(render_to(os.path.join(d, "rgb.exr")))
    s.doppler, s.wavelengths, s.samples = 'SPECTRAL', 8, 64
    spectral = panel_means(render_to(os.path.join(d, "spectral.exr")))
    scene.render.engine = 'CYCLES'
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    cycles = panel_means(render_to(os.path.join(d, "cycles.exr")))
    for t, a, b, c in zip(temps, rgb, spectral, cycles):
        print(f"{t:.0f} K: RGB {a}, spectral {b}, Cycles {c}")
        # Cycles fits the tabulated observer; the engine integrates Planck's law with an
        # analytic fit of it: channels agree to a few percent of the luminance.
        assert np.all(np.abs(a - c) <= 0.03 * np.max(c)), (t, a, c)
        assert np.all(np.abs(b - a) <= 0.01 * np.max(a)), (t, b, a)
        assert abs(0.2126 * a[0] + 0.7152 * a[1] + 0.0722 * a[2] - 1.0) < 0.01, a


def test_moving_blackbody_is_a_hotter_blackbody():
    """A 4000 K panel approaching the camera with Doppler factor 1.5 renders as a 6000 K
    blackbody, brightened by the ratio of the shifted spectrum's luminance (searchlight on),
    through the .blend's `velocity` property and the scene's Doppler settings."""
    scene = clear_scene(16, 16)
    scene.render.film_transparent = False
    black_world(scene)
    obj = panel("Beacon", 0.0, blackbody_material("Beacon Glow", 4000.0), size=20.0)
    beta = 1.25 / 3.25
    obj["velocity"] = (0.0, 0.0, beta)
    add_camera(ortho_scale=4.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 64, 0
    s.doppler, s.wavelengths, s.searchlight = 'SPECTRAL', 8, True
    d = tmpdir()
    blend = os.path.join(d, "beacon.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    code, out = harness.run_launcher("-b", blend, "-o", os.path.join(d, "f_"), "-F", "OPEN_EXR",
                                     "-f", "1")
    assert code == 0, out
    # The render log says what the scene called for.
    assert "simulated: light delay, aberration, Terrell rotation; spectral Doppler, " \
        "searchlight" in out, out
    img = harness.read_image(os.path.join(d, "f_0001.exr"))[..., :3].reshape(-1, 3).mean(axis=0)
    xyz = _rgb_to_xyz() @ img
    expect, rest = planck_xyz(6000.0), planck_xyz(4000.0)
    got_xy, want_xy = xyz[:2] / xyz.sum(), expect[:2] / expect.sum()
    print(f"moving blackbody: xy {got_xy} expect {want_xy}; Y {xyz[1]:.4f} expect "
          f"{expect[1] / rest[1]:.4f}")
    assert np.all(np.abs(got_xy - want_xy) < 0.003), (got_xy, want_xy)
    assert abs(xyz[1] / (expect[1] / rest[1]) - 1.0) < 0.02, xyz


def test_static_scene_log_says_nothing_moves():
    """With nothing moving, the log says spectral Doppler was not needed and why."""
    scene = clear_scene(16, 16)
    panel("Still", 0.0, blackbody_material("Still Glow", 3000.0), size=20.0)
    add_camera(ortho_scale=4.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 1, 0
    s.doppler, s.searchlight = 'SPECTRAL', True
    d = tmpdir()
    blend = os.path.join(d, "still.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    code, out = harness.run_launcher("-b", blend, "-o", os.path.join(d, "f_"), "-f", "1")
    assert code == 0, out
    assert "simulated: light delay only (nothing moves: no boosts); no Doppler shift (nothing " \
        "moves relative to anything else): RGB transport" in out, out


def test_hue_shift_strength_zero_is_no_shift():
    """The RGB Hue mode with strength 0 renders exactly what Doppler off renders; with strength 1
    the approaching half of a passing box turns bluer than its receding half."""
    scene = clear_scene(48, 16)
    scene.render.film_transparent = True
    mat = harness.material("Hull", (0.6, 0.6, 0.6))
    verts = [(x, y, z) for x in (-8, 8) for y in (-1, 1) for z in (-7, -5)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    ship = add_mesh_object("Ship", verts, faces, mats=(mat,))
    ship["velocity"] = (0.5, 0.0, 0.0)
    add_camera(lens=18.0)
    s = scene.relativistic
    s.integrator, s.samples = 'ALBEDO', 4
    d = tmpdir()
    s.doppler = 'OFF'
    off = render_to(os.path.join(d, "off.exr"))
    s.doppler, s.doppler_strength = 'RGB_HUE', 0.0
    zero = render_to(os.path.join(d, "zero.exr"))
    s.doppler_strength = 1.0
    full = render_to(os.path.join(d, "full.exr"))
    assert np.array_equal(off, zero)
    covered = full[..., 3] > 0.99
    left = full[:, :16][covered[:, :16]][:, :3].mean(axis=0)
    right = full[:, 32:][covered[:, 32:]][:, :3].mean(axis=0)
    print(f"hue shift: left {left}, right {right}")
    assert left[2] > 1.3 * left[0] and right[0] > 1.3 * right[2], (left, right)


if __name__ == "__main__":
    harness.run(globals())
