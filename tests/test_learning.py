"""The lookahead actor, the ε schedule and the TD targets of SPEC §2-3."""

import copy

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import lookahead
from astg_rl.learning.algorithms import linear_epsilon
from astg_rl.policies.lookahead import LookaheadActor
from astg_rl.learning.losses import DeepVLoss, DoubleDQNLoss, TargetCopy
from astg_rl.models import make_model

GAMMA_BAR = 0.9 ** 0.25


@pytest.fixture(scope="module")
def world():
    env = CrowdNavEnv(batch_size=5, scenario="train_mix", seed=4)
    td = env.reset()
    for _ in range(6):
        td = env.step(td.set("action", torch.randint(1, 81, (5,), generator=torch.Generator().manual_seed(1)))).get("next")
    return env, td


def test_epsilon_schedule():
    assert linear_epsilon(0) == pytest.approx(0.5)
    assert linear_epsilon(2000) == pytest.approx(0.3)
    assert linear_epsilon(4000) == pytest.approx(0.1)
    assert linear_epsilon(10_000) == pytest.approx(0.1)


def test_lookahead_actor_picks_the_brute_force_argmax(world):
    env, td = world
    torch.manual_seed(0)
    model = make_model("sarl")
    actor = LookaheadActor(model, env.actions, env.cfg, GAMMA_BAR)
    chosen = actor(td.clone()).get("action")
    brute = torch.empty(5, 81)
    with torch.no_grad():
        for b in range(5):
            for a in range(81):
                one = lookahead(td[b:b + 1], env.actions[a:a + 1], env.cfg)  # [1, 1]
                brute[b, a] = one.get("reward").squeeze() + GAMMA_BAR * model(one).get("state_value").squeeze()
    assert torch.equal(chosen, brute.argmax(-1))
    assert torch.allclose(actor(td.clone()).get(("lookahead", "scores")), brute, atol=1e-5)


@pytest.mark.parametrize("model,planner", [("astg", "value"), ("sgdqn", "q_topk")])
def test_a_world_gets_its_scores_whatever_other_worlds_are_scored_with_it(world, model, planner):
    """What lets an evaluation skip finished worlds: scoring a subset of the worlds gives those worlds
    the scores of the full batch up to float rounding (the chunks of worlds differ), and the same action."""
    env, td = world
    big = td[torch.arange(12) % 5]
    torch.manual_seed(0)
    actor = LookaheadActor(make_model(model), env.actions, env.cfg, GAMMA_BAR, planner=planner)
    full = actor.scores(big)
    keep = torch.tensor([1, 2, 3, 7, 8, 11])
    part = actor.scores(big[keep])
    finite = torch.isfinite(full[keep])
    assert torch.equal(finite, torch.isfinite(part))
    assert torch.allclose(part[finite], full[keep][finite], atol=1e-5, rtol=0)
    assert torch.equal(part.argmax(-1), full[keep].argmax(-1))


def test_exploration_is_epsilon_greedy_and_off_when_deterministic(world):
    env, td = world
    big = td[torch.arange(400) % 5]  # 400 copies of the five worlds
    actor = LookaheadActor(make_model("rgl"), env.actions, env.cfg, GAMMA_BAR, epsilon=0.5, seed=3)
    greedy = actor.scores(big).argmax(-1)
    with set_exploration_type(ExplorationType.RANDOM):
        explored = actor(big.clone()).get("action")
    differs = (explored != greedy).float().mean().item()
    assert 0.4 < differs < 0.6  # ε·(80/81) of the actions are random and not the greedy one
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        assert torch.equal(actor(big.clone()).get("action"), greedy)


def test_sgdqn_planner_keeps_the_top_k_by_q(world):
    env, td = world
    torch.manual_seed(0)
    model = make_model("sgdqn")
    actor = LookaheadActor(model, env.actions, env.cfg, GAMMA_BAR, planner="q_topk", top_k=10)
    out = actor(td.clone())
    scores, action = out.get(("lookahead", "scores")), out.get("action")
    q = model(td.clone()).get("action_value")
    top = q.topk(10, -1).indices
    assert (torch.isfinite(scores).sum(-1) == 10).all()
    assert all(action[b] in top[b] for b in range(5))
    # the refined score of a kept action is (r̂ + γ̄V(ŝ') + Q) / 2 with V(ŝ') = max_a Q(ŝ', a)
    b, a = 0, int(top[0, 0])
    one = lookahead(td[b:b + 1], env.actions[a:a + 1], env.cfg)
    with torch.no_grad():
        v_next = model(one).get("action_value").max()
        expected = (one.get("reward").squeeze() + GAMMA_BAR * v_next + q[b, a]) / 2
    assert scores[b, a].item() == pytest.approx(expected.item(), abs=1e-5)


