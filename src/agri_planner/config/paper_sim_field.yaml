# The paper's simulation field (§4.1): 150 m along x (east), 90 m along y (north),
# local ENU metres. Keep-out = R0 + keepout_margin_m for every drone.
name: paper-simulation
keepout_margin_m: 1.0
boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]
obstacles:
  - {name: tree, center: [20, 3], radius_m: 3.0}
  - {name: water_tower, center: [60, 57], radius_m: 7.5}
  - {name: pylon, center: [120, 85], radius_m: 5.0}
