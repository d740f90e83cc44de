"""How long a service reply waits for a client whose reply reader never matches (it asks for
transient-local replies, the service offers volatile ones), in a process started the way the
project's nodes are (rcm_node_tools.run_node):

    python -c "from rcm_node_tools import run_node; run_node('reply_wait_probe')"

prints `waited S` (seconds the service's executor spent on the request: the reply's wait)."""

import time

DISCOVERY = 1.5  # s for the client's request writer to reach the service


def main(argv, stop) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_srvs.srv import Trigger

    rclpy.init()
    served = []
    server = rclpy.create_node("reply_wait_server")
    server.create_service(
        Trigger, "/reply_wait", lambda _, response: served.append(time.monotonic()) or response
    )
    client_node = rclpy.create_node("reply_wait_client")
    never_matched = QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    client = client_node.create_client(Trigger, "/reply_wait", qos_profile=never_matched)
    executor = SingleThreadedExecutor()
    executor.add_node(server)
    time.sleep(DISCOVERY)
    client.call_async(Trigger.Request())
    deadline = time.monotonic() + 20
    while not served and time.monotonic() < deadline and not stop.is_set():
        executor.spin_once(timeout_sec=0.01)  # the request, its callback and the reply's wait
    print(f"waited {time.monotonic() - served[0]:.3f}" if served else "no request", flush=True)
    rclpy.shutdown()
    return 0
