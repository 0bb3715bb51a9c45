"""Mesh data and subdivision cages: evaluated meshes through foreach_get into typed arrays (no
per-vertex Python loops), and the Subdivision Surface modifiers the engine refines itself."""
import hashlib

import numpy as np

from .. import _bridge, compat
from . import nodes

GEOMETRY_TYPES = {'MESH', 'CURVE', 'SURFACE', 'FONT', 'META'}


class MeshData:
    """Triangulated arrays of one evaluated mesh, shared by all its instances.

    Index arrays are read as unsigned 32-bit integers, the type Blender stores them in, which
    lets foreach_get copy them whole (as signed integers it converts them one by one, 5-7
    times slower). Normals travel as Blender keeps them: per vertex for a mesh that is all
    smooth, none for one that is all flat (the engine then takes each triangle's own normal,
    as Cycles does), per corner only when they differ between a vertex's faces. UVs are read
    only when `uvs` says a material reads them."""

    def __init__(self, mesh, uvs=True):
        mesh.calc_loop_triangles()
        tris = mesh.loop_triangles
        n_tri, n_vert = len(tris), len(mesh.vertices)
        self.positions = np.empty(n_vert * 3, np.float32)
        mesh.vertices.foreach_get("co", self.positions)
        self.indices = np.empty(n_tri * 3, np.uint32)
        tris.foreach_get("vertices", self.indices)
        self.normals = self.vertex_normals = None
        domain = compat.normals_domain(mesh)
        if domain == 'POINT':
            self.vertex_normals = compat.vertex_normals(mesh)
        elif domain == 'CORNER':
            # Split normals honour smooth and flat faces, auto smooth and custom normals alike.
            compat.prepare_split_normals(mesh)
            self.normals = np.empty(n_tri * 9, np.float32)
            tris.foreach_get("split_normals", self.normals)
        # One slot or none: every triangle uses slot 0, and the copy can be skipped.
        self.material_indices = np.zeros(n_tri, np.int32)
        if len(mesh.materials) > 1:
            tris.foreach_get("material_index", self.material_indices)
        self.uvs = self.tangents = None
        uv_layer = mesh.uv_layers.active
        tangents = uv_layer is not None and nodes.uses_tangents(mesh.materials)
        if uv_layer is not None and n_tri and (uvs or tangents):
            loop_uv = np.empty(len(mesh.loops) * 2, np.float32)
            uv_layer.data.foreach_get("uv", loop_uv)
            loops = np.empty(n_tri * 3, np.uint32)
            tris.foreach_get("loops", loops)
            # A corner's (u, v) as one 8-byte item: one gather instead of a 2-D one.
            self.uvs = loop_uv.view(np.uint64)[loops].view(np.float32)
            if tangents:
                self.tangents = _tangents(mesh, uv_layer, loops)
        self.attribute = self.attribute_note = None
        names = nodes.attribute_names(mesh.materials) if n_tri else []
        if names:
            self.attribute, self.attribute_note = _corner_attribute(mesh, tris, names)
        self.triangles = n_tri
        self._digest = None

    @property
    def shape(self):
        """What two meshes must share to be the same geometry, known without reading them."""
        return (len(self.positions), self.triangles)

    @property
    def digest(self):
        """A digest of every array shipped (computed on first use): meshes with equal digests
        are the same geometry, which the export ships once and places as instances."""
        if self._digest is None:
            self._digest = self._compute_digest()
        return self._digest

    def _compute_digest(self):
        h = hashlib.blake2b(digest_size=20)
        for a in (self.positions, self.indices, self.normals, self.vertex_normals,
                  self.material_indices, self.uvs, self.tangents, self.attribute):
            h.update(b"-" if a is None else memoryview(np.ascontiguousarray(a)).cast("B"))
            h.update(len(a).to_bytes(8, "little") if a is not None else b"")
        return h.digest()


