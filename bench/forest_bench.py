"""A forest of instances: export time, memory and render time. Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/forest_bench.py -- OUT.md [N [IMAGE]]

Builds a tree of about 100,000 triangles and scatters it with geometry nodes (Instance on
Points, turned and scaled at random) over two grounds of N / 2 points each (N = 10,000 by
default: 10^9 instanced triangles); one ground is a platform moving at 0.5c, which carries its
instances. Times the export (the add-on's Export of the evaluated depsgraph, best of 2), a full
F12 render at 640 x 360 through Blender, and reads the process's peak resident memory. The
bench checks its own targets (peak memory under 2 GiB, export under 2 s) and says which it
missed. Writes a Markdown section (and with IMAGE, the render as a PNG)."""
import os
import resource
import sys
import time

import bmesh
import bpy
import numpy as np

from relativistic import export

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_object, emit, empty_scene, script_args  # noqa: E402

MIB = 1024.0 * 1024.0


def peak_rss():
    """The process's peak resident set so far, bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0


def current_rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def tree_object():
    """A UV sphere of 250 x 200 segments (about 100,000 triangles) on a trunk, green."""
    mesh = bpy.data.meshes.new("Tree")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=250, v_segments=200, radius=0.4)
    bmesh.ops.translate(bm, vec=(0, 0, 0.9), verts=bm.verts)
    bmesh.ops.create_cone(bm, cap_ends=True, segments=24, radius1=0.08, radius2=0.05,
                          depth=0.6)
    bm.to_mesh(mesh)
    bm.free()
    mat = bpy.data.materials.new("Leaves")
    mat.diffuse_color = (0.15, 0.45, 0.12, 1.0)
    mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = \
        (0.15, 0.45, 0.12, 1.0)
    mesh.materials.append(mat)
    obj = bpy.data.objects.new("Tree", mesh)
    obj.location = (0, 0, -50)  # the prototype itself stands out of view
    bpy.context.scene.collection.objects.link(obj)
    return obj


def scatter_group(tree):
    ng = bpy.data.node_groups.new("Forest", 'GeometryNodeTree')
    if hasattr(ng, "interface"):
        ng.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
        ng.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    else:
        ng.inputs.new('NodeSocketGeometry', "Geometry")
        ng.outputs.new('NodeSocketGeometry', "Geometry")
    nodes, links = ng.nodes, ng.links
    gi, go = nodes.new('NodeGroupInput'), nodes.new('NodeGroupOutput')
    iop = nodes.new('GeometryNodeInstanceOnPoints')
    info = nodes.new('GeometryNodeObjectInfo')
    info.inputs['Object'].default_value = tree
    turn = nodes.new('FunctionNodeRandomValue')
    turn.data_type = 'FLOAT_VECTOR'
    turn.inputs['Max'].default_value = (0.2, 0.2, 6.28)
    grow = nodes.new('FunctionNodeRandomValue')
    grow.inputs[2].default_value, grow.inputs[3].default_value = 0.7, 1.3
    links.new(gi.outputs[0], iop.inputs['Points'])
    links.new(info.outputs['Geometry'], iop.inputs['Instance'])
    links.new(turn.outputs['Value'], iop.inputs['Rotation'])
    links.new(grow.outputs[1], iop.inputs['Scale'])
    links.new(iop.outputs['Instances'], go.inputs[0])
    return ng


def ground(name, nx, ny, spacing, location, ng):
    """A grid of nx x ny points (its vertices), instancing the forest group."""
    mesh = bpy.data.meshes.new(name)
    verts = [(spacing * (i - 0.5 * (nx - 1)), spacing * (j - 0.5 * (ny - 1)), 0.0)
             for j in range(ny) for i in range(nx)]
    mesh.from_pydata(verts, [], [])
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    obj.modifiers.new("Forest", 'NODES').node_group = ng
    bpy.context.scene.collection.objects.link(obj)
    return obj


def main():
    args = script_args()
    out = args[0] if args else None
    count = int(args[1]) if len(args) > 1 else 10000
    scene = empty_scene(640, 360, 4, 2, sky=(0.6, 0.7, 0.9))
    # The forest is 100 units deep: 10 s of light delay across it.
    scene.relativistic.light_speed = 10.0
    rss_empty = current_rss()
    tree = tree_object()
    ng = scatter_group(tree)
    nx = min(100, max(1, count // 2))
    ny = max(1, count // 2 // nx)
    ground("Still Forest", nx, ny, 1.0, (-0.5 * nx - 1.0, 0, 0), ng)
    platform = ground("Moving Platform", nx, ny, 1.0, (0.5 * nx + 1.0, 0, 0), ng)
    platform["velocity"] = (0.5, 0.0, 0.0)
    sun = bpy.data.lights.new("Sun", 'SUN')
    sun.energy = 3.0
    add_object(scene, "Sun", sun, rotation=(0.6, 0.2, 0.8))
    scene.camera = add_object(scene, "Camera", bpy.data.cameras.new("Camera"),
                              location=(0.0, -0.5 * ny - 12.0, 9.0), rotation=(1.1, 0.0, 0.0))
    scene.camera.data.lens = 24.0
    t = time.perf_counter()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    t_eval = time.perf_counter() - t
    rss_scene = current_rss()
    t_export = float("inf")
    for _ in range(2):
        ex = None
        t = time.perf_counter()
        ex = export.Export(depsgraph)
        t_export = min(t_export, time.perf_counter() - t)
    # The structures' bytes: built by a first (tiny) render of the export.
    rgba = np.empty(32 * 18 * 4, np.float32)
    t = time.perf_counter()
    ex.bridge.render(dict(ex.camera, observation_time=0.0), {"width": 32, "height": 18,
                                                             "samples": 1}, rgba)
    t_build = time.perf_counter() - t
    stats = ex.bridge.stats()
    tree.data.calc_loop_triangles()
    tree_tris = len(tree.data.loop_triangles)
    del ex
    image = args[2] if len(args) > 2 else None
    if image:
        scene.render.filepath = image
        scene.render.image_settings.file_format = 'PNG'
    t = time.perf_counter()
    bpy.ops.render.render(write_still=bool(image))
    t_render = time.perf_counter() - t
    peak = peak_rss()
    placed, stored = stats["placed_triangles"], stats["stored_triangles"]
    ok_mem, ok_export = peak < 2 * 1024 * MIB, t_export < 2.0
    lines = [
        "## A forest of instances",
        "",
        f"One tree of {tree_tris} triangles (the engine stores {stored}) scattered by "
        f"geometry nodes (Instance on Points, "
        f"random turn and scale) over two grounds of {nx} x {ny} points: "
        f"{stats['instances']} instances, {placed / 1e9:.2f} x 10^9 placed triangles. One "
        "ground is a platform moving at 0.5c that carries its trees (two motion groups). "
        "640 x 360, path tracing, 4 samples, 2 bounces, a sun and a sky; F12 through Blender "
        "(`bench/forest_bench.py`).",
        "",
        "| step | measured |",
        "|---|---|",
        f"| Blender's depsgraph evaluation (the scattering) | {t_eval:.2f} s |",
        f"| export (Export(depsgraph), best of 2) | {t_export:.2f} s |",
        f"| first render's structures (a 32 x 18 render, 1 sample) | {t_build:.2f} s |",
        f"| F12 render (export, structures, 4 samples, writing the result) | {t_render:.1f} s |",
        f"| engine: shared geometry arrays / records of the meshes and instances | "
        f"{stats['geometry_bytes'] / MIB:.1f} / "
        f"{(stats['description_bytes'] - stats['geometry_bytes']) / MIB:.1f} MiB |",
        f"| engine: Embree's structures | {stats['accel_bytes'] / MIB:.1f} MiB |",
        f"| resident memory: empty scene / scene evaluated / peak | {rss_empty / MIB:.0f} / "
        f"{rss_scene / MIB:.0f} / {peak / MIB:.0f} MiB |",
        "",
        f"Targets: peak memory under 2 GiB ({'met' if ok_mem else 'MISSED'}), export under "
        f"2 s ({'met' if ok_export else 'MISSED'}). Per instance the engine holds "
        f"{(stats['description_bytes'] - stats['geometry_bytes']) / stats['meshes']:.0f} bytes "
        f"of record and about {stats['accel_bytes'] / stats['meshes']:.0f} bytes of Embree "
        f"structure (both over every mesh); per stored triangle "
        f"{stats['geometry_bytes'] / stored:.0f} bytes of arrays. Embree builds one structure per "
        "tree and one over the instances of each motion group.",
        "",
        "![The forest: the still trees on the left, the platform at 0.5c seen where it was when "
        "the light left it, blue where its trees approach the line of sight and red where they "
        "recede](images/forest.png)",
        "",
    ]
    emit(lines, out)


main()
