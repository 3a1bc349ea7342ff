# The paper's field-test field: 150 m along x (east), 90 m along y (north), local
# ENU metres, three poles of R0 1.5 m. Keep-out = R0 + keepout_margin_m.
# paper_field_test.geojson is the same field at a WGS84 origin.
name: paper-field-test
keepout_margin_m: 1.0
boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]
obstacles:
  - {name: pole_1, center: [22, 40], radius_m: 1.5}
  - {name: pole_2, center: [68, 61], radius_m: 1.5}
  - {name: pole_3, center: [95, 82], radius_m: 1.5}
