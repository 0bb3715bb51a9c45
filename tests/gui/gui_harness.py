"""A harness for tests that run in a real Blender window, under a virtual X server (Xvfb).

A test file tests/gui/test_FILE.py holds functions `def test_NAME():`; CMake registers each as
the ctest case `gui.NAME` (labels `blender;gui`), which runs

    sh tests/gui/run_gui_test.sh LAUNCHER tests/gui/test_FILE.py NAME

The runner starts Xvfb (xvfb-run, a 1280x960 screen), gives Blender fresh, empty user config and
scripts folders (BLENDER_USER_CONFIG, BLENDER_USER_SCRIPTS), and starts the launcher with
`--factory-startup -p 0 0 1280 960 --python test_FILE.py -- NAME`: the default startup file in a
window that fills the screen, the add-on enabled, no splash screen. The test file ends with
`gui_harness.run(globals())`.

A test runs inside Blender's event loop, from a timer (bpy.app.timers), once the window is up.
It is a plain function or a generator; a generator yields whenever Blender must get on with its
work (draw the window, handle the keys pressed) before the test goes on:

    yield 0.5                       # come back in half a second
    yield                           # come back at the next tick (0.05 s)
    yield from wait_until(lambda: recording.draws() > 0, timeout=10)

When the test returns the process exits with code 0; an exception (a failed assert) prints its
traceback and exits with 1; a test still running after `timeout` seconds (run()'s argument,
120 by default) exits with 2. The exit is os._exit(), after flushing stdout and stderr: Blender
does not save anything.

The test
  test_name()                       NAME of the test_NAME running
  wait_until(predicate, timeout=10.0, interval=0.1, what=None)
                                    yields until predicate() is true; TimeoutError after
                                    `timeout` s, with what() in its message

Windows, areas and context
  window()                          the first window
  find_area(type)                   the largest area of a type ('VIEW_3D', 'PROPERTIES', ...)
  region_of(area, type='WINDOW')    one of an area's regions
  context(area=None, region_type='WINDOW')
                                    bpy.context.temp_override(...) for operators that need a
                                    window, screen, area and region
  redraw()                          tags every area of the window for a redraw
  resize_area(area, width=None, height=None)
                                    drags the area's left (width) and top (height) edges
                                    with the mouse; a generator: `yield from resize_area(...)`
  properties_editor()               the (largest) Properties editor
  show_tab(tab, area=None)          switches the Properties editor to a tab ('RENDER',
                                    'OUTPUT', 'VIEW_LAYER', 'WORLD', 'OBJECT', 'DATA',
                                    'MATERIAL', ...); the tab must exist for the active object
  set_active(obj)                   selects obj alone and makes it active
  set_shading(type, area=None)      a 3D Viewport's shading: 'WIREFRAME', 'SOLID', 'MATERIAL',
                                    'RENDERED'

Screenshots and pixels
  shots_dir()                       where screenshots go: $REL_GUI_SHOTS (the build tree's
                                    tests/gui-shots) or a temporary folder
  screenshot(name=None, area=None)  saves name.png of the area (or the whole window) there,
                                    by default named after the test; returns its path
  read_png(path)                    an image as a float array (height, width, 4), row 0 on top
  pixel_spread(path)                the standard deviation of an image's grey levels (0 for a
                                    blank image)

Keyboard and mouse (xdotool, on the DISPLAY Xvfb gives)
  mouse_to(area, fx=0.5, fy=0.5)    moves the pointer to a point of an area (fractions of its
                                    width and height from its lower left corner); keys go to
                                    the area under the pointer
  press(*keys, area=None)           presses keys as xdotool names them ('n', 'F12',
                                    'ctrl+space', 'Escape'); over `area` when given. Blender
                                    handles them after the test yields
  drag(start, end, button=1)        drags the mouse between two points of the window
                                    (Blender's window coordinates); a generator
  xdotool(*args)                    runs xdotool with these arguments

What panels draw
  record_panels(*classes)           a context manager that wraps the panels' draw(): the
                                    Recording counts draws per class and notes what each drew
                                    (properties, labels, operators, node views); see Recording

Pitfalls met: Blender handles the events that arrive while a test step runs only after it
yields, and it takes a mouse press on an edge only after it has seen the pointer there, so a
drag goes step by step. Operators that poll for the screen's active region (screen.area_move)
refuse to run from a script while the pointer is over a region. A function Blender calls for a
registered class (a panel's draw) gets as many arguments as it declares: a wrapper must declare
exactly the original's. Blender's crashes print the Python stack (faulthandler).
"""
import faulthandler
import os
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from contextlib import contextmanager

