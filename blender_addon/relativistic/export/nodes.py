"""Shader node graphs as the engine's node program.

A material's value nodes (textures, maths, colour nodes, coordinates) become a flat list of
operations over a register file, which the engine runs at each hit in the surface's rest frame
(engine 0.5, rel_node_op). `Program.socket(s)` gives a shader input's value: a Python constant
when nothing varies over the surface, else a `Reg` (registers the program fills). The closures
then take what varies through bind operations. Constants are folded: a graph that computes a
constant costs nothing at render time.

What a node the program cannot evaluate feeds is its socket's default value, and a note says so."""
import math

from .. import _bridge, compat

ENUMS = _bridge.NODE_ENUMS
OP = {name: i for i, name in enumerate(ENUMS["op"])}
RAMP_SIZE = 256


def enum(kind, name):
    return ENUMS[kind].index(name)


class Reg:
    """Registers holding a float (width 1) or a vector or colour (width 3)."""
    __slots__ = ("index", "width")

    def __init__(self, index, width):
        self.index, self.width = index, width

    def __repr__(self):
        return f"Reg({self.index}, {self.width})"


def is_const(v):
    return not isinstance(v, Reg)


def luminance(c):
    return 0.2126729 * c[0] + 0.7151522 * c[1] + 0.0721750 * c[2]


def to_float(v):
    """Blender's implicit conversion to a float: a colour's luminance, a vector's mean."""
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, tuple):
        return (v[0] + v[1] + v[2]) / 3.0
    return v


class Program:
    def __init__(self, notes):
        self.notes = notes   # what is not evaluated, for the material's or World's warning
        self.values = []     # the registers' initial values
        self.ops = []        # [op, mode, ins(6), out, table, p0, p1]; table may be deferred
        self.tables = []     # float data after the registers
        self._consts = {}
        self._outputs = {}   # (node, output identifier, group path) -> value
        self._depth = 0
        self._groups = []    # the group nodes being compiled through, outermost first
        self._offset = 0     # 0: at the hit; 1, 2: at a Bump node's steps
        self.coords = set()  # the hit coordinates read (rel_coord_kind names)

    # ---- registers ----

    def alloc(self, width, init=None):
        index = len(self.values)
        self.values.extend(init if init is not None else [0.0] * width)
        return Reg(index, width)

    def const(self, v, width):
        """A register holding constant v (a float, or a tuple of three)."""
        if width == 3:
            v = v if isinstance(v, tuple) else (float(v),) * 3
            key = ("v", v)
        else:
            v = to_float(v)
            key = ("f", v)
        reg = self._consts.get(key)
        if reg is None:
            reg = self.alloc(width, list(v) if width == 3 else [v])
            self._consts[key] = reg
        return reg

    def reg(self, v, width):
        """Register index of v as a float (width 1) or a vector (3)."""
        if isinstance(v, Reg):
            if v.width == width:
                return v.index
            if width == 3:
                # A float where a vector is wanted: the same value thrice.
                return self.emit("CONVERT", enum("convert", "COMBINE"), [v, v, v], 3).index
            # A vector where a float is wanted: its mean (as Blender converts).
            return self.reg(self.mean3(v), 1)
        return self.const(v, width).index

    def emit(self, op, mode, ins, out_width, table=0, params=(0.0, 0.0), widths=None):
        """Appends an operation; ins are values (each given the width `widths` names, default
        1 for floats, 3 otherwise) and the result is the new register block."""
        regs = []
        for k, v in enumerate(ins):
            w = widths[k] if widths else (v.width if isinstance(v, Reg) else
                                          (3 if isinstance(v, tuple) else 1))
            regs.append(self.reg(v, w) if v is not None else 0)
        regs += [0] * (6 - len(regs))
        out = self.alloc(out_width)
        self.ops.append([OP[op], mode, regs, out.index, table, params[0], params[1]])
        return out

    # ---- folding arithmetic ----

    def math(self, operation, a, b=0.0, c=0.0, clamp=False):
        if is_const(a) and is_const(b) and is_const(c):
            r = const_math(operation, to_float(a), to_float(b), to_float(c))
            return min(max(r, 0.0), 1.0) if clamp else r
        if operation == "MULTIPLY" and not clamp:
            if is_const(a) and to_float(a) == 1.0:
                return b
            if is_const(b) and to_float(b) == 1.0:
                return a
        return self.emit("MATH", enum("math", operation), [a, b, c], 1,
                         params=(1.0 if clamp else 0.0, 0.0), widths=(1, 1, 1))

    def mean3(self, v):
        """The mean of a vector's three components (a float register)."""
        s = self.math("ADD", self.math("ADD", Reg(v.index, 1), Reg(v.index + 1, 1)),
                      Reg(v.index + 2, 1))
        return self.math("MULTIPLY", s, 1.0 / 3.0)

    def scale(self, v, f):
        """A colour (tuple or Reg) times a float (constant or Reg)."""
        if is_const(v) and is_const(f):
            return tuple(x * f for x in v)
        if is_const(f) and f == 1.0:
            return v
        return self.vmath("MULTIPLY", v, f if is_const(f) else self.to_vector(f))

    def to_vector(self, f):
        if is_const(f):
            return (float(f),) * 3
        return Reg(self.reg(f, 3), 3)

    def vmath(self, operation, a, b=(0.0, 0.0, 0.0), c=(0.0, 0.0, 0.0), s=1.0):
        """A Vector Math operation: its vector (a tuple or a Reg of 3), or for the operations
        giving a value, that value."""
        if not isinstance(a, Reg) and not isinstance(b, Reg) and not isinstance(c, Reg) \
                and is_const(s):
            return const_vmath(operation, vec(a), vec(b), vec(c), float(s))
        r = self.emit("VECTOR_MATH", enum("vector_math", operation), [a, b, c, s], 4,
                      widths=(3, 3, 3, 1))
        return Reg(r.index + 3, 1) if operation in VALUE_OPS else Reg(r.index, 3)

    # ---- the graph ----

    def socket(self, sock, want):
        """The value an input socket receives, as a float ('float') or a 3-tuple ('vector'),
        folded to a constant where it is one; None when the socket is missing."""
        if sock is None:
            return None
        link = _live_link(sock)
        if link is None:
            return default_of(sock, want)
        value = self.output(link.from_node, link.from_socket)
        if value is None:
            return default_of(sock, want)
        return self.convert(value, link.from_socket.type, want)

    def convert(self, v, from_type, want):
        if want == 'float':
            if isinstance(v, Reg) and v.width == 3:
                if from_type == 'RGBA':
                    return self.emit("CONVERT", enum("convert", "RGB_TO_BW"), [v], 1,
                                     widths=(3,))
                return Reg(self.reg(v, 1), 1)
            if isinstance(v, tuple):
                return luminance(v) if from_type == 'RGBA' else to_float(v)
            return v
        if isinstance(v, Reg):
            return v if v.width == 3 else Reg(self.reg(v, 3), 3)
        return vec(v)

    def output(self, node, out_socket):
        """The value of a node's output socket (a constant, a Reg, or None when not
        evaluated)."""
        key = (node, out_socket.identifier, tuple(self._groups), self._offset)
        if key in self._outputs:
            return self._outputs[key]
        if self._depth > 64:
            self.notes.append("a node graph nests too deeply; its default values are used")
            return None
        self._depth += 1
        try:
            value = compile_output(self, node, out_socket)
        finally:
            self._depth -= 1
        self._outputs[key] = value
        return value

    def coord(self, kind):
        """A hit coordinate (rel_coord_kind by name), at the hit or, while a Bump node's height
        is compiled for its steps, at the step."""
        self.coords.add(kind)
        return self.emit("COORD", enum("coord", kind), [], 3, params=(float(self._offset), 0.0))

    def note(self, text):
        self.notes.append(text)

    # ---- finishing ----

    def used(self):
        return bool(self.ops)

    def finish(self, image_index):
        """(ops as 12-tuples, data, register count); image_index ships an Image node's image
        and returns its scene index."""
        base = len(self.values)
        ops = []
        for op, mode, ins, out, table, p0, p1 in self.ops:
            if isinstance(table, tuple) and table[0] == 'image':
                table = image_index(table[1])
            elif isinstance(table, tuple) and table[0] == 'table':
                table = base + table[1]
            ops.append((op, mode, *ins, out, table, float(p0), float(p1)))
        return ops, self.values + self.tables, base

    def bind(self, closure_index, field, value):
        width = 3 if field in ("COLOR", "NORMAL", "EMISSION") else 1
        self.ops.append([OP["BIND"], enum("bind", field), [self.reg(value, width), 0, 0, 0, 0, 0],
                         0, closure_index, 0.0, 0.0])


