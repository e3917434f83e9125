"""The typed config of one training run (``configs/train.yaml`` and its groups).

:func:`train_config` turns the resolved Hydra config (a plain mapping) into a :class:`TrainConfig`:
the env section becomes an :class:`~astg_rl.envs.config.EnvConfig` (with the run's seed), the model
section is checked by the model registry, the algorithm section becomes its registered dataclass, and
every other key is checked here. An unknown key or a bad value raises ConfigError naming it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Any, Mapping

from omegaconf import OmegaConf

from astg_rl.config import (
    ConfigError, check_count, check_device, check_plugins_named, check_installed, check_int_at_least, check_one_of,
    check_ray_address, defaults_from_yaml, import_plugins, is_int, register_schema, typed,
)
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.layout import observation_bytes
from astg_rl.envs.registry import SCENARIOS
from astg_rl.learning.algorithms import DeepVConfig, algorithm_config
from astg_rl.models.registry import model_config
from astg_rl.run_files import KEYS_ADDED

def _run_dir_resolver(resume: Any, default: str) -> str:
    """``run_dir: ${astg_run_dir:${resume},runs/...}`` in train.yaml: the resumed folder, else a new one."""
    return str(resume) if resume not in (None, "None", "null", "") else default


if not OmegaConf.has_resolver("astg_run_dir"):
    OmegaConf.register_new_resolver("astg_run_dir", _run_dir_resolver)


def _scaled_resolver(model: str, key: str, factor: str) -> int:
    """``${astg_scaled:MODEL,KEY,FACTOR}`` (experiment/fast.yaml): KEY of the method's own schedule,
    ``configs/algorithm/<MODEL>.yaml``, times the fraction FACTOR ("1/3"), rounded to an integer."""
    from fractions import Fraction

    from astg_rl.config import CONFIG_DIR, read_yaml

    path = CONFIG_DIR / "algorithm" / f"{model}.yaml"
    if not path.is_file():
        raise ConfigError(f"experiment=fast: model {model!r} has no schedule configs/algorithm/{model}.yaml to scale")
    own = read_yaml(path, "algorithm config").get(key)
    if not is_int(own):
        raise ConfigError(f"experiment=fast: algorithm.{key} of {model} is not an integer to scale, got {own!r}")
    return round(Fraction(own) * Fraction(str(factor)))


if not OmegaConf.has_resolver("astg_scaled"):
    OmegaConf.register_new_resolver("astg_scaled", _scaled_resolver)

COLLECTOR_BACKENDS = ("sync", "multisync", "multiasync", "ray")
LOGGER_BACKENDS = ("csv", "wandb")
WANDB_MODES = ("offline", "online", "disabled")


@register_schema
@dataclass
@defaults_from_yaml("train.yaml", "collector", merge_defaults=False)
class CollectorConfig:
    backend: str
    workers: int
    ray_address: str | None

    def validate(self) -> None:
        if self.backend not in COLLECTOR_BACKENDS:
            raise ConfigError(f"collector.backend: must be sync, multisync, multiasync or ray, got {self.backend!r}")
        check_int_at_least("collector.workers", self.workers, 1)
        if self.backend == "ray":
            check_installed("collector.backend: ray", "ray", 'pip install -e ".[ray]"')
        if self.ray_address is not None:
            if self.backend != "ray":
                raise ConfigError(f"collector.ray_address: only with collector.backend=ray (got {self.backend})")
            check_ray_address("collector.ray_address", self.ray_address)


@register_schema
@dataclass
@defaults_from_yaml("train.yaml", "eval", merge_defaults=False)
class EvalConfig:
    episodes: int
    batch: int
    seed: int

    def validate(self) -> None:
        check_count("eval.episodes", self.episodes, 0)
        check_int_at_least("eval.batch", self.batch, 1)
        check_int_at_least("eval.seed", self.seed, 0)


@register_schema
@dataclass
@defaults_from_yaml("logger/csv.yaml")
class LoggerConfig:
    backend: str
    project: str
    mode: str

    def validate(self) -> None:
        check_one_of("logger.backend", self.backend, LOGGER_BACKENDS, "logger")
        check_one_of("logger.mode", self.mode, WANDB_MODES, "wandb mode")
        if self.backend == "wandb":
            check_installed("logger.backend: wandb", "wandb", "pip install wandb")


@register_schema
@dataclass
@defaults_from_yaml("train.yaml", merge_defaults=False, ignore=("defaults", "hydra"))
class TrainConfig:
    """Every key of a training run; ``env``, ``model`` and ``algorithm`` are their own sections."""

    seed: int
    env_batch: int
    threads: int
    progress: bool
    checkpoint_every_episodes: int
    checkpoint_buffer: bool
    keep_last: bool
    compile: bool
    bf16: bool
    device: str
    resume: str | None
    plugins: tuple[str, ...]
    run_dir: str | None = None  # the run folder
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    model: dict = field(default_factory=lambda: {"name": "astg"})  # the model section, checked by the registry
    algorithm: Any = field(default_factory=DeepVConfig)  # the algorithm's registered config dataclass

    def validate(self) -> None:
        check_int_at_least("seed", self.seed, 0)
        check_int_at_least("env_batch", self.env_batch, 1)
        check_int_at_least("threads", self.threads, 1)
        check_count("checkpoint_every_episodes", self.checkpoint_every_episodes, 1)
        if self.run_dir is not None and not self.run_dir.strip():  # '' would be the current directory
            raise ConfigError("run_dir: must name a folder, got ''")
        self.collector.validate()
        check_device("device", self.device)
        if self.device != "cpu" and self.collector.backend != "sync":
            raise ConfigError(f"device: {self.device} works with collector.backend=sync only "
                              f"(worker processes score on the CPU), got collector.backend={self.collector.backend}")
        self.eval.validate()
        self.logger.validate()


SECTIONS = ("env", "model", "algorithm")  # typed by their own registries, after the plugins are imported


def train_config(data: Mapping[str, Any], named: bool = True) -> TrainConfig:
    """A validated :class:`TrainConfig` from the resolved config mapping. ``named``: the user's own config
    (its plugins are imported); else a run folder's config.yaml, whose plugins the user must have named."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"config: expected a mapping of keys, got {type(data).__name__}")
    data = dict(data)
    missing = [key for key in SECTIONS if key not in data]
    if missing:
        raise ConfigError(f"{missing[0]}: missing section")
    sections = {key: data.pop(key) for key in SECTIONS}
    cfg = typed(TrainConfig, data, prefix="")
    cfg.validate()
    if named:  # before the sections are checked: a plugin may register their names
        import_plugins(cfg.plugins)
    else:
        check_plugins_named(cfg.plugins, "run folder config", "pass plugins=[{}] with resume=")
    if not isinstance(sections["env"], Mapping):
        raise ConfigError("env: expected a mapping of env keys")
    env_seed = sections["env"].get("seed", ENV_DEFAULT_SEED)
    if env_seed != ENV_DEFAULT_SEED and env_seed != cfg.seed:  # one rule: the run's seed seeds its worlds
        raise ConfigError(f"env.seed: a run's training worlds are seeded by its seed (seed={cfg.seed}); set "
                          f"seed={env_seed} instead, got env.seed={env_seed}")
    cfg.env = EnvConfig.from_dict({**sections["env"], "seed": cfg.seed})
    if cfg.env.action_mode != "discrete":
        raise ConfigError(f"env.action_mode: training needs discrete actions (the lookahead actor scores the "
                          f"env's action table), got {cfg.env.action_mode!r}")
    if not isinstance(sections["model"], Mapping):
        raise ConfigError("model: expected a mapping of model keys")
    model_config(sections["model"])  # raises on a bad key or value
    cfg.model = dict(sections["model"])
    if not isinstance(sections["algorithm"], Mapping):
        raise ConfigError("algorithm: expected a mapping of algorithm keys")
    cfg.algorithm = algorithm_config(sections["algorithm"])
    check_memory(cfg)
    return cfg


