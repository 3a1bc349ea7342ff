# formation_node parameters: the default scenario (docs/ARCHITECTURE.md, Mission lifecycle).
# ros2 run agri_formation formation_node --ros-args --params-file <this file>
formation:
  ros__parameters:
    n_drones: 5              # lanes at -12, -6, 0, +6, +12 m
    spacing_m: 6.0           # spray diameter (2 x 3 m): the swaths abut
    frame: world             # world: the paper's rigid offsets; path: turn with the heading
    min_separation_m: 4.0
    max_speed_mps: 7.0       # a detouring drone may outrun the 4 m/s cruise (vehicle: ~10 m/s)
    max_accel_mps2: 4.0      # detour manoeuvres (vehicle: 35 deg tilt, ~6.9 m/s^2)
    field_margin_m: -1.0     # < 0: the field's keep-out margin plus the tracking buffer (1.25 m) while spraying
    turn_margin_m: 20.0      # the planner's route turns up to 20 m outside the field
    spray_radius_m: 3.0
    detour_max_curvature_per_m: 1.5   # tighter: less over/under-spray, longer mission
    section_control: true    # detouring drones switch their valve to spray less twice and miss less
    section_min_new_fraction: 0.9
    field_file: ""           # empty: take the field from /fleet/field
    homes_x_m: [0.0]         # one value: the default home line
    homes_y_m: [0.0]
    home_y_m: -10.0          # homes on a line 10 m south of the field
    home_spacing_m: 8.0
    altitude_m: 5.0
    transit_speed_mps: 6.0
    desync_tolerance_s: 0.0  # > 0: transit/return keep desync_separation_m with one drone this late (real fleets: 1.0)
    desync_separation_m: 4.0
