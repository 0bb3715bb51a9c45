"""Every kind of Blender instance renders, as Cycles renders it, and instances share their
geometry in the engine: geometry-nodes instances (of an object, and nested through a collection),
collection instances, particle systems and dupli-verts. Instanced and realized (copied) scenes
render the same, and an instance with its own velocity is seen with its own light delay."""
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, material, render_to, tmpdir  # noqa: E402,E501

from relativistic import export  # noqa: E402

CUBE_V = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
CUBE_F = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def tree(name="Tree", location=(0, 0, 30), color=(0.2, 0.6, 0.2)):
    """A small squat box standing for a tree, out of the camera's view where it stands."""
    return add_mesh_object(name, [(0.3 * x, 0.2 * y, 0.4 * z) for x, y, z in CUBE_V], CUBE_F,
                           mats=(material(name + " Paint", color),), location=location)


def node_group(name):
    """An empty geometry-nodes group with a geometry input and output (both APIs)."""
    ng = bpy.data.node_groups.new(name, 'GeometryNodeTree')
    if hasattr(ng, "interface"):  # 4.0+
        ng.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
        ng.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    else:
        ng.inputs.new('NodeSocketGeometry', "Geometry")
        ng.outputs.new('NodeSocketGeometry', "Geometry")
    return ng


def scatter(instance, size=8.0, points=6, realize=False, collection=False):
    """A ground grid of about points x points vertices whose geometry nodes put an instance of
    `instance` (an object, or a collection) on each vertex, turned and scaled by random values;
    with realize, the instances are made real geometry (copies) first."""
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=points, y_subdivisions=points, size=size)
    ground = bpy.context.object
    ground.name = "Ground"
    ng = node_group("Scatter")
    nodes, links = ng.nodes, ng.links
    gi, go = nodes.new('NodeGroupInput'), nodes.new('NodeGroupOutput')
    iop = nodes.new('GeometryNodeInstanceOnPoints')
    if collection:
        info = nodes.new('GeometryNodeCollectionInfo')
        info.inputs['Collection'].default_value = instance
        info.inputs['Separate Children'].default_value = False
    else:
        info = nodes.new('GeometryNodeObjectInfo')
        info.inputs['Object'].default_value = instance
    turn = nodes.new('FunctionNodeRandomValue')
    turn.data_type = 'FLOAT_VECTOR'
    turn.inputs['Max'].default_value = (0.5, 0.5, 6.0)
    grow = nodes.new('FunctionNodeRandomValue')
    grow.data_type = 'FLOAT'
    grow.inputs[2].default_value, grow.inputs[3].default_value = 0.6, 1.4  # Min, Max (float)
    links.new(gi.outputs[0], iop.inputs['Points'])
    # (4.x names Collection Info's output Instances.)
    geometry = info.outputs.get('Geometry') or info.outputs['Instances']
    links.new(geometry, iop.inputs['Instance'])
    links.new(turn.outputs['Value'], iop.inputs['Rotation'])
    links.new(grow.outputs[1], iop.inputs['Scale'])
    out = iop.outputs['Instances']
    if realize:
        real = nodes.new('GeometryNodeRealizeInstances')
        links.new(out, real.inputs['Geometry'])
        out = real.outputs['Geometry']
    links.new(out, go.inputs[0])
    ground.modifiers.new("Scatter", 'NODES').node_group = ng
    return ground


def sky(scene, color):
    """A World of one colour (its Background node's), made the scene's."""
    world = bpy.data.worlds.new("Sky")
    scene.world = world
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (*color, 1.0)


def top_camera(width):
    return add_camera(location=(0, 0, 20), lens=50.0, ortho_scale=width)


def ours_and_cycles_alpha(scene, d):
    """Our render's and Cycles' coverage of the scene, both at 64 samples (the edges of many
    small objects need them)."""
    scene.relativistic.samples = 64
    return render_to(os.path.join(d, "ours.exr"))[..., 3], cycles_alpha(scene, d)


def cycles_alpha(scene, d):
    """Cycles' render of the scene (coverage is what the comparison reads)."""
    path = os.path.join(d, "cycles.exr")
    scene.render.engine = 'CYCLES'
    scene.cycles.samples = 64
    scene.cycles.use_denoising = False
    scene.cycles.device = 'CPU'
    img = render_to(path)
    scene.render.engine = 'RELATIVISTIC'
    return img[..., 3]


def compare_coverage(ours, theirs, label, least):
    diff = np.abs(ours - theirs)
    covered = int((theirs > 0.5).sum())
    print(f"{label}: {covered} pixels covered by Cycles, {int((ours > 0.5).sum())} by us; "
          f"alpha difference mean {diff.mean():.2e}, max {diff.max():.3f}")
    assert covered > least, covered
    # 64 samples each: the edges of many small objects keep some noise in both.
    assert diff.mean() < 8e-3 and (diff > 0.4).sum() <= 4, (diff.mean(), (diff > 0.4).sum())


