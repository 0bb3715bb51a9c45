"""Tests of the add-on's panels in headless Blender: which panels of the Properties editor the
engine shows in each tab (their poll() under the engine, in the context the editor gives them),
and the operators the panels call. Drawing is tested in a real window (tests/gui)."""
import os
import sys
from types import SimpleNamespace

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, add_mesh_object, clear_scene, material  # noqa: E402

import relativistic  # noqa: E402  (enabled by the launcher)
from relativistic import ui  # noqa: E402

QUAD = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]


def _panel_classes(bl_context):
    """Blender's and the add-on's registered Properties-editor panels of one tab."""
    found = {}
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name)
        if isinstance(cls, type) and issubclass(cls, bpy.types.Panel) and \
                getattr(cls, "bl_space_type", None) == 'PROPERTIES' and \
                getattr(cls, "bl_context", None) == bl_context:
            found[name] = cls
    return found


def panels_shown(bl_context, **members):
    """Names of the panels of tab `bl_context` that the editor would draw with these context
    members: their poll() and that of every parent are true."""
    classes = _panel_classes(bl_context)
    cache = {}

    def shown(name):
        if name not in cache:
            cls = classes.get(name) or getattr(bpy.types, name, None)
            ok = cls is not None
            if ok and hasattr(cls, "poll"):
                try:
                    ok = bool(cls.poll(bpy.context))
                except (AttributeError, TypeError, KeyError):
                    ok = False  # a poll that needs more context than a test gives it
            parent = getattr(cls, "bl_parent_id", "") if cls is not None else ""
            cache[name] = ok and (not parent or shown(parent))
        return cache[name]

    with bpy.context.temp_override(**members):
        assert bpy.context.engine == 'RELATIVISTIC', bpy.context.engine
        return {name for name in classes if shown(name)}


def check(shown, expected=(), hidden=()):
    missing = set(expected) - shown
    present = set(hidden) & shown
    assert not missing, f"panels not shown: {sorted(missing)}; shown: {sorted(shown)}"
    assert not present, f"panels shown that should be hidden: {sorted(present)}"


def mesh_with_material(use_nodes=True):
    clear_scene()
    mat = material("Paint", (0.8, 0.2, 0.1))
    mat.use_nodes = use_nodes
    obj = add_mesh_object("Probe", QUAD, [(0, 1, 2, 3)], mats=(mat,))
    bpy.context.view_layer.objects.active = obj
    return obj, mat


def test_material_tab_panels():
    obj, mat = mesh_with_material()
    members = dict(object=obj, material=mat, material_slot=obj.material_slots[0])
    check(panels_shown("material", **members),
          expected={"RELATIVISTIC_MATERIAL_PT_context", "RELATIVISTIC_MATERIAL_PT_surface",
                    "RELATIVISTIC_MATERIAL_PT_volume", "RELATIVISTIC_MATERIAL_PT_settings",
                    "RELATIVISTIC_MATERIAL_PT_preview",
                    "MATERIAL_PT_viewport", "EEVEE_MATERIAL_PT_viewport_settings"},
          hidden={"MATERIAL_PT_freestyle_line", "EEVEE_MATERIAL_PT_surface",
                  "EEVEE_MATERIAL_PT_context_material", "MATERIAL_PT_preview"})
    # Without nodes: the slot list and the Surface panel (its Use Nodes button), no Volume.
    if harness.NODES_OPTIONAL:
        mat.use_nodes = False
        check(panels_shown("material", **members),
              expected={"RELATIVISTIC_MATERIAL_PT_context", "RELATIVISTIC_MATERIAL_PT_surface"},
              hidden={"RELATIVISTIC_MATERIAL_PT_volume"})
    # An object without any material slot still gets the slot list, to add one with New.
    bare = add_mesh_object("Bare", QUAD, [(0, 1, 2, 3)])
    check(panels_shown("material", object=bare, material=None),
          expected={"RELATIVISTIC_MATERIAL_PT_context"},
          hidden={"RELATIVISTIC_MATERIAL_PT_surface"})


def test_material_surface_uses_the_output_cycles_renders():
    _, mat = mesh_with_material()
    out = ui._output_node(mat.node_tree)
    assert out is not None and out.type == 'OUTPUT_MATERIAL' and out.is_active_output
    # An EEVEE-only output made active is not the one rendered: Cycles' pick stays.
    eevee = mat.node_tree.nodes.new('ShaderNodeOutputMaterial')
    eevee.target = 'EEVEE'
    eevee.is_active_output = True
    assert ui._output_node(mat.node_tree) == out
    assert ui._input_linked(mat, "Surface") and not ui._input_linked(mat, "Volume")


