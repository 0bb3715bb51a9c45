"""The render engine: scene export in update(), rendering with the GIL released in render()
(live in the render window, in rounds of samples), and the viewport's Rendered shading."""
import time
import traceback

import bpy
import numpy as np

from . import _bridge, compat
from .export import Export, ExportError, observation_time
from .progressive import Rounds, clock
from .viewport import Session, camera_box, panorama_in_camera_view, stop_all, view_camera

DOPPLER_MODES = {"OFF": _bridge.DOPPLER_OFF, "RGB_HUE": _bridge.DOPPLER_RGB_HUE,
                 "SPECTRAL": _bridge.DOPPLER_SPECTRAL}


FILTERS = {"BOX": _bridge.FILTER_BOX, "GAUSSIAN": _bridge.FILTER_GAUSSIAN,
           "BLACKMAN_HARRIS": _bridge.FILTER_BLACKMAN_HARRIS}


def pixel_filter(scene):
    """The pixel filter Blender's Film panel offers (Cycles' setting; Blackman-Harris, its
    default, where Cycles' settings are absent)."""
    kind = getattr(getattr(scene, "cycles", None), "pixel_filter_type", "BLACKMAN_HARRIS")
    return FILTERS.get(kind, _bridge.FILTER_BLACKMAN_HARRIS)


def adaptive_settings(scene, viewport=False):
    """The bridge's adaptive sampling settings (Render or Viewport Noise Threshold)."""
    s = scene.relativistic
    on, threshold, given = (
        (s.use_preview_adaptive_sampling, s.preview_adaptive_threshold,
         s.preview_adaptive_min_samples) if viewport else
        (s.use_adaptive_sampling, s.adaptive_threshold, s.adaptive_min_samples))
    if not on or threshold <= 0.0:
        return {"adaptive_threshold": 0.0, "adaptive_min_samples": 0}
    return {"adaptive_threshold": threshold, "adaptive_min_samples": given}


def adaptive_reaches(settings, offset, samples):
    """Whether adaptive sampling can stop a pixel within samples offset .. offset + samples - 1
    and leave out samples of the range: its first check comes before the range's end."""
    first = _bridge.adaptive_first_check(settings.get("adaptive_threshold", 0.0),
                                         settings.get("adaptive_min_samples", 0))
    return first > 0 and offset + samples > first


def adaptive_note(rounds, samples):
    """What adaptive sampling spent, for the stats: '' without it."""
    mean = rounds.mean_samples()
    if mean is None:
        return ""
    return f" | noise threshold: {mean:.1f} samples per pixel of {samples}"


def render_settings(scene, export, width, height, samples, viewport=False):
    """The bridge's render settings of a scene at a resolution and sample count (with the
    viewport's adaptive sampling settings, or the render's)."""
    settings = scene.relativistic
    r = scene.render
    return {
        **adaptive_settings(scene, viewport),
        "width": width, "height": height,
        "pixel_aspect_x": r.pixel_aspect_x, "pixel_aspect_y": r.pixel_aspect_y,
        "integrator": _bridge.INTEGRATOR_PATH if settings.integrator == 'PATH'
        else _bridge.INTEGRATOR_ALBEDO,
        "samples": samples, "max_bounces": settings.max_bounces,
        "max_transparent_bounces": settings.transparent_max_bounces,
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
    }


# The denoiser's passes, as Cycles names them: (Blender's name, the bridge's buffer, channel
# letters, kind).
DENOISING_PASSES = (("Denoising Normal", "denoising_normal", "XYZ", 'VECTOR'),
                    ("Denoising Albedo", "denoising_albedo", "RGB", 'COLOR'))


def _layer_asks(view_layer, switch):
    """Whether the view layer's Relativistic settings have `switch` on (False where a layer
    has none)."""
    settings = getattr(view_layer, "relativistic", None)
    return bool(settings is not None and getattr(settings, switch))


def wants_denoising_data(view_layer):
    """Whether the view layer asks for the denoiser's passes (View Layer > Passes > Denoising
    Data)."""
    return _layer_asks(view_layer, "denoising_store_passes")


def wants_sample_count(view_layer):
    """Whether the view layer asks for the Sample Count pass."""
    return _layer_asks(view_layer, "pass_sample_count")


