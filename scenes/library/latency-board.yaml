# Latency board (§8.3.2, Fig. 8.9): a 1.2 m x 1.0 m board standing on the floor
# straight ahead of the robot. `scenes.library.latency_board(distance, material)`
# moves it (distance from the robot's start to the board's front face) and switches
# between a textured and a `plain` (untextured) face. The robot drives toward the
# board and stops 1 m before it (§8.3.2).
format: safetymap-scene/1
name: latency-board
seed: 5
bounds: [-2.0, -4.0, 10.0, 4.0]
floor: {height: 0.0, material: concrete}
robot:
  start: [0.0, 0.0, 0.0]
  route: [[3.0, 0.0]]
  speed: 0.2
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -10.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: null}
objects:
  - {type: box, name: board, center: [4.025, 0.0, 0.5], size: [0.05, 1.2, 1.0], material: wood}
