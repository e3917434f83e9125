"""Per-episode statistics of batched rollouts and the metrics of SPEC §4.

:class:`EpisodeTracker` accumulates, for B worlds at once, what each running episode needs for the
metrics and emits one record per finished episode. :func:`summarize` turns records into the paper's
metrics; every ratio is guarded (no success, no episode) and gives NaN rather than a crash.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase

from astg_rl.envs.dynamics import EVENT_COLLISION, EVENT_SUCCESS, EVENT_TIMEOUT
from astg_rl.envs.state import ROBOT

RECORD_FIELDS = ("episode", "event", "steps", "discomfort_steps", "discounted_return", "min_separation",
                 "path_length", "personal_space_steps", "heading_change", "jerk_sum", "jerk_steps")
PERSONAL_SPACE = 0.45  # m of body gap: a step closer than this to any human intrudes on personal space


class EpisodeTracker:
    """Running per-world accumulators; :meth:`update` returns the records of finished episodes.

    ``discount`` is γ̄ = γ^{Δt·v_pref}; the discounted return is Σ_t γ̄^t r_t (CrowdNav's total reward).
    Social metrics: steps whose closest body gap is below ``personal_space``; the summed absolute
    change of heading between moving steps, across any stops in between (rad); and the robot's jerk
    ‖(a_t − a_{t−1})/Δt‖ with a_t = (v_t − v_{t−1})/Δt, v_0 = 0, summed over the steps that have it.
    """

    def __init__(self, num_worlds: int, discount: float, time_step: float, personal_space: float = PERSONAL_SPACE):
        self.discount, self.time_step, self.personal_space = discount, time_step, personal_space
        self.ret = torch.zeros(num_worlds, dtype=torch.float64)
        self.disc = torch.zeros(num_worlds, dtype=torch.int64)
        self.min_sep = torch.full((num_worlds,), math.inf, dtype=torch.float64)
        self.path = torch.zeros(num_worlds, dtype=torch.float64)
        self.personal = torch.zeros(num_worlds, dtype=torch.int64)
        self.heading = torch.zeros(num_worlds, dtype=torch.float64)
        self.jerk = torch.zeros(num_worlds, dtype=torch.float64)
        self.jerk_steps = torch.zeros(num_worlds, dtype=torch.int64)
        self.prev_acc = torch.zeros(num_worlds, 2, dtype=torch.float64)
        self.last_dir = torch.zeros(num_worlds, 2, dtype=torch.float64)  # last moving velocity (0: none yet)

    def update(self, td: TensorDictBase) -> dict[str, torch.Tensor]:
        """Consumes a stepped tensordict [B] (with "next"); returns records {field: [F]} of the F
        episodes that ended on this step."""
        nxt = td.get("next")
        step = td.get("step_count").squeeze(-1)
        reward = nxt.get("reward").squeeze(-1).double()
        self.ret += reward * self.discount ** step.double()
        self.disc += nxt.get(("info", "discomfort")).squeeze(-1).long()
        self.min_sep = torch.minimum(self.min_sep, nxt.get(("info", "d_min")).squeeze(-1).double())
        moved = nxt.get(("robot", "state"))[:, ROBOT.pos] - td.get(("robot", "state"))[:, ROBOT.pos]
        self.path += moved.double().norm(dim=-1)
        self.personal += (nxt.get(("info", "d_min")).squeeze(-1) < self.personal_space).long()
        v_prev, v_new = td.get(("robot", "state"))[:, ROBOT.vel].double(), nxt.get(("robot", "state"))[:, ROBOT.vel].double()
        moving = v_new.norm(dim=-1) > 1e-6
        turning = moving & (self.last_dir.norm(dim=-1) > 0)  # a turn made through a stop still counts
        d = self.last_dir
        angle = torch.atan2(d[:, 0] * v_new[:, 1] - d[:, 1] * v_new[:, 0], (d * v_new).sum(-1))
        self.heading += torch.where(turning, angle.abs(), torch.zeros_like(angle))
        self.last_dir = torch.where(moving.unsqueeze(-1), v_new, self.last_dir)
        acc = (v_new - v_prev) / self.time_step
        has_jerk = step >= 1  # a_{t-1} exists from the second step on
        self.jerk += torch.where(has_jerk, ((acc - self.prev_acc) / self.time_step).norm(dim=-1), torch.zeros_like(angle))
        self.jerk_steps += has_jerk.long()
        self.prev_acc = acc
        done = nxt.get("done").squeeze(-1)
        records = {
            "episode": nxt.get(("info", "episode"))[done],
            "event": nxt.get(("info", "event"))[done],
            "steps": nxt.get("step_count").squeeze(-1)[done],
            "discomfort_steps": self.disc[done].clone(),
            "discounted_return": self.ret[done].clone(),
            "min_separation": self.min_sep[done].clone(),
            "path_length": self.path[done].clone(),
            "personal_space_steps": self.personal[done].clone(),
            "heading_change": self.heading[done].clone(),
            "jerk_sum": self.jerk[done].clone(),
            "jerk_steps": self.jerk_steps[done].clone(),
        }
        self.ret[done], self.disc[done], self.path[done], self.personal[done] = 0.0, 0, 0.0, 0
        self.heading[done], self.jerk[done], self.jerk_steps[done] = 0.0, 0.0, 0
        self.min_sep[done] = math.inf
        self.prev_acc[done] = 0.0
        self.last_dir[done] = 0.0
        return records


def _ratio(num: float, den: float) -> float:
    return num / den if den > 0 else math.nan


def summarize(records: dict[str, torch.Tensor], time_step: float, time_limit: float) -> dict[str, float]:
    """SPEC §4 metrics over episode records {field: [E]}.

    success / collision / timeout rates; ``discomfort`` (Disc.): discomfort steps over all steps;
    ``t_succ``: mean navigation time of successes; ``t_weighted`` (paper eq. 18):
    (Σ_succ (t_i + 0.5·Δt·n_disc,i) + N_coll·t_limit) / (N_succ + N_coll); ``discounted_return``,
    ``min_separation`` (mean over episodes of each episode's closest body gap; episodes without
    humans excluded) and ``path_length`` are means over all episodes.
    """
    event = records["event"]
    n = event.numel()
    succ, coll = event == EVENT_SUCCESS, event == EVENT_COLLISION
    n_succ, n_coll = int(succ.sum()), int(coll.sum())
    t = records["steps"].double() * time_step
    disc = records["discomfort_steps"].double()
    t_succ = float(t[succ].sum())
    weighted = t_succ + 0.5 * time_step * float(disc[succ].sum()) + n_coll * time_limit
    sep = records["min_separation"]
    sep = sep[torch.isfinite(sep)]
    return {
        "episodes": n,
        "success": _ratio(n_succ, n),
        "collision": _ratio(n_coll, n),
        "timeout": _ratio(int((event == EVENT_TIMEOUT).sum()), n),
        "discomfort": _ratio(float(disc.sum()), float(records["steps"].sum())),
        "t_succ": _ratio(t_succ, n_succ),
        "t_weighted": _ratio(weighted, n_succ + n_coll),
        "discounted_return": _ratio(float(records["discounted_return"].sum()), n),
        "min_separation": _ratio(float(sep.sum()), sep.numel()),
        "path_length": _ratio(float(records["path_length"].sum()), n),
        "personal_space": _ratio(float(records["personal_space_steps"].sum()), float(records["steps"].sum())),
        "path_irregularity": _ratio(float(records["heading_change"].sum()), float(records["path_length"].sum())),
        "jerk": _ratio(float(records["jerk_sum"].sum()), float(records["jerk_steps"].sum())),
    }


def outcome_rates(events: torch.Tensor) -> dict[str, float]:
    """Success, collision and timeout rates of finished episodes' events [E] (NaN when E = 0)."""
    names = {"success": EVENT_SUCCESS, "collision": EVENT_COLLISION, "timeout": EVENT_TIMEOUT}
    return {name: float((events == code).float().mean()) if events.numel() else math.nan
            for name, code in names.items()}
