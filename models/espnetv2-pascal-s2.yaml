# ESPNetv2 s2.0 (4.0 MB, more accurate; about 0.2-0.26 s on 2 cores): semantic segmentation, PASCAL VOC, 21 classes.
# Weights stay in ../shared/models/espnetv2-pascal/ (see its MODEL.md); they are never copied here.
name: espnetv2-pascal-s2
task: segmentation
weights: espnetv2_s2.0_pascal_384x384.onnx
shared_folder: espnetv2-pascal
sha256: 113c797278ec0bb693aea1ea305c06a2244bb32e4a62e149aa1f705f0fe2d576
size_bytes: 3987258
origin: >-
  sacmehta/EdgeNets (Mehta et al., CVPR 2019), model_zoo/espnetv2/espnetv2_s_2.0_pascal_384x384.pth, exported to ONNX (opset 11) with PyTorch 1.13 (adaptive average pooling replaced by an exact equivalent)
input:
  width: 384          # fixed input size
  height: 384
  channel_order: rgb
  scale: 1/255
  mean: [0.485, 0.456, 0.406]   # ImageNet normalisation, RGB order
  std: [0.229, 0.224, 0.225]
output:
  width: 384
  height: 384
  channels: 21        # class logits; softmax gives probabilities
classes: [background, aeroplane, bicycle, bird, boat, bottle, bus, car, cat, chair, cow, diningtable, dog, horse, motorbike, person, pottedplant, sheep, sofa, train, tvmonitor]
palette:              # RGB, the PASCAL VOC colour map
  - [0, 0, 0]
  - [128, 0, 0]
  - [0, 128, 0]
  - [128, 128, 0]
  - [0, 0, 128]
  - [128, 0, 128]
  - [0, 128, 128]
  - [128, 128, 128]
  - [64, 0, 0]
  - [192, 0, 0]
  - [64, 128, 0]
  - [192, 128, 0]
  - [64, 0, 128]
  - [192, 0, 128]
  - [64, 128, 128]
  - [192, 128, 128]
  - [0, 64, 0]
  - [128, 64, 0]
  - [0, 192, 0]
  - [128, 192, 0]
  - [0, 64, 128]
licence: MIT (LICENSE.EdgeNets in ../shared/models/espnetv2-pascal/)
notes: Mehta et al., ESPNetv2, CVPR 2019 (sacmehta/EdgeNets), exported to ONNX with PyTorch 1.13.
