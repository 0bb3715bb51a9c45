"""The engine's panels in a real Blender window: the Properties editor's Render, Material,
World, Light, Camera and Object tabs with the engine selected. Each test draws a tab, records
what the engine's panels drew, and keeps a screenshot (the build tree's tests/gui-shots/)."""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gui_harness as gui  # noqa: E402

from relativistic import ui  # noqa: E402  (enabled by the launcher)

# A screenshot of panels with controls has edges and text; a blank editor is one grey.
MIN_SPREAD = 0.03


def show(tab, obj, *panels, name=None):
    """Selects obj, switches a widened Properties editor to the tab, waits until every panel
    has drawn and takes a screenshot of the editor (named after the test, or test-name).
    A generator; its value is {"rec": the Recording, "shot": the screenshot's path}."""
    bpy.context.scene.render.engine = 'RELATIVISTIC'
    if obj is not None:
        gui.set_active(obj)
    props = gui.properties_editor()
    yield from gui.resize_area(props, width=460, height=800)
    gui.show_tab(tab, props)
    out = {}
    with gui.record_panels(*panels) as rec:
        yield from gui.wait_until(lambda: all(rec.draws(p) > 0 for p in panels))
        yield 0.3  # one more redraw after the layout settled
        out["shot"] = gui.screenshot(f"{gui.test_name()}-{name}" if name else None, props)
    out["rec"] = rec
    spread = gui.pixel_spread(out["shot"])
    assert spread > MIN_SPREAD, f"{out['shot']} looks blank (spread {spread:.4f})"
    return out


def test_render_tab():
    sampling = ui.RELATIVISTIC_PT_sampling
    out = yield from show('RENDER', None, sampling, ui.RELATIVISTIC_PT_relativity,
                          ui.RELATIVISTIC_PT_film)
    rec = out["rec"]
    assert {"integrator", "samples", "preview_samples", "max_bounces", "seed",
            "use_adaptive_sampling", "adaptive_threshold", "adaptive_min_samples",
            "use_preview_adaptive_sampling", "preview_adaptive_threshold",
            "preview_adaptive_min_samples"} <= rec.drawn_props(sampling), \
        rec.drawn_props(sampling)
    assert {"Render Samples", "Viewport Samples"} <= rec.drawn_texts(sampling)
    assert {"light_speed", "doppler", "searchlight"} <= \
        rec.drawn_props(ui.RELATIVISTIC_PT_relativity)
    assert "pixel_filter_type" in rec.drawn_props(ui.RELATIVISTIC_PT_film)


def test_material_tab():
    cube = bpy.data.objects["Cube"]
    assert cube.active_material is not None and cube.active_material.use_nodes
    slots, surface = ui.RELATIVISTIC_MATERIAL_PT_context, ui.RELATIVISTIC_MATERIAL_PT_surface
    out = yield from show('MATERIAL', cube, slots, surface)
    rec = out["rec"]
    assert {"template_list", "template_ID"} <= rec.calls[slots.__name__], rec.calls
    # The Surface panel draws the nodes that feed the output's Surface (the Principled BSDF's
    # Base Color and the rest are drawn by Blender's node view).
    assert rec.node_views[surface.__name__] == {("Material Output", "Surface")}


def test_material_tab_without_nodes():
    cube = bpy.data.objects["Cube"]
    cube.active_material.use_nodes = False
    surface = ui.RELATIVISTIC_MATERIAL_PT_surface
    out = yield from show('MATERIAL', cube, surface)
    assert {"use_nodes", "diffuse_color"} <= out["rec"].drawn_props(surface)
    assert not out["rec"].node_views.get(surface.__name__)


def test_world_tab():
    world = bpy.context.scene.world
    world.use_nodes = True
    surface = ui.RELATIVISTIC_WORLD_PT_surface
    out = yield from show('WORLD', None, surface)
    assert out["rec"].node_views[surface.__name__] == {("World Output", "Surface")}
    # The node view draws the Background's Color and Strength; the engine renders them.
    background = world.node_tree.get_output_node('CYCLES').inputs["Surface"].links[0].from_node
    assert background.type == 'BACKGROUND'


def test_light_tab():
    lamp = bpy.data.objects["Light"]
    lamp.data.type = 'AREA'
    lamp.data.shape = 'RECTANGLE'
    light, beam = ui.RELATIVISTIC_LIGHT_PT_light, ui.RELATIVISTIC_LIGHT_PT_beam_shape
    out = yield from show('DATA', lamp, light, beam)
    rec = out["rec"]
    assert {"type", "color", "energy", "shape", "size", "size_y"} <= rec.drawn_props(light), \
        rec.drawn_props(light)
    assert "Power" in rec.drawn_texts(light)
    assert "spread" in rec.drawn_props(beam)


def test_light_tab_sun_and_spot():
    lamp = bpy.data.objects["Light"]
    lamp.data.type = 'SUN'
    light = ui.RELATIVISTIC_LIGHT_PT_light
    out = yield from show('DATA', lamp, light, name="sun")
    assert {"energy", "angle"} <= out["rec"].drawn_props(light)
    assert "Strength" in out["rec"].drawn_texts(light)
    lamp.data.type = 'SPOT'
    beam = ui.RELATIVISTIC_LIGHT_PT_beam_shape
    out = yield from show('DATA', lamp, light, beam, name="spot")
    assert "shadow_soft_size" in out["rec"].drawn_props(light)
    assert {"spot_size", "spot_blend", "show_cone"} <= out["rec"].drawn_props(beam)


def test_camera_tab():
    cam = bpy.data.objects["Camera"]
    cam.data.dof.use_dof = True
    dof, aperture = ui.RELATIVISTIC_CAMERA_PT_dof, ui.RELATIVISTIC_CAMERA_PT_dof_aperture
    out = yield from show('DATA', cam, dof, aperture)
    rec = out["rec"]
    assert {"focus_object", "focus_distance"} <= rec.drawn_props(dof)
    assert {"aperture_fstop", "aperture_blades", "aperture_rotation", "aperture_ratio"} <= \
        rec.drawn_props(aperture)


def test_camera_tab_panorama():
    cam = bpy.data.objects["Camera"]
    cam.data.type = 'PANO'
    cam.data.cycles.panorama_type = 'EQUIRECTANGULAR'
    pano = ui.RELATIVISTIC_CAMERA_PT_panorama
    out = yield from show('DATA', cam, pano)
    assert {"panorama_type", "latitude_min", "latitude_max", "longitude_min",
            "longitude_max"} <= out["rec"].drawn_props(pano)


def test_view_layer_tab_passes():
    passes = ui.RELATIVISTIC_PT_passes
    out = yield from show('VIEW_LAYER', None, passes)
    assert {"use_pass_z", "use_pass_normal", "denoising_store_passes"} <= \
        out["rec"].drawn_props(passes), out["rec"].drawn_props(passes)


def test_object_tab_motion():
    cube = bpy.data.objects["Cube"]
    cube["velocity"] = (0.6, 0.0, 0.0)
    motion = ui.RELATIVISTIC_PT_motion
    out = yield from show('OBJECT', cube, motion)
    assert "relativistic.remove_velocity" in out["rec"].operators[motion.__name__]


gui.run(globals())
