"""Scenarios, seeds and resets: SPEC §1.2-1.3 geometry, fixed episodes, partial resets."""

import re

import numpy as np
import pytest
import torch

from astg_rl.envs.config import ConfigError, EnvConfig
from astg_rl.envs.crowd_nav import STATE_KEYS, CrowdNavEnv
from astg_rl.envs.scenarios import PlacementError, draw_world, sample_world


def _all_points(cfg, world):
    """Every start and goal with its radius: robot, dynamic humans, static humans."""
    pts = [np.array(cfg.robot_start), np.array(cfg.robot_goal)]
    radii = [cfg.robot.radius] * 2
    for s, g in zip(world.dynamic_start, world.dynamic_goal):
        pts += [s, g]
        radii += [cfg.human.radius] * 2
    for p in world.static_position:
        pts.append(p)
        radii.append(cfg.human.radius)
    return np.array(pts), np.array(radii)


@pytest.mark.parametrize("scenario,n,m", [("circle_crossing", 10, None), ("square_crossing", 10, None),
                                          ("distributed", 5, 8),
                                          ("row3and2", 5, None), ("concave5", 5, None), ("train_mix", None, None)])
def test_clearance_between_every_start_and_goal(scenario, n, m):
    cfg = EnvConfig.from_dict(scenario=scenario, n_dynamic=n, n_static=m)
    for episode in range(30):
        world = sample_world(cfg, "test", episode)
        pts, radii = _all_points(cfg, world)
        # check every pair but a human's own start and goal, and members of one formation (0.7 m apart)
        n_dyn, n_sta = len(world.dynamic_start), len(world.static_position)
        static_owner = np.arange(n_sta) if scenario in ("distributed", "train_mix") else np.zeros(n_sta, int)
        owner = np.concatenate([[0, 1], np.repeat(np.arange(n_dyn) + 2, 2), static_owner + 2 + n_dyn])
        gaps = np.linalg.norm(pts[:, None] - pts[None], axis=-1) - radii[:, None] - radii[None]
        other = owner[:, None] != owner[None]
        assert (gaps[other] >= 0.2 - 1e-9).all()


def test_dynamic_humans_start_on_the_circle_and_mirror():
    cfg = EnvConfig.from_dict(scenario="circle_crossing", n_dynamic=15)
    world = sample_world(cfg, "train", 3)
    radius = np.linalg.norm(world.dynamic_start, axis=-1)
    assert (np.abs(radius - 4.0) <= 0.5 * np.sqrt(2) + 1e-9).all()
    np.testing.assert_array_equal(world.dynamic_goal, -world.dynamic_start)


def test_square_crossing_humans_cross_from_one_half_of_the_square_to_the_other():
    """CrowdNav's square crossing: a start in one half of the square (x of either sign, |y| <= w/2) and a
    goal in the other half; both halves are used; a square too small for the crowd is one line."""
    cfg = EnvConfig.from_dict(scenario="square_crossing", n_dynamic=6, placement={"square_width": 8.0})
    sides = set()
    for episode in range(30):
        world = sample_world(cfg, "test", episode)
        start, goal = world.dynamic_start, world.dynamic_goal
        assert start.shape == goal.shape == (6, 2) and world.static_position.shape == (0, 2)
        assert (np.abs(start) <= [4.0, 4.0]).all() and (np.abs(goal) <= [4.0, 4.0]).all()
        assert (np.sign(start[:, 0]) == -np.sign(goal[:, 0])).all()
        sides |= set(np.sign(start[:, 0]).tolist())
    assert sides == {-1.0, 1.0}
    with pytest.raises(PlacementError, match="widen env.placement.square_width"):
        sample_world(EnvConfig.from_dict(scenario="square_crossing", n_dynamic=20, placement={"square_width": 1.5}),
                     "test", 0)


def test_distributed_statics_lie_in_the_disk():
    cfg = EnvConfig.from_dict(scenario="distributed", n_static=8)
    for episode in range(20):
        world = sample_world(cfg, "test", episode)
        assert world.static_position.shape == (8, 2)
        assert (np.linalg.norm(world.static_position, axis=-1) <= 3.0).all()