def vec(v):
    if isinstance(v, tuple):
        return tuple(float(x) for x in v[:3])
    return (float(v),) * 3


def default_of(sock, want):
    """An unlinked socket's value as a float or a 3-tuple."""
    if not hasattr(sock, "default_value"):
        return 0.0 if want == 'float' else (0.0, 0.0, 0.0)
    v = sock.default_value
    try:
        v = tuple(v)
    except TypeError:
        v = float(v)
    if want == 'float':
        if isinstance(v, tuple):
            return luminance(v) if sock.type == 'RGBA' else to_float(v[:3])
        return v
    return vec(v)


def _live_link(sock):
    """The link feeding an input; None when unlinked, muted or invalid (reroutes are nodes,
    compiled as such)."""
    if not sock.is_linked:
        return None
    link = sock.links[0]
    if getattr(link, "is_muted", False) or not getattr(link, "is_valid", True):
        return None
    return link


def const_math(op, a, b, c):
    """Blender's Math node on constants (the engine's REL_OP_MATH in double precision)."""
    def safe_div(x, y):
        return x / y if y != 0.0 else 0.0
    fract = lambda x: x - math.floor(x)  # noqa: E731
    table = {
        "ADD": lambda: a + b, "SUBTRACT": lambda: a - b, "MULTIPLY": lambda: a * b,
        "DIVIDE": lambda: safe_div(a, b), "MULTIPLY_ADD": lambda: a * b + c,
        "POWER": lambda: 0.0 if (a < 0.0 and b != math.floor(b)) or (a == 0.0 and b < 0.0)
        else a ** b,
        "LOGARITHM": lambda: 0.0 if a <= 0.0 or b <= 0.0 else safe_div(math.log(a), math.log(b)),
        "SQRT": lambda: math.sqrt(a) if a > 0.0 else 0.0,
        "INVERSE_SQRT": lambda: 1.0 / math.sqrt(a) if a > 0.0 else 0.0,
        "ABSOLUTE": lambda: abs(a), "EXPONENT": lambda: math.exp(min(a, 80.0)),
        "MINIMUM": lambda: min(a, b), "MAXIMUM": lambda: max(a, b),
        "LESS_THAN": lambda: float(a < b), "GREATER_THAN": lambda: float(a > b),
        "SIGN": lambda: float((a > 0.0) - (a < 0.0)),
        "COMPARE": lambda: float(abs(a - b) <= max(c, 1e-5)),
        "SMOOTH_MIN": lambda: _smoothmin(a, b, c), "SMOOTH_MAX": lambda: -_smoothmin(-a, -b, c),
        "ROUND": lambda: math.floor(a + 0.5), "FLOOR": lambda: math.floor(a),
        "CEIL": lambda: math.ceil(a), "TRUNC": lambda: float(math.trunc(a)),
        "FRACT": lambda: fract(a), "MODULO": lambda: math.fmod(a, b) if b != 0.0 else 0.0,
        "FLOORED_MODULO": lambda: a - math.floor(a / b) * b if b != 0.0 else 0.0,
        "WRAP": lambda: a - (b - c) * math.floor((a - c) / (b - c)) if b != c else c,
        "SNAP": lambda: math.floor(safe_div(a, b)) * b,
        "PINGPONG": lambda: abs(fract((a - b) / (b * 2.0)) * b * 2.0 - b) if b != 0.0 else 0.0,
        "SINE": lambda: math.sin(a), "COSINE": lambda: math.cos(a),
        "TANGENT": lambda: math.tan(a),
        "ARCSINE": lambda: math.asin(min(max(a, -1.0), 1.0)),
        "ARCCOSINE": lambda: math.acos(min(max(a, -1.0), 1.0)),
        "ARCTANGENT": lambda: math.atan(a), "ARCTAN2": lambda: math.atan2(a, b),
        "SINH": lambda: math.sinh(min(max(a, -80.0), 80.0)),
        "COSH": lambda: math.cosh(min(max(a, -80.0), 80.0)), "TANH": lambda: math.tanh(a),
        "RADIANS": lambda: math.radians(a), "DEGREES": lambda: math.degrees(a),
    }
    try:
        r = float(table[op]())
    except (OverflowError, ValueError, ZeroDivisionError):
        r = 0.0
    return r if math.isfinite(r) else 0.0


