"""Deep V-learning of a crowd-navigation value network (SPEC §2): one run, top to bottom (``astg-train``).

A run is made of named components (:class:`Run`, built by :func:`make_run`) and goes through its
phases in order: resume, imitate, then rounds of collect → update → validate → checkpoint, then the
final test. Collection runs in rounds that reset every world (env_batch × max_steps steps), so a
checkpoint taken between rounds holds everything the next round depends on (:mod:`run_state`): a
resumed run continues exactly. What the phases measure goes to ``Run.hooks`` (the run's logger first).
"""

from __future__ import annotations

import math
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.checkpoint import GlobalRNGState
from tqdm import tqdm

from astg_rl.checkpoint import save_checkpoint
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.eval.metrics import outcome_rates
from astg_rl.eval.rollout import evaluate_policy
from astg_rl.eval.tables import metrics_table
from astg_rl.io import write_json
from astg_rl.learning.config import TrainConfig, train_config
from astg_rl.learning.factories import (
    REPLAY_KEYS, check_run_placement, make_actor, validation_env_configs, make_buffer, make_collector, make_loss,
    make_value_net, shutting_down, test_env_config, train_env_config,
)
from astg_rl.learning.imitation import collect_demonstrations, demonstration_rows, fit_imitation, mark_collected
from astg_rl.learning.learner import Learner
from astg_rl.learning.logger import RunLogger
from astg_rl.learning.preemption import SignalWatch, stopping_on_signals
from astg_rl.learning.replay_log import RoundLog, rebuild_buffer
from astg_rl.learning.run_folder import (
    check_no_environment_reads, hold_run_folder, load_best_weights, prepare_run, read_summary,
    record_provenance, save_if_better, start_run,
)
from astg_rl.learning.run_state import RunState
from astg_rl.run_files import LAST, SUMMARY, TEST_PREFIX, VAL_PREFIX, validation_score

Hook = Callable[[dict, int], None]  # (metrics, step): what a phase measured


@dataclass
class Run:
    """The named components of one training run, in the order :func:`make_run` builds them."""

    dir: Path
    cfg: TrainConfig
    resolved: dict  # the resolved config, as config.yaml holds it
    model: torch.nn.Module  # the value network (compiled with cfg.compile)
    weights: torch.nn.Module  # the plain network whose state_dict checkpoints hold
    train_env: CrowdNavEnv  # one world of the training env: the training reward's step rules
    actor: Any  # the exploring LookaheadActor
    loss: Any  # the algorithm's loss (the network and its target)
    learner: Learner  # optimizer, lr schedule, target copy and cache
    buffer: Any  # the replay buffer
    round_log: RoundLog  # the compact buffer state
    collector: Any  # TorchRL's collector
    counters: dict = field(default_factory=lambda: {"episodes": 0, "updates": 0, "il_done": False,
                                                   "collect_s": 0.0, "update_s": 0.0})
    best: dict | None = None  # the best validation so far
    log: RunLogger | None = None
    hooks: list[Hook] = field(default_factory=list)  # each gets every phase's metrics (the logger first)
    state: RunState = field(default_factory=RunState)

    @property
    def sync(self) -> bool:
        return self.cfg.collector.backend == "sync"

    def emit(self, metrics: dict, step: int) -> None:
        for hook in self.hooks:
            hook(metrics, step)

    def demonstrations(self, on_episodes=None):
        """Imitation's data: a function of the worlds, the same whenever collected (``on_episodes``:
        called with the episodes each batch adds)."""
        cfg, alg = self.cfg, self.cfg.algorithm
        return collect_demonstrations(train_env_config(cfg), alg.il_episodes, self.loss.discount, batch_size=cfg.env_batch,
                                      safety_space=alg.il_safety_space, phase="imitation",
                                      transitions=alg.keep_demonstrations, on_episodes=on_episodes)


