"""The evaluation suite over trained runs: same worlds for every method, every scenario in the tables."""

import json
import math
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from astg_rl.envs.config import load_env_config
from astg_rl.cli.eval import main as eval_main
from astg_rl.eval.published import published
from astg_rl.eval.suite import PAPER_SUITE, baseline_method, evaluate, record_episode, suite_column, trained_method
from astg_rl.eval.tables import beside_paper, grouped_table, one_row_per_method, outcomes_table
from astg_rl.config import CONFIG_DIR
from astg_rl.learning.train import train


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("runs") / "astg-smoke"
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=smoke", "model=astg", f"run_dir={run_dir}", "eval.episodes=0"])
    train(cfg, run_dir)
    return run_dir


@pytest.mark.slow
def test_two_methods_see_the_same_test_world(trained_run):
    base = load_env_config("train_mix")
    a = record_episode(trained_method(str(trained_run)), base, PAPER_SUITE[6], 5, seed=0)
    b = record_episode(baseline_method("orca"), base, PAPER_SUITE[6], 5, seed=0)
    for key in [("humans", "state"), ("humans", "goal"), ("robot", "state")]:
        assert torch.equal(a.get(key)[:, 0], b.get(key)[:, 0]), key
    assert ("attention", "social") in a.keys(True)  # the trained model's attention, for renders
    assert ("attention", "social") not in b.keys(True)


@pytest.mark.slow
def test_results_are_reproducible_bit_for_bit(trained_run):
    methods, base = [trained_method(str(trained_run))], load_env_config("train_mix")
    first = evaluate(methods, base, [PAPER_SUITE[0]], episodes=6, batch=3, seed=0)
    again = evaluate(methods, base, [PAPER_SUITE[0]], episodes=6, batch=6, seed=0)
    assert first == again


@pytest.mark.slow
def test_worker_processes_give_the_single_process_results(trained_run):
    methods = [trained_method(str(trained_run)), baseline_method("orca"), baseline_method("straight", 0.1)]
    base, scenarios = load_env_config("train_mix"), [PAPER_SUITE[0], PAPER_SUITE[7]]
    one = evaluate(methods, base, scenarios, episodes=4, batch=2, seed=0, workers=1)
    two = evaluate(methods, base, scenarios, episodes=4, batch=2, seed=0, workers=2)
    assert json.dumps(one) == json.dumps(two)  # NaN-aware: a metric with nothing to average is NaN
    assert list(two) == ["astg-smoke", "orca", "straight"]


@pytest.mark.slow
def test_ray_tasks_and_submitit_jobs_write_the_metrics_of_one_process(trained_run, tmp_path, monkeypatch, capsys):
    """astg-eval --backend ray (a local Ray of 2 CPUs) and --backend submitit (local processes here: no
    sbatch) write the metrics.json of one process, byte for byte; the workers start in another folder."""
    pytest.importorskip("ray")
    monkeypatch.chdir(tmp_path)
    args = [str(trained_run), "--baselines", "orca", "--scenarios", "5", "--episodes", "3", "--batch", "2",
            "--no-progress"]  # two jobs, one for each of the two workers
    written = {}
    for backend, extra in (("one", ["--workers", "1"]), ("ray", ["--backend", "ray", "--workers", "2"]),
                           ("submitit", ["--backend", "submitit", "--workers", "2"])):
        out = tmp_path / backend
        assert eval_main([*args, *extra, "--out", str(out)]) == 0
        written[backend] = (out / "metrics.json").read_bytes()
    assert written["ray"] == written["one"] and written["submitit"] == written["one"]
    assert any((tmp_path / "submitit" / "submitit").glob("*_result.pkl"))  # submitit's own record of its jobs


