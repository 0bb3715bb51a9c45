"""Renders the motion-blur demonstration of docs/physics.md section 14: the checkered cube at
0.8c (scenes/build_scenes.py's cube_right_0.8c) through a shutter of 6 frames, with light delay
and as the classical snapshot of the same moment. Run through the launcher:

    relativistic-blender -b out/scenes/cube_right_0.8c.blend --python tools/motion_blur_demo.py -- PREFIX
"""
import bpy, sys
out = sys.argv[sys.argv.index("--") + 1]
s = bpy.context.scene
s.render.use_motion_blur = True
s.render.motion_blur_shutter = 6.0
s.relativistic.samples = 64
s.frame_set(24)
ref = s.relativistic.reference_time
for delay in (True, False):
    s.relativistic.light_delay = delay
    # The classical snapshot shows the cube where it is at t0; the light that reaches the camera
    # left 1.2 s earlier: shift the classical poses so that both show the same moment.
    s.relativistic.reference_time = ref if delay else ref + 1.2
    s.render.filepath = f"{out}_{'delay' if delay else 'classical'}.png"
    s.render.image_settings.file_format = 'PNG'
    bpy.ops.render.render(write_still=True)
