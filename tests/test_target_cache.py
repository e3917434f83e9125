"""The target network's output at s' cached per target copy: the same loss as computing it per batch,
row values independent of how rows are batched, and a cache that follows every target copy."""

import pytest
import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.learning.factories import REPLAY_KEYS
from astg_rl.learning.losses import TARGET_OUTPUT, DeepVLoss, DoubleDQNLoss
from astg_rl.learning.target_cache import TargetCache
from astg_rl.models import make_model


def transitions(n_worlds=40, steps=10, seed=0):
    """Real transitions [n_worlds * steps] of random actions in the training world."""
    torch.manual_seed(seed)
    env = CrowdNavEnv(batch_size=n_worlds, scenario="train_mix", seed=seed)
    rollout = env.rollout(steps, break_when_any_done=False)
    return rollout.reshape(-1).select(*REPLAY_KEYS).clone()


@pytest.mark.parametrize("model,loss_cls", [("astg", DeepVLoss), ("sarl", DeepVLoss), ("sgdqn", DoubleDQNLoss)])
def test_the_cached_loss_equals_the_per_batch_loss(model, loss_cls):
    torch.manual_seed(1)
    loss = loss_cls(make_model(model), 0.97)
    with torch.no_grad():  # a target that differs from the online net, as between two copies
        for p in loss.target_network.parameters():
            p.add_(0.05 * torch.randn_like(p))
    data = transitions()
    batch = data[torch.randperm(data.shape[0])[:100]]
    per_batch = loss(batch.clone()).get("loss_value")
    cached = loss(TargetCache(loss).annotate(batch.clone())).get("loss_value")
    assert torch.allclose(per_batch, cached, rtol=1e-5, atol=1e-8)
    assert torch.allclose(loss.td_target(batch.clone()), loss.td_target(TargetCache(loss).annotate(batch.clone())),
                          rtol=1e-5, atol=1e-6)


def test_a_rows_cached_value_does_not_depend_on_its_neighbours():
    loss = DeepVLoss(make_model("astg"), 0.97)
    data = transitions()
    cache = TargetCache(loss, chunk=64)
    whole = cache.outputs(data)
    shifted = cache.outputs(data[37:])  # other chunk boundaries and other neighbours
    assert torch.equal(whole[37:], shifted)
    reversed_rows = cache.outputs(data.flip(0))
    assert torch.equal(whole, reversed_rows.flip(0))


def test_refresh_writes_the_current_target_outputs_of_every_stored_row():
    loss = DeepVLoss(make_model("sarl"), 0.97)
    cache = TargetCache(loss, chunk=64)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(300), batch_size=10)
    data = transitions()
    buffer.extend(cache.annotate(data[:250].clone()))
    buffer.extend(cache.annotate(data[250:].clone()))  # wraps: 400 rows into 300
    with torch.no_grad():
        for p in loss.target_network.parameters():
            p.mul_(0.5)  # a target copy
    cache.refresh(buffer)
    rows = buffer.storage._storage
    assert torch.equal(rows.get(TARGET_OUTPUT), cache.outputs(rows))
    sample = buffer.sample()
    assert torch.allclose(sample.get(TARGET_OUTPUT), loss.target_outputs(sample.get("next")), rtol=1e-5, atol=1e-6)


def test_a_rebuilt_buffer_without_the_entry_gets_it_on_refresh():
    loss = DeepVLoss(make_model("rgl"), 0.97)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(500), batch_size=10)
    buffer.extend(transitions()[:200])  # as the replay log rebuilds it: no cached entry
    TargetCache(loss).refresh(buffer)
    assert buffer.sample().get(TARGET_OUTPUT).shape == (10, 1)
