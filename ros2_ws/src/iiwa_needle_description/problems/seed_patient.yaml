# seed_strict (the seed's surgical scene with every check on) and the patient: an operating table and
# a torso (ellipsoid) whose surface holds the seed's port, its outward normal being the seed's "RCM
# orientation". The planner_node default.
name: seed_patient
base: seed_strict           # every key not given here comes from seed_strict.yaml

# The patient lies along y on the table; the torso's semi-axes are 0.25 x 0.35 x 0.20 m. Its centre is
# placed so that the port lies on the surface with the outward normal above:
# centre = port + (rx^2, ry^2, -rz^2) / sqrt(rx^2 + ry^2 + rz^2).
obstacles:
  - {name: table, type: box, center: [0.85, 0.75, 0.096459], size: [0.60, 1.90, 0.192918]}
  - {name: torso, type: ellipsoid, role: patient, center: [0.827104, 0.733661, 0.392918], radii: [0.25, 0.35, 0.20]}
# Ready with the needle outside the patient, above the table: where insertions start.
home: {pose: home}