def _corner_attribute(mesh, tris, names):
    """The first named attribute ('' : the render colour attribute) as RGBA per triangle
    corner, and a note on what is left out (or None)."""
    name = names[0]
    colors = getattr(mesh, "color_attributes", None)
    if not name and colors is not None and len(colors):
        idx = getattr(colors, "render_color_index", -1)
        if idx is None or idx < 0:
            idx = getattr(colors, "active_color_index", 0)
        name = colors[max(idx, 0)].name
    attr = mesh.attributes.get(name) if name else None
    if attr is None:
        return None, f"attribute '{names[0]}' not found on mesh '{mesh.name}' (read as 0)"
    kinds = {'FLOAT_COLOR': ("color", 4), 'BYTE_COLOR': ("color", 4),
             'FLOAT_VECTOR': ("vector", 3), 'FLOAT': ("value", 1)}
    if attr.data_type not in kinds or attr.domain not in ('POINT', 'CORNER', 'FACE'):
        return None, (f"attribute '{name}' ({attr.data_type.lower()} on the "
                      f"{attr.domain.lower()}s) is not read")
    key, width = kinds[attr.data_type]
    values = np.empty(len(attr.data) * width, np.float32)
    attr.data.foreach_get(key, values)
    values = values.reshape(-1, width)
    rgba = np.ones((len(values), 4), np.float32)
    rgba[:, :min(width, 3)] = values[:, :3] if width > 1 else values
    if width == 1:
        rgba[:, 1] = rgba[:, 2] = values[:, 0]
    if width == 4:
        rgba[:, 3] = values[:, 3]
    n_tri = len(tris)
    if attr.domain == 'CORNER':
        idx = np.empty(n_tri * 3, np.int32)
        tris.foreach_get("loops", idx)
    elif attr.domain == 'POINT':
        idx = np.empty(n_tri * 3, np.int32)
        tris.foreach_get("vertices", idx)
    else:
        poly = np.empty(n_tri, np.int32)
        tris.foreach_get("polygon_index", poly)
        idx = np.repeat(poly, 3)
    note = None
    if len(set(names)) > 1:
        note = (f"mesh '{mesh.name}': its materials read several attributes; all read "
                f"'{name}'")
    return np.ascontiguousarray(rgba[idx].reshape(-1)), note


def _tangents(mesh, uv_layer, loops):
    """Blender's MikkTSpace tangents and bitangent signs per triangle corner, for tangent-space
    normal maps; None where Blender cannot compute them (the engine then takes each triangle's
    UV gradient)."""
    try:
        mesh.calc_tangents(uvmap=uv_layer.name)
    except RuntimeError:
        return None
    n = len(mesh.loops)
    t = np.empty(n * 3, np.float32)
    mesh.loops.foreach_get("tangent", t)
    sign = np.empty(n, np.float32)
    mesh.loops.foreach_get("bitangent_sign", sign)
    mesh.free_tangents()
    return np.ascontiguousarray(np.concatenate([t.reshape(-1, 3), sign[:, None]], axis=1)[loops]
                                .reshape(-1))


BOUNDARY = {'ALL': _bridge.SUBDIV_BOUNDARY_SMOOTH_ALL,
            'PRESERVE_CORNERS': _bridge.SUBDIV_BOUNDARY_KEEP_CORNERS}
UV_SMOOTH = {'NONE': _bridge.SUBDIV_UV_LINEAR_ALL,
             'PRESERVE_CORNERS': _bridge.SUBDIV_UV_LINEAR_CORNERS_ONLY,
             'PRESERVE_CORNERS_AND_JUNCTIONS': _bridge.SUBDIV_UV_LINEAR_CORNERS_PLUS1,
             'PRESERVE_CORNERS_JUNCTIONS_AND_CONCAVE': _bridge.SUBDIV_UV_LINEAR_CORNERS_PLUS2,
             'PRESERVE_BOUNDARIES': _bridge.SUBDIV_UV_LINEAR_BOUNDARIES,
             'SMOOTH_ALL': _bridge.SUBDIV_UV_LINEAR_NONE}


# Subdivision modifiers switched off for the duration of a render, as (object, modifier) names:
# Blender then skips subdividing them itself, and the engine refines their cages instead.
_suspended = set()


