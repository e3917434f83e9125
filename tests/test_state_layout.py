"""The state layout named once (astg_rl.envs.state), the reward registry and one way from a checkpoint to
an action (astg_rl.policies.trained): each against the SPEC and against the code it replaced."""

from __future__ import annotations

import math

import pytest
import torch

from astg_rl.config import ConfigError
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv, observation_bytes
from astg_rl.envs.dynamics import step_outcome
from astg_rl.envs.rewards import REWARDS, register_reward
from astg_rl.envs.state import HUMAN, HUMAN_FIELDS, ROBOT, ROBOT_FIELDS, row
from astg_rl.models.features import HUMAN_FEATURE, ROBOT_FEATURE, RobotCentricFeatures


def test_the_named_columns_read_the_spec_state_of_a_fresh_world():
    """SPEC §1.1 / §1.6: the robot starts at (0, −4) at rest, radius 0.3, goal (0, 4), v_pref 1, heading
    along the start-goal line; every human has radius 0.3."""
    env = CrowdNavEnv(batch_size=3, scenario="circle_crossing", n_dynamic=5)
    td = env.reset()
    robot, humans = td.get(("robot", "state")), td.get(("humans", "state"))
    assert ROBOT.width == len(ROBOT_FIELDS) == robot.shape[-1] and HUMAN.width == len(HUMAN_FIELDS) == humans.shape[-1]
    assert robot[:, ROBOT.pos].tolist() == [[0.0, -4.0]] * 3 and robot[:, ROBOT.vel].abs().sum() == 0
    assert robot[:, ROBOT.goal].tolist() == [[0.0, 4.0]] * 3
    assert robot[:, ROBOT.radius].flatten().tolist() == pytest.approx([0.3] * 3)
    assert robot[:, ROBOT.v_pref].flatten().tolist() == [1.0] * 3
    assert robot[:, ROBOT.theta].flatten().tolist() == pytest.approx([math.pi / 2] * 3)
    assert humans[..., HUMAN.radius_index].flatten().tolist() == pytest.approx([0.3] * 15)
    assert torch.equal(humans[..., HUMAN.radius].squeeze(-1), humans[..., HUMAN.radius_index])
    # a step moves every dynamic human by its velocity · Δt (ORCA, RVO2's float32 update) and keeps its radius
    nxt = env.step(td.set("action", torch.zeros(3, dtype=torch.long))).get("next")
    moved = nxt.get(("humans", "state"))
    assert torch.allclose(moved[..., HUMAN.pos], humans[..., HUMAN.pos] + moved[..., HUMAN.vel] * 0.25, atol=1e-6)
    assert torch.equal(moved[..., HUMAN.kept], humans[..., HUMAN.kept])


def test_a_row_names_every_column_and_refuses_an_unknown_one():
    values = dict(zip(ROBOT_FIELDS, range(9)))
    assert row(ROBOT.fields, **values) == list(range(9))
    with pytest.raises(KeyError, match="no column 'z'"):
        row(HUMAN.fields, px=0, py=0, vx=0, vy=0, radius=0, z=1)


def test_the_memory_check_sizes_an_observation_from_the_env_spec():
    """observation_bytes is what a reset world's observation entries really hold, for any crowd and window."""
    for cfg in (EnvConfig(), EnvConfig(scenario="circle_crossing", n_dynamic=20, history=9)):
        td = CrowdNavEnv(cfg, batch_size=1).reset()
        held = sum(td.get(key)[0].numel() * td.get(key).element_size() for key in OBSERVATION_KEYS)
        assert observation_bytes(cfg) == held


def test_the_feature_columns_are_those_of_spec_1_6():
    """s^r = [d_g, vx', vy', v_pref, r] and s^i = [px', py', vx', vy', r_i, d_i, r_i + r]."""
    env = CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=2)
    td = RobotCentricFeatures(history=False)(env.reset())
    own, others = td.get(("features", "robot")), td.get(("features", "humans"))
    assert own[..., ROBOT_FEATURE.radius].item() == pytest.approx(0.3)
    humans = td.get(("humans", "state"))
    speed = humans[..., HUMAN.vel].norm(dim=-1)
    assert torch.allclose(others[..., HUMAN_FEATURE.vel].norm(dim=-1), speed, atol=1e-6)  # a rotation keeps speed
    assert torch.allclose(others[..., HUMAN_FEATURE.pos].norm(dim=-1), others[..., HUMAN_FEATURE.dist].squeeze(-1), atol=1e-6)  # d_i = |p_i'|
    assert others[..., HUMAN_FEATURE.state].shape[-1] == 5


