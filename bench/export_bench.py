"""Export cost of a large mesh from Blender to the engine. Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/export_bench.py -- OUT.md

Builds a grid of about one million triangles and times, best of 3: triangulation and normals in
Blender, the foreach_get copies into numpy, the bridge call (argument checks and the engine's own
copy), and the first render's acceleration-structure build. Writes a Markdown section."""
import os
import sys
import time

import bpy
import numpy as np

from relativistic import _bridge, export

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import best_of, emit, script_args  # noqa: E402


def fresh_grid():
    """A new million-triangle grid, so that no step finds its work cached by an earlier run."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    for mesh in list(bpy.data.meshes):
        bpy.data.meshes.remove(mesh)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=708, y_subdivisions=708, size=10.0)
    return bpy.context.object


def main():
    args = script_args()
    out = args[0] if args else None
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    t_tri = t_normals = t_gets = float("inf")
    for _ in range(3):
        grid = fresh_grid()
        mesh = grid.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
        t = time.perf_counter()
        mesh.calc_loop_triangles()
        t_tri = min(t_tri, time.perf_counter() - t)
        t = time.perf_counter()
        mesh.calc_normals_split()
        t_normals = min(t_normals, time.perf_counter() - t)
        t = time.perf_counter()
        data = export.MeshData(mesh)  # triangles are cached now: this is the copying
        t_gets = min(t_gets, time.perf_counter() - t)
    tris, verts = len(mesh.loop_triangles), len(mesh.vertices)
    bpy.ops.object.camera_add(location=(0, 0, 12))
    scene.camera = bpy.context.object
    depsgraph = bpy.context.evaluated_depsgraph_get()

    eye = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]

    def ship():
        s = _bridge.Scene()
        m = s.add_material("Paint", [{"type": _bridge.CLOSURE_DIFFUSE, "color": (0.5, 0.5, 0.5)}])
        s.add_mesh("Grid", data.positions, data.indices, eye, (0.0, 0.0, 0.0), 0.0,
                   corner_normals=data.normals, corner_uvs=data.uvs,
                   material_indices=np.zeros(data.triangles, np.int32) + m)
        return s
    t_bridge, s = best_of(3, ship)

    def timed_export():
        best_export = best_eval = float("inf")
        for _ in range(3):
            # Tag the mesh so Blender re-evaluates it and the export finds nothing cached, as in
            # a real render; Blender's own evaluation (which every engine waits for) is timed
            # apart.
            grid.data.update()
            t = time.perf_counter()
            dg = bpy.context.evaluated_depsgraph_get()
            best_eval = min(best_eval, time.perf_counter() - t)
            t = time.perf_counter()
            ex = export.Export(dg)
            best_export = min(best_export, time.perf_counter() - t)
        return best_export, best_eval, ex

    # The floor: Blender's foreach_get of the positions and the triangles' vertex indices
    # (as unsigned integers, its own type), which every export needs.
    def floor():
        pos = np.empty(verts * 3, np.float32)
        mesh.vertices.foreach_get("co", pos)
        ix = np.empty(tris * 3, np.uint32)
        mesh.loop_triangles.foreach_get("vertices", ix)
    t_floor, _ = best_of(3, floor)
    # Flat faces and the default material: no normals, no UVs travel.
    t_export, t_eval, ex = timed_export()
    # Smooth faces (vertex normals) and a material reading UVs (an image texture).
    grid.data.polygons.foreach_set("use_smooth", np.ones(len(grid.data.polygons), bool))
    mat = bpy.data.materials.new("Textured")
    mat.use_nodes = True
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.new("Texture", 4, 4)
    mat.node_tree.links.new(tex.outputs["Color"],
                            mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"])
    grid.data.materials.append(mat)
    t_smooth_uv, _, _ = timed_export()
    # One sharp face among smooth ones: split normals per corner, and the UVs.
    grid.data.polygons[0].use_smooth = False
    t_corner_uv, _, ex_corner = timed_export()

    rgba = np.empty(16 * 16 * 4, np.float32)
    settings = {"width": 16, "height": 16, "samples": 1}
    cam = dict(ex.camera, observation_time=0.0)
    t_first, _ = best_of(1, lambda: ex.bridge.render(cam, settings, rgba))
    t_again, _ = best_of(3, lambda: ex.bridge.render(cam, settings, rgba))

    per_m = 1e6 / tris
    rows = [
        ("triangulate (calc_loop_triangles)", t_tri),
        ("split normals (calc_normals_split)", t_normals),
        ("MeshData: foreach_get into numpy, UV gather (flat: no normals)", t_gets),
        ("bridge: checks and the engine's copy", t_bridge),
        ("whole export (Export(depsgraph)): flat faces, a material without UVs", t_export),
        ("whole export: smooth faces (vertex normals), an image texture (UVs)", t_smooth_uv),
        ("whole export: mixed smooth and flat (corner normals), UVs", t_corner_uv),
        ("Blender's foreach_get of positions and triangle indices alone (the floor)", t_floor),
        ("Blender's own depsgraph evaluation, before any engine runs", t_eval),
        ("first render's BVH build (first minus later 16x16 render)", t_first - t_again),
    ]
    lines = [
        "## Export from Blender",
        "",
        f"A grid of {tris} triangles ({verts} vertices, with UVs), exported by the add-on; "
        "best of 3 runs (the BVH build: one run). The whole export ships only what the mesh and its "
        "materials need (no normals for flat faces, vertex normals for smooth ones, UVs only "
        "for a material that reads them).",
        "",
        "| step | seconds | seconds per million triangles |",
        "|---|---|---|",
    ]
    lines += [f"| {name} | {t:.3f} | {t * per_m:.3f} |" for name, t in rows]
    lines += [
        "",
        f"Target: 0.3 s per million triangles. Measured: {t_export * per_m:.2f} s (flat), "
        f"{t_smooth_uv * per_m:.2f} s (smooth, UVs), {t_corner_uv * per_m:.2f} s (corner "
        f"normals, UVs), against {t_floor * per_m:.2f} s that Blender's foreach_get of the "
        "positions and indices takes by itself; the BVH build, which any renderer pays, comes on "
        "top.",
        "",
    ]
    emit(lines, out)


main()