import bpy
import numpy as np

# The headless tests' harness reads images for these tests too.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "blender"))
from harness import read_image as read_png  # noqa: E402,F401 (part of this module's API)

TICK = 0.05

# A crash of Blender prints the Python stack that led to it.
faulthandler.enable()

# No splash screen over the window: Blender shows it after the --python scripts have run.
bpy.context.preferences.view.show_splash = False


_current = {"name": None}


def test_name():
    """The name of the test that is running (NAME of test_NAME)."""
    return _current["name"]


def _exit(code):
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def run(namespace, timeout=120.0):
    """Runs the test named after `--` on Blender's command line, once the window is up."""
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 1 or "test_" + argv[0] not in namespace:
        print(f"gui_harness: name one test after --, one of "
              f"{sorted(k[5:] for k in namespace if k.startswith('test_'))}", file=sys.stderr)
        _exit(1)
    name = argv[0]
    _current["name"] = name
    fn = namespace["test_" + name]

    def watchdog():
        print(f"FAIL: {name}: still running after {timeout:g} s", file=sys.stderr)
        _exit(2)

    timer = threading.Timer(timeout, watchdog)
    timer.daemon = True
    timer.start()
    state = {"ready_ticks": 0, "steps": None}

    def step():
        try:
            if state["steps"] is None:
                # The window must exist and have been drawn: wait a few ticks after it shows.
                wm = bpy.context.window_manager
                if not wm.windows or wm.windows[0].screen is None:
                    return TICK
                state["ready_ticks"] += 1
                if state["ready_ticks"] < 4:
                    redraw()
                    return 0.1
                result = fn()
                # A plain function has finished; a generator runs step by step.
                state["steps"] = result if hasattr(result, "__next__") else iter(())
            delay = next(state["steps"])
            return TICK if delay is None else max(float(delay), 0.0)
        except StopIteration:
            print(f"ok: {name}")
            _exit(0)
        except BaseException:
            traceback.print_exc()
            print(f"FAIL: {name}")
            _exit(1)
        return None

    bpy.app.timers.register(step, first_interval=0.2)


def wait_until(predicate, timeout=10.0, interval=0.1, what=None):
    """Yields until predicate() is true; raises TimeoutError after `timeout` seconds, saying
    what() when given."""
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            detail = f": {what()}" if what is not None else ""
            raise TimeoutError(f"condition not met within {timeout:g} s{detail}")
        yield interval


# Windows, areas and context.

def window():
    return bpy.context.window_manager.windows[0]


def find_area(kind, win=None):
    """The largest area of type `kind` in the window; raises LookupError if there is none."""
    win = win or window()
    areas = [a for a in win.screen.areas if a.type == kind]
    if not areas:
        raise LookupError(f"no {kind} area in screen '{win.screen.name}'")
    return max(areas, key=lambda a: a.width * a.height)


def region_of(area, kind='WINDOW'):
    return next(r for r in area.regions if r.type == kind)


def context(area=None, region_type='WINDOW', win=None):
    """A context override with a window, its screen and optionally an area and its region."""
    win = win or window()
    members = {"window": win, "screen": win.screen}
    if area is not None:
        members.update(area=area, region=region_of(area, region_type))
    return bpy.context.temp_override(**members)


def redraw(win=None):
    for area in (win or window()).screen.areas:
        area.tag_redraw()


