"""Recorded pedestrians as worlds (envs/recordings.py, envs/replay.py): the replay against the files,
people who enter mid-episode, the robot's path, and bad input named in one line."""

import math
import os
from pathlib import Path

import numpy as np
import pytest
import torch

from astg_rl.config import ConfigError
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.recordings import RecordingError, read_recording
from astg_rl.envs.registry import SCENARIOS
from astg_rl.envs.scenarios import PlacementError, sample_world

REAL = os.environ.get("ASTG_RL_ETH_UCY")
_ZARA1 = Path(REAL or ".", "crowds_zara01.txt")
needs_real = pytest.mark.skipif(not (_ZARA1.is_file() and _ZARA1.stat().st_size > 100_000),  # not the stand-in
                                reason="the ETH/UCY recordings are not here (set ASTG_RL_ETH_UCY)")
REPLAY = {"human": {"policy": "replay"}}


def write(path: Path, rows) -> Path:
    path.write_text("".join("\t".join(f"{v}" for v in row) + "\n" for row in rows))
    return path


def walk(person, frames, start, velocity, every=10):
    """Observation rows of a person walking at ``velocity`` (m per frame unit) from ``start``."""
    return [(f, person, round(start[0] + velocity[0] * (f - frames[0]), 4), round(start[1] + velocity[1] * (f - frames[0]), 4))
            for f in range(frames[0], frames[1] + 1, every)]


@pytest.fixture
def mini(tmp_path):
    """A small recording under zara1's file name: A walks along x the whole time, B enters at frame
    100 (4 s) walking along y, C stands still; observations every 10 frames (0.4 s)."""
    rows = walk(1, (0, 900), (0.0, 5.0), (0.02, 0.0)) + walk(2, (100, 800), (10.0, 0.0), (0.0, 0.018)) \
        + walk(3, (0, 900), (15.0, 12.0), (0.0, 0.0))
    write(tmp_path / "crowds_zara01.txt", sorted(rows))
    return tmp_path


def recorded(folder: Path, name: str, person: int) -> dict[float, tuple[float, float]]:
    """{seconds from the file's first frame: (x, y)} of one person, read straight from the file."""
    lines = [line.split() for line in (folder / name).read_text().splitlines() if line.strip()]
    first = min(float(f) for f, *_ in lines)
    return {round((float(f) - first) * 0.04, 6): (float(x), float(y)) for f, p, x, y in lines if float(p) == person}


def test_a_person_who_enters_mid_episode_is_where_the_file_has_them_with_their_own_past(mini):
    env = CrowdNavEnv(batch_size=1, scenario="zara1", recording={"data": str(mini)}, **REPLAY)
    scene = SCENARIOS["zara1"]
    episode = next(i for i in range(100) if sample_world(env.cfg, "test", i).plan.times[3] < 3.5)
    env.set_phase("test", episode)
    td = env.reset()
    plan = env._crowd.plan(2, episode)
    t0 = float(plan.times[plan.row(0)])
    b_track = [i for i, track in enumerate(plan.recording.tracks) if abs(track.first - 4.0) < 1e-9][0]
    b_file = recorded(mini, "crowds_zara01.txt", 2)
    assert not (plan.track[plan.row(0)] == b_track).any()  # B is not there at the start
    seen_b = False
    for step in range(1, 60):
        before_mask = td.get(("humans", "mask"))[0].clone()
        td = env.step(td.set("action", torch.zeros(1, dtype=torch.long))).get("next")
        t = round(t0 + 0.25 * step, 6)
        slots = np.flatnonzero(plan.track[plan.row(step)] == b_track)
        if t < 4.0:
            assert len(slots) == 0
            continue
        slot = int(slots[0])
        assert td.get(("humans", "mask"))[0, slot]
        if not seen_b:  # the step B appears: the slot was free, and its history is B's own first state
            assert not before_mask[slot]
            past = td.get(("humans", "history"))[0, slot]
            first = torch.tensor(b_file[4.0], dtype=torch.float32)
            assert torch.allclose(past[:-1, 0:2], first.expand(3, 2), atol=1e-5)
            seen_b = True
        if t in b_file:  # a recorded moment: the state holds the file's position
            assert td.get(("humans", "state"))[0, slot, 0:2].tolist() == pytest.approx(b_file[t], abs=1e-5)
    assert seen_b and scene.world_count(env.cfg) > 0


