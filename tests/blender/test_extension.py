"""Tests of the add-on installed the way a user installs it (see harness): on Blender 4.2 and later
as an extension, from relativistic-extension.zip (Get Extensions > Install from Disk), on earlier
releases as a legacy add-on, from relativistic-addon.zip (Preferences > Add-ons > Install). Both
zips are beside REL_ADDON_ZIP in the build folder.

The install runs in a plain Blender of the same release started here (the application, or Python
with the bpy module: sys.executable), not through the launcher, so the build's copy of the add-on
is never on its path: what registers and renders is the installed copy. Every such Blender gets
its own temporary user folders."""
import json
import os
import re
import subprocess
import sys
import tomllib
import zipfile

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import read_image, tmpdir  # noqa: E402

BUILD = os.path.dirname(os.path.realpath(os.environ["REL_ADDON_ZIP"]))
ADDON_ZIP = os.path.join(BUILD, "relativistic-addon.zip")
EXTENSION_ZIP = os.path.join(BUILD, "relativistic-extension.zip")
# Extensions came with Blender 4.2; before, add-ons were installed from a zip of their folder.
EXTENSIONS = bpy.app.version >= (4, 2, 0)
# Blender as a Python module (PyPI's bpy) has no program of its own.
MODULE = not bpy.app.binary_path

# Run in the fresh Blender: installs the zip as a user would, then prints what registered the
# engine (CHECK {...}) and renders a 16x16 frame of an emissive quad that covers the middle of the
# view, over a black World, to REL_CHECK_OUT.
INSTALL_AND_RENDER = r'''
import json, os, sys
import bpy
zip_path, out = os.environ["REL_CHECK_ZIP"], os.environ["REL_CHECK_OUT"]
if bpy.app.version >= (4, 2, 0):
    result = bpy.ops.extensions.package_install_files(filepath=zip_path, repo='user_default',
                                                       enable_on_install=True)
else:
    result = bpy.ops.preferences.addon_install(filepath=zip_path)
    if result == {'FINISHED'}:
        result = bpy.ops.preferences.addon_enable(module='relativistic')
engines = [c for c in bpy.types.RenderEngine.__subclasses__()
           if getattr(c, "bl_idname", None) == 'RELATIVISTIC']
loaded = {n: getattr(m, "__file__", None) for n, m in list(sys.modules.items())
          if n == "relativistic" or n.endswith(".relativistic")}
print("CHECK " + json.dumps({
    "result": sorted(result),
    "engines": [(c.__module__, sys.modules[c.__module__].__file__) for c in engines],
    "packages": loaded,
    "addons": sorted(bpy.context.preferences.addons.keys()),
}), flush=True)

scene = bpy.context.scene
for coll in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.cameras,
             bpy.data.lights, bpy.data.worlds):
    for block in list(coll):
        coll.remove(block)
scene.render.engine = 'RELATIVISTIC'
scene.render.resolution_x = scene.render.resolution_y = 16
scene.render.resolution_percentage = 100
scene.render.film_transparent = False
scene.view_settings.view_transform = 'Standard'
scene.render.dither_intensity = 0.0
scene.render.image_settings.file_format = 'PNG'
scene.render.image_settings.color_mode = 'RGBA'
scene.relativistic.samples = 4
world = bpy.data.worlds.new("Black")
world.color = (0.0, 0.0, 0.0)
if bpy.app.version < (5, 0, 0):  # 5.0: always nodes (use_nodes is deprecated)
    world.use_nodes = True
for node in world.node_tree.nodes:
    if node.type == 'BACKGROUND':
        node.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
scene.world = world

mat = bpy.data.materials.new("Glow")
if bpy.app.version < (5, 0, 0):
    mat.use_nodes = True
nodes = mat.node_tree.nodes
for node in list(nodes):
    nodes.remove(node)
emission = nodes.new("ShaderNodeEmission")
emission.inputs["Color"].default_value = (1.0, 0.5, 0.25, 1.0)
emission.inputs["Strength"].default_value = 1.0
output = nodes.new("ShaderNodeOutputMaterial")
mat.node_tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
mesh = bpy.data.meshes.new("Quad")
mesh.from_pydata([(-0.6, -0.6, 0), (0.6, -0.6, 0), (0.6, 0.6, 0), (-0.6, 0.6, 0)], [],
                 [(0, 1, 2, 3)])
mesh.materials.append(mat)
quad = bpy.data.objects.new("Quad", mesh)
scene.collection.objects.link(quad)
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
cam.data.lens, cam.data.sensor_fit, cam.data.sensor_width = 50.0, 'HORIZONTAL', 36.0
cam.location = (0.0, 0.0, 3.0)
scene.collection.objects.link(cam)
scene.camera = cam
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print("RENDERED", out, flush=True)
'''


