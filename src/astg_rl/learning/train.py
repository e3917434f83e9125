"""``astg-train``: Deep V-learning of a crowd-navigation value network (SPEC §2), from Hydra configs.

    astg-train                                        # ASTG on the training world, the SPEC protocol
    astg-train experiment=quickstart                  # a few minutes
    astg-train model=sarl seed=1 env_batch=32
    astg-train -m model=astg,sarl seed=0,1,2          # a sweep
    astg-train resume=runs/astg-train_mix-s0-...      # continue a killed run from its last checkpoint

The script reads top to bottom: make components, imitation, collector, replay buffer, loss, logger,
main loop, final evaluation. Collection runs in rounds: every round resets all worlds and collects
env_batch × max_steps steps, so a checkpoint taken between rounds holds everything the next round
depends on, and a resumed run continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from tqdm import tqdm

from astg_rl.envs.config import ConfigError, EnvConfig
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import EVENT_COLLISION, EVENT_SUCCESS, EVENT_TIMEOUT
from astg_rl.envs.scenarios import PlacementError
from astg_rl.eval.metrics import summarize
from astg_rl.eval.rollout import run_episodes
from astg_rl.eval.tables import metrics_table
from astg_rl.io import write_json
from astg_rl.learning.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from astg_rl.learning.imitation import STATE_KEYS, VALUE_TARGET, collect_demonstrations
from astg_rl.learning.logger import RunLogger
from astg_rl.learning.lookahead import LookaheadActor, linear_epsilon
from astg_rl.learning.losses import DeepVLoss, DoubleDQNLoss, TargetCopy
from astg_rl.models.factory import make_model, model_config

CONFIG_DIR = str(Path(__file__).resolve().parent.parent / "configs")
REPLAY_KEYS = (*STATE_KEYS, "action", ("next", "reward"), ("next", "terminated"),
               *[("next", *((k,) if isinstance(k, str) else k)) for k in STATE_KEYS])


def _run_dir_resolver(resume: Any, default: str) -> str:
    return str(resume) if resume not in (None, "None", "null", "") else default


if not OmegaConf.has_resolver("astg_run_dir"):
    OmegaConf.register_new_resolver("astg_run_dir", _run_dir_resolver)


# ---------------------------------------------------------------------------- make components
def make_env_config(cfg: DictConfig) -> EnvConfig:
    data = OmegaConf.to_container(cfg.env, resolve=True)
    data["seed"] = int(cfg.seed)
    return EnvConfig.from_dict(data)


def discount_of(cfg: DictConfig, env_cfg: EnvConfig) -> float:
    """γ̄ = γ^{Δt·v_pref}."""
    return float(cfg.algorithm.gamma) ** (env_cfg.time_step * env_cfg.robot.v_pref)


def make_value_net(cfg: DictConfig):
    model = make_model(OmegaConf.to_container(cfg.model, resolve=True))
    if cfg.compile:
        model = torch.compile(model)
    return model


def make_actor(cfg: DictConfig, model, env: CrowdNavEnv, discount: float) -> LookaheadActor:
    alg = cfg.algorithm
    return LookaheadActor(model, env.actions, env.params, discount, planner=alg.planner, top_k=alg.top_k,
                          epsilon=float(alg.epsilon_start), seed=int(cfg.seed))


def make_loss(cfg: DictConfig, model, discount: float):
    """The algorithm's loss (``validate_config`` has checked its name)."""
    return (DeepVLoss if cfg.algorithm.loss == "deep_v" else DoubleDQNLoss)(model, discount)


def make_collector(cfg: DictConfig, env_cfg: EnvConfig, actor: LookaheadActor):
    """A TorchRL collector that runs rounds of env_batch worlds × max_steps steps, reset each round."""
    from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector

    batch = int(cfg.env_batch)
    frames = batch * env_cfg.max_steps
    make_env = _EnvFactory(env_cfg, batch)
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
        workers = int(cfg.collector.workers)
        collector = cls([make_env] * workers, actor, **common)
    else:  # ray (validate_config has checked the name and that Ray is installed)
        from torchrl.collectors.distributed import RayCollector

        collector = RayCollector([make_env] * int(cfg.collector.workers), actor, frames_per_batch=frames,
                                 total_frames=-1, reset_at_each_iter=True)
    collector.set_seed(int(cfg.seed))
    return collector


class _EnvFactory:
    """Picklable env constructor for worker processes."""

    def __init__(self, env_cfg: EnvConfig, batch: int):
        self.env_cfg, self.batch = env_cfg, batch

    def __call__(self) -> CrowdNavEnv:
        torch.set_num_threads(1)
        return CrowdNavEnv(self.env_cfg, batch_size=self.batch, phase="train")


