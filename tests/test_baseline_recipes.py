"""The baselines trained as their own papers train them (issue #17): the reward registry, SG-D3QN's
simulated experience, the floor on target copies, RL's optimizer, and their one-line errors."""

import dataclasses

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from astg_rl.checkpoint import load_checkpoint
from astg_rl.config import CONFIG_DIR, ConfigError, read_yaml
from astg_rl.envs.config import EnvConfig, RewardConfig
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import EVENT_COLLISION, EVENT_NONE, EVENT_SUCCESS
from astg_rl.eval.suite import trained_method
from astg_rl.learning import algorithm_config
from astg_rl.learning.config import defaulted_keys, train_config
from astg_rl.learning.factories import eval_env_config, make_actor, make_loss, make_value_net, train_env_config
from astg_rl.learning.learner import Learner
from astg_rl.learning.simulated import SimulatedExperience
from astg_rl.learning.train import train
from tests.helpers import action_index, place_humans, set_robot

SGD3QN = {"kind": "sgd3qn", "success": 0.25, "collision": -0.25, "discomfort_scale": 1.0, "progress": 0.2}


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return OmegaConf.to_container(compose("train", overrides=list(overrides)), resolve=True)


def _env(reward, n_humans=2):
    env = CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=n_humans, reward=reward or {})
    return env, env.reset()


def _step(env, td, velocity):
    td = td.clone()
    td.set("action", torch.tensor([action_index(env, velocity)]))
    return env.step(td).get("next")


# ---------------------------------------------------------------- the reward registry
def test_sgd3qn_reward_sums_every_close_humans_gap_and_pays_progress():
    """Two static humans at body gaps 0.1 and 0.05 after a 0.25 m step towards the goal: SG-D3QN pays
    0.2·0.25 + 1.0·((0.1 − 0.2) + (0.05 − 0.2)) (no Δt), CrowdNav pays (d_min − 0.2)·0.5·Δt."""
    env, td = _env(SGD3QN)
    place_humans(td, [[0.7, -3.75], [-0.65, -3.75]], static=[True, True])
    nxt = _step(env, td, (0.0, 1.0))
    expected = 0.2 * 0.25 + 1.0 * ((0.1 - 0.2) + (0.05 - 0.2))
    assert nxt.get("reward").item() == pytest.approx(expected, abs=1e-5)
    assert nxt.get(("info", "event")).item() == EVENT_NONE and nxt.get(("info", "discomfort")).item()
    env, td = _env(None)
    place_humans(td, [[0.7, -3.75], [-0.65, -3.75]], static=[True, True])
    assert _step(env, td, (0.0, 1.0)).get("reward").item() == pytest.approx((0.05 - 0.2) * 0.5 * 0.25, abs=1e-6)


def test_sgd3qn_reward_at_the_goal_and_on_a_collision():
    env, td = _env(SGD3QN, n_humans=1)
    set_robot(td, (0.0, 3.9))
    place_humans(td, [[3.0, -3.0]], static=[True])
    nxt = _step(env, td, (0.0, 1.0))  # 3.9 -> 4.15: 0.1 m of progress (the goal is at 4.0), then past it
    assert nxt.get(("info", "event")).item() == EVENT_SUCCESS
    assert nxt.get("reward").item() == pytest.approx(0.25 + 0.2 * (0.1 - 0.15), abs=1e-5)
    env, td = _env(SGD3QN, n_humans=1)
    place_humans(td, [[0.0, -3.5]], static=[True])  # right where the robot goes
    nxt = _step(env, td, (0.0, 1.0))
    gap = nxt.get(("info", "d_min")).item()
    assert nxt.get(("info", "event")).item() == EVENT_COLLISION and nxt.get("terminated").item()
    assert nxt.get("reward").item() == pytest.approx(-0.25 + 0.2 * 0.25 + (gap - 0.2), abs=1e-5)


