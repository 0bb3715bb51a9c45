"""Across Blender releases: a .blend saved by Debian's Blender 3.4 renders the same in the release
running this test (4.5 LTS, 5.x). Run inside headless Blender (see harness); on 3.4 itself there
is nothing to compare."""
import os
import subprocess
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402

# Built and rendered by 3.4: a moving, emitting cube and a diffuse floor lit by a point light and
# a sun, with light delay and spectral Doppler on: Diffuse and Emission shaders (4.0 turns a
# Principled BSDF into its v2, which Cycles renders differently too) and no area or spot light
# (whose units Cycles changed in 4.0).
BUILD_34 = r'''
import sys
sys.path.insert(0, {tests!r})
import bpy, harness
scene = harness.clear_scene(48, 32)
scene.render.film_transparent = False
grey = bpy.data.materials.new("Grey")
grey.use_nodes = True
tree = grey.node_tree
tree.nodes.remove(tree.nodes["Principled BSDF"])
dif = tree.nodes.new("ShaderNodeBsdfDiffuse")
dif.inputs["Color"].default_value = (0.5, 0.5, 0.5, 1.0)
tree.links.new(dif.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
floor = harness.add_mesh_object("Floor", [(-6, -6, 0), (6, -6, 0), (6, 6, 0), (-6, 6, 0)],
                                [(0, 1, 2, 3)], mats=(grey,))
verts = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (0.2, 2.2)]
faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
glow = bpy.data.materials.new("Glow")
glow.use_nodes = True
nodes = glow.node_tree.nodes
for n in list(nodes):
    nodes.remove(n)
out, em = nodes.new("ShaderNodeOutputMaterial"), nodes.new("ShaderNodeEmission")
em.inputs["Color"].default_value = (1.0, 0.5, 0.2, 1.0)
em.inputs["Strength"].default_value = 3.0
glow.node_tree.links.new(em.outputs[0], out.inputs["Surface"])
cube = harness.add_mesh_object("Cube", verts, faces, mats=(glow,))
cube["velocity"] = (0.6, 0.0, 0.0)
point = bpy.data.objects.new("Point", bpy.data.lights.new("Point", 'POINT'))
point.data.energy, point.data.shadow_soft_size = 500.0, 0.2
point.location = (2.0, -2.0, 4.0)
sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
sun.data.energy = 2.0
sun.rotation_euler = (0.5, 0.2, 0.0)
for o in (point, sun):
    scene.collection.objects.link(o)
harness.add_camera(location=(0.0, -9.0, 4.0), rotation=(1.15, 0.0, 0.0), lens=30.0)
s = scene.relativistic
s.integrator, s.samples, s.max_bounces = 'PATH', 64, 3
s.doppler, s.searchlight, s.light_speed = 'SPECTRAL', True, 10.0
bpy.ops.wm.save_as_mainfile(filepath={blend!r})
harness.render_to({image!r})
'''


def test_blend_from_3_4_renders_the_same():
    if harness.VERSION < (4, 0, 0):
        harness.skip("this is Blender 3.4 itself")
    d = harness.tmpdir()
    blend, old = os.path.join(d, "from_3_4.blend"), os.path.join(d, "render_3_4.exr")
    app = os.path.join(os.path.dirname(os.environ["REL_ADDON_ZIP"]), "relativistic-blender")
    script = BUILD_34.format(tests=os.path.dirname(os.path.abspath(__file__)), blend=blend,
                             image=old)
    proc = subprocess.run([app, "-b", "--factory-startup", "--python-exit-code", "1",
                           "--python-expr", script], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=300)
    assert proc.returncode == 0 and os.path.exists(old), proc.stdout[-3000:]
    assert "3.4" in proc.stdout, proc.stdout[:500]
    bpy.ops.wm.open_mainfile(filepath=blend)
    scene = bpy.context.scene
    assert scene.render.engine == 'RELATIVISTIC' and scene.relativistic.doppler == 'SPECTRAL'
    new = harness.render_to(os.path.join(d, f"render_{bpy.app.version_string[:3]}.exr"))
    ref = harness.read_image(old)
    assert new.shape == ref.shape, (new.shape, ref.shape)
    diff = np.abs(new[..., :3] - ref[..., :3])
    print(f"3.4 .blend in {bpy.app.version_string}: mean {new[..., :3].mean():.4f} vs "
          f"{ref[..., :3].mean():.4f}, largest pixel difference {diff.max():.2e}")
    # The same engine, sampler and seed on the same scene: equal but for float rounding in the
    # export (the two releases triangulate and normalise the same mesh data).
    assert ref[..., :3].mean() > 0.05
    assert diff.max() <= 1e-3 * max(1.0, float(ref[..., :3].max())), diff.max()


harness.run(globals())
