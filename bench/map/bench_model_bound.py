#!/usr/bin/python3
"""bench_model_bound: how close to the true surface a run's key-frame depth puts the model at the true poses.

Each key-frame's depth map (keyframes/kf_NNNNNN_{depth,network}.png of a `cnnslam run` on a 7-Scenes folder) is
placed at its frame's GROUND-TRUTH pose with the run's colour camera, scaled by its own best scale against the
Kinect depth (the median ratio, pixel for pixel: the two cameras are not registered, which a median over the
image tolerates), every pixel a point; then measured by `cnnslam eval surface` itself (--model, --align none:
the points are in the ground truth's frame already), against its reference: the Kinect depth of every 5th
frame placed with the ground-truth poses (0.1-4.0 m, 2 cm voxels). No pose error and no scale error are left:
what remains is the depth's own shape error and the colour camera model's. Each depth is measured per point
and voxel-downsampled to 2 cm (--model-voxel, so that it compares with models of other densities by the
surface it covers, as bench_surface.sh does). The network's own depth (kf_NNNNNN_network.png, monocular runs)
gets rows too.

  /usr/bin/python3 bench/map/bench_model_bound.py RUN_DIR [--dataset DIR] [--calib CAM.yaml] [--cli CNNSLAM]

RUN_DIR is what `cnnslam run --out` wrote (keyframes.txt with timestamps i / 30 s, the keyframes/ folder,
run.json). --dataset defaults to the folder run.json names, else ../shared/data/7scenes-redkitchen-a beside
the repository. --calib: the camera file the run was given (its fx, fy, cx, cy, width, height); without it the
dataset's camera-intrinsics.txt, as the run has it then. --cli: the cnnslam binary (default build/app/cnnslam
of this checkout). Needs numpy and OpenCV (Debian's python3-numpy, python3-opencv).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

try:
    import cv2
    import numpy as np
except ImportError as e:
    sys.exit(f"bench_model_bound: needs numpy and OpenCV ({e}); use Debian's /usr/bin/python3")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "eval"))
from bench_depth_misfit import read_keyframes  # noqa: E402  (keyframes.txt: frame index -> pose, id order)

MAX_DEPTH_M = 4.0  # the Kinect depth taken for the scales, as `eval surface` takes it for its reference


def fail(msg):
    sys.exit(f"bench_model_bound: {msg}")


def read_png(path, factor):
    if not os.path.isfile(path):
        fail(f"{path}: missing")
    d = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if d is None or d.dtype != np.uint16:
        fail(f"{path}: not a 16-bit depth PNG")
    return d.astype(np.float64) / factor


def gt_pose(dataset, i):
    """The frame's camera-to-world, or None where the dataset has none (missing or not finite)."""
    try:
        T = np.loadtxt(f"{dataset}/frame-{i:06d}.pose.txt")
    except (OSError, ValueError):
        return None
    return T if T.shape == (4, 4) and np.isfinite(T).all() else None


def camera_from_yaml(path):
    """fx, fy, cx, cy, width, height of a camera YAML (the keys `cnnslam run --calib` reads)."""
    try:
        text = open(path).read()
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    values = {}
    for key in ("fx", "fy", "cx", "cy", "width", "height"):
        m = re.search(rf"^\s*{key}\s*:\s*([-+0-9.eE]+)\s*(#.*)?$", text, re.M)
        if not m:
            fail(f"{path}: no '{key}: number' line")
        values[key] = float(m.group(1))
    return values["fx"], values["fy"], values["cx"], values["cy"], int(values["width"]), int(values["height"])


def dataset_camera(dataset):
    """The dataset's camera (its depth camera's): camera-intrinsics.txt at the frames' size (7-Scenes' nominal 585/320/240 at 640x480,
    scaled to the frames' size, where the folder has no such file, as the reader does)."""
    first = f"{dataset}/frame-000000.depth.png"
    d = cv2.imread(first, cv2.IMREAD_UNCHANGED)
    if d is None:
        fail(f"{first}: missing or unreadable")
    h, w = d.shape[:2]
    path = os.path.join(dataset, "camera-intrinsics.txt")
    if os.path.isfile(path):
        try:
            K = np.loadtxt(path)
        except ValueError:
            fail(f"{path}: not a 3x3 matrix")
        if K.shape != (3, 3):
            fail(f"{path}: not a 3x3 matrix")
        return K[0, 0], K[1, 1], K[0, 2], K[1, 2], w, h
    sx, sy = w / 640.0, h / 480.0
    return 585.0 * sx, 585.0 * sy, (320.5 * sx) - 0.5, (240.5 * sy) - 0.5, w, h


def scaled(camera, width, height):
    """A camera at another resolution, about pixel centres (as camera/pinhole_camera.h scales it)."""
    fx, fy, cx, cy, w, h = camera
    sx, sy = width / w, height / h
    return fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5


def sensor_depth(dataset, i):
    d = read_png(f"{dataset}/frame-{i:06d}.depth.png", 1000.0)
    d[(d < 0.1) | (d > MAX_DEPTH_M)] = 0  # 65.535 m (no reading) included
    return d


def back_project(depth, fx, fy, cx, cy, T_w_c):
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    X = np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z], 1)
    return X @ T_w_c[:3, :3].T + T_w_c[:3, 3]