def test_a_progress_term_on_the_crowdnav_reward_and_none_by_default():
    env, td = _env({"progress": 0.5}, n_humans=1)
    place_humans(td, [[3.0, 3.0]], static=[True])
    assert _step(env, td, (1.0, 0.0)).get("reward").item() == pytest.approx(0.5 * (8.0 - 64.0625 ** 0.5), abs=1e-5)
    env, td = _env(None, n_humans=1)
    place_humans(td, [[3.0, 3.0]], static=[True])
    assert _step(env, td, (0.0, 1.0)).get("reward").item() == 0.0


@pytest.mark.parametrize("reward,message", [
    ({"kind": "dense"}, "env.reward.kind: unknown reward 'dense'; known: ['crowdnav', 'sgd3qn']"),
    ({"progress": -0.2}, "env.reward.progress: must be a non-negative number, got -0.2"),
    ({"success": "big"}, "env.reward.success: must be a number"),
    ({"bonus": 1.0}, "env.reward.bonus: unknown key"),
])
def test_bad_rewards_fail_in_one_line(reward, message):
    with pytest.raises(ConfigError) as err:
        EnvConfig.from_dict({"reward": reward})
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


@pytest.mark.parametrize("override,message", [
    ({"reward": {"kind": "dense"}}, "algorithm.reward.kind: unknown reward 'dense'"),
    ({"reward": {"progress": -1}}, "algorithm.reward.progress: must be a non-negative number"),
    ({"sim_experience": 5}, "algorithm.sim_experience: simulated experience trains Q(s, a) of a Q-network"),
    ({"sim_experience": -1}, "algorithm.sim_experience: must be an integer >= 0"),
    ({"min_target_copies": 0}, "algorithm.min_target_copies: must be an integer >= 1"),
    ({"rl_optimizer": "rmsprop"}, "algorithm.rl_optimizer: unknown optimizer 'rmsprop'"),
])
def test_bad_recipe_keys_fail_in_one_line(override, message):
    with pytest.raises(ConfigError) as err:
        algorithm_config({"name": "deep_v", **override})
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_sgdqn_trains_on_its_reward_and_is_validated_on_the_spec_reward():
    """The SG-DQN schedule names SG-D3QN's reward: collection and the planner's estimate use it, validation
    and test pay the env's own, so every method's metrics mean the same."""
    cfg = train_config(compose_cfg("model=sgdqn"))
    assert dataclasses.asdict(cfg.algorithm.train_reward) == {**dataclasses.asdict(RewardConfig()), **SGD3QN}
    assert cfg.algorithm.sim_experience == 5
    assert train_env_config(cfg).reward.kind == "sgd3qn"
    assert eval_env_config(cfg).reward == RewardConfig()
    actor = make_actor(cfg, torch.nn.Identity(), CrowdNavEnv(train_env_config(cfg), batch_size=1))
    assert (actor.cfg.reward.kind, actor.cfg.reward.progress) == ("sgd3qn", 0.2)
    default = train_config(compose_cfg("model=astg"))
    assert default.algorithm.train_reward is None and train_env_config(default) is default.env


# ---------------------------------------------------------------- simulated experience
def test_simulated_experience_against_a_hand_computed_batch():
    """One stored transition: robot at (0, −4), a static human at (0, −3.3) ahead (body gap 0.1). The top-2
    actions by Q are 'up at 1 m/s' and 'left at 1 m/s'; each moves the robot from s for one step with the
    stored next humans, rewarded and terminated by the training reward (SG-D3QN's)."""
    env, td = _env(SGD3QN, n_humans=1)
    place_humans(td, [[0.0, -3.3]], static=[True])
    up, left = action_index(env, (0.0, 1.0)), action_index(env, (-1.0, 0.0))
    stepped = td.clone()
    stepped.set("action", torch.tensor([action_index(env, (1.0, 0.0))]))
    batch = env.step(stepped)  # the action taken: right; s' holds where the humans really went
    q = torch.zeros(1, env.actions.shape[0])
    q[0, up], q[0, left] = 2.0, 1.0
    sim = SimulatedExperience(env.actions, env.cfg, top_k=2)(batch, q)
    assert sim.shape == (2,) and sim.get("action").tolist() == [up, left]
    assert torch.allclose(sim.get(("next", "robot", "state"))[:, 0:2], torch.tensor([[0.0, -3.75], [-0.25, -4.0]]))
    assert torch.equal(sim.get(("next", "humans", "state")), batch.get(("next", "humans", "state")).expand(2, 1, 5))
    assert torch.equal(sim.get(("robot", "state")), batch.get(("robot", "state")).expand(2, 9))
    assert torch.equal(sim.get(("next", "step_count")), torch.ones(2, 1, dtype=torch.int64))
    assert sim.get(("next", "terminated")).squeeze(-1).tolist() == [True, False]
    # up: gap 0.45 − 0.6 = −0.15, a collision, 0.25 m of progress; left: gap 0.1 (discomfort), progress 8 − √64.0625
    up_reward = -0.25 + 0.2 * 0.25 + 1.0 * (-0.15 - 0.2)
    left_reward = 0.2 * (8.0 - 64.0625 ** 0.5) + 1.0 * (0.1 - 0.2)
    assert sim.get(("next", "reward")).squeeze(-1).tolist() == pytest.approx([up_reward, left_reward], abs=1e-5)


