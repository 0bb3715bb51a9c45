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
        data = export.MeshData(mesh)  # both calls above are now cached: this is the copying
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

    t_export = t_eval = float("inf")
    for _ in range(3):
        # Tag the mesh so Blender re-evaluates it and the export finds nothing cached, as in a
        # real render; Blender's own evaluation (which every engine waits for) is timed apart.
        grid.data.update()
        t = time.perf_counter()
        dg = bpy.context.evaluated_depsgraph_get()
        t_eval = min(t_eval, time.perf_counter() - t)
        t = time.perf_counter()
        ex = export.Export(dg)
        t_export = min(t_export, time.perf_counter() - t)

    rgba = np.empty(16 * 16 * 4, np.float32)
    settings = {"width": 16, "height": 16, "samples": 1}
    cam = dict(ex.camera, observation_time=0.0)
    t_first, _ = best_of(1, lambda: ex.bridge.render(cam, settings, rgba))
    t_again, _ = best_of(3, lambda: ex.bridge.render(cam, settings, rgba))

    per_m = 1e6 / tris
    rows = [
        ("triangulate (calc_loop_triangles)", t_tri),
        ("split normals (calc_normals_split)", t_normals),
        ("foreach_get into numpy, UV gather", t_gets),
        ("bridge: checks and the engine's copy", t_bridge),
        ("whole export (Export(depsgraph)): the cost of shipping", t_export),
        ("Blender's own depsgraph evaluation, before any engine runs", t_eval),
        ("first render's BVH build (first minus later 16x16 render)", t_first - t_again),
    ]
    lines = [
        "## Export from Blender",
        "",
        f"A grid of {tris} triangles ({verts} vertices, with corner normals and "
        "UVs), exported by the add-on; best of 3 runs (the BVH build: one run).",
        "",
        "| step | seconds | seconds per million triangles |",
        "|---|---|---|",
    ]
    lines += [f"| {name} | {t:.3f} | {t * per_m:.3f} |" for name, t in rows]
    lines += [
        "",
        f"Target: shipping a million-triangle mesh adds less than 1 s to a render. Measured: "
        f"{t_export * per_m:.2f} s per million triangles for the whole export; the BVH build, "
        "which any renderer pays, comes on top.",
        "",
    ]
    emit(lines, out)


main()