# ---------------------------------------------------------------------------- run folder
def validate_config(cfg: DictConfig) -> None:
    """Fails on a bad env, model, algorithm or collector key before anything is written."""
    make_env_config(cfg)
    model_config(OmegaConf.to_container(cfg.model, resolve=True))
    if cfg.algorithm.loss not in ("deep_v", "double_dqn"):
        raise ConfigError(f"algorithm.loss: must be 'deep_v' or 'double_dqn', got {cfg.algorithm.loss!r}")
    if cfg.algorithm.planner not in ("value", "q_topk"):
        raise ConfigError(f"algorithm.planner: must be 'value' or 'q_topk', got {cfg.algorithm.planner!r}")
    if cfg.collector.backend not in ("sync", "multisync", "multiasync", "ray"):
        raise ConfigError(f"collector.backend: must be sync, multisync, multiasync or ray, got {cfg.collector.backend!r}")
    if cfg.collector.backend == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ConfigError("collector.backend: ray needs Ray installed (pip install ray)")
    at_least = {"env_batch": 1, "checkpoint_every_episodes": 1, "eval.batch": 1, "eval.episodes": 0,
                "collector.workers": 1, "algorithm.rl_episodes": 1, "algorithm.batch_size": 1,
                "algorithm.updates_per_episode": 1, "algorithm.buffer_size": 1, "algorithm.target_update_episodes": 1,
                "algorithm.val_every_episodes": 1, "algorithm.val_episodes": 1, "algorithm.top_k": 1,
                "algorithm.il_episodes": 0, "algorithm.il_epochs": 0, "algorithm.epsilon_decay_episodes": 0}
    for key, low in at_least.items():
        value = OmegaConf.select(cfg, key)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise ConfigError(f"{key}: must be an integer >= {low}, got {value!r}")
    for key in ("algorithm.epsilon_start", "algorithm.epsilon_end"):
        value = OmegaConf.select(cfg, key)
        if not isinstance(value, (int, float)) or not 0.0 <= float(value) <= 1.0:
            raise ConfigError(f"{key}: must lie in [0, 1], got {value!r}")


