"""Builds the demonstration scenes of the method's original paper as .blend files.

Run through the launcher:
    relativistic-blender -b --factory-startup --python scenes/build_scenes.py -- OUTDIR

Every scene uses the Relativistic engine, light_speed = 10 scene units per second and 24 frames
per second, and has an animation range in which the moving object crosses the view; render one
with `relativistic-blender -b OUTDIR/NAME.blend -a`.
"""
import math
import os
import sys

import bpy
import bmesh

LIGHT_SPEED = 10.0
FPS = 24


def reset():
    # Emptying the data by hand keeps the add-on registered (reading factory settings would
    # unload it).
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.cameras,
                       bpy.data.lights, bpy.data.worlds):
        for block in list(collection):
            collection.remove(block)
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    scene.render.fps = FPS
    scene.render.resolution_x, scene.render.resolution_y = 480, 270
    scene.render.resolution_percentage = 100
    # Every setting a scene builder may change starts from its default.
    for key in ("integrator", "max_bounces", "doppler", "searchlight", "doppler_strength",
                "reference_time", "wavelengths"):
        scene.relativistic.property_unset(key)
    # The scenes were designed with the first-hit colour and no Doppler shift unless they say
    # otherwise (the add-on's defaults are path tracing with spectral Doppler).
    scene.relativistic.integrator = 'ALBEDO'
    scene.relativistic.doppler = 'OFF'
    scene.relativistic.searchlight = False
    scene.relativistic.light_speed = LIGHT_SPEED
    scene.relativistic.samples = 16
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.02, 0.02, 0.03, 1)
    scene.world = world
    return scene


def material(name, color, metallic=0.0, roughness=0.5, transmission=0.0):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Metallic"].default_value = metallic
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Transmission"].default_value = transmission
    mat.diffuse_color = (*color, 1.0)
    return mat


def checkered_cube(name, size=2.0, cells=8, location=(0, 0, 0)):
    """A cube whose faces are divided into cells x cells squares alternating two materials
    (per-face materials render identically in every engine)."""
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=size)
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cells - 1, use_grid_fill=True)
    h = size / 2.0
    for f in bm.faces:
        c = f.calc_center_median()
        n = f.normal
        # Cell coordinates on the two axes spanning the face.
        axes = [i for i in range(3) if abs(n[i]) < 0.5]
        ij = [int(math.floor((c[a] + h) / size * cells)) for a in axes]
        f.material_index = (ij[0] + ij[1]) % 2
    bm.to_mesh(mesh)
    bm.free()
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    mesh.materials.append(material("Checker Light", (0.8, 0.8, 0.8)))
    mesh.materials.append(material("Checker Blue", (0.1, 0.25, 0.7)))
    bpy.context.scene.collection.objects.link(obj)
    return obj


def plane(name, size, location, rotation, mat):
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=1, y_segments=1, size=size / 2.0)
    bm.to_mesh(mesh)
    bm.free()
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    obj.rotation_euler = rotation
    mesh.materials.append(mat)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def sphere(name, radius, location, mat):
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=64, v_segments=32, radius=radius)
    for f in bm.faces:
        f.smooth = True
    bm.to_mesh(mesh)
    bm.free()
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    mesh.materials.append(mat)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def camera(location, target, lens=35.0):
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.lens = lens
    cam_data.clip_end = 1000.0
    cam = bpy.data.objects.new("Camera", cam_data)
    cam.location = location
    direction = [t - l for t, l in zip(target, location)]
    import mathutils
    cam.rotation_euler = mathutils.Vector(direction).to_track_quat('-Z', 'Y').to_euler()
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    return cam


def floor():
    plane("Floor", 60.0, (0, 0, -1.0), (0, 0, 0), material("Floor", (0.25, 0.25, 0.25)))


def save(scene, outdir, name, frames):
    scene.frame_start, scene.frame_end = frames
    scene.frame_current = (frames[0] + frames[1]) // 2
    scene.render.filepath = "//" + name + "/frame_"
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(outdir, name + ".blend"))
    print(f"wrote {name}.blend (frames {frames[0]}-{frames[1]})")