# ------------------------------------------------------------------ components
def make_run(cfg: TrainConfig, resolved: dict, run_dir: Path) -> Run:
    """Every component of the run, seeded: the network, the training env, actor, loss, learner, buffer,
    replay log and collector (built last: building it runs the actor once, which draws from its
    generator), and the state registry bound to them."""
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    model = make_value_net(cfg)
    weights = getattr(model, "_orig_mod", model)  # torch.compile wraps the module; checkpoints hold the plain one
    train_env = CrowdNavEnv(train_env_config(cfg), batch_size=1)
    actor = make_actor(cfg, model, train_env)
    loss = make_loss(cfg, model)
    autocast = torch.autocast(torch.device(cfg.device).type, dtype=torch.bfloat16, enabled=cfg.bf16)
    learner = Learner(cfg.algorithm, loss, train_env, autocast)
    buffer = make_buffer(cfg)
    check_run_placement(cfg)  # with the env's own check: every phase's first worlds, so a misfit fails now
    round_log = RoundLog(cfg.algorithm.buffer_size, cfg.env_batch * cfg.env.max_steps)
    run = Run(run_dir, cfg, resolved, model, weights, train_env, actor, loss, learner, buffer, round_log,
              make_collector(cfg, actor))
    bind_state(run)
    return run


def bind_state(run: Run) -> None:
    """Binds every entry of last.pt to its component (see :mod:`astg_rl.learning.run_state`)."""
    state = run.state
    state.bind_component("model", run.weights)
    for key, component in run.learner.components().items():
        state.bind_component(key, component)

    def buffer_state():  # compact unless the buffer must travel (worker processes log no rounds)
        keep = (run.cfg.checkpoint_buffer or not run.sync) and len(run.buffer) > 0
        return run.buffer.state_dict() if keep else None

    state.bind("buffer", buffer_state, run.buffer.load_state_dict)
    state.bind_component("round_log", run.round_log)
    state.bind("counters", lambda: run.counters)
    state.bind("best", lambda: run.best)
    rng = GlobalRNGState()
    state.bind("rng", rng.state_dict, rng.load_state_dict)
    state.bind("actor_rng", run.actor.generator.get_state, run.actor.generator.set_state)
    state.bind("env_counters", lambda: run.collector.env.episode_counters if run.sync else None,
               lambda counters: run.collector.env.load_episode_counters(counters))  # a sync collector's env only
    state.bind("logger", lambda: run.log.state())


# ------------------------------------------------------------------ phases
def resume(run: Run, state: dict) -> None:
    """Every piece of state the next round depends on, from a checked last.pt, in the order it is
    needed: the weights and the learner, the buffer (or the rounds that rebuild it) and its cached
    targets, the counters, and last the generators (rebuilding the buffer draws from them)."""
    last = run.dir / LAST
    run.state.restore(state, last, ("model", *run.learner.components(), "round_log"))
    if state["buffer"] is not None:
        run.state.restore(state, last, ("buffer",))
    else:  # the compact state: replay the logged rounds through the env
        refill_buffer(run.cfg, run.buffer, run.round_log, state["counters"].get("demo_rows", 0), run.demonstrations)
    run.learner.refresh(run.buffer)
    run.counters, run.best = state["counters"], state["best"]
    run.learner.seek(run.counters["episodes"])
    run.state.restore(state, last, ("rng", "actor_rng"))
    if state.get("env_counters") is not None and run.sync:
        run.state.restore(state, last, ("env_counters",))


def refill_buffer(cfg: TrainConfig, buffer, round_log: RoundLog, demo_rows: int, demonstrations) -> None:
    """Rebuilds the replay buffer of a compact checkpoint: the ``demo_rows`` kept demonstrations
    (``demonstrations()`` collects them again) while the first RL round is still logged (so not all of
    them are overwritten yet), then the logged rounds replayed where they were written."""
    keep = cfg.algorithm.keep_demonstrations
    if keep and demo_rows and round_log.first_round == 0:
        buffer.extend(demonstration_rows(demonstrations(), REPLAY_KEYS, cfg.algorithm.buffer_size))
    rebuild_buffer(round_log, buffer, lambda policy: make_collector(cfg, policy), REPLAY_KEYS,
                   start_frame=demo_rows if keep else 0, prepare=mark_collected if keep else None)


def save(run: Run, **entries: Any) -> None:
    """last.pt: the config and every entry of the run state (``entries`` set some to other values)."""
    save_checkpoint(run.dir / LAST, {"config": run.resolved, **run.state.state_dict(), **entries})


