"""The farm path on one machine against `-a` in one process (docs/performance.md).

  python3 bench/farm_bench.py BUILD OUT.md [SCENE.blend] [--tasks N] [--frames A-B]

Renders the frames once with `relativistic-blender -b SCENE -a` (one Blender, every core) and
once through relativistic-farm on a single-node Slurm cluster started for it (N tasks of one
core each, side by side, then the final job that checks the frames and assembles the video).
The overhead is the farm's wall time, from submission to the end of its final job, less the
one-process wall time, as a fraction of the one-process render time (the sum of Blender's
per-frame times). Also checks that every farm frame equals its one-process frame bit for bit.
Without SCENE it builds the demo Cornell box (scenes/build_scenes.py). Run as root."""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CLUSTER = os.path.join(HERE, "..", "tools", "farm", "local-cluster")


def frame_seconds(log):
    """Blender's per-frame times ("Time: MM:SS.ss (Saving: ...)") summed."""
    total = 0.0
    for m, s in re.findall(r"^ Time: (\d+):(\d+\.\d+) \(Saving", log, re.MULTILINE):
        total += 60 * int(m) + float(s)
    return total


def main():
    p = argparse.ArgumentParser()
    p.add_argument("build")
    p.add_argument("out")
    p.add_argument("scene", nargs="?")
    p.add_argument("--tasks", type=int, default=2)
    p.add_argument("--frames", default="1-24")
    args = p.parse_args()
    build = os.path.abspath(args.build)
    launcher = os.path.join(build, "relativistic-blender")
    tmp = tempfile.mkdtemp(prefix="relativistic-farm-bench-")
    cluster = os.path.join(tmp, "slurm")
    try:
        scene = args.scene
        if scene is None:
            subprocess.run([launcher, "-b", "--factory-startup", "--python-exit-code", "1",
                            "--python", os.path.join(HERE, "..", "scenes", "build_scenes.py"),
                            "--", tmp], check=True, capture_output=True)
            scene = os.path.join(tmp, "cornell_balls.blend")
        first, last = (int(x) for x in args.frames.split("-"))
        frames = last - first + 1

        t = time.perf_counter()
        one = subprocess.run([launcher, "-b", scene, "-o", os.path.join(tmp, "one", "frame_####"),
                              "-F", "PNG", "-s", str(first), "-e", str(last), "-a"],
                             capture_output=True, text=True, check=True)
        one_wall = time.perf_counter() - t
        render = frame_seconds(one.stdout)

        started = subprocess.run(["sh", CLUSTER, "start", cluster], capture_output=True,
                                 text=True)
        if started.returncode != 0:
            sys.exit("farm_bench: cannot start a local Slurm cluster: " + started.stderr)
        env = dict(os.environ, SLURM_CONF=started.stdout.strip().split("=", 1)[1])
        farm = os.path.join(build, "relativistic-farm")
        runs = []
        for cpus in (2, 1):
            out = os.path.join(tmp, f"farm_{cpus}")
            t = time.perf_counter()
            subprocess.run([farm, "frames", scene, "--out", out, "--frames", args.frames,
                            "--tasks", str(args.tasks), "--cpus-per-task", str(cpus),
                            "--format", "PNG"], env=env, check=True, capture_output=True)
            status = subprocess.run([farm, "wait", out, "--poll", "0.2"], env=env,
                                    capture_output=True, text=True)
            wall = time.perf_counter() - t
            if status.returncode != 0:
                sys.exit("farm_bench: the farm render failed:\n" + status.stdout)
            task_seconds = []
            for name in sorted(os.listdir(os.path.join(out, "logs"))):
                if name.startswith("task_"):
                    with open(os.path.join(out, "logs", name), errors="replace") as f:
                        task_seconds.append(frame_seconds(f.read()))
            # PNG frames carry the render's date in their metadata: compare the pixels, which
            # Blender itself reads back.
            pairs = [(os.path.join(tmp, "one", f"frame_{f:04d}.png"),
                      os.path.join(out, "frames", f"frame_{f:04d}.png"))
                     for f in range(first, last + 1)]
            runs.append((cpus, wall, task_seconds, same_pixels(launcher, pairs)))
        cpu = ""
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
        lines = [
            "## Render farm: the farm path on one machine",
            "",
            f"`bench/farm_bench.py` ({time.strftime('%Y-%m-%d')}, {cpu}, {os.cpu_count()} cores): "
            f"{frames} frames of `{os.path.basename(scene)}` rendered by one "
            "`relativistic-blender -b scene.blend -a` on every core, and through "
            f"`relativistic-farm frames` as {args.tasks} Slurm tasks on a single-node cluster "
            "(tools/farm/local-cluster), then the final job that checks every frame and "
            "assembles the video. Farm time runs from submission (which reads the scene's "
            "settings with Blender) to the end of the final job. With 2 cores per task the "
            "tasks take turns on this 2-core node, as each would have a node of its own on a "
            "farm: the difference is the farm path's own cost (Slurm, a Blender start per "
            "task, the check and the video). With 1 core per task they run side by side, "
            "each on one thread.",
            "",
            "| | wall time | frames (sum of Blender's per-frame times) | overhead, of the "
            "one-process render time | frames equal to one process's, pixel for pixel |",
            "|---|---|---|---|---|",
            f"| one process, `-a` | {one_wall:.1f} s | {render:.1f} s | | |",
        ]
        for cpus, wall, task_seconds, same in runs:
            overhead = wall - one_wall
            lines.append(
                f"| farm, {args.tasks} tasks of {cpus} core{'s' if cpus > 1 else ''} + final "
                f"job | {wall:.1f} s | " + " + ".join(f"{x:.1f}" for x in task_seconds)
                + f" s | {overhead:+.1f} s, {100 * overhead / render:+.1f}% | "
                f"{same} of {frames} |")
        lines += ["", "Target (farm issue): under 15% for 24 frames with 2 tasks."]
        text = "\n".join(lines)
        print(text)
        with open(args.out, "w") as f:
            f.write(text + "\n")
    finally:
        subprocess.run(["sh", CLUSTER, "stop", cluster], capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)


def same_pixels(launcher, pairs):
    """How many pairs of images hold the same pixels (Blender reads them)."""
    expr = ("import bpy\n"
            f"pairs = {pairs!r}\n"
            "same = 0\n"
            "for a, b in pairs:\n"
            "    x, y = bpy.data.images.load(a), bpy.data.images.load(b)\n"
            "    same += x.size[:] == y.size[:] and x.pixels[:] == y.pixels[:]\n"
            "print('SAME', same)")
    done = subprocess.run([launcher, "-b", "--factory-startup", "--python-exit-code", "1",
                           "--python-expr", expr], capture_output=True, text=True)
    m = re.search(r"^SAME (\d+)", done.stdout, re.MULTILINE)
    return int(m.group(1)) if m else 0


if __name__ == "__main__":
    main()
