"""The value networks of SPEC §3: shapes, invariances, masking, gradients, layers, configs."""

import math

import pytest
import torch
from tensordict import TensorDict

from astg_rl.envs.config import ConfigError
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import lookahead
from astg_rl.models import (
    GRAPH_LAYERS, MODELS, ASTGConfig, SpatialGraph, load_model_config, make_astg, make_graph_layer, make_model,
)

MODEL_NAMES = sorted(MODELS)


@pytest.fixture(scope="module")
def states():
    """Observations [4] of the training world after a few steps (so velocities and windows vary)."""
    env = CrowdNavEnv(batch_size=4, scenario="train_mix", seed=2)
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        td = env.step(td.set("action", torch.randint(1, 81, (4,), generator=gen))).get("next")
    return env, td.select(("robot", "state"), ("humans", "state"), ("humans", "history"), ("humans", "mask"),
                          ("humans", "static"), "step_count")


def value(model, td):
    return model(td.clone()).get("state_value")


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_output_shapes_at_any_leading_dims(name, states):
    env, td = states
    torch.manual_seed(0)
    model = make_model(name)
    assert value(model, td[0]).shape == (1,)
    assert value(model, td).shape == (4, 1)
    candidates = lookahead(td, env.actions, env.cfg)
    assert value(model, candidates).shape == (4, 81, 1)
    if name == "sgdqn":
        assert model(td.clone()).get("action_value").shape == (4, 81)


def _permute(td, perm):
    out = td.clone()
    for key in [("humans", "state"), ("humans", "history"), ("humans", "mask"), ("humans", "static")]:
        out.set(key, td.get(key)[:, perm])
    return out


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_permuting_humans_leaves_the_value_unchanged(name, states):
    _, td = states
    torch.manual_seed(0)
    model = make_model(name)
    perm = torch.tensor([3, 0, 6, 1, 5, 2, 4])
    assert torch.allclose(value(model, td), value(model, _permute(td, perm)), atol=1e-5)


