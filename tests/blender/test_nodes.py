"""Shader node graphs against Cycles at rest: the same graph feeds our Diffuse BSDF, rendered by
the Albedo integrator (the surface colour, no lighting), and Cycles' Emission shader of strength 1
seen directly (that colour exactly). Both are noise-free apart from the pixel filter's
antialiasing (100 samples leave about 0.001 of it on average, and 0.02 at pattern edges), which
a wrong pattern, blend or interpolation exceeds many times over. Run inside headless
Blender (see harness)."""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, add_uv_sphere, clear_scene, render_to, tmpdir  # noqa: E402,E501


class Graph:
    """A material whose Diffuse BSDF colour a node graph drives."""

    def __init__(self, name):
        self.mat = bpy.data.materials.new(name)
        self.mat.use_nodes = True
        self.tree = self.mat.node_tree
        for n in list(self.tree.nodes):
            self.tree.nodes.remove(n)
        self.out = self.tree.nodes.new("ShaderNodeOutputMaterial")
        self.bsdf = self.tree.nodes.new("ShaderNodeBsdfDiffuse")
        self.link(self.bsdf.outputs[0], self.out.inputs["Surface"])

    def node(self, kind, **props):
        n = self.tree.nodes.new(kind)
        for k, v in props.items():
            setattr(n, k, v)
        return n

    def link(self, a, b):
        self.tree.links.new(a, b)

    def color(self, socket):
        self.link(socket, self.bsdf.inputs["Color"])

    def swap_to_emission(self):
        """For Cycles: the colour's source into an Emission shader of strength 1."""
        src = self.bsdf.inputs["Color"].links[0].from_socket
        em = self.tree.nodes.new("ShaderNodeEmission")
        em.inputs["Strength"].default_value = 1.0
        self.link(src, em.inputs["Color"])
        self.link(em.outputs[0], self.out.inputs["Surface"])


PLANE = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]


def plane(name, mat, location=(0, 0, 0), size=1.0, uv=((0, 0), (1, 0), (1, 1), (0, 1))):
    obj = add_mesh_object(name, [(x * size, y * size, z) for x, y, z in PLANE],
                          [(0, 1, 2, 3)], mats=(mat,), location=location)
    layer = obj.data.uv_layers.new(name="UVMap")
    layer.data.foreach_set("uv", [c for p in uv for c in p])
    return obj


def ours_and_cycles(graphs, samples):
    """The scene rendered by our Albedo integrator and by Cycles (the graphs feeding Emission):
    RGB of both."""
    scene = bpy.context.scene
    scene.relativistic.integrator, scene.relativistic.samples = 'ALBEDO', samples
    d = tmpdir()
    ours = render_to(os.path.join(d, "ours.exr"))[..., :3]
    for g in graphs:
        g.swap_to_emission()
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.samples = samples
    c.use_denoising = c.use_adaptive_sampling = False
    c.max_bounces = 0
    return ours, render_to(os.path.join(d, "cycles.exr"))[..., :3]


def compare(label, graphs, mean_tol=0.0025, p99_tol=0.03, samples=100, covered=0.5):
    samples = int(os.environ.get("REL_TEST_SAMPLES", samples))
    ours, theirs = ours_and_cycles(graphs, samples)
    diff = np.abs(ours - theirs)
    keep = os.environ.get("REL_TEST_IMAGES")
    if keep:  # for looking at a failure: both images and their difference
        np.save(os.path.join(keep, label.replace(" ", "_") + ".npy"), np.stack([ours, theirs]))
    lit = theirs.max(axis=2) > 0.0
    print(f"{label}: mean |diff| {diff.mean():.5f}, 99th percentile {np.percentile(diff, 99):.4f}, "
          f"max {diff.max():.3f}; mean ours {ours.mean(axis=(0, 1))}, "
          f"Cycles {theirs.mean(axis=(0, 1))}")
    assert lit.mean() > covered, f"the surface covers only {lit.mean():.2f} of the image"
    assert theirs.std() > 0.02, "the pattern is flat: the test would prove nothing"
    assert diff.mean() < mean_tol and np.percentile(diff, 99) < p99_tol, (
        diff.mean(), np.percentile(diff, 99))
    return ours, theirs


def overhead_camera(scale=2.0):
    add_camera(location=(0, 0, 5), ortho_scale=scale)


