"""CrowdNavEnv: B independent crowd worlds stepped as one batch (SPEC §1).

All simulation state lives in the tensordict (keys below, batch-first); the only thing the env keeps
besides its config is one pyrvo simulator per world, which follows that state (a restored or edited
tensordict steps the same as the original; see :mod:`astg_rl.envs.orca`), and an episode counter per
phase.

| key | shape | meaning |
|---|---|---|
| ("robot", "state") | [B, 9] | px, py, vx, vy, r, gx, gy, v_pref, θ (world frame; θ the heading) |
| ("humans", "state") | [B, N, 5] | px, py, vx, vy, r (world frame) |
| ("humans", "history") | [B, N, H, 5] | last H human states, oldest first |
| ("humans", "goal") | [B, N, 2] | ORCA goals (simulator state; policies do not read it) |
| ("humans", "mask"), ("humans", "static") | [B, N] | real human, static human |
| "step_count", "time" | [B, 1] | steps and seconds since reset |
| ("info", "event") | [B] | 0 none, 1 success, 2 collision, 3 timeout |
| ("info", "d_min"), ("info", "discomfort") | [B, 1] | closest body gap of the step, discomfort step |
| ("info", "human_contacts") | [B, 1] | pairs of human bodies overlapping after the step (logged only) |
| ("info", "phase"), ("info", "episode") | [B] | which fixed world the env is running |
| "action" | [B] or [B, 2] | index into the 81 actions, or (vx, vy) in continuous mode ((v, rotation) for a unicycle) |

Episode i of a phase ("train", "val", "test", "imitation") is a fixed world whatever B is and in whatever order
worlds reset: each reset world takes the next index of the current phase's counter
(:meth:`set_phase`), or the indices given as ``env.reset(td, episodes=...)``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from astg_rl.config import ConfigError
from astg_rl.envs.arrays import Array
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.dynamics import (
    action_table,
    clip_speed,
    human_contacts,
    robot_next_state,
    shift_history,
    step_outcome,
)
from astg_rl.envs.layout import (  # noqa: F401  (re-exported: their home before envs.layout)
    OBSERVATION_KEYS, PERSON, STATE_KEYS, V_PREF, observation_bytes, state_shapes,
)
from astg_rl.envs.orca import CROWDS
from astg_rl.envs.replay import ReplayCrowd
from astg_rl.envs.scenarios import PHASES, SCENARIOS, sample_world
from astg_rl.envs.state import HUMAN, ROBOT, row
from astg_rl.tdutils import entries, nested_tensordict, require

STEP_KEYS = (("robot", "state"), ("humans", "state"), ("humans", "history"), ("humans", "goal"),
             ("humans", "mask"), ("humans", "static"), "step_count")  # what a step reads (and V_PREF)
RECORDED_KEYS = (("info", "phase"), ("info", "episode"), PERSON)  # what a recorded world's step reads besides
CROWDS["replay"] = ReplayCrowd  # env.human.policy=replay: the recorded scenarios (astg_rl.envs.replay)

PLACEMENT_CHECK_EPISODES = 20  # episodes per phase sampled at construction


def make_env_config(cfg: EnvConfig | Mapping[str, Any] | None = None, **overrides: Any) -> EnvConfig:
    """An :class:`EnvConfig` from a config, a mapping or nothing, with keyword overrides. A config
    without overrides is taken as it is (it was checked when it was made), as a copy of its own, since
    the env's ``set_seed`` sets its seed."""
    if isinstance(cfg, EnvConfig):
        return dataclasses.replace(cfg) if not overrides else EnvConfig.from_dict(cfg.to_dict(), **overrides)
    return EnvConfig.from_dict(cfg, **overrides)


def episode_indices(episodes: torch.Tensor | Sequence[int]) -> list[int]:
    """Episode indices as a list of ints, or ConfigError for a negative or non-integral one."""
    values = torch.as_tensor(episodes).reshape(-1)
    if values.dtype == torch.bool or (values.dtype.is_floating_point and not torch.equal(values, values.round())):
        raise ConfigError(f"episodes: must be integer indices, got {values.tolist()}")
    if values.numel() and int(values.min()) < 0:
        raise ConfigError(f"episodes: must be >= 0, got {values.tolist()}")
    return [int(e) for e in values.tolist()]