def _smoothmin(a, b, k):
    if k != 0.0:
        h = max(k - abs(a - b), 0.0) / k
        return min(a, b) - h * h * h * k / 6.0
    return min(a, b)


def const_vmath(op, a, b, c, s):
    """Blender's Vector Math node on constants: (vector, value)."""
    def dot(x, y):
        return sum(p * q for p, q in zip(x, y))

    def norm(x):
        n = math.sqrt(dot(x, x))
        return tuple(p / n for p in x) if n != 0.0 else (0.0, 0.0, 0.0)
    z = (0.0, 0.0, 0.0)
    if op == "CROSS_PRODUCT":
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    if op == "DOT_PRODUCT":
        return dot(a, b)
    if op == "LENGTH":
        return math.sqrt(dot(a, a))
    if op == "DISTANCE":
        return math.sqrt(sum((p - q) ** 2 for p, q in zip(a, b)))
    if op == "NORMALIZE":
        return norm(a)
    if op == "SCALE":
        return tuple(p * s for p in a)
    if op == "PROJECT":
        n = dot(b, b)
        return tuple(q * dot(a, b) / n for q in b) if n != 0.0 else z
    if op == "REFLECT":
        n = norm(b)
        d = dot(n, a)
        return tuple(p - 2.0 * d * q for p, q in zip(a, n))
    if op == "REFRACT":
        n = norm(b)
        d = dot(n, a)
        k = 1.0 - s * s * (1.0 - d * d)
        return tuple(s * p - (s * d + math.sqrt(k)) * q for p, q in zip(a, n)) if k >= 0 else z
    if op == "FACEFORWARD":
        f = 1.0 if dot(c, b) < 0.0 else -1.0
        return tuple(f * p for p in a)
    per = {
        "ADD": lambda x, y, w: x + y, "SUBTRACT": lambda x, y, w: x - y,
        "MULTIPLY": lambda x, y, w: x * y, "DIVIDE": lambda x, y, w: x / y if y != 0.0 else 0.0,
        "MULTIPLY_ADD": lambda x, y, w: x * y + w, "ABSOLUTE": lambda x, y, w: abs(x),
        "MINIMUM": lambda x, y, w: min(x, y), "MAXIMUM": lambda x, y, w: max(x, y),
        "FLOOR": lambda x, y, w: math.floor(x), "CEIL": lambda x, y, w: math.ceil(x),
        "FRACTION": lambda x, y, w: x - math.floor(x),
        "MODULO": lambda x, y, w: math.fmod(x, y) if y != 0.0 else 0.0,
        "WRAP": lambda x, y, w: x - (y - w) * math.floor((x - w) / (y - w)) if y != w else w,
        "SNAP": lambda x, y, w: math.floor(x / y) * y if y != 0.0 else 0.0,
        "SINE": lambda x, y, w: math.sin(x), "COSINE": lambda x, y, w: math.cos(x),
        "TANGENT": lambda x, y, w: math.tan(x),
    }
    f = per[op]
    return tuple(float(f(x, y, w)) for x, y, w in zip(a, b, c))


VALUE_OPS = {"DOT_PRODUCT", "LENGTH", "DISTANCE"}


def compile_output(p, node, out):
    """The value of `out` of `node`, compiling what feeds it; None for what is not evaluated
    (with a note)."""
    kind = node.type
    if getattr(node, "mute", False):
        for link in getattr(node, "internal_links", ()):
            if link.to_socket == out:
                return p.socket(link.from_socket, 'float' if out.type == 'VALUE' else 'vector')
        return None
    fn = COMPILERS.get(kind)
    if fn is None:
        p.note(f"the {node.bl_label if hasattr(node, 'bl_label') else kind} node "
               f"'{node.name}' is not evaluated; its output's consumers use their default "
               "values")
        return None
    return fn(p, node, out)


def _in(node, *names):
    """The first input socket of the node named (or identified) by one of names, enabled."""
    for name in names:
        for s in node.inputs:
            if (s.identifier == name or s.name == name) and getattr(s, "enabled", True):
                return s
    return None


def f_in(p, node, *names):
    return p.socket(_in(node, *names), 'float')


def v_in(p, node, *names):
    return p.socket(_in(node, *names), 'vector')


def texture_vector(p, node, default="GENERATED"):
    """A texture's Vector input: what feeds it, or the coordinates Cycles uses by default."""
    sock = _in(node, "Vector")
    if sock is not None and _live_link(sock) is not None:
        return p.socket(sock, 'vector')
    return p.coord(default)


def _value(p, node, out):
    return float(node.outputs[0].default_value)


def _rgb(p, node, out):
    return vec(tuple(node.outputs[0].default_value))


def _reroute(p, node, out):
    sock = node.inputs[0]
    return p.socket(sock, 'float' if out.type == 'VALUE' else 'vector')


COORD_OUTPUTS = {"Generated": "GENERATED", "UV": "UV", "Object": "OBJECT", "Normal": "NORMAL",
                 "Reflection": "REFLECTION", "Camera": "CAMERA", "Window": "WINDOW"}


def _tex_coord(p, node, out):
    kind = COORD_OUTPUTS.get(out.identifier)
    if kind is None:
        p.note(f"the Texture Coordinate node's {out.identifier} output is not evaluated")
        return None
    if kind == "OBJECT" and getattr(node, "object", None) is not None:
        p.note("the Texture Coordinate node's Object output is taken in the surface's own "
               "object, not in another object's")
    return p.coord(kind)


