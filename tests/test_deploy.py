"""Issue #43: a trained policy as one ONNX file (astg-export), run without the training stack
(astg_rl.deploy.Policy), acting as the policy does."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from astg_rl.checkpoint import load_checkpoint, save_checkpoint
from astg_rl.config import CONFIG_DIR
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.learning.train import train
from astg_rl.policies.export import (
    INPUTS, ExportError, agreement, export_onnx, input_key, onnx_session, record_states,
)
from astg_rl.policies.trained import load_policy

REPO = Path(__file__).resolve().parents[1]
SHIPPED = ["paper/astg-s0", "paper/astg_spatial-s0", "paper/astg_temporal-s0", "paper/sarl-s0", "paper/rgl-s0",
           "paper/sgdqn-s0", "zoo/cadrl-s0", "zoo/lstm_rl-s0", "zoo/om_sarl-s0"]
STATES = 10_000  # the bar: every family picks the policy's action on this many recorded states
EXPORT = [sys.executable, "-c", "from astg_rl.cli.export import main; import sys; sys.exit(main())"]


def shipped(name: str) -> Path:
    """A shipped run folder (checkpoints/paper/... or, for the paper's runs, checkpoints/<model>-s0)."""
    for folder in (REPO / "checkpoints" / name, REPO / "checkpoints" / name.split("/")[-1]):
        if (folder / "best.pt").exists():
            return folder
    pytest.skip(f"no shipped run {name}")


@pytest.fixture(scope="module")
def unicycle_runs(tmp_path_factory):
    """ASTG and SARL trained for a few episodes with a unicycle robot (no unicycle run ships)."""
    runs = {}
    for model in ("astg", "sarl"):
        run_dir = tmp_path_factory.mktemp("unicycle") / model
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            cfg = compose("train", overrides=["experiment=smoke", f"model={model}", "env.robot.kinematics=unicycle",
                                              f"run_dir={run_dir}", "eval.episodes=0"])
        train(cfg, run_dir)
        runs[model] = run_dir
    return runs


def check_export(run: Path, out: Path, states: int, max_humans: int | None = None, dynamic_batch: bool = False):
    policy = load_policy(run)
    report = export_onnx(policy, out, max_humans=max_humans, dynamic_batch=dynamic_batch)
    observations, scores = record_states(policy, states, batch=250)
    found = agreement(onnx_session(out), observations, scores, report.metadata["max_humans"])
    print(f"{run.name}: {found.line()}")  # the ties are counted and shown (pytest -s), not hidden
    return report, found


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_family_exports_and_picks_the_policys_action_on_ten_thousand_states(name, tmp_path):
    report, found = check_export(shipped(name), tmp_path / "policy.onnx", STATES)
    assert found.states == STATES and found.different == 0, found.line()
    assert found.same + found.ties == STATES and found.worst < 1e-4
    meta = report.metadata
    assert meta["model"] == load_policy(shipped(name)).model["name"] and meta["kinematics"] == "holonomic"
    assert meta["checkpoint_sha256"] and meta["trained_by"].startswith("astg-train")


@pytest.mark.slow
@pytest.mark.parametrize("model", ["astg", "sarl"])
def test_a_unicycle_policy_exports_its_v_and_rotation(model, unicycle_runs, tmp_path):
    report, found = check_export(unicycle_runs[model], tmp_path / "policy.onnx", 2000)  # not shipped: fewer
    assert found.different == 0, found.line()
    actions = np.asarray(report.metadata["actions"])
    assert report.metadata["kinematics"] == "unicycle" and np.abs(actions[:, 1]).max() > 0.5  # rotations, not vy


@pytest.mark.slow
def test_fewer_humans_than_the_export_takes_are_padded_and_masked_to_the_same_action(tmp_path):
    """An export for 12 humans (and any number of worlds at once) acts on the 7-slot worlds it was trained
    in as the policy does there."""
    report, found = check_export(shipped("paper/astg-s0"), tmp_path / "policy.onnx", 1000, max_humans=12,
                                 dynamic_batch=True)
    assert found.different == 0, found.line()
    assert report.metadata["batch"] is None and not isinstance(onnx_session(report.path).get_inputs()[0].shape[0], int)


def test_the_exported_stable_sort_is_torchs():
    """LSTM-RL's order of the humans by distance, as exported (ONNX has no stable sort), is torch's."""
    from unittest import mock

    from astg_rl.models.lstm_rl import stable_argsort

    key = torch.randint(0, 4, (500, 9), generator=torch.Generator().manual_seed(0)).float()
    key[key == 0] = -float("inf")  # masked humans: all tied
    with mock.patch("torch.compiler.is_exporting", return_value=True):
        exported = stable_argsort(key)
    assert torch.equal(exported, key.argsort(dim=-1, stable=True))


def one_world(observation, index: int = 0) -> dict[str, np.ndarray]:
    """World ``index`` of a batched observation, as the runtime takes it."""
    return {name: observation.get(input_key(name))[index].numpy() for name in INPUTS}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """ASTG (reads the humans' history) exported once, with the states it was checked on."""
    out = tmp_path_factory.mktemp("export") / "astg.onnx"
    policy = load_policy(shipped("paper/astg-s0"))
    export_onnx(policy, out)
    observations, scores = record_states(policy, 200, batch=20)
    return out, observations, scores


@pytest.mark.slow
def test_the_runtime_acts_on_one_worlds_observation_without_torch_torchrl_hydra_or_the_simulator(exported):
    out, observations, scores = exported
    worlds = [one_world(observations, i) for i in range(0, 200, 20)]
    expected = scores[0:200:20].argmax(-1)
    script = (
        "import sys, json, numpy as np\n"
        "from astg_rl.deploy import Policy\n"
        f"policy = Policy({str(out)!r})\n"
        "worlds = json.loads(sys.stdin.read())\n"
        "picked = [policy.decide({k: np.array(v, dtype=policy.inputs[k]['dtype']) for k, v in w.items()}).index"
        " for w in worlds]\n"
        "heavy = sorted({m.split('.')[0] for m in sys.modules} & {'torch', 'torchrl', 'hydra', 'tensordict'})\n"
        "print(json.dumps({'picked': picked, 'heavy': heavy, 'sim': 'astg_rl.envs' in sys.modules}))\n")
    done = subprocess.run([sys.executable, "-c", script], input=json.dumps([{k: v.tolist() for k, v in w.items()}
                                                                            for w in worlds]),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["heavy"] == [] and result["sim"] is False
    assert result["picked"] == expected.tolist()


@pytest.mark.slow
def test_an_env_observation_is_a_runtime_observation_and_the_action_is_the_env_actions_row(exported):
    from astg_rl.deploy import Policy

    out, observations, scores = exported
    policy = Policy(out)
    world = one_world(observations, 3)
    decision = policy.decide(world)
    assert decision.index == int(scores[3].argmax())
    np.testing.assert_array_equal(decision.action, policy.actions[decision.index])
    assert abs(decision.value - float(scores[3].max())) < 1e-4
    env = CrowdNavEnv(load_policy(shipped("paper/astg-s0")).env, batch_size=[1])
    np.testing.assert_array_equal(policy.actions, env.actions.numpy())


@pytest.mark.slow
@pytest.mark.parametrize("change, message", [
    (lambda w: w.update({"robot/state": np.full(9, np.nan, np.float32)}), "robot/state: holds a value that is not finite"),
    (lambda w: w.update({"humans/states": w["humans/state"]}), "humans/states: not an input of this policy"),
    (lambda w: w.update({"robot/state": np.zeros(8, np.float32)}), "robot/state: must have shape [9]"),
    (lambda w: w.update({"humans/state": np.zeros((40, 5), np.float32)}), "humans/state: 40 humans, and this export "
                                                                           "takes at most 7"),
    (lambda w: w.pop("humans/history"), "humans/history: missing; this policy (astg) reads it"),
    (lambda w: w.update({"humans/mask": np.array(["yes"] * 7)}), "humans/mask: must hold numbers"),
])
def test_a_bad_observation_is_refused_in_one_line_naming_the_key(change, message, exported):
    from astg_rl.deploy import ObservationError, Policy

    out, observations, _ = exported
    world = one_world(observations)
    change(world)
    with pytest.raises(ObservationError) as err:
        Policy(out).act(world)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


@pytest.mark.slow
def test_the_optional_inputs_default_to_a_robot_without_a_clock_and_all_rows_people(exported):
    from astg_rl.deploy import Policy

    out, observations, _ = exported
    policy = Policy(out)
    world = one_world(observations, 5)
    assert world["humans/mask"].all() and world["step_count"][0] < 40
    full = policy.decide(world)
    bare = policy.decide({k: v for k, v in world.items() if k not in ("humans/mask", "step_count")})
    assert bare.index == full.index  # far from the time limit, the clock changes no reward estimate
    assert "humans/history" in policy.reads and "humans/static" not in policy.reads


def test_a_file_that_is_not_an_export_is_refused_in_one_line(tmp_path):
    from astg_rl.deploy import Policy, PolicyFileError

    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(PolicyFileError, match=r"junk.onnx: not a model ONNX Runtime can open"):
        Policy(junk)
    import onnx
    from onnx import TensorProto, helper

    graph = helper.make_graph([helper.make_node("Identity", ["x"], ["y"])], "g",
                              [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])])
    foreign = tmp_path / "foreign.onnx"
    onnx.save_model(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8), foreign)
    with pytest.raises(PolicyFileError, match=r"foreign.onnx: not written by astg-export"):
        Policy(foreign)


