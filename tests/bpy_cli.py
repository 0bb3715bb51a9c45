"""Blender's command line for Blender as a Python module (PyPI's `bpy`), so that the headless tests
run unchanged on the Blender releases published there:

    python bpy_cli.py ADDON_PARENT [blender arguments...]

enables the add-on in ADDON_PARENT/relativistic for this process only (as the launcher does for
the application), then takes the arguments in order as Blender does: `-b`, `--factory-startup`,
`--python-exit-code N`, `--python FILE`, `--python-expr EXPR`, a .blend file, `-o PATH`,
`-F FORMAT`, `-x 0|1`, `-E ENGINE`, `-t N`, `-s N`, `-e N`, `-j N`, `-f N`, `-a`; `--` ends them
and the rest is left to the scripts in sys.argv. The exit code follows Blender's: 0, or the
--python-exit-code value when a script raises. A render error is printed and the next argument
taken, as `blender -b` does."""
import os
import sys
import traceback


def enable_addon(parent):
    import addon_utils
    parent = os.path.realpath(parent)
    sys.path[:] = [parent] + [p for p in sys.path if os.path.realpath(p) != parent]
    mod = addon_utils.enable("relativistic", persistent=True)
    path = os.path.realpath(getattr(mod, "__file__", None) or "")
    if mod is None or not path.startswith(parent + os.sep):
        print("bpy_cli: the Relativistic add-on in", parent, "failed to load", file=sys.stderr)
        sys.exit(1)


def set_format(scene, fmt):
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # 5.0+: multilayer EXR is a media type of its own
        settings.media_type = 'MULTI_LAYER_IMAGE' if fmt == 'OPEN_EXR_MULTILAYER' else 'IMAGE'
    settings.file_format = fmt


def render(bpy, frames):
    """Renders frames (start, end) or the scene's range (None) as `-f`/`-a` do: with the output
    path's frame numbering, into scene.render.filepath."""
    scene = bpy.context.scene
    kept = scene.frame_start, scene.frame_end
    if frames is not None:
        scene.frame_start, scene.frame_end = frames
    try:
        bpy.ops.render.render(animation=True)
    except RuntimeError as e:
        print(str(e).strip(), flush=True)
    finally:
        scene.frame_start, scene.frame_end = kept


def run_script(path, exit_code):
    namespace = {"__name__": "__main__", "__file__": path}
    try:
        with open(path, encoding="utf-8") as f:
            code = compile(f.read(), path, "exec")
        exec(code, namespace)
    except SystemExit as e:
        if e.code not in (None, 0):
            raise
    except Exception:
        traceback.print_exc()
        sys.stdout.flush()
        if exit_code:
            sys.exit(exit_code)


def run_expr(expr, exit_code):
    try:
        exec(compile(expr, "<string>", "exec"), {"__name__": "__main__"})
    except Exception:
        traceback.print_exc()
        if exit_code:
            sys.exit(exit_code)


def main(argv):
    parent, args = argv[0], argv[1:]
    sys.argv = ["blender"] + args
    import bpy
    enable_addon(parent)
    exit_code = 0
    i = 0

    def value():
        nonlocal i
        if i >= len(args):
            raise SystemExit(f"bpy_cli: {args[i - 1]} needs a value")
        i += 1
        return args[i - 1]

    while i < len(args):
        a = args[i]
        i += 1
        scene = bpy.context.scene
        if a == "--":
            break
        elif a in ("-b", "--background", "--factory-startup", "-noaudio", "--disable-autoexec"):
            pass  # the module is always in the background, on factory settings (empty user folders)
        elif a == "--python-exit-code":
            exit_code = int(value())
        elif a in ("-P", "--python"):
            run_script(value(), exit_code)
        elif a == "--python-expr":
            run_expr(value(), exit_code)
        elif a in ("-o", "--render-output"):
            path = value()
            scene.render.filepath = path if path.startswith("//") else os.path.abspath(path)
        elif a in ("-F", "--render-format"):
            set_format(scene, value())
        elif a in ("-x", "--use-extension"):
            scene.render.use_file_extension = value() != "0"
        elif a in ("-E", "--engine"):
            scene.render.engine = value()
        elif a in ("-t", "--threads"):
            n = int(value())
            scene.render.threads_mode = 'AUTO' if n == 0 else 'FIXED'
            if n:
                scene.render.threads = n
        elif a in ("-s", "--frame-start"):
            scene.frame_start = int(value())
        elif a in ("-e", "--frame-end"):
            scene.frame_end = int(value())
        elif a in ("-j", "--frame-jump"):
            scene.frame_step = int(value())
        elif a in ("-f", "--render-frame"):
            frame = int(value())
            render(bpy, (frame, frame))
        elif a in ("-a", "--render-anim"):
            render(bpy, None)
        elif a.startswith("-"):
            raise SystemExit(f"bpy_cli: the argument {a} is not supported")
        else:
            bpy.ops.wm.open_mainfile(filepath=a)
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
