"""The algorithm registry: typed configs with one-line errors, and a user-registered algorithm trained end to end."""

from dataclasses import dataclass

import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from astg_rl.checkpoint import load_checkpoint
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.config import CONFIG_DIR, ConfigError, read_yaml
from astg_rl.learning import ALGORITHMS, DeepVConfig, DeepVLoss, algorithm_config, register_algorithm
from astg_rl.learning.train import train


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose("train", overrides=["experiment=smoke", *overrides])


def test_shipped_algorithm_yamls_are_valid_and_match_the_spec_schedules():
    deep_v = algorithm_config(read_yaml(CONFIG_DIR / "algorithm" / "sarl.yaml"))
    rgl = algorithm_config(read_yaml(CONFIG_DIR / "algorithm" / "rgl.yaml"))
    sgdqn = algorithm_config(read_yaml(CONFIG_DIR / "algorithm" / "sgdqn.yaml"))
    assert (deep_v.name, deep_v.planner, deep_v.il_episodes, deep_v.rl_episodes) == ("deep_v", "value", 3000, 10000)
    assert (rgl.il_episodes, rgl.target_update_episodes) == (2000, 1000)
    assert (sgdqn.name, sgdqn.planner, sgdqn.imitation, sgdqn.updates_per_episode) == ("double_dqn", "q_topk", False, 50)
    assert deep_v.epsilon(0) == 0.5 and deep_v.epsilon(2000) == pytest.approx(0.3) and deep_v.epsilon(9000) == pytest.approx(0.1)


@pytest.mark.slow
def test_the_learning_rate_decays_linearly_over_the_rl_episodes(tmp_path):
    """lr_end: the updates after episode e use lr + (lr_end - lr)·e/rl_episodes; null keeps lr."""
    cfg = algorithm_config({"name": "deep_v", "lr": 1e-3, "lr_end": 1e-4, "rl_episodes": 1000})
    assert cfg.learning_rate(0) == 1e-3 and cfg.learning_rate(500) == pytest.approx(5.5e-4)
    assert cfg.learning_rate(1000) == pytest.approx(1e-4) and cfg.learning_rate(5000) == pytest.approx(1e-4)
    assert algorithm_config({"name": "deep_v"}).learning_rate(700) == 1e-3
    run_dir = tmp_path / "run"
    train(compose_cfg("model=rgl", "algorithm.rl_episodes=4", "algorithm.lr_end=0.0001", "eval.episodes=0",
                      f"run_dir={run_dir}"), run_dir)
    groups = load_checkpoint(run_dir / "last.pt")["optim"]["param_groups"]
    assert groups[0]["lr"] == pytest.approx(1e-4)  # what updates after episode 4 (of 4) would use: lr_end
    # the learner's schedule: the updates of episode e run at lr(e), also after a resume at episode e
    from astg_rl.learning.learner import Learner
    from astg_rl.learning.losses import DeepVLoss
    from astg_rl.models import make_model

    alg = algorithm_config({"name": "deep_v", "lr": 1e-3, "lr_end": 1e-4, "rl_episodes": 4, "updates_per_episode": 1})
    learner = Learner(alg, DeepVLoss(make_model("sarl"), 0.9), CrowdNavEnv(batch_size=1))
    seen = []
    learner.optimizer.register_step_pre_hook(lambda opt, *_: seen.append(opt.param_groups[0]["lr"]))

    class OneBatch:  # a buffer whose every sample is the same transition
        def sample(self):
            td = CrowdNavEnv(batch_size=2).reset()
            nxt = td.clone().set("reward", torch.zeros(2, 1)).set("terminated", torch.zeros(2, 1, dtype=torch.bool))
            return td.set("next", nxt)

    learner.learn(OneBatch(), 2, {"updates": 0, "episodes": 0})
    learner.seek(3)
    learner.learn(OneBatch(), 1, {"updates": 0, "episodes": 3})
    assert seen == [alg.learning_rate(0), alg.learning_rate(1), alg.learning_rate(3)]  # exactly


@pytest.mark.parametrize("override,message", [
    ({"name": "ppo"}, "algorithm.name: unknown algorithm 'ppo'"),
    ({"il_episode": 20}, "algorithm.il_episode: unknown key"),
    ({"gamma": "abc"}, "algorithm.gamma: must be a number"),
    ({"gamma": 2}, "algorithm.gamma: must lie in (0, 1]"),
    ({"lr": -1}, "algorithm.lr: must be a positive number"),
    ({"imitation": "maybe"}, "algorithm.imitation: must be true or false"),
    ({"planner": "beam"}, "algorithm.planner: unknown planner 'beam'"),
    ({"rl_episodes": 1.5}, "algorithm.rl_episodes: must be an integer"),
    ({"lr_end": "abc"}, "algorithm.lr_end: must be a number or null"),
    ({"lr_end": -0.1}, "algorithm.lr_end: must be a non-negative number"),
])
def test_bad_algorithm_keys_fail_in_one_line(override, message):
    with pytest.raises(ConfigError) as err:
        algorithm_config({"name": "deep_v", **override})
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


@dataclass
class HuberVConfig(DeepVConfig):
    name: str = "huber_v"  # algorithm registry name
    huber_delta: float = 1.0  # Huber threshold of the TD error


