"""Replaying a bag over ROS 2, so that other nodes consume it as if live: each topic republished
with its recorded type and QoS (latched topics latched), each message, still serialized, at its
recorded receive time (scaled by the rate)."""

from __future__ import annotations

import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from rcm_node_tools import stop_on_signals

from .definitions import DefinitionError, message_class
from .reader import BagReader
from .writer import Topic

MATCH_SETTLE_TIME = 0.2  # s
DELIVERY_WAIT = 2.0  # s for subscribers to acknowledge the last reliable messages before exit


def replay_qos(topic: Topic) -> QoSProfile:
    """A profile every recorded subscriber can match: transient local if a publisher offered it
    (it serves volatile subscribers too), reliable likewise; the offered depth, where the DDS
    discovery told it (else 1 message latched, or 10)."""
    offers = topic.offered_qos_profiles
    latched = any(offer.get("durability") == "transient_local" for offer in offers)
    reliable = not offers or any(offer.get("reliability") == "reliable" for offer in offers)
    depth = max((offer.get("depth") or 0 for offer in offers), default=0) or (1 if latched else 10)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class Player:
    """Publishers for the bag's topics (or `topics`) on `node`, and the timed playback."""

    def __init__(
        self,
        node,
        reader: BagReader,
        topics: list[str] | None = None,
        stop: threading.Event | None = None,
    ):
        unknown = sorted(set(topics or ()) - set(reader.topics))
        if unknown:
            raise ValueError(
                f"not in the bag: {', '.join(unknown)} (it has {', '.join(sorted(reader.topics))})"
            )
        self.reader, self.stop = reader, stop or threading.Event()
        self.publishers, self.latched = {}, set()
        self.published = 0
        for name in topics or sorted(reader.topics):
            topic = reader.topics[name]
            try:
                msg_type = message_class(topic.type)
            except DefinitionError:
                node.get_logger().warning(
                    f"skipping {name}: its type {topic.type} is not installed here"
                )
                continue
            qos = replay_qos(topic)
            self.publishers[name] = node.create_publisher(msg_type, name, qos)
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                self.latched.add(name)

    def wait_for_subscribers(self, timeout: float) -> bool:
        """Waits until every replayed topic has a subscriber (at most `timeout` s)."""
        deadline = time.monotonic() + timeout
        while any(p.get_subscription_count() == 0 for p in self.publishers.values()):
            if time.monotonic() >= deadline or self.stop.wait(0.01):
                return False
        # DDS matches each side on its own: a subscriber that has not yet matched us gets the first
        # messages only when the reliable protocol repairs them, tens of ms late.
        self.stop.wait(MATCH_SETTLE_TIME)
        return True

    def play(self, rate: float = 1.0, start_offset: float = 0.0) -> None:
        """One pass from `start_offset` s into the bag, or until `stop` is set."""
        start = self.reader.start + int(start_offset * 1e9)
        if start_offset > 0:
            # What a late joiner would have got from the original latched publishers.
            last = {m.topic: m for m in self.reader.messages(self.latched) if m.log_time < start}
            for message in last.values():
                self._publish(message)
        origin = time.monotonic()
        for message in self.reader.messages(self.publishers, start_time=start):
            delay = origin + (message.log_time - start) * 1e-9 / rate - time.monotonic()
            if self.stop.wait(max(0.0, delay)):
                return
            self._publish(message)

    def deliver(self, timeout: float = DELIVERY_WAIT) -> bool:
        """Waits until every subscriber acknowledged the reliable messages: a process that exits
        right after its last publish would otherwise take it with it."""
        return all(
            p.wait_for_all_acked(Duration(seconds=timeout)) for p in self.publishers.values()
        )

    def _publish(self, message) -> None:
        self.publishers[message.topic].publish(message.data)
        self.published += 1


def replay(
    bag: str,
    rate: float = 1.0,
    loop: bool = False,
    topics: list[str] | None = None,
    start_offset: float = 0.0,
    wait: float = 1.0,
) -> int:
    """`rcm replay`: plays the bag once (or until Ctrl-C with `loop`); returns messages
    published."""
    if rate <= 0 or start_offset < 0 or wait < 0:
        raise ValueError("--rate must be > 0, --start-offset and --wait-for-subscribers >= 0")
    reader = BagReader(bag)
    if start_offset > reader.duration:
        raise ValueError(
            f"--start-offset {start_offset} s is past the end of the bag ({reader.duration:.3f} s)"
        )
    stop = stop_on_signals()  # also from a background job, which inherits SIGINT ignored
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("rcm_replay", context=context)
    try:
        player = Player(node, reader, topics, stop)
        if not player.wait_for_subscribers(wait) and not stop.is_set():
            idle = [
                name for name, p in player.publishers.items() if p.get_subscription_count() == 0
            ]
            node.get_logger().info(f"no subscriber yet on {', '.join(idle)}: playing anyway")
        node.get_logger().info(
            f"replaying {len(player.publishers)} topics, {reader.duration - start_offset:.3f} s "
            f"of the bag at rate {rate:g}"
        )
        player.play(rate, start_offset)
        while loop and not stop.is_set():
            player.play(rate, start_offset)
        if not stop.is_set() and not player.deliver():
            node.get_logger().warning(
                f"not every subscriber acknowledged the last messages within {DELIVERY_WAIT:g} s"
            )
        return player.published
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
