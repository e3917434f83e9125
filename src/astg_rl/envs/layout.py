"""The env's state entries: their keys, and the shape and dtype of each for ``batch`` worlds of a config.

Torch-free (NumPy dtypes), so that the memory check of a run (:func:`observation_bytes`) needs no torch;
:func:`astg_rl.envs.crowd_nav.state_spec` builds the env's observation spec from the same table. The
columns of the state rows are named in :mod:`astg_rl.envs.state`.
"""

from __future__ import annotations

import math

import numpy as np

from astg_rl.envs.registry import SCENARIOS
from astg_rl.envs.state import HUMAN, ROBOT

STATE_KEYS = (
    ("robot", "state"), ("humans", "state"), ("humans", "history"), ("humans", "goal"),
    ("humans", "mask"), ("humans", "static"), "step_count", "time",
    ("info", "event"), ("info", "d_min"), ("info", "discomfort"), ("info", "human_contacts"),
    ("info", "phase"), ("info", "episode"),
)
V_PREF = ("humans", "v_pref")  # [B, N] each human's preferred speed: a state entry with human.randomize_attributes only
PERSON = ("humans", "person")  # [B, N] int64: the recorded person each slot shows (−1: none); recorded worlds only
# What a policy may read of the state (the humans' goals and the info entries are the simulator's):
# the inputs of the lookahead actor, the entries of imitation data and of the replay buffer.
OBSERVATION_KEYS = (("robot", "state"), ("humans", "state"), ("humans", "history"), ("humans", "mask"),
                    ("humans", "static"), "step_count")


def state_shapes(cfg, batch: int) -> dict[tuple[str, ...] | str, tuple[tuple[int, ...], np.dtype]]:
    """(shape, dtype) of every state entry of ``batch`` worlds of ``cfg`` (an EnvConfig), widths from
    :mod:`astg_rl.envs.state`: the one layout the env's spec is built from and the memory check reads
    (without allocating anything, whatever the sizes)."""
    n, h = sum(SCENARIOS[cfg.scenario].counts(cfg)), cfg.history
    f32, i64, flag = np.dtype(np.float32), np.dtype(np.int64), np.dtype(np.bool_)
    shapes = {
        ("robot", "state"): ((batch, ROBOT.width), f32),
        ("humans", "state"): ((batch, n, HUMAN.width), f32),
        ("humans", "history"): ((batch, n, h, HUMAN.width), f32),
        ("humans", "goal"): ((batch, n, 2), f32),
        ("humans", "mask"): ((batch, n), flag),
        ("humans", "static"): ((batch, n), flag),
        ("info", "event"): ((batch,), i64),
        ("info", "d_min"): ((batch, 1), f32),
        ("info", "discomfort"): ((batch, 1), flag),
        ("info", "human_contacts"): ((batch, 1), i64),
        ("info", "phase"): ((batch,), i64),
        ("info", "episode"): ((batch,), i64),
        "step_count": ((batch, 1), i64),
        "time": ((batch, 1), f32),
    }
    if cfg.human.randomize_attributes:
        shapes[V_PREF] = ((batch, n), f32)
    if cfg.human.policy == "replay":
        shapes[PERSON] = ((batch, n), i64)
    return shapes


def observation_bytes(cfg) -> int:
    """Bytes of one world's observation (the :data:`OBSERVATION_KEYS` entries of :func:`state_shapes`):
    what one state of a transition holds in the replay buffer."""
    shapes = state_shapes(cfg, 1)
    return sum(math.prod(shapes[key][0]) * shapes[key][1].itemsize for key in OBSERVATION_KEYS)
