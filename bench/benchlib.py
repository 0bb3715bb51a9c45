"""Shared helpers of the Blender-side benchmarks."""
import sys
import time


def best_of(n, fn):
    """The shortest of n timed calls of fn, and the last call's value."""
    best, value = float("inf"), None
    for _ in range(n):
        t = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t)
    return best, value


def script_args():
    """The arguments after Blender's `--`."""
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def emit(lines, out):
    """Prints a Markdown section and writes it to `out` when given."""
    text = "\n".join(lines)
    print(text)
    if out:
        with open(out, "w") as f:
            f.write(text + "\n")
