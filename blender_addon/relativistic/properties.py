"""Scene settings (scene.relativistic) and the per-object `velocity` custom property."""
import math

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

VELOCITY_KEY = "velocity"


class RelativisticSceneSettings(bpy.types.PropertyGroup):
    light_speed: FloatProperty(
        name="Light Speed",
        description="Speed of light in scene units per second. Smaller values make relativistic "
                    "effects visible at everyday sizes: with 10, light crosses a 10 m room in "
                    "one second",
        default=10.0, min=1e-9, soft_min=0.01, soft_max=1e9, precision=3)
    reference_time: FloatProperty(
        name="Reference Time",
        description="Lab time (seconds) at which every object, and the camera, is where its "
                    "Blender transform puts it. At other times a moving object is displaced by "
                    "velocity x light speed x (time - reference time)",
        default=0.0, precision=3, unit='TIME_ABSOLUTE')
    worldline_tolerance: FloatProperty(
        name="World-line Tolerance",
        description="How closely the inertial pieces an animated object is rendered as follow "
                    "its animation, in pixels: the largest distance between them and the "
                    "animation (its place, pose and contracted shape) as the camera sees it "
                    "directly, looser for the past seen only through bounces. Smaller is more "
                    "exact and takes more pieces, and every piece costs render time (a quarter "
                    "pixel is below what the pixel filter resolves)",
        default=0.25, min=1e-4, max=10.0, soft_min=1e-3, soft_max=1.0, precision=4, step=0.1)
    integrator: EnumProperty(
        name="Integrator",
        description="How light is gathered",
        items=[("ALBEDO", "Albedo",
                "First-hit surface colour: shows where the light that reaches the camera left "
                "each surface, without lighting"),
               ("PATH", "Path Tracing",
                "Global illumination: every bounce happens in the rest frame of the surface it "
                "leaves, so shadows and reflections show other objects where they were when the "
                "light left them")],
        default="PATH")
    samples: IntProperty(
        name="Samples",
        description="Camera samples per pixel (with Noise Threshold, the most a pixel takes); "
                    "more samples give smoother edges and less noise",
        default=16, min=1, soft_max=4096)
    sample_offset: IntProperty(
        name="Sample Offset",
        description="Renders the pixels' samples from this number on (as Cycles' Sample "
                    "Offset): renders of consecutive ranges of one frame, made on different "
                    "machines, average (weighted by their sample counts) to the render of them "
                    "all. The EXR output records each range",
        default=0, min=0, max=2**31 - 1, soft_max=1 << 24)
    preview_samples: IntProperty(
        name="Viewport Samples",
        description="Samples per pixel the viewport's Rendered shading refines to; a first "
                    "image at reduced resolution comes within a fraction of a second",
        default=32, min=1, soft_max=4096)
    use_adaptive_sampling: BoolProperty(
        name="Noise Threshold",
        description="Adaptive sampling, as Cycles': past Min Samples, every 16 samples, a "
                    "pixel whose noise is below the threshold stops (unless a pixel beside it "
                    "goes on), so the samples go where the noise is",
        default=True)
    adaptive_threshold: FloatProperty(
        name="Noise Threshold",
        description="The noise at which a pixel stops sampling, as Cycles measures it: lower "
                    "is less noise and longer renders (0.01 is Cycles' default for renders)",
        default=0.01, min=0.0, max=1.0, soft_min=0.001, precision=4, step=0.1)
    adaptive_min_samples: IntProperty(
        name="Min Samples",
        description="Samples every pixel takes before it may stop (the first check comes "
                    "at the next multiple of 16); 0: automatic, as Cycles (64 at a threshold "
                    "of 0.01, 32 at 0.1)",
        default=0, min=0, max=4096)
    use_preview_adaptive_sampling: BoolProperty(
        name="Noise Threshold",
        description="Adaptive sampling in the viewport, as for renders",
        default=True)
    preview_adaptive_threshold: FloatProperty(
        name="Noise Threshold",
        description="The viewport's noise threshold (0.1 is Cycles' default for the viewport)",
        default=0.1, min=0.0, max=1.0, soft_min=0.001, precision=4, step=0.1)
    preview_adaptive_min_samples: IntProperty(
        name="Min Samples",
        description="Samples every viewport pixel takes before it may stop; 0: automatic",
        default=0, min=0, max=4096)
    preview_pixel_size: EnumProperty(
        name="Viewport Pixel Size",
        description="The viewport renders one pixel for this many screen pixels each way: "
                    "2 renders a quarter of the pixels, four times as fast, blockier",
        items=[("1", "1x", "Every screen pixel"), ("2", "2x", "One pixel per 2 x 2"),
               ("4", "4x", "One pixel per 4 x 4"), ("8", "8x", "One pixel per 8 x 8")],
        default="1")
    max_bounces: IntProperty(
        name="Max Bounces",
        description="Longest light path for path tracing (not used by the Albedo integrator)",
        default=8, min=0, soft_max=64)
    transparent_max_bounces: IntProperty(
        name="Transparent Bounces",
        description="Most transparent surfaces (Transparent BSDFs, alpha) a path passes "
                    "straight through, counted apart from Max Bounces, as in Cycles",
        default=8, min=0, soft_max=64)
    light_sampling: BoolProperty(
        name="Light Sampling",
        description="Sample emitters directly at every bounce: each connection runs along the past "
                    "light cone of the shading point to where the (possibly moving) emitter was, "
                    "weighted against bounce sampling by multiple importance sampling. Off, paths "
                    "find lights only by bouncing: the same image, with more noise",
        default=True)
    seed: IntProperty(
        name="Seed",
        description="Seed of the sampling pattern; the same seed renders the same image",
        default=0, min=0)
    light_delay: BoolProperty(
        name="Light Delay",
        description="Light travels at the finite light speed, so each object is seen where it "
                    "was when the light left it (with Terrell rotation and aberration). Off: a "
                    "classical snapshot at the frame's time, as a non-relativistic renderer "
                    "shows it",
        default=True)
    doppler: EnumProperty(
        name="Doppler",
        description="How the colour of light changes between moving frames",
        items=[("OFF", "Off", "Colours unchanged (light delay and aberration still apply)"),
               ("RGB_HUE", "RGB Hue",
                "The original paper's approximation: each RGB channel's hue is moved along a "
                "hue-to-wavelength table by the Doppler factor and clamped to the visible range. "
                "Cheap; not physical (white never shifts as a whole)"),
               ("SPECTRAL", "Spectral",
                "Light is carried as spectra at a few wavelengths per sample and shifted at "
                "every change of frame: infrared and ultraviolet shift into view, a blackbody "
                "stays a blackbody at the shifted temperature")],
        default="SPECTRAL")
    wavelengths: IntProperty(
        name="Wavelengths",
        description="Spectral Doppler: wavelengths carried by each camera sample (hero "
                    "wavelength sampling). More wavelengths give less colour noise per sample "
                    "at a small cost",
        default=4, min=1, max=8)
    doppler_strength: FloatProperty(
        name="Doppler Strength",
        description="RGB Hue mode: the fraction of the wavelength shift applied (1 is the full "
                    "shift, 0 none); Spectral mode always shifts fully",
        default=1.0, min=0.0, soft_max=1.0)
    searchlight: BoolProperty(
        name="Searchlight",
        description="Brighten light from approaching sources and dim receding ones: radiance "
                    "changes by D^5 per wavelength with spectral Doppler (D^4 in total "
                    "otherwise), D being the Doppler factor between the frames",
        default=True)
    threads: IntProperty(
        name="Threads",
        description="Worker threads; 0 uses every core",
        default=0, min=0, soft_max=256)


