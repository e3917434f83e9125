"""A single-world Gymnasium view of the same simulator: ``gymnasium.make("astg_rl/CrowdNav-v0")``.

Observation: a dict of NumPy arrays, ``robot`` [9], ``humans`` [N, 5], ``history`` [N, H, 5],
``mask`` and ``static`` [N] (int8). Action: ``Discrete(81)`` or a ``Box`` velocity in continuous
mode ((v, rotation) for a unicycle robot). ``info`` carries ``event`` ("none", "success", "collision", "timeout"), ``d_min``,
``discomfort``, ``time`` and ``episode``. ``reset(seed=s)`` restarts the episode counter of seed s;
``reset(options={"phase": "test", "episode": i})`` runs a chosen fixed world.

A step runs the env's NumPy step (:meth:`CrowdNavEnv.step_arrays`) on the world's arrays directly,
without building a tensordict: the same trajectory as ``CrowdNavEnv(batch_size=1).step``, bit for bit
(``tests/test_env_step.py``), at a fraction of the cost.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from astg_rl import GYM_ENV_ID
from astg_rl.config import ConfigError
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import EVENT_NAMES
from astg_rl.envs.state import HUMAN, ROBOT

ENV_ID = GYM_ENV_ID


class CrowdNavGymEnv(gymnasium.Env):
    """Gymnasium wrapper around a :class:`CrowdNavEnv` with one world; kwargs are env config keys."""

    metadata = {"render_modes": []}

    def __init__(self, cfg=None, **overrides: Any):
        self.env = CrowdNavEnv(cfg, batch_size=1, **overrides)
        n, h = self.env.n_humans, self.env.cfg.history
        box = lambda *shape: spaces.Box(-np.inf, np.inf, shape=shape, dtype=np.float32)  # noqa: E731
        flags = lambda n: spaces.Box(0, 1, shape=(n,), dtype=np.int8)  # noqa: E731  (N may be 0)
        self.observation_space = spaces.Dict({
            "robot": box(ROBOT.width), "humans": box(n, HUMAN.width), "history": box(n, h, HUMAN.width),
            "mask": flags(n), "static": flags(n),
        })
        if self.env.cfg.action_mode == "discrete":
            self.action_space = spaces.Discrete(self.env.actions.shape[0])
        else:  # the env's bounds: (vx, vy) in [−v_pref, v_pref]², or a unicycle's (v, rotation) in [0, v_pref] × [−c, c]
            space = self.env.action_spec.space
            self.action_space = spaces.Box(space.low[0].numpy(), space.high[0].numpy(), dtype=np.float32)
        self._state: dict[Any, np.ndarray] | None = None  # the world's state entries, [1, ...] each

    def _observation(self) -> dict[str, np.ndarray]:
        state = self._state
        return {
            "robot": state[("robot", "state")][0].copy(),
            "humans": state[("humans", "state")][0].copy(),
            "history": state[("humans", "history")][0].copy(),
            "mask": state[("humans", "mask")][0].astype(np.int8),
            "static": state[("humans", "static")][0].astype(np.int8),
        }

    def _info(self) -> dict[str, Any]:
        state = self._state
        return {
            "event": EVENT_NAMES[int(state[("info", "event")][0])],
            "d_min": float(state[("info", "d_min")][0, 0]),
            "discomfort": bool(state[("info", "discomfort")][0, 0]),
            "time": float(state["time"][0, 0]),
            "episode": int(state[("info", "episode")][0]),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.set_seed(seed)
        options = dict(options or {})
        phase = options.pop("phase", self.env.phase)
        episode = options.pop("episode", None)
        if options:
            raise ValueError(f"reset options: unknown keys {sorted(options)}; known: ['episode', 'phase']")
        whole = isinstance(episode, (int, np.integer)) and not isinstance(episode, (bool, np.bool_))
        if episode is not None and not whole:  # 2.7 would silently run episode 2
            raise ConfigError(f"reset options: episode must be an integer index, got {episode!r}")
        self.env.set_phase(phase)
        td = self.env.reset(episodes=None if episode is None else [int(episode)])
        self._state = {key: td.get(key).numpy() for key in self.env.world_state_keys}
        return self._observation(), self._info()

    def step(self, action):
        if self._state is None:
            raise RuntimeError("CrowdNavGymEnv.step called before reset")
        if self.env.cfg.action_mode == "discrete":
            act = np.array([discrete_index(action)], dtype=np.int64)
        else:
            act = np.asarray(action, dtype=np.float32).reshape(1, 2)
        out = self.env.step_arrays(self._state, act)
        self._state = {**self._state, **out}
        return (self._observation(), float(out["reward"][0, 0]), bool(out["terminated"][0, 0]),
                bool(out["truncated"][0, 0]), self._info())


def discrete_index(action) -> int:
    """One integer action index (a Python or NumPy int, or an integral float); ConfigError otherwise."""
    if type(action) is int and -2**63 <= action < 2**63:  # the common case, without NumPy
        return action
    value = np.asarray(action)
    integral = value.dtype.kind in "iu" or (value.dtype.kind == "f" and np.isfinite(value).all()
                                            and (value == np.round(value)).all())
    if value.size != 1 or not integral:
        raise ConfigError(f"action: expected one integer action index, got {action!r}")
    index = int(value.reshape(-1)[0])
    if not -2**63 <= index < 2**63:  # beyond any action table, and beyond an int64 tensor
        raise ConfigError(f"action: index {action!r} is out of range")
    return index


def register() -> None:
    """Registers ``astg_rl/CrowdNav-v0`` with Gymnasium (done on ``import astg_rl``)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="astg_rl.envs.gym:CrowdNavGymEnv")
