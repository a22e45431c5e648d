# PyFlyt's QuadX-Waypoints-v4 with the flattened waypoint observation (27 dims at context 2).
# Logged: waypoints_reached, completion_rate, collision_rate, out_of_bounds_rate (train/ and eval/).
# Needs the `robots` extra.
builder: quadx_waypoints
task: QuadX-Waypoints        # a label: the builder makes PyFlyt/QuadX-Waypoints-v4
version: v4
num_targets: 4                # waypoints per episode
context_length: 2             # waypoints visible to the policy (FlattenWaypointEnv)
max_episode_steps: 300        # 10 s at 30 Hz (the env spec sets none); collisions terminate
kwargs: {}
