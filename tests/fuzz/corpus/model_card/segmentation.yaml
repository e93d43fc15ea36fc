name: fuzz-seg
task: segmentation
weights: w.onnx
input:
  width: 32
  height: 16
  channel_order: bgr
  scale: 1
  mean: [72.39, 82.91, 73.16]
  std: [45.32, 46.15, 44.91]
output:
  width: 32
  height: 16
  channels: 3
classes: [road, sky, void]
palette:
  - [128, 64, 128]
  - [70, 130, 180]
  - [0, 0, 0]
licence: MIT
