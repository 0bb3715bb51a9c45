"""Blender's shader nodes as the engine's closures.

A material becomes a list of closures (each with its own colour, roughness, index and texture)
plus its emission. A Mix shader keeps both sides' closures, each scaled by its share; an Add
shader keeps both whole. Nothing is merged by algebra, except closures that are the same but for
their colour, whose colours add (the engine would compute the same sum)."""
from .. import _bridge, compat

DEFAULT_COLOR = (0.8, 0.8, 0.8)
BLACK = (0.0, 0.0, 0.0)
MAX_CLOSURES = _bridge.MAX_MATERIAL_CLOSURES

DIFFUSE = _bridge.CLOSURE_DIFFUSE
PRINCIPLED_DIFFUSE = _bridge.CLOSURE_PRINCIPLED_DIFFUSE
GLOSSY = _bridge.CLOSURE_GLOSSY
GLASS = _bridge.CLOSURE_GLASS
TRANSPARENT = _bridge.CLOSURE_TRANSPARENT
TEXTURE_NONE = _bridge.TEXTURE_NONE
TEXTURE_CHECKER = _bridge.TEXTURE_CHECKER
TEXTURE_IMAGE = _bridge.TEXTURE_IMAGE


def closure(kind, color, roughness=0.0, ior=1.45, fresnel_ior=0.0, grazing=0.0,
            texture=None, layer_of=None, beneath=None, multiscatter=False, film=(0.0, 1.33)):
    """One closure as a dict. `texture`: None, ('checker', colour 2, scale) or ('image', node);
    the image node becomes a scene image when the material is added. A layer has a token
    (layer_of) that the closures beneath it hold in `beneath` (a tuple): the layer covers the
    closures right after it that hold its token (material_surface counts them, once closures
    are gathered)."""
    c = {"type": kind, "color": tuple(float(x) for x in color[:3]),
         "roughness": float(roughness), "ior": float(ior), "fresnel_ior": float(fresnel_ior),
         "grazing": float(grazing), "texture": TEXTURE_NONE, "checker_color": BLACK,
         "checker_scale": 0.0, "image_node": None, "layer": 0, "layer_of": layer_of,
         "beneath": tuple(beneath or ()), "multiscatter": int(multiscatter),
         "film_thickness": float(film[0]), "film_ior": float(film[1])}
    if texture is not None and texture[0] == 'checker':
        c.update(texture=TEXTURE_CHECKER, checker_color=tuple(texture[1][:3]),
                 checker_scale=float(texture[2]))
    elif texture is not None:
        c.update(texture=TEXTURE_IMAGE, image_node=texture[1])
    return c


def surface(closures=(), emission=BLACK, kelvin=0.0):
    return {"closures": list(closures), "emission": tuple(emission), "kelvin": kelvin}


def _input(node, name):
    """An unlinked input's value, or None when a texture or node feeds it."""
    socket = node.inputs.get(name) if node is not None else None
    if socket is None or socket.is_linked:
        return None
    return socket.default_value


def _emission_source(node, name):
    """An emission colour input as (colour, blackbody temperature or 0): an unlinked colour, or
    a Blackbody node with an unlinked temperature (its colour of luminance 1). None otherwise."""
    socket = node.inputs.get(name)
    if socket is None:
        return None
    if not socket.is_linked:
        return tuple(socket.default_value)[:3], 0.0
    src = socket.links[0].from_node
    if src.type != 'BLACKBODY' or src.inputs['Temperature'].is_linked:
        return None
    kelvin = float(src.inputs['Temperature'].default_value)
    # The engine accepts 100 K to 1e7 K; colder is black to the eye in any case.
    return ((1.0, 1.0, 1.0), min(max(kelvin, 100.0), 1e7)) if kelvin > 0.0 else (BLACK, 0.0)


def _scaled(s, f):
    """A surface with every closure and the emission weighted by f."""
    out = []
    for c in s["closures"]:
        c = dict(c)
        c["color"] = tuple(x * f for x in c["color"])
        c["checker_color"] = tuple(x * f for x in c["checker_color"])
        c["grazing"] *= f
        out.append(c)
    return surface(out, tuple(x * f for x in s["emission"]), s["kelvin"])


