"""The hostile-scene set: scenes a user can make that an engine easily gets wrong, each saved as a
.blend and rendered in a separate Blender process through the launcher (a crash or a hang there
fails the case instead of the test run), except the resolution percentages, which render in
this process to save time.

Every case checks three things: the exit code (0, or an error where the scene is invalid; never
a crash or a timeout), what was printed (an error naming the object and the problem, or a
warning), and the image written (none for a frame stopped by an error; otherwise one of the size
Blender gives the frame, with the right pixels where it matters). Each test function collects
the failures of all its cases and reports them together; every case prints one summary line.

Run inside headless Blender (see harness):
    relativistic-blender -b --factory-startup --python-exit-code 1 \
        --python tests/blender/test_hostile.py -- NAME
with REL_LAUNCHER naming the launcher."""
import concurrent.futures
import os
import struct
import subprocess
import sys
import time
import zlib

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, material, tmpdir  # noqa: E402

QUAD = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
CUBE_V = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
CUBE_F = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
TIMEOUT = 120
EXTENSIONS = {"PNG": ".png", "OPEN_EXR": ".exr", "OPEN_EXR_MULTILAYER": ".exr", "JPEG": ".jpg",
              "TIFF": ".tif"}


# ---------------------------------------------------------------------------------------------
# Scenes

def reset(width=32, height=24, transparent=True):
    """An empty scene for the engine: no objects or data left from an earlier case, no border,
    Albedo at 2 samples, PNG RGBA output, the Standard view transform (PNG values are sRGB)."""
    scene = clear_scene(width, height)
    for coll in (bpy.data.curves, bpy.data.metaballs):
        for block in list(coll):
            coll.remove(block)
    r = scene.render
    r.use_border = False
    r.use_crop_to_border = False
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = 0.0, 1.0, 0.0, 1.0
    r.film_transparent = transparent
    r.use_file_extension = True
    r.image_settings.file_format = 'PNG'
    r.image_settings.color_mode = 'RGBA'
    r.image_settings.color_depth = '8'
    r.image_settings.exr_codec = 'ZIP'
    s = scene.relativistic
    s.integrator, s.samples = 'ALBEDO', 2
    return scene


def top_camera(scale=8.0, location=(0.0, 0.0, 10.0)):
    """An orthographic camera looking down -Z: with 32 px across and scale 8, 4 px per unit."""
    return add_camera(location=location, ortho_scale=scale)


def witness(location=(-3.0, 2.0, 0.0)):
    """A small green quad in the top-left corner of the top camera's view: that it shows proves
    the frame was rendered, whatever else is in the scene."""
    return add_mesh_object("Witness", [(x * 0.5, y * 0.5, 0) for x, y, _ in QUAD], [(0, 1, 2, 3)],
                           mats=(material("Witness Paint", (0.1, 0.8, 0.1)),), location=location)


def world_color(scene, color):
    scene.world = bpy.data.worlds.new("Sky")
    scene.world.use_nodes = False
    scene.world.color = color


def emission_material(name, color):
    return harness.shader(name, "ShaderNodeEmission", color, Strength=1.0)


def save(directory, name):
    path = os.path.join(directory, name + ".blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True, relative_remap=False)
    return path


# ---------------------------------------------------------------------------------------------
# Running a saved scene in another Blender

_user_dirs = None


def child_env():
    """The environment of a rendering Blender: its user configuration and scripts in a fresh
    folder, so nothing reads or touches a user's preferences."""
    global _user_dirs
    if _user_dirs is None:
        base = tmpdir()
        _user_dirs = (os.path.join(base, "config"), os.path.join(base, "scripts"))
        for d in _user_dirs:
            os.makedirs(d, exist_ok=True)
    return dict(os.environ, BLENDER_USER_CONFIG=_user_dirs[0], BLENDER_USER_SCRIPTS=_user_dirs[1])


class Run:
    """One frame rendered through the launcher: exit code (None after a timeout), output, time,
    and the files written under the output prefix."""

    def __init__(self, blend, out_prefix, fmt):
        os.makedirs(os.path.dirname(out_prefix), exist_ok=True)
        cmd = [harness.launcher(), "-b", blend, "-o", out_prefix, "-F", fmt, "-f", "1"]
        start = time.perf_counter()
        try:
            proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  errors="replace", timeout=TIMEOUT, env=child_env())
            self.code, self.out = proc.returncode, proc.stdout
        except subprocess.TimeoutExpired as e:
            out = e.stdout or b""
            self.code = None
            self.out = out.decode(errors="replace") if isinstance(out, bytes) else out
        self.seconds = time.perf_counter() - start
        d, base = os.path.split(out_prefix)
        self.files = sorted(os.path.join(d, f) for f in os.listdir(d) if f.startswith(base))

    def crashed(self):
        return self.code is not None and (self.code < 0 or self.code >= 128) or \
            "Segmentation fault" in self.out or "Aborted" in self.out

    def status(self):
        """What became of the process, in words, or None when it exited by itself."""
        if self.code is None:
            return f"hang: no exit within {TIMEOUT} s"
        if self.crashed():
            hint = [ln for ln in self.out.splitlines() if "rror" in ln][-1:] or [""]
            return f"crash: exit code {self.code} {hint[0][:160]!r}"
        return None

    def error_lines(self):
        return [ln for ln in self.out.splitlines() if "error" in ln.lower()]

    def lines_with(self, words, errors_only=False):
        lines = self.error_lines() if errors_only else self.out.splitlines()
        return [ln for ln in lines if all(w in ln for w in words)]

    def tail(self, n=6):
        lines = [ln for ln in self.out.splitlines() if ln.strip()]
        interesting = [ln for ln in lines if "rror" in ln or "arning" in ln or "Relativistic:" in ln
                       or "Traceback" in ln]
        return " | ".join((interesting or lines)[-n:])[-600:]


