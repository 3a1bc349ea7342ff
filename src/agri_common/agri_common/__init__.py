"""Shared ROS-free core of the agri stack.

- :mod:`agri_common.types`: per-drone state, reference and command value types;
- :mod:`agri_common.trajectory`: sampled trajectories;
- :mod:`agri_common.vehicle`: vehicle parameters;
- :mod:`agri_common.field`: the field model and its loaders;
- :mod:`agri_common.coverage`: the spray coverage raster used by planning and reporting;
- :mod:`agri_common.msg_convert`: conversions to and from agri_msgs (imports message
  types, never rclpy);
- :mod:`agri_common.errors`: the exceptions.
"""