def fresh_blender_env(root, zip_path, out):
    """The environment of a plain Blender whose user folders all live under root."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("BLENDER_USER_") and k != "PYTHONPATH"}
    user = os.path.join(root, "user")
    env.update(BLENDER_USER_RESOURCES=user,
               BLENDER_USER_CONFIG=os.path.join(user, "config"),
               BLENDER_USER_SCRIPTS=os.path.join(user, "scripts"),
               BLENDER_USER_DATAFILES=os.path.join(user, "datafiles"),
               HOME=os.path.join(root, "home"), TMPDIR=os.path.join(root, "tmp"),
               REL_CHECK_ZIP=zip_path, REL_CHECK_OUT=out)
    if EXTENSIONS:
        env["BLENDER_USER_EXTENSIONS"] = os.path.join(user, "extensions")
    os.makedirs(env["TMPDIR"])
    if not MODULE:
        # Blender's folder first on PATH, as the launcher has it, so it takes its own Python.
        env["PATH"] = os.path.dirname(bpy.app.binary_path) + os.pathsep + env.get("PATH", "")
    return env


def plain_blender(code):
    """The command that runs code in a plain Blender of this release, without the add-on."""
    if MODULE:
        return [sys.executable, "-c", "import bpy\n" + code]
    return [bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1",
            "--python-expr", code]


def under(path, folder):
    return os.path.realpath(path).startswith(os.path.realpath(folder) + os.sep)


def test_installed_zip_registers_and_renders():
    zip_path = EXTENSION_ZIP if EXTENSIONS else ADDON_ZIP
    assert os.path.isfile(zip_path), f"{zip_path} is missing: build the project"
    root = tmpdir()
    out = os.path.join(root, "frame.png")
    env = fresh_blender_env(root, zip_path, out)
    proc = subprocess.run(plain_blender(INSTALL_AND_RENDER), env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=240)
    log = proc.stdout
    checks = [line for line in log.splitlines() if line.startswith("CHECK ")]
    assert len(checks) == 1, log
    check = json.loads(checks[0][len("CHECK "):])
    print("installed:", json.dumps(check, indent=1))
    assert check["result"] == ["FINISHED"], log

    # Registered from the installed copy, under the name Blender gives that kind of install.
    if EXTENSIONS:
        installed = env["BLENDER_USER_EXTENSIONS"]
        package = r"bl_ext\.user_default\.relativistic"
    else:
        installed = os.path.join(env["BLENDER_USER_SCRIPTS"], "addons")
        package = r"relativistic"
    assert len(check["engines"]) == 1, log
    module, path = check["engines"][0]
    assert re.fullmatch(package + r"(\.\w+)*", module), log
    assert under(path, installed), log
    assert check["packages"] and all(under(p, installed) for p in check["packages"].values()), log
    assert any(re.fullmatch(package, name) for name in check["packages"]), log
    assert any(re.fullmatch(package, name) for name in check["addons"]), log
    # Its bridge and engine library, not the build's.
    installed_pkg = os.path.dirname(check["packages"][next(
        n for n in check["packages"] if re.fullmatch(package, n))])
    assert os.path.isfile(os.path.join(installed_pkg, "_bridge.so")), os.listdir(installed_pkg)

    assert proc.returncode == 0, log
    assert "RENDERED" in log and os.path.isfile(out), log
    img = read_image(out)
    assert img.shape == (16, 16, 4), img.shape
    # The quad, 1.2 wide at 3 units from a 50 mm lens on a 36 mm sensor (which sees 2.16 there),
    # covers the middle 56% of the view: its emission there, the black World at the corners.
    middle = img[6:10, 6:10, :3]
    corners = img[[0, 0, -1, -1], [0, -1, 0, -1], :3]
    print("middle", middle.reshape(-1, 3).mean(0), "corners", corners.max())
    # (1, 0.5, 0.25) at strength 1, seen directly, encoded as sRGB by the Standard view.
    srgb = [1.0, 0.7354, 0.5371]
    assert abs(middle - srgb).max() < 0.03, middle
    assert corners.max() < 0.01, corners


def test_extension_zip_is_a_valid_package():
    assert os.path.isfile(EXTENSION_ZIP), f"{EXTENSION_ZIP} is missing: build the project"
    with zipfile.ZipFile(EXTENSION_ZIP) as z:
        names = set(z.namelist())
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
    # The manifest at the root, beside the package's files; nothing compiled by Python.
    for name in ("__init__.py", "engine.py", "export/__init__.py", "_bridge.so"):
        assert name in names, sorted(names)
    assert any(re.fullmatch(r"librelativistic\.so\.\d+", n) for n in names), sorted(names)
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names), sorted(names)
    assert not any(n.startswith(("/", "./", "relativistic/")) for n in names), sorted(names)
    # What the manifest says agrees with the add-on's bl_info.
    info = sys.modules["relativistic"].bl_info
    assert manifest["id"] == "relativistic", manifest
    assert manifest["version"] == ".".join(map(str, info["version"])), (manifest, info)
    assert manifest["name"] == info["name"], (manifest, info)
    assert manifest["type"] == "add-on" and manifest["schema_version"] == "1.0.0", manifest
    if not EXTENSIONS:
        return
    # Blender's own check of a package (what `blender --command extension validate` runs).
    cli = os.path.join(bpy.utils.system_resource('SCRIPTS'), "addons_core", "bl_pkg", "cli",
                       "blender_ext.py")
    assert os.path.isfile(cli), cli
    proc = subprocess.run([sys.executable, cli, "validate", EXTENSION_ZIP],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=60)
    print(proc.stdout)
    assert proc.returncode == 0 and "Success" in proc.stdout, proc.stdout


harness.run(globals())