def cube_scene(outdir, name, velocity, frames=(1, 48)):
    """The checkered cube seen from 12 units. The light delay is 1.2 s, so the reference time
    puts the cube's apparent crossing in the middle of the animation."""
    scene = reset()
    cube = checkered_cube("Cube")
    if any(velocity):
        cube["velocity"] = velocity
    floor()
    camera((7.0, -9.5, 3.0), (0, 0, 0))
    mid = 0.5 * (frames[0] + frames[1]) / FPS
    scene.relativistic.reference_time = mid - 1.2
    save(scene, outdir, name, frames)


def cornell_scene(outdir, name):
    """A Cornell box, with a mirror ball moving toward the camera and a glass ball moving away."""
    scene = reset()
    white = material("White", (0.73, 0.73, 0.73))
    red = material("Red", (0.63, 0.065, 0.05))
    green = material("Green", (0.14, 0.45, 0.091))
    plane("Floor", 10, (0, 0, 0), (0, 0, 0), white)
    plane("Ceiling", 10, (0, 0, 10), (math.pi, 0, 0), white)
    plane("Back", 10, (0, 5, 5), (math.pi / 2, 0, 0), white)
    plane("Left", 10, (-5, 0, 5), (0, math.pi / 2, 0), red)
    plane("Right", 10, (5, 0, 5), (0, -math.pi / 2, 0), green)
    light = material("Light", (1.0, 1.0, 1.0))
    light.node_tree.nodes["Principled BSDF"].inputs["Emission"].default_value = (1, 1, 1, 1)
    light.node_tree.nodes["Principled BSDF"].inputs["Emission Strength"].default_value = 15.0
    plane("Light", 3, (0, 0, 9.99), (math.pi, 0, 0), light)
    mirror = sphere("Mirror Ball", 1.6, (-2.0, 1.5, 1.6),
                    material("Mirror", (0.95, 0.95, 0.95), metallic=1.0, roughness=0.0))
    glass = sphere("Glass Ball", 1.6, (2.0, -1.0, 1.6),
                   material("Glass", (1.0, 1.0, 1.0), roughness=0.0, transmission=1.0))
    mirror["velocity"] = (0.0, -0.5, 0.0)
    glass["velocity"] = (0.0, 0.5, 0.0)
    camera((0, -21.0, 5.0), (0, 0, 5.0), lens=35.0)
    scene.relativistic.reference_time = 1.0 - 2.0
    # Global illumination: reflections and shadows show the balls where they were.
    scene.relativistic.integrator = 'PATH'
    scene.relativistic.samples = 64
    scene.relativistic.max_bounces = 8
    save(scene, outdir, name, (1, 48))


def ship_scene(outdir, name, speed, doppler='SPECTRAL', searchlight=True):
    """A long ship-like hull moving right, for the Doppler shift along its length (the seed's
    figures 5 and 6): spectral Doppler with the searchlight effect, or the seed's hue shift."""
    scene = reset()
    mesh = bpy.data.meshes.new("Ship")
    bm = bmesh.new()
    bmesh.ops.create_cone(bm, cap_ends=True, segments=24, radius1=1.0, radius2=0.2, depth=16.0)
    bm.to_mesh(mesh)
    bm.free()
    ship = bpy.data.objects.new("Ship", mesh)
    ship.rotation_euler = (0, math.pi / 2, 0)
    mesh.materials.append(material("Hull", (0.7, 0.7, 0.72)))
    scene.collection.objects.link(ship)
    ship["velocity"] = (speed, 0.0, 0.0)
    camera((0, -22.0, 2.0), (0, 0, 0), lens=30.0)
    scene.relativistic.reference_time = 1.0 - 2.2
    scene.relativistic.doppler = doppler
    scene.relativistic.searchlight = searchlight
    save(scene, outdir, name, (1, 48))


def path_traced_doppler(scene, samples=32, bounces=2):
    """Path tracing with spectral Doppler and the searchlight effect (the add-on's defaults)."""
    r = scene.relativistic
    r.integrator, r.samples, r.max_bounces = 'PATH', samples, bounces
    r.doppler, r.searchlight = 'SPECTRAL', True


