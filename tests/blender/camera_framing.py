"""Reference framing for the engine's camera model, computed by Blender itself.

Run headless:

    blender -b --factory-startup --python-exit-code 1 \
        --python tests/blender/camera_framing.py -- OUTDIR

For each camera configuration in CONFIGS the script
  (a) projects world points with bpy_extras.object_utils.world_to_camera_view, which frames the
      image with camera.view_frame(scene=scene) and so accounts for lens shift, sensor fit, pixel
      aspect and the orthographic scale (its steps are repeated in double precision, checked
      against it, and the result converted to raster pixels), and
  (b) renders a few small emissive quads with Cycles (CPU, transparent film, default
      Blackman-Harris 1.5 px pixel filter, fixed seed, no denoising, no adaptive sampling) and
      keeps the alpha channel.

Everything goes into OUTDIR:

    reference.txt       the description below
    <config>.exr        Cycles' render (RGBA, 32-bit float)
    <config>_alpha.txt  its alpha channel as text: a line "width height", then `height` lines of
                        `width` numbers, the TOP row first, left to right

reference.txt is line based. Lines starting with '#' are comments. Every other line is a key and
whitespace-separated values. Numbers are printed with repr(), so doubles round-trip exactly.

    relativistic_camera_reference 1
    config_count N
    then N blocks, each:
      config NAME
      type perspective | orthographic
      matrix_world m00 m01 m02 m03 m10 ... m33    row-major, Blender's camera matrix_world
                                                   (object scale included, as Blender has it)
      focal_length MM
      sensor_width MM
      sensor_height MM
      sensor_fit AUTO | HORIZONTAL | VERTICAL
      shift_x S
      shift_y S
      ortho_scale UNITS
      clip_start D
      clip_end D
      width PIXELS
      height PIXELS
      pixel_aspect_x A
      pixel_aspect_y A
      point WX WY WZ PX PY        zero or more: a world point and its raster position in pixels
                                  from the image's TOP-LEFT corner (x right, y down; pixel
                                  centres at half-integers)
      quad X0 Y0 Z0 X1 Y1 Z1 X2 Y2 Z2 X3 Y3 Z3
                                  zero or more: the world corners of one planar emissive quad,
                                  in order around its edge
      alpha FILE                  the alpha grid, relative to OUTDIR
      exr FILE                    the full Cycles render, relative to OUTDIR
      end

Camera object scale: Cycles takes the camera's model matrix with the scale normalised away
(BKE_camera_multiview_model_matrix calls normalize_m4), and world_to_camera_view also uses
matrix_world.normalized(), so a scaled camera frames exactly like the unscaled one. Two
configurations below (one perspective, one orthographic) have a non-uniform camera scale; their
Cycles images are the evidence, and matrix_world is written with the scale in it so that the
engine has to remove it too.
"""

import io
import math
import os
import sys
import time

import bpy
import numpy as np
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Euler, Matrix, Vector

# Cycles samples per pixel. Edge pixels are the only noisy ones (alpha is exactly 0 or 1
# elsewhere); at 256 progressive multi-jitter samples two seeds differ by at most 0.043 in any
# pixel and 4e-4 on average, and the whole fixture still renders in about 3 s on two cores.
CYCLES_SAMPLES = 256
CYCLES_SEED = 1

