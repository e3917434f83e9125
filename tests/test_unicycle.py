"""The unicycle robot (env.robot.kinematics=unicycle, CrowdNav's): actions, steps, lookahead, the ORCA
demonstrator, the models' heading input, renders and bad input."""

import math
import re

import pytest
import torch

from astg_rl.config import ConfigError
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import (
    EVENT_SUCCESS, feasible_unicycle, lookahead, nearest_action, robot_next_state, unicycle_actions,
)
from astg_rl.models import MODELS, make_model
from astg_rl.models.factory import register_model
from astg_rl.policies import make_baseline
from tests.helpers import set_robot

C = math.pi / 3  # CrowdNav's rotation constraint, the default
UNICYCLE = {"robot": {"kinematics": "unicycle"}}


def unicycle_env(batch=1, **overrides):
    return CrowdNavEnv(batch_size=batch, **{**UNICYCLE, **overrides})


def test_the_action_set_is_speeds_times_rotations_within_the_constraint():
    env = unicycle_env()
    table = env.actions
    assert table.shape == (81, 2) and torch.equal(table[0], torch.zeros(2))  # the stop
    speeds, rotations = table[1:, 0].reshape(16, 5), table[1:, 1].reshape(16, 5)
    expected = [(math.exp((k + 1) / 5) - 1) / (math.e - 1) for k in range(5)]
    assert torch.allclose(speeds, torch.tensor(expected).expand(16, 5))
    assert rotations[0, 0].item() == pytest.approx(-C) and rotations[-1, 0].item() == pytest.approx(C)
    assert (rotations.abs() <= C + 1e-6).all() and (rotations == rotations[:, :1]).all()
    assert unicycle_actions(3, 1)[1:, 1].tolist() == [0.0, 0.0, 0.0]  # one rotation: straight on
    narrow = unicycle_env(robot={"kinematics": "unicycle", "rotation_constraint": 0.5})
    assert narrow.actions[:, 1].abs().max().item() == pytest.approx(0.5)


def test_a_step_turns_first_then_moves_along_the_new_heading():
    env = unicycle_env(n_dynamic=0)
    td = env.reset()
    theta = td.get(("robot", "state"))[0, 8].item()
    assert theta == pytest.approx(math.pi / 2)  # starts facing its goal
    action = 1 + 15 * 5 + 4  # full speed, largest left turn
    nxt = env.step(td.set("action", torch.tensor([action]))).get("next")
    robot = nxt.get(("robot", "state"))[0]
    heading = math.pi / 2 + C
    assert robot[8].item() == pytest.approx(heading, abs=1e-6)
    assert robot[2:4].tolist() == pytest.approx([math.cos(heading), math.sin(heading)], abs=1e-6)
    start = td.get(("robot", "state"))[0, 0:2]
    assert (robot[0:2] - start).tolist() == pytest.approx([0.25 * math.cos(heading), 0.25 * math.sin(heading)], abs=1e-6)
    stopped = env.step(nxt.clone().set("action", torch.tensor([0]))).get("next").get(("robot", "state"))[0]
    assert torch.equal(stopped[0:2], robot[0:2]) and stopped[8] == robot[8] and (stopped[2:4] == 0).all()


def test_the_heading_stays_in_minus_pi_to_pi_and_no_step_turns_more_than_the_constraint():
    env = unicycle_env(batch=81, n_dynamic=0)
    td = env.reset(episodes=[0] * 81)
    for _ in range(4):  # keep turning left at every speed: the heading wraps past π
        td = env.step(td.set("action", torch.arange(81))).get("next")
        before = td.get(("robot", "state"))[:, 8]
        after = env.step(td.clone().set("action", torch.arange(81))).get("next").get(("robot", "state"))[:, 8]
        turn = torch.remainder(after - before + math.pi, 2 * math.pi) - math.pi
        assert (turn.abs() <= C + 1e-5).all()
        assert ((after >= -math.pi) & (after < math.pi)).all()
    holonomic = CrowdNavEnv(batch_size=1, n_dynamic=0)  # a holonomic robot can go straight back
    back = holonomic.step(holonomic.reset().set("action", torch.tensor([1 + 12 * 5 + 4]))).get("next")
    assert back.get(("robot", "state"))[0, 3].item() == pytest.approx(-1.0)


@pytest.mark.parametrize("scenario,n,m", [("distributed", 0, 8), ("concave5", 0, None)])
def test_the_lookahead_agrees_with_the_simulator_for_a_unicycle(scenario, n, m):
    env = unicycle_env(batch=81, scenario=scenario, n_dynamic=n, n_static=m)
    td = env.reset(episodes=[0] * 81)
    for _ in range(3):
        td = env.step(td.set("action", torch.full((81,), 1 + 10 * 5 + 2))).get("next")  # a turn, so θ has moved
    predicted = lookahead(td[:1], env.actions, env.cfg)
    stepped = env.step(td.clone().set("action", torch.arange(81))).get("next")
    assert torch.equal(predicted.get(("robot", "state"))[0], stepped.get(("robot", "state")))
    assert torch.equal(predicted.get("reward")[0], stepped.get("reward"))
    assert torch.equal(predicted.get(("info", "event"))[0], stepped.get(("info", "event")))


