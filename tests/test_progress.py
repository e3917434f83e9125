"""Time to quality (astg-progress): validations read from a run's log.csv against wall-clock minutes."""

from pathlib import Path

import pytest

from astg_rl.cli.progress import main as progress_main
from astg_rl.config import ConfigError
from astg_rl.eval.progress import best_validation, first_reaching, read_best_rule, read_validations

ROWS = [  # step, key, value, wall_s: two validations among training rows
    (0, "train/il_loss", 0.02, 30.0),
    (100, "train/episodes", 100, 300.0),
    (100, "eval/val_success", 0.9, 330.0), (100, "eval/val_t_weighted", 13.0, 330.0),
    (200, "eval/val_success", 1.0, 660.0), (200, "eval/val_t_weighted", 11.4, 660.0),
]


def write_log(folder: Path, rows=ROWS) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["step,key,value,wall_s"] + [",".join(map(str, r)) for r in rows]
    (folder / "log.csv").write_text("\n".join(lines) + "\n")
    return folder


def test_validations_are_read_with_their_minutes(tmp_path):
    vals = read_validations(write_log(tmp_path / "run"))
    assert [(v.episode, v.minute, v.success, v.t_weighted) for v in vals] == [(100, 5.5, 0.9, 13.0),
                                                                             (200, 11.0, 1.0, 11.4)]
    assert first_reaching(vals, 0.99, 11.45).episode == 200
    assert first_reaching(vals, 0.99, 11.0) is None


