"""Config mechanics shared by every subpackage: the error type, typed dataclass building, YAML loading.

A config section is a dataclass that declares its fields' types; the shipped ones take every default
(and its one-line comment) from their YAML under ``configs/`` with :func:`defaults_from_yaml`, so a
value has one home. A section is built from a (nested) mapping or DictConfig with :func:`typed`:
OmegaConf's structured merge and ``to_object`` type it, unknown keys and values of the wrong type are
refused in one line naming ``section.key``. Range checks live in each dataclass's ``validate`` and use
the small ``check_*`` helpers below, so every message has the same shape::

    env.robot.radius: must be a positive number, got -0.3

The shipped YAML files are under :data:`CONFIG_DIR` (``src/astg_rl/configs``, also ``./configs``).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import math
import os
import re
import sys
import types
import typing
from pathlib import Path
from typing import Any, Mapping, Sequence

from astg_rl.io import first_line

CONFIG_DIR = Path(__file__).resolve().parent / "configs"


class ConfigError(ValueError):
    """A config key or value is invalid; the message names the key."""


# -------------------------------------------------------------------- value checks
def is_number(value: Any) -> bool:
    """A finite int or float (bools are not numbers here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def check_positive(key: str, value: Any) -> None:
    if not is_number(value) or value <= 0:
        raise ConfigError(f"{key}: must be a positive number, got {value!r}")


def check_non_negative(key: str, value: Any) -> None:
    if not is_number(value) or value < 0:
        raise ConfigError(f"{key}: must be a non-negative number, got {value!r}")


def check_int_at_least(key: str, value: Any, low: int) -> None:
    if not is_int(value) or value < low:
        raise ConfigError(f"{key}: must be an integer >= {low}, got {value!r}")


COUNT_LIMIT = 10**7  # episodes, updates, epochs: ten million is more than a year of training here (an RL episode ≥ 1 s)
BATCH_LIMIT = 10**6  # transitions in one update


def check_count(key: str, value: Any, low: int, high: int = COUNT_LIMIT) -> None:
    """An integer count in [low, high]; ConfigError naming the key otherwise (the upper bound: what a run
    could finish, :data:`COUNT_LIMIT`)."""
    check_int_at_least(key, value, low)
    if value > high:
        raise ConfigError(f"{key}: must be at most {high:,} (a run that could not finish), got {value:,}")


def check_positive_int(key: str, value: Any) -> None:
    if not is_int(value) or value < 1:
        raise ConfigError(f"{key}: must be a positive integer, got {value!r}")


def check_in_unit_interval(key: str, value: Any, open_low: bool = False) -> None:
    """``value`` in [0, 1] (or (0, 1] with ``open_low``)."""
    if not is_number(value) or value > 1 or value < 0 or (open_low and value == 0):
        interval = "(0, 1]" if open_low else "[0, 1]"
        raise ConfigError(f"{key}: must lie in {interval}, got {value!r}")


def check_one_of(key: str, value: Any, known: Sequence[str] | Mapping[str, Any], what: str = "") -> None:
    if value not in known:
        names = sorted(known)
        raise ConfigError(f"{key}: unknown {what + ' ' if what else ''}{value!r}; known: {names}")


def check_device(key: str, value: Any) -> None:
    """Raises ConfigError unless ``value`` names a torch device that this machine has ("cpu", the default,
    needs no look: a config that names it is checked without importing torch)."""
    if value == "cpu":
        return
    import torch

    try:
        device = torch.device(value)
    except (RuntimeError, TypeError):
        raise ConfigError(f"{key}: not a torch device: {value!r} (e.g. cpu, cuda, cuda:1, mps)") from None
    if device.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if count == 0:
            raise ConfigError(f"{key}: {value} requested, but this machine has no CUDA device (use cpu)")
        if device.index is not None and device.index >= count:
            raise ConfigError(f"{key}: {value} requested, but this machine has {count} CUDA device(s)")
    elif device.type == "mps" and not torch.backends.mps.is_available():
        raise ConfigError(f"{key}: mps requested, but it is not available here (use cpu)")
    elif device.type not in ("cpu", "cuda", "mps"):
        raise ConfigError(f"{key}: unsupported device type {device.type!r} (cpu, cuda or mps)")


def check_installed(key: str, module: str, install: str) -> None:
    """Raises ConfigError unless ``module`` can be imported (``key: needs <module>, which is not
    installed (<install>)``): checked when a config asks for it, before any work is done."""
    if importlib.util.find_spec(module) is None:
        raise ConfigError(f"{key}: needs {module}, which is not installed ({install})")


def check_ray_address(key: str, address: Any, timeout_s: float = 5.0) -> None:
    """Raises ConfigError unless a Ray cluster's address (``host:port``, ``ray://host:port``; ``auto``
    is left to Ray) accepts a connection within ``timeout_s``: ``ray.init`` itself waits minutes on an
    address where nothing answers."""
    import socket

    if not isinstance(address, str) or not address.strip():
        raise ConfigError(f"{key}: a Ray cluster's address is host:port, got {address!r}")
    if address == "auto":
        return
    host, _, port = address.split("://", 1)[-1].rpartition(":")
    if not host or not port.isdigit():
        raise ConfigError(f"{key}: a Ray cluster's address is host:port, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as err:
        raise ConfigError(f"{key}: no Ray cluster answers at {address!r} ({err.strerror or err})") from None


def check_sizes(key: str, sizes: Any) -> None:
    """Raises ConfigError unless ``sizes`` is a non-empty sequence of positive integers."""
    ok = isinstance(sizes, (list, tuple)) and len(sizes) > 0 and all(is_int(s) and s > 0 for s in sizes)
    if not ok:
        raise ConfigError(f"{key}: must be a non-empty list of positive integers, got {sizes!r}")


# -------------------------------------------------------------------- typed dataclasses
def _type_name(tp: Any) -> str:
    """How an annotation reads in an error message: "an integer", "a list of 2 numbers", "null"."""
    names = {int: "an integer", float: "a number", bool: "true or false", str: "a string", dict: "a mapping",
             type(None): "null"}
    if tp in names:
        return names[tp]
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        plural = {int: "integers", float: "numbers", str: "strings", bool: "booleans"}
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {plural.get(args[0], _type_name(args[0]))}"
        if len(set(args)) == 1:
            return f"a list of {len(args)} {plural.get(args[0], _type_name(args[0]))}"
        return f"a list of {len(args)} values"
    if typing.get_origin(tp) is dict:
        return "a mapping"
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return " or ".join(_type_name(option) for option in typing.get_args(tp))
    return getattr(tp, "__name__", str(tp).replace("typing.", ""))


def _annotation(cls: type, path: list[str]) -> Any:
    """The annotation of the field at ``path`` (names, list indices left out) below dataclass ``cls``."""
    tp: Any = cls
    for name in path:
        tp = _dataclass_of(tp)
        if tp is None:
            return Any
        tp = typing.get_type_hints(tp).get(name, Any)
    return tp


def _dataclass_of(tp: Any) -> type | None:
    """The dataclass an annotation names (``X`` or ``X | None``), or None."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        tp = next((t for t in typing.get_args(tp) if t is not type(None)), None)
    return tp if isinstance(tp, type) and dataclasses.is_dataclass(tp) else None


def _check_structure(cls: type, data: Any, prefix: str) -> None:
    """Every key of ``data`` is a field of ``cls``, a nested section is a mapping, and every value has
    the type its field declares (:func:`check_value`): ConfigError naming ``prefix.key`` otherwise."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix or 'config'}: expected a mapping, got {type(data).__name__}")
    fields = {f.name for f in dataclasses.fields(cls)}
    dotted = (lambda name: f"{prefix}.{name}") if prefix else (lambda name: str(name))
    unknown = [k for k in data if k not in fields]
    if unknown:
        raise ConfigError(f"{dotted(unknown[0])}: unknown key; known keys: {sorted(fields)}")
    hints = typing.get_type_hints(cls)
    for name, value in data.items():
        nested = _dataclass_of(hints[name])
        if nested is not None and not (value is None and nested is not hints[name]) and not isinstance(value, nested):
            _check_structure(nested, value, dotted(name))
        elif nested is None:
            check_value(dotted(name), value, hints[name])


def check_value(key: str, value: Any, tp: Any) -> None:
    """ConfigError unless ``value`` has the type of annotation ``tp`` (int, float, bool, str, dict,
    tuple[...], ``X | None``) exactly as the config contract reads it: a bool is no number, a number is
    finite, a string is no number or bool, a list stands for a tuple. OmegaConf, which then types the
    value, would read "yes" as true, "3" as 3 and accept NaN."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(tp)
        if value is None and type(None) in options:
            return
        for option in (o for o in options if o is not type(None)):
            try:
                return check_value(key, value, option)
            except ConfigError:
                pass
        raise ConfigError(f"{key}: must be {' or '.join(_type_name(o) for o in options)}, got {value!r}")
    if origin is tuple:
        args = typing.get_args(tp)
        variadic = len(args) == 2 and args[1] is Ellipsis
        if not isinstance(value, (list, tuple)) or (not variadic and len(args) != len(value)):
            raise ConfigError(f"{key}: must be {_type_name(tp)}, got {value!r}")
        for element, each in zip(value, [args[0]] * len(value) if variadic else args):
            check_value(key, element, each)
        return
    problem = {bool: (lambda v: not isinstance(v, bool), "true or false"),
               int: (lambda v: not is_int(v), "an integer"),
               float: (lambda v: not is_number(v), "a number"),
               str: (lambda v: not isinstance(v, str), "a string")}.get(tp)
    if problem is not None and problem[0](value):
        raise ConfigError(f"{key}: must be {problem[1]}, got {value!r}")
    if (tp is dict or origin is dict) and not isinstance(value, Mapping):
        raise ConfigError(f"{key}: must be a mapping, got {value!r}")


def _plain(value: Any) -> Any:
    """``value`` as OmegaConf takes it literally: float subclasses (numpy's) as floats, a string's
    ``${`` escaped (a config's values are resolved already: nothing in them is interpolated again)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and type(value) is not float:
        return float(value)
    if isinstance(value, str) and "${" in value:
        return value.replace("${", "\\${")
    return value


def as_declared(value: Any, tp: Any) -> Any:
    """``value`` in the form its annotation declares: a list becomes a tuple where a tuple is declared
    (element-wise, recursively), an int a float where a float is; nested dataclasses field by field."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return None
        options = [t for t in typing.get_args(tp) if t is not type(None)]
        tp, origin = options[0], typing.get_origin(options[0])
    if origin is tuple and isinstance(value, (list, tuple)):
        args = typing.get_args(tp)
        each = [args[0]] * len(value) if len(args) == 2 and args[1] is Ellipsis else list(args)
        return tuple(as_declared(v, a) for v, a in zip(value, each)) if len(each) == len(value) else tuple(value)
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        hints = typing.get_type_hints(type(value))
        for f in dataclasses.fields(value):
            object.__setattr__(value, f.name, as_declared(getattr(value, f.name), hints[f.name]))
    return value


def schema_name(cls: type) -> str:
    """The name a config dataclass is stored under in Hydra's ConfigStore: its dotted path."""
    return f"{cls.__module__}.{cls.__qualname__}"


def register_schema(cls: type) -> type:
    """Stores config dataclass ``cls`` in Hydra's ConfigStore (as :func:`schema_name`), the schema that
    :func:`typed` merges a section into; a class decorator (the registries of models and algorithms call
    it for theirs). A user's Hydra config can extend a schema by that name in its defaults list."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=schema_name(cls), node=cls)
    return cls


def schema(cls: type):
    """The ConfigStore schema of ``cls`` (a DictConfig typed as ``cls``), stored on first use for a
    dataclass that no registry stored."""
    from hydra.core.config_store import ConfigStore
    from hydra.plugins.config_source import ConfigLoadError

    store, name = ConfigStore.instance(), f"{schema_name(cls)}.yaml"
    try:
        return store.load(name).node
    except ConfigLoadError:
        register_schema(cls)
        return store.load(name).node


def typed(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    """``data`` (a mapping or a DictConfig) as dataclass ``cls``, its defaults under the keys ``data``
    lacks: the keys and the values' types checked here (:func:`_check_structure`), then merged into the
    class's ConfigStore schema (:func:`schema`), the instance made by ``OmegaConf.to_object`` (so the dataclass's own range checks, run when it
    is made, see typed values) and its tuples made tuples again. ConfigError in one line naming
    ``prefix.key``: ``env.robot.radius: must be a number, got 'abc'``."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    _check_structure(cls, data, prefix)
    try:
        made = OmegaConf.to_object(OmegaConf.merge(schema(cls), _plain(data)))
    except OmegaConfBaseException as err:
        path = [part for part in re.split(r"\.|\[\d+\]", err.full_key or "") if part]
        value: Any = data
        for part in path:  # the whole value the user gave (a list, not its bad element)
            value = value.get(part) if isinstance(value, Mapping) else value
        where = ".".join([*([prefix] if prefix else []), *path]) or prefix or "config"
        raise ConfigError(f"{where}: must be {_type_name(_annotation(cls, path))}, got {value!r}") from None
    return as_declared(made, cls)


def defaults_from_yaml(config_file: str, *section: str, merge_defaults: bool = True, ignore: tuple[str, ...] = ()):
    """Class decorator, below ``@dataclass`` (so it runs first): the default of every field left without one is read from a
    shipped YAML (``configs/<config_file>``, at ``section``), so each default value and its one-line
    comment have one home, the YAML; the dataclass declares the types. Fields inherited from a base
    dataclass take this YAML's values too (``RobotConfig`` from ``robot:``). A field the YAML lacks, or a
    YAML key that is no field, is an error at import; fields given a default in code (a nested group,
    an interpolated path) are left as they are. ``merge_defaults``: merge the YAML's ``defaults:`` files
    (false for train.yaml, whose defaults list names config groups); ``ignore``: YAML keys that are not
    the dataclass's (train.yaml's ``hydra``)."""

    def apply(cls: type) -> type:
        path = CONFIG_DIR / config_file
        data = read_yaml(path) if merge_defaults else parse_yaml(path.read_text())
        for part in section:
            data = data[part]
        where = f"{config_file}{''.join(f':{p}' for p in section)}"
        hints = typing.get_type_hints(cls)
        inherited = {f.name: f for base in cls.__mro__[1:] if dataclasses.is_dataclass(base)
                     for f in dataclasses.fields(base)}
        own = dict(cls.__dict__.get("__annotations__", {}))
        unset = [n for n in own if n not in cls.__dict__] + [n for n in inherited if n not in own]
        missing = [n for n in unset if n not in data]
        if missing:
            raise ConfigError(f"{where}: no value for {', '.join(missing)} (the YAML holds every default of "
                              f"{cls.__name__})")
        nested = {n for n in own if n in cls.__dict__}  # defaults given in code
        unknown = [k for k in data if k not in unset and k not in nested and k != "name" and k not in ignore
                   and not (isinstance(data[k], Mapping) and k in hints)]
        if unknown:
            raise ConfigError(f"{where}: {', '.join(unknown)} is no field of {cls.__name__}")
        annotations = {n: inherited[n].type for n in unset if n not in own}
        cls.__annotations__ = {**annotations, **own}  # inherited fields keep their place, with new defaults
        for name in unset:
            check_value(f"{where}.{name}", data[name], hints[name])  # a mistyped shipped default fails at import
            value = as_declared(data[name], hints[name])
            if isinstance(value, (dict, list)):
                setattr(cls, name, dataclasses.field(default_factory=lambda v=value: _copy(v)))
            else:
                setattr(cls, name, value)
        return cls

    return apply


def _copy(value: Any) -> Any:
    import copy

    return copy.deepcopy(value)


# -------------------------------------------------------------------- mappings and YAML
def parse_yaml(text: str) -> Any:
    """``yaml.safe_load`` with libyaml's C parser where PyYAML has it (the shipped YAML is read at every
    command's start: the C parser reads it in a fraction of the pure-Python one's time)."""
    import yaml

    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def read_yaml(path: Path, what: str = "config", _including: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Reads one YAML mapping, merging the files of its ``defaults`` list (same folder) under it;
    ConfigError naming the file when it is not readable YAML, not a mapping, or includes itself."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what}: no such file {str(path)!r}")
    if path.resolve() in _including:
        chain = " -> ".join(p.name for p in (*_including, path.resolve()))
        raise ConfigError(f"{what} {path.name}: its defaults include it again ({chain})")
    try:
        data = parse_yaml(path.read_text()) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise ConfigError(f"{what} {path.name}: not valid YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(data, Mapping):
        raise ConfigError(f"{what} {path.name}: expected a mapping of keys")
    defaults = data.pop("defaults", []) or []
    if not isinstance(defaults, list) or not all(isinstance(b, str) for b in defaults):
        raise ConfigError(f"{what} {path.name}: defaults must be a list of file names, got {defaults!r}")
    merged: dict[str, Any] = {}
    for base in defaults:
        if base == "_self_":
            continue
        merged = merge(merged, read_yaml(path.parent / f"{base}.yaml", what, (*_including, path.resolve())))
    return merge(merged, data)


def merge(*mappings: Mapping[str, Any]) -> dict[str, Any]:
    """The mappings merged left to right into a new dict, nested sections key by key (the later value
    wins; a mapping merges into a mapping)."""
    merged: dict[str, Any] = {}
    for mapping in mappings:
        for key, value in mapping.items():
            mine = merged.get(key)
            merged[key] = merge(mine, value) if isinstance(mine, Mapping) and isinstance(value, Mapping) else value
    return merged


def with_dotted(data: Mapping[str, Any], overrides: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """``data`` merged with dotted-key overrides ({"robot.radius": 0.4, "n_dynamic": 10} sets
    ``robot: {radius: 0.4}`` and ``n_dynamic``), as :func:`merge` does; ConfigError naming
    ``prefix.key`` where two overrides make one key both a value and a group of keys."""
    nested: dict[str, Any] = {}
    for dotted, value in overrides.items():
        node = nested
        *parents, leaf = dotted.split(".")
        for part in parents:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"{prefix}.{dotted}: {part!r} is both a key and a group of keys")
            node = child
        node[leaf] = value
    return merge(data, nested)


def shipped_names(group: str) -> list[str]:
    """Names of the YAML files shipped in ``configs/<group>``."""
    return sorted(p.stem for p in (CONFIG_DIR / group).glob("*.yaml"))


def load_group_yaml(group: str, name_or_path: str) -> dict[str, Any]:
    """``configs/<group>/<name>.yaml`` by shipped name, or any YAML path, as a merged mapping."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        if name_or_path not in shipped_names(group):
            raise ConfigError(f"{group}: unknown {group} config {name_or_path!r}; known: {shipped_names(group)}")
        return compose_group(group, name_or_path)
    return read_yaml(path, f"{group} config")


def compose_group(group: str, name: str) -> dict[str, Any]:
    """The shipped ``configs/<group>/<name>.yaml`` composed by Hydra (its defaults list merged), as a
    plain mapping: what ``<group>=<name>`` gives ``astg-train``."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    def composed() -> dict[str, Any]:
        return OmegaConf.to_container(compose(config_name=f"{group}/{name}")[group], resolve=True)

    if GlobalHydra.instance().is_initialized():  # inside a Hydra app or a test's compose: its search path
        return composed()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return composed()


NAMED_PLUGINS: set[str] = set()  # the plugins the user named in this process: the only ones a file may rely on


def import_plugins(modules: tuple[str, ...]) -> None:
    """Imports each module of ``plugins`` (a dotted name, found on sys.path or in the current folder),
    so that the models, graph layers, algorithms and scenarios it registers can be named in a config;
    ConfigError naming the module when it cannot be imported. Only for modules the user named (on a
    command line, in a config they passed): a checkpoint or a run folder never imports code
    (:func:`check_plugins_named`)."""
    for name in modules:
        if not name or not all(part.isidentifier() for part in name.split(".")):
            raise ConfigError(f"plugins: {name!r} is not a module name (e.g. my_layers or mypkg.layers)")
        if os.getcwd() not in sys.path:  # console scripts do not put the current folder on sys.path;
            sys.path.append(os.getcwd())  # it stays, so spawned workers find the module too
        try:
            importlib.import_module(name)
        except Exception as err:  # noqa: BLE001 - any failure of a user module is one line naming it
            raise ConfigError(f"plugins: cannot import {name!r} ({type(err).__name__}: {first_line(err)})") from None
        NAMED_PLUGINS.add(name)


def check_plugins_named(modules: tuple[str, ...] | list[str], what: str, how: str) -> None:
    """ConfigError unless every plugin a file names (``what``: "checkpoint '...'", say) was named by the
    user (:func:`import_plugins`): a shared checkpoint or run folder must not make this program import
    code. ``how``: how the user names them (e.g. "astg-eval --plugins m")."""
    missing = [name for name in modules if name not in NAMED_PLUGINS]
    if missing:
        raise ConfigError(f"{what} names plugins {missing} (code it needs); a file never makes this program import "
                          f"code: import them yourself ({how.format(' '.join(missing))})")
