"""``astg-ros2``: an exported policy as a ROS 2 node (docs/deploy.md).

    astg-ros2 astg.onnx                                  # rclpy where ROS 2 is sourced, else Cyclone DDS
    astg-ros2 astg.onnx --transport dds --odom /odom --goal /goal_pose --people /people --cmd-vel /cmd_vel

Subscribes to the robot's odometry (nav_msgs/Odometry), its goal (geometry_msgs/PoseStamped) and the
tracked people (people_msgs/People), all in one frame (the odometry's, e.g. "odom"); publishes
geometry_msgs/Twist on the command topic at the control rate (default: the policy's step, 1 / time_step),
or once per people message with ``--on-people`` (a watchdog at the rate still stops the robot when input goes
stale). Odometry and people are read best-effort (they match reliable and best-effort publishers alike, as
sensor drivers use), the goal reliably (a one-shot goal must not be lost: a goal publisher must be reliable
too), the command is published reliably; history depth 10.

With ``--transport dds`` (the default where ``import rclpy`` fails) the node is a plain Cyclone DDS
participant on ROS 2's topic and type names (``rt/cmd_vel``, ``geometry_msgs::msg::dds_::Twist_``):
ROS 2 nodes on ``rmw_cyclonedds_cpp`` in the same DDS domain (``--domain-id``, ROS_DOMAIN_ID) talk to it.
The robot is stopped (a zero twist, and one line on stderr saying why) whenever the node cannot act on
fresh, finite data (:mod:`astg_rl.deploy.bridge`), and when the node ends.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
import time
from typing import Callable

from astg_rl.deploy.bridge import Bridge, BridgeConfig, Command, Goal, Odometry, PersonSeen
from astg_rl.deploy.policy import Policy, PolicyFileError

TRANSPORTS = ("auto", "rclpy", "dds")


def yaw_of(x: float, y: float, z: float, w: float) -> float:
    """The rotation about z of a unit quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class DdsNode:
    """The node's topics on Cyclone DDS. ``handlers`` take (message, receipt time)."""

    def __init__(self, topics: dict[str, str], domain_id: int):
        from cyclonedds.core import Policy as QosPolicy, Qos
        from cyclonedds.domain import DomainParticipant
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic
        from cyclonedds.util import duration

        from astg_rl.deploy import ros2_messages as msg

        self.msg = msg
        self.participant = DomainParticipant(domain_id)
        inputs = Qos(QosPolicy.Reliability.BestEffort, QosPolicy.History.KeepLast(10))
        output = Qos(QosPolicy.Reliability.Reliable(duration(seconds=1)), QosPolicy.History.KeepLast(10))
        self._reader = lambda name, kind: DataReader(self.participant, Topic(self.participant, msg.dds_topic(name), kind),
                                                      qos=inputs)
        reliable_input = Qos(QosPolicy.Reliability.Reliable(duration(seconds=1)), QosPolicy.History.KeepLast(10))
        self.readers = {key: self._reader(topics[key], kind) for key, kind in
                        (("odom", msg.Odometry), ("people", msg.People))}
        self.readers["goal"] = DataReader(self.participant, Topic(self.participant, msg.dds_topic(topics["goal"]),
                                                                  msg.PoseStamped), qos=reliable_input)
        self.writer = DataWriter(self.participant, Topic(self.participant, msg.dds_topic(topics["cmd_vel"]), msg.Twist),
                                 qos=output)

    def take(self, key: str) -> list:
        return list(self.readers[key].take(64))

    def publish(self, command: Command) -> None:
        m = self.msg
        self.writer.write(m.Twist(m.Vector3(command.linear_x, command.linear_y, 0.0),
                                  m.Vector3(0.0, 0.0, command.angular_z)))

    def flush(self, timeout_s: float = 1.0) -> None:
        """Waits (at most ``timeout_s``) until the matched readers have the commands written (the last stop)."""
        from cyclonedds.util import duration

        try:
            self.writer.wait_for_acknowledgments(duration(seconds=timeout_s))
        except Exception:  # no reader, or one that never acknowledges: the stop was sent all the same
            pass


def from_odometry(message) -> Odometry:
    pose, twist = message.pose.pose, message.twist.twist
    q = pose.orientation
    return Odometry(message.header.frame_id, pose.position.x, pose.position.y, yaw_of(q.x, q.y, q.z, q.w),
                    twist.linear.x, twist.linear.y)


def from_goal(message) -> Goal:
    return Goal(message.header.frame_id, message.pose.position.x, message.pose.position.y)


def from_people(message) -> list[PersonSeen]:
    return [PersonSeen(p.name, p.position.x, p.position.y, p.velocity.x, p.velocity.y) for p in message.people]


def run_dds(bridge: Bridge, topics: dict[str, str], rate: float, on_people: bool, domain_id: int,
            stop: threading.Event, on_command: Callable[[Command], None] | None = None) -> None:
    """The node's loop on Cyclone DDS until ``stop`` is set: take what arrived, decide at each tick (or
    on each people message), publish; a zero twist last."""
    node = DdsNode(topics, domain_id)
    period = 1.0 / rate

    def publish(command: Command) -> None:
        node.publish(command)
        if on_command is not None:
            on_command(command)

    try:
        next_tick = time.monotonic()
        while not stop.is_set():
            now = time.monotonic()
            for message in node.take("odom"):
                bridge.odometry(from_odometry(message), now)
            for message in node.take("goal"):
                bridge.goal(from_goal(message), now)
            for message in node.take("people"):
                bridge.people(from_people(message), message.header.frame_id, now)
                if on_people:
                    publish(bridge.decide(now))
            if now >= next_tick:  # the control rate; with --on-people, the watchdog's (stale input stops)
                command = bridge.watchdog(now) if on_people else bridge.decide(now)
                if command is not None:
                    publish(command)
                next_tick += period
                if next_tick < now:  # fell behind: no burst of late ticks
                    next_tick = now + period
            stop.wait(0.002 if on_people else max(0.0, min(next_tick - time.monotonic(), 0.01)))
    finally:
        publish(Command(stopped="the node ended"))
        node.flush()


