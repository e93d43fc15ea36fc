# ESPNetv2 s1.0 (1.8 MB, faster; about 0.16-0.2 s on 2 cores): semantic segmentation, PASCAL VOC, 21 classes.
# Weights stay in ../shared/models/espnetv2-pascal/ (see its MODEL.md); they are never copied here.
name: espnetv2-pascal-s1
task: segmentation
weights: espnetv2_s1.0_pascal_384x384.onnx
shared_folder: espnetv2-pascal
sha256: 9164e12bdaa033ce0572f4dcc8dbd098583dacbb16eb24eabef2c45178dca0b8
size_bytes: 1761729
origin: >-
  sacmehta/EdgeNets (Mehta et al., CVPR 2019), model_zoo/espnetv2/espnetv2_s_1.0_pascal_384x384.pth, exported to ONNX (opset 11) with PyTorch 1.13 (adaptive average pooling replaced by an exact equivalent)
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
