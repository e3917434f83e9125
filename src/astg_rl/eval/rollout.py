"""Running a policy on fixed episodes of a batched env and collecting per-episode records."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tqdm import tqdm

from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.eval.metrics import RECORD_FIELDS, EpisodeTracker


@torch.no_grad()
def run_episodes(env: CrowdNavEnv, policy, num_episodes: int, phase: str = "test", first_episode: int = 0,
                 gamma: float = 0.9, progress: bool = False) -> dict[str, torch.Tensor]:
    """Runs episodes ``first_episode .. first_episode + num_episodes - 1`` of ``phase``.

    ``policy`` maps the env's tensordict [B] to one with "action". The B worlds run episodes in
    parallel and reset as they finish; each episode index is a fixed world, so the records (sorted
    by episode) are the same whatever B is. Returns {field: [num_episodes]} (see RECORD_FIELDS).
    ``gamma`` is the discount of SPEC §2; the return is discounted by γ^{Δt·v_pref} per step.
    """
    if num_episodes < 1:
        raise ValueError(f"num_episodes: must be >= 1, got {num_episodes}")
    cfg = env.cfg
    env.set_phase(phase, first_episode)
    tracker = EpisodeTracker(env.num_worlds, gamma ** (cfg.time_step * cfg.robot.v_pref), cfg.time_step)
    last = first_episode + num_episodes
    chunks: list[dict[str, torch.Tensor]] = []
    found = 0
    bar = tqdm(total=num_episodes, disable=not progress, desc=f"{phase} episodes", leave=False)
    td: TensorDictBase = env.reset()
    while found < num_episodes:
        td = policy(td)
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
