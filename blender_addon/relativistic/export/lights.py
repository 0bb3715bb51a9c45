"""Blender's point, spot and area lights for the engine: their type, shape, size, power and cone
as Blender gives them (the engine turns them into emitters, as Cycles interprets Blender's
units: 3.x's or 4.0's, as the running release has them)."""
import math

import numpy as np

from .. import _bridge, compat
from .motion import matrix_rows

AREA_SHAPES = {'SQUARE': _bridge.LIGHT_RECTANGLE, 'RECTANGLE': _bridge.LIGHT_RECTANGLE,
               'DISK': _bridge.LIGHT_ELLIPSE, 'ELLIPSE': _bridge.LIGHT_ELLIPSE}


def light_description(light, matrix, velocity, reference_time, notes):
    """A point, spot or area light as a dict for the bridge's add_light; None for other types.
    What the engine leaves out is described in notes."""
    area = 0.0
    if light.type == 'AREA':
        sx = light.size
        sy = light.size_y if light.shape in ('RECTANGLE', 'ELLIPSE') else light.size
        # Its world area: the shape's, scaled by the object (as the engine scales it).
        m = np.array(matrix)[:3, :3]
        area = sx * sy * (math.pi / 4.0 if light.shape in ('DISK', 'ELLIPSE') else 1.0) * \
            float(np.linalg.norm(np.cross(m[:, 0], m[:, 1])))
    color, power = compat.light_emission(light, notes, area)
    d = {"color": color, "power": power, "matrix_world": matrix_rows(matrix),
         "velocity": velocity, "reference_time": reference_time,
         "convention": compat.LIGHT_CONVENTION}
    if light.type == 'AREA':
        spread = float(getattr(light, "spread", math.pi))
        if spread < 1e-3:
            notes.append("a spread of 0 (a collimated beam) is rendered "
                         "as 0.06 degrees")
            spread = 1e-3
        d.update(type=_bridge.LIGHT_AREA, shape=AREA_SHAPES[light.shape], size_x=sx, size_y=sy,
                 spread=min(spread, math.pi))
        return d
    if light.type in ('POINT', 'SPOT'):
        d.update(type=_bridge.LIGHT_POINT, radius=float(light.shadow_soft_size))
        if light.type == 'SPOT':
            d.update(type=_bridge.LIGHT_SPOT, spot_angle=float(light.spot_size),
                     spot_blend=float(light.spot_blend))
        return d
    return None
