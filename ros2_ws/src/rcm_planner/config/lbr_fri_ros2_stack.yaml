# planner_node on a real LBR iiwa 7 through lbr_fri_ros2_stack (its hardware bring-up with the
# joint_trajectory_controller: FollowJointTrajectory at the action below, joint states on
# /lbr/joint_states, joints lbr_A1..lbr_A7). Overrides planner_node.yaml's defaults:
#
#   planner_node --ros-args --params-file <rcm_planner's share>/config/lbr_fri_ros2_stack.yaml
#
# The planner's model stays urdf/iiwa7_needle.urdf (iiwa 7 R800 with the needle tool): use it only
# with an iiwa 7 carrying that tool. See the README's "Real controllers".
planner_node:
  ros__parameters:
    controller_interface: follow_joint_trajectory
    controller_action: /lbr/joint_trajectory_controller/follow_joint_trajectory
    joint_names: [lbr_A1, lbr_A2, lbr_A3, lbr_A4, lbr_A5, lbr_A6, lbr_A7]
    joint_states_topic: /lbr/joint_states
