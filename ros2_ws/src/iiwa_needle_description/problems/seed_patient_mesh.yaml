# seed_patient with the torso as a triangle mesh (meshes/torso.stl: 5,120 triangles, the seed
# torso's ellipsoid with a sternum ridge along its top; iiwa_needle_description/torso.py makes it).
# The port is the seed's moved onto the mesh (0.2 mm), its normal the mesh's there (0.9 deg from
# the seed's "RCM orientation").
name: seed_patient_mesh
base: seed_patient          # every key not given here comes from seed_patient.yaml
rcm:
  point: [0.695468, 0.475535, 0.47712]            # m, robot base frame
  outward_normal: [-0.5744237068, -0.5891673063, 0.5682598791]
  tolerance: 0.010
  safety_radius: 0.25
  max_tilt: 1.0471975512
start: {pose: seed_start_mesh}  # the seed's start and goal projected onto this port's RCM manifold
goal: {pose: seed_goal_mesh}
obstacles:
  - {name: table, type: box, center: [0.85, 0.75, 0.096459], size: [0.60, 1.90, 0.192918]}
  - {name: torso, type: mesh, role: patient, path: meshes/torso.stl, center: [0.827104, 0.733661, 0.392918]}
