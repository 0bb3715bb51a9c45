"""Every view layer renders into its own layer of the result, with its own objects, as Cycles
renders them; a layer switched off for rendering is not rendered."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402


def _collection(name, color, location):
    coll = bpy.data.collections.new(name)
    bpy.context.scene.collection.children.link(coll)
    s = 1.0
    verts = [(x, y, z) for x in (-s, s) for y in (-s, s) for z in (-s, s)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    obj = harness.add_mesh_object(name + " Cube", verts, faces, [harness.material(name, color)],
                                  location=location)
    bpy.context.scene.collection.objects.unlink(obj)
    coll.objects.link(obj)
    return coll


def _scene():
    scene = harness.clear_scene(96, 64)
    for vl in list(scene.view_layers)[1:]:
        scene.view_layers.remove(vl)
    harness.add_camera(location=(0, 0, 10))
    red = _collection("Red", (0.8, 0.1, 0.1), (-2.0, 0.0, 0.0))
    blue = _collection("Blue", (0.1, 0.2, 0.8), (2.0, 0.5, 0.0))
    first = scene.view_layers[0]
    first.name = "Only Red"
    second = scene.view_layers.new("Only Blue")
    third = scene.view_layers.new("Switched Off")
    third.use = False
    for layer, hide in ((first, blue), (second, red)):
        layer.layer_collection.children[hide.name].exclude = True
    # The compositor writes each layer's Combined pass to a file of its own.
    tree = harness.compositor_tree(scene)
    out = harness.FileOutput(tree, harness.tmpdir())
    for layer in (first, second, third):
        node = tree.nodes.new("CompositorNodeRLayers")
        node.layer = layer.name
        out.add(node.outputs["Image"], layer.name.replace(" ", "_") + "_")
    out.finish(tree.nodes["Render Layers"].outputs["Image"])
    return scene, out


def _render(scene, out, engine):
    scene.render.engine = engine
    folder = harness.tmpdir()
    out.set_directory(folder)
    bpy.ops.render.render()
    images = {}
    for name in os.listdir(folder):
        images[name.rsplit("_", 1)[0]] = harness.read_image(os.path.join(folder, name))
    return images


def _coverage(img):
    return img[..., 3] > 0.5


def test_each_view_layer_renders_its_own_objects():
    scene, out = _scene()
    scene.cycles.samples = 4
    scene.cycles.device = 'CPU'
    scene.cycles.use_denoising = False
    ours = _render(scene, out, 'RELATIVISTIC')
    theirs = _render(scene, out, 'CYCLES')
    assert set(ours) == set(theirs) and {"Only_Red", "Only_Blue"} <= set(ours), \
        (sorted(ours), sorted(theirs))
    for name in ("Only_Red", "Only_Blue"):
        a, b = _coverage(ours[name]), _coverage(theirs[name])
        differ = int(np.count_nonzero(a != b))
        print(f"{name}: {int(a.sum())} covered pixels against Cycles' {int(b.sum())}, "
              f"{differ} differ")
        assert a.sum() > 300 and differ <= 0.05 * b.sum(), (name, a.sum(), b.sum(), differ)
    red, blue = ours["Only_Red"], ours["Only_Blue"]
    # Each layer shows its own cube only: red on the left, blue on the right.
    r_mask, b_mask = _coverage(red), _coverage(blue)
    cols_r = np.nonzero(r_mask.any(axis=0))[0]
    cols_b = np.nonzero(b_mask.any(axis=0))[0]
    assert cols_r.max() < 48 < cols_b.min(), (cols_r.min(), cols_r.max(), cols_b.min())
    mean_r = red[r_mask][:, :3].mean(axis=0)
    mean_b = blue[b_mask][:, :3].mean(axis=0)
    assert mean_r[0] > 3 * mean_r[2] and mean_b[2] > 3 * mean_b[0], (mean_r, mean_b)
    # The switched-off layer is not rendered: its slot gets nothing from either engine.
    off_ours = ours.get("Switched_Off")
    off_theirs = theirs.get("Switched_Off")
    assert (off_ours is None) == (off_theirs is None)
    if off_ours is not None:
        assert float(np.abs(off_ours).max()) == float(np.abs(off_theirs).max()) == 0.0


harness.run(globals())
