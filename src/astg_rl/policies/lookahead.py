"""The one-step-lookahead actor of Deep V-learning (SPEC §2) and SG-DQN's online planner.

For every world of a batch [B], all A actions are propagated in one call to the env's
:func:`~astg_rl.envs.dynamics.lookahead` ([B, A, ...]), scored by the value network in one batched
call, and the greedy action taken; in training, ε-greedy exploration with the ε the trainer sets
(its schedule is the algorithm's). Evaluation is deterministic: exploration happens only under TorchRL's
``ExplorationType.RANDOM`` (the collectors' default) or with no exploration type set, and is off
under ``set_exploration_type(ExplorationType.DETERMINISTIC)`` (or with ``epsilon = 0``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, exploration_type

from astg_rl.envs.config import EnvConfig, RewardConfig
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv, SimulatedHumans
from astg_rl.envs.dynamics import lookahead
from astg_rl.policies.planner import PLANNERS, PlannerConfig  # noqa: F401  (PLANNERS re-exported)
from astg_rl.tdutils import module_device

SCORES = ("lookahead", "scores")  # [B, A]  r̂ + γ̄·V(s') per action (−inf outside SG-DQN's top k)
CHUNK_STATES = 324  # candidate states per value-net call: 4 worlds of 81 (fastest here at 5 and 15 humans)


def to_device(td: TensorDictBase, device: torch.device) -> TensorDictBase:
    """``td`` on ``device`` in one transfer; a shallow copy when it is there already (so that the
    value network's outputs never land in the caller's tensordict)."""
    moved = td.to(device)
    return moved.clone(False) if moved is td else moved


class LookaheadActor(TensorDictModuleBase):
    """Scores every action as r̂ + γ̄·V(s') and writes the greedy (or ε-greedy) ``"action"`` [B].

    Args:
        value_net: module writing "state_value" [..., 1] (and "action_value" [..., A] for SG-DQN).
        actions: the env's action table [A, 2].
        cfg: the env config whose step rules and reward the candidates are scored with (the simulator's
            own step code; its ``reward`` the one the lookahead estimates).
        discount: γ̄ = γ^{Δt·v_pref}.
        planner: "value" (SARL/RGL/ASTG) or "q_topk" (SG-DQN: keep the top ``top_k`` actions by Q and
            score them by (r̂ + γ̄·V(ŝ') + Q) / 2, with V(ŝ') = max_a Q(ŝ', a) as in SG-D3QN's planner
            and its double-DQN target).
        chunk_states: candidate states scored per value-net call on the CPU (a few worlds at a time), so
            the intermediate tensors stay cache-sized; the scores do not depend on it beyond float
            rounding. On an accelerator all candidates of a step go in one call.
        seed: seed of the exploration generator (its state is part of a checkpoint). A copy running in
            another process (a collector worker) reseeds it from that process's torch seed, so workers
            do not explore in lockstep.
        next_humans: where the candidates put the humans: None, constant velocity (SPEC §2); or a
            callable td [B] -> the humans' next states [B, N, 5], e.g. :class:`SimulatedHumans`, the
            simulator's own step (``algorithm.query_env``, CrowdNav's query_env).
    """

    in_keys = list(OBSERVATION_KEYS)
    out_keys = ["action", SCORES]

    def __init__(self, value_net: TensorDictModuleBase, actions: torch.Tensor, cfg: EnvConfig, discount: float,
                 planner: str = "value", top_k: int = 10, epsilon: float = 0.0, seed: int = 0,
                 chunk_states: int = CHUNK_STATES,
                 next_humans: Callable[[TensorDictBase], torch.Tensor] | None = None):
        super().__init__()
        if planner not in PLANNERS:
            raise ValueError(f"planner: must be one of {list(PLANNERS)}, got {planner!r}")
        self.value_net = value_net
        self.register_buffer("actions", actions.clone())
        self.cfg = cfg
        self.discount = discount
        self.planner = planner
        self.top_k = min(top_k, actions.shape[0])
        self.chunk_states = chunk_states
        self.next_humans = next_humans
        if next_humans is not None:  # the humans' step reads more of the state than the observation
            self.in_keys = list(getattr(next_humans, "in_keys", self.in_keys))
        # a buffer, so that collectors' weight updates carry the schedule to worker copies
        self.register_buffer("_epsilon", torch.tensor(float(epsilon)))
        self.generator = torch.Generator().manual_seed(seed)
        self._pid = os.getpid()

    @classmethod
    def for_env(cls, value_net: TensorDictModuleBase, env: CrowdNavEnv, gamma: float, planner: str = "value",
                top_k: int = 10, epsilon: float = 0.0, seed: int = 0, chunk_states: int = CHUNK_STATES,
                reward: RewardConfig | None = None, query_env: bool = False) -> "LookaheadActor":
        """The actor for ``env``'s action table and step rules, with γ̄ = γ^{Δt·v_pref} from its config;
        ``reward`` is the reward its lookahead estimates (None: ``env``'s own), e.g. the training reward
        of a policy evaluated in an env that pays another; ``query_env``: the candidates see the humans'
        next states from ``env``'s own human policy (:class:`SimulatedHumans`) instead of constant velocity."""
        cfg = env.cfg if reward is None else dataclasses.replace(env.cfg, reward=reward)
        return cls(value_net, env.actions, cfg, env.cfg.step_discount(gamma), planner=planner, top_k=top_k,
                   epsilon=epsilon, seed=seed, chunk_states=chunk_states,
                   next_humans=SimulatedHumans(env.cfg) if query_env else None)

    @classmethod
    def for_planner(cls, value_net: TensorDictModuleBase, env: CrowdNavEnv, planner: "PlannerConfig",
                    query_env: bool | None = None, **kwargs) -> "LookaheadActor":
        """:meth:`for_env` with everything a :class:`PlannerConfig` says (the one place it is read, for
        the trainer's actor and a checkpoint's); ``query_env`` None: the planner's."""
        return cls.for_env(value_net, env, planner.gamma, planner=planner.planner, top_k=planner.top_k,
                           reward=planner.reward, query_env=planner.query_env if query_env is None else query_env,
                           **kwargs)

    @property
    def epsilon(self) -> float:
        return float(self._epsilon)

    @epsilon.setter
    def epsilon(self, value: float) -> None:
        self._epsilon.fill_(float(value))

    def value_device(self) -> torch.device:
        """Where the value network's parameters are: the candidates are scored there."""
        return module_device(self.value_net)

    @torch.no_grad()
    def scores(self, td: TensorDictBase) -> torch.Tensor:
        """r̂ + γ̄·V(s') for every action [B, A] (SG-DQN: −inf outside the top k by Q).

        The candidates are propagated where ``td`` is (the simulator's CPU), moved to the value
        network's device in one transfer per step, and their scores come back in one.
        """
        device = self.value_device()
        humans_next = None if self.next_humans is None else self.next_humans(td)
        if self.planner == "value":
            candidates = lookahead(td, self.actions, self.cfg, humans_next)
            reward = candidates.get("reward").squeeze(-1)
            value = self.chunked_values(to_device(candidates, device), "state_value").squeeze(-1)
            return reward + self.discount * value.to(reward.device)
        q = self.value_net(to_device(td.select(*OBSERVATION_KEYS), device)).get("action_value")
        q = q.to(self.actions.device)  # [B, A]
        top = q.topk(self.top_k, dim=-1).indices  # [B, k]
        candidates = lookahead(td, self.actions[top], self.cfg, humans_next)  # [B, k]
        value = self.chunked_values(to_device(candidates, device), "action_value").max(dim=-1).values
        refined = (candidates.get("reward").squeeze(-1) + self.discount * value.to(q.device) + q.gather(-1, top)) / 2
        return torch.full_like(q, float("-inf")).scatter(-1, top, refined)

    def chunked_values(self, candidates: TensorDictBase, key: str) -> torch.Tensor:
        """The value net's ``key`` on candidates [B, K], a few worlds at a time (about
        ``chunk_states`` candidate states per call), so that the intermediate tensors stay cache-sized."""
        worlds = max(1, self.chunk_states // max(candidates.shape[-1], 1))
        on_accelerator = candidates.device is not None and candidates.device.type != "cpu"
        if candidates.shape[0] <= worlds or on_accelerator:  # an accelerator takes them all in one call
            return self.value_net(candidates.clone(False)).get(key)
        return torch.cat([self.value_net(candidates[i:i + worlds].clone(False)).get(key)
                          for i in range(0, candidates.shape[0], worlds)])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        if os.getpid() != self._pid:  # a worker's copy: its own exploration stream
            self.generator.manual_seed(torch.initial_seed())
            self._pid = os.getpid()
        scores = self.scores(td)
        action = scores.argmax(dim=-1)
        if self.epsilon > 0 and exploration_type() in (None, ExplorationType.RANDOM):
            explore = torch.rand(action.shape, generator=self.generator) < self.epsilon
            random = torch.randint(0, scores.shape[-1], action.shape, generator=self.generator)
            action = torch.where(explore, random, action)
        td.set("action", action)
        td.set(SCORES, scores)
        return td
