"""Where the Blender releases the add-on supports (3.4, 4.5 LTS, 5.x) differ, one named shim
each, with the releases it covers. Everything else is the same code on every release."""
import bpy
import numpy as np

VERSION = bpy.app.version

# 4.0: the Principled BSDF v2 (new socket names, Lambertian diffuse, IOR-driven specular, coat,
# sheen and subsurface weights, emission colour white with strength 0 by default).
PRINCIPLED_V2 = VERSION >= (4, 0, 0)

# Cycles keeps a shading normal from mirroring the viewer below the surface (a normal map's at a
# grazing view): 3.x turns every shader node's normal so (ensure_valid_reflection); 4.0 and
# later only the specular closures' (glossy, coat, glass, refraction, translucent), while the
# diffuse and the sheen keep theirs.
def keeps_reflection(specular):
    """1 where Cycles of this release keeps a closure (specular or not) from mirroring the
    viewer below the surface (rel_closure_desc.valid_reflection), else 0."""
    return 1 if VERSION < (4, 0, 0) or specular else 0


# How Cycles softens a bumped diffuse closure towards the shadow terminator
# (rel_closure_desc.bump_shadowing): 3.x Chiang, Li and Burley's term (1); 4.5 and 5.0, measured
# against them, Conty Estevez, Lecocq and Stein's microfacet shadowing (2).
BUMP_SHADOWING = 1 if VERSION < (4, 0, 0) else 2


def prepare_split_normals(mesh):
    """Up to 4.0 a mesh's corner normals are computed on request (calc_normals_split); from 4.1
    they are always there (Mesh.corner_normals, read through the loop triangles' split_normals)."""
    if hasattr(mesh, "calc_normals_split"):
        mesh.calc_normals_split()


def mesh_identity(mesh):
    """What tells evaluated meshes apart while the depsgraph holds them: Blender's session id
    of the data block where the API has it (ID.session_uid: 4.5 and 5.0 here; unique in the
    session and kept across renames; an evaluated copy keeps its original's). 3.4 exposes no
    identifier but the data block's address, used there only: names do not do (geometry nodes
    give different generated meshes the same name)."""
    uid = getattr(mesh, "session_uid", None)
    return uid if uid is not None else ("address", mesh.as_pointer())


def normals_domain(mesh):
    """Where a mesh's normals vary: 'POINT' (every face smooth, nothing sharp: one normal per
    vertex), 'FACE' (every face flat) or 'CORNER' (split normals). From 4.1 Blender says so
    itself (Mesh.normals_domain); up to 4.0 it follows from the faces' smooth flags, auto
    smooth and custom normals, 'CORNER' whenever in doubt."""
    domain = getattr(mesh, "normals_domain", None)
    if domain is not None:
        return domain
    if mesh.has_custom_normals or not len(mesh.polygons):
        return 'CORNER'
    smooth = np.empty(len(mesh.polygons), bool)
    mesh.polygons.foreach_get("use_smooth", smooth)
    if not smooth.any():
        return 'FACE'
    if smooth.all() and not getattr(mesh, "use_auto_smooth", False):
        return 'POINT'
    return 'CORNER'


def vertex_normals(mesh):
    """The mesh's vertex normals as float32 (x, y, z) per vertex."""
    n = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertex_normals.foreach_get("vector", n)
    return n


def _float_attribute(mesh, name, domain, count):
    attr = mesh.attributes.get(name)
    if attr is None or attr.domain != domain or attr.data_type != 'FLOAT':
        return None
    values = np.empty(count, np.float32)
    attr.data.foreach_get("value", values)
    return values


def edge_creases(mesh):
    """Each edge's subdivision crease, or None when the mesh has none. Up to 3.6 a property of
    the edge; from 4.0 the float attribute `crease_edge`."""
    n = len(mesh.edges)
    if VERSION < (4, 0, 0):
        values = np.empty(n, np.float32)
        mesh.edges.foreach_get("crease", values)
        return values
    return _float_attribute(mesh, "crease_edge", 'EDGE', n)


def vertex_creases(mesh):
    """Each vertex's subdivision crease, or None. Up to 3.6 the layer `vertex_creases`; from 4.0
    the float attribute `crease_vert`."""
    n = len(mesh.vertices)
    if VERSION < (4, 0, 0):
        if not len(mesh.vertex_creases):
            return None
        values = np.empty(n, np.float32)
        mesh.vertex_creases[0].data.foreach_get("value", values)
        return values
    return _float_attribute(mesh, "crease_vert", 'POINT', n)


# How RenderPass.rect.foreach_set takes a pass: 3.4 as a sequence of pixels (one row of the
# pass's channels each); 4.5 and 5.x only as the flat sequence of floats. Learnt at the first
# write, so that the releases between need no table.
_pass_rect_flat = [VERSION >= (4, 5, 0)]


def write_pass(render_pass, values):
    """Writes a float32 array of pixels times channels into a render pass."""
    channels = render_pass.channels
    shapes = (values.reshape(-1), values.reshape(-1, channels))
    first = 0 if _pass_rect_flat[0] else 1
    try:
        render_pass.rect.foreach_set(shapes[first])
    except TypeError:
        render_pass.rect.foreach_set(shapes[1 - first])
        _pass_rect_flat[0] = not _pass_rect_flat[0]


# 4.0: Cycles' area lights emit all of their power (3.x: pi/4 of it) and its spot cone lost the
# cosine falloff and follows the object's scale (rel_light_convention).
LIGHT_CONVENTION = 1 if VERSION >= (4, 0, 0) else 0


def light_emission(light, notes, area=0.0):
    """A light's colour and power as Cycles of this release reads them: 4.x adds Exposure (power
    times 2^exposure), a blackbody Temperature that tints the colour, and Normalize: off, the
    power is not divided by the light's area, which the engine's units do (so it is multiplied
    by it here: `area`, an area light's world area, or 4 pi r^2 for a point or spot light, as
    Cycles 4.5 renders them). Settings the engine does not follow go into notes."""
    import math
    color = tuple(light.color)[:3]
    power = float(light.energy) * 2.0 ** float(getattr(light, "exposure", 0.0))
    if getattr(light, "use_temperature", False):
        color = tuple(a * b for a, b in zip(color, tuple(light.temperature_color)[:3]))
    if light.type != 'SUN' and not getattr(light, "normalize", True):
        if light.type != 'AREA':
            area = 4.0 * math.pi * max(float(light.shadow_soft_size), 1e-3) ** 2
        power *= area
    if getattr(light, "use_nodes", False) and light.node_tree is not None:
        notes.append("its shader nodes are ignored")
    return color, power


# 5.0: the Voronoi Texture hashes its cells' integer coordinates by PCG3D (before: lookup3 of
# their float coordinates), which moves every feature point.
VORONOI_PCG = bpy.app.version >= (5, 0, 0)

# 4.x: a tangent-space Normal Map's Strength scales the map's slopes in tangent space (3.x: it
# blends the mapped normal with the surface's); measured on 4.5 and 5.0, assumed from 4.0.
NORMAL_MAP_TANGENT_STRENGTH = bpy.app.version >= (4, 0, 0)
