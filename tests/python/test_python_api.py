"""The Python API (build/python/cnnslam) against ground truth and against `cnnslam run`; no pytest.

  PYTHONPATH=build/python /usr/bin/python3 tests/python/test_python_api.py BUILD_DIR [SHARED_DIR]

1. A rendered sequence (`cnnslam synth`) with its depth (the simulated network): every pose against the
   ground truth, and the trajectory identical to `cnnslam run --sequential` on the same frames.
2. With ../shared: the first 7-Scenes frames with the depth network, identical to `cnnslam run --sequential`
   (skipped, saying so, when ../shared is absent).
3. Bad input: a wrong image shape and an unknown configuration key are cnnslam.Error, not a crash.
save() writes what `cnnslam run --out` writes (the same trajectory.txt and map.ply) and refuses a folder
holding files unless overwrite=True. model(): the final model (map.ply's points) after finish(); with
global_model.live, a live one while the run goes.
Exit 0 on success, 1 on a failure (parts that need ../shared say they were skipped).
"""
import math
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

import cnnslam

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from script_checks import check, data_rows, finish  # noqa: E402

BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
SHARED = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared")
CLI = os.path.join(BUILD, "app", "cnnslam")


def read_tum(path):
    return np.array([[float(v) for v in r] for r in data_rows(path)])


