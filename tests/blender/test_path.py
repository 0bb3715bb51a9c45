"""The path tracer through Blender: at rest it must converge to what Cycles renders from the same
.blend. Run inside headless Blender (see harness)."""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, render_to, shader, tmpdir  # noqa: E402,E501


def diffuse(name, color):
    return shader(name, "ShaderNodeBsdfDiffuse", color)


def emitter(name, color, strength):
    return shader(name, "ShaderNodeEmission", color, Strength=strength)


def quad(name, corners, mat):
    return add_mesh_object(name, corners, [(0, 1, 2, 3)], mats=(mat,))


def sky(scene, name, color):
    """A World of one colour (its Background node's), made the scene's."""
    world = bpy.data.worlds.new(name)
    scene.world = world
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (*color, 1.0)
    return world


def cornell_box():
    """A closed 10 x 10 x 10 box of diffuse walls, a 4 x 4 lamp under the ceiling and a block."""
    white, red, green = diffuse("White", (0.7, 0.7, 0.7)), diffuse("Red", (0.7, 0.1, 0.1)), \
        diffuse("Green", (0.15, 0.6, 0.15))
    h = 5.0
    quad("Floor", [(-h, -h, -h), (h, -h, -h), (h, h, -h), (-h, h, -h)], white)
    quad("Ceiling", [(-h, -h, h), (-h, h, h), (h, h, h), (h, -h, h)], white)
    quad("Back", [(-h, h, -h), (h, h, -h), (h, h, h), (-h, h, h)], white)
    quad("Front", [(-h, -h, -h), (-h, -h, h), (h, -h, h), (h, -h, -h)], white)
    quad("Left", [(-h, -h, -h), (-h, h, -h), (-h, h, h), (-h, -h, h)], red)
    quad("Right", [(h, -h, -h), (h, -h, h), (h, h, h), (h, h, -h)], green)
    s = 2.0
    quad("Lamp", [(-s, -s, h - 0.01), (-s, s, h - 0.01), (s, s, h - 0.01), (s, -s, h - 0.01)],
         emitter("Lamp Light", (1.0, 0.9, 0.8), 4.0))
    verts = [(x, y, z) for x in (-1.5, 0.5) for y in (-0.5, 1.5) for z in (-h, -h + 3.0)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    add_mesh_object("Block", verts, faces, mats=(white,))
    # Inside the box, looking at the back wall.
    add_camera(location=(0.0, -4.5, 0.0), rotation=(1.5708, 0.0, 0.0), lens=18.0)


def test_diffuse_box_converges_to_cycles():
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    s = scene.relativistic
    s.integrator = 'PATH'
    s.samples = 256
    s.max_bounces = 12
    d = tmpdir()
    ours = render_to(os.path.join(d, "ours.exr"))[..., :3]
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.samples = 256
    c.use_denoising = False
    c.use_adaptive_sampling = False
    c.max_bounces = c.diffuse_bounces = 12
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.caustics_reflective = c.caustics_refractive = True
    theirs = render_to(os.path.join(d, "cycles.exr"))[..., :3]
    mean_ours, mean_theirs = ours.mean(axis=(0, 1)), theirs.mean(axis=(0, 1))
    # Block averages of 6 x 6 pixels average out the noise but keep the lighting's structure.
    def blocks(img):
        return img.reshape(6, 6, 8, 6, 3).mean(axis=(1, 3))
    rel = np.abs(blocks(ours) - blocks(theirs)) / np.maximum(blocks(theirs), 1e-3)
    print(f"mean colour: ours {mean_ours}, Cycles {mean_theirs}; block relative difference: "
          f"median {np.median(rel):.3f}, 95th percentile {np.percentile(rel, 95):.3f}")
    assert np.all(np.abs(mean_ours - mean_theirs) <= 0.03 * mean_theirs), (mean_ours, mean_theirs)
    assert np.median(rel) < 0.05 and np.percentile(rel, 95) < 0.15, rel


def test_bounce_limits_count_as_cycles_counts_them():
    """Max Bounces means what it means in Cycles: at 0 direct light only, at N direct light and
    N indirect bounces. The diffuse Cornell box at each limit from 0 to 3 has Cycles'
    brightness at the same limit within 1.5%, while one bounce more or less changes it by far
    more (so a limit off by one would fail)."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    means = {}
    for bounces in (0, 1, 2, 3):
        scene.render.engine = 'RELATIVISTIC'
        ours, theirs = render_ours_and_cycles(scene, 128, bounces)
        means[bounces] = (float(ours.mean()), float(theirs.mean()))
    print("bounces: (ours, Cycles) mean brightness", means)
    for bounces, (ours, theirs) in means.items():
        assert abs(ours - theirs) <= 0.015 * theirs, (bounces, ours, theirs)
    for bounces in (0, 1, 2):
        # The next bounce adds clearly more than the tolerance.
        assert means[bounces + 1][1] > 1.05 * means[bounces][1], means


def mirror_and_glass_balls(radius, mirror_at, glass_at, mirror_colour):
    """A smooth mirror ball (Glossy BSDF of roughness 0) and a smooth glass ball (IOR 1.45) of
    the given radius, smooth-shaded."""
    from harness import add_uv_sphere
    mirror = add_uv_sphere("Mirror Ball", radius, mirror_at, segments=48)
    mirror.data.materials[0] = shader("Mirror", "ShaderNodeBsdfGlossy", mirror_colour,
                                      Roughness=0.0)
    glass = add_uv_sphere("Glass Ball", radius, glass_at, segments=48)
    glass.data.materials[0] = shader("Glass", "ShaderNodeBsdfGlass", (1.0, 1.0, 1.0),
                                     Roughness=0.0, IOR=1.45)
    for obj in (mirror, glass):
        for poly in obj.data.polygons:
            poly.use_smooth = True


def test_mirror_and_glass_converge_to_cycles():
    """A mirror ball and a glass ball (smooth Glossy and Glass shaders) in the box: reflections,
    refraction and caustics against Cycles at rest."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    bpy.data.objects.remove(bpy.data.objects["Block"])
    mirror_and_glass_balls(1.4, (-2.0, 1.5, -3.6), (2.0, 0.0, -3.6), (0.9, 0.9, 0.9))
    ours, theirs = render_ours_and_cycles(scene, 256, 12)

    def blocks(img):
        return img.reshape(6, 6, 8, 6, 3).mean(axis=(1, 3))
    rel = np.abs(blocks(ours) - blocks(theirs)) / np.maximum(blocks(theirs), 1e-2)
    mean_ours, mean_theirs = ours.mean(axis=(0, 1)), theirs.mean(axis=(0, 1))
    print(f"mirror and glass: mean ours {mean_ours}, Cycles {mean_theirs}; block relative "
          f"difference median {np.median(rel):.3f}, 90th percentile {np.percentile(rel, 90):.3f}")
    assert np.all(np.abs(mean_ours - mean_theirs) <= 0.03 * mean_theirs), (mean_ours, mean_theirs)
    assert np.median(rel) < 0.05 and np.percentile(rel, 90) < 0.12, rel


def test_denoising_data_match_cycles():
    """View Layer > Passes > Denoising Data: the Denoising Albedo and Denoising Normal passes
    against Cycles' own on the box with a mirror ball and a glass ball (a denoiser sees through
    both), a rough glossy block (diffuse-like) and the lamp (its light is its albedo)."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    block = bpy.data.objects["Block"]
    block.data.materials[0] = shader("Rough Metal", "ShaderNodeBsdfGlossy", (0.9, 0.6, 0.3),
                                     Roughness=0.5)
    mirror_and_glass_balls(1.2, (-2.6, 1.5, -3.8), (2.4, 0.0, -3.8), (0.9, 0.8, 0.7))
    layer = scene.view_layers[0]
    layer.relativistic.denoising_store_passes = True
    layer.cycles.denoising_store_passes = True
    d = tmpdir()
    names = ("Denoising Albedo", "Denoising Normal")
    got = {}
    for engine in ('RELATIVISTIC', 'CYCLES'):
        scene.render.engine = engine
        layer.update_render_passes()
        tree = harness.compositor_tree(scene)
        rl = tree.nodes.new("CompositorNodeRLayers")
        folder = os.path.join(d, engine.lower())
        out = harness.FileOutput(tree, folder)
        for name in names:
            out.add(rl.outputs[name], name.replace(" ", "_"))
        out.finish(rl.outputs["Image"])
        scene.relativistic.integrator, scene.relativistic.samples = 'PATH', 64
        scene.cycles.samples = 64
        scene.cycles.use_denoising = scene.cycles.use_adaptive_sampling = False
        render_to(os.path.join(folder, "image.exr"))
        got[engine] = [harness.read_image(out.path(folder, n.replace(" ", "_"),
                                                   scene.frame_current))[..., :3]
                       for n in names]
    (ours_a, ours_n), (cyc_a, cyc_n) = got['RELATIVISTIC'], got['CYCLES']
    da = np.abs(ours_a - cyc_a)
    dn = np.linalg.norm(ours_n - cyc_n, axis=2)
    print(f"denoising albedo: mean ours {ours_a.mean(axis=(0, 1))}, Cycles "
          f"{cyc_a.mean(axis=(0, 1))}; per pixel |difference| median {np.median(da):.4f}, "
          f"90th percentile {np.percentile(da, 90):.4f}; normal: median {np.median(dn):.4f}, "
          f"90th percentile {np.percentile(dn, 90):.4f}; mean normal ours "
          f"{ours_n.mean(axis=(0, 1))}, Cycles {cyc_n.mean(axis=(0, 1))}")
    keep = os.environ.get("REL_TEST_IMAGES")
    if keep:
        np.save(os.path.join(keep, "denoising.npy"), np.stack([ours_a, cyc_a, ours_n, cyc_n]))
    assert np.all(np.abs(ours_a.mean(axis=(0, 1)) - cyc_a.mean(axis=(0, 1))) <=
                  0.03 * cyc_a.mean(axis=(0, 1))), (ours_a.mean(axis=(0, 1)),
                                                    cyc_a.mean(axis=(0, 1)))
    assert np.median(da) < 0.01 and np.percentile(da, 90) < 0.05
    assert np.median(dn) < 0.01 and np.percentile(dn, 90) < 0.1


def test_denoise_node_reads_the_denoising_data():
    """Blender's Denoise node (in builds with Open Image Denoise: PyPI's, not Debian's) fed our
    Denoising Normal and Albedo: a 16-sample box with a checkered back wall comes much closer to
    the converged image, and closer than the node makes it from the image alone (which blurs
    the checks)."""
    scene = clear_scene(64, 48)
    scene.render.film_transparent = False
    cornell_box()
    checks = diffuse("Checks", (1.0, 1.0, 1.0))
    tex = checks.node_tree.nodes.new("ShaderNodeTexChecker")
    tex.inputs["Color1"].default_value = (0.9, 0.8, 0.2, 1.0)
    tex.inputs["Color2"].default_value = (0.1, 0.2, 0.7, 1.0)
    tex.inputs["Scale"].default_value = 12.0
    checks.node_tree.links.new(tex.outputs["Color"],
                               checks.node_tree.nodes["Diffuse BSDF"].inputs["Color"])
    bpy.data.objects["Back"].data.materials[0] = checks
    layer = scene.view_layers[0]
    layer.relativistic.denoising_store_passes = True
    layer.update_render_passes()
    tree = harness.compositor_tree(scene)
    rl = tree.nodes.new("CompositorNodeRLayers")
    d = tmpdir()
    out = harness.FileOutput(tree, d)
    guided, alone = tree.nodes.new("CompositorNodeDenoise"), tree.nodes.new("CompositorNodeDenoise")
    for node in (guided, alone):
        tree.links.new(rl.outputs["Image"], node.inputs["Image"])
    tree.links.new(rl.outputs["Denoising Normal"], guided.inputs["Normal"])
    tree.links.new(rl.outputs["Denoising Albedo"], guided.inputs["Albedo"])
    for name, socket in (("guided", guided.outputs[0]), ("alone", alone.outputs[0]),
                         ("noisy", rl.outputs["Image"])):
        out.add(socket, name)
    out.finish(rl.outputs["Image"])
    s = scene.relativistic
    s.integrator, s.max_bounces = 'PATH', 8
    images = {}
    for samples in (16, 1024):
        s.samples = samples
        render_to(os.path.join(d, f"image{samples}.exr"))
        for name in ("guided", "alone", "noisy"):
            images[name, samples] = harness.read_image(
                out.path(d, name, scene.frame_current))[..., :3]
        if samples == 16 and np.array_equal(images["alone", 16], images["noisy", 16]):
            harness.skip("this Blender's Denoise node denoises nothing (built without Open "
                         "Image Denoise)")
    reference = images["noisy", 1024]

    def error(name):
        a = images[name, 16]
        return float(np.mean((a - reference) ** 2 / (reference ** 2 + 1e-2)))
    e = {name: error(name) for name in ("noisy", "alone", "guided")}
    print("relative MSE at 16 samples against 1024: " +
          ", ".join(f"{name} {v:.3g}" for name, v in e.items()))
    assert e["guided"] < e["noisy"] / 3, e
    assert e["guided"] < 0.7 * e["alone"], e


def lamp_box(light_type, height=4.5):
    """The diffuse box without its emissive quad, lit by a Blender light under the ceiling (its
    centre at `height`; the ceiling is at 5)."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    bpy.data.objects.remove(bpy.data.objects["Lamp"])
    data = bpy.data.lights.new("Light", light_type)
    data.energy = 400.0 if light_type == 'AREA' else 300.0
    data.color = (1.0, 0.9, 0.8)
    if light_type == 'AREA':
        data.shape, data.size, data.size_y = 'RECTANGLE', 3.0, 2.0
    else:
        data.shadow_soft_size = 0.3
    if light_type == 'SPOT':
        data.energy, data.spot_size, data.spot_blend = 800.0, 1.2, 0.3
    light = bpy.data.objects.new("Light", data)
    light.location = (0.5, 0.5, height)
    light.rotation_euler = (0.2, 0.1, 0.0)
    light.scale = (1.2, 0.9, 1.0)
    scene.collection.objects.link(light)
    # Look down at the floor and the block, away from the light itself.
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, 1.0), (1.0, 0.0, 0.0)
    return scene


