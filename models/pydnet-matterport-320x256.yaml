# PyDNet (mobilePydnet "optimized_pydnet++", Matterport3D), the same weights as pydnet-matterport.yaml run on a
# 320x256 input FOR SPEED: the network is fully convolutional up to its last layer, which resizes to a fixed
# 640x448 output. Measured here (`cnnslam predict --every 24` on 7-Scenes redkitchen frames 0-599, 25 frames):
# within 10% of the Kinect depth at each frame's best scale 28.9% (640x448: 29.9%), abs-rel 0.250 (0.289);
# about 2.7 times faster per forward pass on 2 cores. Inputs whose sides are not multiples of 64 (320x224)
# fail inside the network (its skip connections no longer line up).
# Weights stay in ../shared/models/pydnet-matterport/ (see its MODEL.md); they are never copied here.
name: pydnet-matterport-320x256
task: depth
weights: pydnet_matterport_640x448.onnx
shared_folder: pydnet-matterport
sha256: b3f15fe26aeba9ef10a38e43a2b26f6dc68041993d0b6cb09a6542eea676a41c
size_bytes: 7942476
origin: >-
  FilippoAleotti/mobilePydnet (Aleotti et al., Sensors 2021), Android/app/src/main/assets/optimized_pydnet++.tflite at commit 0fc3030, converted from TFLite to ONNX (opset 11) and checked against a TFLite runtime (correlation 0.99999996)
input:
  width: 320
  height: 256
  channel_order: rgb
  scale: 1/255        # values in [0, 1], no mean / std
  mean: [0, 0, 0]
  std: [1, 1, 1]
output:
  width: 640          # the network's last layer resizes to 640x448 whatever the input
  height: 448
  channels: 1
  kind: relative      # larger = farther, unknown scale
  # NOT metric: the 640x448 card's nominal scale times the ratio of the two inputs' mean best per-frame scales
  # on the same 25 frames (0.774 / 1.125).
  scale: 0.102
  train_focal_px: none   # a relative network has no training focal length; eq. 5 does not apply
  ignore_pixels: [[0, 0]]   # the output's top-left pixel is an outlier
scale_calibration: >-
  Nominal only: the 640x448 card's nominal scale (0.148) times 0.774 / 1.125, the mean best per-frame scales of
  the 320x256 and the 640x448 input over every 24th frame of 7-Scenes redkitchen frames 0-599 against Kinect
  depth. Not a metric calibration.
licence: >-
  Code Apache-2.0; the trained model may not be used beyond what Matterport3D's license allows
  (non-commercial research).
notes: Aleotti et al., Sensors 2021 (mobilePydnet), converted from TFLite to ONNX; a smaller input of the same ONNX.