# Each configuration: the camera, the render resolution, and the emissive quads. A quad is given
# relative to the camera's framing so that it lands where intended in every configuration:
# (u, v, depth, half_size, spin, tilt): its centre is at normalised frame position (u, v)
# (0..1 from the bottom-left corner of the frame) at view-axis distance `depth`; half_size is a
# fraction of the frame width at that depth; spin rotates it about the view axis and tilt about
# its own horizontal axis (degrees), so that it is not parallel to the image plane. Once built
# the quads are plain world-space geometry; both renderers see only the world corners.
CONFIGS = [
    dict(name="persp_landscape_auto", type="PERSP", width=96, height=64,
         lens=50.0, sensor_width=36.0, sensor_height=24.0, sensor_fit="AUTO",
         shift_x=0.0, shift_y=0.0, clip_start=0.1, clip_end=100.0,
         location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0),
         quads=[(0.5, 0.5, 6.0, 0.12, 10.0, 25.0), (0.2, 0.75, 9.0, 0.08, -20.0, 0.0),
                (0.97, 0.3, 4.0, 0.1, 35.0, -30.0)]),
    dict(name="persp_portrait_auto_shift", type="PERSP", width=64, height=96,
         lens=35.0, sensor_width=36.0, sensor_height=24.0, sensor_fit="AUTO",
         shift_x=0.1, shift_y=-0.05, clip_start=0.1, clip_end=100.0,
         location=(0.5, -0.25, 1.0), rotation=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0),
         quads=[(0.45, 0.55, 5.0, 0.15, 0.0, 40.0), (0.8, 0.15, 7.5, 0.1, 15.0, 0.0),
                (0.1, 0.92, 3.0, 0.12, -25.0, 20.0)]),
    dict(name="persp_square_vertical", type="PERSP", width=80, height=80,
         lens=28.0, sensor_width=36.0, sensor_height=20.0, sensor_fit="VERTICAL",
         shift_x=0.0, shift_y=0.15, clip_start=0.05, clip_end=250.0,
         location=(0.0, 0.0, 0.0), rotation=(math.radians(90.0), 0.0, 0.0), scale=(1.0, 1.0, 1.0),
         quads=[(0.5, 0.5, 10.0, 0.1, 45.0, 0.0), (0.25, 0.3, 4.0, 0.14, 5.0, 35.0),
                (0.7, 0.8, 20.0, 0.07, -10.0, -20.0)]),
    dict(name="persp_landscape_horizontal_tall_sensor", type="PERSP", width=96, height=64,
         lens=17.0, sensor_width=23.5, sensor_height=40.0, sensor_fit="HORIZONTAL",
         shift_x=-0.2, shift_y=0.0, clip_start=0.1, clip_end=100.0,
         location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0),
         quads=[(0.6, 0.4, 3.0, 0.1, 0.0, 0.0), (0.15, 0.6, 5.0, 0.09, 30.0, 45.0),
                (0.85, 0.85, 2.0, 0.08, -40.0, 10.0)]),
    dict(name="persp_portrait_pixel_aspect", type="PERSP", width=64, height=96,
         pixel_aspect_x=2.0, pixel_aspect_y=1.0,
         lens=40.0, sensor_width=30.0, sensor_height=30.0, sensor_fit="AUTO",
         shift_x=0.05, shift_y=0.1, clip_start=0.1, clip_end=100.0,
         location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, math.radians(30.0)), scale=(1.0, 1.0, 1.0),
         quads=[(0.5, 0.5, 6.0, 0.1, 20.0, 30.0), (0.2, 0.2, 8.0, 0.12, 0.0, 0.0),
                (0.8, 0.75, 5.0, 0.09, -30.0, -25.0)]),
    dict(name="ortho_landscape_auto_shift", type="ORTHO", width=96, height=64,
         ortho_scale=7.3, sensor_width=36.0, sensor_height=24.0, sensor_fit="AUTO",
         shift_x=0.12, shift_y=0.08, clip_start=0.1, clip_end=100.0,
         location=(1.0, 2.0, 3.0), rotation=(math.radians(20.0), math.radians(-15.0), 0.0),
         scale=(1.0, 1.0, 1.0),
         quads=[(0.5, 0.5, 5.0, 0.1, 15.0, 40.0), (0.25, 0.7, 12.0, 0.08, 0.0, 0.0),
                (0.85, 0.2, 2.0, 0.12, -35.0, -20.0)]),
    dict(name="ortho_portrait_vertical_pixel_aspect", type="ORTHO", width=64, height=96,
         pixel_aspect_x=1.0, pixel_aspect_y=1.5,
         ortho_scale=4.5, sensor_width=36.0, sensor_height=24.0, sensor_fit="VERTICAL",
         shift_x=-0.07, shift_y=0.11, clip_start=0.5, clip_end=60.0,
         location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0),
         quads=[(0.4, 0.6, 4.0, 0.14, 25.0, 0.0), (0.75, 0.25, 9.0, 0.1, 0.0, 50.0),
                (0.15, 0.1, 3.0, 0.13, 10.0, -35.0)]),
    dict(name="persp_rotated_scaled", type="PERSP", width=80, height=80,
         lens=42.0, sensor_width=32.0, sensor_height=18.0, sensor_fit="AUTO",
         shift_x=0.07, shift_y=-0.11, clip_start=0.1, clip_end=100.0,
         location=(3.2, -7.5, 2.1),
         rotation=(math.radians(63.0), math.radians(11.0), math.radians(34.0)),
         scale=(2.0, 0.5, 1.5),
         quads=[(0.5, 0.5, 8.0, 0.1, 30.0, 20.0), (0.2, 0.8, 6.0, 0.09, -10.0, 0.0),
                (0.7, 0.15, 11.0, 0.11, 0.0, -40.0)]),
    dict(name="ortho_rotated_scaled", type="ORTHO", width=96, height=64,
         ortho_scale=5.0, sensor_width=36.0, sensor_height=24.0, sensor_fit="HORIZONTAL",
         shift_x=-0.05, shift_y=0.04, clip_start=0.1, clip_end=100.0,
         location=(-4.0, 6.0, 1.5),
         rotation=(math.radians(80.0), math.radians(-5.0), math.radians(200.0)),
         scale=(0.6, 1.7, 2.5),
         quads=[(0.5, 0.5, 7.0, 0.1, -15.0, 30.0), (0.8, 0.7, 3.0, 0.08, 40.0, 0.0),
                (0.2, 0.3, 10.0, 0.12, 0.0, -45.0)]),
]

