"""A tiny harness for tests that run inside headless Blender through the launcher.

    relativistic-blender -b --factory-startup --python-exit-code 1 --python tests/blender/FILE.py -- NAME

runs the function test_NAME of FILE.py; an exception fails it (Blender exits with code 1). CMake
registers every `def test_...` as its own ctest case. Helpers build scenes, save them, run the
launcher in a subprocess, and read images back as numpy arrays."""
import math
import os
import subprocess
import sys
import tempfile
import time
import traceback

import bpy
import numpy as np


def run(namespace):
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    names = argv or sorted(k[5:] for k in namespace if k.startswith("test_"))
    for name in names:
        fn = namespace.get("test_" + name)
        if fn is None:
            raise SystemExit(f"no test named {name}")
        try:
            fn()
        except Exception:
            traceback.print_exc()
            print(f"FAIL: {name}")
            sys.stdout.flush()
            raise
        print(f"ok: {name}")


# What the tests write differently on each Blender release they run on (3.4, 4.5, 5.x).
VERSION = bpy.app.version
SKIP = 125  # the exit code ctest counts as a skipped test

# 4.0: the Principled BSDF v2 renamed its inputs.
PRINCIPLED_V2_NAMES = {"Specular": "Specular IOR Level", "Transmission": "Transmission Weight",
                       "Emission": "Emission Color", "Clearcoat": "Coat Weight",
                       "Subsurface": "Subsurface Weight", "Sheen": "Sheen Weight",
                       "Clearcoat Roughness": "Coat Roughness",
                       "Clearcoat Normal": "Coat Normal"}
# 5.0: materials and worlds always use nodes (use_nodes is kept, but setting it does nothing).
NODES_OPTIONAL = VERSION < (5, 0, 0)
# Blender as a Python module (PyPI's bpy) has no binary and prints no render stats lines.
MODULE = not bpy.app.binary_path
# 4.0: the colour space "Linear" is "Linear Rec.709".
LINEAR = "Linear Rec.709" if VERSION >= (4, 0, 0) else "Linear"


def principled_input(node, name):
    """A Principled BSDF input by its 3.x name, on any release."""
    if VERSION >= (4, 0, 0):
        name = PRINCIPLED_V2_NAMES.get(name, name)
    return node.inputs[name]


def skip(reason):
    """Ends the test as skipped (ctest's SKIP_RETURN_CODE), saying why."""
    print(f"SKIP: {reason}")
    sys.stdout.flush()
    raise SystemExit(SKIP)


def render_engines():
    """The registered render engines by id (4.x adds Hydra's base class, which has none)."""
    return {e.bl_idname: e for e in bpy.types.RenderEngine.__subclasses__()
            if getattr(e, "bl_idname", None)}


def set_edge_creases(mesh, values):
    """Subdivision creases of the mesh's edges: an edge property up to 3.6, the float attribute
    `crease_edge` from 4.0."""
    if VERSION < (4, 0, 0):
        mesh.edges.foreach_set("crease", values)
        return
    attr = mesh.attributes.get("crease_edge") or mesh.attributes.new("crease_edge", 'FLOAT', 'EDGE')
    attr.data.foreach_set("value", values)


def fcurves(action):
    """An action's F-curves: the action's own up to 4.3, its first layer's channelbag from 4.4
    (layered actions; 5.0 keeps only those)."""
    if hasattr(action, "layers") and action.layers:
        curves = []
        for strip in action.layers[0].strips:
            for bag in strip.channelbags:
                curves.extend(bag.fcurves)
        return curves
    return list(action.fcurves)


def set_file_format(settings, fmt):
    """Image format settings' file format; 5.0 makes multilayer EXR a media type."""
    if hasattr(settings, "media_type"):
        settings.media_type = 'MULTI_LAYER_IMAGE' if fmt == 'OPEN_EXR_MULTILAYER' else 'IMAGE'
    settings.file_format = fmt


def compositor_tree(scene):
    """The scene's compositor node tree, emptied: the scene's own up to 4.5, a node group the
    scene points to from 5.0 (scene.compositing_node_group)."""
    if hasattr(scene, "compositing_node_group"):
        tree = scene.compositing_node_group
        if tree is None:
            tree = bpy.data.node_groups.new("Compositor", "CompositorNodeTree")
            scene.compositing_node_group = tree
        scene.render.use_compositing = True
    else:
        scene.use_nodes = True
        tree = scene.node_tree
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    return tree


