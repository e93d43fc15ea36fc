width: 640
height: 480
fx: 585
fy: 585
cx: 320
cy: 240
distortion: [.nan, 0, 0, 0, 0]