def stamp_samples(result, layer, offset, samples, seed, adaptive=False):
    """Records in the render's metadata (`result`: the engine's whole result, as get_result()
    gives it, not a result begun for a layer) which of the pixels' samples the layer holds,
    and whether adaptive sampling could stop pixels (then they hold different counts).
    Blender writes it into the header of an OpenEXR (and PNG) output, whatever the Metadata
    panel's switches, where `relativistic-merge` reads it to combine renders of one frame split
    by samples (docs/farm.md)."""
    for key, value in (("samples", samples), ("sample_offset", offset), ("seed", seed),
                       ("adaptive", int(adaptive))):
        result.stamp_data_add_field(f"relativistic.{layer}.{key}", str(value))


# F12 shows a new partial image about this often (seconds of work per round).
RENDER_ROUND_SECONDS = 1.0
# ... and updates its progress bar and stats about this often.
STATS_SECONDS = 0.25
# With a window, the render's worker threads run this much below Blender's own priority.
WORKER_NICE = 5
# Material and World previews: samples, and the bounces Cycles' previews use.
PREVIEW_SAMPLES = 16


class RelativisticRenderEngine(bpy.types.RenderEngine):
    bl_idname = "RELATIVISTIC"
    bl_label = "Relativistic"
    bl_use_preview = True
    bl_use_postprocess = True

    def __init__(self, *args, **kwargs):
        # Since 4.4 Blender passes the engine's own data to __init__ (3.4 passes nothing).
        super().__init__(*args, **kwargs)
        self._export = None
        self._error = None
        self._render_state = None
        self.kept = False  # this frame renders the previous frame's export (Persistent Data)
        self.moved = None  # ... with this many of its meshes placed anew (None: none looked)
        self._session = None
        self._view_export = None
        self._view_error = None
        self._view_serial = 0
        self._view_state = None
        self._texture = None
        self._texture_version = -1

    def __del__(self):
        # The engine of a viewport ends with it (Solid shading again, the area closed): its
        # render thread ends first.
        try:
            session = getattr(self, "_session", None)
        except ReferenceError:
            # 4.4+: Blender may free the engine's data before Python's object; the attributes
            # set in __init__ are still in the object's own dictionary.
            try:
                session = object.__getattribute__(self, "__dict__").get("_session")
            except (ReferenceError, AttributeError):
                session = None  # (then stop_all, at exit or unregister, ends its thread)
        if session is not None:
            session.close()

    def _export_scene(self, depsgraph):
        """(Export, None) or (None, the error's message). A final render samples animated
        objects' world-lines through this engine's frame_set."""
        try:
            return Export(depsgraph, self if depsgraph.mode == 'RENDER' else None), None
        except ExportError as e:
            return None, str(e)
        except _bridge.Error as e:
            return None, f"Scene '{depsgraph.scene.name}': {e}"

    def update(self, data, depsgraph):
        """Before each frame of a render: the scene, exported. With Persistent Data (Render >
        Performance, as Cycles honours it) a frame whose depsgraph reports nothing changed but
        the frame (the usual relativistic animation: the motion is in the velocities, and the
        observation time comes from the frame) keeps the previous frame's export, and with it
        the engine's structures; anything else exports the scene anew."""
        scene = depsgraph.scene
        state = self._scene_state(depsgraph)
        self.kept, self.moved = False, None
        if (scene.render.use_persistent_data and not self.is_preview and
                self._export is not None and self._error is None and
                state == self._render_state and self._export.world_lines is None):
            if self._only_frame_changed(depsgraph):
                self.kept = True
                return
            if self._only_moves(depsgraph):
                try:
                    moved = self._export.moves(depsgraph)
                except (ExportError, _bridge.Error):
                    moved = None  # (the full export below reports it)
                if moved is not None:
                    self.kept, self.moved = True, moved
                    return
        self._export = None
        self._export, self._error = self._export_scene(depsgraph)
        self._render_state = state

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", 'COLOR')
        if renderlayer.use_pass_z:
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", 'VALUE')
        if renderlayer.use_pass_normal:
            self.register_pass(scene, renderlayer, "Normal", 3, "XYZ", 'VECTOR')
        self.register_pass(scene, renderlayer, "Doppler", 1, "X", 'VALUE')
        self.register_pass(scene, renderlayer, "Emission Time", 1, "X", 'VALUE')
        if wants_denoising_data(renderlayer):
            for name, _key, channels, kind in DENOISING_PASSES:
                self.register_pass(scene, renderlayer, name, 3, channels, kind)
        if wants_sample_count(renderlayer):
            self.register_pass(scene, renderlayer, "Sample Count", 1, "X", 'VALUE')

    def render(self, depsgraph):
        scene = depsgraph.scene
        if self._error is None and self._export is None:
            self.update(None, depsgraph)
        if self._error is not None:
            if self.is_preview:
                return  # a thumbnail that cannot be made stays empty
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
        if r.use_border and not self.is_preview:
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
        samples = min(settings.samples, PREVIEW_SAMPLES) if self.is_preview else settings.samples
        render_settings_ = {**render_settings(scene, export, width, height, samples), **region}
        if self.is_preview:
            render_settings_["max_bounces"] = min(settings.max_bounces, 4)
        offset = 0 if self.is_preview else settings.sample_offset
        if offset:
            if adaptive_reaches(render_settings_, offset, samples):
                self.report({'ERROR'}, f"Scene '{scene.name}': Noise Threshold (adaptive "
                            f"sampling) cannot go on with a frame split by Sample Offset "
                            f"({offset}): turn it off (Render > Sampling) for split renders")
                return
            render_settings_["adaptive_threshold"] = 0.0  # (it would stop no pixel here)
        if not bpy.app.background:
            # Blender's window stays responsive (Esc, redraws) while the workers render.
            render_settings_["worker_nice"] = WORKER_NICE
        n = rw * rh
        rgba = np.empty(n * 4, np.float32)
        depth = np.empty(n, np.float32) if view_layer.use_pass_z else None
        normal = np.empty(n * 3, np.float32) if view_layer.use_pass_normal else None
        doppler = np.empty(n, np.float32)
        emission = np.empty(n, np.float32)
        # The denoiser's data are means over the samples, as the colour is (not a preview's).
        denoise = wants_denoising_data(view_layer) and not self.is_preview
        means = {key: np.empty(n * 3, np.float32) for _name, key, _channels, _kind in
                 DENOISING_PASSES} if denoise else {}

        if self.kept:
            what = "(nothing but the frame changed)" if self.moved is None else \
                f"with {self.moved} of its objects moved (the camera read again)"
            print(f"Relativistic: persistent data: frame {scene.frame_current} renders the "
                  f"scene kept from the frame before {what}")
        summary = (f"{settings.integrator.title()} | {samples} samples | "
                   f"{len(export.velocities)} motion groups | "
                   f"{export.meshes} objects"
                   f"{f' ({export.instances} instanced)' if export.instances else ''}, "
                   f"{export.triangles} triangles")
        lines = export.world_lines
        if lines is not None and lines.pieces:
            summary += (f" | {len(lines.pieces)} animated as {lines.count} pieces "
                        f"({lines.samples} evaluations, {lines.seconds:.2f} s)")
        if not self.is_preview:
            for note in export.warnings:
                # Where users look (the Info editor and the status bar), and the terminal.
                self.report({'WARNING'}, note)
                print(f"Relativistic: {note}")
        warned = f" | {len(export.warnings)} warnings (see Info)" if export.warnings else ""
        self.update_stats("", f"Relativistic | {summary}{warned} | rendering")

        # Blender places the region's pixels; each view layer renders into its own layer.
        result = self.begin_result(0, 0, rw, rh, layer=view_layer.name)
        self._result_ended = False
        passes = {"depth": depth, "normal": normal, "doppler": doppler,
                  "emission_time": emission}
        try:
            self._render_result(result, scene, export, camera, render_settings_, samples,
                                summary + warned, rgba, passes, means,
                                wants_sample_count(view_layer) and not self.is_preview)
        except Exception as e:
            # Whatever went wrong, Blender gets its result back (a result left open crashes
            # Blender 5.0) and the user an error naming the scene.
            traceback.print_exc()
            if not self._result_ended:
                self.end_result(result, cancel=True)
            self.report({'ERROR'}, f"Scene '{scene.name}': {e}")

    def _end_result(self, result, cancel=False):
        self._result_ended = True
        self.end_result(result, cancel=cancel)

    def _render_result(self, result, scene, export, camera, render_settings_, samples, summary,
                       rgba, passes, means, sample_count=False):
        """Renders into the result begun for it, showing rounds in the render window, then
        writes every pass (the Sample Count pass if asked); ends the result."""
        layer = result.layers[0]
        live = not bpy.app.background and not self.is_preview
        # With a window: rounds of samples, each shown; headless: every sample in one call.
        offset = 0 if self.is_preview else scene.relativistic.sample_offset
        rounds = Rounds(export.bridge, camera, render_settings_, samples,
                        RENDER_ROUND_SECONDS if live else None, offset=offset)

        # The render window redraws its header and image after every stats or progress
        # update: they go out a few times a second, while cancellation is asked about every
        # 20 ms (Esc stops within a fraction of a second).
        shown = {"at": 0.0}

        def progress(fraction):
            """Progress, the live stats, and whether to stop (Esc)."""
            now = time.perf_counter()
            if now - shown["at"] >= STATS_SECONDS or fraction >= 1.0:
                shown["at"] = now
                self.update_progress(fraction)
                if live and rounds.done:
                    left = rounds.remaining_seconds()
                    self.update_stats("", f"Relativistic | Sample {rounds.done}/{samples} | "
                                          f"Time {clock(now - rounds.started)} | Remaining "
                                          f"{clock(left)} | {summary}")
            return self.test_break()

        def on_round(mean, done):
            # A partial image in the render window after every round.
            if done < samples:
                compat.write_pass(layer.passes["Combined"], mean)
                self.update_result(result)

        try:
            stats = rounds.run(rgba, on_round=on_round if live else None, progress=progress,
                               passes=passes, means=means)
        except (_bridge.Error, ValueError, TypeError) as e:
            self._end_result(result, cancel=True)
            self.report({'ERROR'}, f"Scene '{scene.name}': {e}")
            return
        stamp_samples(self.get_result(), layer.name, offset, rounds.done,
                      scene.relativistic.seed,
                      adaptive_reaches(render_settings_, offset, rounds.done))
        if rounds.cancelled:
            # Esc: what was rendered stays in the render window, as Cycles leaves it.
            self._end_result(result, cancel=not rounds.done)
            return
        # What the scene called for of what was asked, and why (the engine's analysis).
        if not self.is_preview:
            print(f"Relativistic: simulated: {stats['effects_summary']}")
        passes["emission_time"] /= export.light_speed  # engine time units to seconds
        compat.write_pass(layer.passes["Combined"], rgba)
        if not self.is_preview:
            for name, key in (("Depth", "depth"), ("Normal", "normal"), ("Doppler", "doppler"),
                              ("Emission Time", "emission_time")):
                if passes[key] is not None:
                    compat.write_pass(layer.passes[name], passes[key])
            for name, key, _channels, _kind in DENOISING_PASSES:
                if key in means:
                    compat.write_pass(layer.passes[name], means[key])
            if sample_count:
                compat.write_pass(layer.passes["Sample Count"],
                                  rounds.sample_counts(rgba.size // 4))
        self._end_result(result)
        # The summary, in the log of a headless render; the render window shows it until
        # Blender writes its own line for the finished render.
        shipped = ("scene kept (persistent data" +
                   (")" if self.moved is None else f", {self.moved} moved)")) if self.kept else \
            f"export {export.seconds:.2f} s"
        spent = adaptive_note(rounds, samples)
        if not self.is_preview:
            lines = export.world_lines
            if lines is not None:
                print(f"Relativistic: frame {scene.frame_current}: world-lines: "
                      f"{len(lines.pieces)} animated objects as {lines.count} inertial pieces, "
                      f"{lines.samples} evaluations over {lines.history:.3g} s of lab time, "
                      f"{lines.seconds:.3f} s"
                      f"{', the camera animated' if lines.camera is not None else ''}")
            print(f"Relativistic: frame {scene.frame_current}: "
                  f"{'scene kept' if self.kept else f'export {export.seconds:.3f} s'}, "
                  f"before sampling {stats['prepare_seconds']:.3f} s, sampling "
                  f"{stats['sample_seconds']:.3f} s{spent}")
        self.update_stats(f"Relativistic | {summary} | {stats['effects_summary']}"
                          f"{spent} | {shipped}, render "
                          f"{rounds.seconds:.2f} s", "")

    # The viewport's Rendered shading.

    def _viewport(self):
        if self._session is None:
            self._session = Session()
        return self._session

    @staticmethod
    def _scene_state(depsgraph):
        """What an export depends on beyond the data blocks the depsgraph reports as changed:
        the scene's own settings of the engine, its camera and World, and which objects the
        view layer holds."""
        scene = depsgraph.scene
        s = scene.relativistic
        return (s.light_speed, s.reference_time, scene.camera.name if scene.camera else None,
                scene.world.name if scene.world else None,
                tuple(sorted(o.name for o in depsgraph.objects)))

    @staticmethod
    def _only_frame_changed(depsgraph):
        """Whether the depsgraph's updates leave an export as it is: only the scene itself was
        reported, with nothing of its geometry, transforms or shading (a selection, a frame
        change without animation, a render setting; the settings an export reads are
        compared apart, by _scene_state)."""
        return all(isinstance(u.id, bpy.types.Scene) and not (
            u.is_updated_geometry or u.is_updated_transform or u.is_updated_shading)
            for u in depsgraph.updates)

    @staticmethod
    def _only_moves(depsgraph):
        """Whether the depsgraph's updates can be only objects moving: objects (their
        transforms, the shading flag that comes with an animated transform) and their actions,
        but no geometry, and no other data (meshes, materials, the World, lights' data); the
        export's moves() then finds what moved, or that something else changed."""
        for u in depsgraph.updates:
            if isinstance(u.id, bpy.types.Object):
                if u.is_updated_geometry:
                    return False
            elif isinstance(u.id, bpy.types.Scene):
                if u.is_updated_geometry or u.is_updated_shading:
                    return False
            elif not isinstance(u.id, bpy.types.Action):
                return False
        return True

    def _export_still_valid(self, depsgraph, state):
        """Whether the viewport's export shows the scene as it is after this update (view_draw
        restarts the render when a setting it uses changed), and what the export read
        (`state`, as _scene_state gives it) is unchanged."""
        if self._view_export is None or state != self._view_state:
            return False
        return self._only_frame_changed(depsgraph)

    def view_update(self, context, depsgraph):
        """A change of the scene: unless it leaves the export as it is (a selection, say), the
        render in progress stops, the scene is exported anew and the next draw starts refining
        it."""
        session = self._viewport()
        state = self._scene_state(depsgraph)
        if self._export_still_valid(depsgraph, state):
            self.tag_redraw()
            return
        session.stop()
        session.key = None
        self._view_export = None
        self._view_export, self._view_error = self._export_scene(depsgraph)
        self._view_state = state
        self._view_serial += 1
        # The viewport shows animated objects at their pose of the frame, at rest: it says so.
        from .export.worldlines import may_move
        animated = sum(1 for obj in depsgraph.objects if may_move(obj.original))
        session.note = (f" | {animated} animated object{'s' if animated != 1 else ''} at "
                        "rest here (F12 follows world-lines)") if animated else ""
        self.tag_redraw()

    def view_draw(self, context, depsgraph):
        """Draws the newest image of the view; starts a new render when the view, its size or
        the frame changed (without exporting the scene again)."""
        import gpu
        from gpu_extras.presets import draw_texture_2d
        scene = depsgraph.scene
        region = context.region
        width, height = region.width, region.height
        session = self._viewport()
        export = self._view_export
        if export is None:
            if self._view_error is None:
                self.view_update(context, depsgraph)
                export = self._view_export
            if export is None:
                self.update_stats("", f"Relativistic: {self._view_error}")
                return
        # A panoramic camera in camera view: the panorama fills the camera's frame.
        box = None
        if panorama_in_camera_view(context.region_data, export.camera):
            box = camera_box(region, context.region_data, scene)
            if box is None:
                return
            width, height = box[2], box[3]
        # Viewport Pixel Size: fewer pixels rendered, drawn over the same screen area.
        shown_w, shown_h = width, height
        k = int(scene.relativistic.preview_pixel_size)
        width, height = max(width // k, 1), max(height // k, 1)
        camera, observer = view_camera(context.region_data, context.space_data, width, height,
                                       export.camera,
                                       observation_time(scene) * export.light_speed)
        samples = scene.relativistic.preview_samples
        settings = render_settings(scene, export, width, height, samples, viewport=True)
        settings["worker_nice"] = WORKER_NICE
        key = (self._view_serial, width, height, repr(sorted(camera.items())),
               repr(sorted(settings.items())))
        if key != session.key:
            session.start(key, export.bridge, camera, settings, samples)
        image = session.image()
        version = session.version
        if image is not None:
            if self._texture is None or self._texture_version != version:
                data = gpu.types.Buffer('FLOAT', image.rgba.size, image.rgba)
                self._texture = gpu.types.GPUTexture((image.width, image.height),
                                                     format='RGBA32F', data=data)
                self._texture_version = version
            gpu.state.blend_set('ALPHA_PREMULT')
            self.bind_display_space_shader(scene)
            x, y = (box[0], box[1]) if box else (0, 0)
            draw_texture_2d(self._texture, (x, y), shown_w, shown_h)
            self.unbind_display_space_shader()
            gpu.state.blend_set('NONE')
        session.drawn = version
        if session.error:
            self.update_stats("", f"Relativistic: {session.error}")
        else:
            self.update_stats("", f"Relativistic | observer: {observer}{session.note} | "
                                  f"{session.status}")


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
    stop_all()
    _render_end()
    for handlers, fn in _handlers:
        if fn in handlers:
            handlers.remove(fn)


classes = [RelativisticRenderEngine]