def _velocity_of(obj):
    value = obj.get(VELOCITY_KEY)
    if value is None:
        return None
    try:
        v = [float(x) for x in value]
    except (TypeError, ValueError):
        return None
    return v if len(v) == 3 else None


class RELATIVISTIC_OT_add_velocity(bpy.types.Operator):
    """Give the active object a velocity (fraction of the speed of light)"""
    bl_idname = "relativistic.add_velocity"
    bl_label = "Add Velocity"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.object is not None

    def execute(self, context):
        obj = context.object
        obj[VELOCITY_KEY] = (0.0, 0.0, 0.0)
        # Soft limits and a tooltip on the custom property itself.
        ui = obj.id_properties_ui(VELOCITY_KEY)
        ui.update(min=-1.0, max=1.0, soft_min=-0.999, soft_max=0.999, precision=4,
                  subtype='XYZ',
                  description="Velocity as a fraction of the speed of light along the world "
                              "axes; its length must stay below 1")
        return {'FINISHED'}


class RELATIVISTIC_OT_remove_velocity(bpy.types.Operator):
    """Remove the active object's velocity: it is at rest in the lab frame again"""
    bl_idname = "relativistic.remove_velocity"
    bl_label = "Remove Velocity"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and VELOCITY_KEY in obj.keys()

    def execute(self, context):
        del context.object[VELOCITY_KEY]
        return {'FINISHED'}


def speed_and_gamma(obj):
    """|v|/c and the Lorentz factor of an object's velocity, or None if it has none or a bad one."""
    v = _velocity_of(obj)
    if v is None:
        return None
    speed = math.sqrt(sum(x * x for x in v))
    gamma = 1.0 / math.sqrt((1.0 - speed) * (1.0 + speed)) if speed < 1.0 else math.inf
    return speed, gamma


def _update_render_passes(self, context):
    # The compositor's Render Layers node shows the passes the engine registers.
    view_layer = getattr(context, "view_layer", None)
    if view_layer is not None:
        view_layer.update_render_passes()


class RelativisticViewLayerSettings(bpy.types.PropertyGroup):
    denoising_store_passes: BoolProperty(
        name="Denoising Data",
        description="Store the passes a denoiser reads beside the image, as Cycles writes "
                    "them: Denoising Albedo and Denoising Normal (for the compositor's Denoise "
                    "node)",
        default=False, update=_update_render_passes)
    pass_sample_count: BoolProperty(
        name="Sample Count",
        description="Store the samples each pixel took (as Cycles' Debug Sample Count, but the "
                    "count itself): where Noise Threshold spent them",
        default=False, update=_update_render_passes)


classes = [RelativisticSceneSettings, RelativisticViewLayerSettings,
           RELATIVISTIC_OT_add_velocity, RELATIVISTIC_OT_remove_velocity]


def register():
    bpy.types.Scene.relativistic = PointerProperty(
        type=RelativisticSceneSettings, name="Relativistic",
        description="Settings of the Relativistic render engine")
    bpy.types.ViewLayer.relativistic = PointerProperty(
        type=RelativisticViewLayerSettings, name="Relativistic",
        description="The view layer's settings of the Relativistic render engine")


def unregister():
    del bpy.types.ViewLayer.relativistic
    del bpy.types.Scene.relativistic
