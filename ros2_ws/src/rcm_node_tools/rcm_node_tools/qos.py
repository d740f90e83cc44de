"""The QoS the nodes share (a module of its own: the package's signal handling must not wait for
rclpy's import)."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# Reliable + transient local, depth 1: a late subscriber gets the last message (ROS 1's latching).
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

# The plan services' QoS, on both sides: ROS's service default (reliable, volatile) but 100 deep
# instead of 10. With 10, a client in a busy process lost a response now and then and waited
# forever (measured: 4 clients in one process, 1 of ~650 requests; with 100 on the clients, none of
# 2400; the server alone at 100 did not help): responses queue in the client's reader until its
# executor takes them. `ros2 service call` clients keep ROS's default (one request at a time).
SERVICES = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE
)
