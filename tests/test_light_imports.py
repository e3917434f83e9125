"""Bad input is refused before the heavy imports (#45 item 3): the config layer, the registries and the
commands' modules load no torch, TensorDict, TorchRL, matplotlib or Gymnasium, and every name they
hold by reference resolves to the real thing."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from astg_rl.lazy import Lazy, Registry

HEAVY = ("torch", "tensordict", "torchrl", "matplotlib", "gymnasium")


def fresh(code: str) -> subprocess.CompletedProcess:
    """Runs ``code`` in a fresh interpreter; its last stdout line is the JSON list of heavy modules loaded."""
    tail = f"\nimport json as _j, sys as _s\nprint(_j.dumps(sorted(m for m in {HEAVY!r} if m in _s.modules)))\n"
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code) + tail], capture_output=True, text=True,
                          timeout=120)


def heavy_loaded(result: subprocess.CompletedProcess) -> list[str]:
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_the_commands_and_the_config_layer_import_no_torch():
    result = fresh("""
        import astg_rl.cli.train, astg_rl.cli.eval, astg_rl.cli.export, astg_rl.cli.progress
        from astg_rl.envs.config import load_env_config
        from astg_rl.learning.run_folder import check_run
        from astg_rl.models import MODELS, GRAPH_LAYERS, model_config
        from astg_rl.policies import BASELINES, PlannerConfig
        from astg_rl.envs import SCENARIOS
        from astg_rl.envs.registry import REWARDS
        from astg_rl.eval.columns import select_scenarios
        for name in MODELS:
            model_config(name)
        assert "gat" in GRAPH_LAYERS and "crowdnav" in REWARDS and "orca" in BASELINES
        assert "eth" in SCENARIOS and len(select_scenarios(["real"])) == 5
        load_env_config("density_mix", {"density.dynamic": [5, 15]})
    """)
    assert heavy_loaded(result) == []


@pytest.mark.parametrize("command, args, message", [
    ("train", ["env.robot.radius=-0.3"], "astg-train: env.robot.radius: must be a positive number, got -0.3"),
    ("train", ["model.spatial_layer=gatt"], "astg-train: model.spatial_layer: unknown graph layer 'gatt'"),
    ("train", ["algorithm.val_scenarios=[25]"], "astg-train: algorithm.val_scenarios: unknown ['25']"),
    ("train", ["env.reward.kind=zz"], "astg-train: env.reward.kind: unknown reward 'zz'"),
    ("train", ["modle=astg"], "astg-train: modle: Key 'modle' is not in struct"),
    ("eval", ["--scenarios", "nope"], "astg-eval: --scenarios: unknown ['nope']"),
    ("eval", ["--baselines", "zz"], "astg-eval: --baselines: unknown baseline 'zz'"),
    ("eval", ["no/such/run"], "astg-eval: checkpoint 'no/such/run': no such file"),
    ("eval", ["--baselines", "orca", "--out", "/dev/null/out"], "astg-eval: '/dev/null/out' is not writable"),
    ("export", ["no/such/run", "--out", "x.onnx"], "astg-export: checkpoint 'no/such/run': no such file"),
    ("export", ["no/such/run", "--out", "x.onnx", "--max-humans", "0"], "astg-export: --max-humans: must be a whole"),
])
def test_a_refusal_is_one_line_and_loads_no_torch(tmp_path, command, args, message):
    call = ("sys.argv = ['astg-train', *ARGS]\ntry:\n    main()\nexcept SystemExit as err:\n    code = err.code"
            if command == "train" else "code = main(ARGS)")
    result = fresh(f"import os\nos.chdir({str(tmp_path)!r})\nimport sys\nfrom astg_rl.cli.{command} import main\n"
                   f"ARGS = {args!r}\n{call}\nassert code == 2, code\n")
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(message), result.stderr
    assert heavy_loaded(result) == []
    assert list(tmp_path.iterdir()) == []  # a refusal writes nothing


def test_every_lazy_name_and_registry_entry_resolves():
    import astg_rl.envs
    import astg_rl.eval
    import astg_rl.learning
    import astg_rl.models
    import astg_rl.policies
    from astg_rl.envs.registry import REWARDS, SCENARIOS
    from astg_rl.learning.algorithms import ALGORITHMS
    from astg_rl.models import GRAPH_LAYERS, MODELS
    from astg_rl.models.layers import GraphLayer
    from astg_rl.policies import BASELINES

    for package in (astg_rl.envs, astg_rl.eval, astg_rl.learning, astg_rl.models, astg_rl.policies):
        for name in package.__all__:
            assert getattr(package, name) is not None, f"{package.__name__}.{name}"
        assert set(package.__all__) <= set(dir(package))
    with pytest.raises(AttributeError):
        astg_rl.models.no_such_name
    for registry in (GRAPH_LAYERS, REWARDS, SCENARIOS, BASELINES):
        for name in registry:
            assert not isinstance(registry[name], Lazy) and registry[name] is not None, name
    assert all(issubclass(GRAPH_LAYERS[name], GraphLayer) for name in GRAPH_LAYERS)
    for name, entry in MODELS.items():
        assert callable(entry.build), name
    for name, entry in ALGORITHMS.items():
        assert hasattr(entry.loss, "from_config"), name
    from astg_rl.envs.rewards import crowdnav_reward
    assert REWARDS["crowdnav"] is crowdnav_reward  # the module's own registration, not a second object


def test_a_registry_holds_lazy_entries_and_refills_after_a_failed_fill():
    registry = Registry({"dumps": Lazy("json:dumps")})
    assert "dumps" in registry and registry.pending("dumps") == "json:dumps"
    assert registry["dumps"] is json.dumps and registry.pending("dumps") is None
    failing = Registry(fill=("no_such_module_here",))
    with pytest.raises(ModuleNotFoundError):
        "x" in failing
    with pytest.raises(ModuleNotFoundError):  # tried again, not silently empty
        len(failing)
    with pytest.raises(ValueError, match="module:attribute"):
        Lazy("json.dumps")


def test_a_plugin_scenario_registered_before_the_first_read_is_kept():
    result = fresh("""
        from astg_rl.envs.registry import SCENARIOS, register_scenario

        @register_scenario
        class Mine:
            name = "circle_crossing"

        assert type(SCENARIOS["circle_crossing"]).__name__ == "Mine"
        assert "square_crossing" in SCENARIOS  # the shipped ones are there too
    """)
    assert heavy_loaded(result) == []


def test_gymnasium_finds_the_env_whichever_is_imported_first():
    after = fresh("""
        import importlib.util
        import astg_rl
        assert importlib.util.find_spec("gymnasium") is not None  # a look-up (TorchRL's) imports nothing
        import gymnasium
        assert astg_rl.GYM_ENV_ID in gymnasium.registry
    """)
    assert heavy_loaded(after) == ["gymnasium"]
    before = fresh("""
        import gymnasium
        import astg_rl
        assert astg_rl.GYM_ENV_ID in gymnasium.registry
    """)
    assert heavy_loaded(before) == ["gymnasium"]


def test_the_error_bench_times_each_case_and_checks_its_exit_code(tmp_path):
    from astg_rl.bench.errors import CASES, main, time_case

    argv, code = CASES["astg-train modle=astg"]
    assert len(time_case(argv, code, 1, str(tmp_path))) == 1
    with pytest.raises(RuntimeError, match="exit code 2, expected 0"):
        time_case(argv, 0, 1, str(tmp_path))
    assert main(["--runs", "0"]) == 2
