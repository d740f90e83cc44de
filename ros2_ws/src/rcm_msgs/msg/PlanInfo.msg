# What planner_node planned last, published on /rcm_planner/plan_info (reliable, transient local,
# depth 1): once at start-up (no plan yet: trajectory_points 0) and for every successful plan, so
# that a recording knows the planner's scene and each plan's phases. A plan is the trajectory the
# simulator later reports on /iiwa/active_trajectory (stamped with the start of its execution):
# the same points, so trajectory_points and duration identify it.
# SI units: times in seconds from the trajectory's start.

# The planner node's problem (scene, default constraint and checks), as its `problem` parameter
# names it: a problem of iiwa_needle_description or a YAML path.
string problem

# The service that planned it: "plan" (PlanPath) or "plan_insertion"; "" at start-up.
string service
# The planner that planned it, as named to the service or its default: PlanPath's planner, or
# PlanInsertion's planner of the free-space phases (approach, departure); "" at start-up.
string planner

# header.stamp of the plan's trajectory (as on /rcm_planner/trajectory and in the response).
builtin_interfaces/Time trajectory_stamp
uint32 trajectory_points
# [s] time_from_start of its last point.
float64 duration

# The phases in order and their start times [s]: PlanInsertion's phase_names / phase_starts
# (approach, insertion, rcm_motion; or rcm_motion, retraction, departure); a PlanPath plan is one
# rcm_motion phase from 0.
string[] phase_names
float64[] phase_starts
# [s] When the needle tip passes the port: inward for an insertion (through the port from then on),
# outward for a retraction (through the port until then); -1 = it does not (PlanPath: through
# the port all along).
float64 port_crossing_time

# The constraint the plan keeps (the node's default filled in where the request left it out);
# at start-up the node's default constraint.
RcmConstraint rcm
