# The state of the controller's goal, published by iiwa_sim's sim_node on /iiwa/trajectory_status
# (reliable, transient local, depth 1) at every change. Goals of every kind (a trajectory or position
# command on a topic, an /iiwa/execute_trajectory or /iiwa/follow_joint_trajectory action goal) are
# numbered 1, 2, ... as they arrive; a newer goal replaces (preempts) the current one.

uint8 IDLE=0        # no goal yet (start-up, goal_id 0)
uint8 EXECUTING=1   # accepted and running; reason says what it is and when it starts
uint8 SUCCEEDED=2   # its reference reached the last point and every joint is within 1e-4 rad of it
uint8 PREEMPTED=3   # a newer goal replaced it first
uint8 REJECTED=4    # invalid (reason says why): nothing moved, the current goal carries on
uint8 CANCELED=5    # canceled: the arm stopped smoothly along the trajectory (reason says where)
uint8 ABORTED=6     # stopped by the controller before the end (RCM watchdog, path or goal time
                    # tolerance, /iiwa/stop): the arm at rest along the trajectory; reason says why

builtin_interfaces/Time stamp   # simulation time of the change
uint32 goal_id
uint8 state
string reason
