"""Light is slower in glass, through Blender: falling emitting balls seen through blocks of glass
and of diamond appear where they were when their light left them, later by (n - 1) d for a
block of thickness d. Run inside headless Blender (see harness)."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import add_camera, clear_scene, render_to, shader, tmpdir  # noqa: E402


def test_falling_balls_are_seen_late_behind_glass_and_diamond():
    """Three balls falling at 0.5c side by side, behind blocks of index 1 (a control), 1.5 and
    2.42, 2 units thick along the view of an orthographic camera: each ball is seen higher by
    v (n - 1) d, the distance it fell while its light crossed the block more slowly (the blocks
    are Blender cubes: closed meshes, so media)."""
    scene = clear_scene(96, 64)
    scene.render.film_transparent = False
    scene.world = bpy.data.worlds.new("Black")
    scene.world.use_nodes = False
    scene.world.color = (0.0, 0.0, 0.0)
    s = scene.relativistic
    s.integrator, s.samples, s.max_bounces = 'PATH', 64, 8
    v, d = 0.5, 2.0
    indices = (1.0, 1.5, 2.42)
    for i, n in enumerate(indices):
        x = 3.0 * (i - 1)
        bpy.ops.mesh.primitive_cube_add(size=1.0, location=(x, 0.0, -4.0))
        block = bpy.context.object
        block.scale = (2.8, 6.0, d)
        block.data.materials.append(shader(f"Index {n}", "ShaderNodeBsdfGlass", (1, 1, 1),
                                           IOR=n, Roughness=0.0))
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(x, 0.0, -8.0), segments=32,
                                             ring_count=16)
        ball = bpy.context.object
        ball.data.materials.append(shader(f"Glow {i}", "ShaderNodeEmission", (1, 1, 1),
                                          Strength=2.0))
        ball["velocity"] = (0.0, -v, 0.0)
    # The balls are at y = 0 at reference time 0; their light reaches the camera plane 8 units
    # (and the delay) later.
    s.reference_time = -8.0 / s.light_speed
    add_camera(location=(0.0, 0.0, 0.0), ortho_scale=9.0)
    rgb = render_to(os.path.join(tmpdir(), "media.exr"))[..., :3]
    keep = os.environ.get("REL_TEST_IMAGES")
    if keep:  # for looking at it
        np.save(os.path.join(keep, "falling_balls.npy"), np.stack([rgb, rgb]))
    img = rgb.mean(axis=2)
    h, w = img.shape
    units = 9.0 / w  # per pixel
    rows = np.arange(h)[:, None]
    centres = []
    for i in range(3):
        col = img[:, i * w // 3:(i + 1) * w // 3]
        col = np.where(col > 0.05 * col.max(), col, 0.0)
        centres.append(float((col * rows).sum() / col.sum()))
    # Image rows run downwards: higher in the scene is a smaller row.
    for i, n in enumerate(indices[1:], start=1):
        lift = (centres[0] - centres[i]) * units
        predicted = v * (n - 1.0) * d
        print(f"ball behind index {n}: {lift:.4f} units higher than behind index 1, "
              f"predicted {predicted:.4f}")
        assert abs(lift - predicted) <= 0.04 * predicted, (n, lift, predicted)


if __name__ == "__main__":
    harness.run(globals())