@needs_real
def test_zara1s_recorded_positions_are_in_the_state_at_their_time():
    env = CrowdNavEnv(batch_size=1, scenario="zara1", **REPLAY)
    env.set_phase("test", 0)
    td = env.reset()
    plan = env._crowd.plan(2, 0)
    t0 = float(plan.times[plan.row(0)])
    folder = Path(REAL)
    checked = 0
    for step in range(1, 41):
        td = env.step(td.set("action", torch.zeros(1, dtype=torch.long))).get("next")
        if td.get("done").item():
            break
        t = round(t0 + 0.25 * step, 6)
        for slot in np.flatnonzero(plan.present[plan.row(step)]):
            person_index = plan.track[plan.row(step), slot]
            track = plan.recording.tracks[person_index]
            hit = np.flatnonzero(np.isclose(track.times, t))
            if len(hit):
                assert td.get(("humans", "state"))[0, slot, 0:2].tolist() == pytest.approx(track.xy[hit[0]], abs=1e-5)
                checked += 1
    # and the tracks are the file's: one line of the file, found in the recording
    frame, person, x, y = (float(v) for v in (folder / "crowds_zara01.txt").read_text().splitlines()[100].split())
    recording = read_recording(str(folder / "crowds_zara01.txt"), 0.04)
    assert any(np.isclose(t.xy, [x, y]).all(axis=1).any() for t in recording.tracks)
    assert checked >= 10


@needs_real
def test_every_scene_has_its_recorded_crowd_and_a_fixed_world_per_index():
    counts = {}
    for scene in ("eth", "hotel", "univ", "zara1", "zara2"):
        env = CrowdNavEnv(batch_size=3, scenario=scene, **REPLAY)
        counts[scene] = env.n_humans
        one = sample_world(env.cfg, "test", 5)
        again = sample_world(env.cfg, "test", 5)
        assert one.robot_start == again.robot_start and np.array_equal(one.mask, again.mask)
        start, goal = np.array(one.robot_start), np.array(one.robot_goal)
        assert np.linalg.norm(goal - start) == pytest.approx(env.cfg.recording.robot_distance)
        people = one.dynamic_start[one.mask]
        assert len(people) == 0 or np.linalg.norm(people - start, axis=1).min() >= 0.8 - 1e-9
    assert counts == {"eth": 27, "hotel": 18, "univ": 75, "zara1": 20, "zara2": 20}  # the README's "most at once"


def test_the_same_world_whatever_the_batch(mini):
    one = CrowdNavEnv(batch_size=1, scenario="zara1", recording={"data": str(mini)}, **REPLAY)
    three = CrowdNavEnv(batch_size=3, scenario="zara1", recording={"data": str(mini)}, **REPLAY)
    one.set_phase("test", 2)
    three.set_phase("test", 0)
    a, b = one.reset(), three.reset()
    for _ in range(10):
        a = one.step(a.set("action", torch.zeros(1, dtype=torch.long))).get("next")
        b = three.step(b.set("action", torch.zeros(3, dtype=torch.long))).get("next")
    assert torch.equal(a.get(("humans", "state"))[0], b.get(("humans", "state"))[2])
    assert torch.equal(a.get(("robot", "state"))[0], b.get(("robot", "state"))[2])