def _uvmap(p, node, out):
    if getattr(node, "uv_map", ""):
        p.note(f"the UV Map node's map '{node.uv_map}' is read as the active render UV map")
    return p.coord("UV")


GEOMETRY_OUTPUTS = {"Position": "POSITION", "Normal": "WORLD_NORMAL",
                    "True Normal": "TRUE_NORMAL", "Incoming": "INCOMING",
                    "Backfacing": "BACKFACING"}


def _geometry(p, node, out):
    kind = GEOMETRY_OUTPUTS.get(out.identifier)
    if kind is None:
        p.note(f"the Geometry node's {out.identifier} output is not evaluated")
        return None
    r = p.coord(kind)
    return Reg(r.index, 1) if kind == "BACKFACING" else r


def euler_matrix(e):
    """Blender's XYZ Euler rotation Rz Ry Rx as nine floats, row by row."""
    cx, cy, cz = (math.cos(a) for a in e)
    sx, sy, sz = (math.sin(a) for a in e)
    return [cy * cz, sy * sx * cz - cx * sz, sy * cx * cz + sx * sz,
            cy * sz, sy * sx * sz + cx * cz, sy * cx * sz - sx * cz,
            -sy, cy * sx, cy * cx]


def _mapping(p, node, out):
    kind = node.vector_type
    v = v_in(p, node, "Vector")
    loc = v_in(p, node, "Location") if kind in ("POINT", "TEXTURE") else (0.0, 0.0, 0.0)
    rot, sc = v_in(p, node, "Rotation"), v_in(p, node, "Scale")
    mode, width = enum("mapping", kind), 3
    if not isinstance(rot, Reg):
        # A constant rotation travels as its matrix: no sines and cosines at each hit.
        rot, mode, width = p.alloc(9, euler_matrix(rot)), mode | 16, 9
    return p.emit("MAPPING", mode, [v, loc or (0.0,) * 3, rot, sc], 3, widths=(3, 3, width, 3))


def _math(p, node, out):
    a = f_in(p, node, "Value")
    socks = [s for s in node.inputs if s.type == 'VALUE']
    b = p.socket(socks[1], 'float') if len(socks) > 1 else 0.0
    c = p.socket(socks[2], 'float') if len(socks) > 2 else 0.0
    return p.math(node.operation, a, b, c, clamp=node.use_clamp)


def _vector_math(p, node, out):
    socks = [s for s in node.inputs if s.type == 'VECTOR']
    a = p.socket(socks[0], 'vector')
    b = p.socket(socks[1], 'vector') if len(socks) > 1 else (0.0,) * 3
    c = p.socket(socks[2], 'vector') if len(socks) > 2 else (0.0,) * 3
    s = f_in(p, node, "Scale")
    s = 1.0 if s is None else s
    r = p.vmath(node.operation, a, b, c, s)
    if isinstance(r, tuple) or (isinstance(r, Reg) and r.width == 3):
        vector, value = r, 0.0
    else:
        vector, value = (0.0, 0.0, 0.0), r
    return value if out.identifier == "Value" else vector


def _mix_rgb(p, node, out):
    """The legacy MixRGB node: factor clamped, the result clamped when asked."""
    fac = f_in(p, node, "Fac")
    a, b = v_in(p, node, "Color1"), v_in(p, node, "Color2")
    return mix_colour(p, node.blend_type, fac, a, b, node.use_clamp, True)


def mix_colour(p, blend_type, fac, a, b, clamp_result, clamp_factor):
    if is_const(fac) and is_const(a) and is_const(b) and blend_type == 'MIX':
        t = min(max(fac, 0.0), 1.0) if clamp_factor else fac
        r = tuple((1.0 - t) * x + t * y for x, y in zip(a, b))
        return tuple(min(max(x, 0.0), 1.0) for x in r) if clamp_result else r
    if blend_type not in ENUMS["blend"]:
        p.note(f"the Mix blend mode {blend_type} is not evaluated; Mix used")
        blend_type = 'MIX'
    return p.emit("MIX", enum("blend", blend_type), [fac, a, b], 3,
                  params=(1.0 if clamp_result else 0.0, 1.0 if clamp_factor else 0.0),
                  widths=(1, 3, 3))


def _mix(p, node, out):
    """The Mix node (Blender 3.4 on): floats, vectors or colours."""
    dt = node.data_type
    if dt == 'RGBA':
        fac = f_in(p, node, "Factor_Float", "Factor")
        a, b = v_in(p, node, "A_Color"), v_in(p, node, "B_Color")
        return mix_colour(p, node.blend_type, fac, a, b, node.clamp_result, node.clamp_factor)
    if dt == 'FLOAT':
        fac = f_in(p, node, "Factor_Float", "Factor")
        a, b = f_in(p, node, "A_Float"), f_in(p, node, "B_Float")
        t = p.math("MULTIPLY", fac, 1.0, clamp=True) if node.clamp_factor else fac
        return p.math("MULTIPLY_ADD", p.math("SUBTRACT", b, a), t, a)
    if dt == 'VECTOR':
        uniform = getattr(node, "factor_mode", 'UNIFORM') == 'UNIFORM'
        fac = f_in(p, node, "Factor_Float") if uniform else v_in(p, node, "Factor_Vector")
        a, b = v_in(p, node, "A_Vector"), v_in(p, node, "B_Vector")
        if is_const(fac) and is_const(a) and is_const(b):
            ff = vec(fac)
            if node.clamp_factor:
                ff = tuple(min(max(x, 0.0), 1.0) for x in ff)
            return tuple(x + (y - x) * t for x, y, t in zip(a, b, ff))
        return p.emit("MIX_VECTOR", 0 if uniform else 1, [fac, a, b], 3,
                      params=(0.0, 1.0 if node.clamp_factor else 0.0),
                      widths=(1 if uniform else 3, 3, 3))
    p.note(f"the Mix node of {dt} is not evaluated")
    return None