def render_ours_and_cycles(scene, samples, bounces, channels=3):
    """The scene path traced by us and by Cycles with the same samples and bounces, Cycles
    unbiased (no denoising, adaptive sampling, clamping or glossy blur; caustics on): RGB of
    both (RGBA with channels=4)."""
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', samples, bounces
    d = tmpdir()
    ours = render_to(os.path.join(d, "ours.exr"))[..., :channels]
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.samples = samples
    c.use_denoising = c.use_adaptive_sampling = False
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = bounces
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0  # no glossy regularisation: the unbiased result
    c.caustics_reflective = c.caustics_refractive = True
    return ours, render_to(os.path.join(d, "cycles.exr"))[..., :channels]


def compare_with_cycles(scene, samples, label, block=6, median_tol=0.05, p90_tol=0.12):
    ours, theirs = render_ours_and_cycles(scene, samples, 12)
    keep = os.environ.get("REL_TEST_IMAGES")
    if keep:  # for looking at a failure: both images
        np.save(os.path.join(keep, label.replace(" ", "_") + ".npy"), np.stack([ours, theirs]))

    def blocks(img):
        h, w = img.shape[0] // block, img.shape[1] // block
        return img.reshape(h, block, w, block, 3).mean(axis=(1, 3))
    rel = np.abs(blocks(ours) - blocks(theirs)) / np.maximum(blocks(theirs), 1e-2)
    mean_ours, mean_theirs = ours.mean(axis=(0, 1)), theirs.mean(axis=(0, 1))
    print(f"{label}: mean ours {mean_ours}, Cycles {mean_theirs}; block relative difference "
          f"median {np.median(rel):.3f}, 90th percentile {np.percentile(rel, 90):.3f}")
    assert np.all(np.abs(mean_ours - mean_theirs) <= 0.03 * mean_theirs), (mean_ours, mean_theirs)
    assert np.median(rel) < median_tol and np.percentile(rel, 90) < p90_tol, rel
    return ours, theirs


def test_area_light_converges_to_cycles():
    """A rectangular area light (scaled, tilted), in Blender's watts, against Cycles."""
    compare_with_cycles(lamp_box('AREA'), 256, "area light")


def test_area_light_spread_converges_to_cycles():
    """An area light of spread 50 degrees (a soft box with a grid): its light narrows to a
    patch under it, the power kept, as in Cycles."""
    scene = lamp_box('AREA')
    bpy.data.lights["Light"].spread = math.radians(50.0)
    compare_with_cycles(scene, 256, "area light spread 50")


def test_translucent_converges_to_cycles():
    """A Translucent BSDF (Lambertian transmission): tilted panes in front of the camera, a
    sky behind them brighter on one side than the other (an environment image), and a white
    floor under them: the light through them, and their shadows, as in Cycles."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    img = bpy.data.images.new("Half sky", 16, 8, float_buffer=True)
    img.colorspace_settings.name = harness.LINEAR
    px = np.ones((8, 16, 4), np.float32)
    u = np.linspace(0.0, 1.0, 16)[None, :]
    px[..., 0] = 0.2 + 1.5 * u
    px[..., 1] = 0.3 + 0.8 * u
    px[..., 2] = 1.2 - 0.8 * u
    img.pixels.foreach_set(px.reshape(-1))
    world = sky(scene, "Half", (1.0, 1.0, 1.0))
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = img
    world.node_tree.links.new(env.outputs["Color"], world.node_tree.nodes["Background"].inputs["Color"])
    mat = shader("Translucent", "ShaderNodeBsdfTranslucent", (0.9, 0.6, 0.3))
    for i, x in enumerate((-1.6, 1.6)):
        pane = quad(f"Pane {i}", [(-1.2, 0, -1.2), (1.2, 0, -1.2), (1.2, 0, 1.2), (-1.2, 0, 1.2)],
                    mat)
        pane.location = (x, 0.0, 0.5)
        pane.rotation_euler = (0.3, 0.0, 0.5 - i)
    quad("Floor", [(-8, -8, -1), (8, -8, -1), (8, 8, -1), (-8, 8, -1)], diffuse("White", (0.7,) * 3))
    add_camera(location=(0.0, -7.0, 1.0), rotation=(1.45, 0.0, 0.0))
    compare_with_cycles(scene, 256, "translucent")


def test_translucent_pane_under_an_area_light_converges_to_cycles():
    """A translucent pane between the area light and the floor: the light found through it by
    bouncing alone (a translucent closure is not light-sampled) equals Cycles' (it was 4% too
    bright while a ray going on beyond a light could meet the same triangle again)."""
    scene = lamp_box('AREA')
    mat = shader("Translucent", "ShaderNodeBsdfTranslucent", (0.9, 0.6, 0.3))
    quad("Pane", [(-2.0, -1.0, 2.0), (2.5, -1.0, 2.0), (2.5, 3.0, 2.0), (-2.0, 3.0, 2.0)], mat)
    compare_with_cycles(scene, 512, "translucent pane")


def test_point_light_converges_to_cycles():
    """A point light with a radius, in Blender's watts, against Cycles. The engine's point light
    is a sphere of that radius (a shape every frame agrees on); Cycles 3.4's is a disk turned
    towards each shading point, which near the light subtends less (by 40% at 0.5 units from a
    0.3 sphere), so the light hangs 2 units below the ceiling, where the two agree."""
    compare_with_cycles(lamp_box('POINT', height=3.0), 256, "point light")


def test_spot_light_converges_to_cycles():
    """A spot light (cone and blend) pointing down, against Cycles."""
    compare_with_cycles(lamp_box('SPOT'), 256, "spot light")


def test_unnormalized_lights_converge_to_cycles():
    """Blender 4.x: lights with Normalize off (their power not divided by their area) and with
    an Exposure, against that release's Cycles: the lamp box's scaled area light and a point
    light of radius 0.3 beside it, one render."""
    scene = lamp_box('AREA')
    if "normalize" not in bpy.types.Light.bl_rna.properties:
        harness.skip("Normalize and Exposure are lights' settings from Blender 4.x")
    area = bpy.data.lights["Light"]
    area.normalize, area.energy, area.exposure = False, 40.0, 1.0
    point = bpy.data.objects.new("Bulb", bpy.data.lights.new("Bulb", 'POINT'))
    point.data.energy, point.data.shadow_soft_size, point.data.normalize = 60.0, 0.3, False
    point.location = (-2.5, 1.0, 2.0)
    scene.collection.objects.link(point)
    compare_with_cycles(scene, 192, "unnormalized lights")


def rough_glossy_floor(distribution, label, **tolerances):
    """A rough glossy floor (roughness 0.3) of the distribution reflecting an area light,
    against Cycles (with Cycles' Filter Glossy off, which would otherwise bias it)."""
    scene = lamp_box('AREA')
    mat = shader("Glossy Floor", "ShaderNodeBsdfGlossy", (0.8, 0.8, 0.8), Roughness=0.3)
    mat.node_tree.nodes["Glossy BSDF"].distribution = distribution
    bpy.data.objects["Floor"].data.materials[0] = mat
    # Look along the floor towards the light's reflection.
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, -2.0), (1.45, 0.0, 0.0)
    return compare_with_cycles(scene, 512, label, block=4, **tolerances)


