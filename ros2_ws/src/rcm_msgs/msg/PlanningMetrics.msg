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
# [rad] The same of the search's path, before shortcutting: where the planners differ.
# NaN for an insertion or retraction.
float64 search_path_length
# [rad] Cost of the search's first solution: its length plus the rest of the way to the goal
# (joint-space L2). rrt_star and informed_rrt_star go on lowering it (their
# improvement_iterations): to search_path_length + distance_to_goal; the others return it.
# NaN for an insertion or retraction.
float64 first_solution_cost
# Iteration that found the first solution (0: start and goal connected directly).
uint32 first_solution_iteration
# [rad] Joint-space L2 distance of the last waypoint to the goal configuration.
float64 distance_to_goal
# [m] Max distance of the port point from the tool segment over the densely interpolated path.
float64 max_rcm_error
# Number of waypoints in the returned trajectory.
uint32 waypoints