class HuberVLoss(DeepVLoss):
    """Deep V-learning with a Huber loss instead of the MSE."""

    built_with: list = []

    def __init__(self, value_network, discount, delta):
        super().__init__(value_network, discount)
        self.delta = delta

    @classmethod
    def from_config(cls, value_network, discount, cfg):
        cls.built_with.append(cfg.huber_delta)
        return cls(value_network, discount, cfg.huber_delta)

    def forward(self, batch):
        target = self.td_target(batch)
        value = self.value_network(batch.clone(False)).get("state_value")
        return TensorDict({"loss_value": torch.nn.functional.huber_loss(value, target, delta=self.delta)}, [])


@pytest.mark.slow
def test_a_user_registered_algorithm_trains_end_to_end(tmp_path, monkeypatch):
    monkeypatch.setitem(ALGORITHMS, "huber_v", ALGORITHMS["deep_v"])  # restored after the test
    register_algorithm("huber_v", HuberVConfig, HuberVLoss)
    run_dir = tmp_path / "huber"
    summary = train(compose_cfg("model=sarl", "algorithm.name=huber_v", "+algorithm.huber_delta=0.5",
                                "algorithm.rl_episodes=4", "eval.episodes=0", f"run_dir={run_dir}"), run_dir)
    assert summary["episodes"] == 4
    assert HuberVLoss.built_with == [0.5]
    saved = load_checkpoint(run_dir / "last.pt")["config"]["algorithm"]
    assert saved["name"] == "huber_v" and saved["huber_delta"] == 0.5
    with pytest.raises(ConfigError, match="algorithm.huber_dleta: unknown key"):
        train(compose_cfg("model=sarl", "algorithm.name=huber_v", "+algorithm.huber_dleta=0.5",
                          f"run_dir={tmp_path / 'typo'}"), tmp_path / "typo")
    assert not (tmp_path / "typo").exists()


@pytest.mark.slow
@pytest.mark.parametrize("model", ["astg", "astg_spatial", "astg_temporal", "sarl", "rgl", "sgdqn"])
def test_the_fast_schedule_scales_each_methods_own_schedule(model):
    """experiment=fast scales the method's own SPEC schedule (issue #11's factors): the shared keys scale
    the same way, the method's own keys (algorithm, planner, target period) stay, a command-line key wins."""
    own = algorithm_config(read_yaml(CONFIG_DIR / "algorithm" / f"{model}.yaml"))
    from omegaconf import OmegaConf

    fast = algorithm_config(OmegaConf.to_container(compose_cfg("experiment=fast", f"model={model}").algorithm,
                                                   resolve=True))
    assert (fast.name, fast.planner, fast.imitation, fast.target_update_episodes, fast.lr, fast.batch_size) == \
        (own.name, own.planner, own.imitation, own.target_update_episodes, own.lr, own.batch_size)
    assert (fast.il_epochs, fast.rl_episodes, fast.epsilon_decay_episodes, fast.val_every_episodes) == (20, 1300, 500, 100)
    assert fast.updates_per_episode == own.updates_per_episode // 5 and fast.min_target_copies == 20
    assert fast.il_episodes == round(own.il_episodes / 3) == (667 if model == "rgl" else 1000)
    mine = compose_cfg("experiment=fast", f"model={model}", "algorithm.il_episodes=7").algorithm
    assert OmegaConf.to_container(mine, resolve=True)["il_episodes"] == 7


@pytest.mark.parametrize("optimizer", ["sgd", "adam"])
def test_imitation_fits_with_the_chosen_optimizer(optimizer):
    """algorithm.il_optimizer: the demonstrations are fitted by SGD with il_momentum (CrowdNav's
    optimizer, the default) or by Adam, over the same seeded batches as a fit written by hand."""
    import copy

    from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv
    from astg_rl.learning.imitation import VALUE_TARGET, fit_imitation
    from astg_rl.models.factory import make_model

    data = CrowdNavEnv(batch_size=30, scenario="train_mix", seed=0).reset().select(*OBSERVATION_KEYS)
    data.set(VALUE_TARGET, torch.linspace(0, 0.5, 30).unsqueeze(-1))
    torch.manual_seed(0)
    net = make_model("sarl")
    by_hand, initial = copy.deepcopy(net), copy.deepcopy(net)
    fit_imitation(net, data, epochs=2, lr=0.01, batch_size=8, seed=3, optimizer=optimizer, momentum=0.9)
    optim = (torch.optim.SGD(by_hand.parameters(), lr=0.01, momentum=0.9) if optimizer == "sgd"
             else torch.optim.Adam(by_hand.parameters(), lr=0.01, fused=True))
    gen = torch.Generator().manual_seed(3)
    for _ in range(2):
        order = torch.randperm(30, generator=gen)
        for i in range(0, 30, 8):
            part = data[order[i:i + 8]]
            mse = torch.nn.functional.mse_loss(by_hand(part.clone(False)).get("state_value"), part.get(VALUE_TARGET))
            optim.zero_grad()
            mse.backward()
            optim.step()
    assert all(torch.allclose(a, b, atol=1e-6) for a, b in zip(net.parameters(), by_hand.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(net.parameters(), initial.parameters()))  # it did fit
    assert algorithm_config({"name": "deep_v"}).il_optimizer == "sgd"
    with pytest.raises(ConfigError, match="algorithm.il_optimizer: unknown optimizer 'rmsprop'"):
        algorithm_config({"name": "deep_v", "il_optimizer": "rmsprop"})