def test_rough_glossy_converges_to_cycles():
    """GGX: the highlight's size and falloff follow the microfacet lobe."""
    rough_glossy_floor('GGX', "rough glossy")


def test_beckmann_glossy_converges_to_cycles():
    """Beckmann's distribution, block by block against that release's Cycles: 90th percentile
    3.3-4.0% at 512 samples (rendered as GGX, whose tail is longer: 14%)."""
    rough_glossy_floor('BECKMANN', "beckmann glossy", p90_tol=0.07)


def mixed(name, first, second, fac=0.5):
    """A material mixing two shader nodes: (kind, colour, inputs) each."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out, mix = nodes.new("ShaderNodeOutputMaterial"), nodes.new("ShaderNodeMixShader")
    mix.inputs["Fac"].default_value = fac
    made = []
    for socket, (kind, color, inputs) in ((1, first), (2, second)):
        node = nodes.new(kind)
        node.inputs["Color"].default_value = (*color, 1.0)
        for key, value in inputs.items():
            node.inputs[key].default_value = value
        if kind == "ShaderNodeBsdfGlossy":
            node.distribution = 'GGX'
        mat.node_tree.links.new(node.outputs[0], mix.inputs[socket])
        made.append(node)
    mat.node_tree.links.new(mix.outputs[0], out.inputs["Surface"])
    return mat, made


def test_mix_shader_keeps_both_closures():
    """A Mix shader keeps both sides' closures: a floor half sharp (GGX roughness 0.1), half
    broad (roughness 0.6) glossy, and a block mixing a checker-textured Diffuse BSDF with a
    Glossy one, against Cycles. Merged into one lobe (one roughness, as the export did before:
    that of the stronger side, here the first) the floor's highlight is wrong, which the same
    comparison must see; and a texture inside a Mix used to turn the block grey."""
    scene = lamp_box('AREA')
    floor, _ = mixed("Two Glossy", ("ShaderNodeBsdfGlossy", (0.8, 0.8, 0.8), {"Roughness": 0.1}),
                     ("ShaderNodeBsdfGlossy", (0.8, 0.8, 0.8), {"Roughness": 0.6}))
    bpy.data.objects["Floor"].data.materials[0] = floor
    block, (dif, _) = mixed("Checker and Glossy",
                            ("ShaderNodeBsdfDiffuse", (1.0, 1.0, 1.0), {}),
                            ("ShaderNodeBsdfGlossy", (0.9, 0.9, 0.9), {"Roughness": 0.3}),
                            fac=0.3)
    tex = block.node_tree.nodes.new("ShaderNodeTexChecker")
    tex.inputs["Color1"].default_value = (0.9, 0.8, 0.2, 1.0)
    tex.inputs["Color2"].default_value = (0.1, 0.2, 0.7, 1.0)
    tex.inputs["Scale"].default_value = 3.0
    block.node_tree.links.new(tex.outputs["Color"], dif.inputs["Color"])
    bpy.data.objects["Block"].data.materials[0] = block
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, -2.0), (1.45, 0.0, 0.0)
    ours, theirs = render_ours_and_cycles(scene, 512, 12)
    # The same floor as one merged lobe, rendered by us only.
    merged = shader("Merged Glossy", "ShaderNodeBsdfGlossy", (0.8, 0.8, 0.8), Roughness=0.1)
    merged.node_tree.nodes["Glossy BSDF"].distribution = 'GGX'
    bpy.data.objects["Floor"].data.materials[0] = merged
    scene.render.engine = 'RELATIVISTIC'
    one_lobe = render_to(os.path.join(tmpdir(), "merged.exr"))[..., :3]

    def blocks(img, b=4):
        h, w = img.shape[0] // b, img.shape[1] // b
        return img.reshape(h, b, w, b, 3).mean(axis=(1, 3))
    def difference(img):
        rel = np.abs(blocks(img) - blocks(theirs)) / np.maximum(blocks(theirs), 1e-2)
        return np.median(rel), np.percentile(rel, 90)
    kept, lost = difference(ours), difference(one_lobe)
    print(f"mix shader: block relative difference to Cycles, closures kept: median {kept[0]:.3f}, "
          f"90th percentile {kept[1]:.3f}; merged into one lobe: median {lost[0]:.3f}, "
          f"90th percentile {lost[1]:.3f}")
    mean_ours, mean_theirs = ours.mean(axis=(0, 1)), theirs.mean(axis=(0, 1))
    assert np.all(np.abs(mean_ours - mean_theirs) <= 0.03 * mean_theirs), (mean_ours, mean_theirs)
    assert kept[0] < 0.05 and kept[1] < 0.12, kept
    assert lost[1] > 2.0 * kept[1], (kept, lost)


def test_checker_texture_matches_cycles():
    """A Checker Texture (generated coordinates, scale 5) feeding a Diffuse BSDF on the floor and
    on a rotated, scaled cube: at rest the pattern and its shading equal Cycles'."""
    scene = lamp_box('AREA')
    mat = shader("Checker", "ShaderNodeBsdfDiffuse", (1, 1, 1))
    tex = mat.node_tree.nodes.new("ShaderNodeTexChecker")
    tex.inputs["Color1"].default_value = (0.9, 0.8, 0.2, 1.0)
    tex.inputs["Color2"].default_value = (0.1, 0.2, 0.7, 1.0)
    tex.inputs["Scale"].default_value = 5.0
    mat.node_tree.links.new(tex.outputs["Color"], mat.node_tree.nodes["Diffuse BSDF"].inputs["Color"])
    block = bpy.data.objects["Block"]
    block.data.materials[0] = mat
    block.rotation_euler = (0.0, 0.0, 0.4)
    block.scale = (1.3, 1.0, 0.9)
    bpy.data.objects["Floor"].data.materials[0] = mat  # large cells, well resolved
    compare_with_cycles(scene, 256, "checker texture", block=4)


def image_texture_case(float_buffer, label):
    scene = lamp_box('AREA')
    rng = np.random.default_rng(4)
    img = bpy.data.images.new("Noise", 8, 6, float_buffer=float_buffer)
    img.colorspace_settings.name = harness.LINEAR if float_buffer else 'sRGB'
    px = np.ones((6, 8, 4), np.float32)
    px[..., :3] = rng.uniform(0.05, 0.9, (6, 8, 3))
    img.pixels.foreach_set(px.reshape(-1))
    mat = shader("Textured", "ShaderNodeBsdfDiffuse", (1, 1, 1))
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = img
    mat.node_tree.links.new(tex.outputs["Color"], mat.node_tree.nodes["Diffuse BSDF"].inputs["Color"])
    floor = bpy.data.objects["Floor"]
    floor.data.materials[0] = mat
    uv = floor.data.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", [0.1, 0.2, 2.1, 0.2, 2.1, 2.2, 0.1, 2.2])
    compare_with_cycles(scene, 256, label, block=4)


def test_image_texture_matches_cycles():
    """An Image Texture (a float image of 8 x 6 random colours, linear interpolation, repeat,
    UVs covering the floor twice) feeding a Diffuse BSDF: the texture's placement, filtering and
    shading equal Cycles'."""
    image_texture_case(True, "float image texture")


def test_srgb_image_texture_matches_cycles():
    """The same with an 8-bit sRGB image, decoded to scene-linear as Cycles decodes it."""
    image_texture_case(False, "sRGB image texture")


