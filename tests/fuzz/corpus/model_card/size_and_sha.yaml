name: fuzz-sha
task: depth
weights: w.onnx
size_bytes: 34
sha256: 637006bb83105df1a9f39c4f769470c138ccd891cd881d4e09543c1caeee3f69
input: {width: 64, height: 48, channel_order: rgb, scale: 1}
output: {width: 64, height: 48, kind: relative}
scale_calibration: none
