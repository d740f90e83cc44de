# Figures of one planning run, all computed by rcm_planner.core.metrics.

# Wall-clock planning time [s], including post-processing.
float64 planning_time
# Planner iterations: samples drawn (0: the search connected start and goal directly; an
# insertion: those of its free-space phases).
uint32 iterations
# Nodes in the search tree(s) at the end.
uint32 nodes
# [rad] Sum of joint-space L2 lengths of every edge of the returned path, start to end.
float64 path_length
# [rad] Joint-space L2 distance of the last waypoint to the goal configuration.
float64 distance_to_goal
# [m] Max distance of the port point from the tool segment over the densely interpolated path.
float64 max_rcm_error
# Number of waypoints in the returned trajectory.
uint32 waypoints