def hull(name, length=16.0, radius=1.0):
    """A long ship-like hull along +X (a cone tapering to its nose)."""
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_cone(bm, cap_ends=True, segments=24, radius1=radius, radius2=0.2 * radius,
                          depth=length)
    bm.to_mesh(mesh)
    bm.free()
    ship = bpy.data.objects.new(name, mesh)
    ship.rotation_euler = (0, math.pi / 2, 0)
    mesh.materials.append(material("Hull", (0.7, 0.7, 0.72)))
    bpy.context.scene.collection.objects.link(ship)
    return ship


def accelerating_ship_scene(outdir, name, top=0.9, start=-2.0, end=0.0):
    """A ship at rest that fires its engines at lab time `start` (seconds) and accelerates at
    a constant proper acceleration until it reaches `top` (fraction of c) at `end`, then coasts:
    its path is the hyperbola x = (c^2 / a) (sqrt(1 + (a tau / c)^2) - 1), given by a driver
    (every object Blender's animation moves follows its world-line). The camera sees it from the
    side; a mirror ahead of it, turned towards the camera, shows it as seen from in front, older
    by the light's detour and Doppler-shifted blue as it comes on."""
    scene = reset()
    c = LIGHT_SPEED
    rapidity_time = top / math.sqrt(1.0 - top * top)  # a (end - start) / c = gamma beta
    a = rapidity_time * c / (end - start)
    ship = hull("Ship")
    ship.location = (-8.0, 0.0, 0.0)
    drv = ship.driver_add("location", 0).driver
    drv.type = 'SCRIPTED'
    # (A simple expression: Blender evaluates it without Python, in every Blender.)
    q = f"min(max(({a / c:.9g}) * (frame / {FPS} - ({start})), 0), {rapidity_time:.9g})"
    coast = f"{top * c:.9g} * max(frame / {FPS} - ({end}), 0)"
    drv.expression = f"-8 + {c * c / a:.9g} * (sqrt(1 + {q} * {q}) - 1) + {coast}"
    mirror = plane("Mirror", 1.0, (14.0, 5.0, 2.0), (math.pi / 2, 0, math.radians(-45.0)),
                   material("Mirror", (0.95, 0.95, 0.95), metallic=1.0, roughness=0.0))
    mirror.scale = (12.0, 6.0, 1.0)
    plane("Floor", 40.0, (4, 0, -1.0), (0, 0, 0), material("Floor", (0.25, 0.25, 0.25)))
    lamp = bpy.data.lights.new("Sun", 'SUN')
    lamp.energy = 3.0
    sun = bpy.data.objects.new("Sun", lamp)
    sun.rotation_euler = (0.6, 0.2, 0.3)
    scene.collection.objects.link(sun)
    camera((6.0, -20.0, 8.0), (9.0, 2.0, 0.0), lens=22.0)
    path_traced_doppler(scene)
    save(scene, outdir, name, (1, 72))


