"""The scene an artist builds, for the node parity test and the node benchmark: an open box under
a rotated HDRI sky with a sun in it, a sun lamp with an angle and an area light with a spread;
the floor a Principled BSDF whose base colour is an image behind a Mapping node mixed with a
ColorRamp of noise, whose roughness is noise and whose normal is a normal map; the block a Mix
shader of a Voronoi-coloured diffuse and a glossy by a checker. With plain=True every material
is the same shaders with constant inputs (the node graphs' typical values): what the textures
cost is the difference."""
import math

import bpy
import numpy as np

import harness


def _image(name, w, h, seed):
    rng = np.random.default_rng(seed)
    img = bpy.data.images.new(name, w, h, float_buffer=True)
    img.colorspace_settings.name = harness.LINEAR
    px = np.ones((h, w, 4), np.float32)
    px[..., :3] = rng.uniform(0.1, 0.9, (h, w, 3))
    img.pixels.foreach_set(px.reshape(-1))
    return img


def _sky():
    w, h = 64, 32
    img = bpy.data.images.new("Artist sky", w, h, float_buffer=True)
    img.colorspace_settings.name = harness.LINEAR
    v = (np.arange(h)[:, None, None] + 0.5) / h
    u = (np.arange(w)[None, :, None] + 0.5) / w
    px = np.ones((h, w, 4), np.float32)
    px[..., :3] = np.where(v > 0.5, 0.3 + 0.5 * np.concatenate([u, 0.8 + 0 * u, 1.0 - 0 * u],
                                                               axis=2) * v, 0.05)
    px[22:24, 12:14, :3] = (30.0, 27.0, 22.0)  # a small sun
    img.pixels.foreach_set(px.reshape(-1))
    return img


def _floor_material(plain):
    mat = bpy.data.materials.new("Textured floor")
    mat.use_nodes = True
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    if plain:
        bsdf.inputs["Base Color"].default_value = (0.45, 0.4, 0.35, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.45
        return mat
    new, link = tree.nodes.new, tree.links.new
    tc = new("ShaderNodeTexCoord")
    mp = new("ShaderNodeMapping")
    mp.inputs["Scale"].default_value = (2.0, 2.0, 1.0)
    mp.inputs["Rotation"].default_value = (0.0, 0.0, 0.5)
    link(tc.outputs["UV"], mp.inputs["Vector"])
    tex = new("ShaderNodeTexImage")
    tex.image = _image("Tiles", 16, 16, 7)
    link(mp.outputs["Vector"], tex.inputs["Vector"])
    noise = new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 3.0
    ramp = new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.1, 0.08, 0.05, 1.0)
    ramp.color_ramp.elements[1].color = (0.9, 0.8, 0.6, 1.0)
    link(noise.outputs["Fac"], ramp.inputs["Fac"])
    mix = new("ShaderNodeMix")
    mix.data_type = 'RGBA'
    mix.inputs[0].default_value = 0.5
    link(tex.outputs["Color"], mix.inputs[6])
    link(ramp.outputs["Color"], mix.inputs[7])
    link(mix.outputs[2], bsdf.inputs["Base Color"])
    rough = new("ShaderNodeMapRange")
    rough.inputs["To Min"].default_value = 0.2
    rough.inputs["To Max"].default_value = 0.7
    link(noise.outputs["Fac"], rough.inputs["Value"])
    link(rough.outputs[0], bsdf.inputs["Roughness"])
    wave = new("ShaderNodeTexWave")
    wave.inputs["Scale"].default_value = 1.5
    bump = new("ShaderNodeMix")
    bump.data_type = 'RGBA'
    bump.inputs[0].default_value = 0.3
    bump.inputs[6].default_value = (0.5, 0.5, 1.0, 1.0)
    link(wave.outputs["Color"], bump.inputs[7])
    nm = new("ShaderNodeNormalMap")
    link(bump.outputs[2], nm.inputs["Color"])
    link(nm.outputs["Normal"], bsdf.inputs["Normal"])
    return mat