@pytest.mark.slow
def test_a_policy_whose_planner_asks_the_simulator_is_refused_naming_that_part(tmp_path):
    state = load_checkpoint(shipped("paper/sarl-s0") / "best.pt")
    state["config"]["algorithm"]["query_env"] = True
    save_checkpoint(tmp_path / "query_env.pt", state)
    out = subprocess.run([*EXPORT, str(tmp_path / "query_env.pt"), "--out", str(tmp_path / "x.onnx"), "--check", "0"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "algorithm.query_env=true" in out.stderr and not (tmp_path / "x.onnx").exists()
    assert os.listdir(tmp_path) == ["query_env.pt"]


@pytest.mark.slow
@pytest.mark.parametrize("args, message", [
    (["--max-humans", "0"], "astg-export: --max-humans: must be a whole number in [1, 1000], got 0"),
    (["--check", "-1"], "astg-export: --check: must be >= 0, got -1"),
])
def test_bad_export_arguments_are_refused_in_one_line_and_write_nothing(args, message, tmp_path):
    out = subprocess.run([*EXPORT, str(shipped("paper/rgl-s0")), "--out", str(tmp_path / "x.onnx"), *args],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 2 and out.stderr.strip() == message and not (tmp_path / "x.onnx").exists()


@pytest.mark.slow
def test_the_export_command_checks_the_file_and_says_where_it_came_from(tmp_path):
    out = subprocess.run([*EXPORT, str(shipped("paper/rgl-s0")), "--out", str(tmp_path / "rgl.onnx"), "--check", "300"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and out.stderr == "", out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith(f"wrote {tmp_path / 'rgl.onnx'}") and "rgl from" in lines[0]
    assert lines[1].startswith("checked: the same action as the policy on") and "another action on 0" in lines[1]
    from astg_rl.deploy import Policy

    meta = Policy(tmp_path / "rgl.onnx").metadata
    assert meta["exported_by"].startswith("astg-export ") and meta["max_humans"] == 7
