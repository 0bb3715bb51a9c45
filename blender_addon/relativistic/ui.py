"""Panels of the Properties editor for the engine.

The engine's own panels: render settings (Sampling, Relativity, Film, Motion Blur, Passes), the
Material, World, Light and Camera settings the engine renders (laid out as Cycles lays them out,
so an artist finds them where they expect), and Relativistic Motion in Object properties.
Blender's generic panels (output, format, frame range, metadata, colour management, object and
mesh data, ...) are shared with the engine; those of features it does not render are left out
(HIDDEN_PANELS) or say so (NOT_RENDERED_NOTES)."""
import textwrap
from types import SimpleNamespace

import bpy

from .export.camera import PANORAMAS
from .export.materials import material_surface
from .export.world import world_background
from .properties import VELOCITY_KEY, speed_and_gamma

ENGINE = "RELATIVISTIC"


class RelativisticPanel:
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class RelativisticRenderPanel(RelativisticPanel):
    bl_context = "render"


def _draw_note(layout, context, text, icon='INFO'):
    """A note in as many label lines as the region's width needs (a label is clipped, not
    wrapped)."""
    region = getattr(context, "region", None)
    scale = context.preferences.view.ui_scale
    width = max(24, int((region.width if region else 300) / (7.0 * scale)))
    col = layout.column(align=True)
    for i, line in enumerate(textwrap.wrap(text, width)):
        col.label(text=line, icon=icon if i == 0 else 'BLANK1')


def _output_node(ntree):
    """The output node the engine renders, picked as Cycles picks it: the active output among
    those whose target is All or Cycles. None without one."""
    return ntree.get_output_node('CYCLES') if ntree is not None else None


def _draw_node_input(layout, id_data, input_name):
    """Draws the nodes that feed input `input_name` of the output node of a material, world or
    light, as the node editor's inputs (Blender's node view). Without nodes it draws a Use
    Nodes button and returns False."""
    if not id_data.use_nodes or id_data.node_tree is None:
        row = layout.row()
        row.use_property_split = False
        row.prop(id_data, "use_nodes", icon='NODETREE')
        return False
    ntree = id_data.node_tree
    node = _output_node(ntree)
    socket = node.inputs.get(input_name) if node is not None else None
    if node is None:
        layout.label(text="No output node", icon='ERROR')
    elif socket is None:
        layout.label(text="Incompatible output node", icon='ERROR')
    else:
        layout.template_node_view(ntree, node, socket)
    return True


def _input_linked(id_data, input_name):
    """Whether a node feeds input `input_name` of the data block's output node."""
    if not id_data.use_nodes:
        return False
    node = _output_node(id_data.node_tree)
    socket = node.inputs.get(input_name) if node is not None else None
    return socket is not None and socket.is_linked


# Render properties.

class RELATIVISTIC_PT_sampling(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Sampling"

    def draw(self, context):
        s = context.scene.relativistic
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "integrator")
        for label, samples, use, threshold, minimum in (
                ("Render", "samples", "use_adaptive_sampling", "adaptive_threshold",
                 "adaptive_min_samples"),
                ("Viewport", "preview_samples", "use_preview_adaptive_sampling",
                 "preview_adaptive_threshold", "preview_adaptive_min_samples")):
            col = layout.column(align=True)
            heading = col.row(heading=label)
            heading.prop(s, use, text="Noise Threshold")
            sub = heading.row()
            sub.active = getattr(s, use)
            sub.prop(s, threshold, text="")
            col.prop(s, samples, text=f"{label} Samples")
            sub = col.row()
            sub.active = getattr(s, use)
            sub.prop(s, minimum)
        layout.prop(s, "preview_pixel_size", text="Viewport Pixel Size")
        col = layout.column()
        col.active = s.integrator == 'PATH'
        col.prop(s, "max_bounces")
        col.prop(s, "transparent_max_bounces")
        col.prop(s, "light_sampling")
        layout.prop(s, "seed")
        layout.prop(s, "sample_offset")
        layout.prop(s, "threads")


