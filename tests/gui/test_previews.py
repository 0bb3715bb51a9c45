"""Material thumbnails in a real Blender window are rendered by the engine: a red material's
icon, re-rendered after a change, is red, and the engine's render() ran as a preview."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gui_harness as gui  # noqa: E402

from relativistic import engine  # noqa: E402  (enabled by the launcher)


def centre(preview):
    """The mean colour of the middle of a material's icon (the preview sphere)."""
    n = preview.icon_size[0]
    px = np.array(preview.icon_pixels_float[:], np.float32).reshape(n, n, 4)
    return px[n // 3:2 * n // 3, n // 3:2 * n // 3, :3].reshape(-1, 3).mean(axis=0)


def test_material_icon_rendered_by_the_engine():
    scene = bpy.context.scene
    scene.render.engine = 'RELATIVISTIC'
    mat = bpy.data.materials["Material"]
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.8, 0.05, 0.05,
                                                                                 1.0)
    previews = []
    original = engine.RelativisticRenderEngine.render

    def counted(self, depsgraph):
        if self.is_preview:
            previews.append((self.resolution_x, self.resolution_y))
        return original(self, depsgraph)

    engine.RelativisticRenderEngine.render = counted
    try:
        gui.set_active(bpy.data.objects["Cube"])
        gui.show_tab('MATERIAL')
        yield 0.5
        mat.preview_ensure().reload()
        gui.redraw()

        def red_icon():
            p = mat.preview
            if not previews or p is None or p.icon_size[0] == 0:
                return False
            rgb = centre(p)
            return rgb[0] > 1.4 * rgb[1]

        yield from gui.wait_until(red_icon, timeout=30, what=lambda: f"previews {previews}")
    finally:
        engine.RelativisticRenderEngine.render = original
    rgb = centre(mat.preview)
    print(f"{len(previews)} preview renders by the engine {previews}; the icon's centre {rgb}")
    assert previews and rgb[0] > 1.4 * rgb[1], (previews, rgb)


gui.run(globals())