def test_math_and_mapping_match_cycles():
    """UVs through a Mapping node (rotated, scaled, moved) split into components and shaped by
    Math operations (fraction, ping-pong, smooth minimum of a sine, wrap, power) into a colour."""
    clear_scene(96, 96)
    g = Graph("Maths")
    tc = g.node("ShaderNodeTexCoord")
    mp = g.node("ShaderNodeMapping", vector_type='POINT')
    mp.inputs["Location"].default_value = (0.1, -0.2, 0.0)
    mp.inputs["Rotation"].default_value = (0.0, 0.0, 0.4)
    mp.inputs["Scale"].default_value = (2.0, 3.0, 1.0)
    g.link(tc.outputs["UV"], mp.inputs["Vector"])
    sep = g.node("ShaderNodeSeparateXYZ")
    g.link(mp.outputs["Vector"], sep.inputs["Vector"])

    def math(op, a, b=None, c=None, clamp=False):
        n = g.node("ShaderNodeMath", operation=op, use_clamp=clamp)
        for i, v in enumerate((a, b, c)):
            if v is None:
                continue
            if isinstance(v, (int, float)):
                n.inputs[i].default_value = v
            else:
                g.link(v, n.inputs[i])
        return n.outputs[0]
    r = math('FRACT', math('MULTIPLY', sep.outputs["X"], 1.5))
    gch = math('PINGPONG', sep.outputs["Y"], 0.7)
    b = math('SMOOTH_MIN', math('SINE', math('MULTIPLY', sep.outputs["X"], 2.0)),
             math('WRAP', sep.outputs["Y"], 1.3, -0.2), 0.4, clamp=True)
    r = math('POWER', r, 1.7)
    comb = g.node("ShaderNodeCombineXYZ")
    for i, v in enumerate((r, gch, b)):
        g.link(v, comb.inputs[i])
    g.color(comb.outputs["Vector"])
    plane("Plane", g.mat)
    overhead_camera()
    compare("math and mapping", [g])


def test_texture_coordinates_and_vector_math_match_cycles():
    """On a rotated, scaled sphere: Generated, Object and Normal coordinates, through Vector
    Math (cross product, absolute, normalize, dot product) and a Mapping of type Texture."""
    clear_scene(96, 96)
    g = Graph("Vectors")
    tc = g.node("ShaderNodeTexCoord")
    cross = g.node("ShaderNodeVectorMath", operation='CROSS_PRODUCT')
    g.link(tc.outputs["Normal"], cross.inputs[0])
    g.link(tc.outputs["Object"], cross.inputs[1])
    ab = g.node("ShaderNodeVectorMath", operation='ABSOLUTE')
    g.link(cross.outputs["Vector"], ab.inputs[0])
    mp = g.node("ShaderNodeMapping", vector_type='TEXTURE')
    mp.inputs["Rotation"].default_value = (0.3, 0.2, 0.1)
    mp.inputs["Scale"].default_value = (1.5, 1.0, 2.0)
    g.link(tc.outputs["Generated"], mp.inputs["Vector"])
    dot = g.node("ShaderNodeVectorMath", operation='DOT_PRODUCT')
    g.link(mp.outputs["Vector"], dot.inputs[0])
    dot.inputs[1].default_value = (0.3, 0.5, 0.2)
    mix = g.node("ShaderNodeMix", data_type='RGBA', blend_type='MIX')
    g.link(dot.outputs["Value"], mix.inputs["Factor"])
    g.link(ab.outputs["Vector"], mix.inputs[6])
    mix.inputs[7].default_value = (0.9, 0.2, 0.1, 1.0)
    g.link(mix.outputs[2], g.bsdf.inputs["Color"])
    ball = add_uv_sphere("Ball", 0.9, (0, 0, 0))
    ball.data.materials[0] = g.mat
    ball.rotation_euler = (0.4, 0.1, 0.7)
    ball.scale = (1.0, 1.2, 0.8)
    for poly in ball.data.polygons:
        poly.use_smooth = True
    overhead_camera(2.0)
    compare("coordinates and vector math", [g], covered=0.45)


