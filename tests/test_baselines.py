"""The ORCA robot and straight-to-goal baselines."""

import pytest
import torch

from astg_rl.envs.config import ConfigError
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import EVENT_COLLISION, EVENT_SUCCESS, nearest_action
from astg_rl.policies import make_baseline
from tests.helpers import place_humans


def test_straight_to_goal_in_an_empty_world_takes_the_straight_line_time():
    env = CrowdNavEnv(batch_size=2, scenario="circle_crossing", n_dynamic=0, action_mode="continuous")
    rollout = env.rollout(200, make_baseline("straight", env.cfg))
    # 8 m at 1 m/s; inside the goal radius (0.3 m) after 31 steps of 0.25 m
    assert rollout.shape == (2, 31)
    assert (rollout.get(("next", "info", "event"))[:, -1] == EVENT_SUCCESS).all()


@pytest.mark.parametrize("name,event", [("orca", EVENT_SUCCESS), ("straight", EVENT_COLLISION)])
def test_orca_robot_walks_around_a_human_that_straight_to_goal_hits(name, event):
    env = CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=1, action_mode="continuous")
    td = place_humans(env.reset(), [[0.1, 0.0]], static=[True])  # just off the straight line
    rollout = env.rollout(100, make_baseline(name, env.cfg, safety_space=0.15), auto_reset=False, tensordict=td)
    assert rollout.get(("next", "info", "event"))[0, -1].item() == event
    if name == "orca":  # kept its safety space (less RVO2's float32 slack)
        assert rollout.get(("next", "info", "d_min")).min().item() >= 0.15 - 1e-3


def test_orca_robot_outputs_velocities_within_v_pref():
    env = CrowdNavEnv(batch_size=3, scenario="train_mix", action_mode="continuous")
    td = make_baseline("orca", env.cfg)(env.reset())
    assert td.get("action").shape == (3, 2)
    assert (td.get("action").norm(dim=-1) <= 1.0 + 1e-5).all()
    assert (td.get("action")[:, 1] > 0).all()  # heading for the goal


def test_baselines_drive_a_discrete_env_through_the_nearest_action():
    env = CrowdNavEnv(batch_size=2, scenario="circle_crossing", n_dynamic=0)
    rollout = env.rollout(200, make_baseline("straight", env.cfg, action_table=env.actions))
    assert rollout.get("action").dtype == torch.int64
    assert (rollout.get(("next", "info", "event"))[:, -1] == EVENT_SUCCESS).all()
    robot = env.reset().get(("robot", "state"))[:1]
    assert nearest_action(robot, torch.tensor([[0.0, 0.99]]), env.actions).item() == 1 + 4 * 5 + 4


def test_unknown_baseline_and_negative_safety_space():
    env = CrowdNavEnv(batch_size=1)
    with pytest.raises(ConfigError, match="policy: unknown baseline 'sarl'"):
        make_baseline("sarl", env.cfg)
    with pytest.raises(ConfigError, match="safety_space"):
        make_baseline("orca", env.cfg, safety_space=-0.1)
