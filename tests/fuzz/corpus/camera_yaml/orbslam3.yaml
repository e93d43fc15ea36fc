%YAML:1.0
File.version: "1.0"
Camera.type: "PinHole"
Camera1.fx: 517.3
Camera1.fy: 516.5
Camera1.cx: 318.6
Camera1.cy: 255.3
Camera1.k1: 0.2624
Camera1.k2: -0.9531
Camera1.p1: -0.0054
Camera1.p2: 0.0026
Camera1.k3: 1.1633
Camera.width: 640
Camera.height: 480
Camera.fps: 30
