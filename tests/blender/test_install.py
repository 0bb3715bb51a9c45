"""Tests of installing and launching (see harness): the launcher leaves the user's preferences as
they were and always runs this build's add-on, `cmake --install` puts the files where README.md
says, and the farm guard of README.md stops a render when the engine is missing.

Every Blender started here gets its own temporary BLENDER_USER_CONFIG, BLENDER_USER_SCRIPTS, HOME
and TMPDIR, so the user's own Blender folders are never read or written."""
import os
import random
import re
import shutil
import subprocess
import sys
import zipfile

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import launcher, tmpdir  # noqa: E402

BUILD = os.path.dirname(os.path.realpath(launcher()))
BUILD_ADDONS = os.path.join(BUILD, "addon")
README = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "README.md")
# The farm guard exactly as README.md gives it: exits non-zero unless the scene's engine is
# really Relativistic (without the add-on Blender reads the engine back as BLENDER_EEVEE).
GUARD = ("import bpy, sys; bpy.context.scene.render.engine == 'RELATIVISTIC' or "
         "sys.exit('the Relativistic engine is not available')")
# Printed by the probes below: the loaded module's file, whether the engine is registered and
# whether the preferences list the add-on.
PROBE = ("import sys, bpy; m = sys.modules.get('relativistic'); "
         "print('PROBE', getattr(m, '__file__', None), "
         "'RELATIVISTIC' in {e.bl_idname for e in bpy.types.RenderEngine.__subclasses__()}, "
         "'relativistic' in bpy.context.preferences.addons)")
# A timer that probes and then quits the way File > Quit does, for sessions with a window.
QUIT_LATER = ("import bpy\n"
              "def quit_now():\n"
              "    exec(PROBE)\n"
              "    bpy.ops.wm.quit_blender()\n"
              "bpy.app.timers.register(quit_now, first_interval=0.5)").replace(
                  "PROBE", repr(PROBE))


def cache_value(name):
    with open(os.path.join(BUILD, "CMakeCache.txt")) as f:
        for line in f:
            m = re.match(rf"{name}:[A-Z]+=(.*)$", line.rstrip("\n"))
            if m:
                return m.group(1)
    raise AssertionError(f"{name} is not in the build's cache")


def user_env(root, **extra):
    """An environment whose Blender folders all live under root."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.pop("DESTDIR", None)
    env["PATH"] = os.path.dirname(bpy.app.binary_path) + os.pathsep + env.get("PATH", "")
    for var, sub in (("BLENDER_USER_CONFIG", "config"), ("BLENDER_USER_SCRIPTS", "scripts"),
                     ("HOME", "home"), ("TMPDIR", "tmp")):
        env[var] = os.path.join(root, sub)
    os.makedirs(env["TMPDIR"], exist_ok=True)
    for var, value in extra.items():
        if value is None:
            env.pop(var, None)
        else:
            env[var] = value
    return env


def run(cmd, env, timeout=180):
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, timeout=timeout)
    return proc.returncode, proc.stdout


def with_window(cmd):
    """cmd run with a window on a virtual X display, so that Blender's quit does what an
    interactive session's does (in background mode Blender never auto-saves preferences)."""
    xvfb = shutil.which("xvfb-run")
    if xvfb:
        # A random first display number keeps two tests run at once off the same display.
        return [xvfb, "-a", "-n", str(random.randrange(100, 60000)), *cmd]
    if os.environ.get("DISPLAY"):
        return cmd
    raise AssertionError("an interactive session needs xvfb-run (Debian package xvfb) or DISPLAY")


def blender(*args):
    return [bpy.app.binary_path, *args]


def probe(output):
    """(module file, engine registered, listed in the preferences) printed by PROBE."""
    lines = [line for line in output.splitlines() if line.startswith("PROBE ")]
    assert len(lines) == 1, output
    path, engine, listed = lines[0].split(" ")[1:]
    return path, engine == "True", listed == "True"


def under(path, folder):
    return os.path.realpath(path).startswith(os.path.realpath(folder) + os.sep)