def test_row3and2_geometry():
    cfg = EnvConfig.from_dict(scenario="row3and2", placement={"jitter": 0.0})
    for episode in range(20):
        pos = sample_world(cfg, "test", episode).static_position
        front, back = pos[:3], pos[3:]
        assert np.allclose(front[:, 1], front[0, 1]) and np.allclose(back[:, 1], back[0, 1])  # rows along x
        assert np.allclose(np.diff(front[:, 0]), 0.7) and np.allclose(np.diff(back[:, 0]), 0.7)
        assert back[0, 1] - front[0, 1] == pytest.approx(1.5)  # the row of 3 faces the robot's start
        centre = np.array([front[1, 0], (front[0, 1] + back[0, 1]) / 2])
        assert back[:, 0].mean() == pytest.approx(centre[0])
        assert np.linalg.norm(centre) <= 1.5 + 1e-9


def test_row3and2_jitter_is_bounded():
    cfg = EnvConfig.from_dict(scenario="row3and2")
    pos = sample_world(cfg, "test", 0).static_position
    assert np.abs(np.diff(pos[:3, 0]) - 0.7).max() <= 0.1 + 1e-9
    assert np.abs(pos[:3, 1] - pos[:3, 1].mean()).max() <= 0.1 + 1e-9
    assert not np.allclose(np.diff(pos[:3, 0]), 0.7)  # the jitter is there


def test_concave5_geometry():
    cfg = EnvConfig.from_dict(scenario="concave5", placement={"jitter": 0.0})
    for episode in range(20):
        pos = sample_world(cfg, "test", episode).static_position
        centre = (pos[0] + pos[-1]) / 2  # the two ends of the half circle
        assert np.allclose(np.linalg.norm(pos - centre, axis=-1), 1.2)
        assert (pos[:, 1] >= centre[1] - 1e-9).all()  # the cup opens towards the robot's start (-y)
        assert pos[2, 1] == pytest.approx(centre[1] + 1.2)
        assert np.linalg.norm(centre) <= 1.5 + 1e-9


def test_same_seed_same_world_and_different_seed_different_world():
    a = sample_world(EnvConfig.from_dict(scenario="train_mix", seed=7), "test", 12)
    b = sample_world(EnvConfig.from_dict(scenario="train_mix", seed=7), "test", 12)
    c = sample_world(EnvConfig.from_dict(scenario="train_mix", seed=8), "test", 12)
    d = sample_world(EnvConfig.from_dict(scenario="train_mix", seed=7), "val", 12)
    np.testing.assert_array_equal(a.dynamic_start, b.dynamic_start)
    np.testing.assert_array_equal(a.static_position, b.static_position)
    assert not np.allclose(a.dynamic_start, c.dynamic_start)
    assert not np.allclose(a.dynamic_start, d.dynamic_start)


def test_episode_is_the_same_world_whatever_the_batch_size():
    big = CrowdNavEnv(batch_size=6, scenario="train_mix", phase="test")
    worlds = big.reset().get(("humans", "state"))
    small = CrowdNavEnv(batch_size=1, scenario="train_mix", phase="test")
    for episode in range(6):
        td = small.reset()
        assert td.get(("info", "episode")).item() == episode
        assert torch.equal(td.get(("humans", "state"))[0], worlds[episode])
    reordered = CrowdNavEnv(batch_size=3, scenario="train_mix", phase="test")
    td = reordered.reset(episodes=[5, 0, 3])
    assert torch.equal(td.get(("humans", "state")), worlds[[5, 0, 3]])


def test_seeded_rollouts_reproduce_bit_for_bit():
    def run():
        env = CrowdNavEnv(batch_size=4, scenario="train_mix", seed=3)
        torch.manual_seed(0)
        return env.rollout(120, break_when_any_done=False)

    a, b = run(), run()
    assert (a == b).all()