def imitate(run: Run) -> None:
    """Fits V to the ORCA demonstrator's Monte-Carlo returns, then copies the target (and keeps the
    demonstrations in the buffer with ``keep_demonstrations``, as CrowdNav does)."""
    cfg, alg = run.cfg, run.cfg.algorithm
    start = time.perf_counter()
    demos = tqdm(total=alg.il_episodes, desc="ORCA demonstrations", disable=not cfg.progress, leave=False)
    data = run.demonstrations(on_episodes=demos.update)
    demos.close()
    collect_s = time.perf_counter() - start
    tqdm.write(f"imitation: {alg.il_episodes} ORCA demonstrations collected in {collect_s:.0f} s ({data.shape[0]} "
               f"states); fitting V for {alg.il_epochs} epochs")
    bar = tqdm(total=alg.il_epochs, desc="imitation epochs", disable=not cfg.progress, leave=False)

    def on_epoch(epoch: int, mse: float) -> None:
        run.emit({"train/il_loss": mse, "train/il_epoch": epoch}, step=0)
        bar.update(1)
    fit_imitation(run.loss.value_network, data, alg.il_epochs, alg.il_lr, alg.batch_size, cfg.seed, on_epoch=on_epoch,
                  optimizer=alg.il_optimizer, momentum=alg.il_momentum, q_network=alg.q_network)
    bar.close()
    run.learner.copy_target()
    if alg.keep_demonstrations:
        rows = demonstration_rows(data, REPLAY_KEYS, alg.buffer_size)
        run.buffer.extend(run.learner.annotate(rows))
        run.counters["demo_rows"] = rows.shape[0]
    run.emit({"time/il_collect_s": collect_s, "time/il_total_s": time.perf_counter() - start,
              "train/il_transitions": data.shape[0]}, step=0)
    run.counters["il_done"] = True


def collect(run: Run, rounds) -> Any:
    """One round from the collector (``rounds``, its iterator) at the scheduled ε, logged for the
    compact state and stored in the buffer with its cached target outputs; returns the round [B·T]."""
    alg, counters = run.cfg.algorithm, run.counters
    run.actor.epsilon = alg.epsilon(counters["episodes"])
    if not run.sync:
        run.collector.update_policy_weights_()
    start = time.perf_counter()
    at_start = run.collector.env.episode_counters if run.sync else {}
    with run.learner.autocast:
        data = next(rounds)
    counters["collect_s"] += time.perf_counter() - start
    if run.sync:
        run.round_log.record(at_start, data.get("action"))
    data = data.reshape(-1)
    rows = data.select(*REPLAY_KEYS).clone()
    run.buffer.extend(run.learner.annotate(mark_collected(rows) if alg.keep_demonstrations else rows))
    return data


def update(run: Run, data) -> int:
    """The updates the round's finished episodes earn, and the round's training metrics; returns how
    many RL episodes it counted."""
    alg, counters = run.cfg.algorithm, run.counters
    finished = data.get(("next", "done")).squeeze(-1)
    events = data.get(("next", "info", "event"))[finished]
    n_new = min(int(finished.sum()), alg.rl_episodes - counters["episodes"])
    start = time.perf_counter()
    losses = run.learner.learn(run.buffer, n_new, counters)
    counters["update_s"] += time.perf_counter() - start
    run.emit({
        "train/episodes": counters["episodes"], "train/epsilon": run.actor.epsilon,
        "train/loss": losses.mean(losses.rl),
        **({"train/sim_loss": losses.mean(losses.simulated)} if run.learner.simulated is not None else {}),
        **{f"train/{k}": v for k, v in outcome_rates(events).items()}, "train/buffer": len(run.buffer),
        "time/collect_s": counters["collect_s"], "time/update_s": counters["update_s"],
    }, step=counters["episodes"])
    return n_new


