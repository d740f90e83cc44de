"""Bring-up on a full ROS 2 install: `ros2 launch rcm_planner bringup.launch.py`.

The same three nodes as `rcm bringup` (which is what the venv has instead of ros2 launch):
iiwa_sim's simulator, the planner and the MCAP recorder. If any of them dies, the launch shuts down.
    ros2 launch rcm_planner bringup.launch.py record:=false real_time_factor:=0.0
The simulator draws the obstacles of scene_file:=<yaml> (default: config/seed_patient.yaml, the
planner's default problem in config/planner_node.yaml; keep the two in step).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    record = LaunchConfiguration("record")
    sim = Node(package="iiwa_sim", executable="sim_node", name="sim_node", output="screen",
               parameters=[PathJoinSubstitution([FindPackageShare("iiwa_sim"), "config", "sim_node.yaml"]),
                           {"real_time_factor": LaunchConfiguration("real_time_factor"),
                            "scene_file": LaunchConfiguration("scene_file")}])
    planner = Node(package="rcm_planner", executable="planner_node", name="planner_node", output="screen",
                   parameters=[PathJoinSubstitution([FindPackageShare("rcm_planner"), "config",
                                                     "planner_node.yaml"])])
    recorder = Node(package="rcm_planner", executable="recorder_node", name="recorder_node", output="screen",
                    condition=IfCondition(record))
    stop_all = [RegisterEventHandler(OnProcessExit(target_action=node, on_exit=[EmitEvent(event=Shutdown(
        reason=f"{node.node_executable} exited"))])) for node in (sim, planner, recorder)]
    return LaunchDescription([
        DeclareLaunchArgument("record", default_value="true", description="record an MCAP bag"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="simulator speed (0 = as fast as possible)"),
        DeclareLaunchArgument("scene_file",
                              default_value=PathJoinSubstitution([FindPackageShare("rcm_planner"), "config",
                                                                  "seed_patient.yaml"]),
                              description="YAML whose obstacles the simulator draws (the planner's problem)"),
        sim, planner, recorder, *stop_all,
    ])