def test_partial_reset_leaves_other_worlds_bit_identical():
    ref = CrowdNavEnv(batch_size=4, scenario="train_mix", seed=1)
    env = CrowdNavEnv(batch_size=4, scenario="train_mix", seed=1)
    actions = torch.randint(0, 81, (30, 4), generator=torch.Generator().manual_seed(0))
    td_ref, td = ref.reset(), env.reset()
    for t in range(30):
        td_ref.set("action", actions[t])
        td.set("action", actions[t])
        td_ref = ref.step(td_ref).get("next")
        td = env.step(td).get("next")
        if t == 10:  # reset worlds 0 and 2 of one env only
            before = td.clone()
            reset = torch.tensor([[True], [False], [True], [False]])
            td.set("_reset", reset)
            td = env.reset(td)
            for key in STATE_KEYS:
                assert torch.equal(td.get(key)[[1, 3]], before.get(key)[[1, 3]]), key
            assert td.get(("info", "episode")).tolist() == [4, 1, 5, 3]
            assert (td.get("step_count")[[0, 2]] == 0).all()
    for key in STATE_KEYS:
        if key not in (("info", "episode"),):
            assert torch.equal(td.get(key)[[1, 3]], td_ref.get(key)[[1, 3]]), key


def test_restored_state_steps_like_the_original():
    env = CrowdNavEnv(batch_size=2, scenario="circle_crossing", n_dynamic=5)
    td = env.reset()
    for _ in range(5):
        td = env.step(td.set("action", torch.zeros(2, dtype=torch.long))).get("next")
    saved = td.clone()
    first = env.step(td.clone().set("action", torch.zeros(2, dtype=torch.long))).get("next")
    for _ in range(3):  # move the simulators on, then step the saved state again
        td = env.step(td.set("action", torch.zeros(2, dtype=torch.long))).get("next")
    again = env.step(saved.set("action", torch.zeros(2, dtype=torch.long))).get("next")
    assert torch.equal(first.get(("humans", "state")), again.get(("humans", "state")))


@pytest.mark.parametrize("overrides,key", [
    ({"scenario": "moon"}, "env.scenario"),
    ({"robot": {"radius": -0.3}}, "env.robot.radius"),
    ({"human": {"radius": 0}}, "env.human.radius"),
    ({"n_dynamic": -1}, "env.n_dynamic"),
    ({"n_static": -2, "scenario": "distributed"}, "env.n_static"),
    ({"n_static": 3, "scenario": "row3and2"}, "env.n_static"),
    ({"n_static": 3}, "env.n_static"),
    ({"time_step": 0.0}, "env.time_step"),
    ({"action_mode": "joystick"}, "env.action_mode"),
    ({"rbot": {}}, "env.rbot"),
    ({"orca": {"max_neighbours": 3}}, "env.orca.max_neighbours"),
    ({"placement": {"max_tries": 0}}, "env.placement.max_tries"),
])
def test_invalid_config_names_the_key(overrides, key):
    with pytest.raises(ConfigError) as err:
        CrowdNavEnv(batch_size=1, **overrides)
    message = str(err.value)
    assert message.startswith(key + ":") and "\n" not in message


def test_impossible_placement_fails_fast_with_a_clear_error():
    with pytest.raises(PlacementError, match="could not place dynamic human .* lower env.n_dynamic"):
        CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=60, placement={"max_tries": 200})
    with pytest.raises(PlacementError, match="static human"):
        CrowdNavEnv(batch_size=1, scenario="distributed", n_static=60, placement={"max_tries": 200})


def test_bad_batch_size():
    with pytest.raises(ConfigError, match="batch_size"):
        CrowdNavEnv(batch_size=0)


@pytest.mark.parametrize("time_step", [0.25, 0.1])
def test_tensordict_state_is_exactly_what_the_orca_simulators_hold(time_step):
    env = CrowdNavEnv(batch_size=3, scenario="train_mix", time_step=time_step)
    td = env.reset()
    for _ in range(40):
        _, td = env.step_and_maybe_reset(td.set("action", torch.zeros(3, dtype=torch.long)))
    humans = td.get(("humans", "state"))
    for b, sim in enumerate(env._crowd.sims):
        for slot, agent in env._crowd.agent_of[b].items():
            assert sim.get_agent_position(agent).to_tuple() == tuple(humans[b, slot, 0:2].tolist())
            assert sim.get_agent_velocity(agent).to_tuple() == tuple(humans[b, slot, 2:4].tolist())


def test_nested_overrides_keep_the_other_nested_keys():
    base = EnvConfig.from_dict(robot={"v_pref": 2.0, "goal": [1.0, 4.0]})
    env = CrowdNavEnv(base, robot={"radius": 0.4})
    assert env.cfg.robot.radius == 0.4 and env.cfg.robot.v_pref == 2.0 and env.cfg.robot.goal == (1.0, 4.0)