def render_all(jobs, workers=2):
    """Renders (blend, out_prefix, fmt) jobs two at a time; returns the Runs in order."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda job: Run(*job), jobs))


# ---------------------------------------------------------------------------------------------
# Reading images back

def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise ValueError(f"{os.path.basename(path)} is not a PNG")
    return struct.unpack(">II", head[16:24])


def _exr_attributes(data, pos):
    """One header's attributes from pos: ({name: (type, bytes)}, the position after it)."""
    attrs = {}
    while data[pos] != 0:
        end = data.index(b"\0", pos)
        name = data[pos:end].decode()
        pos = end + 1
        end = data.index(b"\0", pos)
        kind = data[pos:end].decode()
        pos = end + 1
        size = struct.unpack_from("<i", data, pos)[0]
        attrs[name] = (kind, data[pos + 4:pos + 4 + size])
        pos += 4 + size
    return attrs, pos + 1


def _exr_headers(data):
    """(version, [attributes of each part], position of the offset tables). A multi-part file
    (version bit 0x1000, as Blender 5.0 writes multilayer EXR) has one header per part and an
    empty one after the last."""
    if struct.unpack_from("<I", data, 0)[0] != 20000630:
        raise ValueError("not an OpenEXR file")
    version = struct.unpack_from("<I", data, 4)[0]
    attrs, pos = _exr_attributes(data, 8)
    headers = [attrs]
    if version & 0x1000:
        while data[pos] != 0:
            attrs, pos = _exr_attributes(data, pos)
            headers.append(attrs)
        pos += 1
    return version, headers, pos


def _exr_channels(raw):
    out, p = [], 0
    while raw[p] != 0:
        end = raw.index(b"\0", p)
        name = raw[p:end].decode()
        out.append((name, struct.unpack_from("<i", raw, end + 1)[0]))
        p = end + 1 + 16
    return out