def pose_matrix(row):
    tx, ty, tz, qx, qy, qz, qw = row
    R = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                  [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                  [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = [tx, ty, tz]
    return M


def camera_yaml(path):
    values = {}
    for line in open(path):
        if ":" in line and not line.startswith("#"):
            k, v = line.split(":", 1)
            values[k.strip()] = v.strip()
    return cnnslam.Camera(int(values["width"]), int(values["height"]), float(values["fx"]), float(values["fy"]),
                          float(values["cx"]), float(values["cy"]))


def same_trajectory(a, b, what):
    ok = a.shape == b.shape and np.abs(a - b).max() < 2e-9 * 1e3  # TUM files hold 9 decimals
    check(ok, f"{what}: {a.shape[0]} poses, largest difference "
              f"{np.abs(a - b).max() if a.shape == b.shape else float('nan'):.2e}")


def rendered(tmp):
    seq = os.path.join(tmp, "syn")
    subprocess.run([CLI, "synth", "--quiet", "--frames", "60", "--width", "320", "--height", "240", "--seed", "2",
                    "--out", seq], check=True, stdout=subprocess.DEVNULL)
    camera = camera_yaml(os.path.join(seq, "camera.yaml"))
    rgb = data_rows(os.path.join(seq, "rgb.txt"))
    depth = data_rows(os.path.join(seq, "depth.txt"))
    gt = read_tum(os.path.join(seq, "groundtruth.txt"))
    slam = cnnslam.System(camera, config={"depth_source": "simulated"}, sequential=True, with_depth=True)
    check(slam.mode == "simulated", "the configuration's depth source is used")
    poses = []
    for (t, f), (_, d) in zip(rgb, depth):
        image = cv2.imread(os.path.join(seq, f), cv2.IMREAD_COLOR)
        depth_raw = cv2.imread(os.path.join(seq, d), cv2.IMREAD_ANYDEPTH)
        poses.append(slam.track(image, float(t), depth=depth_raw))
    check(all(p is not None for p in poses), "every rendered frame tracked")
    check(slam.model() is None, "model(): None before any model was made (not live)")
    # The first frame is the origin: compare each pose with the ground truth relative to the first.
    T0 = pose_matrix(gt[0, 1:])
    worst_t, worst_r = 0.0, 0.0
    for i, P in enumerate(poses):
        if P is None:
            continue
        G = np.linalg.inv(T0) @ pose_matrix(gt[i, 1:])
        E = np.linalg.inv(G) @ P
        worst_t = max(worst_t, np.linalg.norm(E[:3, 3]))
        worst_r = max(worst_r, math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(E[:3, :3]) - 1) / 2)))))
    # The odometry on this render is within a few millimetres (issue 15's table); 5 cm / 1.5 degrees would be a
    # broken tracker or a wrong pose convention.
    check(worst_t < 0.05 and worst_r < 1.5, f"rendered poses against the ground truth: worst {worst_t * 100:.2f} cm, "
                                             f"{worst_r:.2f} deg")
    slam.finish()
    traj = slam.trajectory()
    check(traj.shape == (60, 8), f"trajectory() is N x 8 ({traj.shape})")
    kfs = slam.keyframes()
    check(len(kfs) >= 1 and kfs[0]["pose"].shape == (4, 4) and kfs[0]["depth"].shape == (240, 320),
          f"keyframes(): {len(kfs)} with 4x4 poses and 320x240 depth maps")
    out = os.path.join(tmp, "run")
    subprocess.run([CLI, "run", "--no-progress", "--dataset", seq, "--depth-source", "simulated", "--sequential",
                    "--out", out], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    same_trajectory(traj, read_tum(os.path.join(out, "trajectory.txt")), "rendered: Python = cnnslam run --sequential")
    # save(): the files `cnnslam run` writes, the same trajectory and model, and no silent overwrite.
    saved = os.path.join(tmp, "saved")
    names = slam.save(saved)
    check(all(n in names for n in ("trajectory.txt", "keyframes.txt", "map.ply", "run.json")) and
          all(os.path.isfile(os.path.join(saved, n)) for n in names), f"save() wrote {names}")
    same_trajectory(read_tum(os.path.join(saved, "trajectory.txt")), read_tum(os.path.join(out, "trajectory.txt")),
                    "save()'s trajectory.txt = cnnslam run's")
    check(open(os.path.join(saved, "map.ply"), "rb").read() == open(os.path.join(out, "map.ply"), "rb").read(),
          "save()'s map.ply = cnnslam run's, byte for byte")
    try:
        slam.save(saved)
        check(False, "a second save() into the same folder is refused")
    except cnnslam.Error as e:
        check("not empty" in str(e) and "saved" in str(e), f"a second save() into the same folder is refused: {e}")
    check("trajectory.txt" in slam.save(saved, overwrite=True), "save(overwrite=True) replaces it")
    # model(): after finish() the final model, map.ply's points.
    m = slam.model()
    ply = open(os.path.join(saved, "map.ply"), "rb").read()
    header = ply[:ply.index(b"end_header")].decode()
    vertices = int(next(l for l in header.splitlines() if l.startswith("element vertex")).split()[2])
    check(m is not None and m["final"] and m["positions"].shape == (vertices, 3) and m["colours"].dtype == np.uint8
          and "labels" not in m, f"model(): the final model, map.ply's {vertices} points")
    # With the live model: one while the run goes.
    live = cnnslam.System(camera, config={"depth_source": "simulated", "global_model": {"live": True}},
                          sequential=True, with_depth=True)
    seen_live = None
    for (t, f), (_, d) in zip(rgb, depth):
        live.track(cv2.imread(os.path.join(seq, f), cv2.IMREAD_COLOR), float(t),
                   depth=cv2.imread(os.path.join(seq, d), cv2.IMREAD_ANYDEPTH))
        lm = live.model()
        if lm is not None and not lm["final"]:
            seen_live = (len(lm["keyframes"]), lm["positions"].shape[0])
    live.finish()
    check(seen_live is not None and seen_live[1] > 0, f"model() while a live run goes: {seen_live} (key-frames, points)")
    check(live.model()["final"] and live.model()["positions"].shape == (vertices, 3),
          "and after finish() the same final model as without the live one")
    # The example script on the same folder.
    example = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python_tum.py")
    written = os.path.join(tmp, "example.txt")
    r = subprocess.run([sys.executable, example, seq, "--simulated", "--out", written], capture_output=True, text=True)
    check(r.returncode == 0 and read_tum(written).shape == (60, 8), f"examples/python_tum.py: {r.stdout.strip()}")


def seven_scenes(tmp):
    folder = os.path.join(SHARED, "data", "7scenes-redkitchen-a")
    if not os.path.isdir(folder):
        print(f"skip 7-Scenes: {folder} is absent (../shared)")
        return False
    frames = 120
    K = np.loadtxt(os.path.join(folder, "camera-intrinsics.txt"))
    first = cv2.imread(os.path.join(folder, "frame-000000.color.jpg"), cv2.IMREAD_COLOR)
    camera = cnnslam.Camera(first.shape[1], first.shape[0], K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    try:
        slam = cnnslam.System(camera, sequential=True)
    except cnnslam.Error as e:
        print(f"skip 7-Scenes: no depth network ({e})")
        return False
    for i in range(frames):
        image = cv2.imread(os.path.join(folder, f"frame-{i:06d}.color.jpg"), cv2.IMREAD_COLOR)
        slam.track(image, i / 30.0)
    slam.finish()
    out = os.path.join(tmp, "run7")
    subprocess.run([CLI, "run", "--no-progress", "--dataset", folder, "--sequential", "--max-frames", str(frames),
                    "--out", out], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    same_trajectory(slam.trajectory(), read_tum(os.path.join(out, "trajectory.txt")),
                    "7-Scenes: Python = cnnslam run --sequential")
    return True


def bad_input():
    camera = cnnslam.Camera(320, 240, 262.5, 262.5, 159.5, 119.5)
    try:
        cnnslam.System(camera, config={"graph": {"bundel": False}})
        check(False, "an unknown configuration key is an error")
    except cnnslam.Error as e:
        check("graph.bundel" in str(e), f"an unknown configuration key is an error naming it: {e}"[:120])
    slam = cnnslam.System(camera, config={"depth_source": "simulated"}, sequential=True, with_depth=True)
    try:
        slam.track(np.zeros((240, 320), np.uint8), 0.0, depth=np.zeros((240, 320), np.uint16))
        check(False, "a grey image is an error")
    except cnnslam.Error as e:
        check("H x W x 3" in str(e), f"a grey image is an error: {e}")


with tempfile.TemporaryDirectory(prefix="cnnslam_python_") as tmp:
    rendered(tmp)
    seven_scenes(tmp)
    bad_input()
finish()
