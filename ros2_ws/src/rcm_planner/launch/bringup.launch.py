"""Bring-up on a full ROS 2 install: `ros2 launch rcm_planner bringup.launch.py`.

The same three nodes as `rcm bringup` (which is what the venv has instead of ros2 launch):
iiwa_sim's simulator, the planner and the MCAP recorder. If any of them dies, the launch shuts down.
    ros2 launch rcm_planner bringup.launch.py record:=false real_time_factor:=0.0 initial_pose:=home
problem:=<name or YAML> is the planner's problem and the scene the simulator draws; its default is
the planner's own (`problem` in config/planner_node.yaml, read from there).
"""
from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory
from iiwa_needle_description import START_POSE
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PLANNER_PARAMETERS = Path(get_package_share_directory("rcm_planner")) / "config" / "planner_node.yaml"


def default_problem() -> str:
    return yaml.safe_load(PLANNER_PARAMETERS.read_text())["planner_node"]["ros__parameters"]["problem"]


def generate_launch_description():
    problem = LaunchConfiguration("problem")
    sim = Node(package="iiwa_sim", executable="sim_node", name="sim_node", output="screen",
               parameters=[{"real_time_factor": LaunchConfiguration("real_time_factor"), "problem": problem,
                            "initial_pose": LaunchConfiguration("initial_pose")}])
    planner = Node(package="rcm_planner", executable="planner_node", name="planner_node", output="screen",
                   parameters=[str(PLANNER_PARAMETERS), {"problem": problem}])
    recorder = Node(package="rcm_planner", executable="recorder_node", name="recorder_node", output="screen",
                    condition=IfCondition(LaunchConfiguration("record")))
    stop_all = [RegisterEventHandler(OnProcessExit(target_action=node, on_exit=[EmitEvent(event=Shutdown(
        reason=f"{node.node_executable} exited"))])) for node in (sim, planner, recorder)]
    return LaunchDescription([
        DeclareLaunchArgument("record", default_value="true", description="record an MCAP bag"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="simulator speed (0 = as fast as possible)"),
        DeclareLaunchArgument("problem", default_value=default_problem(),
                              description="the planner's problem and the scene the simulator draws"),
        DeclareLaunchArgument("initial_pose", default_value=START_POSE,
                              description="named pose the robot starts in (home: the needle outside)"),
        sim, planner, recorder, *stop_all,
    ])
