"""A map saved from one run and loaded by the next (cnnslam run --save-map / --load-map), on the 7-Scenes frames:
the run on frames 0-299 saves its map; the run on frames 300-599 (renumbered from 0) loads it, must relocalise
in it within its first 30 frames, and must end in the first map's frame: its trajectory, put into the ground
truth's frame by the FIRST run's Sim(3) alignment (Umeyama, as the TUM benchmark), within 0.10 m RMSE where
the depth's scale holds from one half of the room to the other (the simulated network: the Kinect depth
degraded as a network errs, its scale fitted as a relative network's), and within 0.20 m with PyDNet, whose scale does not (a map not used is metres off).
A map of another camera and a map of another format version are one clear error each.

  /usr/bin/python3 tests/app/test_map_reuse.py BUILD_DIR SHARED_DIR
Exit 0 on success, 77 (skipped) without ../shared, 1 on a failure.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from script_checks import check, data_rows, failures, finish, skip  # noqa: E402

BUILD, SHARED = sys.argv[1], sys.argv[2]
CLI = os.path.join(BUILD, "app", "cnnslam")
MAKER = os.path.join(BUILD, "bench", "robustness", "make_variant")
SEQ = os.path.join(SHARED, "data", "7scenes-redkitchen-a")


def positions(path):
    return np.array([[float(v) for v in r[:4]] for r in data_rows(path)])


def gt_positions(folder, n):
    out = []
    for i in range(n):
        M = np.loadtxt(os.path.join(folder, f"frame-{i:06d}.pose.txt"))
        out.append(M[:3, 3])
    return np.array(out)


def umeyama(est, gt):
    """s, R, t with gt ~ s R est + t (least squares)."""
    mu_e, mu_g = est.mean(0), gt.mean(0)
    E, G = est - mu_e, gt - mu_g
    U, D, Vt = np.linalg.svd(G.T @ E / len(est))
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    s = np.trace(np.diag(D) @ S) / E.var(0).sum()
    return s, R, mu_g - s * R @ mu_e


def run(args):
    r = subprocess.run([CLI, "run", "--no-progress", "--sequential"] + args, capture_output=True, text=True)
    return r


if not os.path.isdir(SEQ) or not os.path.exists(MAKER):
    skip(f"{SEQ} (../shared) or {MAKER} is absent")
def reuse(tmp, second, name, flags, bound, why):
    """Saves a map from frames 0-299 (with `flags`), loads it for frames 300-599; checks the second run."""
    folder = os.path.join(tmp, name.replace(" ", "_"))
    os.makedirs(folder)
    mapdir = os.path.join(folder, "map")
    a = run(flags + ["--dataset", SEQ, "--max-frames", "300", "--out", os.path.join(folder, "a"), "--save-map", mapdir])
    check(a.returncode == 0 and os.path.isfile(os.path.join(mapdir, "map.json")), f"{name}: the first run saved its map")
    b = run(flags + ["--dataset", second, "--out", os.path.join(folder, "b"), "--load-map", mapdir])
    check(b.returncode == 0, f"{name}: the second run loaded it" + ("" if b.returncode == 0 else ": " + b.stderr[-300:]))
    if b.returncode != 0:
        return mapdir
    run_b = json.load(open(os.path.join(folder, "b", "run.json")))
    check(run_b["counts"]["relocalisations"] >= 1, f"{name}: it relocalised ({run_b['counts']['relocalisations']} times)")
    # The frames before the first relocalisation are reported lost (run.json counts them).
    lost = run_b["counts"]["lost_frames"]
    check(lost < 30, f"{name}: within its first 30 frames ({lost} lost)")
    est_a = positions(os.path.join(folder, "a", "trajectory.txt"))[:, 1:]
    s, R, t = umeyama(est_a, gt_positions(SEQ, 300))
    est_b = positions(os.path.join(folder, "b", "trajectory.txt"))[:, 1:]
    err = np.linalg.norm((s * (R @ est_b.T)).T + t - gt_positions(second, 300), axis=1)[lost:]
    rmse = float(np.sqrt((err ** 2).mean()))
    check(rmse < bound, f"{name}: second run in the first map's frame: ATE with the first run's alignment {rmse:.3f} m "
          f"(at most {bound:.2f}: {why})")
    return mapdir


with tempfile.TemporaryDirectory(prefix="cnnslam_map_") as tmp:
    second = os.path.join(tmp, "frames300")
    subprocess.run([MAKER, SEQ, second, "--offset", "300", "--count", "300"], check=True, stdout=subprocess.DEVNULL)
    # Flagged relative, so that its map's scale is fitted and optimised as PyDNet's is. Measured 0.062 m (one
    # continuous run of all 600 frames, aligned on its first 300 poses: 0.068 m on the last 300; RGB-D 0.056 m).
    reuse(tmp, second, "simulated network",
          ["--depth-source", "simulated", "--set", "simulated_network.relative=true"], 0.10, "the issue's target")
    # Measured 0.142 m: the map itself ends 0.09 m off, and PyDNet's scale differs between the halves of
    # the sequence; one continuous run of all 600 frames, aligned on its first 300 poses, is 0.186 m off on
    # the last 300 by this measure (docs/library.md, "Map save and load").
    mapdir = reuse(tmp, second, "PyDNet", [], 0.20, "PyDNet's scale does not hold across the room; a map not used is metres off")
    # A map of another camera: the same map at another processing size.
    c = run(["--dataset", second, "--max-frames", "5", "--width", "256", "--height", "192", "--out",
             os.path.join(tmp, "c"), "--load-map", mapdir])
    errors = [l for l in (c.stdout + c.stderr).splitlines() if l.startswith("cnnslam: error:")]
    check(c.returncode == 1 and len(errors) == 1 and "another camera" in errors[0],
          "a map of another camera is one clear error: " + (errors[0] if errors else c.stderr[-200:]))
    index = os.path.join(mapdir, "map.json")
    j = json.load(open(index))
    j["version"] = 99
    json.dump(j, open(index, "w"))
    d = run(["--dataset", second, "--max-frames", "5", "--out", os.path.join(tmp, "d"), "--load-map", mapdir])
    errors = [l for l in (d.stdout + d.stderr).splitlines() if l.startswith("cnnslam: error:")]
    check(d.returncode == 1 and len(errors) == 1 and "version 99" in errors[0],
          "a map of another version is one clear error: " + (errors[0] if errors else d.stderr[-200:]))
finish()