@pytest.mark.slow
def test_sgdqn_smoke_run_makes_the_second_update(tmp_path):
    run_dir = tmp_path / "run"
    summary = train(compose_cfg("experiment=smoke", "model=sgdqn", "eval.episodes=0", f"run_dir={run_dir}"), run_dir)
    keys = {line.split(",")[1] for line in (run_dir / "log.csv").read_text().splitlines()[1:]}
    assert "train/sim_loss" in keys and summary["episodes"] == 8
    cfg = train_config(compose_cfg("experiment=smoke", "model=sgdqn"))
    env = CrowdNavEnv(train_env_config(cfg), batch_size=1)
    learner = Learner(cfg.algorithm, make_loss(cfg, make_value_net(cfg)), env)
    assert isinstance(learner.simulated, SimulatedExperience) and learner.simulated.top_k == 5
    method = trained_method(str(run_dir))  # the suite's actor estimates SG-D3QN's reward, in an env paying the SPEC's
    actor = method.make(CrowdNavEnv(EnvConfig.from_dict({"scenario": "train_mix"}), batch_size=1))
    assert actor.cfg.reward.kind == "sgd3qn" and method.env_cfg.reward == RewardConfig()


# ---------------------------------------------------------------- schedules
def test_the_fast_schedule_gives_every_method_at_least_20_target_copies():
    periods = {m: train_config(compose_cfg("experiment=fast", f"model={m}")).algorithm.target_period
               for m in ("astg", "sarl", "rgl", "sgdqn")}
    assert periods == {"astg": 50, "sarl": 50, "rgl": 65, "sgdqn": 65}  # 1300 episodes / 20 = 65
    assert train_config(compose_cfg("model=rgl")).algorithm.target_period == 1000  # the SPEC schedules keep theirs


@pytest.mark.slow
def test_sgd_rl_optimizer_is_used(tmp_path):
    run_dir = tmp_path / "run"
    train(compose_cfg("experiment=smoke", "model=sarl", "algorithm.rl_optimizer=sgd", "algorithm.rl_momentum=0.5",
                      "eval.episodes=0", f"run_dir={run_dir}"), run_dir)
    optim = load_checkpoint(run_dir / "last.pt")["optim"]
    assert optim["param_groups"][0]["momentum"] == 0.5 and "momentum_buffer" in next(iter(optim["state"].values()))


def test_configs_written_before_the_recipe_keys_resume_as_they_were_trained():
    """A config.yaml without the new keys means what runs did before them (crowdnav reward, Adam, no floor, no
    simulated experience), so it resumes; a key whose default changed still has to be there."""
    data = compose_cfg("experiment=fast", "model=rgl")
    for key in ("reward", "rl_optimizer", "rl_momentum", "min_target_copies", "sim_experience"):
        del data["algorithm"][key]
    del data["env"]["reward"]["kind"], data["env"]["reward"]["progress"]
    cfg = train_config(data)
    assert defaulted_keys(data, cfg) == [] and cfg.algorithm.target_period == 1000
    del data["algorithm"]["il_optimizer"]
    assert defaulted_keys(data, train_config(data)) == ["algorithm.il_optimizer"]


