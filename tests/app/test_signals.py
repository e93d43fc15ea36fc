"""A run stops the same graceful way whatever stops it, at every phase (issue 19), on a rendered sequence (no data
needed): SIGTERM while it starts, SIGINT / SIGTERM / SIGHUP in the frame loop, a burst of signals while it writes
its outputs, and SIGKILL (after which trajectory.txt holds every pose up to the last flush, run.json says
"running", and the next run into the folder removes the temporary files left behind). A run that lost every
frame exits 1 and says so.

  /usr/bin/python3 tests/app/test_signals.py BUILD_DIR
Exit 0 on success, 1 on a failure.
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from script_checks import check, data_rows, finish  # noqa: E402

BUILD = sys.argv[1]
CLI = os.path.join(BUILD, "app", "cnnslam")
FRAMES = 300


class Run:
    """`cnnslam run` in the background, its output lines collected as they come."""

    def __init__(self, data, out, *extra):
        self.lines = []
        self.proc = subprocess.Popen(
            [CLI, "--log-level", "debug", "run", "--no-progress", "--depth-source", "simulated", "--dataset", data,
             "--out", out, *extra],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True)
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line)

    def wait_for(self, what, timeout_s=60):
        """Until a line containing `what` was printed, or a condition (a callable) holds; False on timeout."""
        end = time.time() + timeout_s
        while time.time() < end:
            if callable(what) and what():
                return True
            if not callable(what) and any(what in line for line in self.lines):
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.005)
        return False

    def finish(self, timeout_s=120):
        try:
            code = self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = "hung"
        self.reader.join(5)
        return code


def rows(path):
    try:
        return data_rows(path)
    except OSError:
        return []


def temp_files(folder):
    found = []
    for root, _, files in os.walk(folder):
        found += [f for f in files if f.startswith(".") and ".tmp" in f]
    return found


def check_outputs(label, out, expect_ended, expect_some_frames=True):
    try:
        run = json.load(open(os.path.join(out, "run.json")))
    except (OSError, ValueError) as e:
        check(False, f"{label}: run.json readable ({e})")
        return
    ended = run.get("ended", "")
    check(ended.startswith(expect_ended), f"{label}: run.json ended '{ended}' (expected '{expect_ended}...')")
    frames = run.get("counts", {}).get("frames", -1)
    traj = rows(os.path.join(out, "trajectory.txt"))
    check(len(traj) == frames and all(len(r) == 8 for r in traj),
          f"{label}: trajectory.txt has a pose for each of the {frames} frames processed ({len(traj)})")
    if expect_some_frames:
        check(0 < frames, f"{label}: frames were processed ({frames})")
    check(os.path.exists(os.path.join(out, "keyframes.txt")), f"{label}: keyframes.txt written")
    check(not temp_files(out), f"{label}: no temporary files left ({temp_files(out)[:3]})")


with tempfile.TemporaryDirectory(prefix="cnnslam_signals_") as tmp:
    data = os.path.join(tmp, "seq")
    r = subprocess.run([CLI, "synth", "--frames", str(FRAMES), "--width", "320", "--height", "240", "--out", data],
                       capture_output=True, text=True)
    if r.returncode != 0:
        check(False, "synth: " + r.stdout + r.stderr)
        finish()

    # While it starts (the handlers are in place, the frame loop has not begun or just has).
    out = os.path.join(tmp, "start")
    run = Run(data, out)
    run.wait_for("stop the run from here on")
    run.proc.send_signal(signal.SIGTERM)
    code = run.finish()
    check(code == 0, f"SIGTERM at the start: exit {code}")
    check_outputs("SIGTERM at the start", out, "interrupted (SIGTERM)", expect_some_frames=False)

    # In the frame loop, each signal.
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        name = signal.Signals(sig).name
        out = os.path.join(tmp, name)
        run = Run(data, out)
        run.wait_for(lambda: len(rows(os.path.join(out, "trajectory.txt"))) >= 20)
        run.proc.send_signal(sig)
        code = run.finish()
        check(code == 0, f"{name} in the frame loop: exit {code}")
        check_outputs(f"{name} in the frame loop", out, f"interrupted ({name})")
        frames = json.load(open(os.path.join(out, "run.json"))).get("counts", {}).get("frames", FRAMES)
        check(frames < FRAMES, f"{name} in the frame loop: the run stopped early ({frames} of {FRAMES} frames)")

    # A burst while the outputs are written (after the frame loop): they stay whole, the run's own ending stands.
    out = os.path.join(tmp, "writing")
    run = Run(data, out, "--max-frames", "60")
    run.wait_for("cnnslam run: ")
    # Signals every 10 ms until the program has exited: the writes, the destructors and main's return.
    sent = 0
    while run.proc.poll() is None and sent < 3000:
        run.proc.send_signal((signal.SIGINT, signal.SIGTERM, signal.SIGHUP)[sent % 3])
        sent += 1
        time.sleep(0.01)
    code = run.finish()
    check(code == 0, f"signals while writing: exit {code}")
    check_outputs("signals while writing", out, "completed")

    # SIGKILL: what was flushed is readable, run.json says the run did not finish; the next run cleans up.
    out = os.path.join(tmp, "killed")
    run = Run(data, out)
    run.wait_for(lambda: len(rows(os.path.join(out, "trajectory.txt"))) >= 60)
    run.proc.send_signal(signal.SIGKILL)
    run.finish()
    traj = rows(os.path.join(out, "trajectory.txt"))
    check(len(traj) >= 60 and all(len(r) == 8 for r in traj),
          f"SIGKILL: trajectory.txt holds whole poses up to the last flush ({len(traj)})")
    try:
        ended = json.load(open(os.path.join(out, "run.json"))).get("ended")
    except (OSError, ValueError):
        ended = None
    check(ended == "running", f"SIGKILL: run.json says the run did not finish ({ended})")
    left = os.path.join(out, "keyframes", ".kf_000003_depth.tmp4242_7.png")
    open(left, "w").write("half a file")
    open(os.path.join(out, ".map.tmp4242_8.ply"), "w").write("half a file")
    run = Run(data, out, "--max-frames", "10")
    code = run.finish()
    check(code == 1 and any("not empty" in line and "--overwrite" in line for line in run.lines),
          f"a run into the killed run's folder without --overwrite is refused: exit {code}")
    run = Run(data, out, "--max-frames", "10", "--overwrite")
    code = run.finish()
    check(code == 0, f"the run after SIGKILL: exit {code}")
    said = [line.strip() for line in run.lines if "temporary file" in line]
    check(any("removed" in line for line in said),
          f"the run after SIGKILL says it removed the temporary files left ({said})")
    check(not os.path.exists(left), "the run after SIGKILL removed them")
    check_outputs("the run after SIGKILL", out, "completed")

    # An honest ending: a run whose frames are all lost (here: black images) did not work; it says so and
    # exits 1, with its outputs written.
    import shutil
    import cv2  # Debian's python3-opencv
    black = os.path.join(tmp, "black")
    shutil.copytree(data, black)
    for name in sorted(os.listdir(os.path.join(black, "rgb")))[:20]:
        path = os.path.join(black, "rgb", name)
        img = cv2.imread(path)
        cv2.imwrite(path, img * 0)
    out = os.path.join(tmp, "all_lost")
    run = Run(black, out, "--max-frames", "20")
    code = run.finish()
    check(code == 1, f"every frame lost: exit {code}")
    check(any("cnnslam: error: run failed: 20 of 20 frames lost" in line for line in run.lines),
          "every frame lost: one error line says so")
    check_outputs("every frame lost", out, "failed: 20 of 20 frames lost")

finish()
