"""The evaluation suite of SPEC §1.3 / §4: methods × scenarios on the same fixed test worlds.

A *method* is a trained run (a run folder or a checkpoint, evaluated with its deterministic lookahead
actor) or an untrained baseline ("orca", "straight"). Every method sees test episodes 0..E−1 of
every scenario under one seed, so the worlds are identical across methods.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import torch
from tensordict import TensorDictBase
from tqdm import tqdm
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from astg_rl.config import NAMED_PLUGINS, ConfigError, import_plugins, merge
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv
from astg_rl.eval.columns import (  # noqa: F401  (re-exported: their home before eval.columns)
    DENSE_SUITE, JOB_BACKENDS, PAPER_SUITE, REAL_SUITE, SCENARIO_LABELS, SUITES, SuiteScenario, load_suite,
    select_scenarios, suite_column,
)
from astg_rl.eval.job_cache import CACHE_VERSION, JobCache, file_digest
from astg_rl.run_files import KEYS_ADDED
from astg_rl.eval.rollout import evaluate_policy
from astg_rl.policies.baselines import make_baseline
from astg_rl.policies.registry import check_baseline
from astg_rl.policies.lookahead import LookaheadActor, to_device
from astg_rl.policies.trained import checkpoint_file, load_policy


@dataclass
class Method:
    """A named policy factory: ``make(env)`` gives a policy for that env.

    ``env_cfg`` is the env the method was trained in (None for baselines): the suite evaluates every
    method in one base env, taking from it only what the model's inputs depend on (MODEL_ENV_KEYS),
    and refuses a run whose world physics differ from the base (the worlds would not be the same).
    """

    name: str
    env_cfg: EnvConfig | None
    action_mode: str
    make: Callable[[CrowdNavEnv], TensorDictModuleBase]
    source: str  # where it came from (checkpoint path or "baseline")
    spec: tuple = ()  # how to rebuild it in another process: ("baseline", name, safety) or ("trained", abs path, name, device)
    digest: str = ""  # what its actions depend on: the checkpoint's sha256, or the baseline's settings
    device: str = "cpu"  # where a trained method's value network scores
    gamma: float | None = None  # a trained method's γ: its discounted return is reported with it (validation's too)


MODEL_ENV_KEYS = ("history", "n_speeds", "n_headings")  # taken from a trained run's env
WORLD_ENV_KEYS = ("time_step", "time_limit", "circle_radius", "discomfort_dist", "robot", "human", "orca",
                  "reward", "placement")  # must match the suite's base env


def baseline_method(name: str, safety_space: float = 0.0) -> Method:
    check_baseline(name, "--baselines")
    return Method(name, None, "continuous", lambda env: make_baseline(name, env.cfg, safety_space=safety_space),
                  "baseline", ("baseline", name, safety_space), f"{name}, safety space {safety_space}")


def trained_method(path: str, name: str | None = None, device: str = "cpu", query_env: bool | None = None,
                   plugins: tuple[str, ...] = ()) -> Method:
    """A run folder (its best.pt, else last.pt) or a checkpoint file; its value network (and the
    lookahead's scoring) on ``device``. ``query_env`` overrides how its lookahead predicts the humans
    (None: as it was trained, ``algorithm.query_env``); a policy acting otherwise than it was trained is
    named "<run> (query_env)" or "<run> (constant velocity)". ``plugins``: modules to import first, named
    by the user (a worker gets the ones its parent's user named)."""
    import_plugins(tuple(plugins))
    p = Path(path)
    policy = load_policy(p)
    trained_query_env = policy.planner.query_env  # runs from before the key: constant velocity
    acts_query_env = trained_query_env if query_env is None else bool(query_env)
    label = name or (p.name if p.is_dir() else f"{policy.model['name']}-{p.stem}")  # a file name: no ':' or '/'
    if name is None and acts_query_env != trained_query_env:
        label += " (query_env)" if acts_query_env else " (constant velocity)"

    def make(env: CrowdNavEnv) -> LookaheadActor:  # the planner estimates the reward it was trained on
        return policy.actor(env, device=device, query_env=acts_query_env)

    named = tuple(sorted(set(plugins) | NAMED_PLUGINS))  # what this process's user named: a worker imports the same
    spec = ("trained", os.path.abspath(path), label, device, query_env, named)  # a worker may start elsewhere (Ray, SLURM)
    digest = file_digest(policy.checkpoint) + ("|query_env" if acts_query_env else "")  # constant velocity: the keys of old jobs
    return Method(label, policy.env, "discrete", make, str(policy.checkpoint), spec, digest, device,
                  gamma=policy.planner.gamma)


def check_world(method: Method, base: EnvConfig, columns: list[SuiteScenario] = ()) -> None:
    """Raises ConfigError if a trained run's world physics differ from the suite's base env, but for
    the keys the suite's ``columns`` set themselves (a recorded scene sets how the humans move)."""
    if method.env_cfg is None:
        return
    have, want = dataclasses.asdict(method.env_cfg), dataclasses.asdict(base)
    for column in columns:
        for section, keys in column.env.items():
            if section in WORLD_ENV_KEYS and isinstance(keys, dict):
                for key in keys:
                    have[section].pop(key, None)
                    want[section].pop(key, None)
    for key in WORLD_ENV_KEYS:
        if have[key] != want[key]:
            raise ConfigError(f"run {method.name!r}: trained with env.{key} {have[key]!r}, the suite uses "
                              f"{want[key]!r}; pass --env/--set so that every method meets the same worlds")


def column_env(base: EnvConfig, scenario: SuiteScenario) -> EnvConfig:
    """``base`` in one suite column's world (its scenario, humans and the env keys it sets), base's seed."""
    data = dataclasses.asdict(base)
    data.update(scenario=scenario.scenario, n_dynamic=scenario.n_dynamic, n_static=scenario.n_static)
    return EnvConfig.from_dict(merge(data, scenario.env))


def scenario_config(method: Method, base: EnvConfig, scenario: SuiteScenario, seed: int) -> EnvConfig:
    """The env of one method on one suite scenario: the base env, the scenario, the common seed."""
    data = dataclasses.asdict(base)
    if method.env_cfg is not None:
        data.update({k: getattr(method.env_cfg, k) for k in MODEL_ENV_KEYS})
    data.update(scenario=scenario.scenario, n_dynamic=scenario.n_dynamic, n_static=scenario.n_static,
                seed=seed, action_mode=method.action_mode)
    return EnvConfig.from_dict(merge(data, scenario.env))


def evaluate(methods: list[Method], base: EnvConfig, scenarios: list[SuiteScenario], episodes: int, batch: int,
             seed: int, progress: bool = False, gamma: float = 0.9, workers: int = 1,
             cache: JobCache | None = None, backend: JobBackend | None = None) -> dict[str, dict[str, dict[str, float]]]:
    """{method: {scenario label: metrics}} on test episodes 0..episodes−1 of every scenario.

    A trained method's discounted return is computed with its own γ (as its validations were, which
    picked its best.pt); ``gamma`` (the SPEC's 0.9) is for the methods that have none, the baselines.

    With ``workers`` > 1 the (method, scenario) jobs are spread over that many processes, one torch
    thread each (or over the Ray tasks or submitit jobs of ``backend``); every job is a fixed set of
    worlds, so the results are those of one process. With a
    ``cache``, each finished job is stored as it ends and a job stored with the same key is not run
    again (a killed evaluation resumes where it stopped).
    """
    for method in methods:
        check_world(method, base, scenarios)
    jobs = [(method, scenario) for method in methods for scenario in scenarios]
    discounts = [gamma if m.gamma is None else m.gamma for m, _ in jobs]
    counts = [s.episodes(scenario_config(m, base, s, seed), episodes) for m, s in jobs]  # a recording: its worlds
    keys = [job_key(m, base, s, n, seed, g) for (m, s), g, n in zip(jobs, discounts, counts)]
    metrics: list[dict[str, float] | None] = [None if cache is None else cache.get(m.name, s.label, key)
                                              for (m, s), key in zip(jobs, keys)]
    todo = [i for i, found in enumerate(metrics) if found is None]

    def finished(i: int, values: dict[str, float], seconds: float) -> None:
        metrics[i] = values
        if cache is not None:
            cache.put(jobs[i][0].name, jobs[i][1].label, keys[i], values, seconds)

    bar = tqdm(total=len(todo), disable=not progress, desc="(method, scenario) jobs", leave=False)
    if backend is None and workers > 1 and len(todo) > 1:
        backend = JobBackend("local", workers)
    if backend is not None and todo:
        from concurrent.futures import as_completed

        with backend.executor() as submit:
            running = {submit(_evaluate_job, (jobs[i][0].spec, base, jobs[i][1], counts[i], batch, seed,
                                              discounts[i])): i for i in todo}
            failure: BaseException | None = None
            for future in as_completed(running):
                try:
                    finished(running[future], *future.result())
                except Exception as err:  # the other jobs go on, and are kept, before this one is raised
                    failure = failure or err
                bar.update()
            if failure is not None:
                raise failure
    else:
        for i in todo:
            method, scenario = jobs[i]
            finished(i, *_evaluate_one(method, base, scenario, counts[i], batch, seed, discounts[i], progress))
            bar.update()
    bar.close()
    results: dict[str, dict[str, dict[str, float]]] = {m.name: {} for m in methods}
    for (method, scenario), values in zip(jobs, metrics):
        results[method.name][scenario.label] = values
    return results


@dataclasses.dataclass
class JobBackend:
    """Where the suite's (method, scenario) jobs run, each one torch thread:

    - ``local``: ``workers`` processes of this machine;
    - ``ray``: Ray tasks of one CPU each, on a local Ray of ``workers`` CPUs or on the cluster at ``address``;
    - ``submitit``: one submitit job each, at most ``workers`` at a time: SLURM jobs where ``sbatch``
      exists (``partition``, ``timeout_min``), else local processes; logs in ``folder``.
    """

    kind: str = "local"
    workers: int = 1
    address: str | None = None
    folder: str = "submitit"
    partition: str | None = None
    timeout_min: int = 120

    def __post_init__(self) -> None:
        if self.kind not in JOB_BACKENDS:
            raise ConfigError(f"--backend: must be {', '.join(JOB_BACKENDS)}, got {self.kind!r}")

    @contextmanager
    def executor(self) -> Iterator:
        """``submit(fn, args) -> concurrent.futures.Future`` for the block."""
        if self.kind == "local":
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_init_worker, initargs=(os.getpid(),))

            def submit(fn, args):  # the workers start in here: they inherit Ctrl-C ignored from their first line
                import signal
                import threading

                if threading.current_thread() is not threading.main_thread():
                    return pool.submit(fn, args)
                previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
                try:
                    return pool.submit(fn, args)
                finally:
                    signal.signal(signal.SIGINT, previous)

            try:
                yield submit
            except BaseException:  # Ctrl-C or a failure: no queued job starts, the running ones end now
                workers = list(getattr(pool, "_processes", {}).values())
                pool.shutdown(wait=False, cancel_futures=True)
                for worker in workers:
                    worker.terminate()
                for worker in workers:
                    worker.join(timeout=5)
                raise
            pool.shutdown(wait=True)
        elif self.kind == "ray":
            import ray

            started = not ray.is_initialized()
            if started:
                ray.init(**({"address": self.address} if self.address else {"num_cpus": self.workers}),
                         include_dashboard=False, log_to_driver=False)
            task = ray.remote(num_cpus=1)(_evaluate_job)
            try:
                yield lambda fn, args: task.remote(args).future()
            finally:
                if started:
                    ray.shutdown()
        else:  # submitit
            import submitit
            from concurrent.futures import ThreadPoolExecutor

            executor = submitit.AutoExecutor(folder=self.folder)
            executor.update_parameters(timeout_min=self.timeout_min, cpus_per_task=1, name="astg-eval",
                                       **({"slurm_partition": self.partition} if self.partition else {}))
            with ThreadPoolExecutor(self.workers) as waiting:  # one thread waits on each job it submitted
                yield lambda fn, args: waiting.submit(lambda: executor.submit(fn, args).result())


def _init_worker(parent: int) -> None:
    """A worker of the suite: one thread, deaf to Ctrl-C (its parent stops it), and it dies with its
    parent (a kill -9 of ``astg-eval`` would otherwise leave its workers blocked forever). Linux: the
    kernel sends SIGKILL when the parent ends."""
    import signal
    import threading

    torch.set_num_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the parent alone decides
    tqdm.set_lock(threading.RLock())  # not tqdm's default process lock: a stopped worker would leak its semaphore
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def job_key(method: Method, base: EnvConfig, scenario: SuiteScenario, episodes: int, seed: int,
            gamma: float) -> dict:
    """What one job's metrics depend on (see :mod:`astg_rl.eval.job_cache`)."""
    return {"code": CACHE_VERSION, "method": method.digest, "device": method.device,
            "episodes": episodes, "gamma": gamma, "env": env_key(scenario_config(method, base, scenario, seed))}


# keys that change nothing while another key is off: (section, key) -> (the switch in that section, its
# value when off)
ENV_KEYS_INERT = {("human", "v_pref_range"): ("randomize_attributes", False),
                  ("human", "radius_range"): ("randomize_attributes", False),
                  ("robot", "rotation_constraint"): ("kinematics", "holonomic")}


def _plain(value):
    """A dataclass field as YAML holds it (a tuple as a list), to compare with KEYS_ADDED's values."""
    return list(value) if isinstance(value, tuple) else value


def env_key(cfg: EnvConfig) -> dict:
    """An env config as a job's key: its fields, less :data:`ENV_KEYS_INERT` while their switch is off and
    the env keys of :data:`astg_rl.run_files.KEYS_ADDED` at their old value (so jobs stored before those
    keys stay valid: the worlds and the metrics are the same)."""
    data = dataclasses.asdict(cfg)
    for (section, key), (switch, off) in ENV_KEYS_INERT.items():
        if data[section][switch] == off:
            del data[section][key]
    for dotted, old in KEYS_ADDED.items():
        scope, _, rest = dotted.partition(".")
        section, _, key = rest.partition(".")
        if scope == "env" and key and (section, key) not in ENV_KEYS_INERT and _plain(data[section][key]) == old:
            del data[section][key]
    data["recording"].pop("data", None)  # where the recordings lie, not what they are
    return {name: value for name, value in data.items() if value != {}}  # a section added whole, at its old values


def _evaluate_one(method: Method, base: EnvConfig, scenario: SuiteScenario, episodes: int, batch: int, seed: int,
                  gamma: float, progress: bool = False) -> tuple[dict[str, float], float]:
    """(metrics, wall seconds) of one (method, scenario) job."""
    start = time.perf_counter()
    cfg = scenario_config(method, base, scenario, seed)
    return evaluate_policy(cfg, method.make, episodes, "test", batch, gamma, progress), time.perf_counter() - start


def _evaluate_job(args) -> tuple[dict[str, float], float]:
    """One (method, scenario) job in a worker process: the method is rebuilt from its spec."""
    torch.set_num_threads(1)  # a Ray task or a submitit job starts with the machine's threads
    spec, base, scenario, episodes, batch, seed, gamma = args
    return _evaluate_one(method_from_spec(spec), base, scenario, episodes, batch, seed, gamma)


def method_from_spec(spec: tuple) -> Method:
    """The method a :attr:`Method.spec` describes, built once per process and checkpoint file (a worker
    loads, checks and hashes each checkpoint once, whatever the number of its jobs; a file replaced
    since, as a long-lived Ray worker may see, is loaded again)."""
    kind, *args = spec
    if kind == "baseline":
        return baseline_method(*args)
    ckpt = checkpoint_file(args[0])
    stat = ckpt.stat() if ckpt.exists() else None
    return _trained_from_spec(spec, None if stat is None else (str(ckpt), stat.st_mtime_ns, stat.st_size))


@functools.lru_cache(maxsize=None)
def _trained_from_spec(spec: tuple, file: tuple | None) -> Method:
    """:func:`trained_method` of a spec, cached on the spec and its checkpoint file's (path, mtime, size)."""
    return trained_method(*spec[1:])


class AttentionRecorder(TensorDictModuleBase):
    """Runs a policy and also writes the value network's attention on the *current* state
    (("attention", "social") when the model has one), for renders."""

    def __init__(self, policy: TensorDictModuleBase):
        super().__init__()
        self.policy = policy
        self.in_keys, self.out_keys = policy.in_keys, [*policy.out_keys, ("attention", "social")]

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        td = self.policy(td)
        model = getattr(self.policy, "value_net", None)
        if model is not None:
            with torch.no_grad():
                out = model(to_device(td.select(*OBSERVATION_KEYS), self.policy.value_device()))
            social = out.get(("attention", "social"), None)
            if social is not None:
                td.set(("attention", "social"), social.to(td.get(("robot", "state")).device))
        return td


def record_episode(method: Method, base: EnvConfig, scenario: SuiteScenario, episode: int, seed: int) -> TensorDictBase:
    """One test episode of one method as a rollout [1, T] (with attention weights when available)."""
    check_world(method, base, [scenario])
    cfg = scenario_config(method, base, scenario, seed)
    env = CrowdNavEnv(cfg, batch_size=1, phase="test")
    policy = AttentionRecorder(method.make(env))
    td = env.reset(episodes=[episode])
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        return env.rollout(cfg.max_steps, policy, auto_reset=False, tensordict=td)