def _image(p, node, out):
    img = node.image
    if img is None:
        # Cycles renders a missing image as magenta, alpha 1... a node without an image: black.
        return 0.0 if out.identifier == "Alpha" else (0.0, 0.0, 0.0)
    if node.projection != 'FLAT':
        p.note(f"the Image Texture '{node.name}' is projected {node.projection.lower()}; "
               "rendered flat")
    if img.source in ('SEQUENCE', 'MOVIE', 'TILED'):
        p.note(f"the image '{img.name}' is a {img.source.lower()}; its first image is used")
    uv = texture_vector(p, node, "UV")
    interp = node.interpolation if node.interpolation in ENUMS["interpolation"] else 'Cubic'
    ext = getattr(node, "extension", 'REPEAT')
    ext = ext if ext in ENUMS["extension"] else 'REPEAT'
    mode = enum("interpolation", interp) | (enum("extension", ext) << 4)
    alpha_used = any(_live_to(link) for link in node.outputs["Alpha"].links)
    unassociate = alpha_used and img.colorspace_settings.name != 'Non-Color' and \
        img.alpha_mode not in ('CHANNEL_PACKED', 'NONE')
    r = p.emit("IMAGE", mode, [uv], 4, table=('image', node),
               params=(1.0 if unassociate else 0.0, 0.0), widths=(3,))
    return Reg(r.index + 3, 1) if out.identifier == "Alpha" else Reg(r.index, 3)


def _live_to(link):
    return not getattr(link, "is_muted", False)


def _environment(p, node, out):
    """The Environment Texture: an equirectangular image along a direction (in the World, the
    direction looked along)."""
    img = node.image
    if img is None:
        return 0.0 if out.identifier == "Alpha" else (0.0, 0.0, 0.0)
    if node.projection != 'EQUIRECTANGULAR':
        p.note(f"the Environment Texture '{node.name}' is projected {node.projection.lower()}; "
               "rendered equirectangular")
    v = texture_vector(p, node, "GENERATED")
    interp = node.interpolation if node.interpolation in ENUMS["interpolation"] else 'Cubic'
    mode = enum("interpolation", interp) | (enum("extension", "REPEAT") << 4)
    r = p.emit("ENVIRONMENT", mode, [v], 4, table=('image', node), widths=(3,))
    return Reg(r.index + 3, 1) if out.identifier == "Alpha" else Reg(r.index, 3)


def _checker(p, node, out):
    v = texture_vector(p, node)
    c1, c2 = v_in(p, node, "Color1"), v_in(p, node, "Color2")
    s = f_in(p, node, "Scale")
    r = p.emit("CHECKER", 0, [v, c1, c2, s], 4, widths=(3, 3, 3, 1))
    return Reg(r.index + 3, 1) if out.identifier == "Fac" else Reg(r.index, 3)


def _gradient(p, node, out):
    v = texture_vector(p, node)
    r = p.emit("GRADIENT", enum("gradient", node.gradient_type), [v], 4, widths=(3,))
    return Reg(r.index + 3, 1) if out.identifier == "Fac" else Reg(r.index, 3)


def _noise(p, node, out):
    dims = getattr(node, "noise_dimensions", '3D')
    if dims != '3D':
        p.note(f"the Noise Texture '{node.name}' is {dims}; rendered in 3D")
    ntype = getattr(node, "noise_type", 'FBM')
    if ntype != 'FBM':
        p.note(f"the Noise Texture '{node.name}' of type {ntype} is rendered as fBM")
    v = texture_vector(p, node)
    lac = f_in(p, node, "Lacunarity")
    new = lac is not None  # Blender 4.x: lacunarity, normalize, roughness above 1
    normalize = getattr(node, "normalize", True)
    ins = [v, f_in(p, node, "Scale"), f_in(p, node, "Detail"), f_in(p, node, "Roughness"),
           f_in(p, node, "Distortion"), 2.0 if lac is None else lac]
    color = any(_live_to(link) for link in node.outputs["Color"].links)
    r = p.emit("NOISE", 1 if new else 0, ins, 4,
               params=(1.0 if normalize else 0.0, 1.0 if color else 0.0),
               widths=(3, 1, 1, 1, 1, 1))
    return Reg(r.index, 1) if out.identifier == "Fac" else Reg(r.index + 1, 3)


def _voronoi(p, node, out):
    dims = getattr(node, "voronoi_dimensions", '3D')
    if dims != '3D':
        p.note(f"the Voronoi Texture '{node.name}' is {dims}; rendered in 3D")
    if node.feature != 'F1':
        p.note(f"the Voronoi Texture '{node.name}' feature {node.feature} is rendered as F1")
    detail = f_in(p, node, "Detail")
    if detail is not None and (not is_const(detail) or detail > 0.0):
        p.note(f"the Voronoi Texture '{node.name}''s Detail is not rendered")
    v = texture_vector(p, node)
    ins = [v, f_in(p, node, "Scale"), f_in(p, node, "Exponent") or 1.0,
           f_in(p, node, "Randomness")]
    mode = enum("metric", node.distance) | ((1 if compat.VORONOI_PCG else 0) << 4)
    r = p.emit("VORONOI", mode, ins, 7, widths=(3, 1, 1, 1))
    if out.identifier == "Distance":
        return Reg(r.index, 1)
    if out.identifier == "Color":
        return Reg(r.index + 1, 3)
    if out.identifier == "Position":
        return Reg(r.index + 4, 3)
    p.note(f"the Voronoi Texture's {out.identifier} output is not evaluated")
    return None


def _ramp(p, node, out):
    ramp = node.color_ramp
    fac = f_in(p, node, "Fac")
    interpolate = ramp.interpolation != 'CONSTANT'
    table = []
    for i in range(RAMP_SIZE):
        table.extend(float(x) for x in ramp.evaluate(i / (RAMP_SIZE - 1)))
    if is_const(fac):
        f = min(max(fac, 0.0), 1.0) * (RAMP_SIZE - 1)
        i = min(int(f), RAMP_SIZE - 1)
        t = f - i
        e = table[4 * i:4 * i + 4]
        if interpolate and t > 0.0 and i + 1 < RAMP_SIZE:
            e = [(1 - t) * x + t * y for x, y in zip(e, table[4 * i + 4:4 * i + 8])]
        return e[3] if out.identifier == "Alpha" else tuple(e[:3])
    offset = len(p.tables)
    p.tables.extend(table)
    r = p.emit("RAMP", RAMP_SIZE, [fac], 4, table=('table', offset),
               params=(1.0 if interpolate else 0.0, 0.0), widths=(1,))
    return Reg(r.index + 3, 1) if out.identifier == "Alpha" else Reg(r.index, 3)