def save_preferences(env, expr=""):
    """Writes userpref.blend with a plain Blender, after running expr."""
    code, out = run(blender("-b", "--python-exit-code", "1", "--python-expr",
                            "import bpy, addon_utils\n" + expr + "\nbpy.ops.wm.save_userpref()"),
                    env)
    path = os.path.join(env["BLENDER_USER_CONFIG"], "userpref.blend")
    assert code == 0 and os.path.isfile(path), out
    return path, out


def assert_plain_blender_clean(env):
    """A plain Blender started afterwards neither misses nor lists the add-on."""
    code, out = run(blender("-b", "--python-expr", PROBE), env)
    assert code == 0, out
    assert "ModuleNotFoundError" not in out and "addon not loaded" not in out, out
    path, engine, listed = probe(out)
    assert (path, engine, listed) == ("None", False, False), out


def read(path):
    with open(path, "rb") as f:
        return f.read()


def test_launcher_leaves_preferences_byte_identical():
    root = tmpdir()
    env = user_env(root)
    prefs, _ = save_preferences(env)
    before = read(prefs)
    # Headless, quitting through the operator File > Quit runs.
    code, out = run([launcher(), "-b", "--python-expr", PROBE + "; bpy.ops.wm.quit_blender()"], env)
    assert code == 0, out
    path, engine, listed = probe(out)
    assert under(path, BUILD_ADDONS) and engine and not listed, out
    assert read(prefs) == before, "a headless launcher session rewrote userpref.blend"
    # With a window: this quit auto-saves the preferences when they changed.
    code, out = run(with_window([launcher(), "--python-expr", QUIT_LATER]), env)
    assert code == 0, out
    path, engine, listed = probe(out)
    assert under(path, BUILD_ADDONS) and engine and not listed, out
    assert "Writing userprefs" not in out, out
    assert read(prefs) == before, "an interactive launcher session rewrote userpref.blend"
    assert_plain_blender_clean(env)


def test_launcher_creates_no_preferences():
    root = tmpdir()
    env = user_env(root)
    code, out = run(with_window([launcher(), "--python-expr", QUIT_LATER]), env)
    assert code == 0, out
    assert probe(out)[1], out
    assert not os.path.exists(os.path.join(env["BLENDER_USER_CONFIG"], "userpref.blend")), out
    assert_plain_blender_clean(env)


def test_autosave_never_records_the_addon():
    # The user changes a preference in a launcher session: Blender auto-saves on quit, and what
    # it saves does not enable the add-on.
    root = tmpdir()
    env = user_env(root)
    prefs, _ = save_preferences(env)
    before = read(prefs)
    change = QUIT_LATER.replace("def quit_now():\n",
                                "def quit_now():\n    bpy.context.preferences.view.ui_scale = 1.25\n")
    code, out = run(with_window([launcher(), "--python-expr", change]), env)
    assert code == 0, out
    assert probe(out)[1], out
    assert read(prefs) != before, "the changed preference was not auto-saved: " + out
    code, out = run(blender("-b", "--python-expr",
                            PROBE + "; print('SCALE', bpy.context.preferences.view.ui_scale)"),
                    env)
    assert "SCALE 1.25" in out, out
    assert "ModuleNotFoundError" not in out and probe(out) == ("None", False, False), out


FAKE = '''bl_info = {"name": "Relativistic (planted copy)", "blender": (3, 4, 0), "category": "Render"}
import bpy


def register():
    bpy.types.Scene.planted_copy = bpy.props.BoolProperty()
    print("PLANTED-REGISTER")


def unregister():
    del bpy.types.Scene.planted_copy
    print("PLANTED-UNREGISTER")
'''


def plant_enabled_copy(env):
    """A different `relativistic` in the user's add-ons, enabled by the user's preferences."""
    folder = os.path.join(env["BLENDER_USER_SCRIPTS"], "addons", "relativistic")
    os.makedirs(folder)
    with open(os.path.join(folder, "__init__.py"), "w") as f:
        f.write(FAKE)
    prefs, out = save_preferences(
        env, "assert addon_utils.enable('relativistic', default_set=True) is not None")
    assert "PLANTED-REGISTER" in out, out
    return folder, prefs


