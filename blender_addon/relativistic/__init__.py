# Relativistic: a special-relativistic render engine for Blender.
bl_info = {
    "name": "Relativistic",
    "author": "The Relativistic developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Render Properties > Render Engine > Relativistic",
    "description": "Renders scenes whose objects move near the speed of light: light-travel "
                   "delay, Terrell rotation, aberration and Doppler shifts",
    "category": "Render",
}

if "bpy" in locals():
    import importlib
    for _module in (properties, export, engine, ui):  # noqa: F821 (reload on F8)
        importlib.reload(_module)
else:
    from . import properties, export, engine, ui

import bpy  # noqa: E402

_classes = properties.classes + engine.classes + ui.classes


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    properties.register()
    engine.register()
    ui.register()


def unregister():
    ui.unregister()
    engine.unregister()
    properties.unregister()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