def _curves(p, node, out):
    mapping = node.mapping
    mapping.initialize()
    curves = mapping.curves
    lo = min(min(pt.location[0] for pt in c.points) for c in curves)
    hi = max(max(pt.location[0] for pt in c.points) for c in curves)
    if not hi > lo:
        lo, hi = 0.0, 1.0
    table = []
    for i in range(RAMP_SIZE):
        t = lo + (hi - lo) * i / (RAMP_SIZE - 1)
        for k in range(3):
            table.append(float(mapping.evaluate(curves[k], mapping.evaluate(curves[3], t))))
    fac = f_in(p, node, "Fac")
    color = v_in(p, node, "Color")
    offset = len(p.tables)
    p.tables.extend(table)
    extrapolate = 1 if mapping.extend == 'EXTRAPOLATED' else 0
    return p.emit("CURVES", RAMP_SIZE | (extrapolate << 16), [fac, color], 3,
                  table=('table', offset), params=(lo, hi), widths=(1, 3))


def _invert(p, node, out):
    return p.emit("COLOR", enum("color", "INVERT"), [v_in(p, node, "Color"), f_in(p, node, "Fac")],
                  3, widths=(3, 1))


def _hsv(p, node, out):
    ins = [v_in(p, node, "Color"), f_in(p, node, "Fac"), f_in(p, node, "Hue"),
           f_in(p, node, "Saturation"), f_in(p, node, "Value")]
    return p.emit("COLOR", enum("color", "HSV"), ins, 3, widths=(3, 1, 1, 1, 1))


def _bright(p, node, out):
    ins = [v_in(p, node, "Color"), 0.0, f_in(p, node, "Bright"), f_in(p, node, "Contrast")]
    return p.emit("COLOR", enum("color", "BRIGHT_CONTRAST"), ins, 3, widths=(3, 1, 1, 1))


def _gamma(p, node, out):
    ins = [v_in(p, node, "Color"), 0.0, f_in(p, node, "Gamma")]
    return p.emit("COLOR", enum("color", "GAMMA"), ins, 3, widths=(3, 1, 1))


def _rgb_to_bw(p, node, out):
    c = v_in(p, node, "Color")
    if is_const(c):
        return luminance(c)
    return p.emit("CONVERT", enum("convert", "RGB_TO_BW"), [c], 1, widths=(3,))


def _component(v, k):
    return v[k] if isinstance(v, tuple) else Reg(v.index + k, 1)


SEPARATE_NAMES = (("R", "G", "B"), ("X", "Y", "Z"), ("H", "S", "V"), ("Red", "Green", "Blue"),
                  ("Hue", "Saturation", "Value"), ("Hue", "Saturation", "Lightness"))


def _separate(p, node, out, convert=None):
    key = "Color" if node.type in ('SEPRGB', 'SEPHSV', 'SEPARATE_COLOR') else "Vector"
    if node.type == 'SEPRGB':
        key = "Image"
    v = v_in(p, node, key)
    if convert is None and node.type == 'SEPARATE_COLOR' and node.mode != 'RGB':
        convert = "RGB_TO_" + node.mode
    if convert:
        v = p.emit("CONVERT", enum("convert", convert), [v], 3, widths=(3,))
    for names in SEPARATE_NAMES:
        if out.identifier in names:
            return _component(v, names.index(out.identifier))
    return None


def _combine(p, node, out, convert=None):
    socks = [s for s in node.inputs if s.type == 'VALUE']
    vals = [p.socket(s, 'float') for s in socks[:3]]
    if convert is None and node.type == 'COMBINE_COLOR' and node.mode != 'RGB':
        convert = node.mode + "_TO_RGB"
    v = tuple(vals) if all(is_const(x) for x in vals) else \
        p.emit("CONVERT", enum("convert", "COMBINE"), vals, 3, widths=(1, 1, 1))
    if convert:
        v = p.emit("CONVERT", enum("convert", convert), [v], 3, widths=(3,))
    return v


def _map_range(p, node, out):
    dt = getattr(node, "data_type", 'FLOAT')
    kind = node.interpolation_type
    if dt != 'FLOAT':
        # Per component, each through the float operation.
        names = ("Vector", "From_Min_FLOAT3", "From_Max_FLOAT3", "To_Min_FLOAT3",
                 "To_Max_FLOAT3", "Steps_FLOAT3")
        vs = [v_in(p, node, n) for n in names]
        comps = []
        for k in range(3):
            comps.append(p.emit("MAP_RANGE", enum("map_range", kind),
                                [_component(v, k) for v in vs], 1,
                                params=(1.0 if node.clamp else 0.0, 0.0)))
        return p.emit("CONVERT", enum("convert", "COMBINE"), comps, 3, widths=(1, 1, 1))
    names = ("Value", "From Min", "From Max", "To Min", "To Max", "Steps")
    vs = [f_in(p, node, n) for n in names]
    vs = [0.0 if v is None else v for v in vs]
    return p.emit("MAP_RANGE", enum("map_range", kind), vs, 1,
                  params=(1.0 if node.clamp else 0.0, 0.0))


def _clamp(p, node, out):
    vs = [f_in(p, node, n) for n in ("Value", "Min", "Max")]
    if all(is_const(v) for v in vs):
        lo, hi = vs[1], vs[2]
        if node.clamp_type == 'RANGE' and lo > hi:
            lo, hi = hi, lo
        return min(max(vs[0], lo), hi)
    return p.emit("CLAMP", 1 if node.clamp_type == 'RANGE' else 0, vs, 1)