def test_world_tab_panels():
    clear_scene()
    world = bpy.data.worlds.new("Sky")
    bpy.context.scene.world = world
    world.use_nodes = True
    check(panels_shown("world", world=world),
          expected={"RELATIVISTIC_WORLD_PT_surface", "RELATIVISTIC_WORLD_PT_preview",
                    "RELATIVISTIC_WORLD_PT_volume",
                    "WORLD_PT_context_world", "WORLD_PT_viewport_display"},
          hidden={"EEVEE_WORLD_PT_surface", "EEVEE_WORLD_PT_mist"})
    if harness.NODES_OPTIONAL:
        world.use_nodes = False
        check(panels_shown("world", world=world), expected={"RELATIVISTIC_WORLD_PT_surface"},
              hidden={"RELATIVISTIC_WORLD_PT_volume"})


def light_object(kind):
    clear_scene()
    data = bpy.data.lights.new("Lamp", kind)
    obj = bpy.data.objects.new("Lamp", data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    return obj, data


def test_light_tab_panels():
    replaced = {"DATA_PT_light", "DATA_PT_area", "DATA_PT_spot",
                "DATA_PT_falloff_curve", "DATA_PT_EEVEE_light", "DATA_PT_EEVEE_shadow"}
    beam = "RELATIVISTIC_LIGHT_PT_beam_shape"
    for kind in ('POINT', 'SUN', 'SPOT', 'AREA'):
        obj, data = light_object(kind)
        shown = panels_shown("data", object=obj, light=data)
        # (Previews are rendered by this engine: Blender's light Preview panel is shared.)
        check(shown, expected={"RELATIVISTIC_LIGHT_PT_light", "DATA_PT_context_light",
                               "DATA_PT_preview"},
              hidden=replaced | {"RELATIVISTIC_LIGHT_PT_nodes"})
        assert (beam in shown) == (kind in ('SPOT', 'AREA')), (kind, sorted(shown))
    data.use_nodes = True
    check(panels_shown("data", object=obj, light=data),
          expected={"RELATIVISTIC_LIGHT_PT_nodes"})
    # The Beam Shape panel of an area light shows its spread, which the engine renders.
    assert hasattr(data, "spread")


def test_camera_tab_panels():
    clear_scene()
    cam = add_camera()
    members = dict(object=cam, camera=cam.data)
    check(panels_shown("data", **members),
          expected={"DATA_PT_context_camera", "DATA_PT_lens", "DATA_PT_camera",
                    "RELATIVISTIC_CAMERA_PT_dof", "RELATIVISTIC_CAMERA_PT_dof_aperture",
                    "DATA_PT_camera_display"},
          hidden={"DATA_PT_camera_dof", "DATA_PT_camera_dof_aperture",
                  "RELATIVISTIC_CAMERA_PT_panorama"})
    cam.data.type = 'PANO'
    check(panels_shown("data", **members), expected={"RELATIVISTIC_CAMERA_PT_panorama"})
    # Blender 3.4 keeps the panorama in Cycles' camera settings, which the panel draws.
    settings = ui._panorama_settings(cam.data)
    assert settings is not None and hasattr(settings, "panorama_type")
    assert settings.panorama_type in {'EQUIRECTANGULAR', 'FISHEYE_EQUISOLID',
                                      'FISHEYE_EQUIDISTANT', 'MIRRORBALL',
                                      'FISHEYE_LENS_POLYNOMIAL'}


def test_render_tab_panels():
    clear_scene()
    scene = bpy.context.scene
    check(panels_shown("render", scene=scene),
          expected={"RELATIVISTIC_PT_sampling", "RELATIVISTIC_PT_relativity",
                    "RELATIVISTIC_PT_performance",
                    "RELATIVISTIC_PT_film", "RELATIVISTIC_PT_motion_blur",
                    "RELATIVISTIC_PT_motion_blur_curve", "RENDER_PT_color_management",
                    "RENDER_PT_color_management_curves"},
          hidden={"RENDER_PT_freestyle", "RENDER_PT_gpencil", "RENDER_PT_simplify",
                  "RENDER_PT_simplify_viewport", "RENDER_PT_simplify_render",
                  "RENDER_PT_eevee_sampling", "CYCLES_RENDER_PT_sampling"})
    check(panels_shown("output", scene=scene),
          expected={"RENDER_PT_format", "RENDER_PT_frame_range", "RENDER_PT_output",
                    "RENDER_PT_stamp", "RENDER_PT_post_processing", "RENDER_PT_stereoscopy",
                    "RENDER_PT_time_stretching"})
    check(panels_shown("view_layer", scene=scene, view_layer=bpy.context.view_layer),
          expected={"RELATIVISTIC_PT_passes", "VIEWLAYER_PT_layer"},
          hidden={"VIEWLAYER_PT_freestyle", "VIEWLAYER_PT_freestyle_lineset"})
    # Stereoscopy stays (a user must be able to switch it off) but says it is not rendered.
    notes = [fn for cls, fn in ui._notes if cls is bpy.types.RENDER_PT_stereoscopy]
    assert len(notes) == 1 and notes[0] in bpy.types.RENDER_PT_stereoscopy._dyn_ui_initialize()
    # The Sampling panel's viewport samples are an existing setting, not a new one.
    assert "preview_samples" in scene.relativistic.bl_rna.properties
    assert hasattr(bpy.ops.render, "shutter_curve_preset")


def test_object_tab_motion_panel():
    obj, _ = mesh_with_material()
    check(panels_shown("object", object=obj),
          expected={"RELATIVISTIC_PT_motion", "OBJECT_PT_transform", "OBJECT_PT_visibility"})


def test_remove_velocity_operator():
    obj, _ = mesh_with_material()
    op = bpy.types.RELATIVISTIC_OT_remove_velocity
    assert op.bl_idname == "relativistic.remove_velocity"
    assert {'REGISTER', 'UNDO'} <= set(op.bl_options), op.bl_options
    assert len(op.__doc__.strip()) > 20
    with bpy.context.temp_override(object=obj):
        assert not bpy.ops.relativistic.remove_velocity.poll()
        assert bpy.ops.relativistic.add_velocity() == {'FINISHED'}
        obj["velocity"] = (0.5, 0.0, 0.0)
        assert bpy.ops.relativistic.remove_velocity.poll()
        assert bpy.ops.relativistic.remove_velocity() == {'FINISHED'}
        assert "velocity" not in obj.keys()
        assert not bpy.ops.relativistic.remove_velocity.poll()
    # At rest again: the engine reads no velocity.
    assert relativistic.export.read_velocity(obj) == (0.0, 0.0, 0.0)


def test_unregister_gives_blender_its_panels_back():
    shared = list(ui._shared_panels)
    assert shared and all(ui.ENGINE in cls.COMPAT_ENGINES for cls in shared)
    assert bpy.types.RENDER_PT_format in shared and bpy.types.DATA_PT_lens in shared
    hidden = [bpy.types.RENDER_PT_freestyle, bpy.types.RENDER_PT_simplify,
              bpy.types.DATA_PT_light]
    assert not any(cls in shared or ui.ENGINE in cls.COMPAT_ENGINES for cls in hidden)
    ui.unregister()
    try:
        assert not any(ui.ENGINE in cls.COMPAT_ENGINES for cls in shared)
        assert not ui._notes
        assert len(bpy.types.RENDER_PT_stereoscopy._dyn_ui_initialize()) == 1
    finally:
        ui.register()
    assert set(ui._shared_panels) == set(shared)


class StubLayout:
    """Stands for a UILayout in a headless draw(): takes every call, returns itself for
    sub-layouts, and checks that each property drawn exists on its data."""

    def __init__(self, drawn):
        object.__setattr__(self, "drawn", drawn)

    def __setattr__(self, name, value):
        pass

    def __getattr__(self, name):
        def call(*args, **kwargs):
            if name in ("prop", "prop_search") and len(args) > 1:
                data, prop = args[0], args[1]
                if prop.startswith('["'):
                    assert prop[2:-2] in data.keys(), (data, prop)
                else:
                    assert prop in data.bl_rna.properties, f"{data.bl_rna.identifier}.{prop}"
                self.drawn.add(prop)
            if name == "operator":
                module, op = args[0].split(".")
                getattr(getattr(bpy.ops, module), op).get_rna_type()  # KeyError if unknown
            return self
        return call


def draw_all(**members):
    """Runs draw_header() and draw() of every add-on panel that polls true with these context
    members; returns the panels drawn and the property names they drew."""
    drawn, props = set(), set()
    # The Properties editor gives every panel these members, None where they do not apply.
    members = {**{k: None for k in ("object", "material", "material_slot", "world", "light",
                                    "camera")}, **members}
    with bpy.context.temp_override(**members):
        for cls in ui.classes:
            if not cls.poll(bpy.context):
                continue
            panel = SimpleNamespace(layout=StubLayout(props), bl_space_type='PROPERTIES')
            if hasattr(cls, "draw_header"):
                cls.draw_header(panel, bpy.context)
            cls.draw(panel, bpy.context)
            drawn.add(cls.__name__)
    return drawn, props


def test_panels_draw_only_existing_properties():
    obj, mat = mesh_with_material()
    members = dict(object=obj, material=mat, material_slot=obj.material_slots[0],
                   scene=bpy.context.scene, view_layer=bpy.context.view_layer)
    drawn, props = draw_all(**members)
    assert {"RELATIVISTIC_PT_sampling", "RELATIVISTIC_MATERIAL_PT_settings",
            "RELATIVISTIC_MATERIAL_PT_volume", "RELATIVISTIC_PT_motion_blur_curve"} <= drawn
    assert {"preview_samples", "diffuse_color", "use_motion_blur"} <= props
    # A node the engine does not render, a volume and a displacement: the notes draw too.
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    out = ui._output_node(mat.node_tree)
    links.new(nodes.new('ShaderNodeVolumePrincipled').outputs[0], out.inputs["Volume"])
    links.new(nodes.new('ShaderNodeDisplacement').outputs[0], out.inputs["Displacement"])
    links.new(nodes.new('ShaderNodeHoldout').outputs[0], out.inputs["Surface"])
    draw_all(**members)
    if harness.NODES_OPTIONAL:
        mat.use_nodes = False
        drawn, props = draw_all(**members)
        assert "use_nodes" in props and "RELATIVISTIC_MATERIAL_PT_volume" not in drawn
    obj["velocity"] = (0.3, 0.4, 0.0)
    assert "velocity" in {p.strip('[]"') for p in draw_all(**members)[1]}
    obj["velocity"] = (0.9, 0.9, 0.0)  # faster than light: the panel says so
    draw_all(**members)


def test_world_light_and_camera_panels_draw_only_existing_properties():
    clear_scene()
    world = bpy.data.worlds.new("Sky")
    bpy.context.scene.world = world
    for use_nodes in (False, True):
        world.use_nodes = use_nodes
        draw_all(world=world)
    # An unsupported texture behind the background: the panel notes it.
    tree = world.node_tree
    bg = next(n for n in tree.nodes if n.type == 'BACKGROUND')
    tree.links.new(tree.nodes.new('ShaderNodeTexNoise').outputs["Color"], bg.inputs["Color"])
    drawn, props = draw_all(world=world)
    assert "RELATIVISTIC_WORLD_PT_surface" in drawn
    for kind in ('POINT', 'SUN', 'SPOT', 'AREA'):
        obj, data = light_object(kind)
        for shape in (('SQUARE', 'RECTANGLE', 'DISK', 'ELLIPSE') if kind == 'AREA' else ('',)):
            if shape:
                data.shape = shape
            draw_all(object=obj, light=data)
        data.use_nodes = True
        drawn, props = draw_all(object=obj, light=data)
        assert {"color", "energy"} <= props and "RELATIVISTIC_LIGHT_PT_nodes" in drawn
        # 4.x's light settings the engine renders are in the Light panel (Cycles 4 shows them).
        if "exposure" in data.bl_rna.properties:
            assert {"use_temperature", "temperature", "exposure"} <= props, props
            assert ("normalize" in props) == (kind != 'SUN'), props
            data.use_temperature = True
            draw_all(object=obj, light=data)
    cam = add_camera()
    cam.data.dof.use_dof = True
    drawn, props = draw_all(object=cam, camera=cam.data)
    assert {"aperture_fstop", "aperture_blades", "aperture_rotation", "aperture_ratio",
            "focus_object", "focus_distance"} <= props
    cam.data.type = 'PANO'
    pano = ui._panorama_settings(cam.data)
    for kind in [i.identifier for i in pano.bl_rna.properties["panorama_type"].enum_items]:
        pano.panorama_type = kind
        drawn, props = draw_all(object=cam, camera=cam.data)
        assert "RELATIVISTIC_CAMERA_PT_panorama" in drawn and "panorama_type" in props


harness.run(globals())
