# Remote Centre of Motion: the port (incision) that the straight tool must pass through.
# All values in the robot base frame (REP 103), SI units.
# A constraint whose tolerance is 0 means "use the node's default constraint".

# Port point [m], robot base frame.
geometry_msgs/Point point

# Unit outward normal of the body wall at the port (pointing out of the patient).
# The seed report's "RCM orientation" [-1, -1, 1] is this normal (normalised).
# The tool's base-to-tip direction must have a negative dot product with it.
# A zero vector disables the orientation and tilt checks.
geometry_msgs/Vector3 outward_normal

# Max distance [m] of the port point from the tool segment (tool base to tip);
# the port's foot point must lie strictly between tool base and tip.
float64 tolerance

# [m] The tip must be inside, the tool base outside, the sphere of this radius around the port.
# 0 = off.
float64 safety_radius

# [rad] Max angle between the tool axis and the inward normal (-outward_normal).
# 0 = half-space check only (the orientation check).
float64 max_tilt