def _normal_or_shading(p, node):
    sock = _in(node, "Normal")
    if sock is not None and _live_link(sock) is not None:
        return p.socket(sock, 'vector')
    return p.coord("WORLD_NORMAL")


def _fresnel(p, node, out):
    return p.emit("FRESNEL", 0, [f_in(p, node, "IOR"), _normal_or_shading(p, node)], 1,
                  widths=(1, 3))


def _layer_weight(p, node, out):
    r = p.emit("LAYER_WEIGHT", 0, [f_in(p, node, "Blend"), _normal_or_shading(p, node)], 2,
               widths=(1, 3))
    return Reg(r.index + (1 if out.identifier == "Facing" else 0), 1)


def _normal_map(p, node, out):
    if getattr(node, "uv_map", ""):
        p.note(f"the Normal Map node's UV map '{node.uv_map}' is read as the active render UV "
               "map's tangents")
    space = node.space if node.space in ENUMS["normal_space"] else 'TANGENT'
    mode = enum("normal_space", space) | (16 if compat.NORMAL_MAP_TANGENT_STRENGTH else 0)
    return p.emit("NORMAL_MAP", mode,
                  [v_in(p, node, "Color"), f_in(p, node, "Strength")], 3, widths=(3, 1))


WAVE_DIRECTIONS = {'X': 0, 'Y': 1, 'Z': 2, 'DIAGONAL': 3, 'SPHERICAL': 3}
WAVE_PROFILES = {'SIN': 0, 'SAW': 1, 'TRI': 2}


def _wave(p, node, out):
    rings = node.wave_type == 'RINGS'
    direction = node.rings_direction if rings else node.bands_direction
    mode = (1 if rings else 0) | (WAVE_DIRECTIONS[direction] << 4) | \
        (WAVE_PROFILES[node.wave_profile] << 8)
    phase = f_in(p, node, "Phase Offset")
    if not is_const(phase):
        p.note(f"the Wave Texture '{node.name}''s Phase Offset varies, which is not rendered; "
               "its default is used")
        phase = nodes_default(node, "Phase Offset")
    ins = [texture_vector(p, node), f_in(p, node, "Scale"), f_in(p, node, "Distortion"),
           f_in(p, node, "Detail"), f_in(p, node, "Detail Scale"),
           f_in(p, node, "Detail Roughness")]
    r = p.emit("WAVE", mode, ins, 1, params=(float(phase or 0.0), 0.0))
    return r if out.identifier == "Fac" else Reg(p.reg(r, 3), 3)


def nodes_default(node, name):
    sock = _in(node, name)
    return default_of(sock, 'float') if sock is not None else 0.0


def _magic(p, node, out):
    r = p.emit("MAGIC", max(0, min(int(node.turbulence_depth), 10)),
               [texture_vector(p, node), f_in(p, node, "Scale"), f_in(p, node, "Distortion")], 3,
               widths=(3, 1, 1))
    return p.mean3(r) if out.identifier == "Fac" else r


def _brick(p, node, out):
    params = p.alloc(5)
    for k, name in enumerate(("Mortar Size", "Mortar Smooth", "Bias", "Brick Width",
                              "Row Height")):
        v = f_in(p, node, name)
        if is_const(v):
            p.values[params.index + k] = float(v)
        else:
            # A varying parameter: copied into its place in the block at run time.
            p.ops.append([OP["MATH"], enum("math", "ADD"), [v.index, p.reg(0.0, 1), 0, 0, 0, 0],
                          params.index + k, 0, 0.0, 0.0])
    mode = max(1, min(int(node.offset_frequency), 99)) | \
        (max(1, min(int(node.squash_frequency), 99)) << 16)
    ins = [texture_vector(p, node), v_in(p, node, "Color1"), v_in(p, node, "Color2"),
           v_in(p, node, "Mortar"), f_in(p, node, "Scale"), params]
    r = p.emit("BRICK", mode, ins, 4, params=(float(node.offset), float(node.squash)),
               widths=(3, 3, 3, 3, 1, 5))
    return Reg(r.index + 3, 1) if out.identifier == "Fac" else Reg(r.index, 3)


def _attribute(p, node, out):
    """The Attribute node (of the geometry) and the Color Attribute node: the mesh's corner
    attribute (one per mesh: the first its materials name; meshes.py ships it)."""
    if node.type == 'ATTRIBUTE' and getattr(node, "attribute_type", 'GEOMETRY') != 'GEOMETRY':
        p.note(f"the Attribute node '{node.name}' reads an {node.attribute_type.lower()} "
               "attribute, which is not evaluated")
        return None
    if out.identifier == "Alpha":
        return Reg(p.coord("ATTRIBUTE_ALPHA").index, 1)
    rgb = p.coord("ATTRIBUTE")
    return p.mean3(rgb) if out.identifier == "Fac" else rgb


def attribute_names(materials):
    """The attribute names the materials' Attribute and Color Attribute nodes read ('' for
    the mesh's render colour attribute), in the order met."""
    names = []
    for n in material_nodes(materials):
        if n.type == 'ATTRIBUTE' and getattr(n, "attribute_type", 'GEOMETRY') == 'GEOMETRY':
            names.append(n.attribute_name)
        elif n.type == 'VERTEX_COLOR':
            names.append(n.layer_name)
    return names


def hash_string(text):
    """Cycles' hash of a name: i = 37 i + c over its bytes, in 32 bits."""
    h = 0
    for c in text.encode("utf-8"):
        h = (h * 37 + c) & 0xFFFFFFFF
    return h


def hash_uint2(kx, ky):
    """Bob Jenkins' lookup3 hash of two words (its final mix), as Blender hashes them."""
    def rot(x, k):
        return ((x << k) | (x >> (32 - k))) & 0xFFFFFFFF
    m = 0xFFFFFFFF
    a = b = c = (0xdeadbeef + (2 << 2) + 13) & m
    b = (b + ky) & m
    a = (a + kx) & m
    c ^= b; c = (c - rot(b, 14)) & m
    a ^= c; a = (a - rot(c, 11)) & m
    b ^= a; b = (b - rot(a, 25)) & m
    c ^= b; c = (c - rot(b, 16)) & m
    a ^= c; a = (a - rot(c, 4)) & m
    b ^= a; b = (b - rot(a, 14)) & m
    c ^= b; c = (c - rot(b, 24)) & m
    return c