def test_noise_and_ramp_match_cycles():
    """A Noise Texture (3-D, fractional detail, roughness, distortion) on generated coordinates,
    its factor through a three-stop ColorRamp, overlaid with its colour output."""
    clear_scene(96, 96)
    g = Graph("Noise")
    noise = g.node("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 4.0
    noise.inputs["Detail"].default_value = 3.5
    noise.inputs["Roughness"].default_value = 0.6
    noise.inputs["Distortion"].default_value = 0.7
    ramp = g.node("ShaderNodeValToRGB")
    els = ramp.color_ramp.elements
    els[0].position, els[0].color = 0.3, (0.05, 0.1, 0.4, 1.0)
    els[1].position, els[1].color = 0.7, (0.9, 0.8, 0.2, 1.0)
    mid = els.new(0.5)
    mid.color = (0.8, 0.1, 0.1, 1.0)
    g.link(noise.outputs["Fac"], ramp.inputs["Fac"])
    mix = g.node("ShaderNodeMix", data_type='RGBA', blend_type='OVERLAY')
    mix.inputs[0].default_value = 0.6
    g.link(ramp.outputs["Color"], mix.inputs[6])
    g.link(noise.outputs["Color"], mix.inputs[7])
    g.link(mix.outputs[2], g.bsdf.inputs["Color"])
    plane("Plane", g.mat)
    overhead_camera()
    compare("noise and ramp", [g])


def test_voronoi_and_gradient_match_cycles():
    """A Voronoi Texture (F1, Euclidean, randomness 0.8) colour mixed with a radial Gradient
    Texture by its distance, and a Manhattan Voronoi's distance beside it."""
    clear_scene(96, 48)
    mats = []
    for i, metric in enumerate(('EUCLIDEAN', 'MANHATTAN')):
        g = Graph(f"Voronoi {metric}")
        vor = g.node("ShaderNodeTexVoronoi", distance=metric)
        vor.inputs["Scale"].default_value = 5.0
        vor.inputs["Randomness"].default_value = 0.8
        grad = g.node("ShaderNodeTexGradient", gradient_type='RADIAL')
        tc = g.node("ShaderNodeTexCoord")
        mp = g.node("ShaderNodeMapping", vector_type='POINT')
        mp.inputs["Location"].default_value = (-0.5, -0.5, 0.0)
        g.link(tc.outputs["UV"], mp.inputs["Vector"])
        g.link(mp.outputs["Vector"], grad.inputs["Vector"])
        mix = g.node("ShaderNodeMix", data_type='RGBA', blend_type='MULTIPLY')
        g.link(vor.outputs["Distance"], mix.inputs[0])
        g.link(vor.outputs["Color"], mix.inputs[6])
        g.link(grad.outputs["Color"], mix.inputs[7])
        g.link(mix.outputs[2], g.bsdf.inputs["Color"])
        plane(f"Plane {i}", g.mat, location=(2.0 * i - 1.0, 0, 0))
        mats.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=4.0)
    compare("voronoi and gradient", mats)


def test_colour_nodes_and_every_blend_mode_match_cycles():
    """Every blend mode of the Mix node (clamped), each on its own tile, mixing a UV colour
    ramp with a checker, after Hue/Saturation/Value, Bright/Contrast, Gamma and Invert."""
    modes = [m.identifier for m in bpy.types.ShaderNodeMix.bl_rna.properties['blend_type']
             .enum_items]
    cols = 5
    rows = (len(modes) + cols - 1) // cols
    clear_scene(cols * 24, rows * 24)
    graphs = []
    for i, mode in enumerate(modes):
        g = Graph(f"Blend {mode}")
        tc = g.node("ShaderNodeTexCoord")
        sep = g.node("ShaderNodeSeparateXYZ")
        g.link(tc.outputs["UV"], sep.inputs["Vector"])
        comb = g.node("ShaderNodeCombineColor")
        g.link(sep.outputs["X"], comb.inputs[0])
        g.link(sep.outputs["Y"], comb.inputs[1])
        comb.inputs[2].default_value = 0.4
        hsv = g.node("ShaderNodeHueSaturation")
        hsv.inputs["Hue"].default_value = 0.62
        hsv.inputs["Saturation"].default_value = 1.3
        hsv.inputs["Value"].default_value = 0.9
        g.link(comb.outputs[0], hsv.inputs["Color"])
        bc = g.node("ShaderNodeBrightContrast")
        bc.inputs["Bright"].default_value = 0.05
        bc.inputs["Contrast"].default_value = 0.3
        g.link(hsv.outputs[0], bc.inputs["Color"])
        checker = g.node("ShaderNodeTexChecker")
        checker.inputs["Scale"].default_value = 3.0
        checker.inputs["Color1"].default_value = (0.8, 0.3, 0.6, 1.0)
        checker.inputs["Color2"].default_value = (0.2, 0.7, 0.35, 1.0)
        gamma = g.node("ShaderNodeGamma")
        gamma.inputs["Gamma"].default_value = 1.8
        g.link(checker.outputs["Color"], gamma.inputs["Color"])
        inv = g.node("ShaderNodeInvert")
        inv.inputs["Fac"].default_value = 0.3
        g.link(gamma.outputs[0], inv.inputs["Color"])
        mix = g.node("ShaderNodeMix", data_type='RGBA', blend_type=mode, clamp_result=True)
        mix.inputs[0].default_value = 0.7
        g.link(bc.outputs[0], mix.inputs[6])
        g.link(inv.outputs[0], mix.inputs[7])
        g.link(mix.outputs[2], g.bsdf.inputs["Color"])
        x, y = i % cols, i // cols
        plane(f"Tile {mode}", g.mat, location=(2.0 * x - cols + 1.0, rows - 1.0 - 2.0 * y, 0))
        graphs.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=2.0 * cols)
    compare("colour nodes and blend modes", graphs)


