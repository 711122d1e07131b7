# ACESRAMP (dissertation §8.1.1, Figs. 5.5, 6.1, 6.5): a wheelchair ramp going down
# beside a railing; on the far side of the railing the ground drops off to a lower
# level; the drop-off edge (x = 6) is railed only from y = -4.5 to -2.5, so its
# stretch next to the ramp top is an open drop-off. The robot drives toward the ramp
# top (seeing the drop-off edge to its right, the ramp ahead), down the ramp and onto
# the lower level. Ramp slope 5.7 deg
# (0.5 m over 5 m; the dissertation's is "only about 6 degrees").
format: safetymap-scene/1
name: aces-ramp
seed: 0
bounds: [-2.0, -5.0, 14.0, 5.0]
floor: {height: 0.0, material: concrete}
robot:
  start: [0.0, 0.0, 0.0]
  route: [[5.0, 0.0], [12.5, 0.0], [12.5, -2.5]]
  speed: 0.5
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -20.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: null}
objects:
  - {type: platform, name: lower_level, center: [10.0, -1.875], size: [8.0, 5.25], top: -0.5, material: asphalt}
  - {type: ramp, name: ramp, start: [11.0, 0.0], yaw_deg: 180.0, length: 5.0, width: 1.5, rise: 0.5, base: -0.5, railings: left, material: concrete}
  - {type: railing, name: edge_railing, from: [6.0, -4.5], to: [6.0, -2.5], height: 0.9}
  - {type: wall, name: ramp_wall, from: [6.0, 0.85], to: [14.0, 0.85], height: 1.6, thickness: 0.2, base: -0.5}
  - {type: wall, name: back_wall, from: [-2.0, 3.0], to: [6.0, 3.0], height: 2.5, thickness: 0.2}
  - {type: pole, name: lamp, center: [3.0, 2.2], radius: 0.06, height: 2.5}
