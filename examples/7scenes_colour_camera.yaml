# The 7-Scenes colour camera as measured against the dataset's ground-truth motion (docs/robustness.md,
# "The colour camera's focal length, measured"): ORB matches of 284 frame pairs fit the epipolar geometry
# of the ground truth's relative poses best at f = 520, about the Kinect v1 colour camera's nominal 525.
# The dataset's camera-intrinsics.txt (585) is its depth camera's. For monocular runs:
#   cnnslam run --dataset 7scenes-folder --calib examples/7scenes_colour_camera.yaml --out run
# Not for --depth-source sensor: the depth images are the depth camera's (585), not registered to this one.
model: pinhole
width: 640
height: 480
fx: 525
fy: 525
cx: 320
cy: 240
distortion: [0, 0, 0, 0, 0]