def _block_material(plain):
    mat = bpy.data.materials.new("Mixed block")
    mat.use_nodes = True
    tree = mat.node_tree
    for n in list(tree.nodes):
        tree.nodes.remove(n)
    new, link = tree.nodes.new, tree.links.new
    out = new("ShaderNodeOutputMaterial")
    diffuse = new("ShaderNodeBsdfDiffuse")
    glossy = new("ShaderNodeBsdfGlossy")
    glossy.inputs["Roughness"].default_value = 0.3
    glossy.inputs["Color"].default_value = (0.9, 0.85, 0.8, 1.0)
    mix = new("ShaderNodeMixShader")
    link(diffuse.outputs[0], mix.inputs[1])
    link(glossy.outputs[0], mix.inputs[2])
    link(mix.outputs[0], out.inputs["Surface"])
    if plain:
        diffuse.inputs["Color"].default_value = (0.5, 0.3, 0.3, 1.0)
        mix.inputs["Fac"].default_value = 0.5
        return mat
    vor = new("ShaderNodeTexVoronoi")
    vor.inputs["Scale"].default_value = 4.0
    ramp = new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.7, 0.15, 0.1, 1.0)
    ramp.color_ramp.elements[1].color = (0.2, 0.3, 0.7, 1.0)
    link(vor.outputs["Distance"], ramp.inputs["Fac"])
    link(ramp.outputs["Color"], diffuse.inputs["Color"])
    checker = new("ShaderNodeTexChecker")
    checker.inputs["Scale"].default_value = 3.0
    link(checker.outputs["Fac"], mix.inputs["Fac"])
    return mat


def _world(scene, plain):
    world = bpy.data.worlds.new("Artist world")
    world.use_nodes = True
    scene.world = world
    tree = world.node_tree
    bg = tree.nodes["Background"]
    bg.inputs["Strength"].default_value = 0.4
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = _sky()
    tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    if not plain:  # the sky turned, as artists turn it
        tc = tree.nodes.new("ShaderNodeTexCoord")
        mp = tree.nodes.new("ShaderNodeMapping")
        mp.inputs["Rotation"].default_value = (0.0, 0.0, 1.9)
        tree.links.new(tc.outputs["Generated"], mp.inputs["Vector"])
        tree.links.new(mp.outputs["Vector"], env.inputs["Vector"])


def build(width, height, plain=False):
    """The artist scene (module docstring) at the given size; returns the scene."""
    scene = harness.clear_scene(width, height)
    scene.render.film_transparent = False
    floor = _floor_material(plain)
    block = _block_material(plain)
    white = harness.material("Walls", (0.7, 0.7, 0.7))
    h = 5.0
    quad = lambda name, c, m: harness.add_mesh_object(name, c, [(0, 1, 2, 3)], mats=(m,))  # noqa
    f = quad("Floor", [(-h, -h, -h), (h, -h, -h), (h, h, -h), (-h, h, -h)], floor)
    uv = f.data.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", [0, 0, 1, 0, 1, 1, 0, 1])
    quad("Back", [(-h, h, -h), (h, h, -h), (h, h, h), (-h, h, h)], white)
    quad("Left", [(-h, -h, -h), (-h, h, -h), (-h, h, h), (-h, -h, h)], white)
    verts = [(x, y, z) for x in (-2.0, 1.0) for y in (-0.5, 2.5) for z in (-h, -h + 3.0)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    b = harness.add_mesh_object("Block", verts, faces, mats=(block,))
    b.rotation_euler = (0.0, 0.0, 0.3)
    _world(scene, plain)
    sun = bpy.data.lights.new("Sun", 'SUN')
    sun.energy, sun.angle = 1.0, math.radians(5.0)
    sun_obj = bpy.data.objects.new("Sun", sun)
    sun_obj.rotation_euler = (0.6, 0.2, 0.8)
    scene.collection.objects.link(sun_obj)
    area = bpy.data.lights.new("Soft box", 'AREA')
    area.energy, area.size, area.spread = 80.0, 2.0, math.radians(90.0)
    area_obj = bpy.data.objects.new("Soft box", area)
    area_obj.location = (3.0, -2.0, 3.0)
    area_obj.rotation_euler = (0.6, 0.5, 0.0)
    scene.collection.objects.link(area_obj)
    cam = harness.add_camera(location=(0.5, -8.0, 1.0), rotation=(1.05, 0.0, 0.0), lens=24.0)
    scene.camera = cam
    return scene
