"""The GUI harness itself: real key presses reach Blender, areas resize with the mouse, and
screenshots of the whole window are taken."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gui_harness as gui  # noqa: E402


def test_keys_reach_the_viewport():
    view = gui.find_area('VIEW_3D')
    space = view.spaces.active
    shown = space.show_region_ui
    # N over the 3D Viewport toggles its sidebar, as it does under a user's hand.
    gui.press("n", area=view)
    yield from gui.wait_until(lambda: space.show_region_ui != shown, timeout=10)
    gui.press("n", area=view)
    yield from gui.wait_until(lambda: space.show_region_ui == shown, timeout=10)
    gui.set_shading('WIREFRAME', view)
    assert space.shading.type == 'WIREFRAME'
    yield 0.3
    shot = gui.screenshot()
    img = gui.read_png(shot)
    win = gui.window()
    assert img.shape[:2] == (win.height, win.width), (img.shape, win.width, win.height)
    assert gui.pixel_spread(shot) > 0.02


def test_areas_resize_with_the_mouse():
    props = gui.find_area('PROPERTIES')
    before = props.width
    yield from gui.resize_area(props, width=before + 150)
    assert abs(props.width - (before + 150)) <= 8, (before, props.width)
    # An unknown tab is refused with the tabs the editor has.
    try:
        gui.show_tab('NO_SUCH_TAB', props)
    except ValueError as e:
        assert "RENDER" in str(e)
    else:
        raise AssertionError("show_tab accepted an unknown tab")


gui.run(globals())