def test_environment_texture_converges_to_cycles():
    """An equirectangular Environment Texture lighting an open box (no ceiling, no lamp): the
    mapping of directions to the image, and the light it gives, equal Cycles'."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    for name in ("Lamp", "Ceiling"):
        bpy.data.objects.remove(bpy.data.objects[name])
    img = bpy.data.images.new("Sky", 16, 8, float_buffer=True)
    img.colorspace_settings.name = harness.LINEAR
    v = np.linspace(0.0, 1.0, 8)[:, None, None]
    u = np.linspace(0.0, 1.0, 16)[None, :, None]
    px = np.ones((8, 16, 4), np.float32)
    px[..., :3] = 0.2 + 2.0 * v * np.concatenate([u, 1.0 - u, 0.5 + 0.0 * u], axis=2)
    img.pixels.foreach_set(px.reshape(-1))
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    scene.world = world
    tree = world.node_tree
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = img
    tree.links.new(env.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    tree.nodes["Background"].inputs["Strength"].default_value = 1.5
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, 1.0), (1.0, 0.0, 0.0)
    compare_with_cycles(scene, 256, "environment texture")


def test_transparency_converges_to_cycles():
    """A tinted Transparent BSDF pane and a Principled block at alpha 0.4 between the camera and
    the walls, against Cycles."""
    scene = lamp_box('AREA')
    pane = quad("Pane", [(-2.0, -2.5, -4.5), (1.0, -2.5, -4.5), (1.0, -2.5, -1.0),
                         (-2.0, -2.5, -1.0)],
                shader("Tint", "ShaderNodeBsdfTransparent", (0.9, 0.5, 0.3)))
    block = bpy.data.objects["Block"]
    mat = bpy.data.materials.new("Faded")
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.2, 0.6, 0.9, 1.0)
    bsdf.inputs["Alpha"].default_value = 0.4
    harness.principled_input(bsdf, "Specular").default_value = 0.0
    block.data.materials[0] = mat
    scene.cycles.transparent_max_bounces = scene.relativistic.transparent_max_bounces = 12
    compare_with_cycles(scene, 256, "transparency")
    assert pane.name == "Pane"


def test_transparent_film_alpha_matches_cycles():
    """On a transparent film, a tinted Transparent BSDF pane and a plate that mixes Diffuse 0.4
    with Transparent 0.6, in front of an empty sky and lit by a sun through the pane, leave the
    pixels behind them partly uncovered, and light reaches the plate through the pane: alpha and
    colour against Cycles. (A Mix of a Diffuse BSDF, so that only transparency is under test
    here; the Principled BSDF has its own test.)"""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = True
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    sun.data.energy = 3.0
    sun.rotation_euler = (0.4, 0.2, 0.0)
    scene.collection.objects.link(sun)
    quad("Pane", [(-1.5, -1.0, -4.0), (0.3, -1.0, -4.0), (0.3, 1.0, -4.0), (-1.5, 1.0, -4.0)],
         shader("Tint", "ShaderNodeBsdfTransparent", (0.9, 0.5, 0.3)))
    mat = bpy.data.materials.new("Faded")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out, mix = nodes.new("ShaderNodeOutputMaterial"), nodes.new("ShaderNodeMixShader")
    dif, tra = nodes.new("ShaderNodeBsdfDiffuse"), nodes.new("ShaderNodeBsdfTransparent")
    dif.inputs["Color"].default_value = (0.2, 0.6, 0.9, 1.0)
    mix.inputs["Fac"].default_value = 0.6
    links = mat.node_tree.links
    links.new(dif.outputs[0], mix.inputs[1])
    links.new(tra.outputs[0], mix.inputs[2])
    links.new(mix.outputs[0], out.inputs["Surface"])
    quad("Plate", [(-0.5, -0.8, -6.0), (1.8, -0.8, -6.0), (1.8, 0.9, -6.0), (-0.5, 0.9, -6.0)],
         mat)
    add_camera(lens=30.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 512, 8
    d = tmpdir()
    ours = render_to(os.path.join(d, "ours.exr"))
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.samples = 512
    c.use_denoising = c.use_adaptive_sampling = False
    c.max_bounces = c.transparent_max_bounces = 8

    def blocks(img):
        return img.reshape(6, 6, 8, 6).mean(axis=(1, 3))
    theirs = render_to(os.path.join(d, "cycles.exr"))
    for ch, name in ((3, "alpha"), (0, "red"), (1, "green"), (2, "blue")):
        a, b = ours[..., ch], theirs[..., ch]
        worst = np.abs(blocks(a) - blocks(b)).max()
        print(f"transparent film {name}: ours {a.mean():.4f}, Cycles {b.mean():.4f}, largest "
              f"6x6 block difference {worst:.4f}")
        assert abs(a.mean() - b.mean()) <= 0.02 * b.mean() + 2e-4, (name, a.mean(), b.mean())
        assert worst < 0.03, (name, worst)


def test_sun_converges_to_cycles():
    """A sun (angle 5 degrees, strength in W/m^2) shining into an open box, against Cycles."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    for name in ("Lamp", "Ceiling"):
        bpy.data.objects.remove(bpy.data.objects[name])
    data = bpy.data.lights.new("Sun", 'SUN')
    data.energy, data.angle, data.color = 3.0, 0.0873, (1.0, 0.95, 0.9)
    sun = bpy.data.objects.new("Sun", data)
    sun.rotation_euler = (0.35, -0.25, 0.0)
    scene.collection.objects.link(sun)
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, 1.0), (1.0, 0.0, 0.0)
    compare_with_cycles(scene, 256, "sun")


def test_principled_converges_to_cycles():
    """Three Principled BSDF spheres under a sun and a grey sky, against Cycles: the default
    material (roughness 0.5, Specular 0.5), a shiny dielectric (roughness 0.2, Specular 1) and
    a metal (roughness 0.35). The specular lobe blends towards white at grazing by Fresnel, as
    Cycles' does, and the diffuse lobe is Burley's: with a Lambertian diffuse and no dielectric
    specular (as before) the spheres came out 4-14% darker than Cycles'. (On 4.0+ the same
    inputs of the Principled BSDF v2: a specular layer over a Lambertian diffuse.)"""
    principled_spheres_against_cycles(
        (("Default", -2.3, {"Base Color": (0.5, 0.2, 0.1, 1.0)}),
         ("Shiny", 0.0, {"Base Color": (0.1, 0.3, 0.6, 1.0), "Roughness": 0.2,
                         "Specular": 1.0}),
         ("Metal", 2.3, {"Base Color": (0.9, 0.6, 0.3, 1.0), "Metallic": 1.0,
                         "Roughness": 0.35})))


def test_principled_v2_coat_converges_to_cycles():
    """Blender 4.0+: the Principled BSDF v2's clear coat, a dielectric layer over everything
    beneath it, against that release's Cycles: a coated rough red dielectric, a coated rough
    metal, and a dielectric whose Specular IOR Level is 1 (twice the IOR's reflectance)."""
    if harness.VERSION < (4, 0, 0):
        harness.skip("the Principled BSDF v2 (coat weight) is Blender 4.0's")
    principled_spheres_against_cycles(
        (("Coated", -2.3, {"Base Color": (0.6, 0.1, 0.1, 1.0), "Roughness": 0.6,
                           "Coat Weight": 1.0, "Coat Roughness": 0.15}),
         ("Coated Metal", 0.0, {"Base Color": (0.5, 0.5, 0.55, 1.0), "Metallic": 1.0,
                                "Roughness": 0.5, "Coat Weight": 0.7, "Coat Roughness": 0.2}),
         ("Level 1", 2.3, {"Base Color": (0.2, 0.5, 0.2, 1.0), "Roughness": 0.3,
                           "Specular IOR Level": 1.0})))


def test_principled_v2_sheen_converges_to_cycles():
    """Blender 4.0+: the Principled BSDF v2's microfiber sheen, a layer of fibres over all the
    rest (which keeps what the sheen does not reflect), against that release's Cycles: a dark
    red cloth under a white sheen, a sheen alone over black (no specular) and a rough orange
    sheen over a blue coated dielectric. Our fit of the fibre layer is our own
    (tools/sheen_ltc.c), made independently of Cycles' table."""
    if harness.VERSION < (4, 0, 0):
        harness.skip("the Principled BSDF v2 (microfiber sheen) is Blender 4.0's")
    principled_spheres_against_cycles(
        (("Cloth", -2.3, {"Base Color": (0.3, 0.02, 0.02, 1.0), "Roughness": 0.8,
                          "Sheen Weight": 1.0, "Sheen Roughness": 0.5}),
         ("Sheen Alone", 0.0, {"Base Color": (0.0, 0.0, 0.0, 1.0), "Specular IOR Level": 0.0,
                               "Sheen Weight": 1.0, "Sheen Roughness": 0.3}),
         ("Coated Sheen", 2.3, {"Base Color": (0.1, 0.2, 0.6, 1.0), "Roughness": 0.4,
                                "Coat Weight": 0.5, "Sheen Weight": 0.8,
                                "Sheen Roughness": 0.9,
                                "Sheen Tint": (1.0, 0.6, 0.2, 1.0)})))


def test_sheen_bsdf_converges_to_cycles():
    """Blender 4.0+: the Sheen BSDF node (Microfiber) alone on a ball that fills the view, under
    a sun and a grey sky, against that release's Cycles block by block: the sheen's glow rises
    towards the ball's rim, so the blocks from its middle to its edge test the lobe's shape
    against the viewer's angle, not only its mean."""
    if harness.VERSION < (4, 0, 0):
        harness.skip("the Sheen BSDF node is Blender 4.0's")
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    sky(scene, "Grey Sky", (0.6, 0.6, 0.6))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, location=(0.0, 0.0, 0.0), segments=64,
                                         ring_count=32)
    bpy.ops.object.shade_smooth()
    mat = shader("Velvet", "ShaderNodeBsdfSheen", (0.9, 0.7, 0.5), Roughness=0.4)
    assert mat.node_tree.nodes["Sheen BSDF"].distribution == 'MICROFIBER'  # (the default)
    bpy.context.object.data.materials.append(mat)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    sun.data.energy = 4.0
    sun.rotation_euler = (0.9, -0.5, 0.0)
    scene.collection.objects.link(sun)
    add_camera(location=(0.0, -3.2, 0.0), rotation=(math.radians(90.0), 0.0, 0.0), lens=40.0)
    compare_with_cycles(scene, 512, "sheen bsdf", median_tol=0.02, p90_tol=0.05)