class FileOutput:
    """A compositor File Output node writing one 32-bit EXR per slot into a folder: slots of
    `base_path`, named by their path, up to 4.5; items of `file_output_items`, written as
    `directory/file_name + item`, from 5.0 (which adds no frame number to a still)."""

    def __init__(self, tree, directory):
        self.tree = tree
        self.node = tree.nodes.new("CompositorNodeOutputFile")
        self.new_api = hasattr(self.node, "file_output_items")
        self.set_directory(directory)
        set_file_format(self.node.format, 'OPEN_EXR')
        self.node.format.color_depth = '32'
        self.count = 0

    def set_directory(self, directory):
        if self.new_api:
            self.node.directory, self.node.file_name = directory, ""
        else:
            self.node.base_path = directory.rstrip(os.sep) + os.sep

    def add(self, socket, name):
        """A slot named name, fed by socket."""
        if self.new_api:
            kind = 'FLOAT' if socket.type == 'VALUE' else 'VECTOR' if socket.type == 'VECTOR' \
                else 'RGBA'
            item = self.node.file_output_items.new(kind, name)
            self.tree.links.new(socket, self.node.inputs[item.name])
        else:
            # Reuse the node's first slot rather than clearing the slots: clearing them makes
            # Blender 3.4 itself report an unfreed block at exit, whatever the render engine.
            if self.count == 0:
                self.node.file_slots[0].path = name
            else:
                self.node.file_slots.new(name)
            self.tree.links.new(socket, self.node.inputs[self.count])
        self.count += 1

    def path(self, folder, name, frame):
        """The file a slot writes for a still of frame `frame`."""
        return os.path.join(folder, f"{name}.exr" if self.new_api else f"{name}{frame:04d}.exr")

    def finish(self, image_socket):
        """Up to 4.5 the compositor runs in a render only with a Composite output."""
        if not self.new_api:
            comp = self.tree.nodes.new("CompositorNodeComposite")
            self.tree.links.new(image_socket, comp.inputs["Image"])


def launcher():
    path = os.environ.get("REL_LAUNCHER")
    if not path:
        raise RuntimeError("REL_LAUNCHER is not set; run the test through ctest")
    return path


def run_launcher(*args, timeout=300):
    """Runs the launcher in a subprocess; returns (returncode, combined output)."""
    proc = subprocess.run([launcher(), "--factory-startup", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, timeout=timeout)
    return proc.returncode, proc.stdout


def tmpdir():
    return tempfile.mkdtemp(prefix="relativistic-test-")


def clear_scene(width=64, height=48):
    """Empties the file's data (keeping the add-on registered) and sets the engine up."""
    for coll in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.cameras,
                 bpy.data.lights, bpy.data.worlds, bpy.data.collections, bpy.data.images):
        for block in list(coll):
            coll.remove(block)
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.render.film_transparent = True
    scene.render.image_settings.file_format = 'OPEN_EXR'
    scene.render.image_settings.color_depth = '32'
    scene.render.image_settings.color_mode = 'RGBA'
    scene.view_settings.view_transform = 'Standard'
    scene.relativistic.samples = 4
    # The tests were written for these settings; the add-on's defaults (path tracing, spectral
    # Doppler with the searchlight effect) are what artists get.
    scene.relativistic.integrator = 'ALBEDO'
    scene.relativistic.doppler = 'OFF'
    scene.relativistic.searchlight = False
    # ... and every pixel takes every sample (Noise Threshold, on by default, is tested in
    # test_adaptive.py): a sample count means what it meant when they were written.
    scene.relativistic.use_adaptive_sampling = False
    scene.frame_set(1)
    return scene


def material(name, color):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*color, 1.0)
    return mat