# Extra points per configuration, as (u, v, depth) in normalised frame coordinates: the frame's
# corners and edges at several depths, and points outside the frame, so that the projection
# check covers the whole raster and beyond.
EXTRA_POINTS = [(0.0, 0.0, 2.0), (1.0, 1.0, 3.0), (0.0, 1.0, 7.5), (1.0, 0.0, 15.0),
                (0.5, 0.5, 1.0), (-0.3, 0.4, 5.0), (1.2, -0.15, 9.0), (0.33, 0.77, 40.0)]


def fail(message):
    """Stops with a non-zero exit code (through --python-exit-code) and a clear message."""
    raise RuntimeError("camera_framing: " + message)


def clear_scene(scene):
    """Removes every object but the camera, and the meshes left without users."""
    for obj in list(bpy.data.objects):
        if obj.type != "CAMERA":
            bpy.data.objects.remove(obj, do_unlink=True)
    for mesh in list(bpy.data.meshes):
        if mesh.users == 0:
            bpy.data.meshes.remove(mesh)


def set_up_render(scene):
    """Cycles on the CPU with a transparent film, black world and deterministic sampling."""
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = CYCLES_SAMPLES
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.seed = CYCLES_SEED
    cycles.use_animated_seed = False
    cycles.sampling_pattern = "PROGRESSIVE_MULTI_JITTER"
    # Left at Cycles' defaults on purpose, and checked: the C test uses the same filter.
    if cycles.pixel_filter_type != "BLACKMAN_HARRIS" or abs(cycles.filter_width - 1.5) > 1e-6:
        fail("Cycles' default pixel filter is no longer Blackman-Harris 1.5 px")
    # The quads are seen directly; bounces would only cost time.
    cycles.max_bounces = 0
    scene.render.film_transparent = True
    scene.render.use_motion_blur = False
    scene.render.use_border = False
    scene.render.resolution_percentage = 100
    scene.render.threads_mode = "FIXED"
    scene.render.threads = 2
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    world.use_nodes = True
    background = world.node_tree.nodes.get("Background")
    background.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    background.inputs["Strength"].default_value = 0.0
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_mode = "RGBA"
    settings.color_depth = "32"
    settings.exr_codec = "ZIP"
    scene.render.use_file_extension = False