def test_build_copy_wins_over_an_enabled_installed_copy():
    root = tmpdir()
    env = user_env(root)
    folder, prefs = plant_enabled_copy(env)
    before = read(prefs)
    # A plain Blender loads the planted copy at start-up...
    code, out = run(blender("-b", "--python-expr", PROBE), env)
    assert code == 0 and "PLANTED-REGISTER" in out, out
    assert under(probe(out)[0], folder), out
    # ...the launcher never imports it, and runs the build's.
    code, out = run([launcher(), "-b", "--python-expr",
                     PROBE + "; print('PLANTED', hasattr(bpy.types.Scene, 'planted_copy'))"], env)
    assert code == 0, out
    assert "PLANTED-REGISTER" not in out and "PLANTED False" in out, out
    path, engine, listed = probe(out)
    assert under(path, BUILD_ADDONS) and engine, out
    assert listed, "the user's own preferences still enable their copy"
    assert read(prefs) == before
    # Without preferences that enable it, a copy in the add-ons folder is not imported either.
    os.remove(prefs)
    code, out = run([launcher(), "-b", "--python-expr", PROBE], env)
    assert code == 0 and "PLANTED" not in out, out
    assert under(probe(out)[0], BUILD_ADDONS), out


def launcher_expression():
    with open(launcher()) as f:
        text = f.read()
    m = re.search(r"--python-expr '(.*?)' \"\$@\"", text, re.S)
    assert m, "the launcher's Python expression was not found"
    return m.group(1)


def test_copy_loaded_at_startup_is_replaced():
    # A Blender that ignores PYTHONPATH imports the copy the preferences enable before the
    # launcher's expression runs: the expression unregisters it and registers the build's.
    root = tmpdir()
    env = user_env(root)
    plant_enabled_copy(env)
    code, out = run(blender("-b", "--python-exit-code", "1", "--python-expr", launcher_expression(),
                            "--python-expr",
                            PROBE + "; print('PLANTED', hasattr(bpy.types.Scene, 'planted_copy'))"),
                    env)
    assert code == 0, out
    assert out.index("PLANTED-REGISTER") < out.index("PLANTED-UNREGISTER"), out
    assert "PLANTED False" in out, out
    path, engine, _ = probe(out)
    assert under(path, BUILD_ADDONS) and engine, out


def test_installed_zip_copy_is_not_loaded():
    # The real add-on from the zip, enabled by the preferences: its bridge and engine library
    # must not be mapped into a launcher session (they would shadow the build's, having the same
    # names).
    root = tmpdir()
    env = user_env(root)
    addons = os.path.join(env["BLENDER_USER_SCRIPTS"], "addons")
    with zipfile.ZipFile(os.environ["REL_ADDON_ZIP"]) as z:
        z.extractall(addons)
    for name in os.listdir(os.path.join(addons, "relativistic")):
        if name.endswith(".so") or ".so." in name:
            os.chmod(os.path.join(addons, "relativistic", name), 0o755)
    save_preferences(env, "assert addon_utils.enable('relativistic', default_set=True) is not None")
    maps = ("; print('MAPPED', sorted({l.split()[-1] for l in open('/proc/self/maps') "
            "if 'relativistic' in l and l.split()[-1].startswith('/')}))")
    code, out = run(blender("-b", "--python-expr", PROBE + maps), env)
    assert code == 0 and under(probe(out)[0], addons), out
    code, out = run([launcher(), "-b", "--python-expr", PROBE + maps], env)
    assert code == 0, out
    assert under(probe(out)[0], BUILD_ADDONS), out
    mapped = eval(out.split("MAPPED ", 1)[1].splitlines()[0])
    libraries = [p for p in mapped if p.endswith(".so") or ".so." in p]
    assert libraries and all(under(p, BUILD) for p in libraries), mapped


def cmake_install(env, *args):
    code, out = run([cache_value("CMAKE_COMMAND"), "--install", BUILD, *args], env)
    assert code == 0, out
    return out


def assert_addon_installed(folder):
    names = set(os.listdir(folder))
    assert {"__init__.py", "engine.py", "_bridge.so"} <= names, names
    assert any(n.startswith("librelativistic.so") for n in names), names
    for dirpath, dirnames, _ in os.walk(folder):
        assert "__pycache__" not in dirnames, dirpath


def configured_addons_dir(default):
    """Where the add-on should go: REL_BLENDER_ADDONS_DIR when the build sets it."""
    value = cache_value("REL_BLENDER_ADDONS_DIR")
    return value or default


