"""The reward registry: a reward is a function of what one step did (SPEC §1.4).

``env.reward.kind`` names an entry of :data:`REWARDS` (:mod:`astg_rl.envs.registry`). A reward reads the step's events
(:class:`StepEvents`) and the env's config (an :class:`~astg_rl.envs.config.EnvConfig`: ``cfg.reward``'s
numbers, ``cfg.discomfort_dist``, ``cfg.time_step``), and returns the reward [*L, 1]; the simulator's
step and the lookahead both call it through :func:`~astg_rl.envs.dynamics.step_outcome`, so they never
disagree. ``env.reward.progress`` is added to whichever reward is chosen. A new reward is one
decorated function of torch tensors::

    @register_reward("my_reward")
    def my_reward(cfg, ev: StepEvents) -> torch.Tensor:
        return torch.where(ev.success, cfg.reward.success, 0.0 * ev.d_min)

The simulator steps on NumPy arrays (:mod:`astg_rl.envs.arrays`) and hands such a reward torch views
of them. A reward written with ``ops(ev.d_min)`` for either kind, as the shipped ``crowdnav`` one is,
registers with ``arrays=True`` and is called on the arrays themselves, which for one world is
cheaper than the round trip (``astg-bench-env`` measures it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import torch

from astg_rl.envs.arrays import ops
from astg_rl.envs.registry import REWARDS

__all__ = ["ARRAY_REWARDS", "REWARDS", "StepEvents", "crowdnav_reward", "register_reward", "sgd3qn_reward"]


@dataclass(frozen=True)
class StepEvents:
    """What one step did, over any leading dims ``*L``: ``gap`` [*L, N] the body gap to each human
    over the step (+inf where there is none), ``d_min`` [*L, 1] the smallest; ``success``,
    ``collision``, ``timeout``, ``discomfort`` [*L, 1] bool, exclusive (timeout first, then collision,
    goal, discomfort). Torch tensors, or NumPy arrays for a reward registered with ``arrays=True``."""

    gap: torch.Tensor
    d_min: torch.Tensor
    success: torch.Tensor
    collision: torch.Tensor
    timeout: torch.Tensor
    discomfort: torch.Tensor


Reward = Callable[[Any, StepEvents], torch.Tensor]  # (the env's EnvConfig, the step's events) -> [*L, 1]
ARRAY_REWARDS: set[str] = set()  # the rewards that take NumPy arrays as well as torch tensors


def register_reward(name: str, arrays: bool = False) -> Callable[[Reward], Reward]:
    """Registers a reward under ``name`` (``env.reward.kind: name``); a name is taken once.
    ``arrays``: the reward computes on either kind of array, returning the kind it is given (written
    with :func:`astg_rl.envs.arrays.ops`; the same float32 bits on both)."""

    def add(reward: Reward) -> Reward:
        shipped = REWARDS.pending(name) == f"{reward.__module__}:{reward.__name__}"
        if name in REWARDS and not shipped:  # a shipped reward held by name registers itself on import
            raise ValueError(f"reward {name!r} is already registered")
        REWARDS[name] = reward
        if arrays:
            ARRAY_REWARDS.add(name)
        return reward

    return add


@register_reward("crowdnav", arrays=True)
def crowdnav_reward(cfg, ev: StepEvents):
    """SPEC §1.4 (CrowdNav's): ``success`` at the goal, ``collision`` on a collision, ``timeout`` on a
    timeout, (d_min − discomfort_dist)·discomfort_scale·Δt on a discomfort step, else 0."""
    r, xp = cfg.reward, ops(ev.d_min)
    reward = xp.where(ev.discomfort, (ev.d_min - cfg.discomfort_dist) * r.discomfort_scale * cfg.time_step, 0.0)
    reward = xp.where(ev.success, r.success, reward)  # a number takes the reward's dtype, float32
    reward = xp.where(ev.collision, r.collision, reward)
    return xp.where(ev.timeout, r.timeout, reward)


@register_reward("sgd3qn")
def sgd3qn_reward(cfg, ev: StepEvents) -> torch.Tensor:
    """SG-D3QN's dense reward (its ``crowd_sim.py``): on every step the sum over the humans closer than
    discomfort_dist of (gap − discomfort_dist)·discomfort_scale (no Δt), plus ``success`` or
    ``collision`` on those events (``timeout`` on a timeout). Torch only: its sum over the humans
    is torch's (NumPy adds in another order)."""
    r = cfg.reward
    close = torch.where(ev.gap < cfg.discomfort_dist, ev.gap - cfg.discomfort_dist, torch.zeros_like(ev.gap))
    reward = close.sum(dim=-1, keepdim=True).expand_as(ev.d_min) * r.discomfort_scale
    zero = torch.zeros_like(reward)
    reward = reward + torch.where(ev.success, r.success, zero) + torch.where(ev.collision, r.collision, zero)
    return reward + torch.where(ev.timeout, r.timeout, zero)
