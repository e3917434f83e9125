"""The ``make_*`` factories of the training script: one component each, from a :class:`TrainConfig`."""

from __future__ import annotations

import dataclasses
import sys
from contextlib import contextmanager
from typing import Iterator

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv, check_placement
from astg_rl.envs.registry import SCENARIOS
from astg_rl.learning.algorithms import make_loss as make_algorithm_loss
from astg_rl.learning.config import TrainConfig
from astg_rl.models.factory import make_model
from astg_rl.policies.lookahead import LookaheadActor

# what a transition in the replay buffer holds: the observation, the action, and what followed
REPLAY_KEYS = (*OBSERVATION_KEYS, "action", ("next", "reward"), ("next", "terminated"),
               *[("next", *((k,) if isinstance(k, str) else k)) for k in OBSERVATION_KEYS])


def make_value_net(cfg: TrainConfig):
    """The model of ``cfg.model`` on ``cfg.device`` (compiled with ``cfg.compile``), sized for the env's actions."""
    model = make_model(cfg.model, action_count=cfg.env.action_count, kinematics=cfg.env.robot.kinematics).to(cfg.device)
    return torch.compile(model) if cfg.compile else model


def make_actor(cfg: TrainConfig, model, env: CrowdNavEnv) -> LookaheadActor:
    """The exploring lookahead actor, seeded by the run's seed; its reward estimate is the training
    reward (``env`` is a training env)."""
    return LookaheadActor.for_planner(model, env, cfg.algorithm.planner_config, epsilon=cfg.algorithm.epsilon_start,
                                      seed=cfg.seed)


def make_loss(cfg: TrainConfig, model):
    """The algorithm's loss (it holds the frozen target copy)."""
    return make_algorithm_loss(cfg.algorithm, model, cfg.env.step_discount(cfg.algorithm.gamma))


def make_buffer(cfg: TrainConfig) -> TensorDictReplayBuffer:
    return TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.algorithm.buffer_size),
                                  batch_size=cfg.algorithm.batch_size)


def make_collector(cfg: TrainConfig, actor: LookaheadActor):
    """A TorchRL collector that runs rounds of env_batch worlds × max_steps steps per worker, reset each
    round: one process (sync), worker processes (multisync: a round of every worker; multiasync: a round
    of whichever worker is ready) or Ray actors (ray: a round of every actor)."""
    from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector

    round_frames = cfg.env_batch * cfg.env.max_steps  # one worker's round: every world runs to max_steps
    make_env = EnvFactory(train_env_config(cfg), cfg.env_batch)
    backend, workers = cfg.collector.backend, cfg.collector.workers
    common = dict(reset_at_each_iter=True)  # every round starts from fresh worlds
    if backend == "sync":
        collector = Collector(make_env, actor, frames_per_batch=round_frames, total_frames=-1,
                              auto_register_policy_transforms=False, **common)
    elif backend in ("multisync", "multiasync"):
        # the default file-descriptor sharing fails to rebuild some storages in spawned workers here
        # ("unable to resize file ... Invalid argument"); shared files work
        torch.multiprocessing.set_sharing_strategy("file_system")
        # MultiSyncCollector splits frames_per_batch over its workers, MultiAsyncCollector gives each its own
        cls, frames = (MultiSyncCollector, round_frames * workers) if backend == "multisync" else \
            (MultiAsyncCollector, round_frames)
        collector = cls([make_env] * workers, actor, frames_per_batch=frames, total_frames=-1,
                        auto_register_policy_transforms=False, **common)
    else:  # ray (the config check has made sure Ray is installed)
        collector = make_ray_collector(cfg, make_env, actor, round_frames, common)
    collector.set_seed(cfg.seed)
    return collector


def make_ray_collector(cfg: TrainConfig, make_env: "EnvFactory", actor: LookaheadActor, round_frames: int,
                       common: dict):
    """TorchRL's RayCollector: ``collector.workers`` actors, each a round per batch (``sync``), on the Ray
    cluster at ``collector.ray_address`` or on a local Ray of ``collector.workers`` CPUs. The weights
    (and the exploration rate, a buffer of the actor) travel through Ray's object store before each round
    (TorchRL's RayWeightUpdater); its default weight sync, a Gloo process group, timed out on the local
    Ray of a loaded 2-core machine."""
    from tensordict import TensorDict
    from torchrl.collectors import RayWeightUpdater
    from torchrl.collectors.distributed import RayCollector

    class CollectorsWeightUpdater(RayWeightUpdater):  # finds the remote collectors once they exist
        def register_collector(self, collector) -> None:
            super().register_collector(collector)
            self.remote_collectors = collector.remote_collectors
            self._batches_since_weight_update = [0] * len(self.remote_collectors)

    address = cfg.collector.ray_address
    init = {"address": address} if address else {"num_cpus": cfg.collector.workers}
    init["object_store_memory"] = None if address else 200 * 2**20  # a local Ray: small weights and rounds
    init["include_dashboard"] = False
    weights = TensorDict.from_module(actor).data
    return RayCollector([make_env] * cfg.collector.workers, actor, frames_per_batch=round_frames * cfg.collector.workers,
                        sync=True, ray_init_config=init, weight_updater=CollectorsWeightUpdater(weights, []),
                        remote_configs={"num_cpus": 1, "memory": 2 * 2**30},
                        collector_kwargs={"auto_register_policy_transforms": False},
                        total_frames=sys.maxsize, **common)  # RayCollector reads -1 as "none at all"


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
    for _, env in validation_env_configs(cfg):
        check_placement(env, ("val",))
    check_placement(test_env_config(cfg), ("test",))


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


def validation_env_configs(cfg: TrainConfig) -> list[tuple[str, EnvConfig]]:
    """The worlds a validation runs on, as (label, env): the training world ("", :func:`eval_env_config`),
    then each suite column of ``algorithm.val_scenarios`` in the run's env (its robot, reward, seed)."""
    from astg_rl.eval.suite import column_env, suite_column

    base = eval_env_config(cfg)
    labels = [str(label) for label in cfg.algorithm.val_scenarios]  # 15 is the column "15"
    return [("", base)] + [(label, column_env(base, suite_column(label))) for label in labels]


def test_env_config(cfg: TrainConfig) -> EnvConfig:
    """The env of the run's final test: :func:`eval_env_config` in the scenario the training scenario
    is tested on (itself, but for ``eth_ucy_loo``: its held-out scene)."""
    env = eval_env_config(cfg)
    return dataclasses.replace(env, scenario=SCENARIOS[env.scenario].test_scenario(env))