def _outcome(kind: str, d_min_gap: float):
    """One step with a single human whose body gap to the (still) robot is ``d_min_gap``."""
    params = EnvConfig.from_dict({"reward": {"kind": kind}})
    human = torch.tensor([[[0.6 + d_min_gap, 0.0]]])
    return step_outcome(params, torch.zeros(1, 2), torch.zeros(1, 2), torch.tensor([[0.0, 4.0]]), human, human,
                        torch.full((1, 1), 0.3), torch.ones(1, 1, dtype=torch.bool), torch.ones(1, 1, dtype=torch.long))


def test_the_reward_registry_pays_the_spec_and_takes_a_new_reward():
    """SPEC §1.4: discomfort (d_min − 0.2)·0.5·Δt; collision −0.25. A registered reward is used by the
    simulator and the lookahead alike, and an unknown one is one line listing the registry."""
    assert _outcome("crowdnav", 0.1)["reward"].item() == pytest.approx((0.1 - 0.2) * 0.5 * 0.25)
    assert _outcome("crowdnav", -0.05)["reward"].item() == pytest.approx(-0.25)
    assert _outcome("sgd3qn", 0.1)["reward"].item() == pytest.approx((0.1 - 0.2) * 0.5)  # no Δt, summed

    @register_reward("test_closeness")
    def closeness(p, ev):
        return -torch.where(ev.gap.isfinite(), ev.gap, torch.zeros_like(ev.gap)).sum(-1, keepdim=True)

    try:
        assert _outcome("test_closeness", 0.5)["reward"].item() == pytest.approx(-0.5)
        env = CrowdNavEnv(batch_size=1, reward={"kind": "test_closeness"})
        td = env.reset()
        stepped = env.step(td.set("action", torch.zeros(1, dtype=torch.long))).get("next")
        assert stepped.get("reward").item() < 0
        with pytest.raises(ValueError, match="already registered"):
            register_reward("test_closeness")(closeness)
    finally:
        del REWARDS["test_closeness"]
    with pytest.raises(ConfigError, match=r"^env.reward.kind: unknown reward 'nope'; known: \['crowdnav', 'sgd3qn'\]$"):
        EnvConfig.from_dict({"reward": {"kind": "nope"}})


def test_load_policy_acts_as_the_suite_method_and_each_process_loads_a_checkpoint_once(monkeypatch):
    """A shipped checkpoint: load_policy's actor picks the suite's actions; a worker rebuilding the
    method from its spec loads the file once, however many jobs it runs."""
    import astg_rl.policies.trained as trained
    from astg_rl.eval.suite import _trained_from_spec, method_from_spec, trained_method
    from astg_rl.policies import load_policy
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    policy = load_policy("checkpoints/sarl-s0")
    assert policy.checkpoint.name == "best.pt" and policy.model["name"] == "sarl"
    assert (policy.planner.gamma, policy.planner.planner, policy.planner.query_env) == (0.9, "value", False)
    env = CrowdNavEnv(policy.env, batch_size=4, phase="test")
    td = env.reset()
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        ours = policy.actor(env)(td.clone()).get("action")
        suites = trained_method("checkpoints/sarl-s0").make(env)(td.clone()).get("action")
    assert torch.equal(ours, suites)

    loads = []
    real = trained.load_checkpoint
    monkeypatch.setattr(trained, "load_checkpoint", lambda path, **kw: loads.append(path) or real(path, **kw))
    _trained_from_spec.cache_clear()
    spec = trained_method("checkpoints/sarl-s0").spec
    first, again = method_from_spec(spec), method_from_spec(spec)
    assert first is again and len(loads) == 2  # trained_method above, then the spec once
    _trained_from_spec.cache_clear()