def test_principled_clearcoat_and_subsurface_converge_to_cycles():
    """Blender 3.x: the Principled BSDF's clear coat (Berry's microfacets of index 1.5 added on
    top, a quarter of Clearcoat strong) over a rough red dielectric and over a rough metal, and
    Subsurface of a tiny radius (rendered as diffuse reflection of the colour Cycles mixes for
    it), against Cycles 3.4. Cycles 3.x draws clear-coat directions from GGX's visible normals
    but weighs them as Berry's, so its coat reflects a little more than the model it evaluates
    integrates to (alone over black, 4% more of this sky at coat roughness 0.1); ours
    integrates the model (bsdf.white_furnace), and the spheres stay within 3%."""
    if harness.VERSION >= (4, 0, 0):
        harness.skip("the Principled BSDF v1's Clearcoat and Subsurface are Blender 3.x's")
    principled_spheres_against_cycles(
        (("Clearcoat", -2.3, {"Base Color": (0.6, 0.1, 0.1, 1.0), "Roughness": 0.6,
                              "Clearcoat": 1.0, "Clearcoat Roughness": 0.1}),
         ("Coated Metal", 0.0, {"Base Color": (0.5, 0.5, 0.55, 1.0), "Metallic": 1.0,
                                "Roughness": 0.5, "Clearcoat": 0.7,
                                "Clearcoat Roughness": 0.2}),
         ("Subsurface", 2.3, {"Base Color": (0.7, 0.6, 0.5, 1.0), "Subsurface": 0.6,
                              "Subsurface Color": (0.9, 0.2, 0.1, 1.0),
                              "Subsurface Radius": (0.002, 0.001, 0.001)})))


def test_principled_sheen_converges_to_cycles():
    """Blender 3.x: the Principled BSDF's sheen (Burley's grazing lobe, white tinted towards the
    base colour's hue by Sheen Tint) on a dark red cloth, on a black one without specular (the
    sheen alone) and under a half-metal, against Cycles 3.4."""
    if harness.VERSION >= (4, 0, 0):
        harness.skip("the Principled BSDF v1's Sheen is Blender 3.x's")
    principled_spheres_against_cycles(
        (("Cloth", -2.3, {"Base Color": (0.3, 0.02, 0.02, 1.0), "Roughness": 0.8,
                          "Sheen": 1.0, "Sheen Tint": 0.5}),
         ("Sheen Alone", 0.0, {"Base Color": (0.0, 0.0, 0.0, 1.0), "Specular": 0.0,
                               "Sheen": 1.0, "Sheen Tint": 0.0}),
         ("Half Metal", 2.3, {"Base Color": (0.2, 0.4, 0.7, 1.0), "Metallic": 0.5,
                              "Roughness": 0.4, "Sheen": 0.8, "Sheen Tint": 1.0})))


def anisotropic_ball(make_material, label):
    """A smooth ball of the material make_material() makes (after the scene is cleared) lit by a
    small lamp before a dim sky, compared block by block with Cycles: its highlight's shape and
    stretch."""
    import math
    from harness import add_uv_sphere
    scene = clear_scene(48, 48)
    scene.render.film_transparent = False
    sky(scene, "Dim Sky", (0.05, 0.05, 0.05))
    ball = add_uv_sphere("Brushed Ball", 1.0, (0.0, 0.0, 0.0), segments=64)
    for poly in ball.data.polygons:
        poly.use_smooth = True
    ball.data.materials[0] = make_material()
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", 'POINT'))
    lamp.data.energy, lamp.data.shadow_soft_size = 200.0, 0.1
    lamp.location = (1.5, -3.0, 2.5)
    scene.collection.objects.link(lamp)
    add_camera(location=(0.0, -3.6, 0.6), rotation=(math.radians(80.0), 0.0, 0.0), lens=45.0)
    compare_with_cycles(scene, 256, label, block=4, median_tol=0.03, p90_tol=0.06)


def test_principled_anisotropy_converges_to_cycles():
    """The Principled BSDF's Anisotropic (with its rotation) about Blender's default tangent,
    radial about the object's Z axis, against that release's Cycles: the highlight of a small
    lamp on a brushed metal ball is drawn out across the tangent (rendered isotropic, the
    blocks' 90th percentile is 0.37, against 0.005 as it is); then the shading of three balls
    (a brushed metal, a dielectric whose tangent is turned a quarter turn, and a rougher metal
    stretched the least) under a sun and a sky."""
    def brushed():
        mat = bpy.data.materials.new("Brushed")
        mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        for key, value in {"Base Color": (0.9, 0.7, 0.5, 1.0), "Metallic": 1.0,
                           "Roughness": 0.3, "Anisotropic": 0.9,
                           "Anisotropic Rotation": 0.1}.items():
            harness.principled_input(bsdf, key).default_value = value
        return mat
    anisotropic_ball(brushed, "anisotropic highlight")
    principled_spheres_against_cycles(
        (("Brushed", -2.3, {"Base Color": (0.9, 0.7, 0.5, 1.0), "Metallic": 1.0,
                            "Roughness": 0.35, "Anisotropic": 0.9}),
         ("Turned", 0.0, {"Base Color": (0.1, 0.2, 0.5, 1.0), "Roughness": 0.3,
                          "Specular": 1.0, "Anisotropic": 0.7, "Anisotropic Rotation": 0.25}),
         ("Slight", 2.3, {"Base Color": (0.6, 0.6, 0.6, 1.0), "Metallic": 1.0,
                          "Roughness": 0.6, "Anisotropic": 0.3})))


def test_anisotropic_glossy_converges_to_cycles():
    """A glossy BSDF's Anisotropy and Rotation (3.x: the Anisotropic BSDF; 4.x: the Glossy
    BSDF's), stretched along the tangent (negative) and across it, against that release's
    Cycles."""
    kind = "ShaderNodeBsdfAnisotropic" if harness.VERSION < (4, 0, 0) else "ShaderNodeBsdfGlossy"

    def glossy():
        mat = shader("Anisotropic Glossy", kind, (0.8, 0.8, 0.85), Roughness=0.3,
                     Anisotropy=-0.7, Rotation=0.15)
        mat.node_tree.nodes[-1].distribution = 'GGX'
        return mat
    anisotropic_ball(glossy, "anisotropic glossy")


def test_principled_transmission_converges_to_cycles():
    """Blender 3.x: the Principled BSDF's transmission as Cycles 3.x splits it with GGX (a
    Fresnel-weighted reflection and a refraction of its own Transmission Roughness): a frosted
    ball (Transmission Roughness 0.5), a clear one and a half-transmitting tinted one, against
    Cycles 3.4, in the balls' middles (clear 0.05%, tinted 1.3%, frosted 2% darker). Not the
    image's mean: the sun's caustics the balls cast on the floor are found by bouncing alone
    here, and their fireflies leave the mean 5% high at these samples."""
    if harness.VERSION >= (4, 0, 0):
        harness.skip("Transmission Roughness is the Principled BSDF v1's (Blender 3.x)")
    principled_spheres_against_cycles(
        (("Frosted", -2.3, {"Base Color": (0.9, 0.95, 1.0, 1.0), "Transmission": 1.0,
                            "Roughness": 0.1, "Transmission Roughness": 0.5}),
         ("Clear", 0.0, {"Base Color": (1.0, 1.0, 1.0, 1.0), "Transmission": 1.0,
                         "Roughness": 0.0}),
         ("Tinted", 2.3, {"Base Color": (0.8, 0.5, 0.3, 1.0), "Transmission": 0.5,
                          "Roughness": 0.3, "Transmission Roughness": 0.2})),
        whole_image=False)


