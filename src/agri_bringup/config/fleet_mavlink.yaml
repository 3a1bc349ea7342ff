# Fleet file of the `mavlink` backend: one MAVLink connection per real aircraft.
# `./agri fleet --backend mavlink --fleet-file <this file> --field FIELD` starts one
# bridge_node per drone (namespace /drone_<i>) with its `url`; planner, formation,
# controllers, recorder and mission run on the ground station as for the simulation.
# FIELD must state the field frame's WGS84 origin (GeoJSON, or `origin:` in YAML): each
# bridge places its aircraft on the field from its EKF origin (GPS_GLOBAL_ORIGIN).
# URLs are pymavlink connection strings (udpin:, udpout:, tcp:, serial device).
drones:
  - {id: 0, url: "udpin:0.0.0.0:14550"}
  - {id: 1, url: "udpin:0.0.0.0:14560"}
  - {id: 2, url: "udpin:0.0.0.0:14570"}
  - {id: 3, url: "udpin:0.0.0.0:14580"}
  - {id: 4, url: "udpin:0.0.0.0:14590"}
