"""From Blender's evaluated depsgraph to the engine: objects and instances, meshes and
subdivision cages (meshes.py), materials (materials.py), lights (lights.py), the World
(world.py), the camera (camera.py), velocities and time (motion.py).

All mesh data moves through foreach_get into typed numpy arrays, handed to the bridge through the
buffer protocol: no per-vertex Python loops. Every problem is raised as ExportError with a message
that names the object."""
import math
import time

import numpy as np

from .. import _bridge, compat
from .camera import camera_description
from .errors import ExportError
from .lights import light_description
from . import nodes
from .materials import material_surface
from .meshes import (GEOMETRY_TYPES, CageData, MeshData, _suspended,  # noqa: F401 (re-exported)
                     restore_subdivision, subdivision_modifier, suspend_subdivision)  # noqa: F401
from .motion import matrix_rows, observation_time, read_velocity  # noqa: F401
from .world import world_background
from . import worldlines


def collapsed(matrix):
    """Whether a world matrix squashes its object to nothing (an object scaled to zero, a common
    way to hide one): its linear part has no inverse."""
    det = float(np.linalg.det(np.array(matrix)[:3, :3]))
    return not (abs(det) > 0.0) or not np.isfinite(1.0 / det)
from ..properties import VELOCITY_KEY


class Export:
    """The engine scene built from one depsgraph, plus what the render needs to know."""

    def __init__(self, depsgraph, engine=None):
        """`engine`: the RenderEngine of a final render, whose frame_set samples animated
        objects' world-lines (worldlines.py); without it every object is taken at its pose of
        this frame."""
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
        self.instances = 0  # meshes placed as instances of geometry already shipped
        self.mesh_indices = {}  # object (or instance) name -> engine mesh index
        self._render = depsgraph.mode == 'RENDER'
        self.velocities = set()
        self._materials = {}
        self._reads_uvs = {}  # engine material -> whether its node program reads UVs
        self._images = {}
        self._mesh_cache = {}
        # (geometry: a mesh's arrays, by identity, or a cage's key; material indices) ->
        # (engine mesh, triangles): what was shipped, which a repeat places again
        self._placed = {}
        # (shape, material indices) -> the meshes shipped with them (held, so that their ids
        # stay theirs)
        self._shapes = {}
        # per instance looked at: [identity, engine mesh (None: none; -1: a light), pose,
        # velocity, Object Info key], which moves() compares with a later evaluation
        self._walk = []
        self._light_velocities = set()
        self.world_lines = None
        self.pieces = 0  # inertial pieces added beyond each animated object's first
        if engine is not None and self._render:
            bounces = settings.max_bounces if settings.integrator == 'PATH' else 0
            self.world_lines = worldlines.sample(engine, depsgraph,
                                                 self._exported_instances(depsgraph), bounces)
            if self.world_lines is not None:
                self.warnings.extend(self.world_lines.notes)
        self._export_objects(depsgraph)
        # The engine holds its own copy: the arrays are not kept.
        self._mesh_cache = self._placed = self._shapes = None
        try:
            self.camera = camera_description(depsgraph, scene, self.reference_time,
                                             self.light_speed)
            moving = self.world_lines.camera if self.world_lines is not None else None
            if moving is not None:
                # An animated camera observes at t0 with its pose and velocity there.
                self.camera["matrix_world"], self.camera["velocity"] = moving
                self.camera["reference_time"] = observation_time(scene) * self.light_speed
        except ExportError as e:
            if self._render:
                raise
            # The viewport renders from the view without a (usable) scene camera.
            self.camera = None
            self.warnings.append(str(e))
        self.background, self.background_image, world = world_background(
            scene, self._image_index, self.warnings)
        if world is not None:
            ops, data, registers = world.finish(lambda n: self._image_index(n, "the World"))
            self.bridge.set_world(scene.world.name, ops, data, registers, world.world_color)
        self.seconds = time.perf_counter() - t_start

    def moves(self, depsgraph):
        """Brings the export up to a later evaluation of the same scene in which objects only
        moved (new poses or velocities; nothing added, removed, reshaped or reshaded): each
        mesh that moved is placed anew (the engine rebuilds only its motion group), and the
        camera is read again. Returns how many moved, or None when the scene changed in any
        other way (then it must be exported anew)."""
        scene = depsgraph.scene
        if self.world_lines is not None:
            return None  # (world-lines are sampled for one observation time)
        pending = []
        seen = 0
        # (One pass: an object instance is valid only while the depsgraph iterates it.)
        for inst, ident in self._exported_instances(depsgraph):
            if seen == len(self._walk) or ident != self._walk[seen][0]:
                return None
            entry = self._walk[seen]
            seen += 1
            rows = matrix_rows(inst.matrix_world)
            velocity = read_velocity(inst.object.original if entry[1] == -1 else
                                     self._mover(inst))
            info = self._info_key(inst.object.original)
            if info != entry[4]:
                if entry[1] is None or entry[1] == -1:
                    return None
                # The Object Info node's colour or pass index (animated): read again.
                self._object_info(entry[1], inst, inst.object.original)
                entry[4] = info
            if rows == entry[2] and velocity == entry[3]:
                continue
            # A light, or an instance the export left out (or would now): exported anew.
            if entry[1] is None or entry[1] == -1 or collapsed(inst.matrix_world):
                return None
            pending.append((entry, rows, velocity))
        if seen != len(self._walk):
            return None
        camera = camera_description(depsgraph, scene, self.reference_time, self.light_speed)
        for entry, rows, velocity in pending:
            try:
                self.bridge.set_placement(entry[1], rows, velocity, self.reference_time)
            except _bridge.Error as e:
                raise ExportError(f"Scene '{scene.name}': {e}") from None
            entry[2], entry[3] = rows, velocity
        self.camera = camera
        if pending:
            self.velocities = {e[3] for e in self._walk if e[1] is not None and e[1] != -1} | \
                self._light_velocities
        return len(pending)

    def _material_index(self, mat, user):
        """The engine index of a material, added on first use (by object `user`, which
        messages about it name)."""
        key = mat.name_full if mat is not None else None
        index = self._materials.get(key)
        if index is None:
            surf, warning = material_surface(mat)
            if warning:
                self.warnings.append(warning)
            name = mat.name if mat is not None else "(no material)"
            index = self._add_surface(name, surf, f"material '{name}' of object '{user}'")
            self._materials[key] = index
        return index

    def _add_surface(self, name, surf, where=None):
        """Adds a material made of a surface's closures, emission and node program."""
        # What the export kept for itself (the layer tokens, a normal the program now binds)
        # stays here; textures reach the engine through the node program.
        closures = [{k: v for k, v in c.items() if k not in ("layer_of", "beneath", "normal")}
                    for c in surf["closures"]]
        emits = any(surf["emission"])
        program = surf.get("program")
        extra = {}
        if program is not None:
            ops, data, registers = program.finish(lambda n: self._image_index(n, where))
            extra = {"program": ops, "data": data, "registers": registers}
        index = self.bridge.add_material(name, closures, surf["emission"],
                                         surf["kelvin"] if emits else 0.0, **extra)
        self._reads_uvs[index] = program is not None and "UV" in program.coords
        return index

    def _image_index(self, node, where=None):
        """Ships an Image Texture's image once, as linear RGBA floats. An image whose pixels
        cannot be had (a missing file) is magenta, as in Cycles, with a warning naming the
        image, its file and where it is used."""
        img = node.image
        key = img.name_full
        if key in self._images:
            return self._images[key]
        w, h = img.size
        if not (w > 0 and h > 0) or not img.has_data and not self._loads(img):
            path = img.filepath_from_user() if img.source == 'FILE' else img.source.lower()
            self.warnings.append(f"Image '{img.name}' ({path or 'no file'}), used by "
                                 f"{where or 'the World'}, has no pixels (missing file?); "
                                 "rendered magenta")
            index = self.bridge.add_image(img.name, np.array([1, 0, 1, 1], np.float32), 1, 1,
                                          False)
            self._images[key] = index
            return index
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        # Byte sRGB images keep their encoded values; like Cycles, the engine decodes them to
        # scene-linear after filtering. Byte images travel and stay as bytes (Blender's floats
        # are byte / 255, which rounding recovers exactly): a quarter of the memory.
        srgb = img.colorspace_settings.name == 'sRGB' and not img.is_float
        if not img.is_float:
            px *= 255.0
            np.rint(px, out=px)
            px = px.astype(np.uint8)
        index = self.bridge.add_image(img.name, px, w, h, srgb)
        del px
        self._images[key] = index
        return index

    @staticmethod
    def _loads(img):
        """Whether an image's pixels can be read (Blender loads them on first access)."""
        try:
            return len(img.pixels) > 0
        except RuntimeError:
            return False

    @staticmethod
    def _exported_instances(depsgraph):
        """The depsgraph's object instances the export looks at, each with what identifies it
        from one evaluation to the next."""
        for inst in depsgraph.object_instances:
            # An instancer may hide itself and show only what it instances (a particle
            # emitter's Show Emitter off, a dupli-verts parent): as Cycles, honour it.
            if not inst.show_self:
                continue
            obj = inst.object
            if obj.type != 'LIGHT' and obj.type not in GEOMETRY_TYPES:
                continue
            parent = inst.parent.original.name_full if inst.is_instance and inst.parent else None
            yield inst, (obj.original.name_full, obj.type, parent,
                         tuple(inst.persistent_id) if inst.is_instance else ())

    @staticmethod
    def _mover(inst):
        """The object whose velocity an instance moves with: its instancer (a collection
        instance's empty, a particle system's object) when that carries one, else its own."""
        if inst.is_instance and inst.parent is not None and \
                VELOCITY_KEY in inst.parent.original.keys():
            return inst.parent.original
        return inst.object.original

    def _export_objects(self, depsgraph):
        for inst, ident in self._exported_instances(depsgraph):
            obj = inst.object
            entry = [ident, None, matrix_rows(inst.matrix_world), None,
                     self._info_key(obj.original)]
            self._walk.append(entry)
            if obj.type == 'LIGHT':
                entry[1], entry[3] = -1, read_velocity(obj.original)
                self._export_light(inst, self._pieces(ident, inst, entry[3]))
                continue
            original = obj.original
            # A geometry-nodes instance comes as its instancer's object holding the instanced
            # mesh: its materials are the mesh's own, and it is named after the mesh.
            generated = inst.is_instance and inst.parent is not None and \
                original == inst.parent.original
            velocity = entry[3] = read_velocity(self._mover(inst))
            pieces = self._pieces(ident, inst, velocity)
            if not inst.is_instance:
                name = original.name
            else:
                own = obj.data.name if generated and obj.data is not None else original.name
                name = f"{own} (instanced by {inst.parent.original.name})"
            if collapsed(inst.matrix_world):
                self.warnings.append(f"Object '{name}' is scaled to zero: it covers no pixel "
                                     "and is left out")
                continue
            mod = None if generated else subdivision_modifier(original, self._render)
            if mod is not None:
                entry[1] = self._export_cage(original, mod, name, pieces, inst)
                continue
            if generated:
                mats = [m for m in obj.data.materials] if obj.data is not None else []
            else:
                mats = [s.material for s in obj.material_slots]
            slots = tuple(self._material_index(m, name) for m in mats) or \
                (self._material_index(None, name),)
            # UVs only for materials that read them (a mesh's cache entry says which it has).
            uvs = any(self._reads_uvs.get(i, True) for i in slots)
            key = self._geometry_key(obj)
            data = self._mesh_data(obj, None if key is None else (*key, uvs), uvs)
            if data is None or data.triangles == 0:
                continue
            placed = self._shipped(data, slots)
            if placed is not None:
                # The same geometry with the same materials: placed again, not copied.
                entry[1] = self._add_instance(placed, name, inst, original, pieces)
                continue
            if data.attribute_note:
                self.warnings.append(f"Object '{name}': {data.attribute_note}")
            lut = np.asarray(slots, np.int32)
            material_indices = lut[np.clip(data.material_indices, 0, len(slots) - 1)]
            rows, velocity, reference_time = pieces[0][:3]
            try:
                index = self.bridge.add_mesh(
                    name, data.positions, data.indices, rows, velocity,
                    reference_time, corner_normals=data.normals,
                    vertex_normals=data.vertex_normals, corner_uvs=data.uvs,
                    material_indices=material_indices, corner_tangents=data.tangents,
                    corner_attribute=data.attribute)
            except _bridge.Error as e:
                raise ExportError(f"Object '{name}': {e}") from None
            self._placed[id(data), slots] = (index, data.triangles)
            self._shapes.setdefault((data.shape, slots), []).append(data)
            self.mesh_indices[name] = index
            entry[1] = index
            self._object_info(index, inst, original)
            self.meshes += 1
            self.triangles += data.triangles
            self.velocities.add(velocity)
            self._chain(index, name, pieces, inst, original)

    def _pieces(self, ident, inst, velocity):
        """The inertial pieces (worldlines.Piece) an instance is rendered as: one, alive always,
        unless it is animated."""
        lines = self.world_lines
        if lines is not None and ident in lines.pieces:
            return lines.pieces[ident]
        return [worldlines.Piece(matrix_rows(inst.matrix_world), velocity, self.reference_time)]

    def _turn(self, index, piece, what):
        """Sets engine mesh `index` turning as its piece does."""
        if piece.spin == (0.0, 0.0, 0.0):
            return
        try:
            self.bridge.set_spin(index, piece.spin)
        except _bridge.Error as e:
            raise ExportError(f"{what}: its animation turns it too fast between frames "
                              f"{piece.frames[0]:.2f} and {piece.frames[1]:.2f}: {e}") from None

    def _chain(self, index, name, pieces, inst, original):
        """The rest of an animated object's world-line after its first piece (engine mesh
        `index`): each an instance of it, alive over its own span."""
        what = f"Object '{name}'"
        self._turn(index, pieces[0], what)
        if len(pieces) == 1:
            return
        try:
            self.bridge.set_lifetime(index, pieces[0].alive_from, pieces[0].alive_until)
            for piece in pieces[1:]:
                j = self.bridge.add_instance(name, index, piece.rows, piece.velocity,
                                             piece.reference_time)
                self.bridge.set_lifetime(j, piece.alive_from, piece.alive_until)
                self._object_info(j, inst, original)
                self.velocities.add(piece.velocity)
                self.pieces += 1
                self._turn(j, piece, what)
        except _bridge.Error as e:
            raise ExportError(f"{what}: {e}") from None

    def _shipped(self, data, slots):
        """The engine mesh (and its triangle count) already holding this geometry with these
        materials, or None: the same arrays, or equal ones (only meshes of the same size are
        compared, by the digests of their arrays)."""
        placed = self._placed.get((id(data), slots))
        if placed is not None:
            return placed
        same_shape = self._shapes.get((data.shape, slots), [])
        for other in same_shape:
            if other.digest == data.digest:
                placed = self._placed[id(other), slots]
                # (Listed as well, which keeps it alive: no later mesh can take its id.)
                same_shape.append(data)
                self._placed[id(data), slots] = placed
                return placed
        return None

    def _add_instance(self, placed, name, inst, original, pieces):
        """Places a mesh already shipped (its engine index and triangle count) once more."""
        index, triangles = placed
        rows, velocity, reference_time = pieces[0][:3]
        try:
            index = self.bridge.add_instance(name, index, rows, velocity, reference_time)
        except _bridge.Error as e:
            raise ExportError(f"Object '{name}': {e}") from None
        self.mesh_indices[name] = index
        self._object_info(index, inst, original)
        self.meshes += 1
        self.instances += 1
        self.triangles += triangles
        self.velocities.add(velocity)
        self._chain(index, name, pieces, inst, original)
        return index

    def _export_light(self, inst, pieces):
        original = inst.object.original
        light = inst.object.data
        if light.type != 'SUN' and collapsed(inst.matrix_world):
            self.warnings.append(f"Light '{original.name}' is scaled to zero: it gives no light "
                                 "and is left out")
            return
        notes = []
        if light.type == 'SUN':
            # A sun shines along its local -Z: the light is towards +Z.
            m = np.array(inst.matrix_world)
            color, power = compat.light_emission(light, notes)
            self._light_notes(original, notes)
            try:
                self.bridge.add_distant_light(
                    original.name, tuple(m[:3, 2]), max(light.angle, 1e-4),
                    tuple(c * power for c in color), read_velocity(original))
            except _bridge.Error as e:
                raise ExportError(f"Light '{original.name}': {e}") from None
            self.lights += 1
            return
        for n, piece in enumerate(pieces):
            velocity = piece.velocity
            desc = light_description(light, piece.rows, velocity, piece.reference_time, notes)
            if n == 0:
                self._light_notes(original, notes)
            if desc is None:
                self.warnings.append(f"Light '{original.name}': {light.type.lower()} lights are "
                                     "not supported yet; it is left out")
                return
            try:
                index = self.bridge.add_light(original.name, desc)
                if len(pieces) > 1:
                    # A piece of an animated light's world-line.
                    self.bridge.set_lifetime(index, piece.alive_from, piece.alive_until)
            except _bridge.Error as e:
                raise ExportError(f"Light '{original.name}': {e}") from None
            self._turn(index, piece, f"Light '{original.name}'")
            self.velocities.add(velocity)
            self._light_velocities.add(velocity)
            self.pieces += n > 0
        self.lights += 1

    def _light_notes(self, original, notes):
        if notes:
            self.warnings.append(f"Light '{original.name}': {'; '.join(notes)}")

    @staticmethod
    def _info_key(original):
        """What _object_info reads of an object that can change from frame to frame."""
        return (tuple(original.color), original.pass_index)

    def _object_info(self, index, inst, original):
        """What the Object Info node reads: the object's colour and alpha, its random number
        as Cycles derives it (an instance's from Blender's random_id, an object's from a hash of
        its name; over 2^32 - 1), the pass index."""
        color = tuple(float(c) for c in original.color)
        if inst is not None and inst.is_instance:
            rid = inst.random_id & 0xFFFFFFFF
        else:
            rid = nodes.hash_uint2(nodes.hash_string(original.name), 0)
        self.bridge.set_object_info(index, color, rid / float(0xFFFFFFFF),
                                    float(original.pass_index))

    def _export_cage(self, original, mod, name, pieces, inst=None):
        # One cage per mesh and refinement (the modifier's settings are part of its arrays).
        key = ("cage", original.data.name_full, mod.render_levels if self._render else mod.levels,
               mod.boundary_smooth, mod.uv_smooth, mod.use_limit_surface, mod.quality,
               mod.use_creases)
        cage = self._mesh_cache.get(key)
        if cage is None:
            cage = CageData(original.data, mod, self._render)
            self._mesh_cache[key] = cage
        slots = tuple(self._material_index(s.material, name) for s in original.material_slots) \
            or (self._material_index(None, name),)
        triangles = int(cage.face_sizes.sum()) * 2 * 4 ** (cage.level - 1)
        if (key, slots) in self._placed:
            self.subdivided += 1
            return self._add_instance(self._placed[key, slots], name, inst, original, pieces)
        lut = np.asarray(slots, np.int32)
        materials = lut[np.clip(cage.face_materials, 0, len(slots) - 1)]
        rows, velocity, reference_time = pieces[0][:3]
        try:
            index = self.bridge.add_subdiv_mesh(
                name, cage.positions, cage.face_sizes, cage.face_vertices,
                rows, velocity, reference_time, cage.level,
                cage.boundary, cage.uv_interpolation, cage.limit,
                crease_edges=cage.crease_edges, crease_values=cage.crease_values,
                vertex_creases=cage.vertex_creases, face_uvs=cage.face_uvs,
                face_materials=materials, quality=cage.quality)
        except _bridge.Error as e:
            raise ExportError(f"Object '{name}': {e}") from None
        # (Each refined level quadruples the quads: 2 triangles per final quad.)
        self._placed[key, slots] = (index, triangles)
        self.mesh_indices[name] = index
        self._object_info(index, inst, original)
        self.meshes += 1
        self.subdivided += 1
        self.triangles += triangles
        self.velocities.add(velocity)
        self._chain(index, name, pieces, inst, original)
        return index

    @staticmethod
    def _geometry_key(obj):
        """What identifies an evaluated mesh object's geometry here: its mesh's identity
        (compat.mesh_identity), for the object when its modifiers made that mesh
        (evaluated meshes keep their original's id; a geometry-nodes instance comes with its
        instancer's modifiers). Linked duplicates without modifiers, and every instance of one
        object or of one geometry-nodes mesh, share it; equal geometry under different keys,
        such as one object instanced by the geometry nodes of two objects, is found equal by
        the digest of its arrays. None for other types (converted to a temporary mesh each
        time)."""
        if obj.type != 'MESH' or obj.data is None:
            return None
        uid = compat.mesh_identity(obj.data)
        if len(obj.modifiers):
            return ("evaluated", obj.original.name_full, uid)
        return ("mesh", uid)

    def _mesh_data(self, obj, key, uvs=True):
        """Triangulated arrays of an object's evaluated geometry (with UVs if `uvs`), once per
        key."""
        if key is not None and key in self._mesh_cache:
            return self._mesh_cache[key]
        if obj.type == 'MESH':
            data = MeshData(obj.data, uvs)
        else:
            mesh = obj.to_mesh()
            try:
                data = MeshData(mesh, uvs) if mesh is not None else None
            finally:
                obj.to_mesh_clear()
        if key is not None:
            self._mesh_cache[key] = data
        return data
