height: 480
width: 640
distortion_model: rational_polynomial
D: [0.1, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
K: [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
