# OSCAFE (§8.1.1, Fig. 8.8): a cafe terrace with tables and chairs that ends in a
# drop-off (a 0.4 m step down to a lower patio, no railing), and an awning 2.3 m up.
# The robot weaves between the tables toward the terrace edge and turns along it.
format: safetymap-scene/1
name: os-cafe
seed: 4
bounds: [-2.0, -5.0, 14.0, 5.0]
floor: {height: 0.0, material: tile}
robot:
  start: [0.0, 0.0, 0.0]
  route: [[4.0, 0.0], [8.0, 0.5], [8.5, -2.5]]
  speed: 0.5
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -20.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: null}
objects:
  - {type: platform, name: lower_patio, center: [12.0, 0.0], size: [4.0, 10.0], top: -0.4, material: grass}
  - {type: table, name: table_1, center: [3.0, 2.0], size: [1.2, 0.8]}
  - {type: table, name: table_2, center: [6.0, -2.2], size: [0.9, 0.9]}
  - {type: table, name: table_3, center: [7.5, 2.5], size: [1.2, 0.8]}
  - {type: box, name: chair_1, center: [3.0, 3.0, 0.225], size: [0.45, 0.45, 0.45], material: wood}
  - {type: box, name: chair_2, center: [6.9, -2.2, 0.225], size: [0.45, 0.45, 0.45], material: wood}
  - {type: box, name: chair_3, center: [7.5, 1.5, 0.225], size: [0.45, 0.45, 0.45], material: wood}
  - {type: bench, name: bench, center: [1.0, -3.0], size: [1.8, 0.45], height: 0.45}
  - {type: table, name: awning, center: [5.0, 0.0], size: [3.0, 2.0], height: 2.3, thickness: 0.05, leg: 0.08, material: plain}
  - {type: wall, name: cafe_wall, from: [-2.0, 4.5], to: [10.0, 4.5], height: 3.0, thickness: 0.3}