def test_blackbody_and_wavelength_match_cycles():
    """Blackbody with a varying temperature (1200 K to 12000 K across the plane, through Map
    Range), scaled by 0.2, and Wavelength (380 nm to 780 nm): ours are the exact Planck colour and
    the CIE observer's fit, Cycles' a piecewise fit of the first and the tabulated observer, so
    they agree to within the antialiasing tolerance here (a mean of 0.0017 apart, the 99th
    percentile 0.017) but not to the last bit."""
    clear_scene(128, 32)
    graphs = []
    for k, (kind, socket, lo, hi) in enumerate((("ShaderNodeBlackbody", "Temperature", 1200.0,
                                                 12000.0),
                                                ("ShaderNodeWavelength", "Wavelength", 380.0,
                                                 780.0))):
        g = Graph(kind)
        tc = g.node("ShaderNodeTexCoord")
        sep = g.node("ShaderNodeSeparateXYZ")
        g.link(tc.outputs["UV"], sep.inputs["Vector"])
        mr = g.node("ShaderNodeMapRange")
        mr.inputs["To Min"].default_value, mr.inputs["To Max"].default_value = lo, hi
        g.link(sep.outputs["X"], mr.inputs["Value"])
        n = g.node(kind)
        g.link(mr.outputs["Result"], n.inputs[socket])
        scale = g.node("ShaderNodeVectorMath", operation='SCALE')
        scale.inputs["Scale"].default_value = 0.2 if k == 0 else 1.0
        g.link(n.outputs[0], scale.inputs[0])
        g.color(scale.outputs["Vector"])
        plane(f"Plane {kind}", g.mat, location=(2.0 * k - 1.0, 0, 0))
        graphs.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=4.0)
    compare("blackbody and wavelength", graphs)


def test_camera_and_window_coordinates_match_cycles():
    """Texture Coordinate's Window (where the camera's projection puts the point) and Camera
    (the point in the camera's axes, z forward), the latter through a Fraction of 0.8 of it, on
    two planes seen by a tilted perspective camera with a lens shift."""
    clear_scene(96, 64)
    graphs = []
    for k, output in enumerate(("Window", "Camera")):
        g = Graph(f"Coordinates {output}")
        tc = g.node("ShaderNodeTexCoord")
        if output == "Camera":
            scale = g.node("ShaderNodeVectorMath", operation='SCALE')
            scale.inputs["Scale"].default_value = 0.8
            g.link(tc.outputs[output], scale.inputs[0])
            frac = g.node("ShaderNodeVectorMath", operation='FRACTION')
            g.link(scale.outputs["Vector"], frac.inputs[0])
            g.color(frac.outputs["Vector"])
        else:
            g.color(tc.outputs[output])
        plane(f"Plane {output}", g.mat, location=(2.1 * k - 1.05, 0, 0), size=1.0)
        graphs.append(g)
    cam = add_camera(location=(0.3, -3.0, 3.2), rotation=(0.75, 0.0, 0.1), lens=28.0)
    cam.data.shift_x = 0.05
    compare("camera and window coordinates", graphs, covered=0.3)


def test_image_interpolation_and_extension_match_cycles():
    """An 8 x 6 image of random colours behind a Mapping node that shows it beyond [0, 1]:
    Closest with Repeat, Cubic with Extend, Linear with Clip, each on its own plane."""
    clear_scene(144, 48)
    rng = np.random.default_rng(11)
    img = bpy.data.images.new("Random", 8, 6, float_buffer=True)
    img.colorspace_settings.name = harness.LINEAR
    px = np.ones((6, 8, 4), np.float32)
    px[..., :3] = rng.uniform(0.05, 0.95, (6, 8, 3))
    img.pixels.foreach_set(px.reshape(-1))
    graphs = []
    for i, (interp, ext) in enumerate((('Closest', 'REPEAT'), ('Cubic', 'EXTEND'),
                                       ('Linear', 'CLIP'))):
        g = Graph(f"Image {interp}")
        tc = g.node("ShaderNodeTexCoord")
        mp = g.node("ShaderNodeMapping", vector_type='POINT')
        mp.inputs["Scale"].default_value = (1.6, 1.4, 1.0)
        mp.inputs["Location"].default_value = (-0.3, -0.2, 0.0)
        g.link(tc.outputs["UV"], mp.inputs["Vector"])
        tex = g.node("ShaderNodeTexImage", interpolation=interp, extension=ext)
        tex.image = img
        g.link(mp.outputs["Vector"], tex.inputs["Vector"])
        # Clip leaves black outside: lift it so the plane stays visible to the coverage check.
        add = g.node("ShaderNodeMix", data_type='RGBA', blend_type='ADD')
        add.inputs[0].default_value = 1.0
        add.inputs[7].default_value = (0.05, 0.05, 0.05, 1.0)
        g.link(tex.outputs["Color"], add.inputs[6])
        g.link(add.outputs[2], g.bsdf.inputs["Color"])
        plane(f"Plane {interp}", g.mat, location=(2.0 * i - 2.0, 0, 0))
        graphs.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=6.0)
    compare("image interpolation and extension", graphs)


