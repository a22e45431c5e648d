# PyFlyt's QuadX-Waypoints-v4 with the flattened waypoint observation (27 dims at context 2).
# Logged: waypoints_reached, completion_rate, collision_rate, out_of_bounds_rate (train/ and eval/).
# Needs the `robots` extra.
defaults:
  - /schema/env/quadx_waypoints@_here_
  - _self_
