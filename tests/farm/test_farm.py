"""Render farm tests (farm.NAME): a single-node Slurm cluster started in a temporary directory
(tools/farm/local-cluster), relativistic-farm submitting to it, and relativistic-merge, each
compared with the same render made in one Blender process.

Run as `python3 test_farm.py NAME` with REL_BUILD set to the build directory. A test that needs
Slurm exits with 77 (skipped) and says why when the cluster cannot start here."""
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BUILD = os.environ["REL_BUILD"]
LAUNCHER = os.path.join(BUILD, "relativistic-blender")
FARM = os.path.join(BUILD, "relativistic-farm")
MERGE = os.path.join(BUILD, "relativistic-merge")
CLUSTER = os.path.join(HERE, "..", "..", "tools", "farm", "local-cluster")
SKIP = 77

# A cube at 0.6c under the default light, 6 frames: each frame differs from the next.
SCENE = """
import bpy, sys
s = bpy.context.scene
s.render.engine = 'RELATIVISTIC'
s.render.resolution_x, s.render.resolution_y, s.render.resolution_percentage = 64, 48, 100
s.relativistic.samples = 8
s.frame_start, s.frame_end = 1, 6
s.view_layers[0].use_pass_z = True
bpy.data.objects['Cube']['velocity'] = (0.6, 0.0, 0.0)
s.render.image_settings.file_format = 'OPEN_EXR'
s.render.image_settings.color_depth = '32'
bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-1])
"""


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def run(cmd, env=None, expect=0):
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if expect is not None and done.returncode != expect:
        raise Failure(f"{' '.join(cmd[:3])}... exited with {done.returncode}, not {expect}:\n"
                      + (done.stdout + done.stderr)[-3000:])
    return done


def make_scene(tmp):
    path = os.path.join(tmp, "scene.blend")
    script = os.path.join(tmp, "make_scene.py")
    with open(script, "w") as f:
        f.write(SCENE)
    run([LAUNCHER, "-b", "--factory-startup", "--python-exit-code", "1", "--python", script,
         "--", path])
    return path


class Cluster:
    """A local Slurm cluster for one test; its environment points Slurm's commands at it."""

    def __init__(self, tmp):
        self.dir = os.path.join(tmp, "slurm")
        done = subprocess.run(["sh", CLUSTER, "start", self.dir, "2"], capture_output=True,
                              text=True)
        if done.returncode != 0:
            print("SKIPPED: a local Slurm cluster cannot start here: "
                  + (done.stderr.strip() or done.stdout.strip()))
            sys.exit(SKIP)
        conf = done.stdout.strip().split("=", 1)[1]
        self.env = dict(os.environ, SLURM_CONF=conf)

    def stop(self):
        subprocess.run(["sh", CLUSTER, "stop", self.dir], capture_output=True)


def farm(cluster, *args, expect=0):
    return run([FARM] + list(args), env=cluster.env, expect=expect)


def compare(a, b, tolerance=None, expect=0):
    cmd = [MERGE, "--compare", a, b] + (["--tolerance", str(tolerance)] if tolerance else [])
    return run(cmd, expect=expect)


def test_frames_match_one_process(tmp):
    """6 frames as 3 tasks, one of which fails on its node the first time: the final job reports
    the lost frames with the task's log line and makes no video; `rerun` renders only those;
    then every frame is bit for bit the frame of `-a` in one process, and the video holds 6."""
    scene = make_scene(tmp)
    ref = os.path.join(tmp, "ref")
    run([LAUNCHER, "-b", scene, "-o", os.path.join(ref, "frame_####"), "-a"])
    # Blender on the node that renders frames 3-4 fails while the mark exists.
    mark = os.path.join(tmp, "node-fails")
    open(mark, "w").close()
    flaky = os.path.join(tmp, "flaky-blender")
    with open(flaky, "w") as f:
        f.write(f"#!/bin/sh\ncase \" $* \" in *\" -s 3 \"*) if [ -f '{mark}' ]; then\n"
                "  echo 'Error: simulated failure of this node' >&2; exit 1; fi;; esac\n"
                f"exec '{LAUNCHER}' \"$@\"\n")
    os.chmod(flaky, 0o755)
    out = os.path.join(tmp, "farm")
    cluster = Cluster(tmp)
    try:
        submitted = farm(cluster, "frames", scene, "--out", out, "--tasks", "3",
                         "--cpus-per-task", "1", "--blender", flaky)
        check("frames: 1-2, 3-4, 5-6" in submitted.stdout, submitted.stdout)
        status = farm(cluster, "wait", out, "--timeout", "240", "--poll", "0.5", expect=1)
        check("4 of 6 frames done" in status.stdout, status.stdout)
        check("frames 3-4 missing" in status.stdout and "Blender exited with 1" in
              status.stdout, status.stdout)
        check("simulated failure of this node" in status.stdout, status.stdout)
        with open(os.path.join(out, "logs", "finish_0.log")) as f:
            check("relativistic-farm rerun" in f.read(), "the final job did not say what to do")
        check(not os.path.exists(os.path.join(out, "video.mp4")), "a video of missing frames")
        os.remove(mark)
        again = farm(cluster, "rerun", out)
        check("submitted 1 tasks" in again.stdout and "frames: 3-4" in again.stdout,
              again.stdout)
        status = farm(cluster, "wait", out, "--timeout", "240", "--poll", "0.5")
        check("6 of 6 frames done" in status.stdout, status.stdout)
    finally:
        cluster.stop()
    for frame in range(1, 7):
        name = f"frame_{frame:04d}.exr"
        compare(os.path.join(ref, name), os.path.join(out, "frames", name))
    # The comparison sees a moving cube: consecutive frames differ.
    compare(os.path.join(ref, "frame_0001.exr"), os.path.join(ref, "frame_0002.exr"), expect=1)
    video = os.path.join(out, "video.mp4")
    check(os.path.isfile(video), "no video")
    if shutil.which("ffprobe"):
        probe = run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                     "-show_entries", "stream=nb_read_frames,width,height", "-of", "csv=p=0",
                     video])
        check(probe.stdout.strip() == "64,48,6", f"video: {probe.stdout.strip()}")