def emission_material():
    """A white Emission shader of strength 1 feeding the material output."""
    mat = bpy.data.materials.new("quad_emission")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    emission.inputs["Strength"].default_value = 1.0
    output = nodes.new("ShaderNodeOutputMaterial")
    mat.node_tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    return mat


def configure_camera(scene, cam_obj, cfg):
    """Applies one configuration to the scene's camera and render settings."""
    cam = cam_obj.data
    cam.type = cfg["type"]
    cam.lens_unit = "MILLIMETERS"
    cam.lens = cfg.get("lens", 50.0)
    cam.sensor_width = cfg["sensor_width"]
    cam.sensor_height = cfg["sensor_height"]
    cam.sensor_fit = cfg["sensor_fit"]
    cam.shift_x = cfg["shift_x"]
    cam.shift_y = cfg["shift_y"]
    cam.ortho_scale = cfg.get("ortho_scale", 6.0)
    cam.clip_start = cfg["clip_start"]
    cam.clip_end = cfg["clip_end"]
    cam.dof.use_dof = False
    cam_obj.rotation_mode = "XYZ"
    cam_obj.location = cfg["location"]
    cam_obj.rotation_euler = Euler(cfg["rotation"], "XYZ")
    cam_obj.scale = cfg["scale"]
    scene.camera = cam_obj
    scene.render.resolution_x = cfg["width"]
    scene.render.resolution_y = cfg["height"]
    scene.render.pixel_aspect_x = cfg.get("pixel_aspect_x", 1.0)
    scene.render.pixel_aspect_y = cfg.get("pixel_aspect_y", 1.0)
    bpy.context.view_layer.update()


def local_frame(scene, cam_obj, depth):
    """(min_x, max_x, min_y, max_y) of the image frame at view-axis distance `depth`, in the
    camera's local coordinates (scale removed), from camera.view_frame(scene=scene)."""
    frame = [Vector(p) for p in cam_obj.data.view_frame(scene=scene)]
    # view_frame order: top-right, bottom-right, bottom-left, top-left. A perspective frame is
    # scaled from its own depth to the requested one; an orthographic one does not change.
    s = depth / -frame[0].z if cam_obj.data.type == "PERSP" else 1.0
    return frame[2].x * s, frame[0].x * s, frame[2].y * s, frame[0].y * s


def frame_point(scene, cam_obj, u, v, depth):
    """The world point at normalised frame position (u, v) and view-axis distance `depth`.

    The camera's scale is normalised away, as Cycles and world_to_camera_view do."""
    min_x, max_x, min_y, max_y = local_frame(scene, cam_obj, depth)
    local = Vector((min_x + u * (max_x - min_x), min_y + v * (max_y - min_y), -depth))
    return cam_obj.matrix_world.normalized() @ local


def build_quads(scene, cam_obj, cfg, material):
    """Creates the configuration's quads as one mesh object; returns their world corners."""
    rotation = cam_obj.matrix_world.normalized().to_3x3()
    quads = []
    for (u, v, depth, half_size, spin, tilt) in cfg["quads"]:
        centre = frame_point(scene, cam_obj, u, v, depth)
        min_x, max_x, _, _ = local_frame(scene, cam_obj, depth)
        h = half_size * (max_x - min_x)
        turn = Matrix.Rotation(math.radians(spin), 3, "Z") @ Matrix.Rotation(
            math.radians(tilt), 3, "X")
        a = rotation @ (turn @ Vector((h, 0.0, 0.0)))
        b = rotation @ (turn @ Vector((0.0, h, 0.0)))
        quads.append([centre - a - b, centre + a - b, centre + a + b, centre - a + b])
    mesh = bpy.data.meshes.new("quads")
    verts = [tuple(p) for q in quads for p in q]
    faces = [tuple(range(4 * i, 4 * i + 4)) for i in range(len(quads))]
    mesh.from_pydata(verts, [], faces)
    mesh.materials.append(material)
    obj = bpy.data.objects.new("quads", mesh)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.update()
    if any(abs(obj.matrix_world[i][j] - (1.0 if i == j else 0.0)) > 0.0
           for i in range(4) for j in range(4)):
        fail("the quad object must have an identity matrix_world")
    # Report the corners as Blender stores them (single precision), so both renderers see
    # bit-identical geometry.
    return [[tuple(mesh.vertices[4 * i + k].co) for k in range(4)] for i in range(len(quads))]


