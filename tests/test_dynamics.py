"""The shared outcome function, the lookahead and the robot-centric transform (SPEC §1.4, §1.6, §2)."""

import math

import pytest
import torch

from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import closest_approach, lookahead, step_outcome
from astg_rl.envs.frames import robot_centric


def test_closest_approach_of_a_segment():
    start, end = torch.tensor([[-1.0, 0.5], [2.0, 0.0], [1.0, 1.0]]), torch.tensor([[1.0, 0.5], [3.0, 0.0], [1.0, 1.0]])
    assert closest_approach(start, end).tolist() == pytest.approx([0.5, 2.0, math.sqrt(2)])


def test_outcome_over_leading_dims():
    params = EnvConfig()
    lead = (3, 7)
    out = step_outcome(params, torch.zeros(*lead, 2), torch.zeros(*lead, 2), torch.ones(*lead, 2) * 5,
                       torch.ones(*lead, 4, 2) * 3, torch.ones(*lead, 4, 2) * 3, torch.full((*lead, 4), 0.3),
                       torch.ones(*lead, 4, dtype=torch.bool), torch.ones(*lead, 1, dtype=torch.long))
    assert out["reward"].shape == (*lead, 1) and out["event"].shape == lead
    assert out["d_min"].shape == (*lead, 1) and out["truncated"].shape == (*lead, 1)


def test_masked_humans_do_not_count():
    params = EnvConfig()
    on_robot = torch.zeros(1, 2, 2)
    out = step_outcome(params, torch.zeros(1, 2), torch.zeros(1, 2), torch.ones(1, 2) * 5, on_robot, on_robot,
                       torch.full((1, 2), 0.3), torch.zeros(1, 2, dtype=torch.bool), torch.ones(1, 1, dtype=torch.long))
    assert out["d_min"].item() == math.inf and out["reward"].item() == 0.0


@pytest.mark.parametrize("scenario,n,m", [("distributed", 0, 8), ("row3and2", 0, None), ("concave5", 0, None)])
def test_lookahead_agrees_with_the_simulator_when_humans_stand_still(scenario, n, m):
    """With static humans, constant velocity is exact: every one of the 81 lookahead outcomes must
    equal the simulator's step for that action."""
    env = CrowdNavEnv(batch_size=81, scenario=scenario, n_dynamic=n, n_static=m)
    td = env.reset(episodes=[0] * 81)
    for _ in range(3):  # walk towards the formation first
        td = env.step(td.set("action", torch.full((81,), 25))).get("next")
    predicted = lookahead(td[:1], env.actions, env.cfg)  # [1, 81]
    stepped = env.step(td.clone().set("action", torch.arange(81))).get("next")
    assert predicted.batch_size == (1, 81)
    assert torch.equal(predicted.get("reward")[0], stepped.get("reward"))
    assert torch.equal(predicted.get(("info", "event"))[0], stepped.get(("info", "event")))
    assert torch.equal(predicted.get(("robot", "state"))[0], stepped.get(("robot", "state")))
    assert torch.equal(predicted.get(("humans", "history"))[0], stepped.get(("humans", "history")))


def test_lookahead_moves_humans_at_constant_velocity():
    env = CrowdNavEnv(batch_size=2, scenario="train_mix")
    td = env.reset()
    for _ in range(4):
        td = env.step(td.set("action", torch.zeros(2, dtype=torch.long))).get("next")
    out = lookahead(td, env.actions, env.cfg)
    assert out.batch_size == (2, 81)
    humans = td.get(("humans", "state"))
    expected = humans[..., 0:2] + humans[..., 2:4] * 0.25
    assert torch.allclose(out.get(("humans", "state"))[:, 5, :, 0:2], expected)
    static = td.get(("humans", "static"))
    assert torch.equal(out.get(("humans", "state"))[:, 0][static], humans[static])
    assert torch.equal(out.get(("humans", "history"))[:, 0, :, :-1], td.get(("humans", "history"))[:, :, 1:])
    assert (out.get("step_count") == td.get("step_count").unsqueeze(-2) + 1).all()


