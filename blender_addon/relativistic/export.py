"""From Blender's evaluated depsgraph to the engine: meshes, materials, camera and settings.

All mesh data moves through foreach_get into typed numpy arrays, handed to the bridge through the
buffer protocol: no per-vertex Python loops. Every problem is raised as ExportError with a message
that names the object."""
import math
import time

import numpy as np

from . import _bridge
from .materials import closure, material_surface, surface, TRANSPARENT
from .properties import VELOCITY_KEY

GEOMETRY_TYPES = {'MESH', 'CURVE', 'SURFACE', 'FONT', 'META'}


class ExportError(Exception):
    """A scene the engine cannot render, with a message naming the object and the problem."""


def read_velocity(obj):
    """The object's `velocity` custom property as a tuple of 3 floats (c = 1); (0, 0, 0) if absent."""
    if obj is None or VELOCITY_KEY not in obj.keys():
        return (0.0, 0.0, 0.0)
    raw = obj[VELOCITY_KEY]
    try:
        v = tuple(float(x) for x in raw)
    except (TypeError, ValueError):
        raise ExportError(f"Object '{obj.name}': the 'velocity' property must be 3 numbers "
                          f"(a fraction of the speed of light per world axis), not {raw!r}")
    if len(v) != 3:
        raise ExportError(f"Object '{obj.name}': the 'velocity' property has {len(v)} components; "
                          "it needs 3 (x, y, z as fractions of the speed of light)")
    if not all(math.isfinite(x) for x in v):
        raise ExportError(f"Object '{obj.name}': the velocity {v} is not finite (NaN or infinity)")
    speed = math.sqrt(sum(x * x for x in v))
    if not speed < 1.0:
        raise ExportError(f"Object '{obj.name}': speed {speed:.6g}c is not below the speed of "
                          f"light (velocity {tuple(round(x, 6) for x in v)}); every object must "
                          "move slower than light")
    return v


def _uv_sphere(radius, segments=32):
    rings = segments // 2
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    pos = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1) * radius
    idx = []
    for j in range(rings):
        for i in range(segments):
            a = j * (segments + 1) + i
            b, c = a + 1, a + segments + 1
            idx += [a, c, c + 1, a, c + 1, b]
    return pos.reshape(-1).astype(np.float32), np.asarray(idx, np.int32)


def light_mesh(light, matrix):
    """A Blender light as an emissive mesh: (positions, indices, radiance, one-sided, matrix).
    Powers follow Blender's units as Cycles interprets them: an area light of power P watts and
    world area A emits radiance P / (4 A) from its front (local -Z); a point light of radius r
    emits P / (4 pi^2 r^2) from a sphere of that radius (its intensity is then P / (4 pi) in every
    direction), corrected for the polygonal sphere's area. Returns None for light types not
    supported yet."""
    color = tuple(light.color)[:3]
    if light.type == 'AREA':
        sx = light.size
        sy = light.size_y if light.shape in ('RECTANGLE', 'ELLIPSE') else light.size
        if light.shape in ('SQUARE', 'RECTANGLE'):
            pos = np.array([[-sx / 2, -sy / 2, 0], [sx / 2, -sy / 2, 0], [sx / 2, sy / 2, 0],
                            [-sx / 2, sy / 2, 0]], np.float32).reshape(-1)
            idx = np.array([0, 2, 1, 0, 3, 2], np.int32)  # winding normal -Z: the lit side
            local_area = sx * sy
        else:
            n = 64
            ang = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
            ring = np.stack([np.cos(ang) * sx / 2, np.sin(ang) * sy / 2, np.zeros(n)], -1)
            pos = np.concatenate([[[0, 0, 0]], ring]).astype(np.float32).reshape(-1)
            idx = np.array([[0, 1 + (i + 1) % n, 1 + i] for i in range(n)], np.int32).reshape(-1)
            # The polygon's own area, so that the emitted power is exact for the mesh.
            local_area = 0.5 * n * (sx / 2) * (sy / 2) * np.sin(2.0 * np.pi / n)
        m = np.array(matrix)
        scale_area = np.linalg.norm(np.cross(m[:3, 0], m[:3, 1]))
        area = local_area * scale_area
        if not area > 0.0:
            return None
        # Cycles (Blender 3.4) gives an area light of power P and area A the radiance P / (4 A),
        # so that it emits pi/4 of its nominal power; matching Cycles is the contract.
        radiance = tuple(c * light.energy / (4.0 * area) for c in color)
        return pos, idx, radiance, True, matrix_rows(matrix)
    if light.type in ('POINT', 'SPOT'):
        r = max(light.shadow_soft_size, 1e-3)
        pos, idx = _uv_sphere(r)
        # Blender sizes a point light by its radius alone, whatever the object's scale.
        m = np.array(matrix)
        rot = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)
        placed = np.eye(4)
        placed[:3, :3], placed[:3, 3] = rot, m[:3, 3]
        # The emitted power P / (4 pi^2 r^2) * pi * 4 pi r^2 = P for a true sphere; the polygonal
        # sphere is a little smaller (0.992 of the area at 32 segments), so its radiance is
        # raised to emit exactly P, as the disk and ellipse area lights do.
        tri = pos.reshape(-1, 3)[idx.reshape(-1, 3)]
        mesh_area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                         axis=1).sum()
        radiance = tuple(c * light.energy / (np.pi * mesh_area) for c in color)
        # Emitting outward only: rays pass through the light, and the far side must not emit
        # a second time.
        return pos, idx, radiance, True, [tuple(row) for row in placed]
    return None