def shader(name, kind, color, **inputs):
    """A material whose output is one shader node of the given kind, colour and inputs."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out = nodes.new("ShaderNodeOutputMaterial")
    node = nodes.new(kind)
    node.inputs["Color"].default_value = (*color, 1.0)
    for key, value in inputs.items():
        node.inputs[key].default_value = value
    mat.node_tree.links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def add_mesh_object(name, verts, faces, mats=(), location=(0, 0, 0), material_indices=None):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    for m in mats:
        mesh.materials.append(m)
    if material_indices is not None:
        mesh.polygons.foreach_set("material_index", material_indices)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    bpy.context.scene.collection.objects.link(obj)
    return obj


def add_uv_sphere(name, radius, location, segments=64):
    import bmesh
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=segments, v_segments=segments // 2, radius=radius)
    bm.to_mesh(mesh)
    bm.free()
    mesh.materials.append(material(name + " Paint", (1.0, 1.0, 1.0)))
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    bpy.context.scene.collection.objects.link(obj)
    return obj


def add_camera(location=(0, 0, 0), rotation=(0, 0, 0), lens=50.0, ortho_scale=None):
    data = bpy.data.cameras.new("Camera")
    data.lens = lens
    data.sensor_fit = 'HORIZONTAL'
    data.sensor_width = 36.0
    data.clip_start, data.clip_end = 0.01, 1000.0
    if ortho_scale is not None:
        data.type = 'ORTHO'
        data.ortho_scale = ortho_scale
    cam = bpy.data.objects.new("Camera", data)
    cam.location = location
    cam.rotation_euler = rotation
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    return cam


def render_to(path):
    """Renders the current frame in this process and writes it to path (EXR, linear)."""
    scene = bpy.context.scene
    scene.render.filepath = path
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    print(f"render: {scene.render.engine} {time.perf_counter() - start:.2f} s")
    return read_image(path)


def read_image(path):
    """An image file as a float array of shape (height, width, 4), row 0 at the TOP."""
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
    finally:
        bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[::-1]


def pixel_direction(x, y, width, height, lens, sensor=36.0):
    """Unit camera-space direction through pixel (x, y) (row 0 at the top) of a horizontal-fit
    perspective camera looking down -Z, computed independently of the engine."""
    half = 0.5 * sensor / lens
    pix = 2.0 * half / width
    px = (x + 0.5 - 0.5 * width) * pix
    py = (0.5 * height - (y + 0.5)) * pix
    n = math.sqrt(px * px + py * py + 1.0)
    return np.array([px / n, py / n, -1.0 / n])


def predicted_outline(centre, velocity, radius, t0):
    """Penrose-Terrell: the lab circle (unit centre direction, angular radius) of a sphere whose
    centre passes `centre` at time 0 with `velocity`, seen from the origin at time t0 (c = 1)."""
    u = np.asarray(velocity, float)
    b2 = u @ u
    beta = math.sqrt(b2)
    gamma = 1.0 / math.sqrt(1.0 - b2)
    x = -np.asarray(centre, float)
    xp = x + ((gamma - 1.0) / b2 * (u @ x) * u if b2 > 0 else 0.0) - gamma * u * t0
    dist = np.linalg.norm(xp)
    alpha = math.asin(radius / dist)
    axis = -xp / dist
    uhat = u / beta
    n = uhat - (uhat @ axis) * axis
    n /= np.linalg.norm(n)
    rims = []
    for sgn in (1.0, -1.0):
        d = math.cos(alpha) * axis + sgn * math.sin(alpha) * n
        mu = uhat @ d
        lab = (mu - beta) / (1 - beta * mu) * uhat + (d - mu * uhat) / (gamma * (1 - beta * mu))
        rims.append(lab / np.linalg.norm(lab))
    c = rims[0] + rims[1]
    return c / np.linalg.norm(c), 0.5 * math.acos(np.clip(rims[0] @ rims[1], -1, 1))


def expect_render_error(build, words, name):
    """Saves a scene made by build(), renders frame 1 through the launcher, and checks that the
    render stopped with an error containing every one of `words` and wrote no image."""
    d = tmpdir()
    clear_scene(16, 16)
    build()
    blend = os.path.join(d, name + ".blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    code, out = run_launcher("-b", blend, "-o", os.path.join(d, "out", "f_"), "-f", "1")
    lines = [ln for ln in out.splitlines() if "Error" in ln or "error" in ln]
    assert any(all(w in ln for w in words) for ln in lines), (words, out[-2000:])
    written = os.listdir(os.path.join(d, "out")) if os.path.isdir(os.path.join(d, "out")) else []
    assert written == [], f"an image was written despite the error: {written}"
    assert "Traceback" not in out, out[-2000:]