def test_lookahead_collision_goal_and_nothing_rewards():
    env = CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=1)
    td = env.reset()
    td.get(("robot", "state"))[0, 0:2] = torch.tensor([0.0, 3.8])  # 0.2 m from the goal
    td.get(("humans", "state"))[0, 0] = torch.tensor([0.75, 3.8, 0.0, 0.0, 0.3])  # body gap 0.15 m
    reward = lookahead(td, env.actions, env.cfg)[0].get("reward").squeeze(-1)
    up, right, left = 1 + 4 * 5 + 4, 1 + 0 * 5 + 4, 1 + 8 * 5 + 4  # full speed along +y, +x, -x
    assert reward[0].item() == pytest.approx(1.0)  # staying: the goal check comes before discomfort
    assert reward[up].item() == pytest.approx(1.0)
    assert reward[right].item() == pytest.approx(-0.25)  # into the human
    # away from both: 0.32 m from the goal; the closest approach is at the step's start, gap 0.15
    assert reward[left].item() == pytest.approx((0.15 - 0.2) * 0.5 * 0.25, abs=1e-6)


def _world(robot_xy, goal_xy, robot_v, humans):
    robot = torch.tensor([*robot_xy, *robot_v, 0.3, *goal_xy, 1.0, 0.0])
    return robot, torch.tensor(humans)


def test_robot_centric_values():
    robot, humans = _world((0.0, 0.0), (0.0, 5.0), (0.0, 1.0), [[1.0, 0.0, 0.0, -1.0, 0.3]])
    s_r, s_h = robot_centric(robot, humans)
    assert s_r.tolist() == pytest.approx([5.0, 1.0, 0.0, 1.0, 0.3], abs=1e-6)
    # the goal is ahead (+x'); a human to the world's +x is on the robot's right (-y')
    assert s_h[0].tolist() == pytest.approx([0.0, -1.0, -1.0, 0.0, 0.3, 1.0, 0.6], abs=1e-6)


def test_robot_centric_is_invariant_to_translation_and_rotation():
    torch.manual_seed(0)
    robot = torch.tensor([0.3, -2.0, 0.4, 0.7, 0.3, 1.0, 3.0, 1.0, 0.0])
    humans = torch.randn(6, 5)
    humans[:, 4] = 0.3
    history = torch.randn(6, 4, 5)
    angle, shift = 1.1, torch.tensor([2.5, -0.7])
    rot = torch.tensor([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])

    def move(x, cols):
        x = x.clone()
        for a, b, translate in cols:
            x[..., a:b] = x[..., a:b] @ rot.T + (shift if translate else 0)
        return x

    robot2 = move(robot, [(0, 2, True), (2, 4, False), (5, 7, True)])
    humans2 = move(humans, [(0, 2, True), (2, 4, False)])
    history2 = move(history, [(0, 2, True), (2, 4, False)])
    for a, b in [(robot_centric(robot, humans), robot_centric(robot2, humans2)),
                 (robot_centric(robot, history), robot_centric(robot2, history2))]:
        assert torch.allclose(a[0], b[0], atol=1e-5) and torch.allclose(a[1], b[1], atol=1e-5)


def test_robot_centric_over_leading_dims():
    robot = torch.randn(4, 81, 9)
    humans = torch.randn(4, 81, 5, 5)
    history = torch.randn(4, 81, 5, 3, 5)
    s_r, s_h = robot_centric(robot, humans)
    assert s_r.shape == (4, 81, 5) and s_h.shape == (4, 81, 5, 7)
    assert robot_centric(robot, history)[1].shape == (4, 81, 5, 3, 7)
    # the window's newest frame equals the current-state transform when they hold the same frame
    history[..., -1, :] = humans
    assert torch.allclose(robot_centric(robot, history)[1][..., -1, :], s_h)
