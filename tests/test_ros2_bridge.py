"""Issue #43 item 5: the ROS 2 bridge, for real over Cyclone DDS on the loopback: this process plays a
recorded test episode as nav_msgs/Odometry, geometry_msgs/PoseStamped and people_msgs/People on ROS 2's
DDS names, and the node (astg-ros2, another process) must answer each step with the policy's action as a
geometry_msgs/Twist; it stops the robot on stale, NaN or mismatched input and when it ends."""

from __future__ import annotations

import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.policies.export import export_onnx
from astg_rl.policies.lookahead import SCORES
from astg_rl.policies.trained import load_policy

pytest.importorskip("cyclonedds")
REPO = Path(__file__).resolve().parents[1]
NODE = [sys.executable, "-c", "from astg_rl.deploy.ros2 import main; import sys; sys.exit(main())"]
LOOPBACK = ('<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo"/></Interfaces>'
            '<AllowMulticast>false</AllowMulticast></General><Discovery><Peers><Peer address="127.0.0.1"/></Peers>'
            '<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>'
            '</Discovery></Domain></CycloneDDS>')


@pytest.fixture(scope="module")
def astg_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("ros2") / "astg.onnx"
    export_onnx(load_policy(REPO / "checkpoints" / "astg-s0"), out)
    return out


@pytest.fixture
def dds(monkeypatch, tmp_path):
    """This process's DDS on the loopback, in a domain of its own; the env a node needs to share it."""
    config = tmp_path / "cyclonedds.xml"
    config.write_text(LOOPBACK)
    monkeypatch.setenv("CYCLONEDDS_URI", config.as_uri())
    domain = random.Random(os.getpid() + time.time_ns()).randrange(1, 200)
    return domain, {**os.environ, "CYCLONEDDS_URI": config.as_uri(), "ROS_DOMAIN_ID": str(domain)}


class Robot:
    """The other side of the node: writers of its three inputs and a reader of its commands."""

    def __init__(self, domain: int):
        from cyclonedds.core import Policy, Qos
        from cyclonedds.domain import DomainParticipant
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic
        from cyclonedds.util import duration

        from astg_rl.deploy import ros2_messages as msg

        self.msg = msg
        dp = self.participant = DomainParticipant(domain)
        qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
        self.odom = DataWriter(dp, Topic(dp, "rt/odom", msg.Odometry), qos=qos)
        self.goal = DataWriter(dp, Topic(dp, "rt/goal_pose", msg.PoseStamped), qos=qos)
        self.people = DataWriter(dp, Topic(dp, "rt/people", msg.People), qos=qos)
        self.cmd = DataReader(dp, Topic(dp, "rt/cmd_vel", msg.Twist), qos=qos)

    def wait_for_node(self, node: subprocess.Popen, timeout: float = 120) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            writers = all(w.get_publication_matched_status().current_count > 0 for w in (self.odom, self.goal, self.people))
            if writers and self.cmd.get_subscription_matched_status().current_count > 0:
                time.sleep(0.5)  # both directions
                return
            assert node.poll() is None, node.communicate()
            time.sleep(0.05)
        raise AssertionError("the node's readers and writer never matched ours")

    def send_state(self, robot: np.ndarray, humans: np.ndarray, mask: np.ndarray, frame: str = "odom") -> None:
        m = self.msg
        x, y, vx, vy, _, gx, gy, _, yaw = (float(v) for v in robot)
        c, s = math.cos(yaw), math.sin(yaw)
        odom = m.Odometry(header=m.Header(frame_id="odom"))
        odom.pose.pose.position = m.Point(x, y, 0.0)
        odom.pose.pose.orientation = m.Quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        odom.twist.twist.linear = m.Vector3(c * vx + s * vy, -s * vx + c * vy, 0.0)  # body frame
        self.odom.write(odom)
        self.goal.write(m.PoseStamped(m.Header(frame_id="odom"), m.Pose(m.Point(gx, gy, 0.0))))
        time.sleep(0.05)  # the odometry and goal before the people that trigger the decision
        people = [m.Person(name=f"person-{i}", position=m.Point(float(h[0]), float(h[1]), 0.0),
                           velocity=m.Point(float(h[2]), float(h[3]), 0.0))
                  for i, (h, seen) in enumerate(zip(humans, mask)) if seen]
        self.people.write(m.People(m.Header(frame_id=frame), people))

    def commands(self, count: int = 1, timeout: float = 20) -> list:
        got, end = [], time.monotonic() + timeout
        while len(got) < count and time.monotonic() < end:
            got.extend(self.cmd.take(16))
            time.sleep(0.005)
        return got