def read_exr(path):
    """A scanline OpenEXR file (uncompressed or ZIP, one part or several) read without Blender:
    (width, height) of its display window and {channel: (height, width) float array, row 0 at
    the top}. Blender's image loader gives no pixels for a multilayer file, hence this reader."""
    data = open(path, "rb").read()
    version, headers, pos = _exr_headers(data)
    multipart = bool(version & 0x1000)
    if version & 0x200:
        raise ValueError(f"{os.path.basename(path)}: tiles not read")
    dx0, dy0, dx1, dy1 = struct.unpack("<4i", headers[0]["displayWindow"][1])
    size = (dx1 - dx0 + 1, dy1 - dy0 + 1)
    nbytes = {0: 4, 1: 2, 2: 4}
    dtypes = {0: "<u4", 1: "<f2", 2: "<f4"}
    planes = {}
    parts = []
    for attrs in headers:
        x0, y0, x1, y1 = struct.unpack("<4i", attrs["dataWindow"][1])
        channels = _exr_channels(attrs["channels"][1])
        compression = attrs["compression"][1][0]
        lines_per_block = {0: 1, 2: 1, 3: 16}.get(compression)
        if lines_per_block is None:
            raise ValueError(f"{os.path.basename(path)}: compression {compression} not read")
        blocks = -(-(y1 - y0 + 1) // lines_per_block)
        if multipart:
            blocks = struct.unpack("<i", attrs["chunkCount"][1])[0]
        offsets = struct.unpack_from(f"<{blocks}Q", data, pos)
        pos += 8 * blocks
        parts.append((x0, x1, y1, channels, compression, lines_per_block, offsets))
        for name, _ in channels:
            planes[name] = np.zeros((size[1], size[0]), np.float32)
    for x0, x1, y1, channels, compression, lines_per_block, offsets in parts:
        width = x1 - x0 + 1
        for offset in offsets:
            if multipart:
                offset += 4  # the chunk's part number
            y, n = struct.unpack_from("<ii", data, offset)
            chunk = data[offset + 8:offset + 8 + n]
            lines = min(lines_per_block, y1 - y + 1)
            expected = lines * width * sum(nbytes[t] for _, t in channels)
            if compression in (2, 3) and n < expected:
                t = np.frombuffer(zlib.decompress(chunk), np.uint8).astype(np.int64)
                t[1:] -= 128
                t = (np.cumsum(t) & 0xFF).astype(np.uint8)
                half = (len(t) + 1) // 2
                raw = np.empty_like(t)
                raw[0::2], raw[1::2] = t[:half], t[half:]
                chunk = raw.tobytes()
            # The data window placed in the display window, clipped to it.
            col0 = x0 - dx0
            lo, hi = max(col0, 0), min(col0 + width, size[0])
            p = 0
            for line in range(lines):
                row = y + line - dy0
                for name, t in channels:
                    values = np.frombuffer(chunk, dtypes[t], width, p)
                    p += width * nbytes[t]
                    if 0 <= row < size[1] and lo < hi:
                        planes[name][row, lo:hi] = values[lo - col0:hi - col0]
    return size, planes


def read_output(path):
    """An output image as (size, pixels, linear): pixels a float array (height, width, 4), row 0
    at the top; linear is False for byte images, whose values stay encoded (sRGB). PNG sizes come
    from the file header, EXR ones from Blender's loader or, for multilayer files, the header."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".exr":
        with open(path, "rb") as f:
            _, headers, _ = _exr_headers(f.read(1 << 16))
        names = [n for attrs in headers for n, _ in _exr_channels(attrs["channels"][1])]
        if any(n.endswith(".Combined.R") for n in names):
            size, planes = read_exr(path)
            prefix = next(n for n in names if n.endswith(".Combined.R"))[:-1]
            px = np.stack([planes.get(prefix + c, np.ones((size[1], size[0]), np.float32)
                                      if c == "A" else np.zeros((size[1], size[0]), np.float32))
                           for c in "RGBA"], axis=-1)
            return size, px, True
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        if ext == ".png" and (w, h) != png_size(path):
            raise ValueError(f"Blender reads {w}x{h}, the PNG header says {png_size(path)}")
        px = np.empty(w * h * 4, np.float32)
        if w * h:
            img.pixels.foreach_get(px)
        linear = img.is_float
    finally:
        bpy.data.images.remove(img)
    return (w, h), px.reshape(h, w, 4)[::-1], linear


def srgb(c):
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(np.maximum(c, 0), 1 / 2.4) - 0.055)


# ---------------------------------------------------------------------------------------------
# Cases

class Case:
    """A scene to save and render, and what must come of it.

    error: words that one error line must contain all of (the frame is then stopped: no image),
    or None: the frame renders (exit code 0, one image of `size`). check(pixels, linear, run)
    returns a list of problems with the image's content; `log` lists word lists that some line
    of the output must contain (warnings)."""

    def __init__(self, name, build, fmt="PNG", error=None, size=(32, 24), check=None, log=()):
        self.name, self.build, self.fmt = name, build, fmt
        self.error, self.size, self.check, self.log = error, size, check, log


def run_cases(title, cases):
    """Builds and saves every case, renders them in other Blenders, and checks each; prints a
    line per case and fails listing every case that went wrong."""
    start = time.perf_counter()
    d = tmpdir()
    jobs = []
    for case in cases:
        case.build()
        blend = save(d, case.name)
        jobs.append((blend, os.path.join(d, "out_" + case.name, "f_"), case.fmt))
    runs = render_all(jobs)
    failures = []
    for case, run in zip(cases, runs):
        problems = evaluate(case, run)
        what = f"exit {run.code}, {len(run.files)} file(s)"
        if run.files and not problems:
            what += f" {case.size[0]}x{case.size[1]}"
        if case.error is not None and not problems:
            what += f", {run.lines_with(case.error, errors_only=True)[0].strip()[:110]!r}"
        verdict = "ok" if not problems else "FAIL: " + "; ".join(problems)
        print(f"hostile {title}: {case.name} [{case.fmt}] {run.seconds:.1f} s, {what}: {verdict}")
        if problems:
            failures.append(f"{case.name} [{case.fmt}]: {'; '.join(problems)}\n"
                            f"      output: {run.tail()}")
    print(f"hostile {title}: {len(cases) - len(failures)}/{len(cases)} cases pass in "
          f"{time.perf_counter() - start:.1f} s")
    sys.stdout.flush()
    assert not failures, f"{len(failures)} of {len(cases)} {title} cases fail:\n  " + \
        "\n  ".join(failures)


def evaluate(case, run):
    status = run.status()
    if status is not None:
        return [status]
    problems = []
    if "Traceback" in run.out:
        tb = [ln for ln in run.out.splitlines() if ln.strip() and not ln.startswith(" ")]
        last = [ln for ln in tb if "Error" in ln][-1:] or ["?"]
        problems.append(f"a Python traceback was printed ({last[0].strip()[:160]})")
    if case.error is not None:
        if not run.lines_with(case.error, errors_only=True):
            problems.append(f"no error line naming {case.error} (errors: "
                            f"{[ln[:160] for ln in run.error_lines()][:3]})")
        if run.files:
            problems.append(f"an image was written despite the error: "
                            f"{[os.path.basename(f) for f in run.files]}")
        return problems
    if run.code != 0:
        problems.append(f"exit code {run.code}")
    for line in run.lines_with(["Error"]):
        if "Traceback" not in line and any(w in line for w in ("Object", "Scene", "Camera",
                                                                "Light", "Material")):
            problems.append(f"error printed: {line.strip()[:200]}")
            break
    for words in case.log:
        if not run.lines_with(words):
            problems.append(f"no line of the log names {words}")
    if len(run.files) != 1:
        problems.append(f"{len(run.files)} images written, expected 1 "
                        f"({[os.path.basename(f) for f in run.files]})")
        return problems
    path = run.files[0]
    if not path.endswith(EXTENSIONS[case.fmt]):
        problems.append(f"{os.path.basename(path)} is not a {case.fmt} file")
    try:
        size, px, linear = read_output(path)
    except Exception as e:  # noqa: BLE001 (an unreadable file is the finding)
        return problems + [f"{os.path.basename(path)} unreadable: {e}"]
    if tuple(size) != tuple(case.size):
        problems.append(f"image is {size[0]}x{size[1]}, expected {case.size[0]}x{case.size[1]}")
    elif case.check is not None:
        problems += case.check(px, linear, run)
    return problems


def covered(px, rows, cols, minimum, maximum=None, what="object"):
    """Problems unless the count of covered (alpha > 0.5) pixels in the window is in range."""
    n = int((px[rows, cols, 3] > 0.5).sum())
    if n < minimum or (maximum is not None and n > maximum):
        want = f">= {minimum}" if maximum is None else f"{minimum}..{maximum}"
        return [f"{what} covers {n} pixels, expected {want}"]
    return []


def witness_shows(px, linear, run=None):
    """The witness quad (top-left of a 32x24 top view) is there, green."""
    patch = px[3:5, 3:5]
    green = srgb((0.1, 0.8, 0.1)) if not linear else np.array((0.1, 0.8, 0.1))
    ok = (patch[..., 3] > 0.99).all() and np.abs(patch[..., :3] - green).max() < 0.05
    return [] if ok else [f"the witness quad is missing (pixel {np.round(px[4, 4], 3).tolist()})"]


def finite(px, linear, run=None):
    return [] if np.isfinite(px).all() else [f"{int((~np.isfinite(px)).sum())} non-finite values"]


def checks(*fns):
    def check(px, linear, run):
        return [p for fn in fns for p in fn(px, linear, run)]
    return check


# ---------------------------------------------------------------------------------------------
# Invalid scenes: an error that names the object and the problem, no image, no crash

def _mover(name, velocity, kind="mesh"):
    def build():
        reset(16, 12)
        add_mesh_object("Backdrop", QUAD, [(0, 1, 2, 3)], location=(0, 0, -5))
        cam = add_camera()
        if kind == "mesh":
            obj = add_mesh_object(name, QUAD, [(0, 1, 2, 3)], location=(0.5, 0, -4))
        elif kind == "camera":
            obj = cam
            cam.name = name
        else:
            light = bpy.data.lights.new(name, 'POINT')
            light.energy = 100.0
            obj = bpy.data.objects.new(name, light)
            obj.location = (0, 0, -2)
            bpy.context.scene.collection.objects.link(obj)
            bpy.context.scene.relativistic.integrator = 'PATH'
        obj["velocity"] = velocity
    return build


def _no_camera():
    reset(16, 12)
    add_mesh_object("Lonely", QUAD, [(0, 1, 2, 3)], location=(0, 0, -5))
    bpy.context.scene.camera = None


def _panoramic():
    """A panorama the engine does not render (the polynomial fisheye; the others render)."""
    reset(16, 12)
    add_mesh_object("Thing", QUAD, [(0, 1, 2, 3)], location=(0, 0, -5))
    cam = add_camera()
    cam.name = "Fisheye"
    cam.data.type = 'PANO'
    pano = cam.data if hasattr(cam.data, "panorama_type") else cam.data.cycles
    pano.panorama_type = 'FISHEYE_LENS_POLYNOMIAL'


def test_invalid_scenes_report_errors():
    """Bad velocity properties (a string, 2 components, NaN, |v| = 1 and above, on a mesh, a
    camera and a light), no camera and an unsupported panorama: each stops the frame with an error
    naming the object and the problem, writes no image, and does not crash."""
    run_cases("invalid", [
        Case("velocity_string", _mover("Rocket", "fast"), error=["Rocket", "velocity", "3"]),
        Case("velocity_two_components", _mover("Flat", (0.1, 0.2)),
             error=["Flat", "velocity", "3"]),
        Case("velocity_nan", _mover("Ghost", (float("nan"), 0.0, 0.0)),
             error=["Ghost", "not finite"]),
        Case("velocity_above_light", _mover("Rocket", (0.8, 0.7, 0.3)),
             error=["Object 'Rocket'", "speed", "speed of light"]),
        Case("velocity_exactly_light", _mover("Photon", (0.0, 0.6, 0.8)),
             error=["Photon", "speed", "speed of light"]),
        Case("velocity_on_camera", _mover("Observer", (0.0, 1.5, 0.0), kind="camera"),
             error=["Observer", "speed of light"]),
        Case("velocity_on_light", _mover("Lamp", (1.2, 0.0, 0.0), kind="light"),
             error=["Lamp", "speed of light"]),
        Case("velocity_infinite_on_camera",
             _mover("Observer", (0.0, float("inf"), 0.0), kind="camera"),
             error=["Observer", "not finite"]),
        Case("no_camera", _no_camera, error=["camera"]),
        Case("unsupported_panorama", _panoramic, error=["Fisheye", "FISHEYE_LENS_POLYNOMIAL"]),
    ])


# ---------------------------------------------------------------------------------------------
# Degenerate geometry and frames: renders, whole and finite

def _with_subject(make, **reset_args):
    def build():
        reset(**reset_args)
        top_camera()
        witness()
        make()
    return build


def _loose_vertices():
    add_mesh_object("Dots", [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 1)], [])


def _loose_edges():
    mesh = bpy.data.meshes.new("Wires")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 1), (1, 2), (2, 3)], [])
    obj = bpy.data.objects.new("Wires", mesh)
    bpy.context.scene.collection.objects.link(obj)


def _empty_mesh():
    obj = bpy.data.objects.new("Nothing", bpy.data.meshes.new("Nothing"))
    bpy.context.scene.collection.objects.link(obj)


def _curves():
    """A bevelled Bezier curve across the middle (a tube), and one without bevel (edges only)."""
    for name, bevel, y in (("Pipe", 0.4, 0.0), ("Thread", 0.0, -2.0)):
        curve = bpy.data.curves.new(name, 'CURVE')
        curve.dimensions = '3D'
        curve.bevel_depth = bevel
        spline = curve.splines.new('BEZIER')
        spline.bezier_points.add(1)
        for point, x in zip(spline.bezier_points, (-2.0, 2.0)):
            point.co = (x, y, 0.0)
            point.handle_left_type = point.handle_right_type = 'AUTO'
        curve.materials.append(material(name + " Paint", (0.8, 0.3, 0.1)))
        obj = bpy.data.objects.new(name, curve)
        bpy.context.scene.collection.objects.link(obj)


def _text():
    curve = bpy.data.curves.new("Label", 'FONT')
    curve.body = "HI"
    curve.size = 4.0
    curve.align_x, curve.align_y = 'CENTER', 'CENTER'
    curve.extrude = 0.1
    curve.materials.append(material("Ink", (0.8, 0.3, 0.1)))
    obj = bpy.data.objects.new("Label", curve)
    bpy.context.scene.collection.objects.link(obj)


def _metaball():
    mball = bpy.data.metaballs.new("Blob")
    mball.resolution = mball.render_resolution = 0.2
    for x in (-0.6, 0.6):
        element = mball.elements.new()
        element.co = (x, 0.0, 0.0)
        element.radius = 1.0
    mball.materials.append(material("Blob Paint", (0.8, 0.3, 0.1)))
    obj = bpy.data.objects.new("Blob", mball)
    bpy.context.scene.collection.objects.link(obj)


CENTER_ROWS, CENTER_COLS = slice(6, 18), slice(8, 24)


def _nothing_in_middle(px, linear, run):
    return covered(px, CENTER_ROWS, CENTER_COLS, 0, 0, "loose geometry")


def _something_in_middle(minimum, maximum=None):
    def check(px, linear, run):
        return covered(px, CENTER_ROWS, CENTER_COLS, minimum, maximum, "the subject")
    return check


def _far_away():
    """Everything 1e7 units from the origin: a 2-unit cube 5 units in front of a camera."""
    reset()
    far = 1e7
    add_mesh_object("Distant Cube", CUBE_V, CUBE_F, mats=(material("Far Paint", (0.8, 0.3, 0.1)),),
                    location=(far, -far, far - 5.0))
    cam = add_camera(location=(far, -far, far), lens=35.0)
    cam.data.clip_end = 100.0


def _far_check(px, linear, run):
    # 2 units at 5 (front face at 4) through a 35 mm lens: 16 x 16 px (as Cycles draws it).
    return finite(px, linear) + covered(px, slice(0, 24), slice(0, 32), 200, 310, "the far cube")


def _tiny():
    """A cube 1e-7 across, 2e-6 in front of a long lens (it fills about 70% of the frame), and
    a second one of the same size among ordinary objects, far below a pixel."""
    reset()
    add_mesh_object("Speck", [(x * 5e-8, y * 5e-8, z * 5e-8) for x, y, z in CUBE_V], CUBE_F,
                    mats=(material("Speck Paint", (0.8, 0.3, 0.1)),), location=(0, 0, -2e-6))
    add_mesh_object("Dust", [(x * 5e-8, y * 5e-8, z * 5e-8) for x, y, z in CUBE_V], CUBE_F,
                    location=(3e-7, 0, -1.0))
    cam = add_camera(lens=500.0)
    cam.data.clip_start, cam.data.clip_end = 1e-6, 10.0


def _tiny_check(px, linear, run):
    # 1e-7 at 1.95e-6 (front face) through 500 mm: 0.71 of the 36 mm sensor, 22 x 22 px.
    return finite(px, linear) + covered(px, slice(0, 24), slice(0, 32), 420, 540, "the speck")


def _one_pixel():
    # Blender's resolution is at least 4 px: 4 x 4 at 25% is its smallest frame, 1 x 1.
    reset(4, 4)
    bpy.context.scene.render.resolution_percentage = 25
    add_mesh_object("Wall", [(x * 20, y * 20, 0) for x, y, _ in QUAD], [(0, 1, 2, 3)],
                    mats=(material("Wall Paint", (0.8, 0.3, 0.1)),), location=(0, 0, -5))
    add_camera()


def _one_pixel_check(px, linear, run):
    want = srgb((0.8, 0.3, 0.1))
    ok = px[0, 0, 3] > 0.99 and np.abs(px[0, 0, :3] - want).max() < 0.03
    return [] if ok else [f"the one pixel is {np.round(px[0, 0], 3).tolist()}, not the wall"]


def _big_frame():
    scene = reset(4000, 3000)
    scene.relativistic.samples = 1
    scene.render.image_settings.compression = 0
    top_camera()
    witness()


def _big_check(px, linear, run):
    # The witness at x in [-3.5, -2.5], y in [1.5, 2.5] of an 8 x 6 view: 500 px per unit.
    patch = px[300:700, 300:700]
    ok = (patch[..., 3] > 0.99).all() and (px[1600:, 2100:, 3] == 0).all()
    return [] if ok else ["the witness quad is not where it belongs in the 4000x3000 frame"]


def test_degenerate_geometry_renders():
    """Loose vertices, loose edges and an empty mesh (nothing drawn); curves, text and metaballs
    (drawn); a scene 1e7 units from the origin and objects 1e-7 across; a 1x1 frame and a
    4000x3000 one. All render with exit code 0 and one image of the frame's size."""
    wit = witness_shows
    run_cases("degenerate", [
        Case("loose_vertices", _with_subject(_loose_vertices),
             check=checks(wit, _nothing_in_middle)),
        Case("loose_edges", _with_subject(_loose_edges), check=checks(wit, _nothing_in_middle)),
        Case("empty_mesh", _with_subject(_empty_mesh), check=checks(wit, _nothing_in_middle)),
        # The tube: 4 + 2 x 0.4 units long, 0.8 wide: about 19 x 3 px; the bare curve: nothing.
        Case("curves", _with_subject(_curves),
             check=checks(wit, _something_in_middle(40, 110),
                          lambda px, lin, run: covered(px, slice(18, 24), slice(0, 32), 0, 0,
                                                       "the unbevelled curve"))),
        Case("text", _with_subject(_text), check=checks(wit, _something_in_middle(50, 120))),
        Case("metaball", _with_subject(_metaball),
             check=checks(wit, _something_in_middle(20, 120))),
        Case("far_from_origin", _far_away, fmt="OPEN_EXR", check=_far_check),
        Case("tiny_objects", _tiny, fmt="OPEN_EXR", check=_tiny_check),
        Case("one_pixel_frame", _one_pixel, size=(1, 1), check=_one_pixel_check),
        Case("big_frame", _big_frame, size=(4000, 3000), check=_big_check),
    ])


# ---------------------------------------------------------------------------------------------
# A missing texture and an object scaled to zero: rendered, with the problem in the log

MISSING_FILE = "missing_hull_decal.png"


def _missing_image():
    """A floor whose material's Image Texture points at a file that does not exist."""
    reset(transparent=False)
    world_color(bpy.context.scene, (0.05, 0.05, 0.3))
    mat = bpy.data.materials.new("Hull Paint")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    tex = nodes.new("ShaderNodeTexImage")
    img = bpy.data.images.new("Hull Decal", 4, 4)
    img.source = 'FILE'
    img.filepath = os.path.join(tmpdir(), MISSING_FILE)
    tex.image = img
    mat.node_tree.links.new(tex.outputs["Color"], nodes["Principled BSDF"].inputs["Base Color"])
    hull = add_mesh_object("Freighter", [(x * 2, y * 2, 0) for x, y, _ in QUAD], [(0, 1, 2, 3)],
                           mats=(mat,))
    hull.data.uv_layers.new(name="UVMap")
    top_camera()


def _magenta_middle(px, linear, run):
    # The floor covers x, y in [-2, 2]: the middle 16 x 16 px; Cycles shows a missing image as
    # magenta (1, 0, 1), and the Albedo integrator shows the surface colour.
    patch = px[6:18, 10:22]
    ok = (np.abs(patch[..., :3] - (1.0, 0.0, 1.0)).max() < 0.03) and (patch[..., 3] > 0.99).all()
    return [] if ok else [f"the textured floor is {np.round(px[12, 16], 3).tolist()}, not magenta"]


def _zero_scale():
    """A cube scaled to zero beside an ordinary one."""
    reset()
    top_camera()
    witness()
    add_mesh_object("Ordinary", CUBE_V, CUBE_F, location=(1.5, 0, 0))
    gone = add_mesh_object("Vanished", CUBE_V, CUBE_F, location=(-1.5, 0, 0))
    gone.scale = (0.0, 0.0, 0.0)


def _zero_scale_check(px, linear, run):
    problems = witness_shows(px, linear)
    # The ordinary cube spans x in [0.5, 2.5], y in [-1, 1]: columns 18..26, rows 8..16.
    problems += covered(px, slice(8, 16), slice(18, 26), 64, 64, "the ordinary cube")
    problems += covered(px, slice(6, 18), slice(8, 16), 0, 0, "the zero-scaled cube")
    said = [ln for ln in run.out.splitlines() if "Vanished" in ln and
            any(w in ln.lower() for w in ("skip", "left out", "ignored", "omitted", "not rendered",
                                          "not drawn", "excluded"))]
    if not said:
        problems.append("no line of the log says 'Vanished' is skipped")
    return problems


def test_missing_image_and_zero_scale():
    """An Image Texture whose file is missing renders magenta, as in Cycles, with a warning
    naming the image, its file, the material and the object; an object scaled to zero is
    skipped, and the log says so; both frames render (exit code 0, one image)."""
    run_cases("missing/zero", [
        Case("missing_image", _missing_image, check=_magenta_middle,
             log=[["Hull Decal", MISSING_FILE, "Hull Paint", "Freighter"]]),
        Case("zero_scale", _zero_scale, check=_zero_scale_check),
    ])


# ---------------------------------------------------------------------------------------------
# Render regions, cropped or not, in every output format

REGION_W, REGION_H = 64, 48
# Border 0.25..0.75 of 64 x 48: columns 16..47 and rows 12..35 (from the top, and the bottom).
REGION_COLS, REGION_ROWS = slice(16, 48), slice(12, 36)
REGION_COLORS = {"north_east": (0.8, 0.05, 0.05), "north_west": (0.05, 0.7, 0.05),
                 "south_west": (0.05, 0.05, 0.8), "south_east": (0.8, 0.7, 0.05),
                 "middle": (0.8, 0.8, 0.8)}


def _region_class(x, y):
    """Which coloured part of the scene world point (x, y) is in."""
    if abs(x) < 1.0 and abs(y) < 1.0:
        return "middle"
    return ("north_" if y > 0 else "south_") + ("east" if x > 0 else "west")


def _region_expected():
    """The class of every pixel of the full 64 x 48 frame (8 px per unit, row 0 at the top) and
    whether it is safely inside its class (1.5 px from any boundary, beyond the filter)."""
    names = list(REGION_COLORS)
    cls = np.empty((REGION_H, REGION_W), np.int32)
    safe = np.ones((REGION_H, REGION_W), bool)
    for row in range(REGION_H):
        for col in range(REGION_W):
            x, y = (col + 0.5 - REGION_W / 2) / 8.0, (REGION_H / 2 - row - 0.5) / 8.0
            c = _region_class(x, y)
            cls[row, col] = names.index(c)
            for dx in (-1.5, 0.0, 1.5):
                for dy in (-1.5, 0.0, 1.5):
                    if _region_class(x + dx / 8.0, y + dy / 8.0) != c:
                        safe[row, col] = False
    return cls, safe


def _region_scene(crop):
    def build():
        scene = reset(REGION_W, REGION_H, transparent=False)
        r = scene.render
        r.use_border = True
        r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = 0.25, 0.75, 0.25, 0.75
        r.use_crop_to_border = crop
        scene.relativistic.integrator, scene.relativistic.samples = 'PATH', 2
        scene.relativistic.max_bounces = 1
        world_color(scene, (0.0, 0.0, 0.0))
        # Four emissive quadrants meeting at the origin and a square over the middle.
        for name, (sx, sy) in (("north_east", (1, 1)), ("north_west", (-1, 1)),
                               ("south_west", (-1, -1)), ("south_east", (1, -1))):
            corners = [(0, 0, 0), (10 * sx, 0, 0), (10 * sx, 10 * sy, 0), (0, 10 * sy, 0)]
            add_mesh_object(name, corners, [(0, 1, 2, 3)],
                            mats=(emission_material(name, REGION_COLORS[name]),))
        add_mesh_object("middle", QUAD, [(0, 1, 2, 3)], location=(0, 0, 0.5),
                        mats=(emission_material("middle", REGION_COLORS["middle"]),))
        top_camera(8.0)
    return build


def _region_check(crop, fmt):
    def check(px, linear, run):
        problems = []
        cls, safe = _region_expected()
        names = list(REGION_COLORS)
        palette = np.array([REGION_COLORS[n] for n in names])
        if not linear:
            palette = srgb(palette)
        if crop:
            inside = px
        else:
            inside = px[REGION_ROWS, REGION_COLS]
        cls, safe = cls[REGION_ROWS, REGION_COLS], safe[REGION_ROWS, REGION_COLS].copy()
        has_alpha = fmt != "JPEG"
        # Every pixel of the region is rendered (JPEG has no alpha: then not black).
        if has_alpha:
            blank = int((inside[..., 3] < 0.5).sum())
        else:
            blank = int((inside[..., :3].max(axis=2) < 0.2).sum())
        if blank:
            problems.append(f"{blank} of {inside.shape[0] * inside.shape[1]} region pixels are "
                            f"empty (mean {np.round(inside.reshape(-1, 4).mean(0), 3).tolist()})")
        # And shows that part of the frame: each pixel safely inside a coloured part has its
        # colour (the middle square is 16 px of the region's 32: a scaled or shifted frame fails).
        safe[:2, :] = safe[-2:, :] = safe[:, :2] = safe[:, -2:] = False
        rgb = inside[..., :3][safe]
        nearest = np.argmin(((rgb[:, None, :] - palette[None]) ** 2).sum(-1), axis=1)
        dist = np.abs(rgb - palette[cls[safe]]).max(axis=1)
        wrong = int(((nearest != cls[safe]) | (dist > 0.12)).sum())
        if wrong > 0.05 * len(rgb):
            problems.append(f"{wrong} of {len(rgb)} region pixels do not show their part of the "
                            f"scene (middle pixel {np.round(inside[12, 16], 3).tolist()})")
        if not crop:
            # Outside the region the image is empty, as Cycles leaves it.
            outside = np.ones(px.shape[:2], bool)
            outside[REGION_ROWS, REGION_COLS] = False
            if has_alpha:
                bad = int((px[..., 3][outside] > 0.02).sum())
            else:
                far = outside.copy()
                far[REGION_ROWS.start - 2:REGION_ROWS.stop + 2,
                    REGION_COLS.start - 2:REGION_COLS.stop + 2] = False
                bad = int((px[..., :3][far].max(axis=1) > 0.1).sum())
            if bad:
                problems.append(f"{bad} pixels outside the region are not empty")
        return problems
    return check


def test_render_regions_in_every_format():
    """A render region (border 0.25..0.75 in x and y) with and without Crop to Render Region,
    saved as PNG, OpenEXR, multilayer OpenEXR, JPEG and TIFF: exit code 0, an image of the
    region's size when cropping and of the frame's otherwise, the region rendered with the
    right part of the scene, and (not cropping) nothing outside it, as Cycles does."""
    cases = []
    for crop in (False, True):
        for fmt in ("PNG", "OPEN_EXR", "OPEN_EXR_MULTILAYER", "JPEG", "TIFF"):
            size = (REGION_W // 2, REGION_H // 2) if crop else (REGION_W, REGION_H)
            cases.append(Case(f"region_{'crop' if crop else 'full'}_{fmt.lower()}",
                              _region_scene(crop), fmt=fmt, size=size,
                              check=_region_check(crop, fmt)))
    run_cases("regions", cases)


# ---------------------------------------------------------------------------------------------
# Resolution percentages: Blender's integer frame size, rendered in this process

def _percentages(width, height):
    """Every percentage at which the engine's float arithmetic (x * (p / 100.0) truncated) gives
    another size than Blender's integer (x * p) // 100, and 50 and 100."""
    odd = [p for p in range(1, 101)
           if any(int(x * (p / 100.0)) != (x * p) // 100 or int(x * p / 100.0) != (x * p) // 100
                  for x in (width, height))]
    return sorted(set(odd) | {50, 100})


def test_resolution_percentages_match_blender():
    """97x31, 100x100 and 1280x720 at 50%, 100% and each percentage where floating-point
    arithmetic truncates to another size than Blender's integer arithmetic: the saved image has
    Blender's size and no empty top row or right column (Film > Transparent off)."""
    start = time.perf_counter()
    d = tmpdir()
    failures, count = [], 0
    for width, height in ((97, 31), (100, 100), (1280, 720)):
        for pct in _percentages(width, height):
            count += 1
            t0 = time.perf_counter()
            scene = reset(width, height, transparent=False)
            scene.render.resolution_percentage = pct
            scene.relativistic.samples = 1
            world_color(scene, (0.2, 0.3, 0.4))
            top_camera()
            witness()
            path = os.path.join(d, f"pct_{width}x{height}_{pct}.png")
            scene.render.filepath = path
            bpy.ops.render.render(write_still=True)
            want = ((width * pct) // 100, (height * pct) // 100)
            problems = []
            if not os.path.exists(path):
                problems.append("no image written")
            else:
                size, px, _ = read_output(path)
                if tuple(size) != want:
                    problems.append(f"image is {size[0]}x{size[1]}")
                else:
                    top = int((px[0, :, 3] == 0).sum())
                    right = int((px[:, -1, 3] == 0).sum())
                    if top or right:
                        problems.append(f"{top} empty pixels in the top row, {right} in the right "
                                        "column (the engine rendered a smaller frame)")
            name = f"{width}x{height} at {pct}% ({want[0]}x{want[1]})"
            verdict = "ok" if not problems else "FAIL: " + "; ".join(problems)
            print(f"hostile percentages: {name} {time.perf_counter() - t0:.1f} s: {verdict}")
            if problems:
                failures.append(f"{name}: {'; '.join(problems)}")
    print(f"hostile percentages: {count - len(failures)}/{count} cases pass in "
          f"{time.perf_counter() - start:.1f} s")
    assert not failures, f"{len(failures)} of {count} percentage cases fail:\n  " + \
        "\n  ".join(failures)


if __name__ == "__main__":
    harness.run(globals())