def test_a_failed_placement_does_not_use_up_episode_indices(monkeypatch):
    import astg_rl.envs.crowd_nav as crowd_nav

    env = CrowdNavEnv(batch_size=2, scenario="train_mix")
    real = crowd_nav.sample_world

    def flaky(cfg, phase, episode):
        if episode == 3:
            raise PlacementError("scenario 'train_mix': could not place dynamic human 1 of 5")
        return real(cfg, phase, episode)

    monkeypatch.setattr(crowd_nav, "sample_world", flaky)
    assert env.reset().get(("info", "episode")).tolist() == [0, 1]
    with pytest.raises(PlacementError):
        env.reset()  # episodes 2 and 3
    assert env.episode_counters["train"] == 2


def test_too_dense_crowds_fail_at_construction():
    # 35 bodies of 0.3 m with 0.2 m clearance do not fit the 4 m circle's 25 m, however often redrawn
    with pytest.raises(PlacementError, match="whole-world draws"):
        CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=35, placement={"max_tries": 100,
                                                                                        "max_world_tries": 5})


# Worlds whose first draw leaves a human unplaced (15 dynamic humans on the 4 m circle), found with
# astg-check-worlds: they used to raise PlacementError, killing training and the 15-human column.
UNLUCKY_15 = [(0, "train", 807), (0, "train", 1103), (0, "train", 2317), (1, "test", 918), (5, "test", 506),
              (6, "test", 188), (6, "test", 358), (6, "test", 688)]


@pytest.mark.parametrize("seed,phase,episode", UNLUCKY_15)
def test_a_world_that_does_not_fit_at_first_is_drawn_again_from_its_own_stream(seed, phase, episode):
    cfg = EnvConfig.from_dict({"scenario": "circle_crossing", "n_dynamic": 15, "seed": seed})
    once = EnvConfig.from_dict({**cfg.to_dict(), "placement": {**cfg.to_dict()["placement"], "max_world_tries": 1}})
    with pytest.raises(PlacementError):
        sample_world(once, phase, episode)  # the first draw fails
    world, draws = draw_world(cfg, phase, episode)
    assert draws == 2
    again = sample_world(cfg, phase, episode)  # a function of (seed, phase, episode) only
    assert np.array_equal(world.dynamic_start, again.dynamic_start)
    gaps = np.linalg.norm(world.dynamic_start[:, None] - world.dynamic_start[None], axis=-1)
    assert (gaps[~np.eye(15, dtype=bool)] >= 0.8 - 1e-9).all()


def test_worlds_that_fit_at_the_first_draw_are_unchanged_by_redrawing():
    cfg = EnvConfig.from_dict({"scenario": "circle_crossing", "n_dynamic": 15, "seed": 0})
    once = EnvConfig.from_dict({**cfg.to_dict(), "placement": {**cfg.to_dict()["placement"], "max_world_tries": 1}})
    for episode in range(20):
        assert np.array_equal(sample_world(cfg, "train", episode).dynamic_start,
                              sample_world(once, "train", episode).dynamic_start)


def test_a_15_human_training_run_gets_past_an_unlucky_world():
    env = CrowdNavEnv(batch_size=4, scenario="circle_crossing", n_dynamic=15, phase="train")
    env.set_phase("train", 805)
    assert env.reset().get(("info", "episode")).tolist() == [805, 806, 807, 808]


