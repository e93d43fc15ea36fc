camera:
  width: 320
  height: 240
  fx: 300
  fy: 300
  cx: 160
  cy: 120