def test_fresnel_layer_weight_and_map_range_match_cycles():
    """On a smooth sphere: Fresnel (IOR 1.6) into red, Layer Weight's Fresnel (blend 0.3) and
    Facing (through a smoothstep Map Range) into green and blue."""
    clear_scene(96, 96)
    g = Graph("Facing")
    fr = g.node("ShaderNodeFresnel")
    fr.inputs["IOR"].default_value = 1.6
    lw = g.node("ShaderNodeLayerWeight")
    lw.inputs["Blend"].default_value = 0.3
    mr = g.node("ShaderNodeMapRange", interpolation_type='SMOOTHSTEP')
    mr.inputs["From Min"].default_value = 0.1
    mr.inputs["From Max"].default_value = 0.8
    g.link(lw.outputs["Facing"], mr.inputs["Value"])
    cl = g.node("ShaderNodeClamp")
    cl.inputs["Min"].default_value = 0.2
    cl.inputs["Max"].default_value = 0.9
    g.link(fr.outputs[0], cl.inputs["Value"])
    comb = g.node("ShaderNodeCombineXYZ")
    g.link(cl.outputs[0], comb.inputs[0])
    g.link(lw.outputs["Fresnel"], comb.inputs[1])
    g.link(mr.outputs[0], comb.inputs[2])
    g.color(comb.outputs[0])
    ball = add_uv_sphere("Ball", 0.95, (0, 0, 0), segments=128)
    ball.data.materials[0] = g.mat
    for poly in ball.data.polygons:
        poly.use_smooth = True
    add_camera(location=(0, 0, 5), lens=50.0, ortho_scale=2.0)
    compare("fresnel, layer weight, map range", [g], covered=0.6)


def test_node_groups_evaluate_as_their_contents():
    """A node group (used twice, with different inputs, one nested inside another group)
    renders as its contents would."""
    clear_scene(96, 48)
    inner = bpy.data.node_groups.new("Stripes", "ShaderNodeTree")
    if hasattr(inner, "interface"):
        inner.interface.new_socket("Vector", in_out='INPUT', socket_type='NodeSocketVector')
        inner.interface.new_socket("Scale", in_out='INPUT', socket_type='NodeSocketFloat')
        inner.interface.new_socket("Value", in_out='OUTPUT', socket_type='NodeSocketFloat')
    else:
        inner.inputs.new('NodeSocketVector', "Vector")
        inner.inputs.new('NodeSocketFloat', "Scale")
        inner.outputs.new('NodeSocketFloat', "Value")
    gi, go = inner.nodes.new("NodeGroupInput"), inner.nodes.new("NodeGroupOutput")
    sep = inner.nodes.new("ShaderNodeSeparateXYZ")
    mul = inner.nodes.new("ShaderNodeMath")
    mul.operation = 'MULTIPLY'
    sin = inner.nodes.new("ShaderNodeMath")
    sin.operation = 'SINE'
    inner.links.new(gi.outputs[0], sep.inputs[0])
    inner.links.new(sep.outputs[0], mul.inputs[0])
    inner.links.new(gi.outputs[1], mul.inputs[1])
    half = inner.nodes.new("ShaderNodeMath")  # 0.5 + 0.5 sin: a colour in [0, 1]
    half.operation = 'MULTIPLY_ADD'
    half.inputs[1].default_value = half.inputs[2].default_value = 0.5
    inner.links.new(mul.outputs[0], sin.inputs[0])
    inner.links.new(sin.outputs[0], half.inputs[0])
    inner.links.new(half.outputs[0], go.inputs[0])
    graphs = []
    for i, scale in enumerate((6.0, 15.0)):
        g = Graph(f"Grouped {i}")
        tc = g.node("ShaderNodeTexCoord")
        grp = g.node("ShaderNodeGroup")
        grp.node_tree = inner
        g.link(tc.outputs["UV"], grp.inputs[0])
        grp.inputs[1].default_value = scale
        rot = g.node("ShaderNodeMapping", vector_type='POINT')
        rot.inputs["Rotation"].default_value = (0, 0, 1.2)
        g.link(tc.outputs["UV"], rot.inputs["Vector"])
        grp2 = g.node("ShaderNodeGroup")
        grp2.node_tree = inner
        g.link(rot.outputs["Vector"], grp2.inputs[0])
        grp2.inputs[1].default_value = 9.0
        comb = g.node("ShaderNodeCombineXYZ")
        g.link(grp.outputs[0], comb.inputs[0])
        g.link(grp2.outputs[0], comb.inputs[1])
        comb.inputs[2].default_value = 0.3
        g.color(comb.outputs[0])
        plane(f"Plane {i}", g.mat, location=(2.0 * i - 1.0, 0, 0))
        graphs.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=4.0)
    compare("node groups", graphs)


