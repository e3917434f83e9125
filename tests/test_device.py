"""The ``device`` key: the value network, the lookahead's scoring and the updates on one device, the
simulation on the CPU, and one transfer per step (not per world). Tested on the CPU; on a GPU machine
the same code moves the tensors."""

import pytest
import torch
from hydra import compose, initialize_config_dir

import astg_rl.policies.lookahead as lookahead_module
from astg_rl.cli.eval import main as eval_main
from astg_rl.config import CONFIG_DIR, ConfigError, check_device
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv
from astg_rl.learning.config import train_config
from astg_rl.models.factory import make_model
from astg_rl.policies.lookahead import LookaheadActor

GAMMA_BAR = 0.9 ** 0.25


def resolved(*overrides):
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=smoke", *overrides])
    return OmegaConf.to_container(cfg, resolve=True)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_a_missing_accelerator_is_one_line():
    with pytest.raises(ConfigError, match=r"^device: cuda requested, but this machine has no CUDA device \(use cpu\)$"):
        train_config(resolved("device=cuda"))


@pytest.mark.parametrize("value,message", [
    ("tpu", "device: not a torch device: 'tpu'"),
    ("meta", "device: unsupported device type 'meta'"),
])
def test_a_bad_device_is_one_line(value, message):
    with pytest.raises(ConfigError) as err:
        check_device("device", value)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_an_accelerator_needs_the_sync_collector(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    assert train_config(resolved("device=cuda")).device == "cuda"
    with pytest.raises(ConfigError, match="device: cuda works with collector.backend=sync only"):
        train_config(resolved("device=cuda", "collector.backend=multisync"))
    with pytest.raises(ConfigError, match=r"device: cuda:3 requested, but this machine has 1 CUDA device"):
        train_config(resolved("device=cuda:3"))


@pytest.mark.parametrize("model,planner,transfers", [("sarl", "value", 1), ("sgdqn", "q_topk", 2)])
@pytest.mark.parametrize("worlds", [1, 12])
def test_the_lookahead_moves_a_whole_step_at_once(model, planner, transfers, worlds, monkeypatch):
    """One transfer of all candidates of all worlds per step (SG-DQN: the states for Q, then the
    top-k candidates), whatever the batch; scores come back to the simulator's device."""
    env = CrowdNavEnv(EnvConfig(n_dynamic=3, seed=0), batch_size=worlds)
    td = env.reset()
    torch.manual_seed(0)
    actor = LookaheadActor(make_model(model), env.actions, env.cfg, GAMMA_BAR, planner=planner)
    moved = []
    real = lookahead_module.to_device

    def recording(tdict, device):
        moved.append((tuple(tdict.shape), torch.device(device)))
        return real(tdict, device)

    monkeypatch.setattr(lookahead_module, "to_device", recording)
    out = actor(td.clone())
    assert len(moved) == transfers
    assert moved[-1][0] == ((worlds, 81) if planner == "value" else (worlds, 10))
    assert all(device == torch.device("cpu") for _, device in moved)  # the value net's device
    assert out.get(("lookahead", "scores")).device == td.get(("robot", "state")).device
    # the caller's tensordict gets the action and the scores, never the value net's intermediates
    assert "state_value" not in out.keys() and "action_value" not in out.keys()


@pytest.mark.parametrize("model", ["astg", "astg_spatial", "astg_temporal", "sarl", "rgl", "sgdqn"])
@pytest.mark.parametrize("layer", ["gat", "identity"])
def test_every_model_runs_on_another_device(model, layer):
    """The meta device stands in for a GPU on a CPU-only machine: a tensor the model makes on the CPU
    (a mask, an identity matrix) meets the device's tensors and fails, as it would on CUDA."""
    from astg_rl.models.factory import model_config

    env = CrowdNavEnv(EnvConfig(n_dynamic=3, n_static=1, scenario="distributed", seed=0), batch_size=2)
    td = env.reset().select(*OBSERVATION_KEYS)
    overrides = {"spatial_layer": layer, "temporal_layer": layer} if model.startswith("astg") else {}
    if layer != "gat" and not overrides:
        pytest.skip("only the ASTG models have swappable graph layers")
    net = make_model({"name": model, **overrides}, action_count=env.cfg.action_count).to("meta")
    out = net(td.to("meta"))
    key = "action_value" if model == "sgdqn" else "state_value"
    assert out.get(key).device.type == "meta" and out.get(key).shape[0] == 2


def test_eval_refuses_a_missing_accelerator(capsys):
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    assert eval_main(["--baselines", "orca", "--episodes", "1", "--device", "cuda"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["astg-eval: --device: cuda requested, but this machine has no CUDA device (use cpu)"]

