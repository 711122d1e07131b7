# NANORAMP (§8.1.1, Fig. 8.1): an outdoor ramp up onto a raised walkway whose far
# end and sides drop off to the ground. The robot climbs the ramp (5.7 deg) and drives
# along the walkway toward its end, stopping short of the drop-off edge.
format: safetymap-scene/1
name: nano-ramp
seed: 1
bounds: [-2.0, -3.0, 14.0, 6.0]
floor: {height: 0.0, material: asphalt}
robot:
  start: [0.0, 1.5, 0.0]
  route: [[4.0, 1.5], [10.0, 1.5], [10.0, 2.0]]
  speed: 0.5
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -20.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: null}
objects:
  - {type: ramp, name: ramp, start: [3.0, 1.5], yaw_deg: 0.0, length: 3.0, width: 1.5, rise: 0.3, material: concrete}
  - {type: platform, name: walkway, center: [9.0, 1.5], size: [6.0, 3.0], top: 0.3, material: concrete}
  - {type: bench, name: bench, center: [9.0, 2.75], size: [1.5, 0.4], height: 0.75, base: 0.3}
  - {type: pole, name: sign, center: [1.0, 3.5], radius: 0.05, height: 2.0}
  - {type: box, name: planter, center: [4.0, -1.5, 0.4], size: [1.0, 1.0, 0.8], material: brick}
