"""What the ROS 2 node decides, without any middleware: messages in as plain values, a velocity out.

:class:`Bridge` keeps the latest odometry, goal and people (as :class:`Odometry`, :class:`Goal`,
:class:`PersonSeen` values, whatever transport brought them), builds one world's observation as
``CrowdNavEnv`` lays it out (the robot in the odometry's frame, the people's last H frames), asks the
exported :class:`~astg_rl.deploy.Policy`, and turns the action into a body-frame twist
(:class:`Command`). It stops the robot (a zero twist) and says why in one line whenever it cannot act on
fresh, finite data: no goal yet, an input older than ``stale_s``, a message holding NaN, people in
another frame than the odometry, more people than the export takes is not one of them (the nearest are
kept), and the goal reached.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from astg_rl.deploy.policy import Policy


@dataclass(frozen=True)
class Odometry:
    """The robot's pose in ``frame`` (x, y, yaw) and its velocity in its own body frame (vx forward,
    vy left), as nav_msgs/Odometry holds them."""

    frame: str
    x: float
    y: float
    yaw: float
    vx: float
    vy: float


@dataclass(frozen=True)
class Goal:
    frame: str
    x: float
    y: float


@dataclass(frozen=True)
class PersonSeen:
    """One tracked person: ``name`` (the track's id), position and velocity in the people message's frame."""

    name: str
    x: float
    y: float
    vx: float
    vy: float


@dataclass(frozen=True)
class Command:
    """A body-frame twist (linear x, y in m/s; angular z in rad/s) and, for a stop, why."""

    linear_x: float = 0.0
    linear_y: float = 0.0
    angular_z: float = 0.0
    stopped: str | None = None


@dataclass
class BridgeConfig:
    """``stale_s``: the oldest odometry or people the bridge acts on (s); ``human_radius``: the radius given
    to every person (people_msgs carries none; the training worlds' default); ``goal_tolerance``: within
    this distance the goal is reached (default: the robot's radius, the env's success rule)."""

    stale_s: float = 0.5
    human_radius: float = 0.3
    goal_tolerance: float | None = None

    def __post_init__(self) -> None:
        for name in ("stale_s", "human_radius"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a positive number, got {value!r}")


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


@dataclass
class Bridge:
    """The decision loop of the node: feed it messages (``odometry``, ``goal``, ``people`` with the receipt
    time ``now`` in seconds), call :meth:`decide` at the control rate (or on each people message), publish
    the :class:`Command` it returns. ``log`` receives one line each time the bridge stops or moves on."""

    policy: Policy
    config: BridgeConfig = field(default_factory=BridgeConfig)
    log: object = print
    frames_per_message: bool = False  # True: each people message is one step of the history (--on-people)

    def __post_init__(self) -> None:
        self._odom: Odometry | None = None
        self._goal: Goal | None = None
        self._people: list[PersonSeen] | None = None
        self._seen: dict[str, float] = {}  # input -> receipt time of its last good message
        self._bad: dict[str, str] = {}  # input -> why its last message was refused
        self._frame_of_people = ""
        self._history: dict[str, deque] = {}  # name -> its last H frames (time, row), one step apart
        self._last_frame: float | None = None  # when the history last took a frame
        self._said: str | None = None

    # ------------------------------------------------------------------ inputs
    def odometry(self, odom: Odometry, now: float) -> None:
        if not _finite(odom.x, odom.y, odom.yaw, odom.vx, odom.vy):
            self._refuse("odometry", "its message holds a value that is not finite")
            return
        self._odom, self._seen["odometry"] = odom, now
        self._bad.pop("odometry", None)

    def goal(self, goal: Goal, now: float) -> None:
        if not _finite(goal.x, goal.y):
            self._refuse("goal", "its message holds a value that is not finite")
            return
        self._goal, self._seen["goal"] = goal, now
        self._bad.pop("goal", None)

    def people(self, people: list[PersonSeen], frame: str, now: float) -> None:
        if not all(_finite(p.x, p.y, p.vx, p.vy) for p in people):
            self._refuse("people", "its message holds a value that is not finite")
            return
        self._people, self._frame_of_people, self._seen["people"] = list(people), frame, now
        self._bad.pop("people", None)

    def _refuse(self, what: str, why: str) -> None:
        """A bad message: the input's older data is dropped too (never act on it), until a good one comes."""
        self._bad[what] = why
        setattr(self, {"odometry": "_odom", "goal": "_goal", "people": "_people"}[what], None)

    # ------------------------------------------------------------------ the decision
    def decide(self, now: float) -> Command:
        """The command for now: the policy's action on the latest data, or a stop that says why."""
        stop = self.watchdog(now)
        if stop is not None:
            return stop
        try:
            action = self.policy.act(self.observation(now))
        except ValueError as err:  # an observation the policy refuses (ObservationError): stop, say it
            return self._stop(str(err))
        self._say(None)
        return self.command(action, self._odom.yaw)

    def watchdog(self, now: float) -> Command | None:
        """A stop, and why, if the robot must not move now (missing, stale or bad input, the goal
        reached); None if :meth:`decide` may act. Between people messages (``--on-people``) the node calls
        this at its rate, so a tracker that goes quiet stops the robot too."""
        problem = self._problem(now)
        if problem is None:
            odom, goal = self._odom, self._goal
            tolerance = self.config.goal_tolerance if self.config.goal_tolerance is not None else self._robot_radius
            if math.hypot(goal.x - odom.x, goal.y - odom.y) < tolerance:
                problem = "goal reached"
        return None if problem is None else self._stop(problem)

    def _problem(self, now: float) -> str | None:
        for what in ("odometry", "goal", "people"):
            if what in self._bad:
                return f"{what}: {self._bad[what]}"
            if what not in self._seen:
                return f"no {what} yet"
            if what != "goal" and now - self._seen[what] > self.config.stale_s:
                return f"no {what} for {now - self._seen[what]:.1f} s (stale after {self.config.stale_s:g} s)"
        frames = {self._odom.frame, self._goal.frame, self._frame_of_people} - {""}  # "": the odometry's
        if len(frames) > 1:
            return (f"the odometry ({self._odom.frame!r}), goal ({self._goal.frame!r}) and people "
                    f"({self._frame_of_people!r}) are in different frames; publish them in one")
        if "humans/history" in self.policy.reads:
            names = [p.name for p in self._people]
            if "" in names or len(set(names)) != len(names):
                return "people: each person needs a name of its own (the track id: the history is kept per name)"
        return None

    def _stop(self, why: str) -> Command:
        self._say(f"stopped: {why}")
        self._history.clear()  # frames from before a stop are not one step before the next
        self._last_frame = None
        return Command(stopped=why)

    def _say(self, line: str | None) -> None:
        if line != self._said:
            if line is not None or self._said is not None:
                self.log(f"astg-ros2: {line or 'moving'}")
            self._said = line

    @property
    def _robot_radius(self) -> float:
        return float(self.policy.metadata["robot_radius"])

    def observation(self, now: float) -> dict[str, np.ndarray]:
        """One world's observation from the latest data: the robot in the odometry's frame; the people
        nearest it (at most the export's slots, in the message's order), each with its last H frames one
        step apart, the newest its present (a newcomer's past is its present, as a world's first step has
        it). The history takes a frame once a step (``time_step``) has passed since its last, or at every
        people message with ``frames_per_message``."""
        odom, goal, meta = self._odom, self._goal, self.policy.metadata
        c, s = math.cos(odom.yaw), math.sin(odom.yaw)
        vx, vy = c * odom.vx - s * odom.vy, s * odom.vx + c * odom.vy  # body -> world
        robot = np.array([odom.x, odom.y, vx, vy, meta["robot_radius"], goal.x, goal.y, meta["v_pref"], odom.yaw],
                         dtype=np.float32)
        distance = [math.hypot(p.x - odom.x, p.y - odom.y) for p in self._people]
        nearest = sorted(np.argsort(distance, kind="stable")[:self.policy.max_humans].tolist())
        people = [self._people[i] for i in nearest]
        humans = np.array([[p.x, p.y, p.vx, p.vy, self.config.human_radius] for p in people],
                          dtype=np.float32).reshape(-1, 5)
        frames, step = self.policy.history, self.policy.time_step * (1 - 1e-3)
        history = np.empty((len(people), frames, 5), dtype=np.float32)
        for i, (person, row) in enumerate(zip(people, humans)):
            past = self._history.setdefault(person.name, deque(maxlen=frames))  # (time, frame), oldest first
            older = [frame for t, frame in past if self.frames_per_message or t <= now - step]
            older = older[-(frames - 1):] if frames > 1 else []
            pad = older[0] if older else row  # a newcomer's past is its present
            history[i] = np.stack([pad] * (frames - 1 - len(older)) + older + [row])
        if self.frames_per_message or self._last_frame is None or now - self._last_frame >= step:
            for person, row in zip(people, humans):  # this frame becomes the past of the next steps
                self._history[person.name].append((now, row))
            self._last_frame = now
        for name in set(self._history) - {p.name for p in people}:  # gone from view: forgotten
            del self._history[name]
        return {"robot/state": robot, "humans/state": humans, "humans/history": history}

    def command(self, action: np.ndarray, yaw: float) -> Command:
        """A body-frame twist for an action: (vx, vy) in the world frame rotated into the robot's, or a
        unicycle's (v, rotation) as v forward and the rotation spread over the step."""
        if self.policy.kinematics == "unicycle":
            return Command(linear_x=float(action[0]), angular_z=float(action[1]) / self.policy.time_step)
        c, s = math.cos(yaw), math.sin(yaw)
        return Command(linear_x=c * float(action[0]) + s * float(action[1]),
                       linear_y=-s * float(action[0]) + c * float(action[1]))