def project(scene, cam_obj, world, width, height):
    """Blender's projection of a world point to raster pixels from the top-left corner.

    world_to_camera_view frames the image with camera.view_frame(scene=scene), so it honours
    lens shift, sensor fit (including AUTO resolved with the pixel aspect) and the orthographic
    scale; but mathutils works in single precision, which leaves errors of up to ~5e-7 rad in
    these configurations. The same steps are therefore repeated in double precision on the same
    inputs (the stored matrix_world and view_frame), and the two must agree to float accuracy
    before the double-precision result is written."""
    ndc = world_to_camera_view(scene, cam_obj, Vector(world))
    cam = cam_obj.data
    if not ndc.z > cam.clip_start:
        fail("point %r is not in front of the camera" % (tuple(world),))
    m = np.array(cam_obj.matrix_world, dtype=np.float64)
    # Matrix.normalized() scales each basis axis (a column) to unit length.
    m[:3, :3] /= np.linalg.norm(m[:3, :3], axis=0)
    local = np.linalg.solve(m, np.array(tuple(world) + (1.0,), dtype=np.float64))[:3]
    z = -local[2]
    frame = np.array([tuple(v) for v in cam.view_frame(scene=scene)], dtype=np.float64)
    if cam.type != "ORTHO":
        frame = frame * (z / -frame[:, 2:3])
    # view_frame order: top-right, bottom-right, bottom-left, top-left.
    u = (local[0] - frame[2, 0]) / (frame[1, 0] - frame[2, 0])
    v = (local[1] - frame[1, 1]) / (frame[0, 1] - frame[1, 1])
    px, py = u * width, (1.0 - v) * height
    if abs(px - ndc.x * width) > 1e-3 or abs(py - (1.0 - ndc.y) * height) > 1e-3:
        fail("double-precision projection of %r disagrees with world_to_camera_view: "
             "(%r, %r) against (%r, %r)" % (tuple(world), px, py, ndc.x * width,
                                            (1.0 - ndc.y) * height))
    return float(px), float(py)