def crowd_step(crowd, state: TensorDictBase | Mapping[Any, np.ndarray], randomized: bool) -> Array:
    """The humans' next states [B, N, 5] from ``state`` [B] (a tensordict, or its entries as NumPy
    arrays: the result is of the same kind): one step of ``crowd`` (a :data:`CROWDS` entry; ORCA reads
    the robot's current state when it is visible, never the action it is about to take).
    ``randomized`` (``human.randomize_attributes``): each human walks at its own preferred speed, the
    state's :data:`V_PREF` [B, N]; else at the config's."""
    tensors = isinstance(state, TensorDictBase)
    def read(key):
        value = require(state, key, "the humans' step") if tensors else state[key]
        return value.numpy() if tensors else value
    if isinstance(crowd, ReplayCrowd):  # the recording's next row (who is there may change: see CrowdNavEnv.step_arrays)
        nxt = crowd.advance({key: read(key) for key in (*STEP_KEYS, *RECORDED_KEYS)})[0]
        return torch.from_numpy(nxt) if tensors else nxt
    humans, goal, static, mask, robot = (read(key) for key in (
        ("humans", "state"), ("humans", "goal"), ("humans", "static"), ("humans", "mask"), ("robot", "state")))
    pos, vel = crowd.step(humans, goal, static, mask, robot, read(V_PREF) if randomized else None)
    nxt = np.concatenate([pos, vel, humans[..., HUMAN.kept]], axis=-1)
    return torch.from_numpy(nxt) if tensors else nxt


class SimulatedHumans:
    """The humans' next states as the simulator steps them, for the lookahead (``algorithm.query_env``,
    CrowdNav's ``query_env``): a crowd of its own (the env's human policy, a function of the state) that
    takes the step :meth:`CrowdNavEnv.step` will take, so the candidates see where the humans will really
    be rather than where constant velocity puts them (SPEC §2). The humans' step reads the robot's
    current state only, so one step per world serves every candidate action.

    ``__call__(td [B])`` -> [B, N, 5], reading :attr:`in_keys` (the observation, the humans' goals, and
    their preferred speeds with ``human.randomize_attributes``). A pickled copy (a collector worker)
    builds its crowd anew.
    """

    def __init__(self, cfg: EnvConfig):
        self.cfg = cfg
        self._crowd, self._shape = None, None
        self.in_keys = [*OBSERVATION_KEYS, ("humans", "goal"), *((V_PREF,) if cfg.human.randomize_attributes else ()),
                        *(RECORDED_KEYS if cfg.human.policy == "replay" else ())]

    def __call__(self, td: TensorDictBase) -> torch.Tensor:
        shape = tuple(require(td, ("humans", "state"), "the humans' step").shape[:2])
        if self._crowd is None or shape != self._shape:  # a batch of another size: a crowd for it
            self._crowd, self._shape = CROWDS[self.cfg.human.policy](shape[0], shape[1], self.cfg), shape
        return crowd_step(self._crowd, td, self.cfg.human.randomize_attributes)

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_crowd": None, "_shape": None}


def check_placement(cfg: EnvConfig, phases: Sequence[str]) -> None:
    """Places the first PLACEMENT_CHECK_EPISODES worlds of each phase (and a scenario's largest crowd, where
    its crowd size is drawn): PlacementError if one does not fit."""
    largest = getattr(SCENARIOS[cfg.scenario], "check_largest", None)
    if largest is not None:
        largest(cfg)
    for phase in phases:
        for episode in range(PLACEMENT_CHECK_EPISODES):
            sample_world(cfg, phase, episode)


CATEGORIES = {("info", "event"): 4, ("info", "phase"): len(PHASES)}  # categorical int entries: their counts


TORCH_DTYPES = {np.dtype(np.float32): torch.float32, np.dtype(np.int64): torch.int64, np.dtype(np.bool_): torch.bool}