def prepare_run(cfg: DictConfig, run_dir: Path, overrides: list[str]) -> tuple[DictConfig, dict | None]:
    """Fresh run: writes the resolved config. Resume: reloads it and the last checkpoint."""
    if cfg.resume:
        extra = [o for o in overrides if not o.startswith("resume=")]
        if extra:
            raise ConfigError(f"resume: a resumed run takes its config from its folder; drop {extra}")
        saved = run_dir / "config.yaml"
        if not saved.is_file():
            raise ConfigError(f"resume: {str(run_dir)!r} is not a run folder (no config.yaml)")
        cfg = OmegaConf.load(saved)
        last = run_dir / "last.pt"
        state = load_checkpoint(last, expect=cfg) if last.exists() else None
        return cfg, state
    validate_config(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    if (run_dir / "last.pt").exists():
        raise ConfigError(f"run_dir: {str(run_dir)!r} already holds a run; use resume={run_dir} to continue it")
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved["resume"] = None
    from astg_rl.io import atomic_write

    atomic_write(str(run_dir / "config.yaml"), lambda p: OmegaConf.save(OmegaConf.create(resolved), p))
    return OmegaConf.create(resolved), None


# ---------------------------------------------------------------------------- phases
def imitation(cfg: DictConfig, env_cfg: EnvConfig, loss, discount: float, log: RunLogger) -> None:
    """Fits V to the Monte-Carlo returns of ORCA demonstrations (SPEC §2)."""
    alg = cfg.algorithm
    start = time.perf_counter()
    data = collect_demonstrations(env_cfg, int(alg.il_episodes), discount, batch_size=int(cfg.env_batch),
                                  safety_space=float(alg.il_safety_space), phase="imitation")
    collect_s = time.perf_counter() - start
    net = loss.value_network
    optim = torch.optim.Adam(loss.online_parameters(), lr=float(alg.il_lr), fused=True)
    gen = torch.Generator().manual_seed(int(cfg.seed))
    batch = int(alg.batch_size)
    for epoch in range(int(alg.il_epochs)):
        order = torch.randperm(data.shape[0], generator=gen)
        total = 0.0
        for i in range(0, data.shape[0], batch):
            part = data[order[i:i + batch]]
            value = torch.nn.functional.mse_loss(net(part.clone(False)).get("state_value"), part.get(VALUE_TARGET))
            optim.zero_grad()
            value.backward()
            optim.step()
            total += value.item() * min(batch, data.shape[0] - i)
        log.log({"train/il_loss": total / data.shape[0], "train/il_epoch": epoch + 1}, step=0)
    loss.copy_target()  # the target starts from the imitated weights
    log.log({"time/il_collect_s": collect_s, "time/il_total_s": time.perf_counter() - start,
             "train/il_transitions": data.shape[0]}, step=0)


def eval_env_config(cfg: DictConfig, env_cfg: EnvConfig) -> EnvConfig:
    """The env of validation and test: the training env with the fixed ``eval.seed``, so that runs
    of any training seed are validated and tested on the same worlds."""
    return EnvConfig.from_dict({**env_cfg.to_dict(), "seed": int(cfg.eval.seed)})


def validate(cfg: DictConfig, env_cfg: EnvConfig, actor: LookaheadActor) -> dict[str, float]:
    """Deterministic episodes on the fixed validation worlds."""
    n = int(cfg.algorithm.val_episodes)
    env = CrowdNavEnv(eval_env_config(cfg, env_cfg), batch_size=min(n, int(cfg.eval.batch)), phase="val")
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        records = run_episodes(env, actor, n, phase="val", gamma=float(cfg.algorithm.gamma))
    return summarize(records, env_cfg.time_step, env_cfg.time_limit)


def better(new: dict[str, float], best: dict[str, float] | None) -> bool:
    """Validation order of SPEC §2: success first, then the discounted return."""
    if best is None:
        return True
    return (new["success"], new["discounted_return"]) > (best["success"], best["discounted_return"])


# ---------------------------------------------------------------------------- main loop
def train(cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Runs (or resumes) one training run in ``run_dir``; returns a summary with the test metrics."""
    cfg, state = prepare_run(cfg, run_dir, overrides or [])
    torch.set_num_threads(int(cfg.threads))
    torch.manual_seed(int(cfg.seed))
    alg = cfg.algorithm
    env_cfg = make_env_config(cfg)
    discount = discount_of(cfg, env_cfg)

    # -- components
    model = make_value_net(cfg)
    weights = getattr(model, "_orig_mod", model)  # torch.compile wraps the module; checkpoints hold the plain one
    probe_env = CrowdNavEnv(env_cfg, batch_size=1)
    actor = make_actor(cfg, model, probe_env, discount)
    loss = make_loss(cfg, model, discount)
    optim = torch.optim.Adam(loss.online_parameters(), lr=float(alg.lr), fused=True)
    target_copy = TargetCopy(loss, int(alg.target_update_episodes))
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(int(alg.buffer_size)), batch_size=int(alg.batch_size))
    log = RunLogger(run_dir, cfg, resume_state=None if state is None else state.get("logger"))
    counters = {"episodes": 0, "updates": 0, "il_done": False, "collect_s": 0.0, "update_s": 0.0}
    best: dict[str, float] | None = None

    if state is not None:  # resume: every piece of state the next round depends on
        weights.load_state_dict(state["model"])
        loss.load_state_dict(state["loss"])
        optim.load_state_dict(state["optim"])
        target_copy.load_state_dict(state["target_copy"])
        if state["buffer"] is not None:
            buffer.load_state_dict(state["buffer"])
        counters, best = state["counters"], state["best"]
        torch.set_rng_state(state["torch_rng"])
        actor.generator.set_state(state["actor_rng"])

    def checkpoint(env_counters: dict[str, int] | None) -> None:
        save_checkpoint(run_dir / "last.pt", {
            "config": OmegaConf.to_container(cfg, resolve=True), "model": weights.state_dict(),
            "loss": loss.state_dict(), "optim": optim.state_dict(), "target_copy": target_copy.state_dict(),
            "buffer": buffer.state_dict() if len(buffer) else None, "counters": counters, "best": best,
            "torch_rng": torch.get_rng_state(), "actor_rng": actor.generator.get_state(),
            "env_counters": env_counters, "logger": log.state(),
        })

    # -- imitation
    if alg.imitation and int(alg.il_episodes) > 0 and not counters["il_done"]:
        imitation(cfg, env_cfg, loss, discount, log)
        counters["il_done"] = True
        checkpoint(None)

    # -- collector
    collector = make_collector(cfg, env_cfg, actor)
    if state is not None and state.get("env_counters") is not None and cfg.collector.backend == "sync":
        collector.env.load_episode_counters(state["env_counters"])
    total = int(alg.rl_episodes)
    bar = tqdm(total=total, initial=min(counters["episodes"], total), desc="RL episodes",
               disable=not cfg.progress, leave=False)
    def next_multiple(every: int) -> int:  # the same schedule whether the run was resumed or not
        return (counters["episodes"] // every + 1) * every

    next_checkpoint = next_multiple(int(cfg.checkpoint_every_episodes))
    next_val = next_multiple(int(alg.val_every_episodes))
    iterator = iter(collector)
    autocast = torch.autocast("cpu", dtype=torch.bfloat16, enabled=bool(cfg.bf16))

    # -- main loop: one round = collect, then the updates its finished episodes earn
    while counters["episodes"] < total:
        actor.epsilon = linear_epsilon(counters["episodes"], float(alg.epsilon_start), float(alg.epsilon_end),
                                       int(alg.epsilon_decay_episodes))
        if cfg.collector.backend != "sync":
            collector.update_policy_weights_()
        start = time.perf_counter()
        with autocast:
            data = next(iterator)
        counters["collect_s"] += time.perf_counter() - start
        data = data.reshape(-1)
        buffer.extend(data.select(*REPLAY_KEYS).clone())
        finished = data.get(("next", "done")).squeeze(-1)
        events = data.get(("next", "info", "event"))[finished]
        n_new = min(int(finished.sum()), total - counters["episodes"])

        start = time.perf_counter()
        losses = []
        for _ in range(n_new):
            for _ in range(int(alg.updates_per_episode)):
                with autocast:
                    value = loss(buffer.sample()).get("loss_value")
                optim.zero_grad()
                value.backward()
                optim.step()
                losses.append(value.item())
                counters["updates"] += 1
            counters["episodes"] += 1
            target_copy.step(counters["episodes"])
        counters["update_s"] += time.perf_counter() - start
        bar.update(n_new)

        log.log({
            "train/episodes": counters["episodes"], "train/epsilon": actor.epsilon,
            "train/loss": sum(losses) / max(len(losses), 1),
            "train/success": _rate(events, EVENT_SUCCESS), "train/collision": _rate(events, EVENT_COLLISION),
            "train/timeout": _rate(events, EVENT_TIMEOUT), "train/buffer": len(buffer),
            "time/collect_s": counters["collect_s"], "time/update_s": counters["update_s"],
        }, step=counters["episodes"])

        if counters["episodes"] >= next_val or counters["episodes"] >= total:
            metrics = validate(cfg, env_cfg, actor)
            log.log({f"eval/val_{k}": v for k, v in metrics.items()}, step=counters["episodes"])
            if better(metrics, best):
                best = {**metrics, "episode": counters["episodes"]}
                save_checkpoint(run_dir / "best.pt", {"config": OmegaConf.to_container(cfg, resolve=True),
                                                      "model": weights.state_dict(), "best": best})
            next_val = next_multiple(int(alg.val_every_episodes))
        if counters["episodes"] >= next_checkpoint or counters["episodes"] >= total:
            env_counters = collector.env.episode_counters if cfg.collector.backend == "sync" else None
            checkpoint(env_counters)
            next_checkpoint = next_multiple(int(cfg.checkpoint_every_episodes))
    bar.close()
    collector.shutdown()

    # -- final evaluation with the best checkpoint
    summary: dict[str, Any] = {"run_dir": str(run_dir), "episodes": counters["episodes"], "best_val": best,
                               "time": {"collect_s": counters["collect_s"], "update_s": counters["update_s"]}}
    if int(cfg.eval.episodes) > 0:
        if (run_dir / "best.pt").exists():
            weights.load_state_dict(load_checkpoint(run_dir / "best.pt", expect=cfg)["model"])
        env = CrowdNavEnv(eval_env_config(cfg, env_cfg), batch_size=min(int(cfg.eval.episodes), int(cfg.eval.batch)),
                          phase="test")
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            records = run_episodes(env, actor, int(cfg.eval.episodes), phase="test", gamma=float(alg.gamma))
        test = summarize(records, env_cfg.time_step, env_cfg.time_limit)
        summary["test"] = test
        log.log({f"eval/test_{k}": v for k, v in test.items()}, step=counters["episodes"])
        print(f"\n{cfg.model.name} on {env_cfg.scenario}, {int(cfg.eval.episodes)} test episodes (best checkpoint):\n")
        print(metrics_table({cfg.model.name: test}))
    write_json(str(run_dir / "summary.json"), summary)
    log.close()
    return summary


def _rate(events: torch.Tensor, code: int) -> float:
    return float((events == code).float().mean()) if events.numel() else math.nan


@hydra.main(config_path=CONFIG_DIR, config_name="train", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    torch.set_num_threads(int(cfg.threads))
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    try:
        train(cfg, run_dir, list(hc.overrides.task))
    except (ConfigError, CheckpointError, PlacementError) as err:
        # one line naming the problem (Hydra would print a traceback); SystemExit passes through Hydra
        print(f"astg-train: {err}", file=sys.stderr)
        if run_dir.is_dir() and not any(run_dir.iterdir()):
            run_dir.rmdir()  # Hydra made the folder; leave nothing behind for a config that never ran
        sys.exit(2)


def main() -> None:
    """Console entry point (``astg-train``)."""
    torch.set_num_threads(1)
    _hydra_main()


if __name__ == "__main__":
    main()