def write_model_ply(path, points):
    """Points as a cnnslam model PLY (map/model_ply.h's layout, the one `eval surface` reads): positions only,
    normals and colour 0, confidence 1, class -1."""
    record = np.dtype([("xyz", "<f4", 3), ("n", "<f4", 3), ("rgb", "u1", 3), ("confidence", "<f4"), ("cls", "<i4")])
    body = np.zeros(len(points), dtype=record)
    body["xyz"], body["confidence"], body["cls"] = points, 1.0, -1
    header = ("ply\nformat binary_little_endian 1.0\ncomment cnnslam model bound\n"
              f"element vertex {len(points)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              "property float confidence\nproperty int class\nend_header\n")
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(body.tobytes())


def eval_surface(cli, dataset, run, points, model_voxel, tmp):
    """`cnnslam eval surface` on points already in the ground truth's frame: its JSON's "model" part."""
    ply, out = os.path.join(tmp, "bound.ply"), os.path.join(tmp, "bound.json")
    write_model_ply(ply, points)
    r = subprocess.run([cli, "eval", "surface", "--dataset", dataset, "--run", run, "--model", ply, "--align", "none",
                        "--model-voxel", str(model_voxel), "--json", out], capture_output=True, text=True)
    if r.returncode != 0:
        last = (r.stderr.strip() or r.stdout.strip() or "no message").splitlines()[-1]
        fail(f"{cli} eval surface: exit {r.returncode}: {last}")
    with open(out) as f:
        return json.load(f)["model"]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--dataset")
    ap.add_argument("--calib")
    ap.add_argument("--cli", default=os.path.join(here, "../../build/app/cnnslam"))
    a = ap.parse_args()
    if not os.access(a.cli, os.X_OK):
        fail(f"{a.cli}: not found (build first, or give --cli)")
    run_json = os.path.join(a.run, "run.json")
    try:
        with open(run_json) as f:
            run = json.load(f)
        factor = float(run["keyframe_maps"]["depth_png_factor"])
        width, height = int(run["processing"]["width"]), int(run["processing"]["height"])
        n_frames = int(run["counts"]["frames"])
        source = re.match(r".*? sequence (.+): \d+ frames", str(run.get("input", "")))
    except (OSError, ValueError, KeyError, TypeError) as e:
        fail(f"{run_json}: cannot read the key-frame maps' factor, the processing size or the frame count ({e})")
    dataset = a.dataset or (source.group(1) if source else None)
    if dataset is None:
        dataset = os.path.join(here, "../../../shared/data/7scenes-redkitchen-a")
        if not os.path.isdir(dataset):
            print(f"bench_model_bound: {dataset} not found (the 7-Scenes frames live in ../shared): skipped")
            return
    if not os.path.isdir(dataset):
        fail(f"{dataset}: not a folder")
    colour_camera = camera_from_yaml(a.calib) if a.calib else dataset_camera(dataset)
    kf_cam = scaled(colour_camera, width, height)
    keyframes_txt = os.path.join(a.run, "keyframes.txt")
    if not os.path.isfile(keyframes_txt):
        fail(f"{keyframes_txt}: missing")
    frames = list(read_keyframes(keyframes_txt))
    if not frames:
        fail(f"{keyframes_txt}: no key-frames")
    print(f"{dataset}, {n_frames} frames: {len(frames)} key-frames at {width}x{height}, f = {kf_cam[0]:.1f} px")
    print()
    print("| key-frame depth | points | within 2 / 5 / 10 cm | median | further than 1 m | completeness (5 cm) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for kind in ("depth", "network"):
        pts, left_out = [], []
        for id_, i in enumerate(frames):
            path = os.path.join(a.run, "keyframes", f"kf_{id_:06d}_{kind}.png")
            if kind == "network" and not os.path.isfile(path):
                left_out.append(f"kf {id_}: no network map")
                continue
            d = read_png(path, factor)
            if d.shape != (height, width):
                fail(f"{path}: {d.shape[1]}x{d.shape[0]}, not the run's {width}x{height}")
            T = gt_pose(dataset, i)
            if T is None:
                left_out.append(f"kf {id_}: frame {i} has no ground-truth pose")
                continue
            g = cv2.resize(sensor_depth(dataset, i), (width, height), interpolation=cv2.INTER_NEAREST_EXACT)
            m = (d > 0) & (g > 0)
            if m.sum() < 100:
                left_out.append(f"kf {id_}: under 100 pixels with both depths")
                continue
            pts.append(back_project(d * float(np.median(g[m] / d[m])), *kf_cam, T))
        if not pts and all(w.endswith("no network map") for w in left_out):
            continue  # a run without a network (RGB-D)
        if left_out:
            print(f"| {kind}: {len(left_out)} of {len(frames)} key-frames left out ({'; '.join(left_out[:3])}"
                  f"{'; ...' if len(left_out) > 3 else ''}) | | | | | |")
        if not pts:
            continue
        cloud = np.concatenate(pts)
        with tempfile.TemporaryDirectory(prefix="cnnslam_bound_") as tmp:
            for label, voxel in ((kind, 0.0), (f"{kind}, 2 cm", 0.02)):
                m = eval_surface(a.cli, dataset, a.run, cloud, voxel, tmp)
                within = " / ".join(f"{100 * w['share']:.1f}" for w in m["within"])
                print(f"| {label} | {m['points']} | {within}% | {100 * m['median_m']:.1f} cm "
                      f"| {100 * m['far_share']:.2f}% | {100 * m['completeness_share']:.1f}% |")


if __name__ == "__main__":
    main()
