"""Panels: render settings, and Relativistic Motion in Object properties."""
import bpy

from .properties import VELOCITY_KEY, speed_and_gamma

ENGINE = "RELATIVISTIC"


class RelativisticRenderPanel:
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class RELATIVISTIC_PT_sampling(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Sampling"

    def draw(self, context):
        s = context.scene.relativistic
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "integrator")
        layout.prop(s, "samples")
        col = layout.column()
        col.active = s.integrator == 'PATH'
        col.prop(s, "max_bounces")
        col.prop(s, "light_sampling")
        layout.prop(s, "seed")
        layout.prop(s, "threads")


class RELATIVISTIC_PT_relativity(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Relativity"

    def draw(self, context):
        s = context.scene.relativistic
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "light_speed")
        layout.prop(s, "reference_time")
        layout.prop(s, "light_delay")
        layout.prop(s, "doppler")
        row = layout.row()
        row.active = s.doppler == 'RGB_HUE'
        row.prop(s, "doppler_strength")
        row = layout.row()
        row.active = s.doppler == 'SPECTRAL'
        row.prop(s, "wavelengths")
        layout.prop(s, "searchlight")


class RELATIVISTIC_PT_film(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Film"

    def draw(self, context):
        r = context.scene.render
        layout = self.layout
        layout.use_property_split = True
        layout.prop(r, "film_transparent")
        layout.prop(r, "filter_size", text="Filter Size")


class RELATIVISTIC_PT_passes(RelativisticRenderPanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context):
        vl = context.view_layer
        layout = self.layout
        layout.use_property_split = True
        layout.prop(vl, "use_pass_z")
        layout.prop(vl, "use_pass_normal")
        layout.label(text="Doppler and Emission Time are always written")


class RELATIVISTIC_PT_motion(bpy.types.Panel):
    bl_label = "Relativistic Motion"
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"
    COMPAT_ENGINES = {ENGINE}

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
        layout.prop(obj, f'["{VELOCITY_KEY}"]', text="Velocity (c)")
        sg = speed_and_gamma(obj)
        if sg is None:
            layout.label(text="Velocity must be 3 numbers", icon='ERROR')
            return
        speed, gamma = sg
        if speed >= 1.0:
            layout.label(text=f"|v| = {speed:.6g} c: must be below 1", icon='ERROR')
        else:
            layout.label(text=f"|v| = {speed:.6g} c    \u03b3 = {gamma:.6g}")


classes = [RELATIVISTIC_PT_sampling, RELATIVISTIC_PT_relativity, RELATIVISTIC_PT_film,
           RELATIVISTIC_PT_passes, RELATIVISTIC_PT_motion]

# Blender's own panels (output, format, frame range, camera and object data) that make sense for
# this engine too: those that declare the built-in engine compatible, minus the EEVEE ones.
_shared_panels = []


def register():
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name)
        engines = getattr(cls, "COMPAT_ENGINES", None)
        if isinstance(engines, set) and "BLENDER_RENDER" in engines and "EEVEE" not in name:
            engines.add(ENGINE)
            _shared_panels.append(cls)


def unregister():
    for cls in _shared_panels:
        cls.COMPAT_ENGINES.discard(ENGINE)
    _shared_panels.clear()
