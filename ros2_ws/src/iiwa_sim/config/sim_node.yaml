# Parameters of sim_node (ROS 2 parameter file): the defaults declared in iiwa_sim/sim_node.py.
sim_node:
  ros__parameters:
    physics_rate: 1000.0            # Hz of sim time: one mj_step each
    publish_rate: 100.0             # Hz of sim time: /joint_states (and /clock)
    # rad, iiwa_joint_1..7: seed_strict's start (rcm_planner config/seed_strict.yaml)
    initial_positions: [0.455635372213, 0.477677823071, 0.385052713752, -0.898410313466,
                        -0.399524854051, 1.087419150574, -0.715610459984]
    real_time_factor: 1.0           # sim time per wall-clock time; 0 = as fast as possible
    publish_clock: false            # publish /clock and stamp joint states with sim time
    scene_file: ""                  # YAML whose obstacles list (table, patient) is drawn; "" = none