def test_the_cli_prints_when_the_target_is_met_and_draws_the_curves(tmp_path, capsys):
    run = write_log(tmp_path / "fast")
    out = tmp_path / "fig" / "ttq.png"
    assert progress_main([str(run), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "fast: first meets success >= 0.99 and t_weighted <= 11.45 s at episode 200, minute 11.0" in text
    assert "| 100 | 5.5 | 0.90 | 13.00 |" in text
    assert out.read_bytes()[:4] == b"\x89PNG"
    out.write_bytes(b"old")
    assert progress_main([str(run), "--out", str(out)]) == 0  # an existing figure is redrawn (reruns)
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert progress_main([str(run), "--minutes", "10"]) == 0
    assert "never meets" in capsys.readouterr().out  # the second validation is past minute 10


def test_a_folder_without_a_log_is_one_line(tmp_path, capsys):
    assert progress_main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == f"astg-progress: run {str(tmp_path)!r}: no log.csv in it"
    (tmp_path / "log.csv").write_text("step,key,value,wall_s\nabc,eval/val_success,x,1\n")
    with pytest.raises(ConfigError, match="log.csv is not a training log"):
        read_validations(tmp_path)


def test_the_summary_row_picks_the_best_validation_as_the_trainer_does(tmp_path, capsys):
    """--summary: the best validation by success, then the discounted return (as best.pt is kept),
    the last one, and the run's own test from summary.json."""
    rows = ROWS + [(100, "eval/val_discounted_return", 0.2, 330.0), (200, "eval/val_discounted_return", 0.1, 660.0),
                   (300, "eval/val_success", 1.0, 990.0), (300, "eval/val_t_weighted", 12.0, 990.0),
                   (300, "eval/val_discounted_return", 0.3, 990.0)]
    run = write_log(tmp_path / "run", rows)
    (run / "summary.json").write_text('{"test": {"episodes": 200, "success": 0.97, "collision": 0.03, '
                                      '"timeout": 0.0, "t_weighted": null}}')
    assert progress_main([str(run), "--summary"]) == 0
    line = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| run |")][-1]
    assert line == "| run | 300 | 16.5 | 1.00 / 12.00 (300, 16.5) | 1.00 / 12.00 | 0.97 / 0.03 / 0.00, – (200) |"


def test_runs_sharing_a_folder_name_need_their_own_labels(tmp_path, capsys):
    """Two folders both named rgl-s0 (shipped and candidate) would give one row: refused, naming it."""
    a, b = write_log(tmp_path / "a" / "rgl-s0"), write_log(tmp_path / "b" / "rgl-s0")
    assert progress_main([str(a), str(b), "--summary"]) == 2
    assert "runs share the label(s) ['rgl-s0']" in capsys.readouterr().err
    assert progress_main([str(a), str(b), "--summary", "--labels", "shipped", "candidate"]) == 0
    text = capsys.readouterr().out
    assert "| shipped |" in text and "| candidate |" in text


def test_the_summary_of_a_run_in_flight_shows_how_far_it_got(tmp_path, capsys):
    """A run between validations (or before its first) reports its latest RL episode and minute."""
    early = write_log(tmp_path / "early", [(0, "train/il_loss", 0.02, 30.0), (40, "train/episodes", 40, 120.0)])
    between = write_log(tmp_path / "between", ROWS + [(250, "train/episodes", 250, 900.0)])
    imitating = write_log(tmp_path / "imitating", [(0, "train/il_loss", 0.02, 30.0)])
    assert progress_main([str(early), str(between), str(imitating), "--summary"]) == 0
    rows = {r.split(" | ")[0][2:]: r for r in capsys.readouterr().out.splitlines() if r.startswith("| ")}
    assert rows["early"] == "| early | 40 | 2.0 | – | – | – |"
    assert rows["between"].startswith("| between | 250 | 15.0 | 1.00 / 11.40 (200, 11.0) | 1.00 / 11.40 |")
    assert rows["imitating"] == "| imitating | – | – | – | – | – |"


def test_the_summary_says_the_load_each_piece_of_a_run_started_under(tmp_path, capsys):
    """Issue #18 reports a run's wall time with the load it ran under: with a provenance.log (one line per
    start and resume, load=<1-min load>/<cores>) the summary says how many pieces and their load range;
    a run without one shows –, and a provenance line with no load is one line naming the run."""
    resumed, once, shipped = (write_log(tmp_path / n) for n in ("resumed", "once", "shipped"))
    (resumed / "provenance.log").write_text(
        "2026-12-17T13:11:57Z start episode=0 commit=abc torch=2.13.0+cpu load=0.85/2\n"
        "2026-12-17T16:17:36Z resume episode=1310 commit=def+dirty src=9fc torch=2.13.0+cpu load=1.53/2\n"
        "2026-12-17T19:28:47Z resume episode=3826 commit=123 src=e60 torch=2.13.0+cpu load=1.65/2\n")
    (once / "provenance.log").write_text("2026-12-17T13:11:57Z start episode=0 commit=abc torch=2.13.0+cpu load=0.07/16\n")
    assert progress_main([str(resumed), str(once), str(shipped), "--summary"]) == 0
    rows = {r.split(" | ")[0][2:]: r for r in capsys.readouterr().out.splitlines() if r.startswith("| ")}
    assert rows["run"].endswith("| pieces, load at their starts / cores |")
    assert rows["resumed"].endswith("| 3, 0.85–1.65 / 2 |") and rows["once"].endswith("| 1, 0.07 / 16 |")
    assert rows["shipped"].endswith("| – | – |")  # no test, no provenance
    assert progress_main([str(shipped), "--summary"]) == 0  # no run with a provenance: no column
    assert "pieces" not in capsys.readouterr().out
    (once / "provenance.log").write_text("2026-12-17T13:11:57Z start episode=0 commit=abc\n")
    assert progress_main([str(once), "--summary"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"astg-progress: run {str(once)!r}: provenance.log line") and err.count("\n") == 1


def test_learning_curves_of_several_runs_against_episodes(tmp_path, capsys, monkeypatch):
    """Issue #22: curves against RL episodes (validation success, collision, timeout, t_weighted, return,
    and the training loss), several runs on one figure; a run that lacks a series draws none for it."""
    import astg_rl.eval.progress as progress

    rows = [*ROWS, (100, "train/loss", 0.004, 300.0), (200, "train/episodes", 200, 600.0),
            (200, "train/loss", 0.002, 600.0), (100, "eval/val_collision", 0.05, 330.0),
            (200, "eval/val_collision", 0.0, 660.0), (0, "train/loss", 9.0, 10.0), (100, "train/loss", 0.003, 310.0)]
    a, b = write_log(tmp_path / "a", rows), write_log(tmp_path / "b")
    series = progress.read_series(a, ["train/loss", "eval/val_collision", "eval/val_timeout"])
    # one value per step: the later row of a step wins (a resumed log's repeated round)
    assert series == {"train/loss": [(0, 9.0), (100, 0.003), (200, 0.002)],
                      "eval/val_collision": [(100, 0.05), (200, 0.0)], "eval/val_timeout": []}
    drawn = {}
    real = progress.plot_learning_curves
    monkeypatch.setattr("astg_rl.cli.progress.plot_learning_curves",
                        lambda runs, path: drawn.update(runs) or real(runs, path))
    out = tmp_path / "curves.png"
    assert progress_main([str(a), str(b), "--curves", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG" and f"written {out}" in capsys.readouterr().out
    assert set(drawn) == {"a", "b"} and drawn["b"]["eval/val_success"] == [(100, 0.9), (200, 1.0)]
    assert drawn["b"]["eval/val_collision"] == [] and len(drawn["a"]["train/loss"]) == 3


def test_write_puts_the_printed_table_in_a_file_whole_or_not_at_all(tmp_path, capsys, monkeypatch):
    """--write MD: the file holds exactly what stdout would show; if the table cannot be made, an
    existing file is left as it was (no truncated table behind a failed run of the script)."""
    run = write_log(tmp_path / "fast")
    assert progress_main([str(run), "--summary"]) == 0
    printed = capsys.readouterr().out
    table = tmp_path / "out" / "training.md"
    assert progress_main([str(run), "--summary", "--write", str(table)]) == 0
    assert capsys.readouterr().out == f"written {table}\n"
    assert table.read_text() == printed
    assert progress_main([str(run), "--write", str(table)]) == 0  # the per-validation table, rewritten
    assert "| 200 | 11.0 | 1.00 | 11.40 |" in table.read_text() and "written" not in table.read_text()

    import astg_rl.cli.progress as progress

    def broken(*args, **kwargs):
        raise RuntimeError("disk gone")
    table.write_text("the old table\n")
    monkeypatch.setattr(progress.Path, "write_text", broken)
    assert progress_main([str(run), "--summary", "--write", str(table)]) == 2
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert err.startswith("astg-progress: ") and str(table) in err and err.count("\n") == 1
    assert table.read_text() == "the old table\n"
    assert [p.name for p in table.parent.iterdir()] == ["training.md"]  # no temporary file left behind


def test_the_seeds_of_a_method_share_a_colour_and_differ_in_line():
    """The paper's curves hold ten runs: each method one colour (an in-progress label included), each of
    its seeds its own line style in seed order, and two methods never one colour."""
    from astg_rl.eval.progress import curve_styles

    styles = curve_styles(["astg-s0", "astg_spatial-s0 (in progress)", "sarl-s1", "sarl-s0", "rgl-s0",
                           "sarl-s2 (in progress)", "astg-s2"])
    assert styles["sarl-s0"][0] == styles["sarl-s1"][0] == styles["sarl-s2 (in progress)"][0]
    assert [styles[f"sarl-s{i}" + (" (in progress)" if i == 2 else "")][1] for i in range(3)] == ["-", "--", ":"]
    assert styles["astg-s0"][1] == "-" and styles["astg-s2"][1] == "--" and styles["astg-s0"][0] == styles["astg-s2"][0]
    colours = {styles[label][0] for label in ("astg-s0", "astg_spatial-s0 (in progress)", "sarl-s0", "rgl-s0")}
    assert len(colours) == 4


def test_a_sweep_folder_stands_for_its_runs_and_its_own_files_are_passed_over(tmp_path, capsys):
    """Issue #45: `astg-progress runs/sweep/*` failed on the sweep's multirun.yaml; a sweep's folder is
    now its run folders, and the files a sweep keeps beside them are passed over."""
    sweep = tmp_path / "sweep"
    write_log(sweep / "astg-s0")
    write_log(sweep / "sarl-s0")
    (sweep / "multirun.yaml").write_text("hydra: {}\n")
    (sweep / ".failed").mkdir()
    for args in ([str(sweep)], [str(p) for p in sorted(sweep.iterdir())]):
        assert progress_main([*args, "--summary"]) == 0
        rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")][1:]  # past the header
        assert [row.split(" | ")[0] for row in rows] == ["| astg-s0", "| sarl-s0"]
    assert progress_main([str(tmp_path / "elsewhere.yaml")]) == 2  # a file outside a sweep is no run


def test_each_validated_world_is_shown_and_best_pt_follows_the_runs_own_rule(tmp_path, capsys):
    """A run validated on its training world and on the suite's 15-human column (algorithm.val_scenarios):
    the table has a column per world, and the two best.pt rules pick different validations here: the
    training world's best (episode 100) against the best worst case (episode 200)."""
    rows = [(100, "eval/val_success", 0.9, 60.0), (100, "eval/val_discounted_return", 0.3, 60.0),
            (100, "eval/val_15/success", 0.5, 60.0), (100, "eval/val_15/discounted_return", 0.1, 60.0),
            (200, "eval/val_success", 0.8, 120.0), (200, "eval/val_discounted_return", 0.2, 120.0),
            (200, "eval/val_15/success", 0.7, 120.0), (200, "eval/val_15/discounted_return", 0.2, 120.0)]
    run = write_log(tmp_path / "dense", rows)
    vals = read_validations(run)
    assert vals[0].worlds["15"]["success"] == 0.5 and vals[1].success == 0.8
    assert best_validation(vals, "training_world").episode == 100
    assert best_validation(vals, "worst_success").episode == 200
    assert read_best_rule(run) == "training_world"  # no config.yaml: the SPEC's rule
    (run / "config.yaml").write_text("algorithm:\n  best_by: worst_success\n")
    assert read_best_rule(run) == "worst_success"

    assert progress_main([str(run)]) == 0
    text = capsys.readouterr().out
    assert "| RL episode | minute | success | t_weighted (s) | success [15] |" in text
    assert "| 200 | 2.0 | 0.80 | nan | 0.70 |" in text
    assert "best.pt by training_world: RL episode 100; by worst_success (the run's own): RL episode 200" in text
    assert progress_main([str(run), "--summary"]) == 0
    header, _, row = [r for r in capsys.readouterr().out.splitlines() if r.startswith("|")]
    assert header.endswith("| best.pt by training_world / worst_success: RL episode |")
    assert row.startswith("| dense | 200 | 2.0 | 0.80 / – (200, 2.0) |") and row.endswith("| 100 / 200 |")