def test_wave_magic_and_brick_textures_match_cycles():
    """A distorted Wave Texture (rings, saw profile), a Magic Texture of depth 4 and a Brick
    Texture (offset rows, squashed ones, smooth mortar) on three planes."""
    clear_scene(144, 48)
    graphs = []
    g = Graph("Wave")
    wave = g.node("ShaderNodeTexWave", wave_type='RINGS', rings_direction='SPHERICAL',
                  wave_profile='SAW')
    wave.inputs["Scale"].default_value = 2.0
    wave.inputs["Distortion"].default_value = 3.0
    wave.inputs["Detail"].default_value = 2.5
    g.color(wave.outputs["Color"])
    graphs.append(g)
    g = Graph("Magic")
    magic = g.node("ShaderNodeTexMagic", turbulence_depth=4)
    magic.inputs["Scale"].default_value = 3.0
    magic.inputs["Distortion"].default_value = 1.3
    g.color(magic.outputs["Color"])
    graphs.append(g)
    g = Graph("Brick")
    brick = g.node("ShaderNodeTexBrick", offset=0.4, offset_frequency=2, squash=0.7,
                   squash_frequency=3)
    brick.inputs["Scale"].default_value = 3.0
    brick.inputs["Mortar Size"].default_value = 0.04
    brick.inputs["Mortar Smooth"].default_value = 0.3
    brick.inputs["Bias"].default_value = 0.1
    brick.inputs["Color1"].default_value = (0.7, 0.2, 0.1, 1.0)
    brick.inputs["Color2"].default_value = (0.3, 0.5, 0.8, 1.0)
    g.color(brick.outputs["Color"])
    graphs.append(g)
    for i, g in enumerate(graphs):
        plane(f"Plane {i}", g.mat, location=(2.0 * i - 2.0, 0, 0))
    add_camera(location=(0, 0, 5), ortho_scale=6.0)
    compare("wave, magic and brick", graphs, samples=400)  # fine patterns: more antialiasing


def test_rgb_curves_match_cycles():
    """RGB Curves with a bent combined curve and a red curve, over a UV colour ramp, blended by
    a factor of 0.8."""
    clear_scene(96, 96)
    g = Graph("Curves")
    tc = g.node("ShaderNodeTexCoord")
    sep = g.node("ShaderNodeSeparateXYZ")
    g.link(tc.outputs["UV"], sep.inputs["Vector"])
    comb = g.node("ShaderNodeCombineXYZ")
    g.link(sep.outputs["X"], comb.inputs[0])
    g.link(sep.outputs["Y"], comb.inputs[1])
    comb.inputs[2].default_value = 0.5
    curves = g.node("ShaderNodeRGBCurve")
    mapping = curves.mapping
    combined, red = mapping.curves[3], mapping.curves[0]
    combined.points.new(0.3, 0.6)
    red.points.new(0.5, 0.2)
    red.points[0].location = (0.0, 0.1)
    mapping.update()
    curves.inputs["Fac"].default_value = 0.8
    g.link(comb.outputs[0], curves.inputs["Color"])
    g.color(curves.outputs["Color"])
    plane("Plane", g.mat)
    overhead_camera()
    compare("RGB curves", [g])


