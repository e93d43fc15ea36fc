#!/usr/bin/python3
"""bench_model_bound: how close to the true surface a run's key-frame depth could put the global model at best.

Each key-frame's depth map (keyframes/kf_NNNNNN_{depth,network}.png of a `cnnslam run` on a 7-Scenes folder) is
placed at its frame's GROUND-TRUTH pose and scaled by its own best scale against the Kinect depth (the median
ratio), every pixel a point; then measured as `cnnslam eval surface` measures map.ply: against the Kinect depth
of every 5th frame placed with the ground-truth poses (0.1-4.0 m, 2 cm voxels). With no pose error and no
scale error left, what remains is the depth's own shape error: the share within 5 cm here bounds what a
model made of these depth maps gives once the trajectory and every key-frame's scale are perfect (a fusion
averages the key-frames where they overlap, but their errors are shared: each key-frame's depth starts from
its parent's, eq. 7-9). The network's own depth (kf_NNNNNN_network.png, monocular runs) gets a row too.

  /usr/bin/python3 bench/map/bench_model_bound.py RUN_DIR [--dataset DIR]

RUN_DIR is what `cnnslam run --out` wrote (keyframes.txt with timestamps i / 30 s, the keyframes/ folder,
run.json). The dataset defaults to ../shared/data/7scenes-redkitchen-a beside the repository. The depth and
colour cameras are taken as one camera (f = 585 px at 640x480), as the run and `eval surface` take them.
Needs numpy, OpenCV and Open3D (Debian's python3-numpy, python3-opencv, python3-open3d).
"""
import argparse
import json
import os
import sys

try:
    import cv2
    import numpy as np
    import open3d as o3d
except ImportError as e:
    sys.exit(f"bench_model_bound: needs numpy, OpenCV and Open3D ({e}); use Debian's /usr/bin/python3")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "eval"))
from bench_depth_misfit import read_keyframes  # noqa: E402  (keyframes.txt: frame index -> pose, in file order)

FX = FY = 585.0  # 7-Scenes' depth camera at 640x480 (camera-intrinsics.txt)
CX, CY = 320.0, 240.0
MAX_DEPTH_M = 4.0  # the reference's range, as `eval surface`'s


def fail(msg):
    sys.exit(f"bench_model_bound: {msg}")


def read_png(path, factor):
    d = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if d is None or d.dtype != np.uint16:
        fail(f"{path}: not a 16-bit depth PNG")
    return d.astype(np.float64) / factor


def gt_pose(dataset, i):
    path = f"{dataset}/frame-{i:06d}.pose.txt"
    try:
        T = np.loadtxt(path)
    except OSError:
        fail(f"{path}: missing")
    if T.shape != (4, 4) or not np.isfinite(T).all():
        fail(f"{path}: not a 4x4 pose")
    return T


def sensor_depth(dataset, i):
    d = read_png(f"{dataset}/frame-{i:06d}.depth.png", 1000.0)
    d[(d < 0.1) | (d > MAX_DEPTH_M)] = 0  # 65.535 m (no reading) included
    return d


def back_project(depth, fx, fy, cx, cy, T_w_c):
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    X = np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z], 1)
    return X @ T_w_c[:3, :3].T + T_w_c[:3, 3]


def reference_cloud(dataset, n_frames):
    pts = [back_project(sensor_depth(dataset, i), FX, FY, CX, CY, gt_pose(dataset, i)) for i in range(0, n_frames, 5)]
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.concatenate(pts))).voxel_down_sample(0.02)


def measure(points, reference):
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    d = np.asarray(cloud.compute_point_cloud_distance(reference))
    c = np.asarray(reference.compute_point_cloud_distance(cloud))
    return {"points": len(points), "within": [float((d < t).mean()) for t in (0.02, 0.05, 0.10)],
            "median_m": float(np.median(d)), "far_share": float((d > 1.0).mean()),
            "completeness": float((c < 0.05).mean())}


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--dataset", default=os.path.join(here, "../../../shared/data/7scenes-redkitchen-a"))
    a = ap.parse_args()
    if not os.path.isdir(a.dataset):
        print(f"bench_model_bound: {a.dataset} not found (the 7-Scenes frames live in ../shared): skipped")
        return
    try:
        with open(os.path.join(a.run, "run.json")) as f:
            run = json.load(f)
        factor = float(run["keyframe_maps"]["depth_png_factor"])
        width, height = int(run["processing"]["width"]), int(run["processing"]["height"])
        n_frames = int(run["counts"]["frames"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        fail(f"{os.path.join(a.run, 'run.json')}: cannot read the key-frame maps' factor, the processing size or "
             f"the frame count ({e})")
    keyframes_txt = os.path.join(a.run, "keyframes.txt")
    if not os.path.isfile(keyframes_txt):
        fail(f"{keyframes_txt}: missing")
    frames = list(read_keyframes(keyframes_txt))
    if not frames:
        fail(f"{os.path.join(a.run, 'keyframes.txt')}: no key-frames")
    # The processing camera: the 640x480 one scaled about pixel centres, as camera/pinhole_camera.h scales it.
    s = width / 640.0
    fx, fy, cx, cy = FX * s, FY * (height / 480.0), (CX + 0.5) * s - 0.5, (CY + 0.5) * (height / 480.0) - 0.5
    reference = reference_cloud(a.dataset, n_frames)
    print(f"reference: {len(reference.points)} points (2 cm voxels) from every 5th of {n_frames} frames; "
          f"{len(frames)} key-frames, {width}x{height}")
    print()
    print("| key-frame depth | points | within 2 / 5 / 10 cm | median | further than 1 m | completeness (5 cm) "
          "| depth within 10% |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for kind in ("depth", "network"):
        maps = []
        for id_, i in enumerate(frames):
            path = os.path.join(a.run, "keyframes", f"kf_{id_:06d}_{kind}.png")
            if not os.path.exists(path):
                break
            d = read_png(path, factor)
            if d.shape != (height, width):
                fail(f"{path}: {d.shape[1]}x{d.shape[0]}, not the run's {width}x{height}")
            g = cv2.resize(sensor_depth(a.dataset, i), (width, height), interpolation=cv2.INTER_NEAREST)
            m = (d > 0) & (g > 0)
            if m.sum() < 100:
                continue
            z = d * float(np.median(g[m] / d[m]))  # its own best scale
            maps.append((float((np.abs(z[m] - g[m]) < 0.1 * g[m]).mean()),
                         back_project(z, fx, fy, cx, cy, gt_pose(a.dataset, i))))
        if len(maps) < len(frames):
            if kind == "depth":
                fail(f"{a.run}/keyframes: {len(maps)} of {len(frames)} key-frames have a usable {kind} map")
            continue  # no network maps (RGB-D)
        r = measure(np.concatenate([p for _, p in maps]), reference)
        within = " / ".join(f"{100 * w:.1f}" for w in r["within"])
        print(f"| {kind} | {r['points']} | {within}% | {100 * r['median_m']:.1f} cm | {100 * r['far_share']:.2f}% "
              f"| {100 * r['completeness']:.1f}% | {100 * np.mean([w for w, _ in maps]):.1f}% |")


if __name__ == "__main__":
    main()