MEMORY_DEFAULTS = {"algorithm.buffer_size": 100000, "env_batch": 16, "eval.batch": 100}  # configs/train.yaml, deep_v.yaml
ENV_DEFAULT_SEED = 0  # env.seed of configs/env/default.yaml: what a run's config holds unless the user set it
MAX_SEED = 2**63 - 1  # torch.manual_seed and the episode seeds take 64-bit integers


def check_memory(cfg: TrainConfig, available: int | None = None) -> None:
    """Refuses, naming the key, a run whose replay buffer, collection round or lookahead would need
    more than half the machine's memory (``available`` bytes; default: its physical memory) — values that
    pass every range check and then exhaust memory hours in (issue #19 item 7). The estimates are
    lower bounds: the entries of one transition (s and s', an observation sized by the env's spec), one
    round of env_batch × max_steps steps, and the lookahead's [worlds, actions, humans] tensors."""
    import os

    if cfg.seed > MAX_SEED:
        raise ConfigError(f"seed: must be at most {MAX_SEED} (a 64-bit integer), got {cfg.seed}")
    if available is None:
        available = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    env = cfg.env
    default_env = EnvConfig.from_dict({"scenario": env.scenario, "human": {"policy": env.human.policy},
                                       "recording": dataclasses.asdict(env.recording)})
    # the sizes the needs grow with: key -> (this run's value, the default's)
    sizes = {"algorithm.buffer_size": (cfg.algorithm.buffer_size, MEMORY_DEFAULTS["algorithm.buffer_size"]),
             "env_batch": (cfg.env_batch, MEMORY_DEFAULTS["env_batch"]),
             "eval.batch": (cfg.eval.batch, MEMORY_DEFAULTS["eval.batch"]),
             "env.time_limit": (env.time_limit, default_env.time_limit),
             "env.n_dynamic": (env.n_dynamic, default_env.n_dynamic), "env.n_static": (env.n_static, default_env.n_static),
             "env.history": (env.history, default_env.history), "env.n_headings": (env.n_headings, default_env.n_headings),
             "env.n_speeds": (env.n_speeds, default_env.n_speeds)}
    target_width = env.action_count if cfg.algorithm.q_network else 1  # the cached target output per transition

    def needs(at: Mapping[str, Any]) -> dict[str, tuple[float, str]]:  # the need's own key -> (bytes, what)
        world = dataclasses.replace(env, time_limit=at["env.time_limit"], n_dynamic=at["env.n_dynamic"],
                                    n_static=at["env.n_static"], history=at["env.history"],
                                    n_headings=at["env.n_headings"], n_speeds=at["env.n_speeds"])
        humans, actions = sum(SCENARIOS[world.scenario].counts(world)), world.action_count
        observation = observation_bytes(world)  # from the env's spec
        transition = 2 * observation + 16 + 4 * (actions if cfg.algorithm.q_network else target_width)
        worlds = max(at["env_batch"], at["eval.batch"])
        return {
            "algorithm.buffer_size": (at["algorithm.buffer_size"] * transition,
                                      f"a replay buffer of {at['algorithm.buffer_size']} transitions"),
            "env.time_limit": (at["env_batch"] * world.max_steps * transition,
                               f"a collection round of {at['env_batch']} worlds × {world.max_steps} steps"),
            "env.n_headings": (worlds * actions * (humans * 96 + observation),  # ~a dozen [B, A, N] temporaries
                               f"the lookahead over {actions} actions in {worlds} worlds"),
        }

    budget = available / 2  # the rest of the run (networks, optimizer, ORCA, Python) needs its share
    now = {key: value for key, (value, _) in sizes.items()}
    key, (size, what) = max(needs(now).items(), key=lambda item: item[1][0])
    if size <= budget:
        return
    # blame the size the user set: the first whose default alone would fit, the need's own key among them first
    for culprit in (key, *sizes):
        value, default = sizes[culprit]
        if value != default and max(v[0] for v in needs({**now, culprit: default}).values()) <= budget:
            break
    else:
        culprit = key
    if culprit != key and f"{sizes[culprit][0]} " not in what:  # the value the message is about, said once
        what = f"{what} with {culprit}={sizes[culprit][0]}"
    raise ConfigError(f"{culprit}: {what} needs at least {size / 2**30:.1f} GiB, more than half of this "
                      f"machine's {available / 2**30:.1f} GiB")


