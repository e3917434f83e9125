"""Real crowds: the ETH/UCY scenes as scenarios whose humans replay their recorded tracks.

| scenario | recordings | worlds |
|---|---|---|
| eth | biwi_eth.txt | one per recorded start moment |
| hotel | biwi_hotel.txt | |
| univ | students001.txt, students003.txt | |
| zara1 | crowds_zara01.txt | |
| zara2 | crowds_zara02.txt | |
| zara3, uni_examples | crowds_zara03.txt, uni_examples.txt | training only |
| eth_ucy_loo | every scene but ``env.recording.held_out``, with zara3 and uni_examples | training |

A world of a recorded scene (episode i of a phase) starts at one recorded moment t0 and replays the
people of the recording from there: positions interpolated from the recording's 2.5 Hz to the env's
time step, velocities those of the interpolated path, people appearing and leaving as recorded (the
human mask changes within an episode; a slot taken by a new person gets that person's own past as its
history). The slots are as many as the recording ever holds at once. The robot's path crosses the
scene's main flow (the principal axis of every recorded velocity) through the walked area's centre
(the median of every recorded position), ``recording.robot_distance`` long, its centre jittered within
``recording.path_jitter`` and its direction within ``recording.path_angle``, either way, redrawn until
its start is clear of the people at t0. The start moments of a phase are a seeded permutation of the
recorded frames that leave room for the history before and the time limit after; episode i takes the
i-th (:meth:`RecordedScene.world_count` of them are distinct), so world i is the same for every method
and run. Recorded people do not react to the robot, so the honest setting is the invisible robot.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from astg_rl.config import ConfigError
from astg_rl.envs.layout import PERSON
from astg_rl.envs.recordings import Recording, data_folder, read_recording
from astg_rl.envs.registry import register_scenario
from astg_rl.envs.scenarios import PHASES, PlacementError, Scenario, World

SCENES: dict[str, tuple[str, ...]] = {
    "eth": ("biwi_eth.txt",), "hotel": ("biwi_hotel.txt",), "univ": ("students001.txt", "students003.txt"),
    "zara1": ("crowds_zara01.txt",), "zara2": ("crowds_zara02.txt",),
    "zara3": ("crowds_zara03.txt",), "uni_examples": ("uni_examples.txt",),
}
HELD_OUT_SCENES = ("eth", "hotel", "univ", "zara1", "zara2")  # the leave-one-out protocol's five
TRAINING_ONLY = ("zara3", "uni_examples")


@dataclass(frozen=True)
class ReplayPlan:
    """One episode's recorded people, step by step, for steps s = −(H−1) … S (row s + H − 1):
    ``motion`` [S + H, N, 4] (px, py, vx, vy; zeros in an empty slot), ``present`` [S + H, N] bool,
    ``track`` [S + H, N] (the recording's track in each slot, −1 when empty). ``times`` [S + H] are the
    recording's seconds of each row."""

    recording: Recording
    times: np.ndarray
    motion: np.ndarray
    present: np.ndarray
    track: np.ndarray
    history: int

    def row(self, step: int) -> int:
        return step + self.history - 1

    def own_past(self, step: int, track: int) -> np.ndarray:
        """[H, 4]: the motion of recorded person ``track`` over the H frames up to ``step``, held at
        their first recorded state before they appear."""
        times = self.times[self.row(step) - self.history + 1:self.row(step) + 1]
        first = self.recording.tracks[track].first
        return np.array([self.recording.state_at(track, max(t, first)) for t in times], dtype=np.float32)


def track_motion(recording: Recording, index: int, times: np.ndarray) -> np.ndarray:
    """(px, py, vx, vy) [T, 4] of a track at ``times`` within its span: linear interpolation, and the
    velocity of the segment each time lies on (0 for a single observation)."""
    track = recording.tracks[index]
    out = np.zeros((len(times), 4))
    out[:, 0] = np.interp(times, track.times, track.xy[:, 0])
    out[:, 1] = np.interp(times, track.times, track.xy[:, 1])
    if len(track.times) > 1:
        k = np.clip(np.searchsorted(track.times, times, side="right") - 1, 0, len(track.times) - 2)
        out[:, 2:] = (track.xy[k + 1] - track.xy[k]) / (track.times[k + 1] - track.times[k])[:, None]
    return out


def most_at_once(recording: Recording) -> int:
    """The most people present at one moment (closed presence intervals, swept exactly)."""
    events = sorted([(t.first, 0) for t in recording.tracks] + [(t.last, 1) for t in recording.tracks])
    now = best = 0
    for _, leaving in events:  # at equal times arrivals (0) come first: closed intervals overlap there
        now += -1 if leaving else 1
        best = max(best, now)
    return best


def make_plan(recording: Recording, start: float, slots: int, cfg) -> ReplayPlan:
    """The :class:`ReplayPlan` of an episode starting at ``start`` seconds into ``recording``: each
    person takes the lowest free slot when they appear and keeps it until they leave."""
    h, steps = cfg.history, cfg.max_steps
    times = start + cfg.time_step * np.arange(-(h - 1), steps + 1)
    present = np.zeros((len(times), slots), dtype=bool)
    track = np.full((len(times), slots), -1, dtype=np.int64)
    motion = np.zeros((len(times), slots, 4))
    slot_of: dict[int, int] = {}
    rows_of: dict[int, list[int]] = {}
    for row, t in enumerate(times):
        here = set(recording.present(t).tolist())
        for person in [p for p in slot_of if p not in here]:
            del slot_of[person]
        taken = set(slot_of.values())
        for person in sorted(here - set(slot_of)):
            free = next(s for s in range(slots) if s not in taken)
            slot_of[person] = free
            taken.add(free)
        for person, slot in slot_of.items():
            track[row, slot] = person
            present[row, slot] = True
            rows_of.setdefault(person, []).append(row)
    for person, rows in rows_of.items():
        rows = np.array(rows)
        slot_index = track[rows] == person
        motion[rows, np.argmax(slot_index, axis=1)] = track_motion(recording, person, times[rows])
    return ReplayPlan(recording, times, motion.astype(np.float32), present, track, h)


@dataclass(frozen=True)
class SceneGeometry:
    """Where people walk in a recording: the centre of the walked area and the main flow's axis."""

    centre: np.ndarray  # [2]
    flow: np.ndarray  # [2] unit vector


@functools.lru_cache(maxsize=64)
def scene_geometry(recording: Recording) -> SceneGeometry:
    centre = np.median(recording.positions, axis=0)
    v = recording.velocities
    moments = v.T @ v if len(v) else np.eye(2)
    values, vectors = np.linalg.eigh(moments)
    return SceneGeometry(centre, vectors[:, int(np.argmax(values))])


class RecordedScene(Scenario):
    """A scenario whose humans replay one or more recordings (:data:`SCENES`); see the module."""

    name = "recorded"
    replayed = True
    files: tuple[str, ...] = ()

    def scene_files(self, cfg) -> tuple[str, ...]:
        return self.files

    def recordings(self, cfg) -> list[Recording]:
        folder = data_folder(cfg.recording.data)
        return [read_recording(str(folder / file), cfg.recording.seconds_per_frame) for file in self.scene_files(cfg)]

    def counts(self, cfg) -> tuple[int, int]:
        """(slots, 0): as many as the recordings ever hold at once, or ``recording.max_people`` if fewer."""
        most = max(most_at_once(r) for r in self.recordings(cfg))
        limit = cfg.recording.max_people
        return (most if limit is None else min(most, limit)), 0

    def check_counts(self, cfg) -> None:
        for key in ("n_dynamic", "n_static"):
            if getattr(cfg, key) is not None:
                raise ConfigError(f"env.{key}: scenario {self.name!r} replays its recording, which decides who "
                                  f"is there; leave it null, got {getattr(cfg, key)}")

    def start_moments(self, cfg) -> list[tuple[int, float]]:
        """(recording, start seconds) of every possible start: the recorded frames with the history's
        room before them and the time limit's after them, in recording order."""
        out = []
        lookback = (cfg.history - 1) * cfg.time_step
        for index, recording in enumerate(self.recordings(cfg)):
            frames = np.unique(np.concatenate([t.times for t in recording.tracks]))
            ok = frames[(frames >= lookback) & (frames + cfg.time_limit <= recording.duration)]
            out.extend((index, float(t)) for t in ok)
        return out

    def world_count(self, cfg) -> int:
        """How many distinct worlds a phase has (one per start moment)."""
        return len(self.start_moments(cfg))

    def sample(self, rng: np.random.Generator, cfg) -> World:
        raise ConfigError(f"scenario {self.name!r}: a recorded world is drawn by episode (sample_episode)")

    def sample_episode(self, rng: np.random.Generator, cfg, phase: str, episode: int) -> World:
        moments = self.start_moments(cfg)
        if not moments:
            raise PlacementError(f"scenario {self.name!r}: no start moment in {', '.join(self.scene_files(cfg))} "
                                 f"leaves {cfg.time_limit} s of recording after {cfg.history} frames of history")
        order = np.random.default_rng([cfg.seed, PHASES[phase], 7919]).permutation(len(moments))
        index, start = moments[order[episode % len(moments)]]
        recording = self.recordings(cfg)[index]
        slots = self.counts(cfg)[0]
        plan = make_plan(recording, start, max(most_at_once(r) for r in self.recordings(cfg)), cfg)
        robot_start, robot_goal = robot_path(rng, cfg, recording, plan)
        person, _ = shown_people(plan, 0, np.array(robot_start, dtype=np.float32), None, cfg.recording.max_people)
        motion, mask = people_motion(plan, 0, person)
        history = np.zeros((len(person), cfg.history, 4), dtype=np.float32)
        for slot in np.flatnonzero(mask):
            history[slot] = plan.own_past(0, int(person[slot]))
        return World(motion[:, :2].astype(np.float64), motion[:, :2].astype(np.float64), np.zeros((0, 2)),
                     robot_start=robot_start, robot_goal=robot_goal, mask=mask, velocity=motion[:, 2:],
                     history=history, plan=plan, person=person)


def shown_people(plan: ReplayPlan, step: int, robot_pos: np.ndarray, shown: np.ndarray | None,
                 limit: int | None) -> tuple[np.ndarray, np.ndarray]:
    """(the recorded person each env slot shows at ``step`` [slots], −1 for none; which slots show a new
    person [slots] bool). Everyone (``limit`` None): slot j shows the plan's slot j. Else the ``limit``
    people nearest to ``robot_pos`` (ties by slot): one still among them keeps its env slot, newcomers
    take the free ones nearest first. ``shown``: the slots' people at the step before (None at reset)."""
    row = plan.row(step)
    if limit is None:
        person = np.where(plan.present[row], plan.track[row], -1)
    else:
        slots = np.flatnonzero(plan.present[row])
        gaps = np.linalg.norm(plan.motion[row, slots, :2] - robot_pos, axis=1)
        nearest = plan.track[row, slots[np.lexsort((slots, gaps))][:limit]]
        size = min(limit, plan.present.shape[1])
        person = np.full(size, -1, dtype=np.int64)
        keep = np.zeros(0, dtype=np.int64) if shown is None else shown[np.isin(shown, nearest) & (shown >= 0)]
        if shown is not None:
            person[np.isin(shown, keep)] = shown[np.isin(shown, keep)]
        newcomers = [p for p in nearest.tolist() if p not in set(keep.tolist())]
        person[np.flatnonzero(person < 0)[:len(newcomers)]] = newcomers
    before = np.full_like(person, -1) if shown is None else shown
    return person, (person >= 0) & (person != before)


def people_motion(plan: ReplayPlan, step: int, person: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(px, py, vx, vy) [slots, 4] of the people the env slots show at ``step`` (zeros where none),
    and the mask [slots]."""
    row = plan.row(step)
    mask = person >= 0
    motion = np.zeros((len(person), 4), dtype=np.float32)
    if mask.any():
        slot_of = {int(t): j for j, t in enumerate(plan.track[row]) if t >= 0}
        motion[mask] = plan.motion[row, [slot_of[int(t)] for t in person[mask]]]
    return motion, mask


def robot_path(rng: np.random.Generator, cfg, recording: Recording, plan: ReplayPlan) -> tuple[tuple, tuple]:
    """The robot's (start, goal) across the scene's main flow (see the module), clear at t0."""
    geometry = scene_geometry(recording)
    across = np.array([-geometry.flow[1], geometry.flow[0]])
    row = plan.row(0)
    people = plan.motion[row, plan.present[row], :2]
    need = cfg.robot.radius + cfg.human.radius + cfg.placement.clearance
    r = cfg.recording
    for _ in range(cfg.placement.max_tries):
        radius, angle = r.path_jitter * math.sqrt(rng.random()), rng.random() * 2 * math.pi
        centre = geometry.centre + radius * np.array([math.cos(angle), math.sin(angle)])
        turn = rng.uniform(-r.path_angle, r.path_angle)
        sign = 1.0 if rng.random() < 0.5 else -1.0
        c, s = math.cos(turn), math.sin(turn)
        direction = sign * np.array([c * across[0] - s * across[1], s * across[0] + c * across[1]])
        start, goal = centre - direction * r.robot_distance / 2, centre + direction * r.robot_distance / 2
        if len(people) == 0 or np.linalg.norm(people - start, axis=1).min() >= need:
            return tuple(float(v) for v in start), tuple(float(v) for v in goal)
    raise PlacementError(f"recording {recording.path!r}: no robot path clear of the people at t = {plan.times[row]:.2f} s "
                         f"in {cfg.placement.max_tries} tries")


class LeaveOneOut(RecordedScene):
    """Training among real people: every scene but ``env.recording.held_out``, and the training-only
    recordings (the ETH/UCY leave-one-out protocol). Each episode draws its recording by the rule of
    every recorded scene, over the moments of all of them."""

    name = "eth_ucy_loo"

    def test_scenario(self, cfg) -> str:
        self.scene_files(cfg)  # checks the held-out key
        return cfg.recording.held_out

    def scene_files(self, cfg) -> tuple[str, ...]:
        held = cfg.recording.held_out
        if held not in HELD_OUT_SCENES:
            raise ConfigError(f"env.recording.held_out: scenario eth_ucy_loo needs the scene left out, one of "
                              f"{', '.join(HELD_OUT_SCENES)}; got {held!r}")
        return tuple(f for scene in (*HELD_OUT_SCENES, *TRAINING_ONLY) if scene != held for f in SCENES[scene])


for _name, _files in SCENES.items():
    register_scenario(type(f"Recorded_{_name}", (RecordedScene,), {"name": _name, "files": _files,
                                                                    "__doc__": f"ETH/UCY {_name}: {', '.join(_files)}"}))
register_scenario(LeaveOneOut)


def scene_of(state_phase: int, phase_names: Mapping[str, int] = PHASES) -> str:
    """The phase name of a phase code."""
    return {code: name for name, code in phase_names.items()}[int(state_phase)]


class ReplayCrowd:
    """The humans of B recorded worlds: each world's :class:`ReplayPlan`, found from its phase and
    episode (the state's ("info", "phase") and ("info", "episode")) and its step count, so a restored
    state replays as the original. Nothing to build or simulate: a step reads the plan's next row."""

    def __init__(self, batch: int, n_humans: int, cfg):
        self.cfg = cfg
        self._plans: dict[tuple[int, int], ReplayPlan] = {}

    def plan(self, phase: int, episode: int) -> ReplayPlan:
        key = (int(phase), int(episode))
        if key not in self._plans:
            from astg_rl.envs.scenarios import sample_world

            if len(self._plans) > 4096:  # plans of finished episodes
                self._plans.clear()
            self._plans[key] = sample_world(self.cfg, scene_of(phase), int(episode)).plan
        return self._plans[key]

    def remember(self, phase: int, episode: int, plan: ReplayPlan) -> None:
        self._plans[(int(phase), int(episode))] = plan

    def build(self, *args: Any, **kwargs: Any) -> None:
        pass

    def advance(self, state: Mapping[Any, np.ndarray], robot_pos: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, list, np.ndarray]:
        """(humans [B, N, 5] at the next step, their mask [B, N], the (world, slot, history [H, 5]) of
        every slot that shows a new person at the next step, and the person each slot shows [B, N]).
        ``robot_pos`` [B, 2]: where the robot will be (who is nearest, with ``recording.max_people``);
        None: where it is."""
        humans, shown = state[("humans", "state")], state[PERSON]
        phases, episodes = state[("info", "phase")], state[("info", "episode")]
        steps = state["step_count"][:, 0] + 1
        robot_pos = state[("robot", "state")][:, 0:2] if robot_pos is None else robot_pos
        nxt = humans.copy()
        mask = np.zeros(humans.shape[:2], dtype=bool)
        person = np.full(humans.shape[:2], -1, dtype=np.int64)
        fresh = []
        radius = np.float32(self.cfg.human.radius)
        for b in range(humans.shape[0]):
            plan = self.plan(phases[b], episodes[b])
            step = min(int(steps[b]), self.cfg.max_steps)
            person[b], new = shown_people(plan, step, robot_pos[b], shown[b], self.cfg.recording.max_people)
            motion, mask[b] = people_motion(plan, step, person[b])
            nxt[b, :, :4] = motion
            nxt[b, :, 4] = radius
            for slot in np.flatnonzero(new):
                past = plan.own_past(step, int(person[b, slot]))
                fresh.append((b, int(slot), np.concatenate([past, np.full((len(past), 1), radius)], axis=1)))
        return nxt, mask, fresh, person
