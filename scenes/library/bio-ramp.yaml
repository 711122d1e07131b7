# BIORAMP (§8.1.1, Figs. 5.3, 5.6, 8.1(b)): a long corridor with a wheelchair ramp at
# each end of a raised middle section. The robot drives the corridor's length: up the
# first ramp, along the raised floor, down the second ramp.
format: safetymap-scene/1
name: bio-ramp
seed: 2
bounds: [-2.0, -2.5, 22.0, 2.5]
floor: {height: 0.0, material: tile}
robot:
  start: [0.0, 0.0, 0.0]
  route: [[20.0, 0.0]]
  speed: 0.5
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -20.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: null}
objects:
  - {type: ramp, name: ramp_up, start: [3.0, 0.0], yaw_deg: 0.0, length: 3.0, width: 3.0, rise: 0.25, material: tile}
  - {type: platform, name: raised_floor, center: [10.0, 0.0], size: [8.0, 3.0], top: 0.25, material: tile}
  - {type: ramp, name: ramp_down, start: [17.0, 0.0], yaw_deg: 180.0, length: 3.0, width: 3.0, rise: 0.25, material: tile}
  - {type: wall, name: wall_left, from: [-2.0, 1.6], to: [22.0, 1.6], height: 2.5, thickness: 0.2}
  - {type: wall, name: wall_right, from: [-2.0, -1.6], to: [22.0, -1.6], height: 2.5, thickness: 0.2}
