"""Imitation (SPEC §2): ORCA-robot demonstrations with Monte-Carlo value targets, and the fit of V to them.

The demonstrator drives a continuous-action copy of the env in B worlds at once; each finished
episode contributes its states with V(s_t) = Σ_{k≥t} γ̄^{k−t} r_k. As in CrowdNav, only episodes
that end in success or collision are kept (a timeout's return says little about its states).
:func:`fit_imitation` then fits the value network to those targets by MSE.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import torch
from tensordict import TensorDict
from torchrl.envs.utils import step_mdp

from astg_rl.checkpoint import NonFiniteError
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv
from astg_rl.envs.dynamics import EVENT_COLLISION, EVENT_SUCCESS, nearest_action
from astg_rl.envs.state import ROBOT
from astg_rl.learning.algorithms import IL_OPTIMIZERS
from astg_rl.learning.losses import DEMONSTRATION, VALUE_TARGET
from astg_rl.policies.baselines import make_baseline
from astg_rl.tdutils import module_device


def discounted_returns(reward: torch.Tensor, done: torch.Tensor, discount: float) -> torch.Tensor:
    """Returns-to-go within episodes: reward, done [B, T] -> [B, T] (an episode ends at done).

    TorchRL's ``reward2go`` computes the same up to float rounding (about 5e-6, tested) in another
    summation order; this loop stays because switching would change every imitation target, so no
    earlier run would reproduce or resume exactly."""
    out = torch.zeros_like(reward)
    running = torch.zeros_like(reward[:, 0])
    for t in range(reward.shape[1] - 1, -1, -1):
        running = reward[:, t] + discount * running * (~done[:, t]).to(reward.dtype)
        out[:, t] = running
    return out


NEXT_KEYS = [("next", *((k,) if isinstance(k, str) else k)) for k in OBSERVATION_KEYS]


@torch.no_grad()
def collect_demonstrations(cfg: EnvConfig, num_episodes: int, discount: float, batch_size: int = 32,
                           safety_space: float = 0.15, first_episode: int = 0, phase: str = "train",
                           transitions: bool = False, on_episodes: Callable[[int], None] | None = None) -> TensorDict:
    """States of the first ``num_episodes`` ORCA-robot episodes that end in success or collision.

    The worlds are episodes ``first_episode, first_episode + 1, ...`` of ``phase``, run ``batch_size``
    at a time, each to its end (finished worlds idle until the batch is done), so the data do not
    depend on ``batch_size``. Returns a flat TensorDict [N] of OBSERVATION_KEYS, "value_target",
    "episode" and "action" (the discrete action nearest to the demonstrator's velocity, for a
    Q-network's imitation), ordered by episode and time; with ``transitions`` also what followed each
    state (("next", ·) observation, "reward", "terminated"), to store them in a replay buffer.
    ``on_episodes(n)`` is called with the number of episodes each batch adds (a progress bar).
    """
    demo_cfg = EnvConfig.from_dict({**dataclasses.asdict(cfg), "action_mode": "continuous"})
    env = CrowdNavEnv(demo_cfg, batch_size=batch_size, phase=phase)
    policy = make_baseline("orca", demo_cfg, safety_space=safety_space)
    followed = [*NEXT_KEYS, ("next", "reward"), ("next", "terminated")] if transitions else [("next", "reward")]
    kept: list[TensorDict] = []
    next_episode = first_episode
    while len(kept) < num_episodes:
        td = env.reset(episodes=list(range(next_episode, next_episode + batch_size)))
        next_episode += batch_size
        steps, finished = [], torch.zeros(batch_size, dtype=torch.bool)
        while not finished.all():
            stepped = env.step(policy(td))
            step = stepped.select(*OBSERVATION_KEYS, ("info", "episode"), ("next", "done"), ("next", "info", "event"),
                                  *followed).clone()
            moved = stepped.get(("next", "robot", "state"))[..., ROBOT.vel]  # the velocity the robot moved with
            step.set("action", nearest_action(td.get(("robot", "state")), moved, env.actions, env.cfg.robot.kinematics))
            steps.append(step)
            finished |= stepped.get(("next", "done")).squeeze(-1)
            td = step_mdp(stepped)
        chunk = torch.stack(steps, dim=1)  # [B, T]
        done = chunk.get(("next", "done")).squeeze(-1)
        length = done.int().argmax(dim=1) + 1  # steps up to each world's first done
        values = discounted_returns(chunk.get(("next", "reward")).squeeze(-1), done, discount)
        before = len(kept)
        for b in range(batch_size):
            end = int(length[b]) - 1
            if int(chunk.get(("next", "info", "event"))[b, end]) not in (EVENT_SUCCESS, EVENT_COLLISION):
                continue
            part = chunk[b, : end + 1].select(*OBSERVATION_KEYS, "action", *(followed if transitions else ())).clone()
            part.set(VALUE_TARGET, values[b, : end + 1].unsqueeze(-1))
            part.set("episode", chunk.get(("info", "episode"))[b, : end + 1])
            kept.append(part)
            if len(kept) == num_episodes:
                break
        if on_episodes is not None:
            on_episodes(len(kept) - before)
    return torch.cat(kept)


def demonstration_rows(data: TensorDict, keys, capacity: int) -> TensorDict:
    """Demonstrations (collected with ``transitions``) as replay rows (``keys``), each with its fixed
    Monte-Carlo target: "value_target" and DEMONSTRATION true. The last ``capacity`` of them, what a
    buffer of that size keeps (CrowdNav keeps them in its replay memory until RL overwrites them)."""
    rows = data[-capacity:].select(*keys, VALUE_TARGET).clone()
    rows.set(DEMONSTRATION, torch.ones(rows.shape[0], 1, dtype=torch.bool))
    return rows


def mark_collected(rows: TensorDict) -> TensorDict:
    """RL transitions in a buffer that also holds demonstrations: no fixed target (their TD target)."""
    rows.set(VALUE_TARGET, torch.zeros(rows.shape[0], 1))
    rows.set(DEMONSTRATION, torch.zeros(rows.shape[0], 1, dtype=torch.bool))
    return rows


def fit_imitation(value_net, data: TensorDict, epochs: int, lr: float, batch_size: int, seed: int,
                  on_epoch: Callable[[int, float], None] | None = None, optimizer: str = "sgd",
                  momentum: float = 0.9, q_network: bool = False) -> None:
    """Fits ``value_net``'s "state_value" to the demonstrations' "value_target" (MSE; SGD with
    ``momentum``, or Adam); a Q-network (``q_network``) fits Q(s, a_demo) ("action_value" at the
    demonstration's "action"), as SG-D3QN's imitation loss does, so its advantage head learns too.

    The batches of each epoch are a permutation drawn from a generator seeded with ``seed``, so the fit
    is reproducible; ``on_epoch(epoch, mean_loss)`` is called after every epoch (1-based). The
    demonstrations go to the network's device once.
    """
    device = module_device(value_net)
    data = data.to(device)
    if optimizer == "adam":
        optim = torch.optim.Adam(value_net.parameters(), lr=lr, fused=True)
    elif optimizer == "sgd":
        optim = torch.optim.SGD(value_net.parameters(), lr=lr, momentum=momentum)
    else:
        raise ValueError(f"optimizer: must be one of {list(IL_OPTIMIZERS)}, got {optimizer!r}")
    gen = torch.Generator().manual_seed(seed)
    n = data.shape[0]
    for epoch in range(epochs):
        order = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, batch_size):
            part = data[order[i:i + batch_size].to(device)]
            out = value_net(part.clone(False))
            predicted = (out.get("action_value").gather(-1, part.get("action").unsqueeze(-1)) if q_network
                         else out.get("state_value"))
            loss = torch.nn.functional.mse_loss(predicted, part.get(VALUE_TARGET))
            mse = loss.item()
            if not math.isfinite(mse):
                raise NonFiniteError(f"training diverged: the imitation loss is {mse} in epoch {epoch + 1} "
                                     f"(lower algorithm.il_lr?)")
            optim.zero_grad()
            loss.backward()
            optim.step()
            total += mse * min(batch_size, n - i)
        if on_epoch is not None:
            on_epoch(epoch + 1, total / n)
