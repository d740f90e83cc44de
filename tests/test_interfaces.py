"""rcm_msgs builds, imports, keeps its contract, and travels over real DDS."""

import sys
import time

import numpy as np

from rcm_msgs.msg import PlanningMetrics, RcmConstraint
from rcm_msgs.srv import PlanInsertion, PlanPath


def fields(message_type):
    return message_type.get_fields_and_field_types()


def test_rcm_constraint_fields():
    assert fields(RcmConstraint) == {
        "point": "geometry_msgs/Point",
        "outward_normal": "geometry_msgs/Vector3",
        "tolerance": "double",
        "safety_radius": "double",
        "max_tilt": "double",
    }


def test_planning_metrics_fields():
    assert fields(PlanningMetrics) == {
        "planning_time": "double",
        "iterations": "uint32",
        "nodes": "uint32",
        "path_length": "double",
        "search_path_length": "double",
        "first_solution_cost": "double",
        "first_solution_iteration": "uint32",
        "distance_to_goal": "double",
        "max_rcm_error": "double",
        "waypoints": "uint32",
    }


CODES = [
    "SUCCESS",
    "INVALID_REQUEST",
    "INVALID_START",
    "INVALID_GOAL",
    "UNKNOWN_PLANNER",
    "NO_SOLUTION",
    "NO_JOINT_STATE",
    "EXECUTION_FAILED",
]


def test_plan_path_request_and_response():
    assert fields(PlanPath.Request) == {
        "planner": "string",
        "start": "sequence<double>",
        "goal": "sequence<double>",
        "goal_tip": "geometry_msgs/Point",
        "rcm": "rcm_msgs/RcmConstraint",
        "max_iterations": "uint32",
        "step_size": "double",
        "goal_tolerance": "double",
        "time_limit": "double",
        "seed": "int64",
        "execute": "boolean",
    }
    assert fields(PlanPath.Response) == {
        "success": "boolean",
        "error_code": "int32",
        "message": "string",
        "trajectory": "trajectory_msgs/JointTrajectory",
        "metrics": "rcm_msgs/PlanningMetrics",
    }
    assert [getattr(PlanPath.Response, c) for c in CODES] == list(range(8))


def test_plan_insertion_request_and_response():
    assert fields(PlanInsertion.Request) == {
        "start": "sequence<double>",
        "rcm": "rcm_msgs/RcmConstraint",
        "approach_distance": "double",
        "insertion_depth": "double",
        "goal": "sequence<double>",
        "goal_tip": "geometry_msgs/Point",
        "planner": "string",
        "retract": "boolean",
        "execute": "boolean",
        "seed": "int64",
        "time_limit": "double",
    }
    assert fields(PlanInsertion.Response) == {
        "success": "boolean",
        "error_code": "int32",
        "message": "string",
        "trajectory": "trajectory_msgs/JointTrajectory",
        "phase_names": "sequence<string>",
        "phase_starts": "sequence<double>",
        "port_crossing_time": "double",
        "metrics": "rcm_msgs/PlanningMetrics",
    }
    assert [getattr(PlanInsertion.Response, c) for c in CODES] == list(
        range(8)
    )  # PlanPath's numbers
    assert PlanInsertion.Response.PORT_UNREACHABLE == 8
    from rcm_planner.core import ErrorCode

    assert ErrorCode.PORT_UNREACHABLE == PlanInsertion.Response.PORT_UNREACHABLE


def test_defaults_are_all_zero_or_empty():
    request = PlanPath.Request()
    assert request.planner == "" and len(request.start) == 0 and len(request.goal) == 0
    assert request.rcm.tolerance == 0.0 and request.seed == 0 and not request.execute


PUBLISHER = """
import sys, rclpy
from rcm_msgs.msg import RcmConstraint
rclpy.init()
node = rclpy.create_node("rcm_msgs_test_publisher")
pub = node.create_publisher(RcmConstraint, "/rcm_test/constraint", 10)
msg = RcmConstraint(tolerance=0.01, safety_radius=0.25, max_tilt=1.0)
msg.point.x, msg.point.y, msg.point.z = 0.695342, 0.475406, 0.477245
msg.outward_normal.z = 1.0
node.create_timer(0.05, lambda: pub.publish(msg))
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def test_constraint_travels_between_processes_over_dds(processes, ros_node):
    import rclpy

    publisher = processes.start("publisher", [sys.executable, "-c", PUBLISHER])
    received = []
    ros_node.create_subscription(RcmConstraint, "/rcm_test/constraint", received.append, 10)
    executor = rclpy.executors.SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    deadline = time.monotonic() + 20.0
    while not received and time.monotonic() < deadline:
        assert publisher.poll() is None, processes.log(publisher)
        executor.spin_once(timeout_sec=0.1)
    assert received, "no message over DDS within 20 s:\n" + processes.log(publisher)
    message = received[0]
    np.testing.assert_allclose(
        [message.point.x, message.point.y, message.point.z], [0.695342, 0.475406, 0.477245]
    )
    assert (message.tolerance, message.safety_radius, message.max_tilt) == (0.01, 0.25, 1.0)
    assert message.outward_normal.z == 1.0