def wheel_scene(outdir, name, rim=0.7):
    """A wheel of 24 spokes turning with its rim at `rim` times c (a driver turns it), seen at
    a slant with spectral Doppler and the searchlight effect: each point of it is shaded with
    its own velocity, bluer and brighter where the rim comes towards the camera, redder and
    dimmer where it recedes, and only time-dilated across the middle."""
    scene = reset()
    radius, spokes = 3.0, 24
    # A fan of 4 triangles per spoke and gap, alternating light and dark sectors.
    n = 8 * spokes
    verts = [(0.0, 0.0, 0.0)] + [(radius * math.cos(2 * math.pi * i / n),
                                  radius * math.sin(2 * math.pi * i / n), 0.0) for i in range(n)]
    mesh = bpy.data.meshes.new("Wheel")
    mesh.from_pydata(verts, [], [(0, i + 1, (i + 1) % n + 1) for i in range(n)])
    mesh.polygons.foreach_set("material_index", [(i // 4) % 2 for i in range(n)])
    wheel = bpy.data.objects.new("Wheel", mesh)
    mesh.materials.append(material("Rim Light", (0.85, 0.85, 0.85)))
    mesh.materials.append(material("Rim Dark", (0.15, 0.15, 0.18)))
    scene.collection.objects.link(wheel)
    wheel.location = (0.0, 0.0, 0.2)
    omega = rim * LIGHT_SPEED / radius  # radians per second
    drv = wheel.driver_add("rotation_euler", 2).driver
    drv.type = 'SCRIPTED'
    drv.expression = f"frame * {omega / FPS:.9g}"
    # (A small floor: the light the camera can get from it left within the last second or two,
    # which is the part of the wheel's world-line sampled.)
    plane("Floor", 14.0, (0, 0, 0), (0, 0, 0), material("Floor", (0.25, 0.25, 0.25)))
    lamp = bpy.data.lights.new("Lamp", 'AREA')
    # (Dim: the approaching side comes out some 20 times brighter than the wheel at rest.)
    lamp.energy = 300.0
    lamp.size = 4.0
    light = bpy.data.objects.new("Lamp", lamp)
    light.location = (0.0, 0.0, 9.0)
    scene.collection.objects.link(light)
    camera((0.0, -9.0, 6.0), (0.0, 0.0, 0.0), lens=35.0)
    scene.view_settings.view_transform = 'Filmic'
    path_traced_doppler(scene)
    save(scene, outdir, name, (1, 24))


def star_material(kelvin):
    """An emitter whose colour is a blackbody: its spectrum shifts as a whole with Doppler."""
    mat = bpy.data.materials.new(f"Star {kelvin:.0f} K")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out, em, bb = (nodes.new("ShaderNodeOutputMaterial"), nodes.new("ShaderNodeEmission"),
                   nodes.new("ShaderNodeBlackbody"))
    bb.inputs["Temperature"].default_value = kelvin
    em.inputs["Strength"].default_value = 1.0
    mat.node_tree.links.new(bb.outputs[0], em.inputs["Color"])
    mat.node_tree.links.new(em.outputs[0], out.inputs["Surface"])
    return mat


def panorama_scene(outdir, name, speed):
    """What an observer moving at `speed` along +X sees all around: an equirectangular camera
    (looking along +X at the image's centre, behind at its edges) crossing a shell of stars
    (blackbodies of 4000-9000 K) with a few checkered cubes beside its path. At 0.9c the whole
    sky crowds forward, blue ahead and red behind, brighter ahead (the searchlight effect)."""
    import random
    scene = reset()
    scene.render.resolution_x, scene.render.resolution_y = 960, 480
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
    rng = random.Random(7)
    mats = [star_material(k) for k in (4000.0, 5800.0, 9000.0)]
    for i in range(240):
        # Directions uniform on the sphere, distances 30-60 units.
        z = rng.uniform(-1.0, 1.0)
        phi = rng.uniform(0.0, 2.0 * math.pi)
        r = rng.uniform(30.0, 60.0)
        rho = math.sqrt(1.0 - z * z)
        mesh = bpy.data.meshes.new(f"Star {i}")
        bm = bmesh.new()
        bmesh.ops.create_icosphere(bm, subdivisions=1, radius=0.35)
        bm.to_mesh(mesh)
        bm.free()
        mesh.materials.append(mats[i % 3])
        star = bpy.data.objects.new(f"Star {i}", mesh)
        star.location = (r * rho * math.cos(phi), r * rho * math.sin(phi), r * z)
        scene.collection.objects.link(star)
    for i, (x, y) in enumerate(((6.0, 5.0), (18.0, -5.0), (30.0, 5.0))):
        checkered_cube(f"Marker {i}", size=2.0, cells=4, location=(x, y, 0.0))
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    sun.data.energy = 3.0
    sun.rotation_euler = (0.7, 0.2, 0.4)
    scene.collection.objects.link(sun)
    cam = camera((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    cam.rotation_euler = (math.pi / 2, 0.0, -math.pi / 2)
    cam.data.type = 'PANO'
    pano = cam.data if hasattr(cam.data, "panorama_type") else cam.data.cycles
    pano.panorama_type = 'EQUIRECTANGULAR'
    cam["velocity"] = (speed, 0.0, 0.0)
    scene.relativistic.integrator = 'PATH'
    scene.relativistic.max_bounces = 2
    scene.relativistic.doppler = 'SPECTRAL'
    scene.relativistic.searchlight = True
    # The camera is at the origin at t = 2 s (frame 48 of 96): it crosses the field.
    scene.relativistic.reference_time = 2.0
    save(scene, outdir, name, (1, 96))


def glass_material(name, ior):
    """A clear dielectric: the Glass BSDF of this index, smooth."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out, bsdf = nodes.new("ShaderNodeOutputMaterial"), nodes.new("ShaderNodeBsdfGlass")
    bsdf.inputs["IOR"].default_value = ior
    bsdf.inputs["Roughness"].default_value = 0.0
    mat.node_tree.links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


def dielectric_delays_scene(outdir, name, speed=0.5):
    """Three glowing balls falling side by side at `speed`, behind nothing, a block of glass
    (index 1.5) and a block of diamond (2.42), each 2 units thick: light crosses them at c/n,
    so the balls behind them are seen where they were longer ago — higher, by speed (n - 1) d:
    0.5 and 1.42 units at 0.5c."""
    scene = reset()
    glow = bpy.data.materials.new("Glow")
    glow.use_nodes = True
    nodes = glow.node_tree.nodes
    for n in list(nodes):
        nodes.remove(n)
    out, em = nodes.new("ShaderNodeOutputMaterial"), nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (1.0, 0.55, 0.2, 1.0)
    em.inputs["Strength"].default_value = 1.0
    glow.node_tree.links.new(em.outputs[0], out.inputs["Surface"])
    for i, (label, ior) in enumerate((("Vacuum", None), ("Glass", 1.5), ("Diamond", 2.42))):
        x = 3.2 * (i - 1)
        if ior is not None:
            mesh = bpy.data.meshes.new(label)
            bm = bmesh.new()
            bmesh.ops.create_cube(bm, size=1.0)
            bm.to_mesh(mesh)
            bm.free()
            block = bpy.data.objects.new(label, mesh)
            block.location, block.scale = (x, 0.0, -4.0), (2.8, 9.0, 2.0)
            mesh.materials.append(glass_material(label, ior))
            scene.collection.objects.link(block)
        ball = sphere(f"Ball {label}", 0.6, (x, 0.0, -9.0), glow)
        ball["velocity"] = (0.0, -speed, 0.0)
    cam = camera((0.0, 0.0, 0.0), (0.0, 0.0, -1.0))
    cam.data.type = 'ORTHO'
    cam.data.ortho_scale = 11.0
    scene.relativistic.integrator = 'PATH'
    scene.relativistic.max_bounces = 8
    scene.relativistic.samples = 64
    # The balls pass y = 0 at frame 24 (t = 1 s) as the camera sees them without glass.
    scene.relativistic.reference_time = 1.0 - 0.9
    save(scene, outdir, name, (1, 48))


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    outdir = os.path.abspath(argv[0] if argv else "scenes_out")
    os.makedirs(outdir, exist_ok=True)
    cube_scene(outdir, "cube_rest", (0.0, 0.0, 0.0))
    # Toward and away along the line of sight from the camera at (7, -9.5, 3).
    los = [7.0, -9.5, 3.0]
    norm = math.sqrt(sum(c * c for c in los))
    toward = tuple(0.8 * c / norm for c in los)
    cube_scene(outdir, "cube_toward_0.8c", toward)
    cube_scene(outdir, "cube_away_0.8c", tuple(-c for c in toward))
    # Moving right as the camera sees it: along the camera's x axis.
    right = (9.5 / math.hypot(7.0, 9.5), 7.0 / math.hypot(7.0, 9.5), 0.0)
    for speed in (0.2, 0.4, 0.6, 0.8, 0.9):
        cube_scene(outdir, f"cube_right_{speed:.1f}c", tuple(speed * c for c in right))
    cornell_scene(outdir, "cornell_balls")
    ship_scene(outdir, "ship_rest", 0.0)
    ship_scene(outdir, "ship_0.4c", 0.4)
    ship_scene(outdir, "ship_0.4c_hue", 0.4, doppler='RGB_HUE', searchlight=False)
    ship_scene(outdir, "ship_0.8c", 0.8)
    panorama_scene(outdir, "panorama_rest", 0.0)
    panorama_scene(outdir, "panorama_0.9c", 0.9)
    dielectric_delays_scene(outdir, "dielectric_delays")
    accelerating_ship_scene(outdir, "ship_accelerating_0.9c")
    wheel_scene(outdir, "wheel_0.7c")


if __name__ == "__main__":
    main()
