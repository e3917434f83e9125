"""The step's arithmetic gives the same float32 bits on NumPy arrays as on torch tensors (envs/arrays.py).

The simulator steps on NumPy and the lookahead on torch; if one operation rounded differently, the
lookahead's reward would drift from the step's and trajectories would change with the refactor.
"""

import dataclasses

import numpy as np
import pytest
import torch

from astg_rl.envs.arrays import NumpyOps, TorchOps, ops
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.dynamics import (
    clip_speed,
    closest_approach,
    human_contacts,
    preferred_velocity,
    robot_next_state,
    shift_history,
    step_outcome,
)


def same(a, b) -> bool:
    """Bit-identical arrays (a NumPy result against a torch one), shapes and dtypes included."""
    b = b.numpy()
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def rand(gen: np.random.Generator, *shape, scale: float = 3.0) -> np.ndarray:
    """Random float32 values with exact zeros, repeats and mixed magnitudes, as states hold."""
    x = (gen.standard_normal(shape) * scale * 10.0 ** gen.uniform(-3, 1, shape)).astype(np.float32)
    x.reshape(-1)[:: 7] = 0.0
    return x


@pytest.mark.parametrize("shape", [(1, 2), (5, 2), (1, 5, 2), (64, 20, 2), (3, 81, 2), (4, 7, 7, 2)])
def test_the_norm_rounds_as_torch_does(shape):
    x = rand(np.random.default_rng(0), *shape)
    assert same(NumpyOps.norm(x), TorchOps.norm(torch.from_numpy(x)))
    assert same(NumpyOps.norm(x, keepdim=True), TorchOps.norm(torch.from_numpy(x), keepdim=True))
    naive = np.sqrt(x[..., 0] * x[..., 0] + x[..., 1] * x[..., 1])
    if x.size > 1000:  # the reason the norm is torch's own: NumPy's expression rounds otherwise
        assert not np.array_equal(naive, NumpyOps.norm(x))


def test_clamp_and_broadcast_match_torch():
    x = rand(np.random.default_rng(1), 40, 3)
    x[0, 0] = np.nan
    assert same(NumpyOps.clamp(x, -0.5, 0.7), torch.from_numpy(x).clamp(-0.5, 0.7))
    assert same(NumpyOps.clamp(x, 1e-12), torch.from_numpy(x).clamp(1e-12, None))
    a, b = NumpyOps.broadcast(x[:, :1], x)
    assert a.shape == b.shape == x.shape
    assert ops(x) is NumpyOps and ops(torch.from_numpy(x)) is TorchOps


@pytest.mark.parametrize("seed", range(4))
def test_every_step_function_gives_the_same_bits_on_both(seed):
    gen = np.random.default_rng(seed)
    b, n, h = 6, 9, 4
    start, end = rand(gen, b, n, 2), rand(gen, b, n, 2)
    end[:, 0] = start[:, 0]  # a segment of length 0
    t = torch.from_numpy
    assert same(closest_approach(start, end), closest_approach(t(start), t(end)))
    goal, speed = rand(gen, b, n, 2), np.abs(rand(gen, b, n, 1)) + 0.1
    assert same(preferred_velocity(start, goal, 1.0), preferred_velocity(t(start), t(goal), 1.0))
    assert same(preferred_velocity(start, goal, speed), preferred_velocity(t(start), t(goal), t(speed)))
    assert same(clip_speed(start, 1.0), clip_speed(t(start), 1.0))
    humans = rand(gen, b, n, 5)
    humans[..., 4] = np.abs(humans[..., 4]) + 0.3
    mask = gen.random((b, n)) > 0.2
    assert same(human_contacts(humans, mask), human_contacts(t(humans), t(mask)))
    history = rand(gen, b, n, h, 5)
    assert same(shift_history(history, humans), shift_history(t(history), t(humans)))
    robot = rand(gen, b, 9)
    robot[:, 8] = gen.uniform(-np.pi, np.pi, b).astype(np.float32)
    holonomic, unicycle = rand(gen, b, 2), np.stack([np.abs(rand(gen, b)), rand(gen, b)], -1)
    assert same(robot_next_state(robot, holonomic, 0.25), robot_next_state(t(robot), t(holonomic), 0.25))
    assert same(robot_next_state(robot, unicycle, 0.25, "unicycle"),
                robot_next_state(t(robot), t(unicycle), 0.25, "unicycle"))


@pytest.mark.parametrize("reward", [{"kind": "crowdnav"}, {"kind": "crowdnav", "progress": 0.1},
                                    {"kind": "sgd3qn", "success": 0.25}])
def test_the_outcome_and_the_reward_are_the_same_on_both(reward):
    cfg = EnvConfig.from_dict({"reward": reward})
    gen = np.random.default_rng(5)
    b, n = 64, 7
    robot, robot_next, goal = rand(gen, b, 2, scale=1.0), rand(gen, b, 2, scale=1.0), rand(gen, b, 2, scale=0.5)
    human, human_next = rand(gen, b, n, 2, scale=1.0), rand(gen, b, n, 2, scale=1.0)
    radius = np.full((b, n), 0.3, dtype=np.float32)
    mask = gen.random((b, n)) > 0.3
    step = gen.integers(90, 101, (b, 1))  # some at the time limit
    args = (robot, robot_next, goal, human, human_next, radius, mask, step)
    on_numpy = step_outcome(cfg, *args)
    on_torch = step_outcome(cfg, *map(torch.from_numpy, args))
    assert set(on_numpy) == set(on_torch)
    for key in on_numpy:
        assert same(on_numpy[key], on_torch[key]), key
    events = on_torch["event"]
    assert len(set(events.tolist())) >= 3  # the draw covers several kinds of step


def test_a_crowd_without_humans_has_an_infinite_gap_on_both():
    cfg = dataclasses.replace(EnvConfig.from_dict({}))
    zero = np.zeros((3, 0, 2), dtype=np.float32)
    args = (np.zeros((3, 2), np.float32), np.ones((3, 2), np.float32), np.full((3, 2), 4.0, np.float32), zero, zero,
            np.zeros((3, 0), np.float32), np.zeros((3, 0), bool), np.ones((3, 1), np.int64))
    on_numpy = step_outcome(cfg, *args)
    assert np.isinf(on_numpy["d_min"]).all() and on_numpy["d_min"].shape == (3, 1)
    assert same(on_numpy["d_min"], step_outcome(cfg, *map(torch.from_numpy, args))["d_min"])
