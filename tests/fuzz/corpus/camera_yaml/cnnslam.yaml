model: pinhole
width: 640
height: 480
fx: 585.0
fy: 585.0
cx: 320.0
cy: 240.0
distortion: [0.1, -0.2, 0.001, 0.002, 0.03]