def render_alpha(scene, outdir, name):
    """Renders with Cycles, writes the EXR, and returns the alpha channel, top row first."""
    exr = name + ".exr"
    path = os.path.join(outdir, exr)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = image.size
        if (w, h) != (scene.render.resolution_x, scene.render.resolution_y):
            fail("%s: rendered %dx%d" % (name, w, h))
        pixels = np.empty(w * h * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    # Blender's image buffers start at the bottom row.
    alpha = pixels.reshape(h, w, 4)[::-1, :, 3].copy()
    return exr, alpha


def write_alpha(outdir, name, alpha):
    """Writes an alpha grid as text; '%.9g' round-trips single precision."""
    filename = name + "_alpha.txt"
    h, w = alpha.shape
    with open(os.path.join(outdir, filename), "w") as f:
        f.write("%d %d\n" % (w, h))
        for row in alpha:
            f.write(" ".join("%.9g" % a for a in row) + "\n")
    return filename


def numbers(values):
    return " ".join(repr(float(x)) for x in values)


def write_config(f, scene, cam_obj, cfg, points, quads, alpha_file, exr_file):
    cam = cam_obj.data
    m = cam_obj.matrix_world
    f.write("config %s\n" % cfg["name"])
    f.write("type %s\n" % ("orthographic" if cam.type == "ORTHO" else "perspective"))
    f.write("matrix_world %s\n" % numbers(m[i][j] for i in range(4) for j in range(4)))
    for key, value in (("focal_length", cam.lens), ("sensor_width", cam.sensor_width),
                       ("sensor_height", cam.sensor_height)):
        f.write("%s %s\n" % (key, numbers([value])))
    f.write("sensor_fit %s\n" % cam.sensor_fit)
    for key, value in (("shift_x", cam.shift_x), ("shift_y", cam.shift_y),
                       ("ortho_scale", cam.ortho_scale), ("clip_start", cam.clip_start),
                       ("clip_end", cam.clip_end)):
        f.write("%s %s\n" % (key, numbers([value])))
    f.write("width %d\n" % scene.render.resolution_x)
    f.write("height %d\n" % scene.render.resolution_y)
    f.write("pixel_aspect_x %s\n" % numbers([scene.render.pixel_aspect_x]))
    f.write("pixel_aspect_y %s\n" % numbers([scene.render.pixel_aspect_y]))
    for world, raster in points:
        f.write("point %s\n" % numbers(list(world) + list(raster)))
    for quad in quads:
        f.write("quad %s\n" % numbers(c for corner in quad for c in corner))
    f.write("alpha %s\n" % alpha_file)
    f.write("exr %s\n" % exr_file)
    f.write("end\n")


def parse_outdir(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    if len(args) != 1:
        fail("usage: blender -b --factory-startup --python camera_framing.py -- OUTDIR")
    return os.path.abspath(args[0])


def main():
    start = time.monotonic()
    outdir = parse_outdir(sys.argv)
    os.makedirs(outdir, exist_ok=True)
    scene = bpy.context.scene
    cam_obj = scene.camera
    if cam_obj is None:
        fail("the factory start-up scene has no camera")
    clear_scene(scene)
    set_up_render(scene)
    material = emission_material()
    # A failed run must not leave an older reference behind for the C tests to read.
    reference = os.path.join(outdir, "reference.txt")
    if os.path.exists(reference):
        os.remove(reference)
    blocks = []
    for cfg in CONFIGS:
        configure_camera(scene, cam_obj, cfg)
        quads = build_quads(scene, cam_obj, cfg, material)
        w, h = cfg["width"], cfg["height"]
        world_points = [c for q in quads for c in q]
        world_points += [tuple(sum(c[k] for c in q) / 4.0 for k in range(3)) for q in quads]
        world_points += [tuple(frame_point(scene, cam_obj, u, v, d))
                         for (u, v, d) in EXTRA_POINTS]
        points = [(p, project(scene, cam_obj, p, w, h)) for p in world_points]
        t0 = time.monotonic()
        exr_file, alpha = render_alpha(scene, outdir, cfg["name"])
        alpha_file = write_alpha(outdir, cfg["name"], alpha)
        print("camera_framing: %s rendered in %.2f s (alpha sum %.3f)"
              % (cfg["name"], time.monotonic() - t0, float(alpha.sum())))
        if not alpha.max() > 0.99:
            fail("%s: no quad is visible in the Cycles render" % cfg["name"])
        block = io.StringIO()
        write_config(block, scene, cam_obj, cfg, points, quads, alpha_file, exr_file)
        blocks.append(block.getvalue())
        clear_scene(scene)
    # The reference is written last and renamed into place, so that it exists only after every
    # configuration succeeded.
    tmp = reference + ".tmp"
    with open(tmp, "w") as f:
        f.write("# Camera framing reference from Blender %s; format: tests/blender/"
                "camera_framing.py\n" % bpy.app.version_string)
        f.write("relativistic_camera_reference 1\n")
        f.write("config_count %d\n" % len(blocks))
        for block in blocks:
            f.write(block)
    os.replace(tmp, reference)
    print("camera_framing: %d configurations in %.1f s" % (len(blocks), time.monotonic() - start))


if __name__ == "__main__":
    main()