def test_install_into_blender_user_scripts():
    root = tmpdir()
    env = user_env(root)
    cmake_install(env)
    target = os.path.join(configured_addons_dir(os.path.join(env["BLENDER_USER_SCRIPTS"], "addons")),
                          "relativistic")
    assert_addon_installed(target)
    assert not os.path.exists(os.path.join(env["HOME"], ".config")), "HOME was used"
    # A plain Blender with these scripts enables the installed copy.
    code, out = run(blender("-b", "--addons", "relativistic", "--python-expr", PROBE), env)
    assert code == 0, out
    path, engine, listed = probe(out)
    assert under(path, target) and engine and not listed, out


def test_install_into_home_with_destdir():
    root = tmpdir()
    stage = os.path.join(root, "stage")
    env = user_env(root, BLENDER_USER_SCRIPTS=None, DESTDIR=stage)
    cmake_install(env)
    home_addons = os.path.join(env["HOME"], ".config", "blender", "3.4", "scripts", "addons")
    target = configured_addons_dir(home_addons)
    assert_addon_installed(stage + os.path.join(target, "relativistic"))
    assert not os.path.exists(env["HOME"]), "DESTDIR was not honoured"


def test_install_with_prefix():
    root = tmpdir()
    stage = os.path.join(root, "stage")
    prefix = os.path.join(root, "prefix")
    env = user_env(root, DESTDIR=stage)
    cmake_install(env, "--prefix", prefix)
    addons = configured_addons_dir(os.path.join("share", "blender", "scripts", "addons"))
    addons = os.path.join(prefix, addons)
    assert_addon_installed(stage + os.path.join(addons, "relativistic"))
    staged_launcher = stage + os.path.join(prefix, "bin", "relativistic-blender")
    assert os.access(staged_launcher, os.X_OK)
    text = read(staged_launcher).decode()
    assert addons in text and stage not in text, text
    for folder in (prefix, env["BLENDER_USER_SCRIPTS"], env["HOME"]):
        assert not os.path.exists(folder), folder
    # Installed for real, the launcher runs the installed add-on.
    prefix = os.path.join(root, "real")
    cmake_install(user_env(root), "--prefix", prefix)
    addons = os.path.join(prefix, configured_addons_dir(os.path.join("share", "blender", "scripts",
                                                                       "addons")))
    code, out = run([os.path.join(prefix, "bin", "relativistic-blender"), "-b", "--factory-startup",
                     "--python-expr", PROBE], env=user_env(root))
    assert code == 0, out
    path, engine, _ = probe(out)
    assert under(path, addons) and engine, out


def save_relativistic_scene(root):
    """The factory scene (cube, camera, light) set to render with Relativistic, saved."""
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    scene.render.resolution_x, scene.render.resolution_y = 16, 12
    scene.render.resolution_percentage = 100
    scene.frame_start = scene.frame_end = 1
    scene.render.image_settings.file_format = 'PNG'
    scene.render.filepath = os.path.join(root, "out", "frame_")
    scene.relativistic.samples = 1
    scene.eevee.taa_render_samples = 1
    path = os.path.join(root, "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
    return path, os.path.join(root, "out", "frame_0001.png")


def test_missing_addon_falls_back_to_eevee():
    root = tmpdir()
    path, image = save_relativistic_scene(root)
    code, out = run(blender("-b", path, "--python-expr",
                            "import bpy; print('ENGINE', bpy.context.scene.render.engine)", "-a"),
                    user_env(root))
    assert code == 0, out
    assert "Engine 'RELATIVISTIC' not available" in out, out
    assert "ENGINE BLENDER_EEVEE" in out, out
    assert os.path.isfile(image), out


def test_farm_guard():
    with open(README) as f:
        assert GUARD in f.read(), "README.md must give the guard tested here"
    root = tmpdir()
    path, image = save_relativistic_scene(root)
    code, out = run(blender("-b", path, "--python-expr", GUARD, "-a"), user_env(root))
    assert code != 0, out
    assert "the Relativistic engine is not available" in out, out
    assert not os.path.exists(image), "the guard let the render run"
    code, out = run([launcher(), "-b", path, "--python-expr", GUARD, "-a"], user_env(root))
    assert code == 0, out
    assert os.path.isfile(image), out


harness.run(globals())