def state_spec(cfg: EnvConfig, batch: int) -> Composite:
    """The spec of every state entry of ``batch`` worlds of ``cfg`` (the env's observation spec), from
    :func:`state_shapes`: flags and events categorical, the rest unbounded."""
    shape = (batch,)
    spec = Composite(robot=Composite(shape=shape), humans=Composite(shape=shape), info=Composite(shape=shape), shape=shape)
    for key, (size, np_dtype) in state_shapes(cfg, batch).items():
        dtype = TORCH_DTYPES[np_dtype]
        if dtype == torch.bool:
            spec[key] = Categorical(2, shape=size, dtype=torch.bool)
        elif key in CATEGORIES:
            spec[key] = Categorical(CATEGORIES[key], shape=size, dtype=dtype)
        else:
            spec[key] = Unbounded(size, dtype=dtype)
    return spec


class CrowdNavEnv(EnvBase):
    """Batched CrowdNav simulator as a TorchRL environment.

    Args:
        cfg: an :class:`EnvConfig`, a mapping of its keys, or None for the defaults.
        batch_size: number of worlds B (an int or ``[B]``).
        phase: which seed range resets draw from: "train", "val" or "test".
        **overrides: config keys, e.g. ``scenario="row3and2", n_dynamic=10``.
    """

    batch_locked = True

    def __init__(self, cfg: EnvConfig | Mapping[str, Any] | None = None, batch_size: int | Sequence[int] = 1,
                 phase: str = "train", device: str | torch.device = "cpu", **overrides: Any):
        cfg = make_env_config(cfg, **overrides)
        def whole(n: Any) -> bool:  # bool is an int to Python, not a number of worlds
            return isinstance(n, int) and not isinstance(n, bool) and n >= 1
        batch = [batch_size] if not isinstance(batch_size, (Sequence, torch.Size)) else list(batch_size)
        if len(batch) != 1 or not whole(batch[0]):
            raise ConfigError(f"batch_size: must be one integer >= 1, got {batch_size!r}")
        super().__init__(device=device, batch_size=torch.Size(batch))
        self.cfg = cfg
        self.n_dynamic, self.n_static = SCENARIOS[cfg.scenario].counts(cfg)
        self.n_humans = self.n_dynamic + self.n_static
        self.num_worlds = batch[0]
        self.actions = action_table(cfg)  # [A, 2] (vx, vy), or (v, rotation) for a unicycle robot
        self._action_rows = self.actions.numpy()
        self._crowd = CROWDS[cfg.human.policy](self.num_worlds, self.n_humans, cfg)  # the humans' motion
        self._counters = {name: 0 for name in PHASES}
        self.set_phase(phase)
        self.world_state_keys = STATE_KEYS + ((V_PREF,) if cfg.human.randomize_attributes else ())
        self.step_keys = STEP_KEYS + ((V_PREF,) if cfg.human.randomize_attributes else ())  # what a step reads
        self.replayed = cfg.human.policy == "replay"  # recorded people: who is there changes during an episode
        if self.replayed:
            self.step_keys += RECORDED_KEYS
            self.world_state_keys += (PERSON,)
        self._make_specs()
        self._state_shapes = state_shapes(cfg, self.num_worlds)  # NumPy's dtypes
        check_placement(cfg, ("train", "test"))  # a crowd too dense to place fails here rather than mid-run

    # ------------------------------------------------------------------ phases and seeds
    def set_phase(self, phase: str, first_episode: int | None = None) -> None:
        """Draws the next resets from ``phase``, starting at ``first_episode`` when given."""
        if phase not in PHASES:
            raise ConfigError(f"phase: unknown phase {phase!r}; known: {sorted(PHASES)}")
        if first_episode is not None:
            if first_episode < 0:
                raise ConfigError(f"first_episode: must be >= 0, got {first_episode}")
            self._counters[phase] = int(first_episode)
        self.phase = phase

    @property
    def episode_counters(self) -> dict[str, int]:
        """The next episode index of every phase (save it to resume a run)."""
        return dict(self._counters)

    def load_episode_counters(self, counters: Mapping[str, int]) -> None:
        for name, value in counters.items():
            if name not in PHASES:
                raise ConfigError(f"episode_counters: unknown phase {name!r}")
            self._counters[name] = int(value)

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self.cfg.seed = int(seed)
            self._counters = {name: 0 for name in PHASES}

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        b = self.num_worlds
        shape = (b,)
        self.observation_spec = state_spec(self.cfg, b)
        if self.cfg.action_mode == "discrete":
            self.action_spec = Categorical(self.actions.shape[0], shape=shape, dtype=torch.int64)
        elif self.cfg.robot.kinematics == "unicycle":  # (v, rotation)
            v, c = self.cfg.robot.v_pref, self.cfg.robot.rotation_constraint
            self.action_spec = Bounded(torch.tensor([0.0, -c]).expand(b, 2), torch.tensor([v, c]).expand(b, 2),
                                       shape=(b, 2))
        else:
            v = self.cfg.robot.v_pref
            self.action_spec = Bounded(-v, v, shape=(b, 2))
        self.reward_spec = Unbounded((b, 1))
        flag = Categorical(2, shape=(b, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=shape)

    # ------------------------------------------------------------------ reset
    def _reset(self, tensordict: TensorDictBase | None, episodes: torch.Tensor | Sequence[int] | None = None,
               **kwargs: Any) -> TensorDictBase:
        b = self.num_worlds
        if tensordict is not None and "_reset" in tensordict.keys():
            reset = tensordict.get("_reset").reshape(b)
        else:
            reset = torch.ones(b, dtype=torch.bool)
        worlds = reset.nonzero().squeeze(-1).tolist()
        advance = episodes is None
        if episodes is None:
            start = self._counters[self.phase]
            episodes = list(range(start, start + len(worlds)))
        else:
            episodes = episode_indices(episodes)
            if len(episodes) != len(worlds):
                raise ConfigError(f"episodes: {len(episodes)} indices given for {len(worlds)} worlds to reset")
        state = self._current_or_zeros(tensordict)
        if worlds:
            # sampling is per world (rejection sampling from the episode's own generator); the writes
            # are batched over the reset worlds
            layouts = [sample_world(self.cfg, self.phase, episode) for episode in episodes]
            if advance:  # only once every world could be placed
                self._counters[self.phase] += len(worlds)
            self._place(state, np.array(worlds, dtype=np.int64), layouts, episodes)
        flags = np.zeros((b, 1), dtype=bool)
        state.update(done=flags, terminated=flags.copy(), truncated=flags.copy())
        return nested_tensordict({key: torch.from_numpy(value) for key, value in state.items()}, self.batch_size,
                                 self.device)

    def _place(self, state: dict[Any, np.ndarray], idx: np.ndarray, layouts: list, episodes: list[int]) -> None:
        """Writes the start of episodes ``episodes`` (their sampled ``layouts``) into worlds ``idx`` of
        ``state`` (NumPy arrays, written in place), and builds their ORCA simulators."""
        cfg, n, h, k = self.cfg, self.n_humans, self.cfg.history, len(idx)
        positions = np.stack([np.concatenate([w.dynamic_start, w.static_position]) for w in layouts])
        goals = np.stack([np.concatenate([w.dynamic_goal, w.static_position]) for w in layouts])
        robots = []
        for w in layouts:  # a recorded world has a robot path of its own
            (sx, sy), (gx, gy) = w.robot_start or cfg.robot_start, w.robot_goal or cfg.robot_goal
            robots.append(row(ROBOT.fields, px=sx, py=sy, vx=0.0, vy=0.0, radius=cfg.robot.radius, gx=gx, gy=gy,
                              v_pref=cfg.robot.v_pref, theta=math.atan2(gy - sy, gx - sx)))
        robot_row = np.array(robots, dtype=np.float32)  # [k, 9]
        new_humans = np.zeros((k, n, HUMAN.width), dtype=np.float32)
        new_humans[..., HUMAN.pos] = positions.astype(np.float32)
        new_humans[..., HUMAN.radius_index] = cfg.human.radius
        replayed = layouts[0].plan is not None
        randomized = V_PREF in state
        if randomized:  # each dynamic human's own radius and speed (static humans: human.radius, speed 0)
            nd = self.n_dynamic
            new_humans[:, :nd, HUMAN.radius_index] = np.stack([w.dynamic_radius for w in layouts])
            state[V_PREF][idx] = 0.0
            state[V_PREF][idx, :nd] = np.stack([w.dynamic_v_pref for w in layouts])
        new_mask = np.ones((k, n), dtype=bool)
        if layouts[0].mask is not None:  # who is there (a recording, a world of a drawn crowd size)
            new_mask = np.stack([w.mask for w in layouts])
        if replayed:  # how they move, and their recorded past
            new_humans[..., HUMAN.vel] = np.stack([w.velocity for w in layouts])
            past = np.zeros((k, n, h, HUMAN.width), dtype=np.float32)
            past[..., HUMAN.motion] = np.stack([w.history for w in layouts])
            past[..., HUMAN.radius_index] = cfg.human.radius
            state[PERSON][idx] = np.stack([w.person for w in layouts])
            for w, episode in zip(layouts, episodes):
                self._crowd.remember(PHASES[self.phase], episode, w.plan)
        state[("robot", "state")][idx] = robot_row
        state[("humans", "state")][idx] = new_humans
        state[("humans", "mask")][idx] = new_mask
        state[("humans", "goal")][idx] = goals.astype(np.float32)
        state[("humans", "static")][idx] = np.arange(n) >= self.n_dynamic
        state[("humans", "history")][idx] = past if replayed else new_humans[..., None, :]
        state["step_count"][idx] = 0
        state["time"][idx] = 0.0
        state[("info", "event")][idx] = 0
        state[("info", "discomfort")][idx] = False
        state[("info", "human_contacts")][idx] = human_contacts(new_humans, new_mask)
        state[("info", "phase")][idx] = PHASES[self.phase]
        state[("info", "episode")][idx] = episodes
        # the body gap at the start, so that d_min is defined before the first step
        rpos, hpos = robot_row[:, ROBOT.pos], new_humans[..., HUMAN.pos]
        start = step_outcome(cfg, rpos, rpos, robot_row[:, ROBOT.goal], hpos, hpos,
                             new_humans[..., HUMAN.radius_index], new_mask, np.zeros((k, 1), dtype=np.int64))
        state[("info", "d_min")][idx] = start["d_min"]
        humans, static, mask, robot = (state[key] for key in (
            ("humans", "state"), ("humans", "static"), ("humans", "mask"), ("robot", "state")))
        v_pref = state[V_PREF] if randomized else None
        for world in idx.tolist():
            self._crowd.build(world, humans[world], static[world], mask[world], robot[world],
                              None if v_pref is None else v_pref[world])

    def _current_or_zeros(self, tensordict: TensorDictBase | None) -> dict[Any, np.ndarray]:
        """Copies of the state entries of ``tensordict`` as NumPy arrays (zeros where absent), to write
        resets into.

        TorchRL's ``step_and_maybe_reset`` passes only the "_reset" mask; the rows of the worlds not
        reset are then taken from its own copy, so zeros there are never seen.
        """
        state = {}
        for key, (shape, dtype) in self._state_shapes.items():
            value = None if tensordict is None else tensordict.get(key, None)
            state[key] = value.numpy().copy() if value is not None else np.zeros(shape, dtype=dtype)
        return state

    # ------------------------------------------------------------------ step
    def robot_command(self, action: Array) -> Array:
        """The action-table row [B, 2] an action stands for: a discrete index [B], or a continuous
        action [B, 2] clipped to what the robot can do. Rows are velocities (vx, vy), speed at most
        v_pref; for a unicycle robot (v, rotation) with v in [0, v_pref] and |rotation| at most the
        rotation constraint. A torch tensor in gives a tensor out, a NumPy array an array."""
        command = self._command(action.numpy() if isinstance(action, torch.Tensor) else np.asarray(action))
        return torch.from_numpy(command) if isinstance(action, torch.Tensor) else command

    def _command(self, action: np.ndarray) -> np.ndarray:
        b = self.num_worlds
        if self.cfg.action_mode == "discrete":
            if action.dtype.kind not in "iu" or action.shape != (b,):
                raise ConfigError(f"action: expected integer indices of shape [{b}], got {action.dtype} "
                                  f"{list(action.shape)}")
            low, high = (int(action[0]),) * 2 if b == 1 else (int(action.min()), int(action.max()))
            if low < 0 or high >= len(self._action_rows):
                raise ConfigError(f"action: indices must lie in 0..{len(self._action_rows) - 1}, got {low}..{high}")
            return self._action_rows[action]
        if action.shape != (b, 2):
            raise ConfigError(f"action: expected velocities of shape [{b}, 2], got {list(action.shape)}")
        command, robot = action.astype(np.float32, copy=False), self.cfg.robot
        finite = np.isfinite(command).all(-1)
        if not finite.all():
            what = "(v, rotation) pairs" if robot.kinematics == "unicycle" else "velocities"
            raise ConfigError(f"action: {what} must be finite numbers, got {command[~finite].tolist()}")
        if robot.kinematics == "unicycle":
            return np.stack([np.clip(command[:, 0], 0.0, robot.v_pref),
                             np.clip(command[:, 1], -robot.rotation_constraint, robot.rotation_constraint)], axis=-1)
        return clip_speed(command, robot.v_pref)

    def step_arrays(self, state: Mapping[Any, np.ndarray], action: np.ndarray) -> dict[Any, np.ndarray]:
        """One step of the B worlds as NumPy arrays: ``state`` holds the :attr:`step_keys` (shapes as
        in the table above), ``action`` the actions [B] or [B, 2]. Returns the entries the step
        changes (the robot's and humans' states, the history, the step count and
        time, the info of the step) and "reward", "terminated", "truncated", "done" [B, 1]; the other
        state entries carry over as they are. :meth:`step` runs this on the tensordict's memory; the
        Gymnasium view calls it directly."""
        robot, humans, mask = state[("robot", "state")], state[("humans", "state")], state[("humans", "mask")]
        step = state["step_count"] + 1
        cfg = self.cfg
        robot_next = robot_next_state(robot, self._command(action), cfg.time_step, cfg.robot.kinematics)
        before = humans[..., HUMAN.pos]
        if self.replayed:  # people come and go: a newcomer is checked where they appear, with their own past
            humans_next, mask, fresh, person = self._crowd.advance(state, robot_next[:, ROBOT.pos])
            if fresh:
                before = before.copy()
                for b, slot, _ in fresh:
                    before[b, slot] = humans_next[b, slot, HUMAN.pos]
        else:
            humans_next, fresh = crowd_step(self._crowd, state, cfg.human.randomize_attributes), ()
        out = step_outcome(cfg, robot[:, ROBOT.pos], robot_next[:, ROBOT.pos], robot[:, ROBOT.goal],
                           before, humans_next[..., HUMAN.pos], humans[..., HUMAN.radius_index], mask, step)
        history = shift_history(state[("humans", "history")], humans_next)
        for b, slot, past in fresh:
            history[b, slot] = past
        changed = {("humans", "mask"): mask, PERSON: person} if self.replayed else {}
        return {
            **changed,
            ("robot", "state"): robot_next,
            ("humans", "state"): humans_next,
            ("humans", "history"): history,
            "step_count": step,
            "time": step.astype(np.float32) * np.float32(cfg.time_step),
            ("info", "event"): out["event"],
            ("info", "d_min"): out["d_min"],
            ("info", "discomfort"): out["discomfort"],
            ("info", "human_contacts"): human_contacts(humans_next, mask),
            "reward": out["reward"],
            "terminated": out["terminated"],
            "truncated": out["truncated"],
            "done": out["terminated"] | out["truncated"],
        }

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        current = entries(tensordict, self.world_state_keys + ("action",), "CrowdNavEnv.step")
        changed = self.step_arrays({key: current[key].numpy() for key in self.step_keys}, current["action"].numpy())
        out = {key: current[key] for key in self.world_state_keys}
        out.update((key, torch.from_numpy(value)) for key, value in changed.items())
        return nested_tensordict(out, self.batch_size, self.device)