@pytest.mark.parametrize("rows,message", [
    ([(0, 1, 1.0)], r"line 1: expected 4 numbers"),
    ([(0, 1, 1.0, 2.0), (10, 1, "x", 2.0)], r"line 2: not a number"),
    ([(10, 1, 1.0, 2.0), (0, 2, 1.0, 2.0)], r"line 2: frame 0 comes after frame 10"),
    ([(0, 1, 1.0, 2.0), (10, 1, "nan", 2.0)], r"line 2: a coordinate is NaN"),
    ([(0, 1, 1.0, 2.0), (0, 1, 1.5, 2.0)], r"line 2: pedestrian 1 is observed twice in frame 0"),
])
def test_a_malformed_recording_is_one_line_naming_the_file_and_the_line(tmp_path, rows, message):
    path = write(tmp_path / "crowds_zara01.txt", rows)
    with pytest.raises(RecordingError, match=message) as err:
        CrowdNavEnv(batch_size=1, scenario="zara1", recording={"data": str(tmp_path)}, **REPLAY)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_missing_file_or_folder_is_one_line(tmp_path, monkeypatch):
    with pytest.raises(RecordingError, match=r"crowds_zara01.txt'?: no such file"):
        CrowdNavEnv(batch_size=1, scenario="zara1", recording={"data": str(tmp_path)}, **REPLAY)
    with pytest.raises(ConfigError, match=r"env.recording.data: '.*nowhere' is not a folder"):
        CrowdNavEnv(batch_size=1, scenario="zara1", recording={"data": str(tmp_path / "nowhere")}, **REPLAY)
    monkeypatch.delenv("ASTG_RL_ETH_UCY", raising=False)
    with pytest.raises(ConfigError, match=r"env.recording.data: not set; .* set ASTG_RL_ETH_UCY"):
        CrowdNavEnv(batch_size=1, scenario="zara1", **REPLAY)


def test_a_scene_where_no_robot_path_is_clear_names_the_file(tmp_path):
    # people standing 0.5 m apart over the whole walked area: no start is clear of them
    rows = [(f, 100 * i + j, i * 0.5, j * 0.5) for f in range(0, 1000, 10) for i in range(20) for j in range(20)]
    path = write(tmp_path / "crowds_zara01.txt", rows)
    with pytest.raises(PlacementError, match=r"no robot path clear of the people") as err:
        CrowdNavEnv(batch_size=1, scenario="zara1", recording={"data": str(tmp_path)}, **REPLAY)
    assert str(path) in str(err.value)


@pytest.mark.parametrize("overrides,message", [
    ({"scenario": "zara1"}, r"env.human.policy: scenario 'zara1' replays recorded pedestrians; set env.human.policy=replay"),
    ({"human": {"policy": "replay"}}, r"env.human.policy: replay needs a recorded scenario"),
    ({"scenario": "zara1", "n_dynamic": 5, **REPLAY}, r"env.n_dynamic: scenario 'zara1' replays its recording"),
    ({"scenario": "eth_ucy_loo", **REPLAY}, r"env.recording.held_out: scenario eth_ucy_loo needs the scene left out"),
    ({"scenario": "zara1", "recording": {"path_angle": 2.0}, **REPLAY}, r"env.recording.path_angle: must lie in"),
])
def test_recorded_scenario_keys_are_checked_in_one_line(overrides, message, mini):
    overrides = {**overrides, "recording": {"data": str(mini), **overrides.get("recording", {})}}
    with pytest.raises(ConfigError, match=message):
        CrowdNavEnv(batch_size=1, **overrides)


def test_the_recording_reads_positions_between_frames_on_the_straight_line(mini):
    recording = read_recording(str(mini / "crowds_zara01.txt"), 0.04)
    a = recording.tracks[0]  # A: x = 0.02 per frame unit = 0.5 m/s
    x, y, vx, vy = recording.state_at(0, 1.0)  # 1.0 s: between the observations at 0.8 s and 1.2 s
    assert (x, y) == pytest.approx((0.5, 5.0)) and (vx, vy) == pytest.approx((0.5, 0.0))
    assert a.first == 0.0 and a.last == pytest.approx(36.0) and math.isclose(recording.duration, 36.0)


