# Fig. 8.13 style (§8.5.2): a cluttered sidewalk, 2.6 m wide and 0.15 m above the road,
# with a building wall on its right, a bench against the wall and a lamp post near the
# kerb; on its left the kerb is a drop-off to the road, where cars are parked 0.5 m
# from it with 1.8 m gaps. The local topology of the sidewalk is a path with two
# gateways (east, west). A laser 0.3 m above the sidewalk sees the cars, the wall,
# the bench's legs and the post but not the kerb: between the cars it sees free road,
# which opens ways out to the left and leaves the road "safe". Cars are textured boxes
# (wood: block matching needs texture); the camera pans (§8.5).
format: safetymap-scene/1
name: sidewalk-cars
seed: 8
bounds: [-10.0, -4.0, 12.0, 7.0]
floor: {height: 0.0, material: asphalt}
robot:
  start: [-6.0, 0.0, 0.0]
  route: [[7.0, 0.0]]
  speed: 0.5
  radius: 0.3
  height: 1.4
  max_step: 0.05
  max_slope_deg: 10.0
camera: {height: 1.2, pitch_deg: -20.0, hfov_deg: 45.0, width: 640, height_px: 480, baseline: 0.09, fps: 10, noise: {pixel_sigma: 2.0}, pan: {amplitude_deg: 25.0, period_s: 4.0}}
objects:
  - {type: platform, name: sidewalk, center: [1.0, 0.0], size: [22.0, 2.6], top: 0.15, material: concrete}
  - {type: wall, name: building, from: [-10.0, -1.4], to: [12.0, -1.4], height: 3.0, thickness: 0.2, material: brick}
  - {type: bench, name: bench, center: [3.0, -1.0], size: [1.5, 0.45], height: 0.45, base: 0.15}
  - {type: pole, name: lamp, center: [-2.5, 0.8], radius: 0.06, height: 3.0, base: 0.15}
  - {type: box, name: car_1, center: [-7.0, 2.7, 0.725], size: [4.2, 1.8, 1.45], material: wood}
  - {type: box, name: car_2, center: [-1.0, 2.7, 0.725], size: [4.2, 1.8, 1.45], material: wood}
  - {type: box, name: car_3, center: [5.0, 2.7, 0.725], size: [4.2, 1.8, 1.45], material: wood}
  - {type: box, name: car_4, center: [11.0, 2.7, 0.725], size: [4.2, 1.8, 1.45], material: wood}