def validate(run: Run) -> None:
    """The deterministic actor on the fixed validation worlds (the training world's, then those of
    ``algorithm.val_scenarios``, logged as val/<column>/...); best.pt by ``algorithm.best_by``."""
    cfg = run.cfg
    per_world = {}
    for label, env in validation_env_configs(cfg):
        metrics = evaluate_policy(env, lambda env: run.actor, cfg.algorithm.val_episodes, "val", cfg.eval.batch,
                                  cfg.algorithm.gamma)
        prefix = f"{VAL_PREFIX}{label}/" if label else VAL_PREFIX
        run.emit({f"{prefix}{k}": v for k, v in metrics.items()}, step=run.counters["episodes"])
        per_world[label] = metrics
    score = validation_score(per_world, cfg.algorithm.best_by)
    run.best = save_if_better(run.dir, run.resolved, run.weights, score, run.best, run.counters["episodes"])
    tqdm.write(validation_line(run.counters["episodes"], per_world, run.best))  # above the progress bar


def validation_line(episode: int, per_world: dict[str, dict[str, float]], best: dict | None) -> str:
    """One line per validation: each validated world's success and t_weighted, and whether it made
    best.pt, e.g. ``validation at RL episode 300: success 0.93, t_weighted 12.1 s; best.pt``."""
    def seconds(t: float) -> str:
        return "–" if math.isnan(t) else f"{t:.1f} s"  # nan: no episode reached the goal

    worlds = [f"{f'[{label}] ' if label else ''}success {m['success']:.2f}, t_weighted {seconds(m['t_weighted'])}"
              for label, m in per_world.items()]
    kept = "best.pt" if best is not None and best.get("episode") == episode else \
        f"best.pt stays at RL episode {best['episode']}" if best is not None else "no best.pt yet"
    return f"validation at RL episode {episode}: {'; '.join(worlds)}; {kept}"


