"""The Gymnasium view, rendering and the astg-eval command."""

import json

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import astg_rl  # noqa: F401  (registers astg_rl/CrowdNav-v0)
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.render import render_gif, render_png
from astg_rl.cli.eval import main as eval_main
from astg_rl.policies import make_baseline


def test_gym_make_runs_the_same_simulator():
    env = gymnasium.make("astg_rl/CrowdNav-v0", scenario="train_mix")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=5, options={"phase": "test", "episode": 2})
    assert obs["humans"].shape == (7, 5) and env.action_space.n == 81
    batched = CrowdNavEnv(batch_size=3, scenario="train_mix", phase="test", seed=5).reset()
    np.testing.assert_array_equal(obs["humans"], batched.get(("humans", "state"))[2].numpy())
    total, done, steps = 0.0, False, 0
    while not done:
        obs, reward, terminated, truncated, info = env.step(0)
        total, done, steps = total + reward, terminated or truncated, steps + 1
    assert info["event"] in ("collision", "timeout") and steps <= 100


def test_gym_make_with_module_prefix_needs_no_import():
    env = gymnasium.make("astg_rl:astg_rl/CrowdNav-v0", n_dynamic=3)
    obs, _ = env.reset(seed=0)
    assert obs["humans"].shape == (3, 5)


def test_gym_continuous_mode():
    env = gymnasium.make("astg_rl/CrowdNav-v0", action_mode="continuous", n_dynamic=0)
    env.reset(seed=0)
    obs, reward, *_ = env.step(np.array([0.0, 1.0], dtype=np.float32))
    assert obs["robot"][1] == pytest.approx(-3.75)


@pytest.mark.slow
def test_render_png_and_gif(tmp_path):
    env = CrowdNavEnv(batch_size=1, scenario="row3and2", action_mode="continuous")
    orca = env.rollout(100, make_baseline("orca", env.cfg))
    env.set_phase("train", 0)
    straight = env.rollout(100, make_baseline("straight", env.cfg))
    png = render_png({"orca": orca, "straight": straight}, str(tmp_path / "side_by_side.png"))
    gif = render_gif(orca, str(tmp_path / "orca.gif"))
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    with open(gif, "rb") as f:
        assert f.read(6) in (b"GIF89a", b"GIF87a")
    assert (tmp_path / "orca.gif").stat().st_size > 1000


@pytest.mark.slow
def test_eval_cli_prints_the_tables_and_writes_the_files(tmp_path, capsys):
    out = tmp_path / "eval"
    assert eval_main(["--episodes", "4", "--batch", "2", "--scenarios", "5", "5+2", "RO", "--out", str(out),
                      "--no-progress", "--published"]) == 0
    printed = capsys.readouterr().out
    assert "| orca |" in printed and "| straight |" in printed and "| ASTG (paper) |" in printed
    assert "Disc. 5+2" in printed and "t_weighted.nav RO" in printed
    data = json.loads((out / "metrics.json").read_text())
    assert set(data["results"]["orca"]) == {"5", "5+2", "RO"}
    for name in ["table1.md", "table2.md", "outcomes.md", "metrics.csv", "outcomes.png", "curves.png"]:
        assert (out / name).stat().st_size > 0, name


def test_eval_cli_bad_input_is_one_line(capsys):
    assert eval_main(["--episodes", "2", "--set", "robot.radious=0.3"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("astg-eval: env.robot.radious: unknown key") and "\n" not in err
    assert eval_main(["--episodes", "2", "--scenarios", "7"]) == 2
    assert capsys.readouterr().err.strip().startswith("astg-eval: --scenarios: unknown ['7']")
    assert eval_main(["/no/such/run"]) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.mark.slow
def test_render_only_writes_png_and_gifs_of_the_baselines(tmp_path, capsys):
    """A baseline-only render needs no evaluation: no tables, just the PNG and one GIF per method."""
    assert eval_main(["--render", "2", "--render-scenario", "CO", "--render-only", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["episode2_CO.png", "episode2_CO_orca.gif", "episode2_CO_straight.gif"]
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)
    assert "Table I" not in capsys.readouterr().out
    assert eval_main(["--render-only"]) == 2
    assert "--render-only: give the episode" in capsys.readouterr().err


def test_render_time_marks_follow_the_env_time_step(tmp_path, monkeypatch):
    """Under --set time_step=0.5 the renders count 0.5 s per step (they used to assume 0.25 s)."""
    import astg_rl.envs.render as render  # astg-eval imports its renderers once its arguments are checked
    from astg_rl.envs.render import Episode

    seen = {}
    monkeypatch.setattr(render, "render_png", lambda rollouts, path, *a, **k: seen.update(rollouts))
    monkeypatch.setattr(render, "render_gif", lambda *a, **k: None)
    assert eval_main(["--render", "0", "--render-only", "--baselines", "straight", "--set", "time_step=0.5",
                      "--out", str(tmp_path)]) == 0
    episode = Episode(seen["straight"])
    assert episode.time_step == pytest.approx(0.5)
    # straight to the goal 8 m away at 1 m/s (or into a human): the title's duration is steps × 0.5 s
    assert episode.steps * episode.time_step == pytest.approx(float(seen["straight"].get(("next", "time"))[0, -1]))


@pytest.mark.slow
def test_a_render_tells_robot_humans_attention_and_the_collision_apart():
    """Issue #45 item 5: the most-attended humans shared the robot's yellow, the attention had no colour
    bar, and a collision was not marked. The robot's colour is in neither the attention map nor the
    humans' palette; an ASTG panel gets the colour bar; a collision episode a labelled cross where the
    robot ended; a 20-human world draws its people at fewer marks than its robot."""
    import matplotlib.colors as mcolors
    import matplotlib.pyplot as plt

    from astg_rl.envs import render
    from astg_rl.envs.config import load_env_config
    from astg_rl.eval.suite import baseline_method, record_episode, select_scenarios, trained_method

    robot = np.array(mcolors.to_rgb(render.ROBOT_COLOUR))
    attention = plt.get_cmap(render.ATTENTION_MAP)(np.linspace(0, 1, 256))[:, :3]
    palette = np.array([mcolors.to_rgb(c) for c in render.HUMAN_COLOURS])
    assert np.abs(attention - robot).sum(axis=1).min() > 0.5 and np.abs(palette - robot).sum(axis=1).min() > 0.5

    base = load_env_config("train_mix")
    twenty = select_scenarios(["20"])[0]
    astg = trained_method("checkpoints/astg-s0")
    collided = next(ep for ep in range(40) if render.Episode(
        record_episode(baseline_method("straight", 0.0), base, twenty, ep, 0)).event == "collision")
    episodes = {"astg": render.Episode(record_episode(astg, base, twenty, collided, 0)),
                "straight": render.Episode(record_episode(baseline_method("straight", 0.0), base, twenty, collided, 0))}
    fig = render.draw_episodes(episodes)
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(fig.axes) == 3 and fig.axes[-1].get_ylabel().startswith("attention")  # two panels and the bar
    crosses = [line for line in panels[1].get_lines() if line.get_label() == "collision"]
    assert len(crosses) == 1 and np.allclose(crosses[0].get_xydata()[0], episodes["straight"].robot[-1, :2])
    ep = episodes["straight"]
    circles = [p for p in panels[1].patches]
    robot_marks = sum(1 for p in circles if mcolors.to_rgb(p.get_facecolor()) == tuple(robot))
    people_marks = len(circles) - robot_marks
    assert people_marks < int(ep.mask.sum()) * robot_marks  # not every person at every mark
    plt.close(fig)