def subdivision_modifier(obj, render):
    """The object's Catmull-Clark Subdivision Surface modifier when the engine can refine the
    control cage itself: it is the only modifier enabled for this kind of evaluation (or one
    suspended for this render), with a level above 0, and the mesh has no shape keys (then the
    cage is the mesh as modelled). Otherwise None, and Blender's evaluated mesh is shipped."""
    if obj.type != 'MESH' or obj.data is None or obj.data.shape_keys is not None:
        return None
    enabled = [m for m in obj.modifiers if (m.show_render if render else m.show_viewport) or
               (render and (obj.name, m.name) in _suspended)]
    if len(enabled) != 1:
        return None
    mod = enabled[0]
    if mod.type != 'SUBSURF' or mod.subdivision_type != 'CATMULL_CLARK':
        return None
    level = mod.render_levels if render else mod.levels
    return mod if level > 0 else None


class CageData:
    """The control cage of a subdivision surface as flat arrays: polygons, creases, UVs."""

    def __init__(self, mesh, mod, render):
        nv, nf, nl = len(mesh.vertices), len(mesh.polygons), len(mesh.loops)
        self.positions = np.empty(nv * 3, np.float32)
        mesh.vertices.foreach_get("co", self.positions)
        self.face_sizes = np.empty(nf, np.int32)
        mesh.polygons.foreach_get("loop_total", self.face_sizes)
        starts = np.empty(nf, np.int32)
        mesh.polygons.foreach_get("loop_start", starts)
        loop_vertex = np.empty(nl, np.int32)
        mesh.loops.foreach_get("vertex_index", loop_vertex)
        # Corners in polygon order (loops are normally already stored that way).
        order = np.repeat(starts - np.concatenate(([0], np.cumsum(self.face_sizes)[:-1])),
                          self.face_sizes) + np.arange(nl, dtype=np.int64)
        self.face_vertices = loop_vertex[order]
        self.crease_edges = self.crease_values = self.vertex_creases = None
        if mod.use_creases:
            creases = compat.edge_creases(mesh)
            sel = creases > 0.0 if creases is not None else None
            if sel is not None and sel.any():
                ev = np.empty(len(mesh.edges) * 2, np.int32)
                mesh.edges.foreach_get("vertices", ev)
                self.crease_edges = np.ascontiguousarray(ev.reshape(-1, 2)[sel])
                self.crease_values = np.ascontiguousarray(creases[sel])
            vc = compat.vertex_creases(mesh)
            if vc is not None and (vc > 0.0).any():
                self.vertex_creases = vc
        self.face_uvs = None
        if mesh.uv_layers.active is not None:
            loop_uv = np.empty(nl * 2, np.float32)
            mesh.uv_layers.active.data.foreach_get("uv", loop_uv)
            self.face_uvs = np.ascontiguousarray(loop_uv.reshape(-1, 2)[order].reshape(-1))
        self.face_materials = np.zeros(nf, np.int32)
        if len(mesh.materials) > 1:
            mesh.polygons.foreach_get("material_index", self.face_materials)
        self.level = mod.render_levels if render else mod.levels
        self.boundary = BOUNDARY[mod.boundary_smooth]
        self.uv_interpolation = UV_SMOOTH[mod.uv_smooth]
        self.limit = bool(mod.use_limit_surface)
        self.quality = int(mod.quality)
        self.faces = nf


def suspend_subdivision(scene):
    """Before a render: switches off each Subdivision Surface modifier the engine will refine
    itself, so that Blender does not subdivide the mesh first. Only the modifier's render
    visibility changes, and restore_subdivision() puts it back."""
    if scene.render.engine != 'RELATIVISTIC':
        return
    for obj in scene.objects:
        mod = subdivision_modifier(obj, True)
        if mod is not None and mod.show_render:
            mod.show_render = False
            _suspended.add((obj.name, mod.name))


def restore_subdivision():
    """After a render (finished or cancelled), and before any file is saved or loaded."""
    import bpy
    for obj_name, mod_name in list(_suspended):
        obj = bpy.data.objects.get(obj_name)
        mod = obj.modifiers.get(mod_name) if obj is not None else None
        if mod is not None:
            mod.show_render = True
    _suspended.clear()