def run_rclpy(bridge: Bridge, topics: dict[str, str], rate: float, on_people: bool, stop: threading.Event) -> None:
    """The same node on rclpy (ROS 2 sourced, people_msgs built). Not tested here: no ROS 2 install."""
    import rclpy
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry as OdometryMsg
    from people_msgs.msg import People
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    try:  # our own SIGINT/SIGTERM handlers end the loop, so the last stop is published before rclpy shuts down
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    except ImportError:  # distributions before Humble
        rclpy.init()
    node = rclpy.create_node("astg_policy")
    publisher = node.create_publisher(Twist, topics["cmd_vel"], 10)
    sensors = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    goal_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # a one-shot goal must not be lost
    clock = time.monotonic

    def publish(command: Command) -> None:
        twist = Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = command.linear_x, command.linear_y, command.angular_z
        publisher.publish(twist)

    def people(message) -> None:
        bridge.people(from_people(message), message.header.frame_id, clock())
        if on_people:
            publish(bridge.decide(clock()))

    def tick() -> None:
        command = bridge.watchdog(clock()) if on_people else bridge.decide(clock())
        if command is not None:
            publish(command)

    node.create_subscription(OdometryMsg, topics["odom"], lambda m: bridge.odometry(from_odometry(m), clock()), sensors)
    node.create_subscription(PoseStamped, topics["goal"], lambda m: bridge.goal(from_goal(m), clock()), goal_qos)
    node.create_subscription(People, topics["people"], people, sensors)
    node.create_timer(1.0 / rate, tick)
    try:
        while rclpy.ok() and not stop.is_set():
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        try:
            publish(Command(stopped="the node ended"))
        finally:
            node.destroy_node()
            if rclpy.ok():
                rclpy.shutdown()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="astg-ros2", description=__doc__.split("\n\n")[0])
    parser.add_argument("policy", help="an ONNX file written by astg-export")
    parser.add_argument("--transport", default="auto", choices=TRANSPORTS,
                        help="rclpy (ROS 2 sourced), dds (Cyclone DDS on ROS 2's names), auto: rclpy if it imports")
    parser.add_argument("--odom", default="/odom", help="nav_msgs/Odometry topic")
    parser.add_argument("--goal", default="/goal_pose", help="geometry_msgs/PoseStamped topic")
    parser.add_argument("--people", default="/people", help="people_msgs/People topic")
    parser.add_argument("--cmd-vel", default="/cmd_vel", help="geometry_msgs/Twist topic the commands go to")
    parser.add_argument("--rate", type=float, default=None, help="commands per second (default: 1 / the policy's step)")
    parser.add_argument("--on-people", action="store_true",
                        help="decide once per people message instead of at the rate (a tracker that runs at the step)")
    parser.add_argument("--stale-s", type=float, default=0.5, help="the oldest odometry or people acted on (s)")
    parser.add_argument("--human-radius", type=float, default=0.3, help="the radius given to every person (m)")
    parser.add_argument("--domain-id", type=int, default=None, help="DDS domain (default: ROS_DOMAIN_ID, else 0)")
    return parser


def pick_transport(name: str) -> str:
    if name != "auto":
        return name
    try:
        import rclpy  # noqa: F401
    except ImportError:
        return "dds"
    return "rclpy"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    say = lambda line: print(line, file=sys.stderr, flush=True)  # noqa: E731
    try:
        policy = Policy(args.policy)
        config = BridgeConfig(stale_s=args.stale_s, human_radius=args.human_radius)
        rate = args.rate if args.rate is not None else 1.0 / policy.time_step
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"--rate: must be a positive number, got {args.rate!r}")
        if args.domain_id is None:
            raw = os.environ.get("ROS_DOMAIN_ID", "") or "0"
            if not raw.isdigit():
                raise ValueError(f"ROS_DOMAIN_ID: must be a whole number, got {raw!r}")
            args.domain_id = int(raw)
        if not 0 <= args.domain_id <= 232:
            raise ValueError(f"--domain-id: must lie in [0, 232], got {args.domain_id}")
        transport = pick_transport(args.transport)
        if transport == "dds":
            import cyclonedds  # noqa: F401  (a clear line if the [deploy] extra is missing)
    except (PolicyFileError, ValueError, ImportError) as err:
        say(f"astg-ros2: {err}")
        return 2
    bridge = Bridge(policy, config, log=say, frames_per_message=args.on_people)
    topics = {"odom": args.odom, "goal": args.goal, "people": args.people, "cmd_vel": args.cmd_vel}
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    say(f"astg-ros2: {policy.metadata.get('model')} from {args.policy} on {transport}: {args.odom}, {args.goal}, "
        f"{args.people} -> {args.cmd_vel} ({'on each people message' if args.on_people else f'{rate:g} Hz'})")
    if transport == "rclpy":
        run_rclpy(bridge, topics, rate, args.on_people, stop)
    else:
        run_dds(bridge, topics, rate, args.on_people, args.domain_id, stop)
    say("astg-ros2: ended; the last command was a stop")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