def _summed(a, b):
    """Both surfaces' closures; None when their emissions are of different blackbodies."""
    if a is None or b is None:
        return None
    emits_a, emits_b = any(a["emission"]), any(b["emission"])
    if emits_a and emits_b and a["kelvin"] != b["kelvin"]:
        return None  # one emission spectrum per material
    kelvin = a["kelvin"] if emits_a else b["kelvin"]
    return surface(a["closures"] + b["closures"],
                   tuple(x + y for x, y in zip(a["emission"], b["emission"])), kelvin)


def _same_but_colour(a, b):
    keys = ("type", "roughness", "ior", "fresnel_ior", "texture", "checker_scale", "multiscatter",
            "film_thickness", "film_ior")
    return all(a[k] == b[k] for k in keys) and a["image_node"] is b["image_node"] and \
        a["layer_of"] is b["layer_of"] and len(a["beneath"]) == len(b["beneath"]) and \
        all(x is y for x, y in zip(a["beneath"], b["beneath"])) and \
        (a["fresnel_ior"] > 0.0) == (b["fresnel_ior"] > 0.0)


def _gathered(closures):
    """Closures that differ only in colour added into one; the rest kept apart in order."""
    out = []
    for c in closures:
        for o in out:
            if _same_but_colour(o, c):
                o["color"] = tuple(x + y for x, y in zip(o["color"], c["color"]))
                o["checker_color"] = tuple(x + y for x, y in
                                           zip(o["checker_color"], c["checker_color"]))
                o["grazing"] += c["grazing"]
                break
        else:
            out.append(dict(c))
    return out


def _color_source(node, name):
    """A colour input as (colour, texture): an unlinked value (texture None), a Checker Texture
    on generated coordinates with unlinked inputs, or an Image Texture on the active UVs. None
    otherwise."""
    socket = node.inputs.get(name)
    if socket is None:
        return None
    if not socket.is_linked:
        return tuple(socket.default_value)[:3], None
    tex = socket.links[0].from_node
    if tex.type == 'TEX_IMAGE' and tex.image is not None and not tex.inputs['Vector'].is_linked:
        return (1.0, 1.0, 1.0), ('image', tex)
    if tex.type != 'TEX_CHECKER' or tex.inputs['Vector'].is_linked or \
            any(tex.inputs[k].is_linked for k in ('Color1', 'Color2', 'Scale')):
        return None
    return (tuple(tex.inputs['Color1'].default_value)[:3],
            ('checker', tuple(tex.inputs['Color2'].default_value)[:3],
             float(tex.inputs['Scale'].default_value)))


def shader_surface(node, notes, depth=0):
    """The engine's surface for a shader node: Principled, Diffuse, Glossy, Glass, Transparent,
    Emission, and Mix and Add of these. None when a node (or a texture feeding a colour) is not
    supported; approximations are described in `notes`."""
    if node is None or depth > 16:
        return None
    kind = node.type
    if kind == 'BSDF_PRINCIPLED':
        alpha = _input(node, 'Alpha')
        if alpha is None:
            return None
        opaque = _principled_v2(node, notes) if compat.PRINCIPLED_V2 else _principled(node, notes)
        if opaque is None or alpha >= 1.0:
            return opaque
        # Alpha below 1 mixes the surface with a transparent one, as Cycles does.
        return _summed(_scaled(opaque, alpha),
                       surface([closure(TRANSPARENT, (1.0 - alpha,) * 3)]))
    return _other_shader(node, notes, depth)


