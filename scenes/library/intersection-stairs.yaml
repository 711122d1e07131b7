# Fig. 8.12 style (§8.5.2): a "+" crossing of three 3 m wide corridors where the fourth
# arm (east) is a downward staircase into a lower hall, railed along both sides
# (posts every metre, top rail 0.9 m up) with its top edge (x = 2.5) open. A robot in
# the crossing sees a T: its gateways lead west, north and south; the staircase is a
# drop-off. A laser 0.3 m above the floor sees the corridor walls and the railing posts
# (islands, removed by the gateway algorithm) but passes over the stairwell, so its
# map shows a fourth way out, east: a "+". The robot drives in from the west, looks
# north and south with the camera panning (§8.5) and stops in the crossing facing east.
format: safetymap-scene/1
name: intersection-stairs
seed: 7
bounds: [-8.0, -8.0, 10.0, 8.0]
floor: {height: 0.0, material: tile}
robot:
  start: [-6.0, 0.0, 0.0]
  route: [[0.0, 0.0], [0.0, 0.5], [0.0, -0.5], [0.3, 0.0]]
  speed: 0.4
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -20.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: {amplitude_deg: 25.0, period_s: 4.0}}
objects:
  - {type: wall, name: west_n, from: [-8.0, 1.6], to: [-1.5, 1.6], height: 2.5, thickness: 0.2, material: brick}
  - {type: wall, name: west_s, from: [-8.0, -1.6], to: [-1.5, -1.6], height: 2.5, thickness: 0.2, material: brick}
  - {type: wall, name: north_w, from: [-1.6, 1.5], to: [-1.6, 8.0], height: 2.5, thickness: 0.2, material: brick}
  - {type: wall, name: north_e, from: [1.6, 1.5], to: [1.6, 8.0], height: 2.5, thickness: 0.2, material: brick}
  - {type: wall, name: south_w, from: [-1.6, -1.5], to: [-1.6, -8.0], height: 2.5, thickness: 0.2, material: brick}
  - {type: wall, name: south_e, from: [1.6, -1.5], to: [1.6, -8.0], height: 2.5, thickness: 0.2, material: brick}
  - {type: wall, name: east_n, from: [1.5, 1.6], to: [10.0, 1.6], height: 2.5, thickness: 0.2, material: brick}
  - {type: wall, name: east_s, from: [1.5, -1.6], to: [10.0, -1.6], height: 2.5, thickness: 0.2, material: brick}
  - {type: stairs, name: stairs, start: [2.5, 0.0], yaw_deg: 0.0, width: 1.6, steps: 4, rise: -0.17, run: 0.3, material: concrete}
  - {type: platform, name: lower_hall, center: [6.85, 0.0], size: [6.3, 1.6], top: -0.68, material: tile}
  - {type: railing, name: rail_n, from: [2.5, 0.85], to: [10.0, 0.85], height: 0.9}
  - {type: railing, name: rail_s, from: [2.5, -0.85], to: [10.0, -0.85], height: 0.9}