@needs_real
def test_max_people_shows_the_nearest_people_in_that_many_slots():
    from astg_rl.envs.replay import PERSON

    env = CrowdNavEnv(batch_size=2, scenario="zara2", recording={"max_people": 4}, **REPLAY)
    assert env.n_humans == 4
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(25):
        td = env.step(td.set("action", torch.randint(0, 81, (2,), generator=gen))).get("next")
        if td.get("done").any():
            break
        for b in range(2):
            plan = env._crowd.plan(td.get(("info", "phase"))[b], td.get(("info", "episode"))[b])
            row = plan.row(int(td.get("step_count")[b]))
            robot = td.get(("robot", "state"))[b, 0:2].numpy()
            here = plan.motion[row, plan.present[row], :2]
            gaps = np.sort(np.linalg.norm(here - robot, axis=1))[:4]
            shown = td.get(("humans", "state"))[b, td.get(("humans", "mask"))[b], 0:2].numpy()
            assert np.allclose(np.sort(np.linalg.norm(shown - robot, axis=1)), gaps, atol=1e-5)
            assert (td.get(PERSON)[b] >= 0).sum() == td.get(("humans", "mask"))[b].sum()


def test_a_recorded_env_passes_torchrls_spec_check(mini):
    from torchrl.envs.utils import check_env_specs

    check_env_specs(CrowdNavEnv(batch_size=2, scenario="zara1", recording={"data": str(mini)}, **REPLAY))
    check_env_specs(CrowdNavEnv(batch_size=1, scenario="zara1", recording={"data": str(mini), "max_people": 2}, **REPLAY))


def test_the_real_suite_is_one_name_and_each_scene_has_the_worlds_its_recording_allows(mini):
    from astg_rl.envs.config import EnvConfig
    from astg_rl.eval.suite import REAL_SUITE, baseline_method, evaluate, scenario_config, select_scenarios

    assert [s.label for s in select_scenarios(["real"])] == ["ETH", "HOTEL", "UNIV", "ZARA1", "ZARA2"]
    assert [s.label for s in select_scenarios(["ZARA1", "5"])] == ["5", "ZARA1"]
    zara1 = next(s for s in REAL_SUITE if s.label == "ZARA1")
    base = EnvConfig.from_dict({"recording": {"data": str(mini)}})
    method = baseline_method("straight")
    cfg = scenario_config(method, base, zara1, 0)
    assert cfg.human.policy == "replay" and cfg.scenario == "zara1"
    worlds = SCENARIOS["zara1"].world_count(cfg)
    assert zara1.episodes(cfg, 1000) == worlds < 1000 and zara1.episodes(cfg, 3) == 3
    results = evaluate([method], base, [zara1], 1000, 8, 0)
    assert 0.0 <= results["straight"]["ZARA1"]["success"] <= 1.0


def test_the_real_table_names_each_scenes_world_count():
    from astg_rl.eval.tables import real_table

    row = {"success": 0.9, "collision": 0.1, "timeout": 0.0, "t_weighted": 12.0, "discomfort": 0.02,
           "min_separation": 0.8, "personal_space": 0.05}
    text = real_table({"astg-s0": {"ETH": row}}, ["ETH"], {"ETH": 819})
    assert "ETH (819 worlds) S / C / T" in text and "| astg-s0 | 0.90 / 0.10 / 0.00 | 12.00 | 0.02 | 0.80 | 0.05 |" in text


def test_a_render_of_a_recorded_world_draws_only_who_is_there(mini, tmp_path):
    from astg_rl.envs.config import EnvConfig
    from astg_rl.envs.render import Episode, render_png
    from astg_rl.eval.suite import REAL_SUITE, baseline_method, record_episode, scenario_config

    zara1 = next(s for s in REAL_SUITE if s.label == "ZARA1")
    base = EnvConfig.from_dict({"recording": {"data": str(mini)}})
    method = baseline_method("straight")
    cfg = scenario_config(method, base, zara1, 0)
    episode = next(i for i in range(100) if sample_world(cfg, "test", i).plan.times[3] < 3.5)  # B enters mid-episode
    ep = Episode(record_episode(method, base, zara1, episode, 0))
    assert ep.masks.shape == ep.humans.shape[:2] and ep.masks.sum(1).max() > ep.masks[0].sum()
    assert Path(render_png(record_episode(method, base, zara1, episode, 0), str(tmp_path / "e.png"))).stat().st_size > 0


