# The default scenario of the fleet (docs/ARCHITECTURE.md, "Mission lifecycle"):
# 5 drones on the paper's simulation field (agri_planner/config/paper_sim_field.yaml),
# spray altitude 5 m, cruise 4 m/s along the passes (2 m/s^2), detours up to 7 m/s
# and 4 m/s^2, transit 6 m/s (the formation's defaults), spray radius 3 m
# (lanes at -12, -6, 0, 6, 12 m), keep-out margin 1 m (in the field file),
# minimum separation 4 m, homes on a line 10 m south of the field, 8 m apart
# (x = 59..91 m, midway along the field as the formation's own defaults). Lockstep at 100 Hz control, RK4 at 1 kHz.
#
# ROS 2 params-file format: one section per node name. Every node of the fleet
# gets this file (`--params-file`); `agri_bringup.fleet` adds what depends on the
# run (n_drones, homes for other fleet sizes, bag path, field file, seed).
#
# Node names: planner, formation, sim, controller_container, controller
# (per-drone, /drone_<i>/controller), recorder, mission.
planner:
  ros__parameters:
    # no use_sim_time: the planner's timers must not wait for a /clock that
    # itself waits for the plan (lockstep step 0 waits for the references).
    method: apf              # the paper's improved APF
    n_drones: 5
    spray_radius_m: 3.0
    altitude_m: 5.0
    speed_mps: 4.0
    accel_mps2: 2.0
    # turn_speed_mps: fleet.py sets 2.0 for the MAVLink backends (0 = cruise in lockstep):
    # the rigid formation turns in trail, and 2 m/s keeps 4 m with one drone 1 s late;
    # turn_cap_from_deg 48: only where the turn heads > 48 deg from the passes.
formation:
  ros__parameters:
    n_drones: 5
    spacing_m: 6.0
    frame: world
    # Planned 0.1 m above the 4 m the mission must keep: beside the pylon the plan
    # sits exactly on this limit, and a few cm of tracking error would otherwise
    # bring the flown separation under 4 m (3.99988 m seen in the integration test).
    min_separation_m: 4.1
    spray_radius_m: 3.0
    homes_x_m: [59.0, 67.0, 75.0, 83.0, 91.0]
    homes_y_m: [-10.0, -10.0, -10.0, -10.0, -10.0]
    altitude_m: 5.0
    # max_speed_mps, max_accel_mps2 and transit_speed_mps: the formation's defaults
    # (detours up to 7 m/s and 4 m/s^2, transit 6 m/s; agri_formation/config.py).
    # desync_tolerance_s: fleet.py sets 1.0 s for the MAVLink backends (0 in lockstep).
sim:
  ros__parameters:
    n_drones: 5
    control_rate_hz: 100.0
    integration_rate_hz: 1000.0
    lockstep: true
    resend_period_s: 0.2
    lockstep_drone_timeout_s: 0.5   # a silent controller is dropped from the lockstep and its drone holds
    state_transport: fleet          # /fleet/state only: one message per step (see agri_bringup/README.md)
    seed: 0
    initial_positions: [59.0, -10.0, 0.0, 67.0, -10.0, 0.0, 75.0, -10.0, 0.0, 83.0, -10.0, 0.0, 91.0, -10.0, 0.0]
controller_container:
  ros__parameters:
    use_sim_time: true
    drone_ids: [0, 1, 2, 3, 4]
    method: smc
    control_rate_hz: 100.0
    lockstep: true
    require_reference: true
    status_rate_hz: 2.0
/**/controller:   # per-drone controller_node, namespace /drone_<i>
  ros__parameters:
    use_sim_time: true
    method: smc
    control_rate_hz: 100.0
    lockstep: true
    require_reference: true
    status_rate_hz: 2.0
    state_topic: /fleet/state
recorder:
  ros__parameters:
    use_sim_time: true
    flush_period_s: 0.5
mission:
  ros__parameters:
    # sim time from the status stamps, not /clock: a /clock subscriber runs a
    # callback every control step (agri_bringup.fleet also sets this for the run)
    use_sim_time: false
    n_drones: 5
    status_timeout_s: 3.0
    report_period_s: 1.0