def _transitions(env, td, terminated, truncated):
    batch = td.clone()
    batch.set("action", torch.zeros(5, dtype=torch.long))
    nxt = env.step(batch.clone()).get("next")
    nxt.set("terminated", torch.tensor(terminated).reshape(5, 1))
    nxt.set("truncated", torch.tensor(truncated).reshape(5, 1))
    nxt.set("reward", torch.arange(5, dtype=torch.float32).reshape(5, 1) / 10)
    batch.set("next", nxt)
    return batch


def test_td_target_uses_the_target_network_and_the_terminal_mask(world):
    env, td = world
    torch.manual_seed(0)
    model = make_model("astg")
    frozen = copy.deepcopy(model)
    loss = DeepVLoss(model, GAMMA_BAR)
    with torch.no_grad():  # the online network moves on; the target must not follow
        for p in model.parameters():
            p.add_(0.05)
    batch = _transitions(env, td, [True, False, False, True, False], [False, False, True, False, False])
    target = loss.td_target(batch)
    with torch.no_grad():
        v_next = frozen(batch.get("next").clone()).get("state_value")
    reward = batch.get(("next", "reward"))
    expected = reward + GAMMA_BAR * v_next * torch.tensor([[0.0], [1.0], [1.0], [0.0], [1.0]])
    assert torch.allclose(target, expected, atol=1e-6)
    assert target[0].item() == pytest.approx(reward[0].item())  # terminated: no bootstrap
    assert target[2].item() != pytest.approx(reward[2].item())  # truncated: bootstrap kept


def test_target_copy_every_n_episodes(world):
    env, td = world
    model = make_model("sarl")
    loss = DeepVLoss(model, GAMMA_BAR)
    copier = TargetCopy(loss, every=50)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(1.0)
    batch = _transitions(env, td, [False] * 5, [False] * 5)
    before = loss.td_target(batch)
    assert not copier.step(episodes=49)
    assert torch.equal(loss.td_target(batch), before)
    assert copier.step(episodes=53)  # crossed 50: copied once, whatever the batch of episodes
    after = loss.td_target(batch)
    assert not torch.allclose(after, before)
    with torch.no_grad():
        online = model(batch.get("next").clone()).get("state_value")
    assert torch.allclose(after, batch.get(("next", "reward")) + GAMMA_BAR * online, atol=1e-6)
    assert not copier.step(episodes=99) and copier.step(episodes=100)


def test_deep_v_loss_is_the_mse_to_the_td_target_and_trains(world):
    env, td = world
    torch.manual_seed(0)
    model = make_model("sarl")
    loss = DeepVLoss(model, GAMMA_BAR)
    batch = _transitions(env, td, [False, True, False, False, True], [False] * 5)
    opt = torch.optim.Adam(loss.online_parameters(), lr=1e-2)
    first = loss(batch).get("loss_value").item()
    with torch.no_grad():
        v = model(td.clone()).get("state_value")
    assert first == pytest.approx(((v - loss.td_target(batch)) ** 2).mean().item(), rel=1e-5)
    for _ in range(50):  # the target network stays put, so this is plain regression
        opt.zero_grad()
        loss(batch).get("loss_value").backward()
        opt.step()
    assert loss(batch).get("loss_value").item() < first / 10


def test_double_dqn_target(world):
    env, td = world
    torch.manual_seed(0)
    model = make_model("sgdqn")
    frozen = copy.deepcopy(model)
    loss = DoubleDQNLoss(model, GAMMA_BAR)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.02 * torch.randn_like(p))
    batch = _transitions(env, td, [False, True, False, False, False], [False] * 5)
    with torch.no_grad():
        nxt = batch.get("next")
        best = model(nxt.clone()).get("action_value").argmax(-1, keepdim=True)  # online picks
        q_target = frozen(nxt.clone()).get("action_value").gather(-1, best)  # target evaluates
    mask = torch.tensor([[1.0], [0.0], [1.0], [1.0], [1.0]])
    expected = nxt.get("reward") + GAMMA_BAR * q_target * mask
    assert torch.allclose(loss.td_target(batch), expected, atol=1e-6)