@needs_real
def test_query_env_reads_the_next_recorded_positions():
    from astg_rl.envs.crowd_nav import SimulatedHumans

    env = CrowdNavEnv(batch_size=3, scenario="zara2", **REPLAY)
    td = env.reset()
    for _ in range(5):
        td = env.step(td.set("action", torch.zeros(3, dtype=torch.long))).get("next")
    predicted = SimulatedHumans(env.cfg)(td)  # a crowd of its own, as a collector worker's copy has
    stepped = env.step(td.clone().set("action", torch.zeros(3, dtype=torch.long))).get("next")
    assert torch.equal(predicted, stepped.get(("humans", "state")))


def test_check_worlds_says_how_fast_each_recordings_people_walk(tmp_path, capsys):
    """astg-check-worlds --recordings: per file, the people, the most at once and their speeds at the
    given frame period (a person 0.08 m per frame walks 2 m/s at 0.04 s per frame, 1 m/s at 0.08)."""
    from astg_rl.cli.check_worlds import main
    from astg_rl.envs.replay import SCENES

    for files in SCENES.values():
        for name in files:
            write(tmp_path / name, sorted(walk(1, (0, 400), (0.0, 5.0), (0.02, 0.0))  # 0.5 m/s
                                          + walk(2, (0, 400), (0.0, 2.0), (0.08, 0.0))))  # 2 m/s
    assert main(["--recordings", "--data", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| biwi_eth.txt | eth | 2 | 2 | 1.25 / 1.25 / 2.00 | 50% |" in out
    assert main(["--recordings", "--data", str(tmp_path), "--seconds-per-frame", "0.08"]) == 0
    assert "| crowds_zara01.txt | zara1 | 2 | 2 | 0.62 / 0.62 / 1.00 | 0% |" in capsys.readouterr().out
    assert main(["--recordings", "--data", str(tmp_path / "none")]) == 2
    assert "is not a folder" in capsys.readouterr().err


@needs_real
@pytest.mark.parametrize("folder, query_env, overrides", [
    ("recorded", None, {}), ("half_speed", None, {"recording.seconds_per_frame": 0.08}), ("query_env", True, {}),
])
def test_the_eth_speed_figures_are_those_of_the_shipped_run(folder, query_env, overrides):
    """results/eth_speed (launch/eth_speed.sh, quoted in docs/real-crowds.md) holds, for the shipped
    ETH-held-out ASTG and the baselines, the jobs whose keys astg-eval computes today from the shipped
    weights and the script's settings: a retrained checkpoint or a changed setting fails here."""
    from astg_rl.envs.config import load_env_config
    from astg_rl.eval.columns import suite_column
    from astg_rl.eval.job_cache import JobCache
    from astg_rl.eval.suite import baseline_method, job_key, trained_method

    repo = Path(__file__).resolve().parents[1]
    out = repo / "results" / "eth_speed" / folder
    base = load_env_config("train_mix", {"recording.max_people": 20, **overrides})
    methods = [trained_method(str(repo / "checkpoints" / "real" / "astg-loo-eth-s0"), query_env=query_env)]
    methods += [] if query_env else [baseline_method("orca"), baseline_method("straight")]
    cache, column = JobCache(out / "jobs"), suite_column("ETH")
    for method in methods:
        gamma = 0.9 if method.gamma is None else method.gamma
        assert cache.get(method.name, "ETH", job_key(method, base, column, 200, 0, gamma)) is not None, method.name
