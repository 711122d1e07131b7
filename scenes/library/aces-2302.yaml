# ACES2302 (§8.1.1, Figs. 8.3, 8.7): a landing ending in a downward staircase (the
# drop-off) to a lower hall. The robot drives toward the top of the stairs, stops short
# of the first step and turns along the landing.
format: safetymap-scene/1
name: aces-2302
seed: 3
bounds: [-2.0, -4.0, 12.0, 4.0]
floor: {height: 0.0, material: tile}
robot:
  start: [0.0, 0.0, 0.0]
  route: [[4.8, 0.0], [4.8, 2.5]]
  speed: 0.4
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -20.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: null}
objects:
  - {type: stairs, name: stairs, start: [6.0, 0.0], yaw_deg: 0.0, width: 2.0, steps: 4, rise: -0.17, run: 0.3, material: concrete}
  - {type: platform, name: lower_hall, center: [9.6, 0.0], size: [4.8, 6.0], top: -0.68, material: tile}
  - {type: platform, name: stair_well, center: [6.6, -2.0], size: [1.2, 2.0], top: -0.68, material: tile}
  - {type: platform, name: stair_well_2, center: [6.6, 2.0], size: [1.2, 2.0], top: -0.68, material: tile}
  - {type: railing, name: stair_rail, from: [6.0, -1.1], to: [6.0, -3.0], height: 0.9}
  - {type: wall, name: side_wall, from: [-2.0, -3.2], to: [6.0, -3.2], height: 2.5, thickness: 0.2}
