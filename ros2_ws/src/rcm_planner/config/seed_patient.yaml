# The seed's surgical scene with every check on, and the patient: an operating table and a torso
# (ellipsoid) whose surface holds the seed's port, its outward normal being the seed's "RCM
# orientation". The planner_node default; the benchmark keeps seed_strict (no patient).
# Robot: KUKA LBR iiwa 7 R800, standard DH (a = 0; alpha = -90, 90, 90, -90, -90, 90, 0 deg;
# d = 0.34, 0, 0.40, 0, 0.40, 0, 0.126 m), needle 0.519 m along the flange +z axis.
name: seed_patient
robot: iiwa7_r800_needle
rcm:
  point: [0.695342, 0.475406, 0.477245]          # m, robot base frame
  outward_normal: [-0.5773502692, -0.5773502692, 0.5773502692]   # the seed's "RCM orientation" [-1,-1,1], normalised
  tolerance: 0.010                                # m: the seed report's "RCM size"
  safety_radius: 0.25                             # m: tip inside, tool base outside (0.2 m as in the seed would reject the start)
  max_tilt: 1.0471975512                          # rad (60 deg) between tool axis and the inward normal
checks: {orientation: true, safety_radius: true, self_collision: true, joint_limits: true, edges: dense}
# The seed's start/goal (deg) lie 10.8 mm and 7.99 mm off the RCM; projected onto the exact RCM
# manifold (min-norm Gauss-Newton) they become these (rad). Raw values kept for reference.
start:
  raw_deg: [26, 27, 22, -51, -23, 62, -41]
  q: [0.455635372213, 0.477677823071, 0.385052713752, -0.898410313466, -0.399524854051, 1.087419150574, -0.715610459984]
goal:
  raw_deg: [44, 23, 15, -44, -37, 80, 0]
  q: [0.767859239666, 0.405778278915, 0.26201499945, -0.773364782178, -0.643773721475, 1.401041515405, -1.4050646e-05]
goal_tolerance: 0.005      # rad, joint-space L2
max_iterations: 300        # for rrt_star / informed_rrt_star, as in the seed

# The patient lies along y on the table; the torso's semi-axes are 0.25 x 0.35 x 0.20 m. Its centre is
# placed so that the port lies on the surface with the outward normal above:
# centre = port + (rx^2, ry^2, -rz^2) / sqrt(rx^2 + ry^2 + rz^2).
obstacles:
  - {name: table, type: box, center: [0.85, 0.75, 0.096459], size: [0.60, 1.90, 0.192918]}
  - {name: torso, type: ellipsoid, role: patient, center: [0.827104, 0.733661, 0.392918], radii: [0.25, 0.35, 0.20]}
# A ready pose with the needle outside the patient, above the table: where insertions start.
home:
  q: [0.3, 0.0, 0.0, -1.3, 0.0, 0.5, 0.0]