def test_principled_v2_thin_film_converges_to_cycles():
    """Blender 4.2+: a thin film (300 and 500 nm, index 1.33) on a smooth black dielectric
    sphere under a white sky, against that release's Cycles: the interference colours of the
    reflection, averaged over rings of the sphere's image (from normal incidence out to 60
    degrees), within 8% of Cycles' (whose RGB evaluation approximates the spectral sum the
    engine computes; measured: 0.2-6% apart). With spectral transport the film is evaluated at
    each path's wavelengths, and the colours are the RGB evaluation's within 1%."""
    if harness.VERSION < (4, 2, 0):
        harness.skip("the Principled BSDF's Thin Film is Blender 4.2's")
    for thickness in (300.0, 500.0):
        scene = clear_scene(48, 48)
        scene.render.film_transparent = False
        sky(scene, "White Sky", (1.0, 1.0, 1.0))
        bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, segments=128, ring_count=64)
        bpy.ops.object.shade_smooth()
        mat = bpy.data.materials.new("Bubble")
        mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        for key, value in (("Base Color", (0.0, 0.0, 0.0, 1.0)), ("Roughness", 0.0),
                           ("IOR", 1.5), ("Thin Film Thickness", thickness),
                           ("Thin Film IOR", 1.33)):
            bsdf.inputs[key].default_value = value
        bpy.context.object.data.materials.append(mat)
        add_camera(location=(0.0, 0.0, 5.0), ortho_scale=2.0)
        ours, theirs = render_ours_and_cycles(scene, 32, 1)
        n = ours.shape[0]
        yy, xx = np.mgrid[0:n, 0:n]
        r = np.hypot((xx + 0.5) / n * 2 - 1, (yy + 0.5) / n * 2 - 1)
        for lo, hi in ((0.0, 0.3), (0.3, 0.6), (0.6, 0.87)):
            ring = (r >= lo) & (r < hi)
            a, b = ours[ring].mean(axis=0), theirs[ring].mean(axis=0)
            print(f"thin film {thickness:.0f} nm, ring {lo}-{hi}: ours {a}, Cycles {b}")
            assert np.all(np.abs(a - b) <= 0.08 * b + 2e-3), (thickness, lo, a, b)
    # Spectral transport (something moves: a speck behind the camera) evaluates the film at
    # each path's own wavelengths; it gives the RGB evaluation's colours.
    speck = add_mesh_object("Speck", [(-0.1, -0.1, 0), (0.1, -0.1, 0), (0.1, 0.1, 0)],
                            [(0, 1, 2)], location=(0.0, 0.0, 20.0))
    speck["velocity"] = (0.3, 0.0, 0.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 64, 1
    s.doppler, s.searchlight, s.wavelengths = 'SPECTRAL', True, 8
    scene.render.engine = 'RELATIVISTIC'
    spectral = render_to(os.path.join(tmpdir(), "spectral.exr"))[..., :3]
    for lo, hi in ((0.0, 0.3), (0.3, 0.6), (0.6, 0.87)):
        ring = (r >= lo) & (r < hi)
        a, b = spectral[ring].mean(axis=0), ours[ring].mean(axis=0)
        print(f"thin film 500 nm, ring {lo}-{hi}: spectral {a}, RGB {b}")
        assert np.all(np.abs(a - b) <= 0.01 * b + 2e-4), (lo, a, b)


def principled_spheres_against_cycles(spheres, whole_image=True):
    """Three Principled spheres (name, x, inputs by their 3.x names or this release's) on a
    diffuse floor under a sun and a grey sky: each sphere's middle and (whole_image) the whole
    image within 3% and 2% of Cycles'."""
    import math
    scene = clear_scene(64, 48)
    scene.render.film_transparent = False
    sky(scene, "Grey Sky", (0.8, 0.8, 0.8))
    for name, x, inputs in spheres:
        bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, location=(x, 0.0, 0.0), segments=48,
                                             ring_count=24)
        bpy.ops.object.shade_smooth()
        mat = bpy.data.materials.new(name)
        mat.use_nodes = True
        for key, value in inputs.items():
            harness.principled_input(mat.node_tree.nodes["Principled BSDF"], key).default_value = value
        bpy.context.object.data.materials.append(mat)
    quad("Floor", [(-20, -20, -1), (20, -20, -1), (20, 20, -1), (-20, 20, -1)],
         diffuse("Floor", (0.5, 0.5, 0.5)))
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    sun.data.energy = 3.0
    sun.rotation_euler = (0.6, 0.3, 0.0)
    scene.collection.objects.link(sun)
    add_camera(location=(0.0, -8.0, 1.5), rotation=(math.radians(82.0), 0.0, 0.0), lens=30.0)
    ours, theirs = render_ours_and_cycles(scene, 384, 6)
    keep = os.environ.get("REL_TEST_IMAGES")
    if keep:  # for looking at a failure: both images
        np.save(os.path.join(keep, "principled_spheres.npy"), np.stack([ours, theirs]))
    # Squares inside each sphere's image (centres 15 pixels apart on the middle rows).
    for (name, _, _), x0 in zip(spheres, (13, 28, 43)):
        a, b = ours[20:28, x0:x0 + 8].mean(axis=(0, 1)), theirs[20:28, x0:x0 + 8].mean(axis=(0, 1))
        print(f"principled {name}: ours {a}, Cycles {b}")
        assert np.all(np.abs(a - b) <= 0.03 * b), (name, a, b)
    mean_ours, mean_theirs = ours.mean(axis=(0, 1)), theirs.mean(axis=(0, 1))
    print(f"principled: mean ours {mean_ours}, Cycles {mean_theirs}")
    if whole_image:
        assert np.all(np.abs(mean_ours - mean_theirs) <= 0.02 * mean_theirs), (mean_ours,
                                                                               mean_theirs)


def test_rough_glass_converges_to_cycles():
    """A rough glass ball (GGX, roughness 0.3) in front of a diffuse checker wall under a grey
    sky, against Cycles: what shows through it is the wall blurred by the microfacets, so blocks
    of its image match Cycles' where a smooth ball's sharp, inverted checkers would not (median
    block difference 55% when the ball is rendered smooth). The wall is flat along y with an
    even checker scale: its generated y coordinate must be Blender's 0.5, or every cell's
    colour flips."""
    import math
    scene = clear_scene(64, 48)
    scene.render.film_transparent = False
    sky(scene, "Grey Sky", (1.0, 1.0, 1.0))
    wall = diffuse("Checker Wall", (0.8, 0.8, 0.8))
    tex = wall.node_tree.nodes.new("ShaderNodeTexChecker")
    tex.inputs["Color1"].default_value = (0.9, 0.85, 0.8, 1.0)
    tex.inputs["Color2"].default_value = (0.05, 0.1, 0.2, 1.0)
    tex.inputs["Scale"].default_value = 4.0
    wall.node_tree.links.new(tex.outputs["Color"], wall.node_tree.nodes["Diffuse BSDF"].inputs["Color"])
    quad("Wall", [(-6, 3, -4), (6, 3, -4), (6, 3, 4), (-6, 3, 4)], wall)
    from harness import add_uv_sphere
    ball = add_uv_sphere("Rough Glass Ball", 1.6, (0.0, 0.0, 0.0), segments=48)
    ball.data.materials[0] = shader("Rough Glass", "ShaderNodeBsdfGlass", (1.0, 1.0, 1.0),
                                    Roughness=0.3, IOR=1.45)
    ball.data.materials[0].node_tree.nodes["Glass BSDF"].distribution = 'GGX'
    for poly in ball.data.polygons:
        poly.use_smooth = True
    add_camera(location=(0.0, -7.0, 0.0), rotation=(math.radians(90.0), 0.0, 0.0), lens=40.0)
    ours, theirs = render_ours_and_cycles(scene, 512, 12)
    # The ball's image: 4 x 4 blocks of its middle (the ball spans about 30 pixels).
    def blocks(img):
        return img[12:36, 20:44].reshape(6, 4, 6, 4, 3).mean(axis=(1, 3))
    rel = np.abs(blocks(ours) - blocks(theirs)) / np.maximum(blocks(theirs), 2e-2)
    mean_ours, mean_theirs = blocks(ours).mean(axis=(0, 1)), blocks(theirs).mean(axis=(0, 1))
    print(f"rough glass: mean ours {mean_ours}, Cycles {mean_theirs}; block relative difference "
          f"median {np.median(rel):.3f}, 90th percentile {np.percentile(rel, 90):.3f}")
    assert np.all(np.abs(mean_ours - mean_theirs) <= 0.04 * mean_theirs), (mean_ours, mean_theirs)
    assert np.median(rel) < 0.06 and np.percentile(rel, 90) < 0.15, rel


def test_refraction_and_holdout_converge_to_cycles():
    """Blender's Refraction BSDF (it only refracts: nothing reflected, nothing where light
    cannot leave), rough (GGX 0.3, tinted) and smooth, as balls before a checker wall under a
    white sky, and a Holdout mixed 0.6 with a Diffuse BSDF on a card before them (Cycles leaves
    0.6 of its pixels uncovered and black on an opaque film), seen through a Transparent pane
    with Max Bounces 0 (transparent passes are counted apart, as Cycles counts them): colour
    and alpha against Cycles."""
    import math
    from harness import add_uv_sphere
    scene = clear_scene(64, 48)
    scene.render.film_transparent = False
    sky(scene, "White Sky", (1.0, 1.0, 1.0))
    wall = diffuse("Checker Wall", (0.8, 0.8, 0.8))
    tex = wall.node_tree.nodes.new("ShaderNodeTexChecker")
    tex.inputs["Color1"].default_value = (0.9, 0.85, 0.8, 1.0)
    tex.inputs["Color2"].default_value = (0.05, 0.1, 0.2, 1.0)
    tex.inputs["Scale"].default_value = 4.0
    wall.node_tree.links.new(tex.outputs["Color"], wall.node_tree.nodes["Diffuse BSDF"].inputs["Color"])
    quad("Wall", [(-6, 3, -4), (6, 3, -4), (6, 3, 4), (-6, 3, 4)], wall)
    for name, x, rough in (("Rough Refraction", -1.4, 0.3), ("Sharp Refraction", 1.4, 0.0)):
        ball = add_uv_sphere(name, 1.2, (x, 0.0, 0.0), segments=48)
        mat = shader(name, "ShaderNodeBsdfRefraction", (0.9, 0.8, 1.0), Roughness=rough,
                     IOR=1.45)
        mat.node_tree.nodes["Refraction BSDF"].distribution = 'GGX'  # 0: sharp
        ball.data.materials[0] = mat
        for poly in ball.data.polygons:
            poly.use_smooth = True
    held = bpy.data.materials.new("Held")
    held.use_nodes = True
    nt = held.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out, mix = nt.nodes.new("ShaderNodeOutputMaterial"), nt.nodes.new("ShaderNodeMixShader")
    dif, hold = nt.nodes.new("ShaderNodeBsdfDiffuse"), nt.nodes.new("ShaderNodeHoldout")
    dif.inputs["Color"].default_value = (0.8, 0.3, 0.2, 1.0)
    mix.inputs["Fac"].default_value = 0.6
    nt.links.new(dif.outputs[0], mix.inputs[1])
    nt.links.new(hold.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], out.inputs["Surface"])
    quad("Card", [(-0.8, -2.0, -2.6), (0.8, -2.0, -2.6), (0.8, -2.0, -1.4), (-0.8, -2.0, -1.4)],
         held)
    quad("Pane", [(-3.0, -3.0, -3.5), (3.0, -3.0, -3.5), (3.0, -3.0, -0.5), (-3.0, -3.0, -0.5)],
         shader("Clear Pane", "ShaderNodeBsdfTransparent", (0.8, 0.8, 0.8)))
    add_camera(location=(0.0, -7.0, 0.0), rotation=(math.radians(90.0), 0.0, 0.0), lens=30.0)
    ours, theirs = render_ours_and_cycles(scene, 256, 12, channels=4)
    keep = os.environ.get("REL_TEST_IMAGES")
    if keep:  # for looking at a failure: both images
        np.save(os.path.join(keep, "refraction_and_holdout.npy"), np.stack([ours, theirs]))

    def blocks(img, c):
        return img[:, :, c].reshape(12, 4, 16, 4, len(c)).mean(axis=(1, 3))
    rel = np.abs(blocks(ours, [0, 1, 2]) - blocks(theirs, [0, 1, 2])) / \
        np.maximum(blocks(theirs, [0, 1, 2]), 2e-2)
    alpha_ours, alpha_theirs = ours[..., 3], theirs[..., 3]
    alpha_diff = np.abs(alpha_ours - alpha_theirs).mean()
    print(f"refraction and holdout: mean ours {ours.mean(axis=(0, 1))}, Cycles "
          f"{theirs.mean(axis=(0, 1))}; block relative difference median {np.median(rel):.3f}, "
          f"90th percentile {np.percentile(rel, 90):.3f}; alpha min ours {alpha_ours.min():.3f}, "
          f"Cycles {alpha_theirs.min():.3f}, mean |difference| {alpha_diff:.2e}")
    assert alpha_theirs.min() < 0.6, "the holdout shows nowhere: the test would prove nothing"
    assert alpha_diff < 0.005, alpha_diff
    assert np.median(rel) < 0.05 and np.percentile(rel, 90) < 0.12, rel
    # With Max Bounces 0, what is behind the pane is still seen through it, as in Cycles.
    scene.relativistic.max_bounces = scene.cycles.max_bounces = 0
    ours0, theirs0 = render_ours_and_cycles(scene, 64, 0, channels=4)
    print(f"max bounces 0: mean ours {ours0.mean(axis=(0, 1))}, Cycles {theirs0.mean(axis=(0, 1))}")
    assert np.all(np.abs(ours0.mean(axis=(0, 1)) - theirs0.mean(axis=(0, 1))) <=
                  0.03 * theirs0.mean(axis=(0, 1)) + 1e-3)


