#!/usr/bin/python3
"""Writes the seed corpus of the readers' fuzz targets into corpus/<reader>/ (Debian's python3 with numpy and
OpenCV; a test fixture, never a runtime dependency). Each seed is small, so a fuzz run mutates real layouts: a
valid file of every kind each reader takes, and the bad inputs found before (a JPEG cut before its end
marker, NaN distortion, unsorted lists, ...). Inputs a fuzz run breaks on go beside them by hand, named
after what they found."""
import hashlib
import os
import struct
import sys
import zlib

import cv2
import numpy as np

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def put(reader, name, data):
    folder = os.path.join(root, reader)
    os.makedirs(folder, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


def encode(ext, image, params=()):
    ok, buf = cv2.imencode(ext, image, list(params))
    assert ok
    return buf.tobytes()


rng = np.random.default_rng(7)
colour = rng.integers(0, 255, (6, 8, 3), dtype=np.uint8)
grey = rng.integers(0, 255, (5, 7), dtype=np.uint8)
put("image", "colour.png", encode(".png", colour))
put("image", "grey.png", encode(".png", grey))
put("image", "colour16.png", encode(".png", (colour.astype(np.uint16) * 257)))
put("image", "bgra.png", encode(".png", np.dstack([colour, np.full((6, 8), 200, np.uint8)])))
jpeg = encode(".jpg", cv2.resize(colour, (16, 16), interpolation=cv2.INTER_NEAREST), (cv2.IMWRITE_JPEG_QUALITY, 80))
put("image", "colour.jpg", jpeg)
put("image", "progressive.jpg", encode(".jpg", colour, (cv2.IMWRITE_JPEG_PROGRESSIVE, 1)))
put("image", "cut_with_eoi.jpg", jpeg[: len(jpeg) * 2 // 3] + b"\xff\xd9")  # refused: its data ends early
put("image", "cut.png", encode(".png", colour)[:-20])  # refused: no IEND
put("image", "colour.tiff", encode(".tiff", colour))
# Headers that claim 20000x20000 pixels (refused before decoding: the decoder would allocate for them first).
png = bytearray(encode(".png", colour))
png[16:24] = struct.pack(">II", 20000, 20000)
png[29:33] = struct.pack(">I", zlib.crc32(bytes(png[12:29])))
put("image", "huge_header.png", bytes(png))
sof = jpeg.find(b"\xff\xc0")
put("image", "huge_header.jpg", jpeg[: sof + 5] + struct.pack(">HH", 20000, 20000) + jpeg[sof + 9:])

depth16 = rng.integers(0, 20000, (6, 8), dtype=np.uint16)
depth16[0, 0] = 65535
put("depth", "depth16.png", encode(".png", depth16))
depthf = rng.random((6, 8), dtype=np.float32) * 4
depthf[0, :4] = [np.nan, np.inf, -1.0, 0.0]
put("depth", "metres.tiff", encode(".tiff", depthf))
put("depth", "eight_bit.png", encode(".png", grey))  # refused: neither 16-bit nor float

put("tum_list", "rgb_and_depth.txt",
    "# color images\n# file: 'x.bag'\n# timestamp filename\n"
    "1305031102.175304 rgb/1305031102.175304.png\n1305031102.211214 rgb/1305031102.211214.png\n"
    "\n---\n"
    "# depth maps\n1305031102.160407 depth/1305031102.160407.png\n1305031102.226738 depth/1305031102.226738.png\n")
put("tum_list", "rgb_only.txt", "0.0 a.png\n0.033 b.png\n0.066 c.png\n")
put("tum_list", "unsorted.txt", "1.0 a.png\n0.5 b.png\n")
put("tum_list", "duplicate.txt", "1.0 a.png\n1.0 b.png\n")
put("tum_list", "far_apart.txt", "1.0 a.png\n2.0 b.png\n---\n5.0 d.png\n6.0 e.png\n")

put("trajectory", "tum.txt",
    "# timestamp tx ty tz qx qy qz qw\n"
    "1305031102.1753 1.3405 0.6266 1.6575 0.6574 0.6126 -0.2949 -0.3248\n"
    "1305031102.2112 1.3303 0.6256 1.6464 0.6579 0.6161 -0.2932 -0.3189\n")
put("trajectory", "nan.txt", "0 0 0 0 0 0 0 1\n1 nan 0 0 0 0 0 1\n")
put("trajectory", "zero_quaternion.txt", "0 0 0 0 0 0 0 0\n")
put("trajectory", "duplicate.txt", "0 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 1\n")
put("trajectory", "short_line.txt", "0 0 0 0 0 0 1\n")

put("camera_yaml", "cnnslam.yaml",
    "model: pinhole\nwidth: 640\nheight: 480\nfx: 585.0\nfy: 585.0\ncx: 320.0\ncy: 240.0\n"
    "distortion: [0.1, -0.2, 0.001, 0.002, 0.03]\n")
put("camera_yaml", "nested.yaml", "camera:\n  width: 320\n  height: 240\n  fx: 300\n  fy: 300\n  cx: 160\n  cy: 120\n")
put("camera_yaml", "nan_distortion.yaml",
    "width: 640\nheight: 480\nfx: 585\nfy: 585\ncx: 320\ncy: 240\ndistortion: [.nan, 0, 0, 0, 0]\n")
put("camera_yaml", "orbslam3.yaml",
    "%YAML:1.0\nFile.version: \"1.0\"\nCamera.type: \"PinHole\"\nCamera1.fx: 517.3\nCamera1.fy: 516.5\n"
    "Camera1.cx: 318.6\nCamera1.cy: 255.3\nCamera1.k1: 0.2624\nCamera1.k2: -0.9531\nCamera1.p1: -0.0054\n"
    "Camera1.p2: 0.0026\nCamera1.k3: 1.1633\nCamera.width: 640\nCamera.height: 480\nCamera.fps: 30\n")
put("camera_yaml", "orbslam2.yaml",
    "%YAML:1.0\nCamera.fx: 535.4\nCamera.fy: 539.2\nCamera.cx: 320.1\nCamera.cy: 247.6\nCamera.k1: 0.0\n"
    "Camera.k2: 0.0\nCamera.p1: 0.0\nCamera.p2: 0.0\nCamera.fps: 30.0\nCamera.RGB: 1\n")
put("camera_yaml", "ros.yaml",
    "image_width: 640\nimage_height: 480\ncamera_name: narrow_stereo\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
    "  data: [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]\ndistortion_model: plumb_bob\n"
    "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.01, -0.02, 0.0, 0.0, 0.0]\n")
put("camera_yaml", "ros_echo.yaml",
    "height: 480\nwidth: 640\ndistortion_model: rational_polynomial\nD: [0.1, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
    "K: [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]\n")
put("camera_yaml", "dso.txt", "RadTan 0.54 0.72 0.5 0.5 0.01 -0.02 0 0\n640 480\ncrop\n640 480\n")
put("camera_yaml", "dso_absolute.txt", "517.3 516.5 318.6 255.3 0 0 0 0\n640 480\nnone\n640 480\n")
put("camera_yaml", "droid.txt", "517.3 516.5 318.6 255.3 0.2624 -0.9531 -0.0054 0.0026 1.1633\n")

depth_card = (
    "name: fuzz-depth\ntask: depth\nweights: w.onnx\norigin: a seed for the fuzz target\n"
    "input:\n  width: 64\n  height: 48\n  channel_order: rgb\n  scale: 1/255\n  mean: [0.485, 0.456, 0.406]\n"
    "  std: [0.229, 0.224, 0.225]\noutput:\n  width: 32\n  height: 24\n  channels: 1\n  kind: %s\n  scale: 0.5\n"
    "  train_focal_px: %s\n  ignore_pixels: [[0, 0], [31, 23]]\nscale_calibration: none, a seed\nlicence: MIT\nnotes: none\n")
put("model_card", "metric.yaml", depth_card % ("metric", "518.8"))
put("model_card", "inverse.yaml", depth_card % ("inverse", "259.4"))
put("model_card", "relative.yaml", depth_card % ("relative", "none"))
put("model_card", "segmentation.yaml",
    "name: fuzz-seg\ntask: segmentation\nweights: w.onnx\ninput:\n  width: 32\n  height: 16\n  channel_order: bgr\n"
    "  scale: 1\n  mean: [72.39, 82.91, 73.16]\n  std: [45.32, 46.15, 44.91]\noutput:\n  width: 32\n  height: 16\n"
    "  channels: 3\nclasses: [road, sky, void]\npalette:\n  - [128, 64, 128]\n  - [70, 130, 180]\n  - [0, 0, 0]\n"
    "licence: MIT\n")
put("model_card", "size_and_sha.yaml",
    "name: fuzz-sha\ntask: depth\nweights: w.onnx\nsize_bytes: 34\n"
    "sha256: %s\n" % hashlib.sha256(b"not a network, only a file to find").hexdigest() +
    "input: {width: 64, height: 48, channel_order: rgb, scale: 1}\noutput: {width: 64, height: 48, kind: relative}\nscale_calibration: none\n")

properties = ("property float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
              "property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
              "property float confidence\nproperty int class\n")


def ply(points, announced=None):
    n = len(points) if announced is None else announced
    head = ("ply\nformat binary_little_endian 1.0\ncomment cnnslam global model\nelement vertex %d\n%send_header\n"
            % (n, properties)).encode()
    body = b"".join(struct.pack("<6f3Bfi", *p) for p in points)
    return head + body


pts = [(0.1, 0.2, 1.5, 0, 0, -1, 200, 100, 50, 2.5, 3), (-0.3, 0.1, 2.0, 0, 0.6, -0.8, 10, 20, 30, 1.0, -1)]
put("ply", "two_points.ply", ply(pts))
put("ply", "empty.ply", ply([]))
put("ply", "truncated.ply", ply(pts)[:-7])
put("ply", "announces_more.ply", ply(pts, announced=1000))
put("ply", "nan_position.ply", ply([(float("nan"), 0, 1, 0, 0, -1, 1, 2, 3, 1.0, 0)]))
put("ply", "ascii.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1.0\n")
print("corpus written to", root, file=sys.stderr)