def resize_area(area, width=None, height=None):
    """Drags the area's left edge with the mouse to make it about `width` pixels wide, and its
    top edge to make it about `height` high (within 8 pixels: Blender snaps edges), for an area
    with neighbours on those sides such as the default Properties editor. A generator:
    `yield from resize_area(...)`."""
    if width is not None and abs(width - area.width) > 8:
        y = area.y + area.height // 2
        yield from drag((area.x - 1, y), (area.x - 1 - (width - area.width), y))
        yield from wait_until(lambda: abs(area.width - width) <= 8, timeout=5,
                              what=lambda: f"area width {area.width}, not {width}")
    if height is not None and abs(height - area.height) > 8:
        x = area.x + area.width // 2
        top = area.y + area.height
        yield from drag((x, top), (x, top + height - area.height))
        yield from wait_until(lambda: abs(area.height - height) <= 8, timeout=5,
                              what=lambda: f"area height {area.height}, not {height}")
    redraw()
    return area


def properties_editor():
    return find_area('PROPERTIES')


def show_tab(tab, area=None):
    """Switches a Properties editor to a tab; raises ValueError naming the tabs it has."""
    space = (area or find_area('PROPERTIES')).spaces.active
    try:
        space.context = tab
    except TypeError:
        tabs = [i.identifier for i in space.bl_rna.properties["context"].enum_items]
        raise ValueError(f"no {tab} tab here; the editor has {tabs}") from None
    redraw()
    return space


def set_active(obj):
    layer = bpy.context.view_layer
    for other in layer.objects:
        other.select_set(False)
    obj.select_set(True)
    layer.objects.active = obj
    redraw()
    return obj


def set_shading(kind, area=None):
    space = (area or find_area('VIEW_3D')).spaces.active
    space.shading.type = kind
    redraw()
    return space


# Screenshots and pixels.

def shots_dir():
    path = os.environ.get("REL_GUI_SHOTS") or os.path.join(tempfile.gettempdir(), "gui-shots")
    os.makedirs(path, exist_ok=True)
    return path


def screenshot(name=None, area=None):
    """Saves a screenshot of an area, or of the whole window, as `name`.png (the test's name by
    default); returns its path."""
    path = os.path.join(shots_dir(), (name or test_name()) + ".png")
    if os.path.exists(path):
        os.remove(path)
    with context(area):
        if area is None:
            result = bpy.ops.screen.screenshot(filepath=path, check_existing=False)
        else:
            result = bpy.ops.screen.screenshot_area(filepath=path, check_existing=False)
    if result != {'FINISHED'} or not os.path.exists(path):
        raise RuntimeError(f"screenshot {path} failed: {result}")
    print(f"screenshot: {path}")
    return path


def pixel_spread(path):
    rgb = read_png(path)[..., :3]
    return float(np.std(rgb.mean(axis=2)))


# Keyboard and mouse.

def xdotool(*args):
    if "DISPLAY" not in os.environ:
        raise RuntimeError("no DISPLAY: run the test under Xvfb (run_gui_test.sh)")
    proc = subprocess.run(["xdotool", *map(str, args)], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=20)
    if proc.returncode != 0:
        raise RuntimeError(f"xdotool {' '.join(map(str, args))}: {proc.stdout.strip()}")
    return proc.stdout


def _screen_height():
    out = xdotool("getdisplaygeometry").split()
    return int(out[1])


def _x_point(x, y):
    """X screen coordinates of a point in window coordinates. Blender's start at the window's
    lower left corner, X's at the screen's upper left; the window fills the screen
    (-p 0 0 W H), offset by its position if it does not."""
    win = window()
    return win.x + int(x), _screen_height() - (win.y + int(y))


def _move_pointer(x, y):
    # `mousemove --sync` waits for the pointer to move, which it never does when it is there
    # already.
    here = dict(part.split(":") for part in xdotool("getmouselocation").split()[:2])
    if (int(here["x"]), int(here["y"])) != (x, y):
        xdotool("mousemove", "--sync", x, y)


def mouse_to(area, fx=0.5, fy=0.5):
    _move_pointer(*_x_point(area.x + fx * area.width, area.y + fy * area.height))