def test_shipped_sgdqn_yaml_follows_sg_d3qn():
    sgdqn = algorithm_config(read_yaml(CONFIG_DIR / "algorithm" / "sgdqn.yaml"))
    assert sgdqn.reward == SGD3QN and sgdqn.sim_experience == 5 and not sgdqn.imitates
    assert EnvConfig(reward=sgdqn.train_reward).reward.kind == "sgd3qn"


# ---------------------------------------------------------------- demonstrations kept in the buffer
def _resume_args():
    from tests.test_resume import ARGS
    return [*ARGS, "algorithm.keep_demonstrations=true"]


@pytest.mark.slow
@pytest.mark.parametrize("buffer_size", [2000, 500], ids=["demonstrations-left", "overwritten"])
def test_the_rebuilt_buffer_with_demonstrations_equals_the_stored_one(buffer_size, tmp_path):
    """With the demonstrations first in the buffer, replaying the compact state gives the stored buffer
    back: rows, fixed targets, length and write position, whether RL has overwritten them or not."""
    from astg_rl.learning.factories import make_buffer, make_loss, make_value_net
    from astg_rl.learning.imitation import collect_demonstrations
    from astg_rl.learning.replay_log import RoundLog
    from astg_rl.learning.target_cache import TargetCache
    from astg_rl.learning.train import refill_buffer
    from tests.test_resume import assert_same_tensors

    run_dir = tmp_path / "run"
    train(compose_cfg(*_resume_args(), "checkpoint_buffer=true", f"algorithm.buffer_size={buffer_size}",
                      "eval.episodes=0", f"run_dir={run_dir}"), run_dir)
    state = load_checkpoint(run_dir / "last.pt")
    cfg = train_config(state["config"])
    log = RoundLog(cfg.algorithm.buffer_size, cfg.env_batch * cfg.env.max_steps)
    log.load_state_dict(state["round_log"])
    assert (log.first_round > 0) == (buffer_size == 500) and state["counters"]["demo_rows"] > 100
    stored = state["buffer"]["_storage"]["_storage"]
    demo = stored["demonstration"][:state["buffer"]["_storage"]["_len"]].squeeze(-1)
    assert int(demo.sum()) == (state["counters"]["demo_rows"] if buffer_size == 2000 else 0)
    loss = make_loss(cfg, make_value_net(cfg))
    loss.load_state_dict(state["loss"])
    collected = []

    def demonstrations():
        collected.append(1)
        alg = cfg.algorithm
        return collect_demonstrations(cfg.env, alg.il_episodes, loss.discount, batch_size=cfg.env_batch,
                                      safety_space=alg.il_safety_space, phase="imitation", transitions=True)

    buffer = make_buffer(cfg)
    refill_buffer(cfg, buffer, log, state["counters"]["demo_rows"], demonstrations)
    TargetCache(loss).refresh(buffer)
    assert len(collected) == (buffer_size == 2000)  # collected again only while some are left
    rebuilt = buffer.state_dict()
    assert rebuilt["_writer"] == state["buffer"]["_writer"]
    assert rebuilt["_storage"]["_len"] == state["buffer"]["_storage"]["_len"]
    n = rebuilt["_storage"]["_len"]  # the rows past it are unwritten memory
    assert_same_tensors(_rows(rebuilt["_storage"]["_storage"], n), _rows(stored, n), "rows")


def _rows(storage, n):
    """The first n rows of every tensor of a stored buffer's nested dict."""
    if isinstance(storage, torch.Tensor):
        return storage[:n]
    return {key: _rows(value, n) for key, value in storage.items()}