def test_continuous_unicycle_actions_are_clipped_to_speed_and_rotation():
    env = unicycle_env(batch=3, action_mode="continuous", n_dynamic=0)
    low, high = env.action_spec.space.low[0], env.action_spec.space.high[0]
    assert low.tolist() == pytest.approx([0.0, -C]) and high.tolist() == pytest.approx([1.0, C])
    td = env.reset()
    command = env.robot_command(torch.tensor([[2.0, 3.0], [-1.0, -3.0], [0.5, 0.2]]))
    assert torch.allclose(command, torch.tensor([[1.0, C], [0.0, -C], [0.5, 0.2]]))
    nxt = env.step(td.set("action", torch.tensor([[0.5, 0.2], [0.5, 0.2], [0.5, 0.2]]))).get("next")
    assert nxt.get(("robot", "state"))[:, 8].tolist() == pytest.approx([math.pi / 2 + 0.2] * 3)


def test_the_nearest_feasible_move_to_a_wanted_velocity():
    robot = torch.zeros(4, 9)
    robot[:, 8] = math.pi / 2  # facing +y
    wanted = torch.tensor([[0.5 * math.cos(math.pi / 2 + 0.2), 0.5 * math.sin(math.pi / 2 + 0.2)],
                           [1.0, 0.0], [0.0, -1.0], [0.0, 0.0]])
    action = feasible_unicycle(robot, wanted, 1.0, C)
    assert action[0].tolist() == pytest.approx([0.5, 0.2], abs=1e-6)  # inside the constraint: itself
    assert action[1].tolist() == pytest.approx([math.cos(math.pi / 6), -C], abs=1e-6)  # turn the most, project
    assert action[2].tolist() == pytest.approx([0.0, -C])  # straight behind: turn the most, stand still
    assert action[3].tolist() == [0.0, 0.0]  # a stop neither turns nor moves


def test_the_nearest_discrete_action_is_the_nearest_move_from_the_heading():
    """Three rotations (−c, 0, c) × 5 speeds: from heading π/2, (0, 0.99) is straight on at full speed
    (1 + 1·5 + 4); a move of 0.48 m/s turned by +c is rotation 2 at speed 2 (0.4785 m/s); from heading 0,
    (0, 0.6) is out of reach: the largest left turn at the speed nearest its projection 0.6·sin(π/3) = 0.52
    m/s, again speed 2."""
    table = unicycle_actions(5, 3)
    robot = torch.zeros(3, 9)
    robot[:2, 8] = math.pi / 2
    turned = math.pi / 2 + C
    wanted = torch.tensor([[0.0, 0.99], [0.48 * math.cos(turned), 0.48 * math.sin(turned)], [0.0, 0.6]])
    assert nearest_action(robot, wanted, table, "unicycle").tolist() == [1 + 1 * 5 + 4, 1 + 2 * 5 + 2, 1 + 2 * 5 + 2]
    assert unicycle_actions(5, 4, rotation_constraint=math.pi)[1::5, 1].tolist() == pytest.approx(
        [-math.pi, -math.pi / 2, 0.0, math.pi / 2])  # c = π: each turn once


def test_the_orca_demonstrator_drives_a_unicycle_and_its_labels_are_feasible_moves():
    from astg_rl.learning.imitation import collect_demonstrations

    env = unicycle_env(batch=2, action_mode="continuous", n_dynamic=0)
    rollout = env.rollout(100, make_baseline("orca", env.cfg))
    assert (rollout.get(("next", "info", "event"))[:, -1] == EVENT_SUCCESS).all()
    cfg = EnvConfig.from_dict({**UNICYCLE, "scenario": "circle_crossing", "n_dynamic": 5})
    data = collect_demonstrations(cfg, num_episodes=2, discount=0.9, batch_size=2, transitions=True)
    robot, moved = data.get(("robot", "state")), data.get(("next", "robot", "state"))
    turn = torch.remainder(moved[:, 8] - robot[:, 8] + math.pi, 2 * math.pi) - math.pi
    assert (turn.abs() <= C + 1e-5).all() and (turn.abs() > 1e-3).any()
    table = unicycle_actions()  # each label's move from the state's heading is within the table's spacing of the move made
    moves = robot_next_state(robot, table[data.get("action")], 0.25, "unicycle")[:, 2:4]
    assert (moves - moved[:, 2:4]).norm(dim=-1).max() < 0.2


