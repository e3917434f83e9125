"""The learner: everything that turns replayed transitions into new weights.

One object owns the loss (the value network and its frozen target copy), the optimizer, the learning
rate schedule (a ``torch.optim.lr_scheduler`` over RL episodes, SPEC §2's ``lr`` → ``lr_end``),
the target copy every N episodes, the target cache (the target's output at s', refreshed on every
copy) and SG-D3QN's simulated experience, so the trainer only collects, extends, updates, logs and
validates:

    learner = Learner(cfg, loss, train_env)
    buffer.extend(learner.annotate(rows))           # rows [M] get the cached target output
    losses = learner.learn(buffer, n_episodes, counters)   # the updates n collected episodes earn

The target is copied by :class:`~astg_rl.learning.losses.TargetCopy` rather than TorchRL's
``HardUpdate``: the SPEC schedules copies in collected *episodes* while ``HardUpdate`` counts
optimizer steps, and its functional target parameters cost about 2 ms per update here.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field

import torch
from tensordict import TensorDictBase

from astg_rl.checkpoint import NonFiniteError
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.learning.losses import TargetCopy, TargetLoss
from astg_rl.learning.simulated import SimulatedExperience
from astg_rl.learning.target_cache import TargetCache


def make_optimizer(alg, loss: TargetLoss) -> torch.optim.Optimizer:
    """RL's optimizer over the loss's online parameters: fused Adam (SPEC §2), or SGD with momentum
    (``algorithm.rl_optimizer=sgd``, CrowdNav's trainer)."""
    if alg.rl_optimizer == "sgd":
        return torch.optim.SGD(loss.online_parameters(), lr=alg.lr, momentum=alg.rl_momentum)
    return torch.optim.Adam(loss.online_parameters(), lr=alg.lr, fused=True)


class EpisodeLR(torch.optim.lr_scheduler.LRScheduler):
    """The learning rate of the updates after RL episode e is ``rate(e)`` exactly (``LambdaLR``
    would multiply the base rate by ``rate(e) / lr``, off by a rounding step for some e)."""

    def __init__(self, optimizer: torch.optim.Optimizer, rate):
        self.rate = rate
        super().__init__(optimizer)

    def get_lr(self) -> list[float]:
        return [self.rate(self.last_epoch) for _ in self.optimizer.param_groups]


@dataclass
class EpisodeLosses:
    """The losses of the updates of one :meth:`Learner.learn` call (empty lists when none ran)."""

    rl: list[float] = field(default_factory=list)
    simulated: list[float] = field(default_factory=list)

    @staticmethod
    def mean(values: list[float]) -> float:
        return sum(values) / max(len(values), 1)


class Learner:
    """Loss, optimizer, learning-rate schedule, target copy and target cache of one run.

    Args:
        alg: the algorithm's config (``updates_per_episode``, ``lr``, ``lr_end``, ``target_period``,
            ``sim_experience``, ``rl_optimizer`` ...).
        loss: a :class:`~astg_rl.learning.losses.TargetLoss` (value network + frozen target).
        train_env: the training env, whose actions and training reward simulated experience uses.
        autocast: the context the forward passes run in (bfloat16 autocast, or a disabled one).
    """

    def __init__(self, alg, loss: TargetLoss, train_env: CrowdNavEnv, autocast=None):
        self.alg, self.loss = alg, loss
        self.optimizer = make_optimizer(alg, loss)
        # the lr of the updates after RL episode e is lr(e) (constant unless lr_end is set)
        self.schedule = EpisodeLR(self.optimizer, alg.learning_rate)
        self.target_copy = TargetCopy(loss, alg.target_period)
        self.cache = TargetCache(loss)
        k = alg.sim_experience
        self.simulated = SimulatedExperience(train_env.actions, train_env.cfg, k) if k else None
        self.autocast = autocast if autocast is not None else torch.autocast("cpu", enabled=False)

    # -- data
    def annotate(self, rows: TensorDictBase) -> TensorDictBase:
        """``rows`` [M] with the current target's output at their s' (what the TD target reads)."""
        return self.cache.annotate(rows)

    def refresh(self, buffer) -> None:
        """Recomputes the cached target output of every stored transition (after a copy or a resume)."""
        self.cache.refresh(buffer)

    def copy_target(self) -> None:
        """target ← online now (after imitation)."""
        self.loss.copy_target()

    # -- updates
    def learn(self, buffer, n_episodes: int, counters: dict) -> EpisodeLosses:
        """The updates that ``n_episodes`` newly collected episodes earn: ``updates_per_episode``
        optimizer steps per episode (SG-DQN: two per sampled batch), then the episode is counted, the
        schedule advances and the target is copied (and the cache refreshed) when due. ``counters``'
        "updates" and "episodes" are advanced; NonFiniteError (before the step) if a loss is NaN."""
        out = EpisodeLosses()
        for _ in range(n_episodes):
            for _ in range(self.alg.updates_per_episode):
                batch = buffer.sample().to(self.loss.device)
                out.rl.append(self._step(lambda: batch, "RL loss", counters))
                if self.simulated is not None:  # SG-D3QN: a second step on the batch's top-k actions
                    with torch.no_grad():  # full precision: the top k are taken from it
                        q = self.loss.value_network(batch.clone(False)).get("action_value")
                    out.simulated.append(self._step(lambda: self.simulated(batch, q).to(self.loss.device),
                                                    "simulated-experience loss", counters))
                counters["updates"] += 1
            counters["episodes"] += 1
            self.schedule.step()
            if self.target_copy.step(counters["episodes"]):
                self.refresh(buffer)
        return out

    def _step(self, make_batch, what: str, counters: dict) -> float:
        """One optimizer step on the loss of ``make_batch()`` (built and scored under the autocast)."""
        with self.autocast:
            value = self.loss(make_batch()).get("loss_value")
        loss = value.item()
        if not math.isfinite(loss):
            raise NonFiniteError(f"training diverged: the {what} is {loss} at update {counters['updates'] + 1} "
                                 f"(RL episode {counters['episodes']}); last.pt holds the last checkpoint before "
                                 f"it (lower algorithm.lr?)")
        self.optimizer.zero_grad()
        value.backward()
        self.optimizer.step()
        return loss

    # -- state (the keys of last.pt that runs before the learner existed wrote too)
    def state_dict(self) -> dict:
        return {key: component.state_dict() for key, component in self.components().items()}

    def components(self) -> dict:
        """Each checkpoint key and the component that loads it."""
        return {"loss": self.loss, "optim": self.optimizer, "target_copy": self.target_copy}

    def seek(self, episodes: int) -> None:
        """After a resume: the learning-rate schedule continues at RL episode ``episodes``."""
        self.schedule.last_epoch = episodes - 1
        with warnings.catch_warnings():  # no optimizer step yet in this process: the schedule is only set
            warnings.filterwarnings("ignore", message=re.escape("Detected call of `lr_scheduler.step()` before"))
            self.schedule.step()