@pytest.mark.slow
def test_a_run_keeping_demonstrations_resumes_exactly(tmp_path, monkeypatch):
    from tests.test_resume import Crash, _between_rl_checkpoints, assert_same_tensors, log_rows, resume_cfg

    straight, run_dir = tmp_path / "straight", tmp_path / "run"
    train(compose_cfg(*_resume_args(), f"run_dir={straight}"), straight)
    with monkeypatch.context() as patch:
        _between_rl_checkpoints(patch)
        with pytest.raises(Crash):
            train(compose_cfg(*_resume_args(), f"run_dir={run_dir}"), run_dir)
    train(resume_cfg(run_dir), run_dir, [f"resume={run_dir}"])
    a, b = load_checkpoint(straight / "last.pt"), load_checkpoint(run_dir / "last.pt")
    for key in ("model", "loss", "optim", "target_copy", "counters", "best", "rng", "actor_rng", "round_log"):
        assert_same_tensors(a[key], b[key], key)
    assert log_rows(straight) == log_rows(run_dir)


def test_demonstration_rows_keep_their_monte_carlo_target():
    """A kept demonstration is fitted to its return, not bootstrapped; an RL row is bootstrapped."""
    from astg_rl.learning.losses import DeepVLoss
    from astg_rl.learning.imitation import collect_demonstrations, demonstration_rows, mark_collected
    from astg_rl.learning.factories import REPLAY_KEYS
    from astg_rl.models.factory import make_model

    env_cfg = EnvConfig.from_dict({"scenario": "circle_crossing", "n_dynamic": 2})
    data = collect_demonstrations(env_cfg, 2, 0.9, batch_size=2, transitions=True)
    rows = demonstration_rows(data, REPLAY_KEYS, capacity=10)
    assert rows.shape == (10,) and torch.equal(rows.get("value_target"), data.get("value_target")[-10:])
    env = CrowdNavEnv(env_cfg, batch_size=1)
    taken = data.get("action")[:5]
    assert torch.equal(taken, (env.actions[None] - env.actions[taken][:, None]).norm(dim=-1).argmin(-1))
    loss = DeepVLoss(make_model({"name": "sarl"}, action_count=81), discount=0.9)
    assert torch.equal(loss.td_target(rows), rows.get("value_target"))
    rl = mark_collected(rows.clone())
    assert not torch.equal(loss.td_target(rl), rows.get("value_target"))


@pytest.mark.parametrize("override,message", [
    (["algorithm.imitation=false"], "algorithm.keep_demonstrations: there are no demonstrations to keep without imitation"),
])
def test_keep_demonstrations_needs_imitation(override, message):
    with pytest.raises(ConfigError) as err:
        train_config(compose_cfg("algorithm.keep_demonstrations=true", *override))
    assert str(err.value).startswith(message)


def test_a_q_network_imitates_q_of_the_demonstrated_action():
    """SG-DQN's imitation fits Q(s, a_demo), so the advantage head moves; V-networks fit V(s)."""
    from astg_rl.learning.imitation import collect_demonstrations, fit_imitation
    from astg_rl.models.factory import make_model

    env_cfg = EnvConfig.from_dict({"scenario": "circle_crossing", "n_dynamic": 2})
    data = collect_demonstrations(env_cfg, 2, 0.9, batch_size=2)
    torch.manual_seed(0)
    net = make_model({"name": "sgdqn"}, action_count=81)
    advantage = [p.clone() for n, p in net.named_parameters() if "advantage" in n]
    assert advantage
    fit_imitation(net, data, epochs=3, lr=0.01, batch_size=16, seed=0, q_network=True)
    moved = [p for n, p in net.named_parameters() if "advantage" in n]
    assert any(not torch.equal(a, b) for a, b in zip(advantage, moved))
    q = net(data.clone(False)).get("action_value").gather(-1, data.get("action").unsqueeze(-1))
    before = torch.nn.functional.mse_loss(torch.zeros_like(q), data.get("value_target"))
    assert torch.nn.functional.mse_loss(q, data.get("value_target")) < before


def test_suite_jobs_stored_before_the_reward_keys_stay_valid_and_a_new_reward_is_a_new_job():
    from astg_rl.eval.suite import env_key

    default = env_key(EnvConfig())
    assert "kind" not in default["reward"] and "progress" not in default["reward"]  # the key jobs were stored with
    assert env_key(EnvConfig.from_dict({"reward": {"kind": "sgd3qn"}}))["reward"]["kind"] == "sgd3qn"
    assert env_key(EnvConfig.from_dict({"reward": {"progress": 0.2}}))["reward"]["progress"] == 0.2
