# Fleet file of the `mavlink` backend: one MAVLink connection per real aircraft.
# `./agri fleet --backend mavlink --fleet-file <this file>` starts one bridge_node
# per drone (namespace /drone_<i>) with its `url`; planner, formation, controllers,
# recorder and mission run on the ground station as for the simulation.
# URLs are pymavlink connection strings (udpin:, udpout:, tcp:, serial device).
drones:
  - {id: 0, url: "udpin:0.0.0.0:14550"}
  - {id: 1, url: "udpin:0.0.0.0:14560"}
  - {id: 2, url: "udpin:0.0.0.0:14570"}
  - {id: 3, url: "udpin:0.0.0.0:14580"}
  - {id: 4, url: "udpin:0.0.0.0:14590"}