def recorded_episode(policy, env: CrowdNavEnv):
    """Test episode 0 of the policy's env: each step's robot, humans, mask and the policy's scores."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    actor = policy.actor(env)
    steps = []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset()
        while True:
            td = actor(td)
            steps.append((td.get(("robot", "state"))[0].numpy(), td.get(("humans", "state"))[0].numpy(),
                          td.get(("humans", "mask"))[0].numpy(), td.get(SCORES)[0].clone()))
            td = env.step(td).get("next")
            if bool(td.get("done").any()):
                return steps


@pytest.mark.slow
def test_the_node_answers_a_recorded_episode_over_dds_with_the_policys_actions(astg_file, dds):
    domain, env_vars = dds
    policy = load_policy(REPO / "checkpoints" / "astg-s0")
    env = CrowdNavEnv(policy.env, batch_size=[1], phase="test")
    steps = recorded_episode(policy, env)
    actions = env.actions.numpy()
    node = subprocess.Popen([*NODE, str(astg_file), "--transport", "dds", "--on-people"], env=env_vars,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        robot = Robot(domain)
        robot.wait_for_node(node)
        same = ties = 0
        for k, (state, humans, mask, scores) in enumerate(steps):
            robot.cmd.take(100)  # the watchdog's stops before the first state
            robot.send_state(state, humans, mask)
            twist = robot.commands()
            time.sleep(0.05)
            twist += robot.cmd.take(16)
            assert len(twist) <= 2, f"step {k}: {len(twist)} commands"  # the decision (after a stop, at step 0)
            twist = twist[-1:]
            yaw = float(state[8])
            c, s = math.cos(yaw), math.sin(yaw)
            world = np.array([c * twist[0].linear.x - s * twist[0].linear.y, s * twist[0].linear.x + c * twist[0].linear.y])
            index = int(np.abs(actions - world).sum(-1).argmin())
            assert np.abs(actions[index] - world).max() < 1e-5, (k, world)  # a row of the table, nothing else
            if index == int(scores.argmax()):
                same += 1
            else:  # another action only where the policy's scores tie in float rounding
                assert abs(float(scores.max() - scores[index])) <= 1e-5 * max(1.0, abs(float(scores.max()))), k
                ties += 1
        print(f"the node's commands: the policy's action on {same} of {len(steps)} steps, a tie on {ties}")
        assert same + ties == len(steps) >= 10
        time.sleep(0.8)  # the tracker goes quiet: the watchdog stops the robot between people messages
        quiet = robot.commands(count=2, timeout=5)
        assert quiet and all(t.linear.x == t.linear.y == t.angular.z == 0.0 for t in quiet)
    finally:
        node.send_signal(signal.SIGTERM)
        _, err = node.communicate(timeout=60)
    assert node.returncode == 0, err
    assert err.strip().splitlines()[-1] == "astg-ros2: ended; the last command was a stop"
    last = robot.commands(timeout=5)
    assert last and last[-1].linear.x == last[-1].linear.y == last[-1].angular.z == 0.0


@pytest.mark.slow
def test_the_node_stops_the_robot_on_stale_nan_or_mismatched_input_and_says_why(astg_file, dds):
    domain, env_vars = dds
    policy = load_policy(REPO / "checkpoints" / "astg-s0")
    env = CrowdNavEnv(policy.env, batch_size=[1], phase="test")
    state, humans, mask, _ = recorded_episode(policy, env)[3]
    node = subprocess.Popen([*NODE, str(astg_file), "--transport", "dds", "--rate", "20", "--stale-s", "0.4"],
                            env=env_vars, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    def moving(twists) -> bool:
        assert len(twists) >= 4, f"{len(twists)} commands at 20 Hz"  # the node keeps publishing, stops included
        return any(t.linear.x or t.linear.y or t.angular.z for t in twists)

    try:
        robot = Robot(domain)
        robot.wait_for_node(node)
        assert not moving(robot.commands(5))  # nothing received yet: zero twists
        robot.send_state(state, humans, mask)
        assert moving(robot.commands(4))
        time.sleep(0.6)  # no odometry or people since: stale
        robot.cmd.take(100)
        assert not moving(robot.commands(5))
        robot.send_state(state, humans, mask)
        assert moving(robot.commands(4))
        nan = humans.copy()
        nan[0, 2] = np.nan
        robot.send_state(state, nan, mask)
        time.sleep(0.2)
        robot.cmd.take(100)
        assert not moving(robot.commands(5))  # never on the old people once a bad message came
        robot.send_state(state, humans, mask, frame="map")
        time.sleep(0.2)
        robot.cmd.take(100)
        assert not moving(robot.commands(5))
    finally:
        node.send_signal(signal.SIGTERM)
        _, err = node.communicate(timeout=60)
    said = [line for line in err.splitlines() if "stopped:" in line]
    assert said[0] == "astg-ros2: stopped: no odometry yet", err
    assert any(line.startswith("astg-ros2: stopped: no odometry for") for line in said), err
    assert "astg-ros2: stopped: people: its message holds a value that is not finite" in said, err
    assert any("are in different frames" in line and "'map'" in line for line in said), err
    assert "astg-ros2: moving" in err


def test_a_file_that_is_not_a_policy_is_refused_in_one_line(tmp_path):
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"\x00" * 10)
    out = subprocess.run([*NODE, str(junk), "--transport", "dds"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "not a model ONNX Runtime can open" in out.stderr


def test_the_bridge_keeps_history_per_track_one_step_apart_and_forgets_it_across_a_stop(astg_file):
    from astg_rl.deploy import Policy
    from astg_rl.deploy.bridge import Bridge, BridgeConfig, Goal, Odometry, PersonSeen

    said = []
    bridge = Bridge(Policy(astg_file), BridgeConfig(stale_s=1.0), log=said.append)
    step = bridge.policy.time_step
    odom, goal = Odometry("odom", 0.0, -4.0, math.pi / 2, 0.0, 0.0), Goal("odom", 0.0, 4.0)
    for i in range(3):  # decisions 4 times a step: the history still takes one frame per step
        for j in range(4):
            now = i * step + j * step / 4
            bridge.odometry(odom, now)
            bridge.goal(goal, now)
            bridge.people([PersonSeen("a", float(i), 0.0, 1.0, 0.0), PersonSeen("b", 3.0, 1.0, 0.0, 0.0)], "odom", now)
            observation = bridge.observation(now)
    assert observation["humans/history"][0, :, 0].tolist() == [0.0, 0.0, 1.0, 2.0]  # steps 0, 0, 1, then now
    bridge.people([PersonSeen("", 0.0, 0.0, 0.0, 0.0), PersonSeen("", 1.0, 0.0, 0.0, 0.0)], "odom", 10.0)
    bridge.odometry(odom, 10.0)
    command = bridge.decide(10.0)
    assert command.stopped.startswith("people: each person needs a name of its own") and not bridge._history
    crowd = [PersonSeen(f"p{k}", 0.5 + k, 2.0, 0.0, 0.0) for k in range(12)]  # more than the export's 7 slots
    bridge.people(crowd, "odom", 10.0)
    assert bridge.decide(10.0).stopped is None
    kept = bridge.observation(10.0)["humans/state"]
    assert kept.shape[0] == bridge.policy.max_humans and kept[:, 0].max() < 0.5 + bridge.policy.max_humans