@pytest.mark.parametrize("args,line", [
    (["--ray-address", "h:6379"], "astg-eval: --ray-address: only with --backend ray"),
    (["--backend", "ray", "--ray-address", "127.0.0.1:1"],
     "astg-eval: --ray-address: no Ray cluster answers at '127.0.0.1:1' (Connection refused)"),
    (["--backend", "submitit", "--timeout-min", "0"], "astg-eval: --timeout-min: must be >= 1, got 0"),
    (["--slurm-partition", "cpu"], "astg-eval: --slurm-partition: only with --backend submitit"),
])
def test_a_backend_flag_out_of_place_is_one_line(args, line, tmp_path, capsys):
    assert eval_main(["--baselines", "orca", "--episodes", "1", "--out", str(tmp_path / "o"), *args]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [line]
    assert not (tmp_path / "o").exists()


def test_a_run_from_other_world_physics_is_refused(trained_run):
    from astg_rl.envs.config import ConfigError

    base = load_env_config("train_mix", {"robot.radius": 0.4})
    with pytest.raises(ConfigError, match="trained with env.robot"):
        evaluate([trained_method(str(trained_run))], base, [PAPER_SUITE[0]], episodes=2, batch=2, seed=0)


@pytest.mark.slow
def test_the_cli_evaluates_a_trained_run_on_every_scenario(trained_run, tmp_path, capsys):
    out = tmp_path / "eval"
    assert eval_main([str(trained_run), "--episodes", "2", "--batch", "2", "--out", str(out), "--no-progress",
                      "--workers", "1",
                      "--render", "1", "--render-scenario", "CO"]) == 0
    printed = capsys.readouterr().out
    data = json.loads((out / "metrics.json").read_text())
    assert set(data["results"]) == {"astg-smoke", "orca", "straight"}
    labels = [s.label for s in PAPER_SUITE]
    for method in data["results"].values():
        assert list(method) == labels
    table1, table2 = (out / "table1.md").read_text(), (out / "table2.md").read_text()
    for label in ["5", "10", "15", "5+2", "5+4", "5+8"]:
        assert f"Disc. {label} " in table1 and f"t_weighted.nav {label} " in table1
    for label in ["DS", "RO", "CO"]:
        assert f"t_succ.nav {label} " in table2
    assert "| astg-smoke |" in printed
    for name in ["episode1_CO.png", "episode1_CO_astg-smoke.gif", "episode1_CO_orca.gif"]:
        assert (out / name).stat().st_size > 1000, name


def test_published_numbers_are_the_specs():
    paper = published()
    assert paper["ASTG (paper)"]["5"] == {"discomfort": 0.01, "t_succ": 11.40, "t_weighted": 11.45}
    assert paper["SARL (paper)"]["CO"]["t_weighted"] == 13.21
    assert paper["RGL (paper)"]["5+8"]["discomfort"] == 0.57
    table = grouped_table(paper, ["DS", "RO", "CO"])
    assert "| SG-DQN (paper) | 0.07 | 0.07 | 0.06 | 10.96 |" in table


def test_runs_acting_otherwise_than_trained_fold_over_seeds_under_their_own_name():
    """astg-eval --query-env names rows "<run> (query_env)": their seeds fold into one row of their own,
    apart from the runs as trained, and both sit above the paper's row of their method."""
    row = {"5": {"success": 1.0, "t_weighted": 11.0}}
    results = {name: row for name in ("sarl-s0", "sarl-s1", "sarl-s0 (query_env)", "sarl-s1 (query_env)", "rgl-s0")}
    ours = one_row_per_method(results)
    assert list(ours) == ["sarl (2 seeds)", "sarl (query_env) (2 seeds)", "rgl-s0"]
    assert list(beside_paper(ours, {"SARL (paper)": row}))[:3] == ["sarl (2 seeds)", "SARL (paper)",
                                                                  "sarl (query_env) (2 seeds)"]


def test_each_method_sits_above_its_paper_row():
    """Seeds fold into one row where the first seed stood, and each method's "(paper)" row follows it."""
    one = {"5": {"success": 1.0}}
    results = {"astg-s0": one, "astg-s1": one, "astg_spatial-s0": one, "sarl-s0": one, "sarl-s1": one,
               "sgdqn-s0": one, "orca": one}
    ours = one_row_per_method(results)
    assert list(ours) == ["astg (2 seeds)", "astg_spatial-s0", "sarl (2 seeds)", "sgdqn-s0", "orca"]
    shown = beside_paper(ours, published())
    assert list(shown) == ["astg (2 seeds)", "ASTG (paper)", "astg_spatial-s0", "sarl (2 seeds)", "SARL (paper)",
                           "sgdqn-s0", "SG-DQN (paper)", "orca", "RGL (paper)"]


@pytest.mark.slow
def test_runs_of_several_seeds_get_one_mean_and_std_row(trained_run, tmp_path, capsys):
    """Run folders <method>-s<seed> are summarized as "<method> (n seeds)", mean ± sample std over
    seeds, in the paper-layout tables; every seed's own numbers stay in metrics.json."""
    import shutil
    import statistics

    from astg_rl.checkpoint import load_checkpoint, save_checkpoint

    for seed, scale in ((0, 1.0), (1, 0.5)):  # two "seeds": the same run with its weights scaled
        folder = tmp_path / f"astgx-s{seed}"
        shutil.copytree(trained_run, folder)
        state = load_checkpoint(folder / "best.pt")
        state["model"] = {k: v * scale if v.is_floating_point() else v for k, v in state["model"].items()}
        save_checkpoint(folder / "best.pt", state)
    out = tmp_path / "eval"
    assert eval_main([str(tmp_path / "astgx-s0"), str(tmp_path / "astgx-s1"), "--no-baselines", "--scenarios", "5",
                      "--episodes", "6", "--batch", "3", "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    saved = json.loads((out / "metrics.json").read_text())
    per_seed = [saved["results"][f"astgx-s{s}"]["5"]["discomfort"] for s in (0, 1)]  # defined even with no success
    mean, std = saved["over_seeds"]["astgx (2 seeds)"]["5"]["discomfort"]
    assert mean == pytest.approx(statistics.fmean(per_seed)) and std == pytest.approx(statistics.stdev(per_seed))
    table = (out / "table1.md").read_text()
    assert "| astgx (2 seeds) | " in table and f"{mean:.2f} ± {std:.2f}" in table
    assert "astgx-s0" not in table and "astgx-s1" in (out / "all_metrics_5.md").read_text()
    rates = [saved["over_seeds"]["astgx (2 seeds)"]["5"][key] for key in ("success", "collision", "timeout")]
    cell = " / ".join(f"{m:.2f}" if math.isnan(s) else f"{m:.2f} ± {s:.2f}" for m, s in rates)
    assert f"| astgx (2 seeds) | {cell} |" in (out / "outcomes.md").read_text()


@pytest.mark.slow
def test_a_killed_evaluation_resumes_from_its_finished_jobs(tmp_path, monkeypatch, capsys):
    """Each finished (method, scenario) job is kept in <out>/jobs; --resume reuses a job only when its
    key (weights, env, episodes, seed) is the same, and the report equals an uninterrupted one."""
    import astg_rl.eval.suite as suite

    args = ["--baselines", "orca", "straight", "--scenarios", "5", "RO", "--episodes", "3", "--batch", "3",
            "--workers", "1", "--no-progress"]
    assert eval_main([*args, "--out", str(tmp_path / "straight")]) == 0
    real, calls = suite._evaluate_one, []

    def dies_on_the_third_job(method, base, scenario, *rest, **kw):
        calls.append((method.name, scenario.label))
        if len(calls) == 3:
            raise KeyboardInterrupt  # the session ends mid-evaluation
        return real(method, base, scenario, *rest, **kw)

    monkeypatch.setattr(suite, "_evaluate_one", dies_on_the_third_job)
    assert eval_main([*args, "--out", str(tmp_path / "broken")]) == 130  # interrupted, in one line
    assert len(list((tmp_path / "broken" / "jobs").rglob("*.json"))) == 2
    calls.clear()
    monkeypatch.setattr(suite, "_evaluate_one", lambda *a, **kw: (calls.append(a[2].label), real(*a, **kw))[1])
    assert eval_main([*args, "--out", str(tmp_path / "broken"), "--resume"]) == 0
    assert calls == ["5", "RO"]  # only the jobs that had not finished (straight's two) ran again
    stored = {p.parent.name + "/" + p.stem: json.loads(p.read_text())["seconds"]
              for p in (tmp_path / "broken" / "jobs").rglob("*.json")}
    assert len(stored) == 4 and all(s > 0 for s in stored.values())  # each job keeps its own wall time
    cost = (tmp_path / "broken" / "cost.md").read_text()
    assert f"| orca | {(stored['orca/5'] + stored['orca/RO']) / 60:.1f} |" in cost and "| all | " in cost
    done = json.loads((tmp_path / "straight" / "metrics.json").read_text())["results"]
    assert json.loads((tmp_path / "broken" / "metrics.json").read_text())["results"] == done
    calls.clear()
    assert eval_main([*args[:-5], "--episodes", "2", "--batch", "3", "--workers", "1", "--no-progress",
                      "--out", str(tmp_path / "broken"), "--resume"]) == 0
    assert len(calls) == 4  # another number of episodes is another job: nothing reused


def test_the_cost_table_sums_known_job_times_and_marks_unknown_ones(tmp_path):
    """cost.md: minutes of one core per method from the stored job times; a job stored without a time
    (older code), unreadable, or absent is unknown, never counted as zero."""
    from astg_rl.cli.eval import cost_table
    from astg_rl.eval.job_cache import JobCache

    cache = JobCache(tmp_path)
    cache.put("astg+x", "5", {"k": 1}, {"success": 1.0}, 90.0)  # stored under a sanitised folder name
    cache.put("astg+x", "RO", {"k": 2}, {"success": 1.0}, 30.0)
    cache.put("orca", "5", {"k": 3}, {"success": 0.5})  # no time, as the older code stored jobs
    cache.path("orca", "RO").write_text("{not json")
    assert cache.seconds("astg+x", "5") == 90.0 and cache.seconds("orca", "5") is None
    assert cache.seconds("orca", "RO") is None and cache.seconds("straight", "5") is None
    table = cost_table({name: [cache.seconds(name, label) for label in ("5", "RO")] for name in ("astg+x", "orca")})
    assert table.splitlines()[2:] == ["| astg+x | 2.0 |", "| orca | – |", "| all | 2.0 (+ 2 jobs of unknown time) |"]


@pytest.mark.slow
def test_a_failing_job_among_workers_keeps_the_others(trained_run, tmp_path):
    """With worker processes, a job that fails is raised only after the other jobs have finished and
    been kept, so --resume loses nothing but the failed job."""
    import shutil

    from astg_rl.eval.job_cache import JobCache

    doomed = tmp_path / "doomed"
    shutil.copytree(trained_run, doomed)
    methods = [baseline_method("straight"), trained_method(str(doomed))]
    (doomed / "best.pt").unlink()  # the workers rebuild the method from its folder: that job fails
    (doomed / "last.pt").unlink(missing_ok=True)
    cache = JobCache(tmp_path / "jobs")
    with pytest.raises(Exception, match="no best.pt or last.pt"):
        evaluate(methods, load_env_config("train_mix"), [PAPER_SUITE[0], PAPER_SUITE[7]], episodes=2, batch=2,
                 seed=0, workers=2, cache=cache)
    kept = sorted(p.relative_to(tmp_path / "jobs").as_posix() for p in (tmp_path / "jobs").rglob("*.json"))
    assert kept == ["straight/5.json", "straight/RO.json"]


SHIPPED = sorted(p.parent for p in (Path(__file__).resolve().parents[1] / "checkpoints").glob("*/summary.json"))


@pytest.mark.slow
@pytest.mark.parametrize("folder", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_checkpoints_load_and_act_as_shipped(folder):
    """Every finished folder of checkpoints/ is what ships: best.pt bound to its config.yaml, the
    command that trained it, no resumable state or buffer; astg-eval's loader acts with it as is."""
    from omegaconf import OmegaConf

    from astg_rl.checkpoint import load_checkpoint

    assert sorted(p.name for p in folder.iterdir()) == ["best.pt", "command.txt", "config.yaml", "log.csv",
                                                       "summary.json", "train.out"]
    assert (folder / "best.pt").stat().st_size < 5_000_000
    config = OmegaConf.to_container(OmegaConf.load(folder / "config.yaml"))
    assert load_checkpoint(folder / "best.pt", expect=config)["config"]["model"] == config["model"]
    assert (folder / "command.txt").read_text().startswith(f"astg-train experiment=fast model={config['model']['name']} ")
    metrics = evaluate([trained_method(str(folder))], load_env_config("train_mix"), [PAPER_SUITE[0]], episodes=2,
                       batch=2, seed=0)[folder.name]["5"]
    assert metrics["success"] + metrics["collision"] + metrics["timeout"] == pytest.approx(1.0)


REPO = Path(__file__).resolve().parents[1]
PAPER_RUNS = sorted(p.parent for p in (REPO / "checkpoints" / "paper").glob("*/summary.json"))


@pytest.mark.slow
@pytest.mark.parametrize("results,runs", [
    ("fast", SHIPPED + sorted(p.parent for p in (REPO / "checkpoints" / "zoo").glob("*/summary.json"))),
    pytest.param("paper", PAPER_RUNS, marks=pytest.mark.skipif(not PAPER_RUNS, reason="no paper run has finished")),
], ids=["fast", "paper"])
def test_the_result_tables_are_those_of_the_shipped_checkpoints(results, runs):
    """results/fast (the README's tables, from launch/tables.sh) holds, for every shipped policy (the
    fast-schedule ten and CrowdNav's models of checkpoints/zoo), and results/paper (docs/results.md's
    first tables, from launch/paper_tables.sh) for every paper-protocol run trained to the end, with both
    baselines on every scenario of the suite, a 1000-episode job whose key is what astg-eval computes
    today from the shipped weights: a retrained checkpoint, a paper run finished but not evaluated, or a
    change of the evaluation's code version left unevaluated fails here, and metrics.json reports
    exactly those jobs."""
    from astg_rl.eval.job_cache import JobCache
    from astg_rl.eval.suite import job_key

    folder = REPO / "results" / results
    script = "launch/tables.sh" if results == "fast" else "launch/paper_tables.sh"
    assert (folder / "metrics.json").is_file(), f"results/{results} is not there: run bash {script}"
    cache, base = JobCache(folder / "jobs"), load_env_config("train_mix")
    report = json.loads((folder / "metrics.json").read_text())
    methods = [trained_method(str(run)) for run in runs] + [baseline_method(n) for n in ("orca", "straight")]
    assert report["episodes"] == 1000 and sorted(report["results"]) == sorted(m.name for m in methods)
    columns = [suite_column(label) for label in report["scenarios"]]  # the paper's nine, and 20 once it has run
    assert [c.label for c in columns[:len(PAPER_SUITE)]] == [s.label for s in PAPER_SUITE]
    for method in methods:
        for scenario in columns:
            found = cache.get(method.name, scenario.label, job_key(method, base, scenario, 1000, 0, 0.9))
            assert found is not None, f"{method.name} on {scenario.label}: no job for the shipped weights"
            reported = report["results"][method.name][scenario.label]
            assert all(reported[k] == found[k] or (reported[k] is None and math.isnan(found[k])) for k in found)
    # and the tables are today's report of those jobs: seeds folded, each paper row under its method
    results = {name: {label: {k: math.nan if v is None else v for k, v in row.items()} for label, row in rows.items()}
               for name, rows in report["results"].items()}
    ours = one_row_per_method(results)
    shown = beside_paper(ours, published())
    labels = [c.label for c in columns]
    table1 = [c.label for c in columns if c.group in ("dynamic", "static")]
    table2 = [c.label for c in columns if c.group == "complex"]
    assert (folder / "table1.md").read_text() == grouped_table(shown, table1) + "\n"
    assert (folder / "table2.md").read_text() == grouped_table(shown, table2) + "\n"
    assert (folder / "outcomes.md").read_text() == outcomes_table(ours, labels) + "\n"


@pytest.mark.skipif(not PAPER_RUNS, reason="no paper run has finished")
def test_the_query_env_column_is_that_of_the_finished_paper_runs():
    """results/paper/query_env (launch/paper_tables.sh) holds, for every paper-protocol run trained to the
    end, the 5-human column acted with CrowdNav's query_env: a 1000-episode job named "<run> (query_env)"
    whose key is what astg-eval --query-env computes today from the shipped weights, and metrics.json
    reports exactly those jobs (a run finished but not evaluated so, or a stale job, fails here)."""
    from astg_rl.eval.job_cache import JobCache
    from astg_rl.eval.suite import job_key

    folder = REPO / "results" / "paper" / "query_env"
    assert (folder / "metrics.json").is_file(), "results/paper/query_env is not there: run bash launch/paper_tables.sh"
    cache, base, scenario = JobCache(folder / "jobs"), load_env_config("train_mix"), PAPER_SUITE[0]
    report = json.loads((folder / "metrics.json").read_text())
    methods = [trained_method(str(run), query_env=True) for run in PAPER_RUNS]
    assert all(m.name == f"{run.name} (query_env)" for m, run in zip(methods, PAPER_RUNS))  # trained without it
    assert report["episodes"] == 1000 and sorted(report["results"]) == sorted(m.name for m in methods)
    for method in methods:
        found = cache.get(method.name, scenario.label, job_key(method, base, scenario, 1000, 0, 0.9))
        assert found is not None, f"{method.name} on {scenario.label}: no job for the shipped weights"
        assert list(report["results"][method.name]) == [scenario.label]
        reported = report["results"][method.name][scenario.label]
        assert all(reported[k] == found[k] or (reported[k] is None and math.isnan(found[k])) for k in found)


def test_the_figures_draw_seed_means_and_paper_rows(tmp_path):
    """curves.png and outcomes.png take the report's rows: (mean, std) pairs (NaN std for one seed with a
    value, pairs read back from metrics.json as lists), plain numbers, and paper rows without success."""
    from astg_rl.eval.plots import plot_curves, plot_outcomes

    labels = [s.label for s in PAPER_SUITE]
    seeds = {label: {"success": (0.9, 0.05), "collision": [0.1, None], "timeout": (0.0, math.nan),
                     "discomfort": (0.02, 0.01), "t_weighted": (12.0, 0.5)} for label in labels}
    single = {label: {"success": 0.8, "collision": 0.2, "timeout": 0.0, "discomfort": 0.1, "t_weighted": 14.0}
              for label in labels}
    ours = {"astg (3 seeds)": seeds, "rgl-s0": single}
    for path in (plot_curves(beside_paper(ours, published()), str(tmp_path / "curves.png")),
                 plot_outcomes(ours, labels, str(tmp_path / "outcomes.png"))):
        assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and Path(path).stat().st_size > 10_000


def test_an_edited_or_incomplete_job_file_is_run_again_not_trusted(tmp_path):
    """Issue #19 item 4: a job file carries a digest of its key and metrics; one whose numbers were
    edited, or without metrics (which crashed), is treated as absent."""
    import json

    from astg_rl.eval.job_cache import JobCache

    cache = JobCache(tmp_path)
    cache.put("astg", "5", {"k": 1}, {"success": 0.9, "t_weighted": float("nan")}, 10.0)
    assert cache.get("astg", "5", {"k": 1})["success"] == 0.9
    path = cache.path("astg", "5")
    saved = json.loads(path.read_text())
    path.write_text(json.dumps({**saved, "metrics": {**saved["metrics"], "success": 1.0}}))
    assert cache.get("astg", "5", {"k": 1}) is None
    path.write_text(json.dumps({k: v for k, v in saved.items() if k != "metrics"}))
    assert cache.get("astg", "5", {"k": 1}) is None
    path.write_text(json.dumps(saved))
    assert cache.get("astg", "5", {"k": 1})["success"] == 0.9


def test_crowdnav_tables_put_each_model_beside_the_sarl_papers_row():
    """launch/zoo_tables.sh's table: every one of our runs is followed by the SARL paper's row of the same
    model (lstm_rl-s0 by LSTM-RL, whatever the spelling; om_sarl-s0 by LM-SARL, the paper's name for SARL with
    the local map), the paper's other rows come last, and the visible
    setting has a discomfort column where the invisible one has none."""
    from astg_rl.eval.published import crowdnav_published
    from astg_rl.eval.tables import CROWDNAV_COLUMNS, beside_paper, metrics_table

    ours = {name: {"success": 0.9, "collision": 0.1, "t_succ": 11.0, "discounted_return": 0.3, "discomfort": 0.05}
            for name in ("cadrl-s0", "lstm_rl-s0", "om_sarl-s0", "sarl-s0", "orca")}
    rows = list(beside_paper(ours, crowdnav_published("invisible")))
    assert rows == ["cadrl-s0", "CADRL (CRI paper)", "lstm_rl-s0", "LSTM-RL (CRI paper)", "om_sarl-s0",
                    "LM-SARL (CRI paper)", "sarl-s0", "SARL (CRI paper)", "orca", "ORCA (CRI paper)"]
    visible = metrics_table(crowdnav_published("visible"), CROWDNAV_COLUMNS).splitlines()
    assert visible[2] == "| ORCA (CRI paper) | 0.99 | 0.00 | 12.29 | 0.284 | 0.00 |"
    assert metrics_table(crowdnav_published("invisible"), CROWDNAV_COLUMNS).splitlines()[2].endswith("| 0.054 | – |")


@pytest.mark.parametrize("method,label", [("astg-s1", "RO"), ("orca", "5"), ("sgdqn-s0", "15")])
def test_the_committed_suite_jobs_are_found_by_todays_job_keys(method, label):
    """results/fast/jobs holds the suite's finished jobs: an env key added since (robot.visible,
    human.policy, ...) at the value those jobs ran with must leave their keys as they were, or every
    `launch/tables.sh --resume` would run the whole suite again."""
    from astg_rl.eval.job_cache import JobCache
    from astg_rl.eval.suite import job_key

    repo = Path(__file__).resolve().parents[1]
    chosen = baseline_method(method) if method == "orca" else trained_method(str(repo / "checkpoints" / method))
    scenario = next(s for s in PAPER_SUITE if s.label == label)
    gamma = 0.9 if chosen.gamma is None else chosen.gamma
    key = job_key(chosen, load_env_config("train_mix"), scenario, 1000, 0, gamma)
    assert JobCache(repo / "results" / "fast" / "jobs").get(chosen.name, label, key) is not None


ZOO = sorted(p.parent for folder in ("zoo", "visible")
             for p in (Path(__file__).resolve().parents[1] / "checkpoints" / folder).glob("*/summary.json"))


@pytest.mark.slow
@pytest.mark.parametrize("folder", ZOO, ids=[f"{p.parent.name}/{p.name}" for p in ZOO])
def test_the_shipped_zoo_runs_load_and_act_in_their_own_world(folder):
    """launch/zoo.sh's finished folders (CrowdNav's other models; the visible-robot setting) ship as the
    fast-schedule ones do: best.pt bound to config.yaml, the command, the log, no resumable state; astg-eval
    acts with each in the world it was trained in (the visible robot's for checkpoints/visible)."""
    from omegaconf import OmegaConf

    from astg_rl.checkpoint import load_checkpoint

    names = {p.name for p in folder.iterdir()}
    assert {"best.pt", "command.txt", "config.yaml", "log.csv", "summary.json", "train.out"} <= names
    assert "last.pt" not in names and (folder / "best.pt").stat().st_size < 5_000_000
    config = OmegaConf.to_container(OmegaConf.load(folder / "config.yaml"))
    command = (folder / "command.txt").read_text().split()
    assert "experiment=fast" in command and f"model={config['model']['name']}" in command
    assert load_checkpoint(folder / "best.pt", expect=config)["config"]["model"] == config["model"]
    visible = bool(config["env"]["robot"].get("visible", False))
    assert visible == (folder.parent.name == "visible")
    base = load_env_config("train_mix", {"robot.visible": visible})
    metrics = evaluate([trained_method(str(folder))], base, [PAPER_SUITE[0]], episodes=2, batch=2, seed=0)
    assert metrics[folder.name]["5"]["success"] + metrics[folder.name]["5"]["collision"] + \
        metrics[folder.name]["5"]["timeout"] == pytest.approx(1.0)


@pytest.mark.slow
@pytest.mark.parametrize("folder", PAPER_RUNS, ids=[p.name for p in PAPER_RUNS])
def test_the_finished_paper_runs_ship_as_the_paper_protocol(folder):
    """A paper-protocol run trained to the end (launch/paper.sh, keep_last=false) ships its best.pt bound
    to config.yaml, the command that trained it (its model, in any order among the overrides, and no
    experiment preset: the SPEC schedule as it is, into this folder), its log, provenance (the commit and
    load of every piece) and summary; its resumable state is dropped; and astg-eval acts with it."""
    from omegaconf import OmegaConf

    from astg_rl.checkpoint import load_checkpoint

    names = {p.name for p in folder.iterdir() if not p.name.startswith(".")}
    assert names == {"best.pt", "command.txt", "config.yaml", "log.csv", "provenance.log", "summary.json", "train.out"}
    assert (folder / "best.pt").stat().st_size < 5_000_000
    config = OmegaConf.to_container(OmegaConf.load(folder / "config.yaml"))
    command = (folder / "command.txt").read_text().split()
    assert command[0] == "astg-train" and f"model={config['model']['name']}" in command and not any(
        c.startswith("experiment=") for c in command) and f"run_dir=checkpoints/paper/{folder.name}" in command
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):  # the model's SPEC schedule
        spec = OmegaConf.to_container(compose("train", overrides=[f"model={config['model']['name']}"]).algorithm)
    assert {k: spec[k] for k in config["algorithm"]} == config["algorithm"]
    assert json.loads((folder / "summary.json").read_text())["episodes"] == config["algorithm"]["rl_episodes"]
    assert "start episode=0 commit=" in (folder / "provenance.log").read_text().splitlines()[0]
    assert load_checkpoint(folder / "best.pt", expect=config)["config"]["model"] == config["model"]
    metrics = evaluate([trained_method(str(folder))], load_env_config("train_mix"), [PAPER_SUITE[0]], episodes=2,
                       batch=2, seed=0)[folder.name]["5"]
    assert metrics["success"] + metrics["collision"] + metrics["timeout"] == pytest.approx(1.0)


@pytest.mark.parametrize("setting,runs", [
    ("invisible", ["zoo/cadrl-s0", "zoo/lstm_rl-s0", "zoo/om_sarl-s0", "sarl-s0"]),
    ("visible", ["visible/astg-s0", "visible/sarl-s0"]),
])
def test_the_crowdnav_tables_are_those_of_the_shipped_zoo_checkpoints(setting, runs):
    """results/zoo and results/visible (launch/zoo_tables.sh; the README's CrowdNav table and
    docs/results.md) hold a 1000-episode job on 5 circle-crossing humans for each shipped run and the ORCA
    robot whose key is what astg-eval computes today (the visible ones with the robot visible), and
    crowdnav.md is today's table of those jobs beside the SARL paper's rows."""
    from astg_rl.eval.job_cache import JobCache
    from astg_rl.eval.published import crowdnav_published
    from astg_rl.eval.suite import job_key
    from astg_rl.eval.tables import CROWDNAV_COLUMNS, metrics_table

    repo = Path(__file__).resolve().parents[1]
    folder = repo / "results" / ("zoo" if setting == "invisible" else "visible")
    base = load_env_config("train_mix", {"robot.visible": setting == "visible"})
    methods = [trained_method(str(repo / "checkpoints" / run)) for run in runs] + [baseline_method("orca")]
    report = json.loads((folder / "metrics.json").read_text())["results"]
    assert sorted(report) == sorted(m.name for m in methods)
    scenario = next(s for s in PAPER_SUITE if s.label == "5")
    for method in methods:
        gamma = 0.9 if method.gamma is None else method.gamma
        found = JobCache(folder / "jobs").get(method.name, "5", job_key(method, base, scenario, 1000, 0, gamma))
        assert found is not None, f"{method.name}: no job for the shipped weights"
        assert found["episodes"] == 1000
    ours = {name: {k: math.nan if v is None else v for k, v in rows["5"].items()} for name, rows in report.items()}
    table = metrics_table(beside_paper(ours, crowdnav_published(setting)), CROWDNAV_COLUMNS)
    assert (folder / "crowdnav.md").read_text() == table + "\n"


def test_an_evaluation_into_a_used_folder_is_refused_continued_or_replaced_as_a_whole(tmp_path, capsys):
    """Issue #45 item 2: astg-eval into a used --out left the earlier evaluation's files (all_metrics_RO.md)
    beside the new ones without a word. Now it refuses in one line, touching nothing; --resume continues
    it (the tables of scenarios it did not run go); --replace deletes the earlier results first."""
    out = tmp_path / "eval"
    args = ["--baselines", "straight", "--episodes", "2", "--workers", "1", "--no-progress", "--out", str(out)]
    assert eval_main([*args, "--scenarios", "5"]) == 0
    (out / "notes.txt").write_text("mine")  # a file of the user's own: no evaluation's result
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert eval_main([*args, "--scenarios", "10"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "holds an earlier evaluation (all_metrics_5.md" in err, err
    assert "--resume continues it, --replace deletes its results first" in err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert eval_main([*args, "--scenarios", "10", "--resume"]) == 0
    assert sorted(p.name for p in out.glob("all_metrics_*.md")) == ["all_metrics_10.md"]
    assert sorted(p.name for p in (out / "jobs" / "straight").iterdir()) == ["10.json", "5.json"]  # kept: reusable
    assert eval_main([*args, "--scenarios", "5", "--replace"]) == 0
    assert sorted(p.name for p in out.glob("all_metrics_*.md")) == ["all_metrics_5.md"]
    assert sorted(p.name for p in (out / "jobs" / "straight").iterdir()) == ["5.json"]
    assert json.loads((out / "metrics.json").read_text())["scenarios"] == ["5"]
    assert (out / "notes.txt").read_text() == "mine"
    capsys.readouterr()
    assert eval_main([*args, "--replace", "--resume"]) == 2
    assert "--replace: drop it or --resume, not both" in capsys.readouterr().err


def test_astg_eval_help_is_a_short_usage_with_examples_that_parse(capsys):
    """Issue #45 item 4: astg-eval --help leads with a short usage and examples, the options after them;
    every example is a command astg-eval's parser takes."""
    import shlex

    from astg_rl.cli.eval import build_parser

    with pytest.raises(SystemExit) as done:
        eval_main(["--help"])
    assert done.value.code == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("usage: astg-eval [RUN ...]") and len(lines[0]) <= 120
    examples = lines[lines.index("Examples:") + 1:lines.index("positional arguments:") - 1]
    assert len(examples) >= 5 and lines.index("Examples:") < 5
    for line in examples:
        words = shlex.split(line.split("#")[0])
        assert words[0] == "astg-eval"
        build_parser().parse_args(words[1:])  # an unknown option would exit 2


@pytest.mark.parametrize("method", ["astg-s0", "sarl-s0", "rgl-s0", "sgdqn-s0", "orca"])
def test_the_density_cost_jobs_are_those_of_the_shipped_runs(method):
    """results/density_cost (launch/density_cost.sh, quoted in docs/performance.md) holds each method's
    5- and 20-human jobs of 200 worlds under the keys astg-eval computes today from the shipped weights,
    and job_cost.md is made of those jobs' seconds."""
    from astg_rl.eval.job_cache import JobCache
    from astg_rl.eval.suite import job_key

    repo = Path(__file__).resolve().parents[1]
    out = repo / "results" / "density_cost"
    chosen = baseline_method(method) if method == "orca" else trained_method(str(repo / "checkpoints" / method))
    gamma, cache = 0.9 if chosen.gamma is None else chosen.gamma, JobCache(out / "jobs")
    seconds = []
    for label in ("5", "20"):
        key = job_key(chosen, load_env_config("train_mix"), suite_column(label), 200, 0, gamma)
        assert cache.get(chosen.name, label, key) is not None, f"{method} on {label}: no job for the shipped weights"
        seconds.append(cache.seconds(chosen.name, label))
    row = f"| {method} | {seconds[0]:.1f} | {seconds[1]:.1f} | {seconds[1] / seconds[0]:.2f}x |"
    assert row in (out / "job_cost.md").read_text()