def _principled(node, notes):
    """The closures of an opaque Principled BSDF: Burley's diffuse, one GGX specular lobe
    blended by Fresnel, and glass for its transmission."""
    source = _color_source(node, 'Base Color')
    metallic, transmission = _input(node, 'Metallic'), _input(node, 'Transmission')
    emission, strength = _emission_source(node, 'Emission'), _input(node, 'Emission Strength')
    if None in (source, metallic, transmission, emission, strength):
        return None
    c, texture = source
    m, t = float(metallic), float(transmission)
    if texture is not None and (m > 0.0 or t > 0.0):
        return None  # a texture only on the diffuse closure
    emitted, kelvin = tuple(x * strength for x in emission[0]), emission[1]
    roughness = float(_input(node, 'Roughness') or 0.0)
    # What the engine's Principled BSDF leaves out, said in the log.
    for layer in ('Subsurface', 'Sheen', 'Clearcoat', 'Anisotropic', 'Transmission Roughness'):
        if (_input(node, layer) or 0.0) > 0.0:
            notes.append(f"the Principled BSDF's {layer} is not rendered")
    if t > 0.0 and any(x != 1.0 for x in c[:3]):
        notes.append("the Principled BSDF's transmission reflects tinted by its base colour")
    # One specular lobe, as Cycles' Principled BSDF has it: its colour at normal incidence runs
    # from 0.08 x Specular (tinted towards the base colour by Specular Tint) for a dielectric to
    # the base colour for a metal, and blends towards white at grazing by the Fresnel of the
    # index whose normal reflectance is 0.08 x Specular; all of it outside the transmission.
    # (With a texture for the base colour, metallic and transmission are 0, and the tint is
    # not applied.)
    spec = max(float(_input(node, 'Specular') or 0.0), 0.0)
    tint = min(max(float(_input(node, 'Specular Tint') or 0.0), 0.0), 1.0)
    lum = 0.3 * c[0] + 0.6 * c[1] + 0.1 * c[2]
    ctint = tuple(x / lum for x in c) if lum > 0.0 else (1.0, 1.0, 1.0)
    weight = 1.0 - t * (1.0 - m)
    spec0 = tuple(weight * (0.08 * spec * (1.0 - tint + k * tint) * (1.0 - m) + x * m)
                  for k, x in zip(ctint, c))
    closures = [closure(PRINCIPLED_DIFFUSE, tuple(x * (1 - m) * (1 - t) for x in c), roughness,
                        texture=texture)]
    if spec > 0.0 or m > 0.0:
        sqrt_f0 = min((0.08 * spec) ** 0.5, 0.999)
        closures.append(closure(GLOSSY, spec0, roughness, fresnel_ior=2.0 / (1.0 - sqrt_f0) - 1.0,
                                grazing=weight))
    if t * (1 - m) > 0.0:
        closures.append(closure(GLASS, tuple(x * (1 - m) * t for x in c), roughness,
                                ior=float(_input(node, 'IOR') or 1.45)))
    return surface(closures, emitted, kelvin)