def uv_sphere(name, mat, segments=48):
    """A smooth UV sphere with UVs (for tangents)."""
    import bmesh
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bm.loops.layers.uv.new("UVMap")
    bmesh.ops.create_uvsphere(bm, u_segments=segments, v_segments=segments // 2, radius=0.9,
                              calc_uvs=True)
    bm.to_mesh(mesh)
    bm.free()
    for poly in mesh.polygons:
        poly.use_smooth = True
    mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def test_normal_map_matches_cycles():
    """A tangent-space Normal Map (a noise colour, strength 0.8) on a rotated UV sphere, its
    normal shown as a colour (0.5 + 0.5 n): the tangents and the map's frame equal Cycles'; an
    object-space map beside it."""
    clear_scene(96, 48)
    graphs = []
    for i, space in enumerate(('TANGENT', 'OBJECT')):
        g = Graph(f"Normal {space}")
        noise = g.node("ShaderNodeTexNoise")
        noise.inputs["Scale"].default_value = 2.0
        nm = g.node("ShaderNodeNormalMap", space=space)
        nm.inputs["Strength"].default_value = 0.8
        g.link(noise.outputs["Color"], nm.inputs["Color"])
        shown = g.node("ShaderNodeVectorMath", operation='MULTIPLY_ADD')
        shown.inputs[1].default_value = shown.inputs[2].default_value = (0.5, 0.5, 0.5)
        g.link(nm.outputs["Normal"], shown.inputs[0])
        g.color(shown.outputs["Vector"])
        ball = uv_sphere(f"Ball {space}", g.mat)
        ball.location = (2.0 * i - 1.0, 0, 0)
        ball.rotation_euler = (0.5, 0.3, 0.2)
        graphs.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=4.0)
    compare("normal map", graphs, covered=0.4)


def test_bump_matches_cycles():
    """A Bump node over a smooth noise height (and an inverted one over a wave) on UV spheres,
    its normal shown as a colour (0.5 + 0.5 n): the height's surface gradient tilts the normal
    as Cycles' bump does. Cycles differentiates over a step of the pixel's footprint (3.4) or a
    tenth of it (4.x's Filter Width), the engine over a thousandth of the mesh's size: the
    heights here are smooth at a pixel's scale, where all of them are the gradient."""
    clear_scene(96, 48)
    graphs = []
    for i, invert in enumerate((False, True)):
        g = Graph(f"Bump {i}")
        if invert:
            height = g.node("ShaderNodeTexWave")
            height.inputs["Scale"].default_value = 0.3
        else:
            height = g.node("ShaderNodeTexNoise")
            height.inputs["Scale"].default_value = 2.0
            height.inputs["Detail"].default_value = 0.0
        bump = g.node("ShaderNodeBump", invert=invert)
        bump.inputs["Distance"].default_value = 0.3
        bump.inputs["Strength"].default_value = 0.9
        g.link(height.outputs["Fac"], bump.inputs["Height"])
        shown = g.node("ShaderNodeVectorMath", operation='MULTIPLY_ADD')
        shown.inputs[1].default_value = shown.inputs[2].default_value = (0.5, 0.5, 0.5)
        g.link(bump.outputs["Normal"], shown.inputs[0])
        g.color(shown.outputs["Vector"])
        ball = uv_sphere(f"Ball {i}", g.mat)
        ball.location = (2.0 * i - 1.0, 0, 0)
        ball.rotation_euler = (0.5, 0.3, 0.2)
        graphs.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=4.0)
    compare("bump", graphs, covered=0.4, mean_tol=0.004, p99_tol=0.05)


def test_object_info_matches_cycles():
    """Object Info on four planes sharing one material: each object's colour, and its random
    number and pass index mixed into a second colour, as Cycles reads them."""
    clear_scene(128, 32)
    g = Graph("Object info")
    info = g.node("ShaderNodeObjectInfo")
    comb = g.node("ShaderNodeCombineXYZ")
    g.link(info.outputs["Random"], comb.inputs[0])
    scaled = g.node("ShaderNodeMath", operation='MULTIPLY')
    scaled.inputs[1].default_value = 0.2
    g.link(info.outputs["Object Index"], scaled.inputs[0])
    g.link(scaled.outputs[0], comb.inputs[1])
    comb.inputs[2].default_value = 0.5
    mix = g.node("ShaderNodeMix", data_type='RGBA')
    mix.inputs[0].default_value = 0.5
    g.link(info.outputs["Color"], mix.inputs[6])
    g.link(comb.outputs[0], mix.inputs[7])
    g.link(mix.outputs[2], g.bsdf.inputs["Color"])
    for i, color in enumerate(((0.9, 0.2, 0.1), (0.1, 0.8, 0.3), (0.2, 0.3, 0.9),
                               (0.7, 0.7, 0.2))):
        obj = plane(f"Tile {i}", g.mat, location=(2.0 * i - 3.0, 0, 0))
        obj.color = (*color, 1.0)
        obj.pass_index = i + 1
    add_camera(location=(0, 0, 5), ortho_scale=8.0)
    compare("object info", [g])


