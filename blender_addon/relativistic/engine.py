"""The render engine: scene export in update(), rendering with the GIL released in render()."""
import bpy
import numpy as np

from . import _bridge
from .export import Export, ExportError, observation_time

DOPPLER_MODES = {"OFF": _bridge.DOPPLER_OFF, "RGB_HUE": _bridge.DOPPLER_RGB_HUE,
                 "SPECTRAL": _bridge.DOPPLER_SPECTRAL}


FILTERS = {"BOX": _bridge.FILTER_BOX, "GAUSSIAN": _bridge.FILTER_GAUSSIAN,
           "BLACKMAN_HARRIS": _bridge.FILTER_BLACKMAN_HARRIS}


def pixel_filter(scene):
    """The pixel filter Blender's Film panel offers (Cycles' setting; Blackman-Harris, its
    default, where Cycles' settings are absent)."""
    kind = getattr(getattr(scene, "cycles", None), "pixel_filter_type", "BLACKMAN_HARRIS")
    return FILTERS.get(kind, _bridge.FILTER_BLACKMAN_HARRIS)


class RelativisticRenderEngine(bpy.types.RenderEngine):
    bl_idname = "RELATIVISTIC"
    bl_label = "Relativistic"
    bl_use_preview = False
    bl_use_postprocess = True

    def __init__(self):
        self._export = None
        self._error = None

    def update(self, data, depsgraph):
        self._export = None
        self._error = None
        try:
            self._export = Export(depsgraph)
        except ExportError as e:
            self._error = str(e)
        except _bridge.Error as e:
            self._error = f"Scene '{depsgraph.scene.name}': {e}"

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", 'COLOR')
        if renderlayer.use_pass_z:
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", 'VALUE')
        if renderlayer.use_pass_normal:
            self.register_pass(scene, renderlayer, "Normal", 3, "XYZ", 'VECTOR')
        self.register_pass(scene, renderlayer, "Doppler", 1, "X", 'VALUE')
        self.register_pass(scene, renderlayer, "Emission Time", 1, "X", 'VALUE')

    def render(self, depsgraph):
        scene = depsgraph.scene
        if self._error is None and self._export is None:
            self.update(None, depsgraph)
        if self._error is not None:
            # An error report stops the render job; no image is written for this frame.
            self.report({'ERROR'}, self._error)
            return
        export = self._export
        settings = scene.relativistic
        r = scene.render
        # Blender's own frame size (integer arithmetic on the percentage, as Blender does it).
        width, height = self.resolution_x, self.resolution_y
        if width <= 0 or height <= 0:
            width = r.resolution_x * r.resolution_percentage // 100
            height = r.resolution_y * r.resolution_percentage // 100
        # A render region (Render Region, with or without Crop): only its pixels are rendered
        # and handed over; Blender places them (at the region's corner of the frame, or as the
        # whole image when cropping). Its edges in pixels as Blender computes them: the border
        # fractions times the size, truncated, in single precision.
        region = {}
        rw, rh = width, height
        if r.use_border:
            f32 = np.float32
            x0, x1 = (int(f32(b) * f32(width)) for b in (r.border_min_x, r.border_max_x))
            y0, y1 = (int(f32(b) * f32(height)) for b in (r.border_min_y, r.border_max_y))
            rw, rh = x1 - x0, y1 - y0
            if rw <= 0 or rh <= 0:
                self.report({'WARNING'}, f"Scene '{scene.name}': the render region is empty")
                return
            # (rows counted from the top for the engine, from the bottom in Blender)
            region = {"region_x": x0, "region_y": height - y1, "region_width": rw,
                      "region_height": rh}
        camera = dict(export.camera)
        camera["observation_time"] = observation_time(scene) * export.light_speed
        view_layer = depsgraph.view_layer
        render_settings = {
            "width": width, "height": height,
            "pixel_aspect_x": r.pixel_aspect_x, "pixel_aspect_y": r.pixel_aspect_y,
            "integrator": _bridge.INTEGRATOR_PATH if settings.integrator == 'PATH'
            else _bridge.INTEGRATOR_ALBEDO,
            "samples": settings.samples, "max_bounces": settings.max_bounces,
            "light_sampling": int(settings.light_sampling),
            "seed": settings.seed, "threads": settings.threads,
            "filter": pixel_filter(scene), "filter_width": r.filter_size,
            "light_delay": int(settings.light_delay),
            "film_transparent": int(r.film_transparent),
            "background": export.background,
            "background_image": export.background_image,
            "doppler": DOPPLER_MODES[settings.doppler],
            "doppler_strength": settings.doppler_strength,
            "searchlight": int(settings.searchlight),
            "wavelengths": settings.wavelengths,
            **region,
        }
        n = rw * rh
        rgba = np.empty(n * 4, np.float32)
        depth = np.empty(n, np.float32) if view_layer.use_pass_z else None
        normal = np.empty(n * 3, np.float32) if view_layer.use_pass_normal else None
        doppler = np.empty(n, np.float32)
        emission = np.empty(n, np.float32)

        summary = (f"{settings.integrator.title()} | {settings.samples} samples | "
                   f"{len(export.velocities)} motion groups | "
                   f"{export.meshes} objects, {export.triangles} triangles")
        for note in export.warnings:
            print(f"Relativistic: {note}")
        self.update_stats("", f"Relativistic | {summary} | rendering")

        def progress(fraction):
            self.update_progress(fraction)
            return self.test_break()

        try:
            stats = export.bridge.render(camera, render_settings, rgba, depth=depth,
                                         normal=normal, doppler=doppler, emission_time=emission,
                                         progress=progress)
        except (_bridge.Error, ValueError, TypeError) as e:
            self.report({'ERROR'}, f"Scene '{scene.name}': {e}")
            return
        if stats["cancelled"]:
            return
        # What the scene called for of what was asked, and why (the engine's analysis).
        print(f"Relativistic: simulated: {stats['effects_summary']}")
        emission /= export.light_speed  # engine time units to seconds
        result = self.begin_result(0, 0, rw, rh)
        layer = result.layers[0]
        # One foreach_set per pass; rect is a sequence of pixels, each of the pass's channels.
        layer.passes["Combined"].rect.foreach_set(rgba.reshape(n, 4))
        if depth is not None:
            layer.passes["Depth"].rect.foreach_set(depth.reshape(n, 1))
        if normal is not None:
            layer.passes["Normal"].rect.foreach_set(normal.reshape(n, 3))
        layer.passes["Doppler"].rect.foreach_set(doppler.reshape(n, 1))
        layer.passes["Emission Time"].rect.foreach_set(emission.reshape(n, 1))
        self.end_result(result)
        self.update_stats("", f"Relativistic | {summary} | {stats['effects_summary']} | export "
                              f"{export.seconds:.2f} s, render {stats['seconds']:.2f} s")


@bpy.app.handlers.persistent
def _render_init(scene, *_args):
    from .export import suspend_subdivision
    suspend_subdivision(scene)


@bpy.app.handlers.persistent
def _render_end(*_args):
    from .export import restore_subdivision
    restore_subdivision()


_handlers = [(bpy.app.handlers.render_init, _render_init),
             (bpy.app.handlers.render_complete, _render_end),
             (bpy.app.handlers.render_cancel, _render_end),
             (bpy.app.handlers.save_pre, _render_end),
             (bpy.app.handlers.load_pre, _render_end)]


def register():
    for handlers, fn in _handlers:
        if fn not in handlers:
            handlers.append(fn)


def unregister():
    _render_end()
    for handlers, fn in _handlers:
        if fn in handlers:
            handlers.remove(fn)


classes = [RelativisticRenderEngine]
