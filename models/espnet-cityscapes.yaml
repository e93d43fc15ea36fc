# ESPNet (v1) semantic segmentation, Cityscapes: 19 train ids + void. For outdoor / street sequences.
# Fully convolutional; native 1024x512, run here at 512x256 FOR SPEED (about 75 ms instead of 0.3-0.45 s on
# 2 cores), at some cost in accuracy on small objects.
# Weights stay in ../shared/models/espnet-cityscapes/ (see its MODEL.md); they are never copied here.
name: espnet-cityscapes
task: segmentation
weights: espnet_p_2_q_8.onnx
shared_folder: espnet-cityscapes
sha256: da5213cf9bac66ed96abeea28d1ffc530b106fbb74890e4af7fc9dfcefc2c051
size_bytes: 1517989
origin: >-
  sacmehta/ESPNet (Mehta et al., ECCV 2018), pretrained/decoder/espnet_p_2_q_8.pth, exported to ONNX (opset 11) with PyTorch 1.13
input:
  width: 512
  height: 256
  channel_order: bgr
  scale: 1            # 0-255 values
  mean: [72.39, 82.91, 73.16]   # BGR order
  std: [45.32, 46.15, 44.91]
output:
  width: 512
  height: 256
  channels: 20
classes: [road, sidewalk, building, wall, fence, pole, traffic light, traffic sign, vegetation, terrain, sky,
          person, rider, car, truck, bus, train, motorcycle, bicycle, void]
palette:              # RGB, the Cityscapes colours; void black
  - [128, 64, 128]
  - [244, 35, 232]
  - [70, 70, 70]
  - [102, 102, 156]
  - [190, 153, 153]
  - [153, 153, 153]
  - [250, 170, 30]
  - [220, 220, 0]
  - [107, 142, 35]
  - [152, 251, 152]
  - [70, 130, 180]
  - [220, 20, 60]
  - [255, 0, 0]
  - [0, 0, 142]
  - [0, 0, 70]
  - [0, 60, 100]
  - [0, 80, 100]
  - [0, 0, 230]
  - [119, 11, 32]
  - [0, 0, 0]
licence: MIT (LICENSE.ESPNet in ../shared/models/espnet-cityscapes/); Cityscapes' own terms may apply to the weights.
notes: Mehta et al., ESPNet, ECCV 2018 (sacmehta/ESPNet), pretrained/decoder/espnet_p_2_q_8.pth, PyTorch 1.13 export.
