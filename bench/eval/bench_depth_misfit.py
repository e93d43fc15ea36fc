#!/usr/bin/python3
"""bench_depth_misfit: how well a run's key-frame poses fit the dataset's depth images, beside the ground truth's.

For pairs of key-frames (the first with every 2nd one, and every 4th pair of neighbours), the sensor depth of the
second is back-projected with the depth camera's intrinsics, moved into the first by the relative pose, and
compared along the ray with the first's own depth. It prints, per pair, the median |difference| and the share
under 3 cm for the ground truth's relative pose and for the run's, then the median over pairs.

The check uses neither the colour images nor the colour camera's model, so it tells which relative poses fit
the scene's geometry where ATE (positions only) cannot: on the 7-Scenes frames the ground truth fits to 1.5 cm
and the default RGB-D run to 7.8 cm (docs/robustness.md, fourteenth session on issue 15).

  /usr/bin/python3 bench/eval/bench_depth_misfit.py RUN_DIR [--dataset DIR] [--colour-offset-x M]

RUN_DIR is what `cnnslam run --out` wrote on a 7-Scenes folder (keyframes.txt, timestamps i / 30 s). The
dataset defaults to ../shared/data/7scenes-redkitchen-a beside the repository. --colour-offset-x: the
colour camera's x in the depth camera's frame, metres, when the run's depth was registered with that offset
(the run's poses are the colour camera's). Needs numpy and OpenCV (Debian's python3-numpy, python3-opencv).
"""
import argparse
import os
import statistics
import sys

try:
    import cv2
    import numpy as np
except ImportError as e:
    sys.exit(f"bench_depth_misfit: needs numpy and OpenCV ({e}); use Debian's /usr/bin/python3")


def quaternion_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def read_keyframes(path):
    """Frame index -> 4x4 camera-to-world, from a TUM file whose timestamps are i / 30 s (in the file's order,
    which is the key-frames' id order). A bad line ends the script with one line naming it (bench_model_bound
    reads key-frames with this too: the line names the script that runs)."""
    prog = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    poses = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            if len(v) != 8:
                sys.exit(f"{prog}: {path}:{n}: expected 8 fields, got {len(v)}")
            try:
                T = np.eye(4)
                T[:3, :3] = quaternion_matrix([float(x) for x in v[4:8]])
                T[:3, 3] = [float(x) for x in v[1:4]]
                poses[int(round(float(v[0]) * 30))] = T
            except ValueError as e:
                sys.exit(f"{prog}: {path}:{n}: {e}")
    return poses


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--dataset", default=os.path.join(here, "../../../shared/data/7scenes-redkitchen-a"))
    ap.add_argument("--colour-offset-x", type=float, default=0.0)
    a = ap.parse_args()
    if not os.path.isdir(a.dataset):
        print(f"bench_depth_misfit: {a.dataset} not found (the 7-Scenes frames live in ../shared): skipped")
        return 0
    kf_path = os.path.join(a.run, "keyframes.txt")
    if not os.path.isfile(kf_path):
        sys.exit(f"bench_depth_misfit: {kf_path}: not found (a run folder of `cnnslam run`)")
    K = np.loadtxt(os.path.join(a.dataset, "camera-intrinsics.txt"))
    f, cx, cy = K[0, 0], K[0, 2], K[1, 2]
    kf = read_keyframes(kf_path)

    def frame_file(i, what):
        p = os.path.join(a.dataset, f"frame-{i:06d}.{what}")
        if not os.path.isfile(p):
            sys.exit(f"bench_depth_misfit: {p}: not found (key-frame {i} of {kf_path})")
        return p

    def depth(i):
        d = cv2.imread(frame_file(i, "depth.png"), cv2.IMREAD_UNCHANGED)
        if d is None:
            sys.exit(f"bench_depth_misfit: {frame_file(i, 'depth.png')}: not a readable image")
        return d.astype(np.float64) / 1000.0

    gt = {i: np.loadtxt(frame_file(i, "pose.txt")) for i in kf}
    T_c_d = np.eye(4)
    T_c_d[0, 3] = a.colour_offset_x

    def misfit(i, j, T_i_j):
        d_j, d_i = depth(j), depth(i)
        h, w = d_i.shape
        v, u = np.mgrid[0:h:2, 0:w:2]
        z = d_j[v, u]
        ok = (z > 0.3) & (z < 4.0)
        P = np.stack([(u[ok] - cx) / f * z[ok], (v[ok] - cy) / f * z[ok], z[ok]], 1)
        Q = P @ T_i_j[:3, :3].T + T_i_j[:3, 3]
        front = Q[:, 2] > 0.1
        Q = Q[front]
        uu = np.round(Q[:, 0] / Q[:, 2] * f + cx).astype(int)
        vv = np.round(Q[:, 1] / Q[:, 2] * f + cy).astype(int)
        inside = (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
        z_i = d_i[vv[inside], uu[inside]]
        seen = z_i > 0
        r = np.abs(z_i[seen] - Q[inside, 2][seen])
        if len(r) < 100:
            return None
        return float(np.median(r)), float(np.mean(r < 0.03)), len(r)

    ids = sorted(kf)
    if len(ids) < 2:
        sys.exit(f"bench_depth_misfit: {kf_path}: fewer than 2 key-frames")
    pairs = [(ids[0], ids[k]) for k in range(1, len(ids), 2)] + [(ids[k], ids[k + 1]) for k in range(0, len(ids) - 1, 4)]
    pairs = sorted(set(pairs))
    print(f"| key-frames | ground truth: median | < 3 cm | {a.run}: median | < 3 cm | points |")
    print("| --- | --- | --- | --- | --- | --- |")
    med_gt, med_run = [], []
    for i, j in pairs:
        T_gt = np.linalg.inv(gt[i]) @ gt[j]
        # The run's poses are the colour camera's; the depth is the depth camera's.
        T_run = np.linalg.inv(T_c_d) @ np.linalg.inv(kf[i]) @ kf[j] @ T_c_d
        g, r = misfit(i, j, T_gt), misfit(i, j, T_run)
        if g is None or r is None:
            print(f"| {i}-{j} | too little overlap | | | | |")
            continue
        med_gt.append(g[0])
        med_run.append(r[0])
        print(f"| {i}-{j} | {100 * g[0]:.2f} cm | {100 * g[1]:.1f}% | {100 * r[0]:.2f} cm | {100 * r[1]:.1f}% | {r[2]} |")
    if not med_gt:
        sys.exit("bench_depth_misfit: no key-frame pair overlaps")
    print(f"\nmedian over {len(med_gt)} pairs: ground truth {100 * statistics.median(med_gt):.2f} cm, "
          f"run {100 * statistics.median(med_run):.2f} cm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