def _states(kinematics):
    env = CrowdNavEnv(batch_size=4, scenario="train_mix", seed=2, robot={"kinematics": kinematics})
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(4):
        td = env.step(td.set("action", torch.randint(1, 81, (4,), generator=gen))).get("next")
    return env, td.select(("robot", "state"), ("humans", "state"), ("humans", "history"), ("humans", "mask"),
                          ("humans", "static"), "step_count")


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_model_reads_a_unicycle_heading_and_a_holonomic_one_ignores_it(name):
    env, td = _states("unicycle")
    torch.manual_seed(0)
    model = make_model(name, action_count=81, kinematics="unicycle")
    candidates = lookahead(td, env.actions, env.cfg)
    assert model(candidates.clone()).get("state_value").shape == (4, 81, 1)
    turned = td.clone()
    turned.get(("robot", "state"))[:, 8] += 0.7
    value = lambda m, x: m(x.clone()).get("state_value")  # noqa: E731
    assert not torch.allclose(value(model, td), value(model, turned))
    perm = torch.tensor([3, 0, 6, 1, 5, 2, 4])
    permuted = td.clone()
    for key in [("humans", "state"), ("humans", "history"), ("humans", "mask"), ("humans", "static")]:
        permuted.set(key, td.get(key)[:, perm])
    assert torch.allclose(value(model, td), value(model, permuted), atol=1e-5)
    torch.manual_seed(0)
    holonomic = make_model(name, action_count=81)
    assert torch.equal(value(holonomic, td), value(holonomic, turned))


def test_a_model_that_cannot_read_a_heading_is_refused_for_a_unicycle():
    register_model("headless_sarl", MODELS["sarl"].config, lambda cfg: MODELS["sarl"].build(cfg))
    try:
        make_model("headless_sarl")  # fine for the holonomic robot
        with pytest.raises(ConfigError, match=re.escape("model.name: 'headless_sarl' cannot read a unicycle robot's heading")):
            make_model("headless_sarl", kinematics="unicycle")
    finally:
        del MODELS["headless_sarl"]


@pytest.mark.parametrize("robot,message", [
    ({"kinematics": "bicycle"}, "env.robot.kinematics: unknown kinematics 'bicycle'; known: holonomic, unicycle"),
    ({"rotation_constraint": 0.0}, "env.robot.rotation_constraint: must lie in (0, π] rad, got 0.0"),
    ({"rotation_constraint": 4.0}, "env.robot.rotation_constraint: must lie in (0, π] rad, got 4.0"),
    ({"rotation_constraint": "wide"}, "env.robot.rotation_constraint"),
])
def test_bad_kinematics_are_one_line(robot, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        CrowdNavEnv(batch_size=1, robot=robot)


@pytest.mark.slow
def test_renders_draw_the_heading(tmp_path):
    from astg_rl.envs.render import Episode, render_gif, render_png

    env = unicycle_env(n_dynamic=1)
    rollout = env.rollout(20, make_baseline("straight", env.cfg, action_table=env.actions))[0]
    episode = Episode(rollout, heading=True)
    xs, ys = episode.heading_line(3)
    theta = float(episode.robot[3, 8])
    assert [xs[1] - xs[0], ys[1] - ys[0]] == pytest.approx([0.3 * math.cos(theta), 0.3 * math.sin(theta)])
    render_png({"straight": rollout}, str(tmp_path / "with.png"), heading={"straight": True})
    render_png({"straight": rollout}, str(tmp_path / "without.png"))
    assert (tmp_path / "with.png").read_bytes() != (tmp_path / "without.png").read_bytes()
    render_gif(rollout, str(tmp_path / "with.gif"), heading=True)
    render_gif(rollout, str(tmp_path / "without.gif"))
    assert (tmp_path / "with.gif").read_bytes() != (tmp_path / "without.gif").read_bytes()


def test_the_gymnasium_view_of_a_continuous_unicycle_bounds_speed_and_rotation():
    from astg_rl.envs.gym import CrowdNavGymEnv

    gym_env = CrowdNavGymEnv(robot={"kinematics": "unicycle"}, action_mode="continuous")
    assert gym_env.action_space.low.tolist() == pytest.approx([0.0, -C])
    assert gym_env.action_space.high.tolist() == pytest.approx([1.0, C])


def test_suite_jobs_of_a_holonomic_robot_keep_their_key_and_a_unicycle_is_another_job():
    from astg_rl.eval.suite import env_key

    default = env_key(EnvConfig())
    assert "kinematics" not in default["robot"] and "rotation_constraint" not in default["robot"]
    unicycle = env_key(EnvConfig.from_dict(UNICYCLE))["robot"]
    assert unicycle["kinematics"] == "unicycle" and unicycle["rotation_constraint"] == pytest.approx(C)


def test_a_holonomic_robot_moves_as_before_whatever_its_heading():
    env = CrowdNavEnv(batch_size=1, n_dynamic=0)
    td = set_robot(env.reset(), (0.0, -4.0))
    td.get(("robot", "state"))[0, 8] = 2.0
    nxt = env.step(td.set("action", torch.tensor([1 + 4 * 5 + 4]))).get("next").get(("robot", "state"))[0]
    assert nxt[0:2].tolist() == pytest.approx([0.0, -3.75], abs=1e-6) and nxt[8].item() == 2.0
