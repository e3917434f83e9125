"""SPEC §4 metrics on hand-made episodes and on tracked rollouts."""

import math

import pytest
import torch

from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import EVENT_COLLISION, EVENT_SUCCESS, EVENT_TIMEOUT
from astg_rl.eval import metrics_table, run_episodes, summarize
from astg_rl.policies import make_baseline


def _records(**fields):
    return {k: torch.tensor(v) for k, v in fields.items()}


def test_hand_made_success_collision_timeout():
    records = _records(
        episode=[0, 1, 2], event=[EVENT_SUCCESS, EVENT_COLLISION, EVENT_TIMEOUT], steps=[40, 10, 100],
        discomfort_steps=[3, 2, 0], discounted_return=[0.5, -0.3, 0.0], min_separation=[0.1, -0.05, 0.4],
        path_length=[8.0, 2.0, 5.0], personal_space_steps=[10, 4, 0], heading_change=[1.0, 0.5, 0.0],
        jerk_sum=[39.0, 9.0, 0.0], jerk_steps=[39, 9, 99],
    )
    m = summarize(records, time_step=0.25, time_limit=25.0)
    assert m["success"] == pytest.approx(1 / 3) and m["collision"] == pytest.approx(1 / 3)
    assert m["timeout"] == pytest.approx(1 / 3)
    assert m["discomfort"] == pytest.approx(5 / 150)
    assert m["t_succ"] == pytest.approx(10.0)
    # eq. 18: (10 s + 0.5 * 0.25 * 3 + 1 collision * 25 s) / (1 + 1)
    assert m["t_weighted"] == pytest.approx((10.0 + 0.375 + 25.0) / 2)
    assert m["discounted_return"] == pytest.approx(0.2 / 3)
    assert m["min_separation"] == pytest.approx(0.45 / 3)
    assert m["path_length"] == pytest.approx(5.0)
    assert m["personal_space"] == pytest.approx(14 / 150)
    assert m["path_irregularity"] == pytest.approx(1.5 / 15.0)
    assert m["jerk"] == pytest.approx(48.0 / 147)


def test_no_success_gives_nan_not_a_crash():
    records = _records(episode=[0], event=[EVENT_TIMEOUT], steps=[100], discomfort_steps=[0],
                       discounted_return=[0.0], min_separation=[math.inf], path_length=[0.0],
                       personal_space_steps=[0], heading_change=[0.0], jerk_sum=[0.0], jerk_steps=[0])
    m = summarize(records, 0.25, 25.0)
    assert math.isnan(m["t_succ"]) and math.isnan(m["t_weighted"]) and math.isnan(m["min_separation"])
    assert math.isnan(m["path_irregularity"]) and math.isnan(m["jerk"])  # a robot that never moved
    assert "–" in metrics_table({"x": m})


def test_tracked_records_of_a_known_episode():
    env = CrowdNavEnv(batch_size=2, scenario="circle_crossing", n_dynamic=0, action_mode="continuous")
    records = run_episodes(env, make_baseline("straight", env.cfg), 3)
    assert records["episode"].tolist() == [0, 1, 2]
    assert records["steps"].tolist() == [31, 31, 31]
    assert records["path_length"][0].item() == pytest.approx(31 * 0.25, abs=1e-4)
    gamma_bar = 0.9 ** 0.25
    assert records["discounted_return"][0].item() == pytest.approx(gamma_bar ** 30, rel=1e-6)
    # straight to goal: no turning; jerk only where it starts (0 -> 1 m/s) and slows on the last step
    assert records["heading_change"][0].item() == pytest.approx(0.0, abs=1e-6)
    assert records["jerk_steps"][0].item() == 30
    start_jerk = 1.0 / 0.25 / 0.25  # a jumps from 4 m/s² to 0 between steps 1 and 2
    assert records["jerk_sum"][0].item() >= start_jerk


def test_the_same_test_worlds_whatever_the_batch():
    def run(batch):
        env = CrowdNavEnv(batch_size=batch, scenario="train_mix", action_mode="continuous")
        return run_episodes(env, make_baseline("orca", env.cfg), 12)

    a, b = run(5), run(12)
    for key in a:  # the same worlds and trajectories, bit for bit; the heading's atan2 is vectorised, and on
        if key == "heading_change":  # some CPUs (AMD EPYC here) a lane's last bit depends on its batch position
            assert torch.allclose(a[key], b[key], rtol=0, atol=1e-12), key
        else:
            assert torch.equal(a[key], b[key]), key


def test_worlds_past_the_last_episode_are_not_asked_for_actions(monkeypatch):
    """Near the end of an evaluation only the worlds still running a wanted episode pay for the
    policy; the records are those of a policy that acts for every world."""
    from astg_rl.eval import rollout

    seen = []

    def recording(td):
        seen.append(td.get(("info", "episode")).clone())
        return orca(td)

    env = CrowdNavEnv(batch_size=6, scenario="train_mix", action_mode="continuous")
    orca = make_baseline("orca", env.cfg)
    lean = run_episodes(env, recording, 8)
    assert all(bool((episodes < 8).all()) for episodes in seen)
    assert min(len(episodes) for episodes in seen) < 6  # the tail ran on fewer worlds

    monkeypatch.setattr(rollout, "act_on", lambda policy, td, needed: policy(td))  # every world, always
    full = run_episodes(CrowdNavEnv(batch_size=6, scenario="train_mix", action_mode="continuous"), orca, 8)
    for key in lean:
        assert torch.equal(lean[key], full[key]), key


def test_a_turn_through_a_stop_counts_as_path_irregularity():
    from tensordict import TensorDict

    from astg_rl.eval.metrics import EpisodeTracker

    tracker = EpisodeTracker(1, 0.97, 0.25)
    velocities = [(0.0, 0.0), (1.0, 0.0), (0.0, 0.0), (0.0, 1.0)]  # +x, stop, +y
    pos = torch.zeros(2)
    for t in range(1, len(velocities)):
        v_old, v_new = torch.tensor(velocities[t - 1]), torch.tensor(velocities[t])
        new_pos = pos + v_new * 0.25
        done = t == len(velocities) - 1
        td = TensorDict({
            ("robot", "state"): torch.cat([pos, v_old, torch.zeros(5)]).unsqueeze(0),
            "step_count": torch.tensor([[t - 1]]),
            "next": {("robot", "state"): torch.cat([new_pos, v_new, torch.zeros(5)]).unsqueeze(0),
                     "reward": torch.zeros(1, 1), "done": torch.tensor([[done]]), "step_count": torch.tensor([[t]]),
                     ("info", "d_min"): torch.ones(1, 1), ("info", "discomfort"): torch.zeros(1, 1, dtype=torch.bool),
                     ("info", "episode"): torch.zeros(1, dtype=torch.long), ("info", "event"): torch.ones(1, dtype=torch.long)},
        }, batch_size=[1])
        records = tracker.update(td)
        pos = new_pos
    assert records["heading_change"].item() == pytest.approx(math.pi / 2)
