"""Losses of SPEC §2-3 as TorchRL LossModules, each holding its value network and a target copy.

* :class:`DeepVLoss` — Deep V-learning: y = r + γ̄·V_target(s')·(1 − terminated), computed at sampling
  time with the target network; MSE against V(s). A truncated (timed-out) transition keeps its
  bootstrap.
* :class:`DoubleDQNLoss` — SG-DQN: y = r + γ̄·Q_target(s', argmax_a Q(s', a))·(1 − terminated); MSE on
  Q(s, a).

Demonstrations kept in the buffer (``algorithm.keep_demonstrations``) keep their Monte-Carlo return as a
fixed target, as in CrowdNav's replay memory (:func:`with_fixed_targets`).

Between two target copies the target network is constant, so its output at s' is computed once per
copy for the whole buffer and for new transitions as they are stored (:mod:`astg_rl.learning.target_cache`),
not on every sampled batch; a batch without the cached entry computes it on the spot (same value).

The target is a frozen deep copy (``target_network``) rather than TorchRL's functional target
parameters: swapping parameters in and out for every forward cost about 2 ms per update here.
:class:`TargetCopy` copies the online weights onto it every N *episodes*, as the SPEC schedules it
(TorchRL's ``HardUpdate`` counts update steps).
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.objectives import LossModule

from astg_rl.tdutils import module_device


TARGET_OUTPUT = ("next", "target_output")  # the cached target-network output at s' (see TargetLoss.target_outputs)
VALUE_TARGET = "value_target"  # [N, 1] a demonstration's Monte-Carlo return (imitation's target)
DEMONSTRATION = "demonstration"  # [N, 1] bool: a replay row whose target is its fixed VALUE_TARGET


def with_fixed_targets(batch: TensorDictBase, target: torch.Tensor) -> torch.Tensor:
    """``target`` [N, 1], but the rows marked DEMONSTRATION take their fixed VALUE_TARGET (a buffer
    without demonstrations has no such entry and is returned as it is)."""
    fixed = batch.get(DEMONSTRATION, None)
    return target if fixed is None else torch.where(fixed, batch.get(VALUE_TARGET).to(target.dtype), target)


class TargetLoss(LossModule):
    """A value network and its frozen target copy; subclasses write ``forward(batch)`` -> "loss_value"."""

    def __init__(self, value_network: TensorDictModuleBase, discount: float):
        super().__init__()
        self.value_network = value_network
        self.target_network = copy.deepcopy(value_network).requires_grad_(False)
        self.discount = discount

    @classmethod
    def from_config(cls, value_network: TensorDictModuleBase, discount: float, cfg: Any) -> "TargetLoss":
        """Built by the algorithm registry with the algorithm's config (override to read its keys)."""
        return cls(value_network, discount)

    @torch.no_grad()
    def copy_target(self) -> None:
        """target ← online."""
        self.target_network.load_state_dict(self.value_network.state_dict())

    def online_parameters(self):
        return self.value_network.parameters()

    @property
    def device(self) -> torch.device:
        """Where the networks are (the trainer moves each sampled batch there)."""
        return module_device(self.value_network)

    @torch.no_grad()
    def target_outputs(self, next_states: TensorDictBase) -> torch.Tensor:
        """What the TD target needs of the target network at s' (cached per target copy by
        :class:`~astg_rl.learning.target_cache.TargetCache`): V_target(s') [N, 1] here."""
        return self.target_network(next_states.clone(False)).get("state_value")

    def cached_target(self, batch: TensorDictBase) -> torch.Tensor:
        """The cached :meth:`target_outputs` of a sampled batch, or computed now when absent."""
        cached = batch.get(TARGET_OUTPUT, None)
        return cached if cached is not None else self.target_outputs(batch.get("next"))


class DeepVLoss(TargetLoss):
    """MSE between V(s) and the TD(0) target."""

    @torch.no_grad()
    def td_target(self, batch: TensorDictBase) -> torch.Tensor:
        """r + γ̄·V_target(s')·(1 − terminated): [N, 1]."""
        next_value = self.cached_target(batch)
        not_terminal = (~batch.get(("next", "terminated"))).to(next_value.dtype)
        return with_fixed_targets(batch, batch.get(("next", "reward")) + self.discount * next_value * not_terminal)

    def forward(self, batch: TensorDictBase) -> TensorDict:
        target = self.td_target(batch)
        value = self.value_network(batch.clone(False)).get("state_value")
        return TensorDict({"loss_value": torch.nn.functional.mse_loss(value, target)}, batch_size=[])


class DoubleDQNLoss(TargetLoss):
    """SG-DQN's double-DQN one-step target on the dueling Q-head; MSE on Q(s, a)."""

    @torch.no_grad()
    def target_outputs(self, next_states: TensorDictBase) -> torch.Tensor:
        """Q_target(s', ·) [N, A]: the double-DQN target picks from it with the online argmax."""
        return self.target_network(next_states.clone(False)).get("action_value")

    @torch.no_grad()
    def td_target(self, batch: TensorDictBase) -> torch.Tensor:
        nxt = batch.get("next")
        best = self.value_network(nxt.clone(False)).get("action_value").argmax(-1, keepdim=True)
        q_next = self.cached_target(batch).gather(-1, best)
        not_terminal = (~batch.get(("next", "terminated"))).to(q_next.dtype)
        return with_fixed_targets(batch, batch.get(("next", "reward")) + self.discount * q_next * not_terminal)

    def forward(self, batch: TensorDictBase) -> TensorDict:
        target = self.td_target(batch)
        q = self.value_network(batch.clone(False)).get("action_value")
        q_taken = q.gather(-1, batch.get("action").long().unsqueeze(-1))
        return TensorDict({"loss_value": torch.nn.functional.mse_loss(q_taken, target)}, batch_size=[])


class TargetCopy:
    """Copies a loss's online weights onto its target every ``every`` collected episodes."""

    def __init__(self, loss: TargetLoss, every: int):
        if every < 1:
            raise ValueError(f"target update: every must be >= 1 episode, got {every}")
        self.loss = loss
        self.every = every
        self.copies = 0

    def step(self, episodes: int) -> bool:
        """Called with the total episodes collected so far; copies when a multiple of ``every`` was
        crossed since the last copy. Returns whether it copied."""
        due = episodes // self.every
        if due <= self.copies:
            return False
        self.copies = due
        self.loss.copy_target()
        return True

    def state_dict(self) -> dict:
        return {"copies": self.copies}

    def load_state_dict(self, state: dict) -> None:
        self.copies = int(state["copies"])
