name: fuzz-depth
task: depth
weights: w.onnx
origin: a seed for the fuzz target
input:
  width: 64
  height: 48
  channel_order: rgb
  scale: 1/255
  mean: [0.485, 0.456, 0.406]
  std: [0.229, 0.224, 0.225]
output:
  width: 32
  height: 24
  channels: 1
  kind: metric
  scale: 0.5
  train_focal_px: 518.8
  ignore_pixels: [[0, 0], [31, 23]]
scale_calibration: none, a seed
licence: MIT
notes: none
