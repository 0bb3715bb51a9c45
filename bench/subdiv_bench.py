"""Subdivision export: a 10 000-face cage at level 3, shipped as the cage and refined by the
engine, against shipping Blender's evaluated (subdivided) mesh. Run through the launcher:

    relativistic-blender -b --factory-startup --python bench/subdiv_bench.py -- OUT.md

Times are best of 3; memory is the bytes of the arrays handed to the bridge."""
import os
import sys
import time

import bpy
import numpy as np

from relativistic import _bridge, export

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import best_of, emit, script_args  # noqa: E402

EYE = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def nbytes(*arrays):
    return sum(a.nbytes for a in arrays if a is not None)


def main():
    args = script_args()
    out = args[0] if args else None
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    cage_kind = args[1] if len(args) > 1 else "suzanne"
    if cage_kind == "sphere":
        bpy.ops.mesh.primitive_uv_sphere_add(segments=100, ring_count=101, radius=2.0)
    else:
        # An organic cage: Suzanne with two levels applied (about 8 000 faces, valences 3 to 6).
        bpy.ops.mesh.primitive_monkey_add()
        pre = bpy.context.object.modifiers.new("Pre", 'SUBSURF')
        pre.levels = 2
        bpy.ops.object.modifier_apply(modifier="Pre")
    obj = bpy.context.object
    mod = obj.modifiers.new("Subdivision", 'SUBSURF')
    mod.levels = mod.render_levels = 3
    faces = len(obj.data.polygons)

    # Blender's own evaluation of the modifier, which shipping the evaluated mesh requires.
    def evaluate():
        obj.data.update()
        return bpy.context.evaluated_depsgraph_get()
    t_eval, depsgraph = best_of(3, evaluate)
    evaluated = obj.evaluated_get(depsgraph).data
    tris = None

    def cage_path():
        cage = export.CageData(obj.data, mod, False)
        s = _bridge.Scene()
        m = s.add_material("Paint", [{"type": _bridge.CLOSURE_DIFFUSE, "color": (0.5, 0.5, 0.5)}])
        s.add_subdiv_mesh("Sphere", cage.positions, cage.face_sizes, cage.face_vertices, EYE,
                          (0, 0, 0), 0.0, 3, cage.boundary, cage.uv_interpolation, cage.limit,
                          crease_edges=cage.crease_edges, crease_values=cage.crease_values,
                          face_uvs=cage.face_uvs, material_index=m, quality=cage.quality)
        return cage, s
    t_cage, (cage, _) = best_of(3, cage_path)
    cage_bytes = nbytes(cage.positions, cage.face_sizes, cage.face_vertices, cage.face_uvs,
                        cage.face_materials)

    def evaluated_path():
        data = export.MeshData(evaluated)
        s = _bridge.Scene()
        m = s.add_material("Paint", [{"type": _bridge.CLOSURE_DIFFUSE, "color": (0.5, 0.5, 0.5)}])
        s.add_mesh("Sphere", data.positions, data.indices, EYE, (0, 0, 0), 0.0,
                   corner_normals=data.normals, corner_uvs=data.uvs,
                   material_indices=data.material_indices + m)
        return data, s
    t_full, (data, _) = best_of(3, evaluated_path)
    tris = data.triangles
    full_bytes = nbytes(data.positions, data.indices, data.normals, data.uvs,
                        data.material_indices)

    lines = [
        "## Subdivision surfaces: cage versus evaluated mesh",
        "",
        f"A cage of {faces} faces ({cage_kind}) with a Subdivision Surface modifier at level 3 "
        f"({tris} triangles after refinement); best of 3 runs.",
        "",
        "| path | export seconds | bytes handed to the engine |",
        "|---|---|---|",
        f"| cage: arrays of the cage, refinement by OpenSubdiv in the engine | {t_cage:.3f} | "
        f"{cage_bytes / 1e6:.2f} MB |",
        f"| evaluated mesh: Blender's subdivided mesh through foreach_get | {t_full:.3f} | "
        f"{full_bytes / 1e6:.2f} MB |",
        f"| (Blender's own evaluation of the modifier, paid before the evaluated path) | "
        f"{t_eval:.3f} | |",
        "",
        f"Shipping the cage takes {t_cage / t_full:.2f}x the time of shipping the evaluated "
        f"mesh and hands over {cage_bytes / full_bytes:.3f}x the bytes. During a render the "
        "add-on switches the modifier off, so Blender does not subdivide first: end to end the "
        f"cage path costs {t_cage:.2f} s against {t_eval + t_full:.2f} s (Blender's evaluation "
        "plus shipping) for the evaluated mesh.",
        "",
    ]
    emit(lines, out)


main()
