#!/usr/bin/env python3
"""Checks the engine's layering from its #include lines (docs/architecture.md).

Every folder of engine/src is a layer; a file may include headers of its own folder and of the
layers below it only. The folder graph drawn from the includes must therefore have no circle.
Third-party headers belong to backend/ (Embree, OpenSubdiv) and io/ (OpenEXR, libpng) alone,
and no engine file includes Python.h.

    check_layers.py [ENGINE_SRC]       exits 1 and names every offending include
    check_layers.py --graph            prints the folder graph as it is
    check_layers.py --self-test        shows on a copy of the tree that each kind of fault is found
"""
import os
import re
import sys

# Bottom to top: each layer may use the ones before it (and only those listed).
LAYERS = {
    "physics": set(),
    "backend": set(),
    "io": set(),
    "scene": {"physics", "backend"},
    "accel": {"scene", "physics", "backend"},
    "shade": {"accel", "scene", "physics"},
    "light": {"shade", "accel", "scene", "physics"},
    "render": {"light", "shade", "accel", "scene", "physics"},
    "integrator": {"render", "light", "shade", "accel", "scene", "physics"},
    "api": {"integrator", "render", "light", "shade", "accel", "scene", "physics", "io",
            "backend"},
}
THIRD_PARTY = {
    "embree": "backend", "OpenEXR": "io", "openexr": "io", "png.h": "io", "opensubdiv": "backend",
}
INCLUDE = re.compile(r'^\s*#\s*include\s+([<"])([^>"]+)[>"]', re.M)


def includes(src):
    """(folder, file, kind, target folder or None, header) for every include."""
    for folder in sorted(os.listdir(src)):
        path = os.path.join(src, folder)
        if not os.path.isdir(path):
            continue
        for name in sorted(os.listdir(path)):
            if not name.endswith((".c", ".h", ".cpp", ".inc")):
                continue
            with open(os.path.join(path, name), encoding="utf-8") as f:
                text = f.read()
            for kind, header in INCLUDE.findall(text):
                target = None
                if kind == '"':
                    parts = os.path.normpath(os.path.join(folder, header)).split(os.sep)
                    target = parts[0] if len(parts) > 1 else None
                yield folder, name, kind, target, header


def graph(src):
    edges = {}
    for folder, _, kind, target, _ in includes(src):
        if target and target != folder:
            edges.setdefault(folder, set()).add(target)
    return edges


def cycles(edges):
    """Every folder on a circle of the graph."""
    on_cycle, state = set(), {}

    def visit(n, stack):
        state[n] = 1
        stack.append(n)
        for m in edges.get(n, ()):
            if state.get(m) == 1:
                on_cycle.update(stack[stack.index(m):])
            elif m not in state:
                visit(m, stack)
        stack.pop()
        state[n] = 2

    for n in list(edges):
        if n not in state:
            visit(n, [])
    return on_cycle


def check(src):
    problems = []
    for folder, name, kind, target, header in includes(src):
        where = f"{folder}/{name}"
        if folder not in LAYERS:
            problems.append(f"{where}: folder '{folder}' is no layer of docs/architecture.md")
            continue
        if header == "Python.h":
            problems.append(f"{where}: includes Python.h (only the add-on's bridge may)")
        if kind == '<':
            for prefix, owner in THIRD_PARTY.items():
                if header.startswith(prefix) and folder != owner:
                    problems.append(f"{where}: includes <{header}>, which only {owner}/ may")
        elif target and target != folder and target not in LAYERS[folder]:
            problems.append(f"{where}: includes {header}, but {folder}/ sits below {target}/")
    circle = cycles(graph(src))
    if circle:
        problems.append("the folders " + ", ".join(sorted(circle)) + " include each other")
    return problems


def self_test(src):
    """Plants each kind of fault in a copy of the tree; the check must name it."""
    import shutil
    import tempfile
    faults = [("scene/scene.h", '#include "../integrator/path.h"\n', "sits below integrator/"),
              ("shade/bsdf.c", "#include <embree3/rtcore.h>\n", "which only backend/ may"),
              ("physics/lorentz.c", "#include <Python.h>\n", "Python.h"),
              ("accel/trace.c", '#include "../light/emitters.h"\n', "include each other")]
    failures = 0
    for path, line, expected in faults:
        with tempfile.TemporaryDirectory() as tmp:
            copy = os.path.join(tmp, "src")
            shutil.copytree(src, copy)
            with open(os.path.join(copy, path), "a", encoding="utf-8") as f:
                f.write(line)
            if path == "accel/trace.c":  # a circle the ranking would also see: lift the ranking
                LAYERS["accel"].add("light")
            found = check(copy)
            LAYERS["accel"].discard("light")
            ok = any(expected in p for p in found)
            print(f"{'found' if ok else 'MISSED'}: {line.strip()} in {path}")
            failures += not ok
    print(f"self-test: {len(faults) - failures} passed, {failures} failed")
    return 1 if failures else 0


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    args = [a for a in argv[1:] if not a.startswith("--")]
    src = args[0] if args else os.path.join(here, "..", "engine", "src")
    if "--self-test" in argv:
        return self_test(src)
    if "--graph" in argv:
        for folder, targets in sorted(graph(src).items()):
            print(f"{folder} -> {', '.join(sorted(targets))}")
        return 0
    problems = check(src)
    for p in problems:
        print(p)
    print(f"layers: {len(problems)} problems in {src}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
