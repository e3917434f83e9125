"""The ``make_*`` factories of the training script: one component each, from a :class:`TrainConfig`."""

from __future__ import annotations

import dataclasses
from contextlib import contextmanager
from typing import Iterator

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv, check_placement
from astg_rl.learning.algorithms import make_loss as make_algorithm_loss
from astg_rl.learning.config import TrainConfig
from astg_rl.models.factory import make_model
from astg_rl.policies.lookahead import LookaheadActor

# what a transition in the replay buffer holds: the observation, the action, and what followed
REPLAY_KEYS = (*OBSERVATION_KEYS, "action", ("next", "reward"), ("next", "terminated"),
               *[("next", *((k,) if isinstance(k, str) else k)) for k in OBSERVATION_KEYS])


def make_value_net(cfg: TrainConfig):
    """The model of ``cfg.model`` on ``cfg.device`` (compiled with ``cfg.compile``), sized for the env's actions."""
    model = make_model(cfg.model, action_count=cfg.env.action_count).to(cfg.device)
    return torch.compile(model) if cfg.compile else model


def make_actor(cfg: TrainConfig, model, env: CrowdNavEnv) -> LookaheadActor:
    """The exploring lookahead actor, seeded by the run's seed; its reward estimate is the training
    reward (``env`` is a training env)."""
    return LookaheadActor.for_algorithm(model, env, cfg.algorithm, epsilon=cfg.algorithm.epsilon_start, seed=cfg.seed)


def make_loss(cfg: TrainConfig, model):
    """The algorithm's loss (it holds the frozen target copy)."""
    return make_algorithm_loss(cfg.algorithm, model, cfg.env.step_discount(cfg.algorithm.gamma))


def make_buffer(cfg: TrainConfig) -> TensorDictReplayBuffer:
    return TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.algorithm.buffer_size),
                                  batch_size=cfg.algorithm.batch_size)


def make_collector(cfg: TrainConfig, actor: LookaheadActor):
    """A TorchRL collector that runs rounds of env_batch worlds × max_steps steps, reset each round."""
    from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector

    frames = cfg.env_batch * cfg.env.max_steps
    make_env = EnvFactory(train_env_config(cfg), cfg.env_batch)
    backend = cfg.collector.backend
    common = dict(frames_per_batch=frames, total_frames=-1, reset_at_each_iter=True,
                  auto_register_policy_transforms=False)
    if backend == "sync":
        collector = Collector(make_env, actor, **common)
    elif backend in ("multisync", "multiasync"):
        # the default file-descriptor sharing fails to rebuild some storages in spawned workers here
        # ("unable to resize file ... Invalid argument"); shared files work
        torch.multiprocessing.set_sharing_strategy("file_system")
        cls = MultiSyncCollector if backend == "multisync" else MultiAsyncCollector
        collector = cls([make_env] * cfg.collector.workers, actor, **common)
    else:  # ray (the config check has made sure Ray is installed)
        from torchrl.collectors.distributed import RayCollector

        collector = RayCollector([make_env] * cfg.collector.workers, actor, frames_per_batch=frames,
                                 total_frames=-1, reset_at_each_iter=True)
    collector.set_seed(cfg.seed)
    return collector


class EnvFactory:
    """Picklable env constructor for worker processes."""

    def __init__(self, env_cfg: EnvConfig, batch: int):
        self.env_cfg, self.batch = env_cfg, batch

    def __call__(self) -> CrowdNavEnv:
        torch.set_num_threads(1)
        return CrowdNavEnv(self.env_cfg, batch_size=self.batch, phase="train")


@contextmanager
def shutting_down(collector) -> Iterator:
    """Shuts the collector (and its worker processes) down however the block ends."""
    try:
        yield collector
    finally:
        collector.shutdown()


def check_run_placement(cfg: TrainConfig) -> None:
    """Places the first worlds of the phases the training env's own check leaves out (imitation;
    validation and test with the eval seed), so that a crowd that does not fit fails before the run
    starts, not in the middle."""
    check_placement(cfg.env, ("imitation",))
    check_placement(eval_env_config(cfg), ("val", "test"))


def train_env_config(cfg: TrainConfig) -> EnvConfig:
    """The env the run trains in (collection, imitation's returns, the lookahead's reward estimate):
    ``cfg.env`` paying the algorithm's training reward (``algorithm.reward``; null: the env's own)."""
    reward = cfg.algorithm.train_reward
    return cfg.env if reward is None else dataclasses.replace(cfg.env, reward=reward)


def eval_env_config(cfg: TrainConfig) -> EnvConfig:
    """The env of validation and test: ``cfg.env`` (its own reward, whatever the training reward) with
    the fixed ``eval.seed``, so that runs of any training seed are validated and tested on the same
    worlds and every method's metrics mean the same."""
    return dataclasses.replace(cfg.env, seed=cfg.eval.seed)