def test_geometry_nodes_instances_render_as_cycles_renders_them():
    """A box scattered over a grid by Instance on Points (about 40 turned and scaled instances of an
    object that itself stands out of view): every instance is there, where Cycles puts it; the
    engine stores the box's triangles once (the object's and the nodes' equal meshes are found
    equal), not once for each."""
    scene = clear_scene(96, 96)
    box = tree()
    n = len(scatter(box).data.vertices)
    top_camera(10.0)
    ex = export.Export(bpy.context.evaluated_depsgraph_get())
    stats = ex.bridge.stats()
    print("export:", ex.meshes, "meshes,", ex.instances, "instanced,", stats)
    assert n >= 36 and ex.meshes == n + 1 and ex.instances == n, (n, ex.meshes, ex.instances)
    assert stats["stored_triangles"] == 12 and stats["placed_triangles"] == (n + 1) * 12, stats
    compare_coverage(*ours_and_cycles_alpha(scene, tmpdir()), "geometry-nodes instances", 1500)


def test_instanced_and_realized_render_the_same():
    """The same scattering with Realize Instances (copies shipped as one mesh) and without (one
    mesh placed at every point) gives the same image, path traced with a moving camera."""
    images = []
    for realize in (False, True):
        scene = clear_scene(80, 80)
        s = scene.relativistic
        s.integrator, s.samples, s.max_bounces = 'PATH', 4, 2
        scene.render.film_transparent = False
        sky(scene, (0.6, 0.7, 0.9))
        box = tree()
        n = len(scatter(box, realize=realize).data.vertices)
        cam = top_camera(10.0)
        cam["velocity"] = (0.3, 0.0, -0.2)
        ex = export.Export(bpy.context.evaluated_depsgraph_get())
        assert ex.instances == (0 if realize else n), (realize, n, ex.instances)
        images.append(render_to(os.path.join(tmpdir(), f"realize_{realize}.exr")))
    a, b = images
    diff = np.abs(a - b)[..., :3]
    print(f"instanced vs realized: mean {a[..., :3].mean():.5f} vs {b[..., :3].mean():.5f}, "
          f"|difference| mean {diff.mean():.2e}, max {diff.max():.2e}")
    assert (a[..., :3].mean() > 0.05)
    assert diff.mean() < 1e-4 * a[..., :3].mean() + 1e-7 and (diff > 0.02).sum() <= 8, \
        (diff.mean(), (diff > 0.02).sum())


def test_nested_collection_particle_and_vertex_instances_render_as_cycles():
    """Instances of every other kind in one scene, against Cycles' coverage: geometry nodes
    putting a collection (of two objects) on points, a collection instance of that same
    collection, a hair particle system rendering objects, and an object instanced on a mesh's
    vertices."""
    scene = clear_scene(128, 96)
    parts = bpy.data.collections.new("Parts")
    scene.collection.children.link(parts)
    for obj in (tree("Trunk", (0, 0, 0), (0.4, 0.3, 0.2)), tree("Crown", (0.4, 0.0, 0.3))):
        scene.collection.objects.unlink(obj)
        parts.objects.link(obj)
    bpy.context.view_layer.layer_collection.children["Parts"].exclude = True
    ground = scatter(parts, size=4.0, points=4, collection=True)
    ground.location = (-3.5, 1.5, 0)
    empty = bpy.data.objects.new("Grove", None)
    empty.instance_type = 'COLLECTION'
    empty.instance_collection = parts
    empty.location = (3.5, 2.5, 0)
    scene.collection.objects.link(empty)
    box = tree("Bush", (0, 0, 0), (0.6, 0.3, 0.2))
    bpy.ops.mesh.primitive_plane_add(size=4.0, location=(-3.0, -2.5, -1.0))
    field = bpy.context.object
    field.name = "Field"
    field.modifiers.new("Bushes", 'PARTICLE_SYSTEM')
    ps = field.particle_systems[0].settings
    ps.type = 'HAIR'
    ps.count = 12
    ps.render_type = 'OBJECT'
    ps.instance_object = box
    ps.particle_size = 0.8
    ps.use_rotation_instance = True
    field.show_instancer_for_render = False
    verts = add_mesh_object("Posts", [(x, y, -0.5) for x in (2.0, 3.0, 4.0) for y in (-2, -3)],
                            [], location=(0, 0, 0))
    verts.instance_type = 'VERTS'
    post = tree("Post", (0, 0, 0), (0.3, 0.3, 0.8))
    post.parent = verts
    top_camera(12.0)
    ex = export.Export(bpy.context.evaluated_depsgraph_get())
    print("export:", ex.meshes, "meshes,", ex.instances, "instanced,", ex.bridge.stats())
    # 2 parts on each point, 2 in the empty's instance, 12 particles and 6 vertices, besides
    # the objects not hidden (in the viewport: the Bush, the Post, the particles' emitter).
    n = len(ground.data.vertices)
    instances = sum(1 for i in bpy.context.evaluated_depsgraph_get().object_instances
                    if i.is_instance)
    assert instances == 2 * n + 2 + 12 + 6 and ex.meshes == instances + 3, \
        (n, instances, ex.meshes)
    assert ex.bridge.stats()["stored_triangles"] <= 12 * 5, ex.bridge.stats()
    compare_coverage(*ours_and_cycles_alpha(scene, tmpdir()),
                     "nested, collection, particle and vertex instances", 800)


