"""Build-time check of the image (docker/Dockerfile): the venv's numpy with the apt ROS 2 message C
extensions (rosidl, compiled against Ubuntu's numpy 1.26), our rcm_msgs, and the planning stack."""

import coal  # noqa: F401
import mujoco  # noqa: F401
import numpy
import pinocchio  # noqa: F401
from geometry_msgs.msg import PoseWithCovariance  # fixed-size float64[36]: a numpy array
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from rcm_msgs.srv import PlanInsertion, PlanPath

print("numpy", numpy.__version__, "from", numpy.__file__)
for message in (
    PoseWithCovariance(covariance=[1.0] * 36),
    JointState(name=["a"], position=[1.0]),
    JointTrajectory(points=[JointTrajectoryPoint(positions=[0.5] * 7)]),
    PlanPath.Request(start=[0.1] * 7),
    PlanInsertion.Request(insertion_depth=0.08),
):
    assert deserialize_message(serialize_message(message), type(message)) == message, type(
        message
    ).__name__
print(
    "smoke test passed: ROS message C extensions, rcm_msgs, pinocchio, coal and mujoco import "
    "and work"
)
