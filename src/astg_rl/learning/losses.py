"""Losses of SPEC §2-3 as TorchRL LossModules, with target networks as functional parameters.

* :class:`DeepVLoss` — Deep V-learning: y = r + γ̄·V_target(s')·(1 − terminated), computed at sampling
  time with the target network; MSE against V(s). A truncated (timed-out) transition keeps its
  bootstrap. With ``target_key`` set it instead regresses V(s) onto a stored target (imitation's
  Monte-Carlo returns).
* :class:`DoubleDQNLoss` — SG-DQN: y = r + γ̄·Q_target(s', argmax_a Q(s', a))·(1 − terminated); MSE on
  Q(s, a).

Both keep ``value_network_params`` and ``target_value_network_params``; :class:`TargetCopy` copies
the first onto the second every N *episodes*, as the SPEC schedules it (TorchRL's ``HardUpdate``
counts update steps, and copies every interval + 1 of them).
"""

from __future__ import annotations

import warnings

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModuleBase
from torchrl.objectives import LossModule


# our targets are copied per episode by TargetCopy, not by a TorchRL updater
warnings.filterwarnings("ignore", message="No target network updater has been associated")


class DeepVLoss(LossModule):
    """MSE between V(s) and the TD(0) target (or a stored target at ``target_key``)."""

    value_network: TensorDictModuleBase
    value_network_params: TensorDictParams
    target_value_network_params: TensorDictParams

    def __init__(self, value_network, discount: float, target_key=None):
        super().__init__()
        self.convert_to_functional(value_network, "value_network", create_target_params=True)
        self.discount = discount
        self.target_key = target_key

    @torch.no_grad()
    def td_target(self, batch: TensorDictBase) -> torch.Tensor:
        """r + γ̄·V_target(s')·(1 − terminated): [N, 1]."""
        nxt = batch.get("next").clone(False)
        with self.target_value_network_params.to_module(self.value_network, preserve_module_state=False):
            next_value = self.value_network(nxt).get("state_value")
        not_terminal = (~batch.get(("next", "terminated"))).to(next_value.dtype)
        return batch.get(("next", "reward")) + self.discount * next_value * not_terminal

    def forward(self, batch: TensorDictBase) -> TensorDict:
        target = batch.get(self.target_key) if self.target_key is not None else self.td_target(batch)
        with self.value_network_params.to_module(self.value_network, preserve_module_state=False):
            value = self.value_network(batch.clone(False)).get("state_value")
        return TensorDict({"loss_value": torch.nn.functional.mse_loss(value, target)}, batch_size=[])


class DoubleDQNLoss(LossModule):
    """SG-DQN's double-DQN one-step target on the dueling Q-head; MSE on Q(s, a)."""

    value_network: TensorDictModuleBase
    value_network_params: TensorDictParams
    target_value_network_params: TensorDictParams

    def __init__(self, value_network, discount: float):
        super().__init__()
        self.convert_to_functional(value_network, "value_network", create_target_params=True)
        self.discount = discount

    @torch.no_grad()
    def td_target(self, batch: TensorDictBase) -> torch.Tensor:
        nxt = batch.get("next")
        with self.value_network_params.data.to_module(self.value_network, preserve_module_state=False):
            best = self.value_network(nxt.clone(False)).get("action_value").argmax(-1, keepdim=True)
        with self.target_value_network_params.to_module(self.value_network, preserve_module_state=False):
            q_next = self.value_network(nxt.clone(False)).get("action_value").gather(-1, best)
        not_terminal = (~batch.get(("next", "terminated"))).to(q_next.dtype)
        return batch.get(("next", "reward")) + self.discount * q_next * not_terminal

    def forward(self, batch: TensorDictBase) -> TensorDict:
        target = self.td_target(batch)
        with self.value_network_params.to_module(self.value_network, preserve_module_state=False):
            q = self.value_network(batch.clone(False)).get("action_value")
        q_taken = q.gather(-1, batch.get("action").long().unsqueeze(-1))
        return TensorDict({"loss_value": torch.nn.functional.mse_loss(q_taken, target)}, batch_size=[])


class TargetCopy:
    """Copies a loss's online parameters onto its target every ``every`` collected episodes."""

    def __init__(self, loss: LossModule, every: int):
        if every < 1:
            raise ValueError(f"target update: every must be >= 1 episode, got {every}")
        self.loss = loss
        self.every = every
        self.copies = 0

    @torch.no_grad()
    def step(self, episodes: int) -> bool:
        """Called with the total episodes collected so far; copies when a multiple of ``every`` was
        crossed since the last copy. Returns whether it copied."""
        due = episodes // self.every
        if due <= self.copies:
            return False
        self.copies = due
        self.loss.target_value_network_params.data.update_(self.loss.value_network_params.data)
        return True

    def state_dict(self) -> dict:
        return {"copies": self.copies}

    def load_state_dict(self, state: dict) -> None:
        self.copies = int(state["copies"])