def spot_shape(light):
    """A spot light's cone for the engine: (axis in object coordinates, cos of half the cone,
    smooth), as Cycles shapes it: no light outside the cone, the cosine of the angle inside,
    faded by smoothstep over the blend."""
    cos_half = float(np.cos(0.5 * light.spot_size))
    return (0.0, 0.0, -1.0, cos_half, (1.0 - cos_half) * light.spot_blend)


class MeshData:
    """Triangulated arrays of one evaluated mesh, shared by all its instances."""

    def __init__(self, mesh):
        mesh.calc_loop_triangles()
        tris = mesh.loop_triangles
        n_tri, n_vert = len(tris), len(mesh.vertices)
        self.positions = np.empty(n_vert * 3, np.float32)
        mesh.vertices.foreach_get("co", self.positions)
        self.indices = np.empty(n_tri * 3, np.int32)
        tris.foreach_get("vertices", self.indices)
        # Split normals honour smooth and flat faces, auto smooth and custom normals alike.
        mesh.calc_normals_split()
        self.normals = np.empty(n_tri * 9, np.float32)
        tris.foreach_get("split_normals", self.normals)
        # One slot or none: every triangle uses slot 0, and the copy can be skipped.
        self.material_indices = np.zeros(n_tri, np.int32)
        if len(mesh.materials) > 1:
            tris.foreach_get("material_index", self.material_indices)
        self.uvs = None
        uv_layer = mesh.uv_layers.active
        if uv_layer is not None and n_tri:
            loop_uv = np.empty(len(mesh.loops) * 2, np.float32)
            uv_layer.data.foreach_get("uv", loop_uv)
            loops = np.empty(n_tri * 3, np.int32)
            tris.foreach_get("loops", loops)
            self.uvs = loop_uv.reshape(-1, 2)[loops].reshape(-1)
        self.triangles = n_tri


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
            ne = len(mesh.edges)
            creases = np.empty(ne, np.float32)
            mesh.edges.foreach_get("crease", creases)
            sel = creases > 0.0
            if sel.any():
                ev = np.empty(ne * 2, np.int32)
                mesh.edges.foreach_get("vertices", ev)
                self.crease_edges = np.ascontiguousarray(ev.reshape(-1, 2)[sel])
                self.crease_values = np.ascontiguousarray(creases[sel])
            if len(mesh.vertex_creases):
                vc = np.empty(nv, np.float32)
                mesh.vertex_creases[0].data.foreach_get("value", vc)
                if (vc > 0.0).any():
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


def matrix_rows(m):
    return [tuple(row) for row in m]


