"""CrowdNav's query_env (issue #18's first known difference): the lookahead may take the humans' next
states from the simulator instead of constant velocity (SPEC §2, the default)."""

import pickle

import pytest
import torch
from hydra import compose, initialize_config_dir

from astg_rl.config import CONFIG_DIR, ConfigError
from astg_rl.envs.config import load_env_config
from astg_rl.envs.crowd_nav import CrowdNavEnv, SimulatedHumans
from astg_rl.envs.dynamics import lookahead
from astg_rl.models import make_model
from astg_rl.policies import LookaheadActor, PlannerConfig


@pytest.mark.parametrize("overrides", [{}, {"robot.visible": True}, {"human.policy": "linear"},
                                       {"human.randomize_attributes": True}],
                         ids=["orca", "visible-robot", "linear-humans", "randomized-humans"])
def test_the_simulated_humans_are_where_the_step_puts_them_and_the_lookahead_reward_is_the_step_reward(overrides):
    """Over 110 steps of 6 worlds, resets included: SimulatedHumans predicts the env's next human states
    bit for bit (whatever action the robot takes), so the lookahead's reward for the action taken is the
    env's reward; constant velocity is not (ORCA humans turn)."""
    env = CrowdNavEnv(load_env_config("train_mix", overrides), batch_size=6)
    predict, rng = SimulatedHumans(env.cfg), torch.Generator().manual_seed(0)
    td, resets, cv_off = env.reset(), 0, 0
    for _ in range(110):  # past the 100-step time limit: every world resets at least once
        humans_next = predict(td)
        action = torch.randint(0, env.actions.shape[0], (6,), generator=rng)
        candidates = lookahead(td, env.actions, env.cfg, humans_next)
        constant = lookahead(td, env.actions, env.cfg)
        td, after = env.step_and_maybe_reset(td.set("action", action))
        stepped = td.get("next")
        assert torch.equal(humans_next, stepped.get(("humans", "state")))
        taken = candidates.get("reward")[torch.arange(6), action]
        assert torch.equal(taken, stepped.get("reward"))
        assert torch.equal(candidates.get(("humans", "history"))[torch.arange(6), action],
                           stepped.get(("humans", "history")))
        cv_off += int(not torch.equal(constant.get(("humans", "state"))[:, 0], stepped.get(("humans", "state"))))
        resets += int(stepped.get("done").sum())
        td = after
    assert resets > 0 and cv_off > 0  # worlds were reset on the way, and constant velocity was off


@pytest.mark.parametrize("model,planner", [("sarl", "value"), ("sgdqn", "q_topk")])
def test_the_actor_scores_its_candidates_where_the_simulator_puts_the_humans(model, planner):
    """With query_env the value planner's scores are r + γ̄·V of the candidates propagated to the
    simulator's next human states (computed here by hand); both planners then score otherwise than with
    constant velocity once the ORCA humans turn, and SG-DQN keeps the same top k (its Q does not look ahead)."""
    env = CrowdNavEnv(batch_size=2, scenario="train_mix")
    torch.manual_seed(0)
    net = make_model(model, action_count=env.actions.shape[0])
    constant = LookaheadActor.for_env(net, env, 0.9, planner=planner)
    simulated = LookaheadActor.for_env(net, env, 0.9, planner=planner, query_env=True)
    assert simulated.in_keys[-1] == ("humans", "goal") and ("humans", "goal") not in constant.in_keys
    td, differed = env.reset(), 0
    for _ in range(12):
        a, b = constant.scores(td), simulated.scores(td)
        assert torch.equal(torch.isfinite(a), torch.isfinite(b))
        differed += int(not torch.equal(a, b))
        if planner == "value":
            candidates = lookahead(td, env.actions, env.cfg, SimulatedHumans(env.cfg)(td))
            value = net(candidates.clone(False)).get("state_value").squeeze(-1)
            assert torch.equal(b, candidates.get("reward").squeeze(-1) + simulated.discount * value)
        td = env.step(td.set("action", b.argmax(-1))).get("next")
    assert differed > 0


def test_the_actor_takes_the_key_and_a_pickled_copy_builds_its_own_crowd():
    env = CrowdNavEnv(batch_size=2, scenario="train_mix")
    net = make_model("sarl")
    alg = {"gamma": 0.9, "planner": "value", "top_k": 10}  # a run from before the key: constant velocity
    assert LookaheadActor.for_planner(net, env, PlannerConfig.from_algorithm(alg)).next_humans is None
    actor = LookaheadActor.for_planner(net, env, PlannerConfig.from_algorithm({**alg, "query_env": True}))
    assert isinstance(actor.next_humans, SimulatedHumans)
    td = env.reset()
    actor(td.clone())
    copy = pickle.loads(pickle.dumps(actor.next_humans))  # a collector worker's copy
    assert copy._crowd is None and torch.equal(copy(td), actor.next_humans(td))
    sgdqn = LookaheadActor.for_env(make_model("sgdqn", action_count=81), env, 0.9, planner="q_topk",
                                   query_env=True)
    assert sgdqn(td.clone()).get("action").shape == (2,)


def test_a_query_env_that_is_not_a_boolean_is_one_line(tmp_path):
    from astg_rl.learning.train import train

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=smoke", "algorithm.query_env=maybe"])
    with pytest.raises(ConfigError, match=r"^algorithm.query_env: must be true or false, got 'maybe'$"):
        train(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_a_run_trains_with_query_env_and_the_suite_can_evaluate_it_either_way(tmp_path):
    """algorithm.query_env=true trains (the trainer's and validation's actor predict with the simulator)
    and is saved in the run's config; astg-eval acts as the run was trained unless --query-env /
    --no-query-env says otherwise, and then names the row so and keys its jobs apart."""
    import json

    from astg_rl.cli.eval import main as eval_main
    from astg_rl.eval.suite import trained_method
    from astg_rl.learning.train import train

    run = tmp_path / "sarl-s0"
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=smoke", "model=sarl", "algorithm.query_env=true",
                                          f"run_dir={run}", "eval.episodes=0"])
    train(cfg, run)
    assert "  query_env: true\n" in (run / "config.yaml").read_text()
    as_trained, other = trained_method(str(run)), trained_method(str(run), query_env=False)
    assert (as_trained.name, other.name) == ("sarl-s0", "sarl-s0 (constant velocity)")
    assert as_trained.digest == other.digest + "|query_env"
    out = tmp_path / "eval"
    assert eval_main([str(run), "--no-baselines", "--no-query-env", "--scenarios", "5", "--episodes", "2",
                      "--out", str(out), "--no-progress"]) == 0
    assert list(json.loads((out / "metrics.json").read_text())["results"]) == ["sarl-s0 (constant velocity)"]