def drag(start, end, button=1):
    """Drags the mouse from one point to another (window coordinates) with a button held; a
    generator (`yield from drag(...)`): Blender must see each step in turn, as from a hand."""
    (x0, y0), (x1, y1) = _x_point(*start), _x_point(*end)
    _move_pointer(x0, y0)
    yield 0.2
    xdotool("mousedown", button)
    yield 0.2
    for f in (0.5, 1.0):
        _move_pointer(int(x0 + f * (x1 - x0)), int(y0 + f * (y1 - y0)))
        yield 0.2
    xdotool("mouseup", button)
    yield 0.2


def press(*keys, area=None):
    if area is not None:
        mouse_to(area)
    xdotool("key", "--delay", 30, *keys)


# What panels draw.

class Recording:
    """What wrapped panels drew: per panel class name, the number of draws and every layout
    call, with the property names drawn (prop, prop_search), labels (and text= overrides),
    operators and node views (node name, input name)."""

    def __init__(self):
        self.counts = {}
        self.props = {}
        self.texts = {}
        self.operators = {}
        self.node_views = {}
        self.calls = {}

    def draws(self, cls=None):
        if cls is None:
            return sum(self.counts.values())
        return self.counts.get(cls if isinstance(cls, str) else cls.__name__, 0)

    def _note(self, panel, method, args, kwargs):
        for table in (self.props, self.texts, self.operators, self.node_views, self.calls):
            table.setdefault(panel, set())
        self.calls[panel].add(method)
        if method in ("prop", "prop_search", "prop_enum", "prop_menu_enum") and len(args) > 1:
            self.props[panel].add(args[1])
        if method == "operator" and args:
            self.operators[panel].add(args[0])
        if method == "template_node_view" and len(args) > 2:
            self.node_views[panel].add((args[1].name, args[2].name))
        text = kwargs.get("text")
        if text:
            self.texts[panel].add(text)

    def drawn_props(self, cls):
        return self.props.get(cls.__name__, set())

    def drawn_texts(self, cls):
        return self.texts.get(cls.__name__, set())


class _LayoutRecorder:
    """Stands for a UILayout: forwards everything, notes each call, and wraps the sub-layouts
    it returns."""

    def __init__(self, layout, recording, panel):
        object.__setattr__(self, "_layout", layout)
        object.__setattr__(self, "_recording", recording)
        object.__setattr__(self, "_panel", panel)

    def __getattr__(self, name):
        attr = getattr(self._layout, name)
        if not callable(attr):
            return attr

        def call(*args, **kwargs):
            self._recording._note(self._panel, name, args, kwargs)
            result = attr(*args, **kwargs)
            if isinstance(result, bpy.types.UILayout):
                return _LayoutRecorder(result, self._recording, self._panel)
            return result
        return call

    def __setattr__(self, name, value):
        setattr(self._layout, name, value)


class _PanelView:
    """Stands for a panel in its draw(): its layout is recorded, the rest is the panel's."""

    def __init__(self, panel, layout):
        object.__setattr__(self, "_panel", panel)
        object.__setattr__(self, "layout", layout)

    def __getattr__(self, name):
        return getattr(self._panel, name)


def _recorded_draw(original, name, recording):
    # Blender passes as many arguments as the function declares (its code's argument count),
    # so the wrapper declares exactly draw's two: no defaults to smuggle values in.
    def draw(self, context):
        recording.counts[name] = recording.counts.get(name, 0) + 1
        return original(_PanelView(self, _LayoutRecorder(self.layout, recording, name)),
                        context)
    return draw


@contextmanager
def record_panels(*classes):
    """Wraps the draw() of these registered panel classes while the block runs; yields the
    Recording."""
    recording = Recording()
    saved = []
    for cls in classes:
        saved.append((cls, cls.__dict__.get("draw")))
        cls.draw = _recorded_draw(cls.draw, cls.__name__, recording)
    redraw()
    try:
        yield recording
    finally:
        for cls, own in saved:
            if own is None:
                del cls.draw
            else:
                cls.draw = own
