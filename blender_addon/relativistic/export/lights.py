"""Blender's lights as the engine's emitters: point, spot and area lights as emissive meshes in
their own frames (invisible to the camera, as in Cycles)."""
import numpy as np

from .motion import matrix_rows


def _uv_sphere(radius, segments=32):
    rings = segments // 2
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    pos = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1) * radius
    idx = []
    for j in range(rings):
        for i in range(segments):
            a = j * (segments + 1) + i
            b, c = a + 1, a + segments + 1
            idx += [a, c, c + 1, a, c + 1, b]
    return pos.reshape(-1).astype(np.float32), np.asarray(idx, np.int32)


def light_mesh(light, matrix):
    """A Blender light as an emissive mesh: (positions, indices, radiance, one-sided, matrix).
    Powers follow Blender's units as Cycles interprets them: an area light of power P watts and
    world area A emits radiance P / (4 A) from its front (local -Z); a point light of radius r
    emits P / (4 pi^2 r^2) from a sphere of that radius (its intensity is then P / (4 pi) in every
    direction), corrected for the polygonal sphere's area. Returns None for light types not
    supported yet."""
    color = tuple(light.color)[:3]
    if light.type == 'AREA':
        sx = light.size
        sy = light.size_y if light.shape in ('RECTANGLE', 'ELLIPSE') else light.size
        if light.shape in ('SQUARE', 'RECTANGLE'):
            pos = np.array([[-sx / 2, -sy / 2, 0], [sx / 2, -sy / 2, 0], [sx / 2, sy / 2, 0],
                            [-sx / 2, sy / 2, 0]], np.float32).reshape(-1)
            idx = np.array([0, 2, 1, 0, 3, 2], np.int32)  # winding normal -Z: the lit side
            local_area = sx * sy
        else:
            n = 64
            ang = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
            ring = np.stack([np.cos(ang) * sx / 2, np.sin(ang) * sy / 2, np.zeros(n)], -1)
            pos = np.concatenate([[[0, 0, 0]], ring]).astype(np.float32).reshape(-1)
            idx = np.array([[0, 1 + (i + 1) % n, 1 + i] for i in range(n)], np.int32).reshape(-1)
            # The polygon's own area, so that the emitted power is exact for the mesh.
            local_area = 0.5 * n * (sx / 2) * (sy / 2) * np.sin(2.0 * np.pi / n)
        m = np.array(matrix)
        scale_area = np.linalg.norm(np.cross(m[:3, 0], m[:3, 1]))
        area = local_area * scale_area
        if not area > 0.0:
            return None
        # Cycles (Blender 3.4) gives an area light of power P and area A the radiance P / (4 A),
        # so that it emits pi/4 of its nominal power; matching Cycles is the contract.
        radiance = tuple(c * light.energy / (4.0 * area) for c in color)
        return pos, idx, radiance, True, matrix_rows(matrix)
    if light.type in ('POINT', 'SPOT'):
        r = max(light.shadow_soft_size, 1e-3)
        pos, idx = _uv_sphere(r)
        # Blender sizes a point light by its radius alone, whatever the object's scale.
        m = np.array(matrix)
        rot = m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0)
        placed = np.eye(4)
        placed[:3, :3], placed[:3, 3] = rot, m[:3, 3]
        # The emitted power P / (4 pi^2 r^2) * pi * 4 pi r^2 = P for a true sphere; the polygonal
        # sphere is a little smaller (0.992 of the area at 32 segments), so its radiance is
        # raised to emit exactly P, as the disk and ellipse area lights do.
        tri = pos.reshape(-1, 3)[idx.reshape(-1, 3)]
        mesh_area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                         axis=1).sum()
        radiance = tuple(c * light.energy / (np.pi * mesh_area) for c in color)
        # Emitting outward only: rays pass through the light, and the far side must not emit
        # a second time.
        return pos, idx, radiance, True, [tuple(row) for row in placed]
    return None


def spot_shape(light):
    """A spot light's cone for the engine: (axis in object coordinates, cos of half the cone,
    smooth), as Cycles shapes it: no light outside the cone, the cosine of the angle inside,
    faded by smoothstep over the blend."""
    cos_half = float(np.cos(0.5 * light.spot_size))
    return (0.0, 0.0, -1.0, cos_half, (1.0 - cos_half) * light.spot_blend)
