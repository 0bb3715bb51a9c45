"""The World: a background colour, or an equirectangular environment image, at rest in the lab."""


def world_background(scene, image_index, warnings):
    """The World's background: (colour times strength, 1 + environment image index or 0).
    An Environment Texture (equirectangular, default mapping) may feed the colour; image_index
    ships its image. What is not supported is said in `warnings`."""
    world = scene.world
    if world is None:
        return (0.0, 0.0, 0.0), 0
    if not world.use_nodes or world.node_tree is None:
        return tuple(world.color), 0
    bg = next((n for n in world.node_tree.nodes if n.type == 'BACKGROUND'), None)
    if bg is None or bg.inputs['Strength'].is_linked:
        warnings.append(f"World '{world.name}': its nodes are not supported; black")
        return (0.0, 0.0, 0.0), 0
    strength = bg.inputs['Strength'].default_value
    color = bg.inputs['Color']
    if not color.is_linked:
        return tuple(c * strength for c in color.default_value[:3]), 0
    tex = color.links[0].from_node
    if tex.type == 'TEX_ENVIRONMENT' and tex.image is not None and \
            tex.projection == 'EQUIRECTANGULAR' and not tex.inputs['Vector'].is_linked:
        return (strength, strength, strength), image_index(tex) + 1
    warnings.append(f"World '{world.name}': a '{tex.name}' node feeds the background; "
                         "rendered black")
    return (0.0, 0.0, 0.0), 0