def test_split_still_merges_to_one_render(tmp):
    """One frame as 2 tasks of 4 samples each: the merged image equals the 8-sample render of
    one process within 1e-6 relative; each piece alone does not."""
    scene = make_scene(tmp)
    whole = os.path.join(tmp, "whole_####")
    to_exr = ("import bpy\nfor s in bpy.data.scenes:\n"
              "    s.render.image_settings.file_format = 'OPEN_EXR_MULTILAYER'\n"
              "    s.render.image_settings.color_depth = '32'")
    run([LAUNCHER, "-b", scene, "--python-exit-code", "1", "--python-expr", to_exr, "-o", whole,
         "-f", "2"])
    whole = os.path.join(tmp, "whole_0002.exr")
    out = os.path.join(tmp, "farm")
    cluster = Cluster(tmp)
    try:
        farm(cluster, "still", scene, "--out", out, "--pieces", "2", "--frame", "2",
             "--cpus-per-task", "1")
        status = farm(cluster, "wait", out, "--timeout", "240", "--poll", "0.5")
        check("2 of 2 pieces done" in status.stdout, status.stdout)
    finally:
        cluster.stop()
    merged = os.path.join(out, "frame.exr")
    info = run([MERGE, "--info", merged])
    check("samples 0..7 (8), seed 0" in info.stdout, info.stdout)
    pieces = sorted(os.listdir(os.path.join(out, "pieces")))
    check(pieces == ["piece_000_0002.exr", "piece_001_0002.exr"], str(pieces))
    info = run([MERGE, "--info"] + [os.path.join(out, "pieces", p) for p in pieces])
    check("samples 0..3 (4)" in info.stdout and "samples 4..7 (4)" in info.stdout, info.stdout)
    compare(merged, whole, tolerance=1e-6)
    compare(os.path.join(out, "pieces", pieces[0]), whole, tolerance=1e-6, expect=1)


def test_merge_refuses_what_is_not_one_render(tmp):
    """relativistic-merge names the files and the problem: overlapping ranges, a gap, another
    seed, a file without ranges; and writes nothing then."""
    scene = make_scene(tmp)

    def piece(name, offset, samples, seed=0, min_samples=0):
        expr = ("import bpy\ns = bpy.context.scene\n"
                "s.render.image_settings.file_format = 'OPEN_EXR_MULTILAYER'\n"
                "s.render.image_settings.color_depth = '32'\n"
                f"s.relativistic.sample_offset = {offset}\ns.relativistic.samples = {samples}\n"
                f"s.relativistic.seed = {seed}\n"
                f"s.relativistic.adaptive_min_samples = {min_samples}")
        run([LAUNCHER, "-b", scene, "--python-exit-code", "1", "--python-expr", expr, "-o",
             os.path.join(tmp, name + "_####"), "-f", "1"])
        return os.path.join(tmp, name + "_0001.exr")

    a, b = piece("a", 0, 4), piece("b", 4, 4)
    overlap, gap, other = piece("overlap", 2, 4), piece("gap", 6, 2), piece("other", 4, 4, 7)
    # Adaptive sampling (on by default) that could stop pixels: with Min Samples 4 the first
    # check is at 16, and 24 samples go past it; pixels then hold different sample counts.
    adaptive = piece("adaptive", 0, 24, min_samples=4)
    out = os.path.join(tmp, "merged.exr")
    cases = ((overlap, "overlap: their common samples would count twice"),
             (gap, "samples 4..5 are missing"),
             (other, "seed 7"),
             (adaptive, "rendered with Noise Threshold"))
    for second, message in cases:
        done = run([MERGE, out, a, second], expect=2)
        check(message in done.stderr and os.path.basename(second) in done.stderr, done.stderr)
        check(not os.path.exists(out), "a refused merge wrote its output")
    # A render without recorded ranges (the engine's own film writer is not Blender's output).
    plain = os.path.join(tmp, "plain.exr")
    with open(plain, "wb") as f:
        f.write(b"not an exr")
    done = run([MERGE, out, plain, a], expect=2)
    check("plain.exr: cannot open as OpenEXR" in done.stderr, done.stderr)
    # The ranges in either order merge alike.
    run([MERGE, out, b, a])
    info = run([MERGE, "--info", out])
    check("samples 0..7 (8)" in info.stdout, info.stdout)


def main():
    name = sys.argv[1]
    test = globals().get("test_" + name)
    if test is None:
        print(f"no test {name}")
        return 2
    tmp = tempfile.mkdtemp(prefix="relativistic-farm-")
    try:
        test(tmp)
    except Failure as e:
        print(f"FAILED farm.{name}: {e}")
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"passed farm.{name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