def test_color_attributes_match_cycles():
    """A colour attribute painted on a plane's corners (a different colour at each) read by the
    Color Attribute node, and a float attribute on its points read by the Attribute node,
    interpolated across the faces as Cycles interpolates them."""
    clear_scene(96, 48)
    graphs = []
    for i, kind in enumerate(("color", "float")):
        g = Graph(f"Attribute {kind}")
        if kind == "color":
            node = g.node("ShaderNodeVertexColor")
            g.color(node.outputs["Color"])
        else:
            node = g.node("ShaderNodeAttribute")
            node.attribute_name = "Heat"
            ramp = g.node("ShaderNodeValToRGB")
            g.link(node.outputs["Fac"], ramp.inputs["Fac"])
            g.color(ramp.outputs["Color"])
        obj = add_mesh_object(f"Painted {kind}", [(-1, -1, 0), (0, -1, 0), (1, -1, 0),
                                                  (-1, 1, 0), (0, 1, 0), (1, 1, 0)],
                              [(0, 1, 4, 3), (1, 2, 5, 4)], mats=(g.mat,),
                              location=(2.0 * i - 1.0, 0, 0))
        mesh = obj.data
        if kind == "color":
            attr = mesh.color_attributes.new("Paint", 'FLOAT_COLOR', 'CORNER')
            rng = np.random.default_rng(3)
            attr.data.foreach_set("color", rng.uniform(0.05, 0.95, len(mesh.loops) * 4)
                                  .astype(np.float32))
        else:
            attr = mesh.attributes.new("Heat", 'FLOAT', 'POINT')
            attr.data.foreach_set("value", [0.0, 0.5, 1.0, 0.9, 0.2, 0.6])
        graphs.append(g)
    add_camera(location=(0, 0, 5), ortho_scale=4.0)
    compare("colour attributes", graphs, covered=0.4)


def stripe_period(row):
    """The period in pixels of the strongest sinusoid along an image row."""
    x = row - row.mean()
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x)), n=16 * len(x)))
    k = int(np.argmax(spectrum[16:])) + 16
    return 16 * len(x) / k


def test_moving_texture_contracts_with_its_surface():
    """A texture lives in its surface's rest frame: sine stripes on a plane's object
    coordinates, the plane moving at 0.8 c along them, seen by an orthographic camera (every
    ray takes the same time, so the image is a snapshot of the lab): the stripes' period is the
    rest period over gamma = 5/3, and a plane at rest shows the rest period, 2 pi / 10 units."""
    periods = {}
    for beta in (0.0, 0.8):
        scene = clear_scene(384, 16)
        scene.render.filter_size = 0.0
        scene.relativistic.samples = 1
        # The light seen at frame 1 left the plane (10 units away) when it stood as posed.
        scene.relativistic.light_speed = 10.0
        scene.relativistic.reference_time = 1.0 / 24.0 - 10.0 / 10.0
        g = Graph(f"Stripes {beta}")
        tc = g.node("ShaderNodeTexCoord")
        wave = g.node("ShaderNodeTexWave", wave_type='BANDS', bands_direction='X',
                      wave_profile='SIN')
        wave.inputs["Scale"].default_value = 0.5
        wave.inputs["Distortion"].default_value = 0.0
        g.link(tc.outputs["Object"], wave.inputs["Vector"])
        g.color(wave.outputs["Color"])
        obj = add_mesh_object("Plane", [(-4, -1, 0), (4, -1, 0), (4, 1, 0), (-4, 1, 0)],
                              [(0, 1, 2, 3)], mats=(g.mat,), location=(0, 0, -10))
        obj["velocity"] = (beta, 0.0, 0.0)
        add_camera(location=(0, 0, 0), ortho_scale=6.0)
        scene.relativistic.integrator = 'ALBEDO'
        img = render_to(os.path.join(tmpdir(), f"stripes_{beta}.exr"))
        row = img[8, :, 0]
        assert row.min() < 0.1 and row.max() > 0.9, (row.min(), row.max())
        periods[beta] = stripe_period(row) * 6.0 / 384  # scene units
    rest = 2.0 * math.pi / 10.0
    gamma = 1.0 / math.sqrt(1.0 - 0.8 ** 2)
    print(f"stripe period at rest {periods[0.0]:.4f} (expected {rest:.4f}); at 0.8 c "
          f"{periods[0.8]:.4f} (expected {rest / gamma:.4f})")
    assert abs(periods[0.0] - rest) < 0.005 * rest, periods
    assert abs(periods[0.8] - rest / gamma) < 0.005 * rest / gamma, periods


harness.run(globals())