def test_textured_roughness_and_metallic_converge_to_cycles():
    """A Principled BSDF whose roughness a Noise Texture drives and whose metallic a Checker
    drives, path traced under an area light against Cycles: a linked input is evaluated, not
    read as 0 (a mirror)."""
    scene = lamp_box('AREA')
    mat = bpy.data.materials.new("Textured Principled")
    mat.use_nodes = True
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.8, 0.5, 0.3, 1.0)
    noise = tree.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 3.0
    ramp = tree.nodes.new("ShaderNodeMapRange")
    ramp.inputs["To Min"].default_value = 0.15
    ramp.inputs["To Max"].default_value = 0.7
    tree.links.new(noise.outputs["Fac"], ramp.inputs["Value"])
    tree.links.new(ramp.outputs[0], bsdf.inputs["Roughness"])
    checker = tree.nodes.new("ShaderNodeTexChecker")
    checker.inputs["Scale"].default_value = 3.0
    tree.links.new(checker.outputs["Fac"], bsdf.inputs["Metallic"])
    block = bpy.data.objects["Block"]
    block.data.materials[0] = mat
    bpy.data.objects["Floor"].data.materials[0] = mat
    compare_with_cycles(scene, 256, "textured roughness and metallic", block=6)


def test_normal_mapped_surface_converges_to_cycles():
    """A tangent-space Normal Map (of a wave texture's colour) on the floor and the block's
    Principled BSDF, under an area light, against Cycles: the map's normal shades the surface."""
    scene = lamp_box('AREA')
    mat = bpy.data.materials.new("Normal mapped")
    mat.use_nodes = True
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.7, 0.6, 0.5, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.35
    tree.links.new(wave_normal_map(tree).outputs["Normal"], bsdf.inputs["Normal"])
    for name in ("Floor", "Block"):
        with_uvs(bpy.data.objects[name]).data.materials[0] = mat
    # (Without Cycles' softening of bumped diffuse light towards the shadow terminator, the
    # median block is 1.4% off and the box 2.2-2.5% too bright.)
    compare_with_cycles(scene, 256, "normal mapped", block=6, median_tol=0.01, p90_tol=0.025)


def wave_normal_map(tree, bend=0.35):
    """A tangent-space Normal Map node of a wave texture's colour (blended towards flat, bend
    its share) in the node tree."""
    wave = tree.nodes.new("ShaderNodeTexWave")
    wave.inputs["Scale"].default_value = 1.5
    mix = tree.nodes.new("ShaderNodeMix")
    mix.data_type = 'RGBA'
    mix.inputs[0].default_value = bend
    mix.inputs[6].default_value = (0.5, 0.5, 1.0, 1.0)
    tree.links.new(wave.outputs["Color"], mix.inputs[7])
    nm = tree.nodes.new("ShaderNodeNormalMap")
    tree.links.new(mix.outputs[2], nm.inputs["Color"])
    return nm


def with_uvs(obj):
    """The object, given a UV map (each face's corners the unit square's) if it has none."""
    if not obj.data.uv_layers:
        uv = obj.data.uv_layers.new(name="UVMap")
        n = len(obj.data.loops)
        uv.data.foreach_set("uv", [c for i in range(n) for c in
                                   ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))[i % 4]])
    return obj


def test_clear_coat_keeps_its_own_normal_as_cycles():
    """A clear coat shades with a normal of its own, as in Cycles (3.x's Clearcoat Normal,
    4.x's Coat Normal). Two dark floors mirror an area light at a grazing angle: on the left a
    normal-mapped base under a smooth coat, whose mirror image of the light stays unbroken; on
    the right a smooth base under a normal-mapped coat, whose image ripples. At this grazing
    view the map turns many normals so far that they would mirror the viewer into the floor,
    which Cycles prevents by turning them back towards the geometric normal (3.x for every
    closure, 4.x for the specular ones): without that, the left floor is 18% (3.4) to 21% (4.5)
    darker; with the coat sharing the base's normal, 61% darker on 4.5. Each floor within 3%
    of that release's Cycles."""
    scene = clear_scene(64, 48)
    scene.render.film_transparent = False
    sky(scene, "Dim Sky", (0.02, 0.02, 0.02))
    for name, x0, mapped in (("Left", -5.0, "Normal"), ("Right", 1.0, "Clearcoat Normal")):
        mat = bpy.data.materials.new(f"Coated {name}")
        mat.use_nodes = True
        tree = mat.node_tree
        bsdf = tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = (0.06, 0.03, 0.02, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.6
        harness.principled_input(bsdf, "Clearcoat").default_value = 1.0
        tree.links.new(wave_normal_map(tree, 0.7).outputs["Normal"],
                       harness.principled_input(bsdf, mapped))
        with_uvs(quad(name, [(x0, -4, 0), (x0 + 4, -4, 0), (x0 + 4, 8, 0), (x0, 8, 0)], mat))
    for x in (-3.0, 3.0):
        light = bpy.data.objects.new("Light", bpy.data.lights.new("Light", 'AREA'))
        light.data.shape, light.data.size, light.data.size_y = 'RECTANGLE', 2.0, 1.0
        light.data.energy = 200.0
        light.location, light.rotation_euler = (x, 4.0, 2.0), (math.radians(-68.2), 0.0, 0.0)
        scene.collection.objects.link(light)
    add_camera(location=(0.0, -6.0, 2.0), rotation=(math.radians(68.2), 0.0, 0.0), lens=22.0)
    ours, theirs = compare_with_cycles(scene, 256, "clear coat normal", block=4)
    for half, cols in (("left", slice(0, 32)), ("right", slice(32, 64))):
        a, b = ours[:, cols].mean(), theirs[:, cols].mean()
        print(f"clear coat normal, {half} floor: ours {a:.5f}, Cycles {b:.5f}")
        assert abs(a - b) <= 0.03 * b, (half, a, b)


def test_rotated_hdri_world_converges_to_cycles():
    """The World as artists set it up: Texture Coordinate, a Mapping node rotating the sky,
    an Environment Texture with a small bright sun, its strength from a Math node, mixed with a
    gradient: the open box it lights, and the sky seen past it, equal Cycles'."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    for name in ("Lamp", "Ceiling"):
        bpy.data.objects.remove(bpy.data.objects[name])
    img = bpy.data.images.new("Sun sky", 32, 16, float_buffer=True)
    img.colorspace_settings.name = harness.LINEAR
    v = np.linspace(0.0, 1.0, 16)[:, None, None]
    u = np.linspace(0.0, 1.0, 32)[None, :, None]
    px = np.ones((16, 32, 4), np.float32)
    px[..., :3] = 0.15 + 0.8 * v * np.concatenate([u, 1.0 - u, 0.6 + 0.0 * u], axis=2)
    px[11:13, 6:8, :3] = (40.0, 36.0, 30.0)  # the sun
    img.pixels.foreach_set(px.reshape(-1))
    world = sky(scene, "Rotated", (1.0, 1.0, 1.0))
    tree = world.node_tree
    tc = tree.nodes.new("ShaderNodeTexCoord")
    mp = tree.nodes.new("ShaderNodeMapping")
    mp.inputs["Rotation"].default_value = (0.3, 0.0, 2.1)
    tree.links.new(tc.outputs["Generated"], mp.inputs["Vector"])
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = img
    tree.links.new(mp.outputs["Vector"], env.inputs["Vector"])
    grad = tree.nodes.new("ShaderNodeTexGradient")
    mix = tree.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = 'RGBA', 'MULTIPLY'
    mix.inputs[0].default_value = 0.4
    tree.links.new(env.outputs["Color"], mix.inputs[6])
    tree.links.new(grad.outputs["Color"], mix.inputs[7])
    tree.links.new(mix.outputs[2], tree.nodes["Background"].inputs["Color"])
    strength = tree.nodes.new("ShaderNodeMath")
    strength.operation = 'MULTIPLY'
    strength.inputs[0].default_value, strength.inputs[1].default_value = 0.5, 3.0
    tree.links.new(strength.outputs[0], tree.nodes["Background"].inputs["Strength"])
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, 1.0), (1.0, 0.0, 0.0)
    compare_with_cycles(scene, 256, "rotated HDRI world")


def test_textured_emission_converges_to_cycles():
    """Emission that nodes make vary over the surface, lighting the box as Cycles has it: the
    lamp's Emission colour a Checker Texture and its strength a Gradient Texture through Map
    Range; the back wall a Mix Shader of diffuse and emission by a Wave Texture, the emission a
    Blackbody whose temperature a Gradient Texture runs from 1500 K to 6500 K (an exact Planck
    spectrum per point, its colour at rest); the block a Principled BSDF whose Emission Color is
    a Checker Texture. Light sampling picks the lamp's
    triangles by what the nodes give over them and evaluates the nodes where it lands."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    lamp = bpy.data.objects["Lamp"].data.materials[0]
    nt = lamp.node_tree
    em = nt.nodes["Emission"]
    checker = nt.nodes.new("ShaderNodeTexChecker")
    checker.inputs["Color1"].default_value = (1.0, 0.8, 0.3, 1.0)
    checker.inputs["Color2"].default_value = (0.2, 0.4, 1.0, 1.0)
    checker.inputs["Scale"].default_value = 3.0
    nt.links.new(checker.outputs["Color"], em.inputs["Color"])
    grad = nt.nodes.new("ShaderNodeTexGradient")
    ramp = nt.nodes.new("ShaderNodeMapRange")
    ramp.inputs["To Min"].default_value, ramp.inputs["To Max"].default_value = 1.0, 9.0
    nt.links.new(grad.outputs["Fac"], ramp.inputs["Value"])
    nt.links.new(ramp.outputs["Result"], em.inputs["Strength"])
    # The back wall: diffuse where a Wave Texture is low, glowing where it is high.
    wall = bpy.data.materials.new("Glowing Wall")
    wall.use_nodes = True
    wn = wall.node_tree
    for n in list(wn.nodes):
        wn.nodes.remove(n)
    out, mix = wn.nodes.new("ShaderNodeOutputMaterial"), wn.nodes.new("ShaderNodeMixShader")
    dif, glow = wn.nodes.new("ShaderNodeBsdfDiffuse"), wn.nodes.new("ShaderNodeEmission")
    dif.inputs["Color"].default_value = (0.7, 0.7, 0.7, 1.0)
    glow.inputs["Strength"].default_value = 0.6
    hot = wn.nodes.new("ShaderNodeBlackbody")
    heat = wn.nodes.new("ShaderNodeMapRange")
    heat.inputs["To Min"].default_value, heat.inputs["To Max"].default_value = 1500.0, 6500.0
    wn.links.new(wn.nodes.new("ShaderNodeTexGradient").outputs["Fac"], heat.inputs["Value"])
    wn.links.new(heat.outputs["Result"], hot.inputs["Temperature"])
    wn.links.new(hot.outputs["Color"], glow.inputs["Color"])
    wave = wn.nodes.new("ShaderNodeTexWave")
    wave.inputs["Scale"].default_value = 2.0
    wn.links.new(wave.outputs["Fac"], mix.inputs["Fac"])
    wn.links.new(dif.outputs[0], mix.inputs[1])
    wn.links.new(glow.outputs[0], mix.inputs[2])
    wn.links.new(mix.outputs[0], out.inputs["Surface"])
    bpy.data.objects["Back"].data.materials[0] = wall
    # The block: a Principled BSDF with a checkered Emission Color.
    block = bpy.data.materials.new("Glowing Block")
    block.use_nodes = True
    bn = block.node_tree
    pr = bn.nodes["Principled BSDF"]
    pr.inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1.0)
    pr.inputs["Emission Strength"].default_value = 2.0
    cb = bn.nodes.new("ShaderNodeTexChecker")
    cb.inputs["Color1"].default_value = (1.0, 0.1, 0.1, 1.0)
    cb.inputs["Color2"].default_value = (0.0, 0.0, 0.0, 1.0)
    cb.inputs["Scale"].default_value = 4.0
    emission_color = "Emission Color" if "Emission Color" in pr.inputs else "Emission"
    bn.links.new(cb.outputs["Color"], pr.inputs[emission_color])
    bpy.data.objects["Block"].data.materials[0] = block
    # Look up at the lamp as well as at the wall and the block.
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, -1.0), (1.75, 0.0, 0.0)
    compare_with_cycles(scene, 256, "textured emission")


