"""The World: a background colour, an equirectangular environment image, or a node program
(a rotated HDRI behind a Mapping node, a sky mixed from textures), at rest in the lab."""
from . import nodes


def world_background(scene, image_index, warnings):
    """The World's background: (colour, 1 + environment image index or 0, node program or
    None). A plain colour or an Environment Texture on default coordinates take the direct
    route; any other graph feeding the Background node becomes a node program whose colour the
    engine looks up along every direction (its `color` register). What is not supported is said
    in `warnings`."""
    world = scene.world
    if world is None:
        return (0.0, 0.0, 0.0), 0, None
    if not world.use_nodes or world.node_tree is None:
        return tuple(world.color), 0, None
    out = next((n for n in world.node_tree.nodes
                if n.type == 'OUTPUT_WORLD' and n.is_active_output), None)
    link = nodes._live_link(out.inputs['Surface']) if out is not None else None
    bg = link.from_node if link is not None else None
    if bg is None:
        return (0.0, 0.0, 0.0), 0, None
    if bg.type != 'BACKGROUND':
        warnings.append(f"World '{world.name}': a '{bg.name}' node is its surface; only a "
                        "Background node is rendered; black")
        return (0.0, 0.0, 0.0), 0, None
    color, strength = bg.inputs['Color'], bg.inputs['Strength']
    tex = nodes._live_link(color).from_node if nodes._live_link(color) is not None else None
    if nodes._live_link(strength) is None and tex is not None and tex.type == 'TEX_ENVIRONMENT' \
            and tex.image is not None and tex.projection == 'EQUIRECTANGULAR' and \
            nodes._live_link(tex.inputs['Vector']) is None and tex.interpolation == 'Linear':
        s = float(strength.default_value)
        return (s, s, s), image_index(tex) + 1, None
    notes = []
    p = nodes.Program(notes)
    value = p.scale(p.socket(color, 'vector'), p.socket(strength, 'float'))
    if notes:
        warnings.append(f"World '{world.name}': {'; '.join(sorted(set(notes)))}")
    if not isinstance(value, nodes.Reg):
        return tuple(float(x) for x in value), 0, None
    if len(p.values) > nodes._bridge.MAX_REGISTERS:
        warnings.append(f"World '{world.name}': its node graph needs {len(p.values)} registers, "
                        f"more than the {nodes._bridge.MAX_REGISTERS} a program may have; black")
        return (0.0, 0.0, 0.0), 0, None
    p.world_color = value.index
    return (1.0, 1.0, 1.0), 0, p