def test_discounted_returns_stop_at_episode_ends():
    from astg_rl.learning.imitation import discounted_returns

    reward = torch.tensor([[0.0, 0.0, 1.0, 0.0, -0.25]])
    done = torch.tensor([[False, False, True, False, True]])
    out = discounted_returns(reward, done, 0.5)
    assert out.tolist() == [[0.25, 0.5, 1.0, -0.125, -0.25]]
    # what TorchRL's reward2go computes, up to the summation order
    from torchrl.objectives.value.functional import reward2go

    gen = torch.Generator().manual_seed(0)
    reward, done = torch.randn(8, 60, generator=gen), torch.rand(8, 60, generator=gen) < 0.05
    done[:, -1] = True
    theirs = reward2go(reward.unsqueeze(-1), done.unsqueeze(-1), 0.9 ** 0.25, time_dim=-2).squeeze(-1)
    assert torch.allclose(discounted_returns(reward, done, 0.9 ** 0.25), theirs, atol=1e-5)


def test_demonstrations_have_monte_carlo_values_and_do_not_depend_on_the_batch():
    from astg_rl.envs.config import load_env_config
    from astg_rl.envs.dynamics import EVENT_COLLISION, EVENT_SUCCESS
    from astg_rl.eval import run_episodes
    from astg_rl.learning.imitation import collect_demonstrations
    from astg_rl.policies import make_baseline

    cfg = load_env_config("train_mix")
    data = collect_demonstrations(cfg, 6, GAMMA_BAR, batch_size=4)
    added = []  # the progress bar's updates: the episodes each batch kept, 6 in all
    again = collect_demonstrations(cfg, 6, GAMMA_BAR, batch_size=3, on_episodes=added.append)
    assert (data == again).all()
    assert sum(added) == 6 and all(0 <= n <= 3 for n in added) and len(added) >= 2
    episodes = data.get("episode").unique().tolist()
    assert len(episodes) == 6
    # replay the same worlds with the same demonstrator: value of the first state = discounted return
    env = CrowdNavEnv(cfg, batch_size=2, action_mode="continuous")
    records = run_episodes(env, make_baseline("orca", env.cfg, safety_space=0.15), max(episodes) + 1,
                           phase="train", gamma=0.9)
    for ep in episodes:
        first = data[data.get("episode") == ep][0]
        assert first.get("step_count").item() == 0
        assert records["event"][ep].item() in (EVENT_SUCCESS, EVENT_COLLISION)
        assert first.get("value_target").item() == pytest.approx(records["discounted_return"][ep].item(), abs=1e-5)


def test_epsilon_is_a_buffer_so_worker_copies_receive_it(world):
    env, _ = world
    actor = LookaheadActor(make_model("rgl"), env.actions, env.cfg, GAMMA_BAR, epsilon=0.5)
    actor.epsilon = 0.25
    assert actor.state_dict()["_epsilon"].item() == pytest.approx(0.25)
    twin = LookaheadActor(make_model("rgl"), env.actions, env.cfg, GAMMA_BAR, epsilon=0.5)
    twin.load_state_dict(actor.state_dict())
    assert twin.epsilon == pytest.approx(0.25)


@pytest.mark.parametrize("model_name,planner", [("astg", "value"), ("sarl", "value"), ("sgdqn", "q_topk")])
def test_chunked_scoring_gives_the_unchunked_scores(model_name, planner):
    from astg_rl.envs.crowd_nav import CrowdNavEnv
    from astg_rl.models import make_model
    from astg_rl.policies.lookahead import LookaheadActor

    torch.manual_seed(0)
    env = CrowdNavEnv(batch_size=32, scenario="train_mix")
    model = make_model(model_name)
    whole = LookaheadActor.for_env(model, env, 0.9, planner=planner, chunk_states=10 ** 9)
    chunked = LookaheadActor.for_env(model, env, 0.9, planner=planner, chunk_states=200)  # 2 worlds per call
    td = env.reset()
    a, b = whole.scores(td.clone()), chunked.scores(td.clone())
    finite = torch.isfinite(a)
    assert torch.equal(finite, torch.isfinite(b))
    assert torch.allclose(a[finite], b[finite], atol=1e-5)
    assert (a.argmax(-1) == b.argmax(-1)).float().mean() >= 0.99
