#!/usr/bin/python3
"""cnnslam from Python on a folder in the TUM RGB-D layout (rgb.txt, camera.yaml; `cnnslam synth` writes one).

  PYTHONPATH=build/python /usr/bin/python3 examples/python_tum.py FOLDER [--simulated] [--out trajectory.txt]

Monocular with the depth network by default (its card as `cnnslam run` finds it); --simulated uses the
folder's depth images through the simulated network (rendered sequences). Writes the trajectory after the
pose graph in the TUM format. Needs numpy and OpenCV for Python (Debian: python3-numpy, python3-opencv).
"""
import argparse
import os
import sys

import cv2

import cnnslam


def read_list(path):
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]


def read_camera(path):
    keys = {}
    with open(path) as f:
        for line in f:
            if ":" in line and not line.lstrip().startswith("#"):
                k, v = line.split(":", 1)
                keys[k.strip()] = v.strip()
    try:
        return cnnslam.Camera(int(keys["width"]), int(keys["height"]), float(keys["fx"]), float(keys["fy"]),
                              float(keys["cx"]), float(keys["cy"]))
    except (KeyError, ValueError) as e:
        sys.exit(f"{path}: not a camera file ({e})")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder")
    p.add_argument("--simulated", action="store_true", help="the simulated network on the folder's depth images")
    p.add_argument("--out", default="trajectory.txt")
    a = p.parse_args()
    for name in ("rgb.txt", "camera.yaml") + (("depth.txt",) if a.simulated else ()):
        if not os.path.isfile(os.path.join(a.folder, name)):
            sys.exit(f"{os.path.join(a.folder, name)}: missing")
    camera = read_camera(os.path.join(a.folder, "camera.yaml"))
    config = {"depth_source": "simulated"} if a.simulated else None
    slam = cnnslam.System(camera, config=config, with_depth=a.simulated)
    rgb = read_list(os.path.join(a.folder, "rgb.txt"))
    depth = read_list(os.path.join(a.folder, "depth.txt")) if a.simulated else [None] * len(rgb)
    lost = 0
    for (t, f), d in zip(rgb, depth):
        image = cv2.imread(os.path.join(a.folder, f), cv2.IMREAD_COLOR)
        if image is None:
            sys.exit(f"{os.path.join(a.folder, f)}: cannot read the image")
        depth_image = cv2.imread(os.path.join(a.folder, d[1]), cv2.IMREAD_ANYDEPTH) if d else None
        if slam.track(image, float(t), depth=depth_image) is None:
            lost += 1
    slam.finish()
    trajectory = slam.trajectory()
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        f.write("# cnnslam trajectory (Python API), after the pose graph\n# timestamp tx ty tz qx qy qz qw\n")
        for row in trajectory:
            f.write(f"{row[0]:.6f} " + " ".join(f"{v:.9f}" for v in row[1:]) + "\n")
    os.replace(tmp, a.out)  # atomic: a failure leaves any earlier file whole
    print(f"{len(trajectory)} frames ({lost} lost), {len(slam.keyframes())} key-frames, mode {slam.mode}; wrote {a.out}")


if __name__ == "__main__":
    main()