class RELATIVISTIC_PT_relativity(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Relativity"

    def draw(self, context):
        s = context.scene.relativistic
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "light_speed")
        layout.prop(s, "reference_time")
        layout.prop(s, "worldline_tolerance")
        layout.prop(s, "light_delay")
        layout.prop(s, "doppler")
        row = layout.row()
        row.active = s.doppler == 'RGB_HUE'
        row.prop(s, "doppler_strength")
        row = layout.row()
        row.active = s.doppler == 'SPECTRAL'
        row.prop(s, "wavelengths")
        layout.prop(s, "searchlight")


class RELATIVISTIC_PT_performance(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Performance"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(context.scene.render, "use_persistent_data", text="Persistent Data")
        _draw_note(layout, context, "Keeps the scene between the frames of an animation: a "
                   "frame where only the time or objects' poses change exports nothing again")


class RELATIVISTIC_PT_film(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Film"

    def draw(self, context):
        scene = context.scene
        r = scene.render
        layout = self.layout
        layout.use_property_split = True
        layout.prop(r, "film_transparent")
        # The pixel filter's kind is Cycles' setting (scene.cycles), which the engine reads.
        cycles = getattr(scene, "cycles", None)
        if cycles is not None and hasattr(cycles, "pixel_filter_type"):
            layout.prop(cycles, "pixel_filter_type", text="Pixel Filter")
        layout.prop(r, "filter_size", text="Filter Size")


def _shutter_position_owner(scene):
    """Where the shutter position lives: on the render settings since Blender 4, in Cycles'
    scene settings before (3.x). None when neither has it."""
    if hasattr(scene.render, "motion_blur_position"):
        return scene.render
    cycles = getattr(scene, "cycles", None)
    return cycles if cycles is not None and hasattr(cycles, "motion_blur_position") else None


class RELATIVISTIC_PT_motion_blur(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Motion Blur"
    bl_options = {'DEFAULT_CLOSED'}

    def draw_header(self, context):
        self.layout.prop(context.scene.render, "use_motion_blur", text="")

    def draw(self, context):
        scene = context.scene
        layout = self.layout
        layout.use_property_split = True
        layout.active = scene.render.use_motion_blur
        col = layout.column()
        owner = _shutter_position_owner(scene)
        if owner is not None:
            col.prop(owner, "motion_blur_position", text="Position")
        col.prop(scene.render, "motion_blur_shutter")


class RELATIVISTIC_PT_motion_blur_curve(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Shutter Curve"
    bl_parent_id = "RELATIVISTIC_PT_motion_blur"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        r = context.scene.render
        layout = self.layout
        layout.active = r.use_motion_blur
        layout.template_curve_mapping(r, "motion_blur_shutter_curve")
        row = layout.row(align=True)
        for shape, icon in (('SMOOTH', 'SMOOTHCURVE'), ('ROUND', 'SPHERECURVE'),
                            ('ROOT', 'ROOTCURVE'), ('SHARP', 'SHARPCURVE'),
                            ('LINE', 'LINCURVE'), ('MAX', 'NOCURVE')):
            row.operator("render.shutter_curve_preset", icon=icon, text="").shape = shape


class RELATIVISTIC_PT_passes(RelativisticPanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context):
        vl = context.view_layer
        layout = self.layout
        layout.use_property_split = True
        layout.prop(vl, "use_pass_z")
        layout.prop(vl, "use_pass_normal")
        layout.prop(vl.relativistic, "denoising_store_passes")
        layout.prop(vl.relativistic, "pass_sample_count")
        layout.label(text="Doppler and Emission Time are always written")


# Material properties.

def _is_grease_pencil(context):
    obj = context.object
    mat = context.material
    return (obj is not None and obj.type == 'GPENCIL') or (mat is not None and mat.grease_pencil)


class RelativisticMaterialPanel(RelativisticPanel):
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return (context.material is not None and not context.material.grease_pencil and
                context.engine in cls.COMPAT_ENGINES)


class RELATIVISTIC_MATERIAL_PT_context(RelativisticPanel, bpy.types.Panel):
    """The material slots of the active object and the slot's material, with New and browse."""
    bl_label = ""
    bl_context = "material"
    bl_options = {'HIDE_HEADER'}

    @classmethod
    def poll(cls, context):
        return ((context.material is not None or context.object is not None) and
                not _is_grease_pencil(context) and context.engine in cls.COMPAT_ENGINES)

    def draw(self, context):
        layout = self.layout
        obj = context.object
        if obj is None:
            # A pinned material, without an object.
            layout.template_ID(context.space_data, "pin_id")
            return
        several = len(obj.material_slots) > 1
        row = layout.row()
        row.template_list("MATERIAL_UL_matslots", "", obj, "material_slots",
                          obj, "active_material_index", rows=4 if several else 3)
        buttons = row.column(align=True)
        buttons.operator("object.material_slot_add", icon='ADD', text="")
        buttons.operator("object.material_slot_remove", icon='REMOVE', text="")
        buttons.separator()
        buttons.menu("MATERIAL_MT_context_menu", icon='DOWNARROW_HLT', text="")
        if several:
            buttons.separator()
            buttons.operator("object.material_slot_move", icon='TRIA_UP', text="").direction = 'UP'
            buttons.operator("object.material_slot_move", icon='TRIA_DOWN',
                             text="").direction = 'DOWN'
        if obj.mode == 'EDIT':
            row = layout.row(align=True)
            row.operator("object.material_slot_assign", text="Assign")
            row.operator("object.material_slot_select", text="Select")
            row.operator("object.material_slot_deselect", text="Deselect")
        row = layout.row()
        row.template_ID(obj, "active_material", new="material.new")
        slot = context.material_slot
        if slot is not None:
            icon = 'MESH_DATA' if slot.link == 'DATA' else 'OBJECT_DATA'
            row.prop(slot, "link", text="", icon=icon, icon_only=True)


class RELATIVISTIC_MATERIAL_PT_preview(RelativisticMaterialPanel, bpy.types.Panel):
    """The material's thumbnail, rendered by this engine (a sphere at rest, as Cycles shows it)."""
    bl_label = "Preview"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        self.layout.template_preview(context.material)


class RELATIVISTIC_MATERIAL_PT_surface(RelativisticMaterialPanel, bpy.types.Panel):
    bl_label = "Surface"

    def draw(self, context):
        mat = context.material
        layout = self.layout
        layout.use_property_split = True
        if not _draw_node_input(layout, mat, "Surface"):
            # Without nodes the engine renders the material's colour as a diffuse surface.
            layout.prop(mat, "diffuse_color", text="Color")


class RELATIVISTIC_MATERIAL_PT_volume(RelativisticMaterialPanel, bpy.types.Panel):
    bl_label = "Volume"
    bl_options = {'DEFAULT_CLOSED'}

    @classmethod
    def poll(cls, context):
        mat = context.material
        return super().poll(context) and mat.use_nodes and mat.node_tree is not None

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        _draw_note(layout, context, "Volumes are not rendered yet: a volume shader here is "
                                    "left out")
        col = layout.column()
        col.active = False
        _draw_node_input(col, context.material, "Volume")


class RELATIVISTIC_MATERIAL_PT_settings(RelativisticMaterialPanel, bpy.types.Panel):
    bl_label = "Settings"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        mat = context.material
        layout = self.layout
        layout.use_property_split = True
        layout.prop(mat, "diffuse_color", text="Fallback Color")
        _draw_note(layout, context, "Shader nodes the engine does not render are replaced by "
                                    "this colour (the Viewport Display colour)")
        _, warning = material_surface(mat)
        if warning is not None:
            _draw_note(layout, context, warning, icon='ERROR')
        if _input_linked(mat, "Displacement"):
            _draw_note(layout, context, "Displacement is not rendered yet", icon='ERROR')


# World properties.

class RelativisticWorldPanel(RelativisticPanel):
    bl_context = "world"

    @classmethod
    def poll(cls, context):
        return context.world is not None and context.engine in cls.COMPAT_ENGINES


class RELATIVISTIC_WORLD_PT_preview(RelativisticWorldPanel, bpy.types.Panel):
    """The World's thumbnail, rendered by this engine."""
    bl_label = "Preview"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        self.layout.template_preview(context.world)


class RELATIVISTIC_WORLD_PT_surface(RelativisticWorldPanel, bpy.types.Panel):
    bl_label = "Surface"

    def draw(self, context):
        world = context.world
        layout = self.layout
        layout.use_property_split = True
        if not _draw_node_input(layout, world, "Surface"):
            layout.prop(world, "color")
        # What the engine makes of the World, as the render's warnings would say it.
        notes = []
        world_background(SimpleNamespace(world=world), lambda _node: 0, notes)
        for note in notes:
            _draw_note(layout, context, note, icon='ERROR')


class RELATIVISTIC_WORLD_PT_volume(RelativisticWorldPanel, bpy.types.Panel):
    bl_label = "Volume"
    bl_options = {'DEFAULT_CLOSED'}

    @classmethod
    def poll(cls, context):
        world = context.world
        return super().poll(context) and world.use_nodes and world.node_tree is not None

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        _draw_note(layout, context, "Volumes are not rendered yet: the World's volume is left "
                                    "out")
        col = layout.column()
        col.active = False
        _draw_node_input(col, context.world, "Volume")


# Light properties.

class RelativisticLightPanel(RelativisticPanel):
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.light is not None and context.engine in cls.COMPAT_ENGINES


class RELATIVISTIC_LIGHT_PT_light(RelativisticLightPanel, bpy.types.Panel):
    bl_label = "Light"

    def draw(self, context):
        light = context.light
        layout = self.layout
        layout.row().prop(light, "type", expand=True)
        layout.use_property_split = True
        col = layout.column()
        props = light.bl_rna.properties
        if "use_temperature" in props:
            # 4.x: a blackbody Temperature, the colour then a tint of it (as Cycles shows them).
            row = col.column(align=True, heading="Temperature").row(align=True)
            row.prop(light, "use_temperature", text="")
            sub = row.row()
            sub.active = light.use_temperature
            sub.prop(light, "temperature", text="")
            col.prop(light, "color", text="Tint" if light.use_temperature else "Color")
        else:
            col.prop(light, "color")
        # A sun's energy is an irradiance (W/m²), the others' a power (W).
        col.prop(light, "energy", text="Strength" if light.type == 'SUN' else "Power")
        for name in ("exposure", "normalize"):  # 4.x
            if name in props and (name != "normalize" or light.type != 'SUN'):
                col.prop(light, name)
        col.separator()
        if light.type in {'POINT', 'SPOT'}:
            col.prop(light, "shadow_soft_size", text="Radius")
            if "use_soft_falloff" in props:
                sub = col.column()
                sub.active = False
                sub.prop(light, "use_soft_falloff")
                _draw_note(col, context, "Soft Falloff is not rendered: the light is a sphere "
                                         "whose surface emits evenly")
        elif light.type == 'SUN':
            col.prop(light, "angle")
        elif light.type == 'AREA':
            col.prop(light, "shape")
            sub = col.column(align=True)
            if light.shape in {'RECTANGLE', 'ELLIPSE'}:
                sub.prop(light, "size", text="Size X")
                sub.prop(light, "size_y", text="Y")
            else:
                sub.prop(light, "size")


class RELATIVISTIC_LIGHT_PT_beam_shape(RelativisticLightPanel, bpy.types.Panel):
    bl_label = "Beam Shape"
    bl_parent_id = "RELATIVISTIC_LIGHT_PT_light"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.light.type in {'SPOT', 'AREA'}

    def draw(self, context):
        light = context.light
        layout = self.layout
        layout.use_property_split = True
        col = layout.column()
        if light.type == 'SPOT':
            col.prop(light, "spot_size", text="Spot Size")
            col.prop(light, "spot_blend", text="Blend", slider=True)
            col.prop(light, "show_cone")
        elif hasattr(light, "spread"):
            col.prop(light, "spread")


class RELATIVISTIC_LIGHT_PT_nodes(RelativisticLightPanel, bpy.types.Panel):
    bl_label = "Nodes"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.light.use_nodes

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        _draw_note(layout, context, "Light nodes are not rendered yet: the light's Color and "
                                    "Power are used")
        col = layout.column()
        col.active = False
        _draw_node_input(col, context.light, "Surface")


# Camera properties.

def _panorama_settings(cam):
    """The panorama's settings: on the camera since Blender 4, in Cycles' camera settings
    before (3.x); None when Cycles' add-on is not enabled."""
    if hasattr(cam, "panorama_type"):
        return cam
    return getattr(cam, "cycles", None)


class RelativisticCameraPanel(RelativisticPanel):
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.camera is not None and context.engine in cls.COMPAT_ENGINES


class RELATIVISTIC_CAMERA_PT_panorama(RelativisticCameraPanel, bpy.types.Panel):
    """The panorama's projection, inside Blender's Lens panel (which draws none of it for an
    engine other than Cycles)."""
    bl_label = "Panorama"
    bl_parent_id = "DATA_PT_lens"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.camera.type == 'PANO'

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        pano = _panorama_settings(context.camera)
        if pano is None:
            _draw_note(layout, context, "The panorama's settings come with the Cycles add-on: "
                                        "enable it in the Preferences", icon='ERROR')
            return
        col = layout.column()
        col.prop(pano, "panorama_type", text="Type")
        kind = pano.panorama_type
        if kind == 'EQUIRECTANGULAR':
            sub = col.column(align=True)
            sub.prop(pano, "latitude_min", text="Latitude Min")
            sub.prop(pano, "latitude_max", text="Max")
            sub = col.column(align=True)
            sub.prop(pano, "longitude_min", text="Longitude Min")
            sub.prop(pano, "longitude_max", text="Max")
        elif kind == 'FISHEYE_EQUISOLID':
            col.prop(pano, "fisheye_lens", text="Lens")
            col.prop(pano, "fisheye_fov")
        elif kind == 'FISHEYE_EQUIDISTANT':
            col.prop(pano, "fisheye_fov")
        if kind not in PANORAMAS:
            _draw_note(layout, context, "This panorama is not rendered: use Equirectangular, a "
                                        "fisheye or Mirror Ball", icon='ERROR')


class RELATIVISTIC_CAMERA_PT_dof(RelativisticCameraPanel, bpy.types.Panel):
    bl_label = "Depth of Field"

    def draw_header(self, context):
        self.layout.prop(context.camera.dof, "use_dof", text="")

    def draw(self, context):
        dof = context.camera.dof
        layout = self.layout
        layout.use_property_split = True
        layout.active = dof.use_dof
        col = layout.column()
        col.prop(dof, "focus_object", text="Focus Object")
        sub = col.column()
        sub.active = dof.focus_object is None
        sub.prop(dof, "focus_distance", text="Distance")


class RELATIVISTIC_CAMERA_PT_dof_aperture(RelativisticCameraPanel, bpy.types.Panel):
    bl_label = "Aperture"
    bl_parent_id = "RELATIVISTIC_CAMERA_PT_dof"

    def draw(self, context):
        dof = context.camera.dof
        layout = self.layout
        layout.use_property_split = True
        layout.active = dof.use_dof
        col = layout.column()
        col.prop(dof, "aperture_fstop")
        col.prop(dof, "aperture_blades")
        col.prop(dof, "aperture_rotation")
        col.prop(dof, "aperture_ratio")


# Object properties.

class RELATIVISTIC_PT_motion(RelativisticPanel, bpy.types.Panel):
    bl_label = "Relativistic Motion"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.engine in cls.COMPAT_ENGINES

    def draw(self, context):
        obj = context.object
        layout = self.layout
        if VELOCITY_KEY not in obj.keys():
            layout.label(text="At rest in the lab frame")
            layout.operator("relativistic.add_velocity", icon='ADD')
            return
        row = layout.row()
        row.prop(obj, f'["{VELOCITY_KEY}"]', text="Velocity (c)")
        row.operator("relativistic.remove_velocity", text="", icon='X')
        sg = speed_and_gamma(obj)
        if sg is None:
            layout.label(text="Velocity must be 3 numbers", icon='ERROR')
            return
        speed, gamma = sg
        if speed >= 1.0:
            layout.label(text=f"|v| = {speed:.6g} c: must be below 1", icon='ERROR')
        else:
            layout.label(text=f"|v| = {speed:.6g} c    \u03b3 = {gamma:.6g}")


classes = [RELATIVISTIC_PT_sampling, RELATIVISTIC_PT_relativity, RELATIVISTIC_PT_performance,
           RELATIVISTIC_PT_film,
           RELATIVISTIC_PT_motion_blur, RELATIVISTIC_PT_motion_blur_curve,
           RELATIVISTIC_PT_passes,
           RELATIVISTIC_MATERIAL_PT_context, RELATIVISTIC_MATERIAL_PT_preview,
           RELATIVISTIC_MATERIAL_PT_surface,
           RELATIVISTIC_MATERIAL_PT_volume, RELATIVISTIC_MATERIAL_PT_settings,
           RELATIVISTIC_WORLD_PT_preview, RELATIVISTIC_WORLD_PT_surface,
           RELATIVISTIC_WORLD_PT_volume,
           RELATIVISTIC_LIGHT_PT_light, RELATIVISTIC_LIGHT_PT_beam_shape,
           RELATIVISTIC_LIGHT_PT_nodes,
           RELATIVISTIC_CAMERA_PT_panorama, RELATIVISTIC_CAMERA_PT_dof,
           RELATIVISTIC_CAMERA_PT_dof_aperture,
           RELATIVISTIC_PT_motion]

# Blender's panels that declare its built-in engine compatible are shared with this engine
# (output, format, frame range, metadata, colour management, object and mesh data, ...), except
# the EEVEE ones, those replaced by the panels above, and those of features the engine does not
# render. A name in HIDDEN_PANELS is left out, and so is every panel whose name starts with one
# of HIDDEN_PREFIXES (a feature's panel and its sub-panels).
HIDDEN_PANELS = {
    "DATA_PT_light", "DATA_PT_area", "DATA_PT_spot",  # replaced by RELATIVISTIC_LIGHT_PT_*
    "DATA_PT_falloff_curve",     # a custom light falloff: lights fall off physically
}
HIDDEN_PREFIXES = (
    "RENDER_PT_freestyle", "VIEWLAYER_PT_freestyle", "MATERIAL_PT_freestyle",  # Freestyle
    "RENDER_PT_gpencil",                  # Grease Pencil render settings
    "RENDER_PT_simplify",                 # Simplify (and its sub-panels)
    "DATA_PT_lightprobe", "DATA_PT_context_lightprobe",  # light probes (EEVEE's)
)
# EEVEE-named panels that hold settings of the viewport's Material Preview, which every engine
# has: they are shared too.
SHARED_EEVEE_PANELS = {"EEVEE_MATERIAL_PT_viewport_settings"}

# Blender's panels that stay (their settings are the user's to switch off) but say that the
# engine does not render what they set up.
NOT_RENDERED_NOTES = {
    "RENDER_PT_stereoscopy": "Stereoscopy is not rendered: every view gets the same image",
    "DATA_PT_camera_stereoscopy": "Stereoscopy is not rendered: every view gets the same image",
}


def is_hidden(name):
    """Whether Blender's panel `name` is left out for this engine."""
    return name in HIDDEN_PANELS or name.startswith(HIDDEN_PREFIXES)


def _note_drawer(text):
    def draw_note(self, context):
        if context.engine == ENGINE:
            _draw_note(self.layout, context, text)
    return draw_note


_shared_panels = []
_notes = []


def register():
    candidates = []
    left_out = set()
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name)
        engines = getattr(cls, "COMPAT_ENGINES", None)
        if not isinstance(engines, set) or "BLENDER_RENDER" not in engines or ENGINE in engines:
            continue
        if is_hidden(name) or ("EEVEE" in name and name not in SHARED_EEVEE_PANELS):
            left_out.add(id(engines))
        else:
            candidates.append(cls)
    for cls in candidates:
        # Copies of a panel (Cycles puts some of Blender's into the node editor) share its set
        # of engines: one that a left-out panel shares stays as it is.
        if id(cls.COMPAT_ENGINES) not in left_out and ENGINE not in cls.COMPAT_ENGINES:
            cls.COMPAT_ENGINES.add(ENGINE)
            _shared_panels.append(cls)
    for name, text in NOT_RENDERED_NOTES.items():
        cls = getattr(bpy.types, name, None)
        if cls is not None:
            fn = _note_drawer(text)
            cls.prepend(fn)
            _notes.append((cls, fn))


def unregister():
    for cls, fn in _notes:
        cls.remove(fn)
    _notes.clear()
    for cls in _shared_panels:
        cls.COMPAT_ENGINES.discard(ENGINE)
    _shared_panels.clear()