def _principled_v2(node, notes):
    """The closures of an opaque Principled BSDF v2 (Blender 4.0 and later), in the order Cycles
    stacks them: a clear coat over everything, a metal (GGX, its base colour at normal incidence blending to white at
    grazing), glass for the transmission, then a dielectric specular layer (GGX with the
    Fresnel of its IOR, scaled by Specular IOR Level, tinted at normal incidence by Specular
    Tint) over a Lambertian diffuse, which receives what the layer does not reflect."""
    source = _color_source(node, 'Base Color')
    metallic, transmission = _input(node, 'Metallic'), _input(node, 'Transmission Weight')
    emission, strength = _emission_source(node, 'Emission Color'), _input(node, 'Emission Strength')
    ior, level = _input(node, 'IOR'), _input(node, 'Specular IOR Level')
    tint = _input(node, 'Specular Tint')
    if None in (source, metallic, transmission, emission, strength, ior, level, tint):
        return None
    c, texture = source
    m, t = min(max(float(metallic), 0.0), 1.0), min(max(float(transmission), 0.0), 1.0)
    if texture is not None and (m > 0.0 or t > 0.0):
        return None  # a texture only on the diffuse closure
    emitted, kelvin = tuple(x * strength for x in emission[0]), emission[1]
    roughness = float(_input(node, 'Roughness') or 0.0)
    for layer in ('Sheen Weight', 'Anisotropic', 'Diffuse Roughness'):
        if (_input(node, layer) or 0.0) > 0.0:
            notes.append(f"the Principled BSDF's {layer} is not rendered")
    # 4.2: a thin film over the dielectric specular layer (its interference colours).
    film = (max(float(_input(node, 'Thin Film Thickness') or 0.0), 0.0),
            max(float(_input(node, 'Thin Film IOR') or 1.33), 1.0))
    if film[0] > 0.0 and (m > 0.0 or t > 0.0):
        notes.append("the Principled BSDF's Thin Film is rendered on its dielectric specular "
                     "only (not on the metal or the transmission)")
    if (_input(node, 'Subsurface Weight') or 0.0) > 0.0:
        notes.append("the Principled BSDF's Subsurface Weight is rendered as diffuse reflection "
                     "(no light travels beneath the surface)")
    if m > 0.0 and any(x != 1.0 for x in tuple(tint)[:3]):
        notes.append("the Principled BSDF's metallic Specular Tint is not rendered")
    tint = tuple(min(max(float(x), 0.0), 1.0) for x in tuple(tint)[:3])
    ior = max(float(ior), 1.0)
    # The layer's reflectance at normal incidence, F0 of the IOR times twice the level (0.5
    # leaves it as the IOR gives it), and the index whose Fresnel curve starts there.
    f0 = min(((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * max(float(level), 0.0), 0.998)
    dielectric = (1.0 - m) * (1.0 - t)
    token = object()  # pairs the specular layer with the diffuse beneath it
    # Cycles' default Multiscatter GGX gives back what single scattering loses (rough metals).
    ms = getattr(node, "distribution", 'MULTI_GGX') == 'MULTI_GGX'
    closures = []
    # A clear coat over all of it: a dielectric GGX layer of the coat's IOR and roughness.
    coat = min(max(float(_input(node, 'Coat Weight') or 0.0), 0.0), 1.0)
    coat_token = object()
    if coat > 0.0:
        coat_ior = max(float(_input(node, 'Coat IOR') or 1.5), 1.0)
        coat_rough = float(_input(node, 'Coat Roughness') or 0.0)
        coat_tint = _input(node, 'Coat Tint')
        if coat_tint is None or any(x != 1.0 for x in tuple(coat_tint)[:3]):
            notes.append("the Principled BSDF's Coat Tint is not rendered")
        for linked in ('Coat Normal', 'Normal'):
            if node.inputs.get(linked) is not None and node.inputs[linked].is_linked:
                notes.append(f"the Principled BSDF's {linked} is not rendered")
        cf0 = ((coat_ior - 1.0) / (coat_ior + 1.0)) ** 2
        closures.append(closure(GLOSSY, (coat * cf0,) * 3, coat_rough, fresnel_ior=coat_ior,
                                grazing=coat, layer_of=coat_token, multiscatter=ms))
    under = (coat_token,) if coat > 0.0 else ()
    if m > 0.0:
        closures.append(closure(GLOSSY, tuple(x * m for x in c), roughness, fresnel_ior=1.5,
                                grazing=m, beneath=under, multiscatter=ms))
    if t * (1.0 - m) > 0.0:
        closures.append(closure(GLASS, tuple(x * (1 - m) * t for x in c), roughness, ior=ior,
                                beneath=under))
    if dielectric > 0.0 and f0 > 0.0:
        sqrt_f0 = f0 ** 0.5
        closures.append(closure(GLOSSY, tuple(dielectric * f0 * k for k in tint), roughness,
                                fresnel_ior=(1.0 + sqrt_f0) / (1.0 - sqrt_f0),
                                grazing=dielectric, layer_of=token, beneath=under,
                                multiscatter=ms, film=film))
    closures.append(closure(DIFFUSE, tuple(x * dielectric for x in c), texture=texture,
                            beneath=under + (token,)))
    return surface(closures, emitted, kelvin)


def _other_shader(node, notes, depth):
    """The closures of the shader nodes other than the Principled BSDF."""
    kind = node.type
    if kind == 'BSDF_DIFFUSE':
        source = _color_source(node, 'Color')
        if source is None:
            return None
        return surface([closure(DIFFUSE, source[0], texture=source[1])])
    if kind == 'BSDF_GLOSSY':
        color = _input(node, 'Color')
        if color is None:
            return None
        if node.distribution not in ('GGX', 'SHARP'):
            notes.append(f"the {node.distribution} distribution is rendered as GGX")
        roughness = 0.0 if node.distribution == 'SHARP' else float(_input(node, 'Roughness') or 0.0)
        return surface([closure(GLOSSY, tuple(color)[:3], roughness)])
    if kind == 'BSDF_GLASS':
        color, ior = _input(node, 'Color'), _input(node, 'IOR')
        if color is None or ior is None:
            return None
        roughness = 0.0 if node.distribution == 'SHARP' else float(_input(node, 'Roughness') or 0.0)
        if roughness > 0.0 and node.distribution != 'GGX':
            notes.append(f"the {node.distribution} distribution is rendered as GGX")
        return surface([closure(GLASS, tuple(color)[:3], roughness, ior=float(ior))])
    if kind == 'BSDF_TRANSPARENT':
        color = _input(node, 'Color')
        return None if color is None else surface([closure(TRANSPARENT, tuple(color)[:3])])
    if kind == 'EMISSION':
        source, strength = _emission_source(node, 'Color'), _input(node, 'Strength')
        if source is None or strength is None:
            return None
        return surface([], tuple(x * strength for x in source[0]), source[1])
    if kind in ('MIX_SHADER', 'ADD_SHADER'):
        shaders = [s for s in node.inputs if s.type == 'SHADER']
        parts = [shader_surface(s.links[0].from_node, notes, depth + 1) if s.is_linked
                 else surface() for s in shaders[:2]]
        if any(p is None for p in parts):
            return None
        if kind == 'ADD_SHADER':
            return _summed(parts[0], parts[1])
        fac = _input(node, 'Fac')
        if fac is None:
            return None
        fac = min(max(float(fac), 0.0), 1.0)
        return _summed(_scaled(parts[0], 1.0 - fac), _scaled(parts[1], fac))
    return None


def _clamped(c):
    """A closure with its colours in the engine's ranges: reflectances in [0, 1], diffuse
    colours >= 0."""
    top = float('inf') if c["type"] in (DIFFUSE, PRINCIPLED_DIFFUSE) else 1.0
    c = dict(c)
    for k in ("color", "checker_color"):
        c[k] = tuple(min(max(x, 0.0), top) for x in c[k])
    c["grazing"] = min(max(c["grazing"], 0.0), 1.0)
    c["roughness"] = min(max(c["roughness"], 0.0), 1.0)
    return c


def material_surface(mat):
    """A material's surface (a dict: closures, emission, kelvin) and a warning or None.
    Unsupported node trees fall back to the viewport colour as a diffuse surface."""
    if mat is None:
        return surface([closure(DIFFUSE, DEFAULT_COLOR)]), None
    viewport = surface([closure(DIFFUSE, tuple(mat.diffuse_color)[:3])])
    if not mat.use_nodes or mat.node_tree is None:
        return viewport, None
    out = next((n for n in mat.node_tree.nodes
                if n.type == 'OUTPUT_MATERIAL' and n.is_active_output), None)
    if out is None or not out.inputs['Surface'].is_linked:
        return viewport, None
    notes = []
    s = shader_surface(out.inputs['Surface'].links[0].from_node, notes)
    if s is not None:
        closures = [_clamped(c) for c in _gathered(s["closures"])]
        # Closures that give nothing are left out (a Mix at 0 or 1, a black lobe).
        closures = [c for c in closures if max(c["color"]) > 0.0 or max(c["checker_color"]) > 0.0
                    or (c["fresnel_ior"] > 0.0 and c["grazing"] > 0.0)]
        if len(closures) > MAX_CLOSURES:
            return viewport, (f"Material '{mat.name}': its shaders make {len(closures)} "
                              f"closures, more than the {MAX_CLOSURES} a material may have; "
                              "using the viewport colour")
        for i, c in enumerate(closures):
            covered = 0
            if c["layer_of"] is not None:
                while i + 1 + covered < len(closures) and \
                        any(t is c["layer_of"] for t in closures[i + 1 + covered]["beneath"]):
                    covered += 1
            c["layer"] = covered
        s["closures"] = closures
    if s is None:
        return viewport, (f"Material '{mat.name}': its shader nodes are not supported yet; "
                          "using the viewport colour")
    warning = f"Material '{mat.name}': {'; '.join(sorted(set(notes)))}" if notes else None
    return s, warning