def _rigid_motion(td, angle, shift):
    rot = torch.tensor([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    out = td.clone()
    robot = out.get(("robot", "state"))
    robot[..., 0:2] = robot[..., 0:2] @ rot.T + shift
    robot[..., 2:4] = robot[..., 2:4] @ rot.T
    robot[..., 5:7] = robot[..., 5:7] @ rot.T + shift
    for key in [("humans", "state"), ("humans", "history")]:
        x = out.get(key)
        x[..., 0:2] = x[..., 0:2] @ rot.T + shift
        x[..., 2:4] = x[..., 2:4] @ rot.T
    return out


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_translating_and_rotating_the_world_leaves_the_value_unchanged(name, states):
    _, td = states
    torch.manual_seed(0)
    model = make_model(name)
    moved = _rigid_motion(td, angle=2.3, shift=torch.tensor([5.0, -3.0]))
    assert not torch.allclose(moved.get(("humans", "state")), td.get(("humans", "state")))
    assert torch.allclose(value(model, td), value(model, moved), atol=1e-4)


def _pad(td, extra=2):
    """Adds ``extra`` padded humans with junk values and mask False."""
    b, n = td.get(("humans", "mask")).shape
    h = td.get(("humans", "history")).shape[-2]
    out = TensorDict({
        ("robot", "state"): td.get(("robot", "state")),
        ("humans", "state"): torch.cat([td.get(("humans", "state")), torch.randn(b, extra, 5) * 3], 1),
        ("humans", "history"): torch.cat([td.get(("humans", "history")), torch.randn(b, extra, h, 5) * 3], 1),
        ("humans", "mask"): torch.cat([td.get(("humans", "mask")), torch.zeros(b, extra, dtype=torch.bool)], 1),
        ("humans", "static"): torch.cat([td.get(("humans", "static")), torch.zeros(b, extra, dtype=torch.bool)], 1),
    }, batch_size=[b])
    return out


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_a_padded_masked_human_leaves_the_value_unchanged(name, states):
    _, td = states
    torch.manual_seed(0)
    model = make_model(name)
    padded = _pad(td)
    assert torch.allclose(value(model, td), value(model, padded), atol=1e-5)
    out = model(padded.clone())
    if name.startswith("astg") or name == "sarl":
        social = out.get(("attention", "social"))
        assert (social[:, -2:] == 0).all() and torch.allclose(social.sum(-1), torch.ones(4))


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_no_humans_at_all(name, states):
    _, td = states
    empty = td.clone()
    for key in [("humans", "state"), ("humans", "history"), ("humans", "mask"), ("humans", "static")]:
        empty.set(key, td.get(key)[:, :0])
    v = value(make_model(name), empty)
    assert v.shape == (4, 1) and torch.isfinite(v).all()


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_every_parameter_receives_a_gradient(name, states):
    _, td = states
    torch.manual_seed(0)
    model = make_model(name)
    out = model(td.clone())
    loss = out.get("state_value").pow(2).sum()
    if name == "sgdqn":
        loss = loss + out.get("action_value").pow(2).sum()
    loss.backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert not missing, missing


@pytest.mark.parametrize("layer", sorted(GRAPH_LAYERS))
def test_every_registry_layer_runs_inside_astg(layer, states):
    env, td = states
    torch.manual_seed(0)
    model = make_model("astg", spatial_layer=layer, temporal_layer=layer)
    assert value(model, lookahead(td, env.actions, env.cfg)).shape == (4, 81, 1)
    perm = torch.tensor([6, 5, 4, 3, 2, 1, 0])
    assert torch.allclose(value(model, td), value(model, _permute(td, perm)), atol=1e-5)
    out = model(td.clone())
    spatial = out.get(("attention", "spatial"))
    assert spatial.shape == (4, 7, 7)


def test_swapping_a_layer_in_composition_code(states):
    _, td = states
    cfg = ASTGConfig()
    torch.manual_seed(0)
    model = make_astg(cfg)
    before = value(model, td)
    model.module[1] = SpatialGraph(cfg.spatial_mlp, make_graph_layer("gatv2", 64, 64))
    assert type(model.module[1].layer).__name__ == "GATv2Layer"
    after = model(td.clone())
    assert after.get("state_value").shape == (4, 1) and not torch.allclose(after.get("state_value"), before)
    assert after.get(("attention", "spatial")).shape == (4, 7, 7)


@pytest.mark.parametrize("name,count", [("astg", 94_264), ("astg_spatial", 73_047), ("astg_temporal", 57_719),
                                        ("sarl", 96_502), ("rgl", 38_443), ("sgdqn", 80_020),
                                        ("cadrl", 27_401), ("lstm_rl", 46_851), ("om_sarl", 98_902)])
def test_parameter_counts_pin_the_spec_sizes(name, count):
    from astg_rl.models import parameter_count

    assert parameter_count(make_model(name)) == count


def test_attention_rows_are_distributions(states):
    _, td = states
    out = make_model("astg")(td.clone())
    for key in [("attention", "spatial"), ("attention", "temporal")]:
        assert torch.allclose(out.get(key).sum(-1), torch.ones(4, 7), atol=1e-5)
    assert out.get(("attention", "social")).shape == (4, 7)


def test_sgdqn_dueling_mean_is_per_state(states):
    env, td = states
    torch.manual_seed(0)
    out = make_model("sgdqn")(lookahead(td, env.actions, env.cfg))
    q, v = out.get("action_value"), out.get("state_value")
    assert q.shape == (4, 81, 81)
    assert torch.allclose(q.mean(-1, keepdim=True), v, atol=1e-5)  # every state on its own
    assert not torch.allclose(v[:, :1], v)  # and the states differ


def test_sgdqn_humans_do_not_receive_from_the_robot(states):
    _, td = states
    out = make_model("sgdqn")(td.clone())
    w = out.get(("attention", "graph1"))  # [4, 8, 8], node 0 is the robot
    assert (w[:, 1:, 0] == 0).all() and (w[:, 0, 1:] > 0).all()


def test_ablations_have_only_their_branch(states):
    _, td = states
    spatial = make_model("astg_spatial")(td.clone())
    temporal = make_model("astg_temporal")(td.clone())
    assert ("embeddings", "spatial") in spatial.keys(True) and ("embeddings", "temporal") not in spatial.keys(True)
    assert ("embeddings", "temporal") in temporal.keys(True) and ("embeddings", "spatial") not in temporal.keys(True)


def test_every_shipped_model_config_builds():
    for name in MODEL_NAMES:
        cfg = load_model_config(name)
        assert cfg["name"] == name
        make_model(cfg)


@pytest.mark.parametrize("kwargs,message", [
    ({"name": "transformer"}, "model.name: unknown model"),
    ({"name": "astg", "spatial_layr": "gat"}, "model.spatial_layr: unknown key"),
    ({"name": "astg", "spatial_layer": "gin"}, "model.spatial_layer: unknown graph layer 'gin'"),
    ({"name": "astg", "branches": ["spatial", "social"]}, "model.branches"),
    ({"name": "sarl", "mlp1": []}, "model.mlp1: must be a non-empty list"),
    ({"name": "astg", "gru_hidden": 0}, "model.gru_hidden: must be a positive integer"),
    ({"name": "astg", "temporal_layer": "gcn", "layer_kwargs": {"negative_slope": 0.1}}, "graph layer 'gcn'"),
])
def test_bad_model_configs_name_the_problem(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        make_model(kwargs)


def test_the_readme_composition_example_runs(states):
    from tensordict.nn import TensorDictSequential

    from astg_rl.models import CROWD, SPATIAL, TEMPORAL, RobotCentricFeatures, SocialAttention, TemporalGraph, ValueHead
    from astg_rl.models.features import ROBOT_DIM, ROBOT_FEATURES

    env, td = states
    astg = TensorDictSequential(
        RobotCentricFeatures(),
        SpatialGraph(layer=make_graph_layer("gatv2", 64, 64)),
        TemporalGraph(),
        SocialAttention([SPATIAL, TEMPORAL], embedding_dim=96),
        ValueHead([ROBOT_FEATURES, CROWD], in_dim=ROBOT_DIM + 96),
    )
    assert astg(lookahead(td, env.actions, env.cfg))["state_value"].shape == (4, 81, 1)
    assert sum(p.numel() for p in astg.parameters()) > 0


def test_a_new_registered_layer_is_usable_by_name(states):
    from astg_rl.models import GraphLayer, register_graph_layer
    from astg_rl.models.layers import GRAPH_LAYERS

    class MeanLayer(GraphLayer):
        def forward(self, x, adj):
            w = adj.float() / adj.float().sum(-1, keepdim=True).clamp_min(1)
            return w @ x, w

    register_graph_layer("mean", MeanLayer)
    try:
        _, td = states
        assert value(make_model("astg", spatial_layer="mean"), td).shape == (4, 1)
    finally:
        GRAPH_LAYERS.pop("mean")


def test_the_no_grad_gru_path_matches_nn_gru():
    from astg_rl.models.astg import gru_last_hidden

    torch.manual_seed(0)
    gru = torch.nn.GRU(32, 32, batch_first=True)
    x = torch.randn(50, 4, 32)
    with torch.no_grad():
        assert torch.allclose(gru_last_hidden(gru, x), gru(x)[1][-1], atol=1e-6)


def test_astg_values_agree_with_and_without_grad(states):
    env, td = states
    torch.manual_seed(0)
    model = make_model("astg")
    candidates = lookahead(td, env.actions, env.cfg)
    with_grad = model(candidates.clone()).get("state_value")
    with torch.no_grad():
        without = model(candidates.clone()).get("state_value")
    assert torch.allclose(with_grad, without, atol=1e-5)


def _reference_astg_values(model, td):
    from astg_rl.models.plain import plain_astg_value

    return plain_astg_value(model, td.get(("robot", "state")), td.get(("humans", "state")),
                            td.get(("humans", "history")), td.get(("humans", "mask")))


@pytest.mark.slow
def test_the_fast_lookahead_picks_the_reference_greedy_action():
    """The lookahead's value (split first layers, unrolled GRU) against the plain formulation, on
    1280 states x 81 candidates: the same greedy action on >= 99.9% of states."""
    torch.manual_seed(0)
    model = make_model("astg")
    env = CrowdNavEnv(batch_size=64, scenario="circle_crossing", n_dynamic=5, seed=3)
    td, agree, total = env.reset(), 0, 0
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for _ in range(20):
            candidates = lookahead(td, env.actions, env.cfg)
            fast = model(candidates.clone(False)).get("state_value").squeeze(-1)
            slow = _reference_astg_values(model, candidates).squeeze(-1)
            assert torch.allclose(fast, slow, atol=1e-5)
            agree += int((fast.argmax(-1) == slow.argmax(-1)).sum())
            total += fast.shape[0]
            td.set("action", torch.randint(0, 81, (64,), generator=gen))
            _, td = env.step_and_maybe_reset(td)
    assert agree / total >= 0.999, f"{agree}/{total}"


def test_cadrl_values_the_state_by_its_most_dangerous_human(states):
    """CADRL among several humans (CrowdNav): V(s) is the smallest of the pair values V(self, human i),
    and the state with only that human (the others masked) has the same value."""
    from astg_rl.models.cadrl import PAIR_VALUES

    _, td = states
    torch.manual_seed(0)
    model = make_model("cadrl")
    out = model(td.clone())
    pairs = out.get(PAIR_VALUES)
    assert torch.equal(out.get("state_value").squeeze(-1), pairs.min(-1).values)
    alone = td.clone()
    alone.set(("humans", "mask"), torch.nn.functional.one_hot(pairs.argmin(-1), pairs.shape[-1]).bool())
    assert torch.allclose(value(model, alone), out.get("state_value"), atol=1e-6)


def test_lstm_rl_reads_the_real_humans_from_the_farthest_to_the_closest(states):
    """LSTM-RL's crowd feature is its LSTM run over the real humans' joint states sorted by distance,
    closest last (CrowdNav's order); padding is skipped."""
    from astg_rl.models.features import HUMAN_FEATURES, ROBOT_FEATURES, sarl_self_state
    from astg_rl.models.blocks import CROWD

    _, td = states
    torch.manual_seed(0)
    model = make_model("lstm_rl")
    padded = _pad(td)
    out = model(padded.clone())
    cell = model[1].cell
    for b in range(4):
        humans, mask = out.get(HUMAN_FEATURES)[b], padded.get(("humans", "mask"))[b]
        own = sarl_self_state(out.get(ROBOT_FEATURES)[b])
        real = humans[mask]
        h = c = torch.zeros(1, cell.hidden_size)
        for i in real[:, 5].argsort(descending=True).tolist():
            h, c = cell(torch.cat([own, real[i]]).unsqueeze(0), (h, c))
        assert torch.allclose(out.get(CROWD)[b], h[0], atol=1e-6)


def test_om_sarl_occupancy_map_cells_follow_the_human_heading():
    """OM-SARL's map (CrowdNav's build_occupancy_maps): 4 x 4 cells of 1 m centred on each human, x
    along its velocity; a neighbour 1.5 m ahead and 0.5 m left of a human walking along +x is in cell
    (row 2, column 3); with the human walking along +y the same neighbour is in (row 0, column 2).
    Masked humans and humans outside the grid mark nothing."""
    from tensordict import TensorDict

    from astg_rl.models.features import HUMAN_FEATURES
    from astg_rl.models.sarl import OCCUPANCY, OccupancyMaps

    def grid(velocity):
        humans = torch.zeros(1, 4, 7)
        humans[0, 0, 2:4] = torch.tensor(velocity)
        humans[0, 1, 0:2] = torch.tensor([1.5, 0.5])  # the neighbour
        humans[0, 2, 0:2] = torch.tensor([0.5, 0.5])  # masked
        humans[0, 3, 0:2] = torch.tensor([9.0, 0.0])  # outside every grid but its own
        td = TensorDict({HUMAN_FEATURES: humans, ("humans", "mask"): torch.tensor([[True, True, False, True]])}, [1])
        return OccupancyMaps(4, 1.0, 1)(td).get(OCCUPANCY)[0, 0].reshape(4, 4)

    ahead = grid([1.0, 0.0])
    assert ahead[2, 3] == 1 and ahead.sum() == 1
    left = grid([0.0, 0.7])
    assert left[0, 2] == 1 and left.sum() == 1


def test_om_sarl_three_channel_map_holds_the_mean_velocity_in_the_grid_frame():
    """om_channels=3 (CrowdNav's om_channel_size 3): per cell [occupied, mean vx, mean vy] of the humans in
    it, in the centre human's frame. Two neighbours in cell (row 2, column 3) of a human walking along +x,
    moving at (0.2, 0.4) and (0.4, 0.0): that cell holds [1, 0.3, 0.2]; with the human walking along +y,
    both are in cell (row 0, column 2) and their mean velocity is seen rotated by −90°: (0.2, −0.3)."""
    from tensordict import TensorDict

    from astg_rl.models.features import HUMAN_FEATURES
    from astg_rl.models.sarl import OCCUPANCY, OccupancyMaps

    humans = torch.zeros(1, 3, 7)
    humans[0, 0, 2:4] = torch.tensor([1.0, 0.0])
    humans[0, 1, 0:4] = torch.tensor([1.5, 0.5, 0.2, 0.4])
    humans[0, 2, 0:4] = torch.tensor([1.6, 0.6, 0.4, 0.0])
    mask = torch.ones(1, 3, dtype=torch.bool)
    maps = OccupancyMaps(4, 1.0, 3)(TensorDict({HUMAN_FEATURES: humans, ("humans", "mask"): mask}, [1])).get(OCCUPANCY)
    assert maps.shape == (1, 3, 48)
    cells = maps[0, 0].reshape(16, 3)
    assert cells[2 * 4 + 3].tolist() == pytest.approx([1.0, 0.3, 0.2])
    assert cells[torch.arange(16) != 11].abs().sum() == 0
    humans[0, 0, 2:4] = torch.tensor([0.0, 1.0])  # the centre human turns to +y: x' = y, y' = −x
    turned = OccupancyMaps(4, 1.0, 3)(TensorDict({HUMAN_FEATURES: humans, ("humans", "mask"): mask}, [1])).get(OCCUPANCY)
    cell = turned[0, 0].reshape(16, 3)
    assert cell[:, 0].nonzero().flatten().tolist() == [0 * 4 + 2]
    assert cell[2, 1:].tolist() == pytest.approx([0.2, -0.3])
    model = make_model("om_sarl", om_channels=3)
    states = CrowdNavEnv(batch_size=2, scenario="train_mix").reset()
    assert model(states).get("state_value").shape == (2, 1)
