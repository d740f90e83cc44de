# Named configurations of the KUKA LBR iiwa 7 R800 with the needle [rad], iiwa_joint_1..7. Problems
# (problems/*.yaml) and the simulator (initial_pose) refer to them by name.
#
# The seed report's start / goal, raw_deg [26, 27, 22, -51, -23, 62, -41] and [44, 23, 15, -44, -37,
# 80, 0], lie 10.8 mm and 7.99 mm off its RCM; projected onto the exact RCM manifold of its port
# (min-norm Gauss-Newton: rcm_planner.core.project_to_rcm reproduces them to 1e-10) they become:
seed_start: [0.455635372213, 0.477677823071, 0.385052713752, -0.898410313466, -0.399524854051, 1.087419150574, -0.715610459984]
seed_goal: [0.767859239666, 0.405778278915, 0.26201499945, -0.773364782178, -0.643773721475, 1.401041515405, -1.4050646e-05]
# The same projected onto the RCM manifold of seed_patient_mesh's port (the seed's moved 0.2 mm onto
# the mesh torso): 0.075 and 0.10 mrad from the above, on the manifold as OMPL's constrained spaces
# need their start and goal.
seed_start_mesh: [0.455672026576, 0.477648244719, 0.385084467213, -0.898374074444, -0.399514945784, 1.08738734982, -0.715610458361]
seed_goal_mesh: [0.767917665903, 0.405761058684, 0.262063720356, -0.773327673371, -0.643754473333, 1.40098843928, -1.40470269068e-05]
# Ready with the needle outside the seed_patient torso, above the table: where insertions start.
home: [0.3, 0.0, 0.0, -1.3, 0.0, 0.5, 0.0]
