"""SG-D3QN's simulated experience: more Bellman backups per sampled batch for a Q-network.

For every sampled transition (s, a, r, s'), the ``k`` actions with the highest online Q(s, ·) are
each applied to the robot of s for one step while the humans move to where they really went (the
stored s'), and the reward and termination of that step come from the training reward: the
env's one-step :func:`~astg_rl.envs.dynamics.lookahead` (the simulator's own step rules) with the
humans' next states given. SG-D3QN trains on these
transitions with a second optimizer step per batch (``utils/trainer.py``, ``generate_simulated_batch``
and ``tree_searchrl.py``, ``generate_simulated_trajectory``), so that the top-k Q values its planner
relies on are corrected, not only the taken action's.

One difference from the reference: its simulated transitions never terminate (it tests the reward
estimator's ``info is ReachGoal()``, a fresh object, so always False); here a simulated collision or
arrival terminates, as in the env; and a simulated step that is the episode's last pays the timeout's
reward (the simulator's order of events), where the reference's reward estimate knows no time limit.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase

from astg_rl.envs.config import EnvConfig
from astg_rl.envs.dynamics import lookahead

HUMAN_KEYS = ("state", "history", "mask", "static")  # the ("humans", ·) entries of an observation


class SimulatedExperience:
    """Builds the simulated transitions of a replay batch.

    Args:
        actions: the env's action table [A, 2] (world-frame velocities, or a unicycle's (v, rotation)).
        cfg: the training env's config (its reward is the training reward).
        top_k: simulated actions per sampled state (SG-D3QN: 5).
    """

    def __init__(self, actions: torch.Tensor, cfg: EnvConfig, top_k: int):
        if top_k < 1:
            raise ValueError(f"simulated experience: top_k must be >= 1, got {top_k}")
        self.actions = actions
        self.cfg = cfg
        self.top_k = min(top_k, actions.shape[0])

    @torch.no_grad()
    def __call__(self, batch: TensorDictBase, q_values: torch.Tensor) -> TensorDict:
        """Replay batch [N] and the online Q(s, ·) [N, A] -> simulated transitions [N·k], in the
        replay layout (observation, "action", ("next", ·) observation, "reward", "terminated"), the
        k transitions of a state next to each other, best action first."""
        batch, q_values = batch.to(self.actions.device), q_values.to(self.actions.device).float()  # as the lookahead: on the CPU
        n, k = batch.shape[0], self.top_k
        top = q_values.topk(k, dim=-1).indices  # [N, k]
        nxt = batch.get("next")
        # the robot of s moved by each of its top-k actions, the humans to where they went (the stored s')
        candidates = lookahead(batch, self.actions[top], self.cfg, humans_next=nxt.get(("humans", "state")))
        robot_next = candidates.get(("robot", "state"))  # [N, k, 9]

        def repeat(value: torch.Tensor) -> torch.Tensor:  # [N, ...] -> [N·k, ...], each row k times in a row
            return value.unsqueeze(1).expand(n, k, *value.shape[1:]).reshape(n * k, *value.shape[1:])

        data = {("robot", "state"): repeat(batch.get(("robot", "state"))), "step_count": repeat(batch.get("step_count")),
                "action": top.reshape(n * k).to(batch.get("action").dtype),
                ("next", "robot", "state"): robot_next.reshape(n * k, -1),
                ("next", "step_count"): repeat(nxt.get("step_count")),
                ("next", "reward"): candidates.get("reward").reshape(n * k, 1),
                ("next", "terminated"): candidates.get("terminated").reshape(n * k, 1)}
        for key in HUMAN_KEYS:
            data[("humans", key)] = repeat(batch.get(("humans", key)))
            data[("next", "humans", key)] = repeat(nxt.get(("humans", key)))
        return TensorDict(data, batch_size=[n * k])