def test_light_path_converges_to_cycles():
    """The Light Path node as artists use it, against Cycles: a lamp whose strength is (6 - Is
    Camera Ray) x 1.2 (the camera sees it at 6, the box is lit by 7.2), a block that is transparent to shadow rays
    (Mix Shader by Is Shadow Ray: it casts no shadow), and a back wall red to the camera and
    white to diffuse rays (by Is Diffuse Ray: it bleeds no red), its glossy coat dimmed beyond
    the first bounce by Ray Depth."""
    scene = clear_scene(48, 36)
    scene.render.film_transparent = False
    cornell_box()
    lamp = bpy.data.objects["Lamp"].data.materials[0].node_tree
    lp = lamp.nodes.new("ShaderNodeLightPath")
    unseen = lamp.nodes.new("ShaderNodeMath")
    unseen.operation = 'SUBTRACT'
    unseen.inputs[0].default_value = 6.0
    lamp.links.new(lp.outputs["Is Camera Ray"], unseen.inputs[1])
    mul = lamp.nodes.new("ShaderNodeMath")
    mul.operation = 'MULTIPLY'
    mul.inputs[1].default_value = 1.2
    lamp.links.new(unseen.outputs[0], mul.inputs[0])
    lamp.links.new(mul.outputs[0], lamp.nodes["Emission"].inputs["Strength"])

    def tree(name):
        mat = bpy.data.materials.new(name)
        mat.use_nodes = True
        nt = mat.node_tree
        for n in list(nt.nodes):
            nt.nodes.remove(n)
        return mat, nt, nt.nodes.new("ShaderNodeOutputMaterial"), nt.nodes.new("ShaderNodeLightPath")
    block, bt, out, lp = tree("Shadowless Block")
    mix, dif, clear = (bt.nodes.new(k) for k in ("ShaderNodeMixShader", "ShaderNodeBsdfDiffuse",
                                                   "ShaderNodeBsdfTransparent"))
    dif.inputs["Color"].default_value = (0.2, 0.5, 0.8, 1.0)
    bt.links.new(lp.outputs["Is Shadow Ray"], mix.inputs["Fac"])
    bt.links.new(dif.outputs[0], mix.inputs[1])
    bt.links.new(clear.outputs[0], mix.inputs[2])
    bt.links.new(mix.outputs[0], out.inputs["Surface"])
    bpy.data.objects["Block"].data.materials[0] = block
    wall, wt, out, lp = tree("Camera-red Wall")
    colour = wt.nodes.new("ShaderNodeMixRGB")
    colour.inputs["Color1"].default_value = (0.8, 0.1, 0.1, 1.0)
    colour.inputs["Color2"].default_value = (0.8, 0.8, 0.8, 1.0)
    wt.links.new(lp.outputs["Is Diffuse Ray"], colour.inputs["Fac"])
    dif = wt.nodes.new("ShaderNodeBsdfDiffuse")
    wt.links.new(colour.outputs["Color"], dif.inputs["Color"])
    gloss = wt.nodes.new("ShaderNodeBsdfGlossy")
    gloss.inputs["Roughness"].default_value = 0.2
    below = wt.nodes.new("ShaderNodeMath")
    below.operation = 'LESS_THAN'
    below.inputs[1].default_value = 1.0
    wt.links.new(lp.outputs["Ray Depth"], below.inputs[0])
    scale = wt.nodes.new("ShaderNodeMath")
    scale.operation = 'MULTIPLY'
    scale.inputs[1].default_value = 0.3
    wt.links.new(below.outputs[0], scale.inputs[0])
    mix = wt.nodes.new("ShaderNodeMixShader")
    wt.links.new(scale.outputs[0], mix.inputs["Fac"])
    wt.links.new(dif.outputs[0], mix.inputs[1])
    wt.links.new(gloss.outputs[0], mix.inputs[2])
    wt.links.new(mix.outputs[0], out.inputs["Surface"])
    bpy.data.objects["Back"].data.materials[0] = wall
    # Look down at the block's (missing) shadow on the floor and at the wall.
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, -4.5, 1.0), (1.0, 0.0, 0.0)
    # Tighter than the other comparisons: the shadow the block must not cast covers little of
    # the view (casting it leaves a 90th percentile of 2.6%; converged, 0.9%).
    compare_with_cycles(scene, 512, "light path", median_tol=0.015, p90_tol=0.018)


def test_artist_scene_matches_cycles():
    """The scene an artist builds (tests/blender/artist_scene.py: an image behind a Mapping node
    mixed with a ColorRamp of noise, noise into roughness, a normal map, a Mix shader by a
    checker, a rotated HDRI sky, a sun with an angle, an area light with a spread) within 3% of
    Cycles in the median 6 x 6 block."""
    import artist_scene
    scene = artist_scene.build(60, 42)
    ours, theirs = render_ours_and_cycles(scene, 256, 8)
    block = 6

    def blocks(img):
        hb, wb = img.shape[0] // block, img.shape[1] // block
        return img[:hb * block, :wb * block].reshape(hb, block, wb, block, 3).mean(axis=(1, 3))
    rel = np.abs(blocks(ours) - blocks(theirs)) / np.maximum(blocks(theirs), 1e-2)
    print(f"artist scene: mean ours {ours.mean(axis=(0, 1))}, Cycles {theirs.mean(axis=(0, 1))}; "
          f"block relative difference median {np.median(rel):.3f}, 90th percentile "
          f"{np.percentile(rel, 90):.3f}")
    assert np.median(rel) < 0.03 and np.percentile(rel, 90) < 0.12, rel


if __name__ == "__main__":
    harness.run(globals())