def test_subdivided_instances_share_one_refinement():
    """A subdivided object (Subdivision Surface, level 2) in a collection instanced three times:
    the engine refines the cage once and places it three times, where Cycles draws the
    three."""
    scene = clear_scene(96, 64)
    parts = bpy.data.collections.new("Parts")
    scene.collection.children.link(parts)
    pebble = tree("Pebble", (0, 0, 0), (0.7, 0.7, 0.6))
    pebble.modifiers.new("Subdivision", 'SUBSURF').render_levels = 2
    pebble.modifiers["Subdivision"].levels = 2
    scene.collection.objects.unlink(pebble)
    parts.objects.link(pebble)
    bpy.context.view_layer.layer_collection.children["Parts"].exclude = True
    for i, x in enumerate((-2.5, 0.0, 2.5)):
        e = bpy.data.objects.new(f"Pebbles {i}", None)
        e.instance_type = 'COLLECTION'
        e.instance_collection = parts
        e.location = (x, 0.3 * i, 0)
        e.rotation_euler = (0.3 * i, 0.2, 0.5 * i)
        e.scale = (1.5, 1.5, 1.5)
        scene.collection.objects.link(e)
    top_camera(8.0)
    ex = export.Export(bpy.context.evaluated_depsgraph_get())
    stats = ex.bridge.stats()
    print("export:", ex.meshes, "meshes,", ex.instances, "instanced,", ex.subdivided,
          "subdivided,", stats)
    assert ex.subdivided == 3 and ex.instances == 2, (ex.subdivided, ex.instances)
    # A cube's 6 quads at level 2: 6 x 16 quads, 2 triangles each, stored once.
    assert stats["stored_triangles"] == 6 * 16 * 2, stats
    assert stats["placed_triangles"] == 3 * 6 * 16 * 2, stats
    compare_coverage(*ours_and_cycles_alpha(scene, tmpdir()), "subdivided instances", 120)


def test_instances_with_own_velocities_match_copies():
    """Collection instances of one box, each empty with its own velocity up to 0.7c, seen with
    light delay and Doppler: the same image as real copies of the box moving the same way."""
    velocities = [(0.0, 0.0, 0.0), (0.7, 0.0, 0.0), (-0.5, 0.3, 0.0), (0.0, -0.6, 0.2)]
    places = [(-3, 2, 0), (-3, -2, 0), (2, 2, 0), (2, -2, 0)]
    images = []
    for instanced in (True, False):
        scene = clear_scene(96, 96)
        s = scene.relativistic
        s.integrator, s.samples, s.max_bounces = 'PATH', 4, 1
        s.doppler = 'SPECTRAL'
        scene.render.film_transparent = False
        sky(scene, (0.5, 0.5, 0.5))
        box = tree("Box", (0, 0, 0), (0.8, 0.5, 0.3))
        box.scale = (2.0, 2.0, 2.0)
        if instanced:
            parts = bpy.data.collections.new("Parts")
            scene.collection.children.link(parts)
            scene.collection.objects.unlink(box)
            parts.objects.link(box)
            bpy.context.view_layer.layer_collection.children["Parts"].exclude = True
            for i, (p, v) in enumerate(zip(places, velocities)):
                e = bpy.data.objects.new(f"Mover {i}", None)
                e.instance_type = 'COLLECTION'
                e.instance_collection = parts
                e.location = p
                e["velocity"] = v
                scene.collection.objects.link(e)
        else:
            box.location = places[0]
            for i, (p, v) in enumerate(zip(places, velocities)):
                # Each copy its own mesh, one vertex moved by a micrometre so that the export
                # finds nothing to share.
                obj = box if i == 0 else bpy.data.objects.new(f"Copy {i}", box.data.copy())
                obj.data.vertices[0].co.x += 1e-6 * i
                if i:
                    obj.scale = box.scale
                    scene.collection.objects.link(obj)
                obj.location = p
                obj["velocity"] = v
        top_camera(14.0)
        scene.relativistic.light_speed = 2.0
        scene.frame_set(12)  # half a second: the movers have moved and are seen delayed
        ex = export.Export(bpy.context.evaluated_depsgraph_get())
        assert len(ex.velocities) == 4 and ex.instances == (3 if instanced else 0), \
            (ex.velocities, ex.instances)
        images.append(render_to(os.path.join(tmpdir(), f"movers_{instanced}.exr")))
    a, b = images
    diff = np.abs(a - b)[..., :3]
    print(f"instanced movers vs copies: |difference| mean {diff.mean():.2e}, max "
          f"{diff.max():.2e}")
    assert diff.mean() < 1e-4 * a[..., :3].mean() and (diff > 0.02).sum() <= 6, \
        (diff.mean(), (diff > 0.02).sum())
    # And the movers are not where a render without delay puts them: the test can fail.
    bpy.context.scene.relativistic.light_delay = False
    c = render_to(os.path.join(tmpdir(), "movers_snapshot.exr"))
    assert np.abs(c - b)[..., :3].mean() > 20 * diff.mean() + 1e-3


harness.run(globals())