def _key_paths(mapping: Mapping[str, Any], prefix: str = "") -> set[str]:
    """Dotted paths of a nested mapping's leaves (an empty mapping is a leaf)."""
    return set(leaves(mapping, prefix))


def leaves(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{dotted path: value} of a nested mapping's leaves (an empty mapping is a leaf)."""
    found: dict[str, Any] = {}
    for key, value in mapping.items():
        if isinstance(value, Mapping) and value:
            found.update(leaves(value, f"{prefix}{key}."))
        else:
            found[f"{prefix}{key}"] = value
    return found


def typed_mapping(data: Mapping[str, Any], cfg: TrainConfig) -> dict[str, Any]:
    """``cfg`` (the :func:`train_config` of ``data``) as a nested mapping, every key set: what a run of
    ``data`` runs with, today's defaults filling the keys ``data`` lacks."""
    typed = {f.name: getattr(cfg, f.name) for f in fields(cfg)}
    typed = {key: asdict(v) if is_dataclass(v) else v for key, v in typed.items()}
    name, model = model_config(data["model"])
    typed["model"] = {"name": name, **asdict(model)}
    return typed


def defaulted_keys(data: Mapping[str, Any], cfg: TrainConfig) -> list[str]:
    """The keys ``cfg`` (the validated :func:`train_config` of ``data``) holds that ``data`` does not set,
    so that they took today's defaults: [] for a config written by this version, e.g.
    ["algorithm.il_optimizer"] for one written before that key existed. Keys whose default is the
    behaviour from before they existed (:data:`astg_rl.run_files.KEYS_ADDED`) are not counted."""
    typed = typed_mapping(data, cfg)
    return sorted(_key_paths(typed) - _key_paths(data) - {"env.seed"} - set(KEYS_ADDED))  # env.seed: the run's