def test_randomized_humans_draw_their_speed_and_size_per_world_from_crowdnavs_ranges():
    """human.randomize_attributes: each dynamic human's v_pref ~ U(0.5, 1.5) and radius ~ U(0.3, 0.5),
    a function of (seed, phase, episode) like the rest of the world; static humans keep human.radius
    and speed 0; ORCA moves each human no faster than its own v_pref. Off (the default), the state has
    no v_pref entry and every human has the same radius."""
    env = CrowdNavEnv(batch_size=4, scenario="train_mix", human={"randomize_attributes": True})
    td = env.reset()
    radius, v_pref, static = td.get(("humans", "state"))[..., 4], td.get(("humans", "v_pref")), td.get(("humans", "static"))
    assert ((radius[~static] >= 0.3) & (radius[~static] <= 0.5)).all() and (radius[static] == 0.3).all()
    assert ((v_pref[~static] >= 0.5) & (v_pref[~static] <= 1.5)).all() and (v_pref[static] == 0).all()
    assert radius[~static].unique().numel() == (~static).sum() and v_pref[0, 0] != v_pref[1, 0]
    one = CrowdNavEnv(batch_size=1, scenario="train_mix", human={"randomize_attributes": True}).reset()
    assert torch.equal(one.get(("humans", "state"))[0], td.get(("humans", "state"))[0])  # world 0 is world 0
    assert torch.equal(one.get(("humans", "v_pref"))[0], v_pref[0])
    rollout = env.rollout(40, break_when_any_done=False)
    speed = rollout.get(("next", "humans", "state"))[..., 2:4].norm(dim=-1)  # [4, 40, N]
    assert (speed <= rollout.get(("next", "humans", "v_pref")) + 1e-5).all() and (speed > 0.3).any()
    plain = CrowdNavEnv(batch_size=4, scenario="train_mix").reset()
    assert ("humans", "v_pref") not in plain.keys(True) and (plain.get(("humans", "state"))[..., 4] == 0.3).all()


@pytest.mark.parametrize("human,message", [
    ({"v_pref_range": [1.5, 0.5]}, "env.human.v_pref_range: must be [low, high] with 0 < low <= high, got [1.5, 0.5]"),
    ({"radius_range": [0.0, 0.5]}, "env.human.radius_range: must be [low, high] with 0 < low <= high"),
])
def test_a_bad_attribute_range_is_one_line(human, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        EnvConfig.from_dict(human={"randomize_attributes": True, **human})


def test_a_state_from_before_a_reset_steps_as_in_a_fresh_env():
    """The crowd skips its per-world checks when a state continues the last step; a reset rebuilds a
    simulator, so a state from before it must not be mistaken for one that continues."""
    env = CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=5)
    td = env.reset()
    for _ in range(3):
        td = env.step(td.set("action", torch.zeros(1, dtype=torch.long))).get("next")
    before = td.clone()
    env.reset()  # world 0's simulator now holds episode 1
    again = env.step(before.clone().set("action", torch.zeros(1, dtype=torch.long))).get("next")
    fresh = CrowdNavEnv(batch_size=1, scenario="circle_crossing", n_dynamic=5)
    fresh.reset()
    expected = fresh.step(before.clone().set("action", torch.zeros(1, dtype=torch.long))).get("next")
    assert torch.equal(again.get(("humans", "state")), expected.get(("humans", "state")))


@pytest.mark.parametrize("overrides", [{}, {"human": {"randomize_attributes": True}}, {"robot": {"kinematics": "unicycle"}},
                                       {"action_mode": "continuous"}, {"reward": {"kind": "sgd3qn"}}])
def test_the_gymnasium_view_steps_the_very_trajectory_of_the_env(overrides):
    """The Gymnasium view steps NumPy arrays without tensordicts; observations, rewards and ends are
    the bits CrowdNavEnv(batch_size=1) produces for the same actions."""
    import numpy as np

    from astg_rl.envs.gym import CrowdNavGymEnv

    view, env = CrowdNavGymEnv(None, **overrides), CrowdNavEnv(batch_size=1, **overrides)
    obs, _ = view.reset(seed=3)
    env.set_seed(3)
    td = env.reset()
    gen = np.random.default_rng(0)
    for _ in range(120):
        if env.cfg.action_mode == "discrete":
            action = int(gen.integers(env.cfg.action_count))
            td.set("action", torch.tensor([action]))
        else:
            action = gen.uniform(-1.2, 1.2, 2).astype(np.float32)
            td.set("action", torch.from_numpy(action)[None])
        obs, reward, terminated, truncated, info = view.step(action)
        td = env.step(td).get("next")
        assert obs["robot"].tobytes() == td.get(("robot", "state"))[0].numpy().tobytes()
        assert obs["history"].tobytes() == td.get(("humans", "history"))[0].numpy().tobytes()
        assert np.float32(reward) == td.get("reward")[0, 0].item()
        assert (terminated, truncated) == (td.get("terminated").item(), td.get("truncated").item())
        if terminated or truncated:
            obs, _ = view.reset()
            td = env.reset()
