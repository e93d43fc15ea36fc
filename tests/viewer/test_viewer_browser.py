"""The browser viewer end to end, in a real headless browser (Debian's chromium-headless-shell, software WebGL).

  /usr/bin/python3 tests/viewer/test_viewer_browser.py BUILD_DIR

1. Live: `cnnslam run --serve 0` on a rendered sequence; /api/state polled while it runs must show the frames
   as they are tracked (the trajectory as long as the frame count at every poll, the count rising during the
   run), /api/state must hold a live global model (fused again while the run goes) before the run ends, and
   /api/points and /api/frame.jpg must answer.
2. The page: `cnnslam view --serve 0 RUN_DIR` on that run, loaded in the browser: no console message at all
   (errors, warnings, failed loads), and its screenshot shows the trajectory (the page draws it in a colour it
   uses for nothing else) and the points.
3. By class: the same run given a map_semantic.ply (every point of map.ply in one class, pure green) and the
   page opened with ?colour=class: no console message, the legend's class, and the points green.
Exit 0 on success, 77 (skipped) without a browser, 1 on a failure.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from script_checks import check, finish, skip  # noqa: E402

BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
CLI = os.path.join(BUILD, "app", "cnnslam")
BROWSER = shutil.which("chromium-headless-shell") or shutil.which("chromium")


def get(url, timeout=2.0):
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return r.status, r.read()


def url_from(proc, marker):
    """The URL a cnnslam command prints on its line containing `marker`."""
    deadline = time.time() + 20
    while time.time() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if marker in line and "http://" in line:
            return line[line.index("http://"):].split()[0]
    raise RuntimeError(f"no URL printed ({marker})")


def live(tmp, seq):
    out = os.path.join(tmp, "run")
    proc = subprocess.Popen([CLI, "run", "--no-progress", "--sequential", "--depth-source", "simulated",
                             "--dataset", seq, "--out", out, "--serve", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    url = url_from(proc, "viewer is at")
    check(url.startswith("http://127.0.0.1:"), f"the server binds to 127.0.0.1 by default ({url})")
    polls, consistent, points_ok, frame_ok, live_model = [], True, False, False, None
    while proc.poll() is None:
        try:
            _, body = get(url + "api/state")
        except OSError:
            break  # the run ended between poll() and the request
        s = json.loads(body)
        polls.append(s["frames"])
        consistent &= len(s["trajectory"]) == s["frames"]
        if s.get("model") and not s["model"]["final"] and s["model"]["points"] > 0:
            live_model = s["model"]
        if s["frames"] > 20 and not points_ok:
            status, pts = get(url + "api/points")
            points_ok = status == 200 and len(pts) % 24 == 0
            status, jpg = get(url + "api/frame.jpg")
            frame_ok = status == 200 and jpg[:2] == b"\xff\xd8"
        time.sleep(0.05)
    proc.wait()
    check(proc.returncode == 0, "the run with --serve completed")
    rising = sorted(set(p for p in polls if p > 0))
    check(len(rising) >= 3, f"the frame count rose while the run went on ({len(polls)} polls, counts {rising[:5]}...)")
    check(consistent, "at every poll the trajectory held every frame tracked so far")
    check(live_model is not None, f"a live global model was shown while the run went on ({live_model})")
    check(points_ok, "/api/points answered float32 x y z r g b")
    check(frame_ok, "/api/frame.jpg answered a JPEG")
    return out


def semantic_copy(run_dir):
    """map_semantic.ply: map.ply's points, every one in class 1 and coloured pure green (as the run writes it)."""
    import numpy as np
    raw = open(os.path.join(run_dir, "map.ply"), "rb").read()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    header = raw[:end].decode()
    n = int(next(l for l in header.splitlines() if l.startswith("element vertex")).split()[2])
    dtype = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4"),
                      ("red", "u1"), ("green", "u1"), ("blue", "u1"), ("confidence", "<f4"), ("class", "<i4")])
    v = np.frombuffer(raw, dtype=dtype, count=n, offset=end).copy()
    v["red"], v["green"], v["blue"], v["class"] = 0, 255, 0, 1
    with open(os.path.join(run_dir, "map_semantic.ply"), "wb") as f:
        f.write(raw[:end] + v.tobytes() + raw[end + n * dtype.itemsize:])
    return n


def page(tmp, run_dir, query="", green=0):
    """Loads the page; returns the screenshot's pure-green pixels (`green` > 0: must be 5 times as many)."""
    proc = subprocess.Popen([CLI, "view", "--serve", "0", run_dir], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        url = url_from(proc, "cnnslam view")
        if green:
            _, body = get(url + "api/state")
            classes = json.loads(body)["classes"]
            check(len(classes) == 1 and classes[0]["id"] == 1 and classes[0]["colour"] == [0.0, 1.0, 0.0],
                  f"/api/state has the legend ({classes})")
        url += query
        shot = os.path.join(tmp, "viewer.png")
        r = subprocess.run([BROWSER, "--no-sandbox", "--headless", f"--screenshot={shot}", "--window-size=800,600",
                            "--virtual-time-budget=5000", "--disable-dev-shm-usage", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                            "--enable-logging=stderr", "--log-level=0", url],
                           capture_output=True, text=True, timeout=120)
        console = [l for l in r.stderr.splitlines() if ":CONSOLE" in l]
        check(not console, "the page loads without console messages" + ("".join("\n     " + c for c in console)))
        check(os.path.isfile(shot), "the browser wrote a screenshot")
        if not os.path.isfile(shot):
            return
        import cv2
        import numpy as np
        img = cv2.imread(shot, cv2.IMREAD_COLOR).astype(np.int32)
        # The trajectory's colour, 0xff3300 (BGR 0, 51, 255).
        traj = (np.abs(img[:, :, 2] - 255) < 40) & (np.abs(img[:, :, 1] - 51) < 40) & (img[:, :, 0] < 50)
        background = (np.abs(img - np.array([0x18, 0x14, 0x10])).sum(axis=2) < 12)
        check(traj.sum() > 150, f"the screenshot shows the trajectory ({traj.sum()} pixels of its colour)")
        check((~background).mean() > 0.05, f"and more than a blank canvas ({100 * (~background).mean():.1f}% drawn)")
        g = int(((img[:, :, 1] > 200) & (img[:, :, 0] < 60) & (img[:, :, 2] < 60)).sum())
        if green:
            check(g > max(500, 5 * green), f"the points are in their class's colour ({g} green pixels, {green} "
                                           "in the image's colours)")
        return g
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    check(proc.returncode == 0, "view --serve stops cleanly on SIGTERM")


if not BROWSER:
    skip("no chromium-headless-shell or chromium (Debian: apt install chromium-headless-shell)")
with tempfile.TemporaryDirectory(prefix="cnnslam_viewer_") as tmp:
    seq = os.path.join(tmp, "seq")
    subprocess.run([CLI, "synth", "--quiet", "--frames", "150", "--width", "320", "--height", "240", "--seed", "5",
                    "--out", seq], check=True, stdout=subprocess.DEVNULL)
    run_dir = live(tmp, seq)
    green_by_image = page(tmp, run_dir) or 0
    check(semantic_copy(run_dir) > 0, "the run's model has points to label")
    page(tmp, run_dir, "?colour=class", green=max(1, green_by_image))
finish()
