# PyDNet (mobilePydnet "optimized_pydnet++"), trained on Matterport3D: single-image RELATIVE depth.
# Weights stay in ../shared/models/pydnet-matterport/ (see its MODEL.md); they are never copied here.
name: pydnet-matterport
task: depth
weights: pydnet_matterport_640x448.onnx
shared_folder: pydnet-matterport
sha256: b3f15fe26aeba9ef10a38e43a2b26f6dc68041993d0b6cb09a6542eea676a41c
size_bytes: 7942476
origin: >-
  FilippoAleotti/mobilePydnet (Aleotti et al., Sensors 2021), Android/app/src/main/assets/optimized_pydnet++.tflite at commit 0fc3030, converted from TFLite to ONNX (opset 11) and checked against a TFLite runtime (correlation 0.99999996)
input:
  width: 640          # fixed input size: the image is resized to 640x448
  height: 448
  channel_order: rgb
  scale: 1/255        # values in [0, 1], no mean / std
  mean: [0, 0, 0]
  std: [1, 1, 1]
output:
  width: 640
  height: 448
  channels: 1
  kind: relative      # larger = farther, unknown scale
  # NOT metric: a nominal scale (metres per output unit) measured on 7-Scenes redkitchen, so that depth maps
  # come out in roughly the right range. Each frame's true scale varies around it (coefficient of variation 0.20).
  scale: 0.148
  train_focal_px: none   # a relative network has no training focal length; eq. 5 does not apply
  ignore_pixels: [[0, 0]]   # the output's top-left pixel is an outlier
scale_calibration: >-
  Nominal only: mean of the per-frame best scale (depth ~ s * output) over 25 frames of 7-Scenes redkitchen
  (every 40th frame) against Kinect depth, as measured in ../shared/models/pydnet-matterport/MODEL.md;
  coefficient of variation 0.20 between frames. Not a metric calibration.
licence: >-
  Code Apache-2.0; the trained model may not be used beyond what Matterport3D's license allows
  (non-commercial research).
notes: Aleotti et al., Sensors 2021 (mobilePydnet), converted from TFLite to ONNX.