def learn(run: Run, watch: SignalWatch) -> None:
    """Rounds of collect → update, validating and checkpointing on their schedules (the same whether
    the run was resumed or not), until ``rl_episodes``; a cluster's signal stops it after a round with
    its state saved."""
    cfg, alg, counters = run.cfg, run.cfg.algorithm, run.counters
    bar = tqdm(total=alg.rl_episodes, initial=min(counters["episodes"], alg.rl_episodes), desc="RL episodes",
               disable=not cfg.progress, leave=False)

    def next_multiple(every: int) -> int:
        return (counters["episodes"] // every + 1) * every

    next_checkpoint = next_multiple(cfg.checkpoint_every_episodes)
    next_val = next_multiple(alg.val_every_episodes)
    rounds = iter(run.collector)
    with watch.rounds():
        while counters["episodes"] < alg.rl_episodes:
            bar.update(update(run, collect(run, rounds)))
            last_round = counters["episodes"] >= alg.rl_episodes
            if counters["episodes"] >= next_val or last_round:
                validate(run)
                next_val = next_multiple(alg.val_every_episodes)
            if counters["episodes"] >= next_checkpoint or last_round or watch.signum is not None:
                save(run)
                next_checkpoint = next_multiple(cfg.checkpoint_every_episodes)
            watch.check()  # the round's state is on disk: stop here if a signal came
    bar.close()
    watch.check()  # a signal in the last round


def test(run: Run) -> dict[str, Any]:
    """The best checkpoint on the fixed test worlds (``eval.episodes``; 0: none); returns the summary."""
    cfg, counters = run.cfg, run.counters
    summary: dict[str, Any] = {"run_dir": str(run.dir), "episodes": counters["episodes"], "best_val": run.best,
                               "time": {"collect_s": counters["collect_s"], "update_s": counters["update_s"],
                                        "wall_s": run.log.wall_s()}}
    if cfg.eval.episodes > 0:
        best_weights = load_best_weights(run.dir, run.resolved)
        if best_weights is not None:
            run.weights.load_state_dict(best_weights)
        tested = test_env_config(cfg)
        metrics = evaluate_policy(tested, lambda env: run.actor, cfg.eval.episodes, "test",
                                  cfg.eval.batch, cfg.algorithm.gamma)
        summary["test"] = metrics
        run.emit({f"{TEST_PREFIX}{k}": v for k, v in metrics.items()}, step=counters["episodes"])
        name = cfg.model["name"]
        print(f"\n{name} on {tested.scenario}, {cfg.eval.episodes} test episodes (best checkpoint):\n")
        print(metrics_table({name: metrics}))
    return summary


# ------------------------------------------------------------------ the run
def train(config: DictConfig | dict, run_dir: Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Runs (or resumes) one training run in ``run_dir``; returns a summary with the test metrics.
    The run holds its folder: a second one on the same folder fails at once, touching nothing. SIGTERM,
    SIGUSR1 or SIGUSR2 stop it with its state saved (:mod:`astg_rl.learning.preemption`)."""
    raw = OmegaConf.to_container(config, resolve=True) if isinstance(config, DictConfig) else dict(config)
    if not raw.get("resume"):  # a config that cannot run is refused before its folder is touched
        if isinstance(config, DictConfig):
            check_no_environment_reads(OmegaConf.to_container(config, resolve=False))
        train_config(raw)
    with hold_run_folder(Path(run_dir)), stopping_on_signals() as watch:
        return _train_held(config, Path(run_dir), overrides, watch)


def _train_held(config: DictConfig | dict, run_dir: Path, overrides: list[str] | None,
                watch: SignalWatch) -> dict[str, Any]:
    # -- config and run folder: everything checked, nothing written
    raw = OmegaConf.to_container(config, resolve=True) if isinstance(config, DictConfig) else dict(config)
    resolved, cfg, state = prepare_run(raw, run_dir, overrides or [])
    from_folder = bool(raw.get("resume"))
    if from_folder and (run_dir / SUMMARY).exists():  # a shipped folder has no last.pt: never retrain it
        if state is not None and not cfg.keep_last:
            drop_last(run_dir)
            state = None
        again = f" (delete {SUMMARY} to run its final test again)" if state is not None else ""
        print(f"run folder {run_dir}: finished ({SUMMARY} is there); nothing to do{again}", flush=True)
        return read_summary(run_dir)
    if not from_folder:
        started = "a fresh run"
    elif state is None:
        started = f"resumed, but there is no {LAST} yet (stopped before its first checkpoint): from the start"
    else:
        started = f"resumed at RL episode {state['counters']['episodes']}"
    print(f"run folder {run_dir}: {started}", flush=True)

    # -- components, then the phases
    run = make_run(cfg, resolved, run_dir)
    with shutting_down(run.collector):  # worker processes end whatever happens
        if state is not None:
            resume(run, state)
        # everything is checked: only now is the folder written to (a resumed log.csv is cut to last.pt)
        command = None if overrides is None else " ".join(["astg-train", *map(shlex.quote, overrides)])
        with start_run(run_dir, resolved, fresh=not from_folder, command=command):  # undone if the logger fails
            run.log = RunLogger(run_dir, cfg.logger, resolved, resume_state=None if state is None else state.get("logger"))
            record_provenance(run_dir, "start" if state is None else "resume", run.counters["episodes"])
        run.hooks.insert(0, run.log.log)
        if cfg.algorithm.imitates and not run.counters["il_done"]:
            imitate(run)
            save(run, env_counters=None)  # no round yet: a resume takes the counters its collector starts with
        learn(run, watch)
    summary = test(run)
    write_json(str(run_dir / SUMMARY), summary)
    run.log.close()
    if not cfg.keep_last:
        drop_last(run_dir)
    print(next_steps(run_dir), flush=True)
    return summary


def next_steps(run_dir: Path) -> str:
    """The closing lines of a finished run: where it is, and the commands that use it."""
    folder = shlex.quote(str(run_dir))
    return (f"run folder {run_dir}: finished. Next:\n"
            f"  astg-eval {folder} --scenarios 5 15 --episodes 100 --out results/{Path(run_dir).name}  # the suite\n"
            f"  astg-eval {folder} --render 0 --render-only --out renders/{Path(run_dir).name}  # an episode, drawn\n"
            f"  astg-progress {folder} --curves {folder}/curves.png  # its training curves\n"
            f"  astg-export {folder} --out {Path(run_dir).name}.onnx  # for a robot (docs/deploy.md)")


def drop_last(run_dir: Path) -> None:
    """Removes a finished run's resumable state (``keep_last=false``): its folder is then what ships."""
    (run_dir / LAST).unlink(missing_ok=True)
    print(f"run folder {run_dir}: finished; {LAST} removed (keep_last=false)", flush=True)