def _object_info(p, node, out):
    key = out.identifier
    if key == "Location":
        return p.coord("OBJECT_LOCATION")
    if key == "Color":
        return p.coord("OBJECT_COLOR")
    info = p.coord("OBJECT_INFO")
    if key == "Random":
        return Reg(info.index, 1)
    if key == "Object Index":
        return Reg(info.index + 1, 1)
    if key == "Alpha":
        return Reg(info.index + 2, 1)
    p.note(f"the Object Info node's {out.name} output is not evaluated")
    return None


def _bump(p, node, out):
    """The Bump node: the height compiled three times, at the hit and at two steps along the
    surface, and the normal tilted by its gradient."""
    normal = _normal_or_shading(p, node)
    height = _in(node, "Height")
    if height is None or _live_link(height) is None:
        return normal
    hc = p.socket(height, 'float')
    if is_const(hc):
        return normal
    saved = p._offset
    try:
        p._offset = 1
        hx = p.socket(height, 'float')
        p._offset = 2
        hy = p.socket(height, 'float')
    finally:
        p._offset = saved
    return p.emit("BUMP", 1 if node.invert else 0,
                  [hc, hx, hy, f_in(p, node, "Strength"), f_in(p, node, "Distance"), normal], 3,
                  widths=(1, 1, 1, 1, 1, 3))


def _group(p, node, out):
    tree = node.node_tree
    if tree is None:
        return None
    inner = next((n for n in tree.nodes if n.type == 'GROUP_OUTPUT' and
                  getattr(n, "is_active_output", True)), None)
    if inner is None:
        return None
    idx = [s.identifier for s in node.outputs].index(out.identifier)
    sock = inner.inputs[idx] if idx < len(inner.inputs) else None
    if sock is None:
        return None
    want = 'float' if out.type == 'VALUE' else 'vector'
    link = _live_link(sock)
    if link is None:
        return default_of(sock, want)
    p._groups = p._groups + [node]
    try:
        value = p.output(link.from_node, link.from_socket)
        return p.convert(value, link.from_socket.type, want) if value is not None else \
            default_of(sock, want)
    finally:
        p._groups = p._groups[:-1]


def _group_input(p, node, out):
    groups = p._groups
    if not groups:
        return None
    outer = groups[-1]
    idx = [s.identifier for s in node.outputs].index(out.identifier)
    if idx >= len(outer.inputs):
        return None
    want = 'float' if out.type == 'VALUE' else 'vector'
    p._groups = groups[:-1]
    try:
        return p.socket(outer.inputs[idx], want)
    finally:
        p._groups = groups


def _light_path(p, node, out):
    """What kind of ray the program runs for, as Cycles' Light Path node says it. There are no
    volumes or portals: their outputs are 0, as Cycles' are for a surface without them."""
    if out.identifier not in ENUMS["light_path"]:
        return 0.0
    return p.emit("LIGHT_PATH", enum("light_path", out.identifier), [], 1)


def _blackbody(p, node, out):
    return p.emit("BLACKBODY", 0, [f_in(p, node, "Temperature")], 3, widths=(1,))


def _wavelength(p, node, out):
    return p.emit("WAVELENGTH", 0, [f_in(p, node, "Wavelength")], 3, widths=(1,))


COMPILERS = {
    'VALUE': _value, 'RGB': _rgb, 'REROUTE': _reroute, 'TEX_COORD': _tex_coord,
    'UVMAP': _uvmap, 'NEW_GEOMETRY': _geometry, 'MAPPING': _mapping, 'MATH': _math,
    'VECT_MATH': _vector_math, 'MIX_RGB': _mix_rgb, 'MIX': _mix, 'TEX_IMAGE': _image,
    'TEX_CHECKER': _checker, 'TEX_GRADIENT': _gradient, 'TEX_NOISE': _noise,
    'TEX_VORONOI': _voronoi, 'VALTORGB': _ramp, 'CURVE_RGB': _curves, 'INVERT': _invert,
    'HUE_SAT': _hsv, 'BRIGHTCONTRAST': _bright, 'GAMMA': _gamma, 'RGBTOBW': _rgb_to_bw,
    'SEPRGB': _separate, 'SEPXYZ': _separate, 'SEPARATE_COLOR': _separate,
    'SEPHSV': lambda p, n, o: _separate(p, n, o, "RGB_TO_HSV"),
    'COMBRGB': _combine, 'COMBXYZ': _combine, 'COMBINE_COLOR': _combine,
    'COMBHSV': lambda p, n, o: _combine(p, n, o, "HSV_TO_RGB"),
    'MAP_RANGE': _map_range, 'CLAMP': _clamp, 'FRESNEL': _fresnel,
    'LAYER_WEIGHT': _layer_weight, 'GROUP': _group, 'GROUP_INPUT': _group_input,
    'NORMAL_MAP': _normal_map, 'TEX_WAVE': _wave, 'TEX_MAGIC': _magic, 'TEX_BRICK': _brick,
    'TEX_ENVIRONMENT': _environment, 'BUMP': _bump, 'OBJECT_INFO': _object_info,
    'ATTRIBUTE': _attribute, 'VERTEX_COLOR': _attribute, 'LIGHT_PATH': _light_path,
    'BLACKBODY': _blackbody, 'WAVELENGTH': _wavelength,
}


def material_nodes(materials):
    """Every node of the materials' node trees and of the groups in them, each tree once, in
    the order met (a group's nodes right after the group node)."""
    seen = set()

    def walk(tree):
        if tree is None or tree in seen:
            return
        seen.add(tree)
        for n in tree.nodes:
            yield n
            if n.type == 'GROUP':
                yield from walk(n.node_tree)
    for m in materials:
        if m is not None and m.use_nodes:
            yield from walk(m.node_tree)


def uses_tangents(materials):
    """Whether any of the materials has a tangent-space Normal Map (in its groups too)."""
    return any(n.type == 'NORMAL_MAP' and n.space == 'TANGENT' for n in material_nodes(materials))