class Export:
    """The engine scene built from one depsgraph, plus what the render needs to know."""

    def __init__(self, depsgraph):
        t_start = time.perf_counter()
        scene = depsgraph.scene
        settings = scene.relativistic
        self.scene_name = scene.name
        self.warnings = []
        self.bridge = _bridge.Scene()
        self.light_speed = settings.light_speed
        self.reference_time = settings.reference_time * settings.light_speed
        self.meshes = 0
        self.triangles = 0
        self.subdivided = 0
        self.lights = 0
        self.mesh_indices = {}  # object (or instance) name -> engine mesh index
        self._render = depsgraph.mode == 'RENDER'
        self.velocities = set()
        self._materials = {}
        self._images = {}
        self._mesh_cache = {}
        self._export_objects(depsgraph)
        self.camera = self._export_camera(depsgraph, scene)
        self.background, self.background_image = self._export_world(scene)
        self.seconds = time.perf_counter() - t_start

    def _material_index(self, mat):
        key = mat.name_full if mat is not None else None
        index = self._materials.get(key)
        if index is None:
            surf, warning = material_surface(mat)
            if warning:
                self.warnings.append(warning)
            name = mat.name if mat is not None else "(no material)"
            index = self._add_surface(name, surf)
            self._materials[key] = index
        return index

    def _add_surface(self, name, surf):
        """Adds a material made of a surface's closures and emission."""
        closures = []
        for c in surf["closures"]:
            c = dict(c)
            node = c.pop("image_node")
            c["image"] = self._image_index(node) if node is not None else 0
            closures.append(c)
        emits = any(surf["emission"])
        return self.bridge.add_material(name, closures, surf["emission"],
                                        surf["kelvin"] if emits else 0.0)

    def _export_world(self, scene):
        """The World's background: (colour times strength, 1 + environment image index or 0).
        An Environment Texture (equirectangular, default mapping) may feed the colour."""
        world = scene.world
        if world is None:
            return (0.0, 0.0, 0.0), 0
        if not world.use_nodes or world.node_tree is None:
            return tuple(world.color), 0
        bg = next((n for n in world.node_tree.nodes if n.type == 'BACKGROUND'), None)
        if bg is None or bg.inputs['Strength'].is_linked:
            self.warnings.append(f"World '{world.name}': its nodes are not supported; black")
            return (0.0, 0.0, 0.0), 0
        strength = bg.inputs['Strength'].default_value
        color = bg.inputs['Color']
        if not color.is_linked:
            return tuple(c * strength for c in color.default_value[:3]), 0
        tex = color.links[0].from_node
        if tex.type == 'TEX_ENVIRONMENT' and tex.image is not None and \
                tex.projection == 'EQUIRECTANGULAR' and not tex.inputs['Vector'].is_linked:
            return (strength, strength, strength), self._image_index(tex) + 1
        self.warnings.append(f"World '{world.name}': a '{tex.name}' node feeds the background; "
                             "rendered black")
        return (0.0, 0.0, 0.0), 0

    def _image_index(self, node):
        """Ships an Image Texture's image once, as linear RGBA floats."""
        img = node.image
        key = img.name_full
        if key in self._images:
            return self._images[key]
        if node.interpolation != 'Linear' or getattr(node, 'extension', 'REPEAT') != 'REPEAT':
            self.warnings.append(f"Image '{img.name}': rendered with linear interpolation and "
                                 "repeat extension")
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        # Byte sRGB images keep their encoded values; like Cycles, the engine decodes them to
        # scene-linear after filtering.
        srgb = img.colorspace_settings.name == 'sRGB' and not img.is_float
        index = self.bridge.add_image(img.name, px, w, h, srgb)
        self._images[key] = index
        return index

    def _export_objects(self, depsgraph):
        for inst in depsgraph.object_instances:
            obj = inst.object
            if obj.type == 'LIGHT':
                self._export_light(inst)
                continue
            if obj.type not in GEOMETRY_TYPES:
                continue
            original = obj.original
            # An instance moves with its instancer (a collection-instance empty or a particle
            # system's object) when that carries a velocity, else with its own object.
            mover = original
            if inst.is_instance and inst.parent is not None and \
                    VELOCITY_KEY in inst.parent.original.keys():
                mover = inst.parent.original
            velocity = read_velocity(mover)
            name = original.name if not inst.is_instance else \
                f"{original.name} (instanced by {inst.parent.original.name})"
            mod = subdivision_modifier(original, self._render)
            if mod is not None:
                self._export_cage(original, mod, name, inst.matrix_world, velocity)
                continue
            data = self._mesh_data(obj)
            if data is None or data.triangles == 0:
                continue
            slots = [self._material_index(s.material) for s in obj.material_slots] or \
                [self._material_index(None)]
            lut = np.asarray(slots, np.int32)
            material_indices = lut[np.clip(data.material_indices, 0, len(slots) - 1)]
            try:
                index = self.bridge.add_mesh(
                    name, data.positions, data.indices, matrix_rows(inst.matrix_world), velocity,
                    self.reference_time, corner_normals=data.normals, corner_uvs=data.uvs,
                    material_indices=material_indices)
            except _bridge.Error as e:
                raise ExportError(f"Object '{name}': {e}") from None
            self.mesh_indices[name] = index
            self.meshes += 1
            self.triangles += data.triangles
            self.velocities.add(velocity)

    def _export_light(self, inst):
        original = inst.object.original
        light = inst.object.data
        if light.type == 'SUN':
            # A sun shines along its local -Z: the light is towards +Z.
            m = np.array(inst.matrix_world)
            try:
                self.bridge.add_distant_light(
                    original.name, tuple(m[:3, 2]), max(light.angle, 1e-4),
                    tuple(c * light.energy for c in tuple(light.color)[:3]),
                    read_velocity(original))
            except _bridge.Error as e:
                raise ExportError(f"Light '{original.name}': {e}") from None
            self.lights += 1
            return
        built = light_mesh(light, inst.matrix_world)
        if built is None:
            self.warnings.append(f"Light '{original.name}': {light.type.lower()} lights are not "
                                 "supported yet; it is left out")
            return
        pos, idx, radiance, one_sided, matrix = built
        velocity = read_velocity(original)
        # As in Cycles, a light is not an object: it emits, but rays pass through it (it casts no
        # shadow and absorbs no light), so its surface is fully transparent.
        mat = self._add_surface(f"{original.name} (light)",
                                surface([closure(TRANSPARENT, (1.0, 1.0, 1.0))], radiance))
        try:
            index = self.bridge.add_mesh(original.name, pos, idx, matrix, velocity,
                                         self.reference_time, material_index=mat,
                                         one_sided_emission=one_sided,
                                         spot=spot_shape(light) if light.type == 'SPOT' else None,
                                         camera_invisible=True)
        except _bridge.Error as e:
            raise ExportError(f"Light '{original.name}': {e}") from None
        self.mesh_indices[original.name] = index
        self.lights += 1
        self.velocities.add(velocity)

    def _export_cage(self, original, mod, name, matrix_world, velocity):
        key = ("cage", original.data.name_full, mod.name)
        cage = self._mesh_cache.get(key)
        if cage is None:
            cage = CageData(original.data, mod, self._render)
            self._mesh_cache[key] = cage
        slots = [self._material_index(s.material) for s in original.material_slots] or \
            [self._material_index(None)]
        lut = np.asarray(slots, np.int32)
        materials = lut[np.clip(cage.face_materials, 0, len(slots) - 1)]
        try:
            index = self.bridge.add_subdiv_mesh(
                name, cage.positions, cage.face_sizes, cage.face_vertices,
                matrix_rows(matrix_world), velocity, self.reference_time, cage.level,
                cage.boundary, cage.uv_interpolation, cage.limit,
                crease_edges=cage.crease_edges, crease_values=cage.crease_values,
                vertex_creases=cage.vertex_creases, face_uvs=cage.face_uvs,
                face_materials=materials, quality=cage.quality)
        except _bridge.Error as e:
            raise ExportError(f"Object '{name}': {e}") from None
        self.mesh_indices[name] = index
        self.meshes += 1
        self.subdivided += 1
        # Each refined level quadruples the quads: 2 triangles per final quad.
        self.triangles += int(cage.face_sizes.sum()) * 2 * 4 ** (cage.level - 1)
        self.velocities.add(velocity)

    def _mesh_data(self, obj):
        # Linked duplicates and instances share one evaluated mesh: triangulate it once. With
        # modifiers the evaluated mesh belongs to the object.
        key = None
        if obj.type == 'MESH' and obj.data is not None:
            key = ("object", obj.original.name_full) if len(obj.modifiers) else \
                ("mesh", obj.data.name_full)
        if key is not None and key in self._mesh_cache:
            return self._mesh_cache[key]
        if obj.type == 'MESH':
            data = MeshData(obj.data)
        else:
            mesh = obj.to_mesh()
            try:
                data = MeshData(mesh) if mesh is not None else None
            finally:
                obj.to_mesh_clear()
        if key is not None:
            self._mesh_cache[key] = data
        return data

    def _export_camera(self, depsgraph, scene):
        cam_obj = scene.camera
        if cam_obj is None:
            raise ExportError(f"Scene '{scene.name}' has no active camera; add a camera and make "
                              "it active (Scene Properties > Camera)")
        if cam_obj.type != 'CAMERA':
            raise ExportError(f"Object '{cam_obj.name}' is the scene camera but is not a camera")
        cam_eval = cam_obj.evaluated_get(depsgraph)
        cam = cam_eval.data
        if cam.type == 'PANO':
            raise ExportError(f"Camera '{cam_obj.name}': panoramic cameras are not supported; "
                              "use Perspective or Orthographic")
        fit = {'AUTO': _bridge.SENSOR_FIT_AUTO, 'HORIZONTAL': _bridge.SENSOR_FIT_HORIZONTAL,
               'VERTICAL': _bridge.SENSOR_FIT_VERTICAL}[cam.sensor_fit]
        return {
            "type": _bridge.CAMERA_ORTHOGRAPHIC if cam.type == 'ORTHO'
            else _bridge.CAMERA_PERSPECTIVE,
            "matrix_world": matrix_rows(cam_eval.matrix_world),
            "focal_length": cam.lens,
            "sensor_width": cam.sensor_width,
            "sensor_height": cam.sensor_height,
            "sensor_fit": fit,
            "shift_x": cam.shift_x,
            "shift_y": cam.shift_y,
            "ortho_scale": cam.ortho_scale,
            "clip_start": cam.clip_start,
            "clip_end": cam.clip_end,
            "velocity": read_velocity(cam_obj),
            "reference_time": self.reference_time,
        }


def observation_time(scene):
    """Lab time t0 (seconds) of the frame being rendered, as the brief defines it."""
    r = scene.render
    return (scene.frame_current + scene.frame_subframe) * r.fps_base / r.fps
