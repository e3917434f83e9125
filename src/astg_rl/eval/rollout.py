"""Running a policy on fixed episodes of a batched env: per-episode records, and their summary."""

from __future__ import annotations

from typing import Callable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from tqdm import tqdm

from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.eval.metrics import RECORD_FIELDS, EpisodeTracker, summarize


@torch.no_grad()
def run_episodes(env: CrowdNavEnv, policy, num_episodes: int, phase: str = "test", first_episode: int = 0,
                 gamma: float = 0.9, progress: bool = False) -> dict[str, torch.Tensor]:
    """Runs episodes ``first_episode .. first_episode + num_episodes - 1`` of ``phase``.

    ``policy`` maps the env's tensordict [B] to one with "action". The B worlds run episodes in
    parallel and reset as they finish; each episode index is a fixed world, so the records (sorted
    by episode) are the same whatever B is. A world already past the last episode is not asked for an
    action (its records are dropped anyway): near the end only the worlds still needed pay for the
    policy. Returns {field: [num_episodes]} (see RECORD_FIELDS).
    ``gamma`` is the discount of SPEC §2; the return is discounted by γ^{Δt·v_pref} per step.
    """
    if num_episodes < 1:
        raise ValueError(f"num_episodes: must be >= 1, got {num_episodes}")
    cfg = env.cfg
    env.set_phase(phase, first_episode)
    tracker = EpisodeTracker(env.num_worlds, cfg.step_discount(gamma), cfg.time_step)
    last = first_episode + num_episodes
    chunks: list[dict[str, torch.Tensor]] = []
    found = 0
    bar = tqdm(total=num_episodes, disable=not progress, desc=f"{phase} episodes", leave=False)
    td: TensorDictBase = env.reset()
    while found < num_episodes:
        td = act_on(policy, td, td.get(("info", "episode")) < last)
        stepped, td = env.step_and_maybe_reset(td)
        records = tracker.update(stepped)
        keep = records["episode"] < last
        if keep.any():
            chunks.append({k: v[keep] for k, v in records.items()})
            found += int(keep.sum())
            bar.update(int(keep.sum()))
    bar.close()
    merged = {k: torch.cat([c[k] for c in chunks]) for k in RECORD_FIELDS}
    order = merged["episode"].argsort()
    return {k: v[order] for k, v in merged.items()}


def act_on(policy, td: TensorDictBase, needed: torch.Tensor) -> TensorDictBase:
    """``td`` with an "action" for every world: the policy's for the ``needed`` worlds [B] (bool), and
    zeros (a valid action, whose outcome is not recorded) for the others. The policies here act on
    each world independently: on a subset, those worlds get the same actions (a lookahead actor's
    scores move by float rounding only, as its chunks of worlds differ)."""
    if bool(needed.all()):
        return policy(td)
    action = policy(td[needed]).get("action")
    full = action.new_zeros((td.shape[0], *action.shape[1:]))
    full[needed] = action
    return td.set("action", full)


def evaluate_policy(cfg: EnvConfig, make_policy: Callable[[CrowdNavEnv], TensorDictModuleBase], num_episodes: int,
                    phase: str = "test", batch: int = 100, gamma: float = 0.9,
                    progress: bool = False) -> dict[str, float]:
    """The SPEC §4 metrics of a deterministic policy on episodes 0..num_episodes−1 of ``phase``.

    ``make_policy(env)`` gives the policy for the batched env built here (``min(batch, num_episodes)``
    worlds); exploration is off. This is what validation, the final test and the suite all run.
    """
    env = CrowdNavEnv(cfg, batch_size=min(batch, num_episodes), phase=phase)
    policy = make_policy(env)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        records = run_episodes(env, policy, num_episodes, phase=phase, gamma=gamma, progress=progress)
    return summarize(records, cfg.time_step, cfg.time_limit)
