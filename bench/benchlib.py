"""Shared helpers of the Blender-side benchmarks."""
import sys
import time


def best_of(n, fn):
    """The shortest of n timed calls of fn, and the last call's value."""
    best, value = float("inf"), None
    for _ in range(n):
        t = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t)
    return best, value


def script_args():
    """The arguments after Blender's `--`."""
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def emit(lines, out):
    """Prints a Markdown section and writes it to `out` when given."""
    text = "\n".join(lines)
    print(text)
    if out:
        with open(out, "w") as f:
            f.write(text + "\n")


def empty_scene(width, height, samples, max_bounces, sky=(0.5, 0.6, 0.8)):
    """The current scene emptied and set up for the engine: path tracing at width x height,
    `samples` samples, `max_bounces` bounces, a World of one colour."""
    import bpy
    scene = bpy.context.scene
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    scene.render.engine = 'RELATIVISTIC'
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', samples, max_bounces
    world = bpy.data.worlds.new("Sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (*sky, 1.0)
    scene.world = world
    return scene


def add_object(scene, name, data, location=(0, 0, 0), rotation=(0, 0, 0)):
    """An object of `data` (a light's, a camera's) linked into the scene."""
    import bpy
    obj = bpy.data.objects.new(name, data)
    obj.location, obj.rotation_euler = location, rotation
    scene.collection.objects.link(obj)
    return obj


def scene_triangles(scene):
    """The triangles of the scene's evaluated meshes (instances not counted)."""
    import bpy
    dg = bpy.context.evaluated_depsgraph_get()
    count = 0
    for obj in scene.objects:
        if obj.type == 'MESH':
            mesh = obj.evaluated_get(dg).data
            mesh.calc_loop_triangles()
            count += len(mesh.loop_triangles)
    return count
