"""astg-rl: crowd navigation with attention-based spatial-temporal graphs, on TorchRL.

The simulator is imported on first use (``astg_rl.CrowdNavEnv``), so that :mod:`astg_rl.deploy` runs
with NumPy and ONNX Runtime alone; ``astg_rl/CrowdNav-v0`` is registered with Gymnasium on import
without importing it.
"""

import sys

__version__ = "0.1.0"
__all__ = ["CrowdNavEnv", "EnvConfig", "__version__"]

_LAZY = {"CrowdNavEnv": "astg_rl.envs", "EnvConfig": "astg_rl.envs"}
GYM_ENV_ID = "astg_rl/CrowdNav-v0"  # the Gymnasium id of one world (astg_rl.envs.gym)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'astg_rl' has no attribute {name!r}")


def _register(gymnasium) -> None:
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point="astg_rl.envs.gym:CrowdNavGymEnv")


class _RegisterWhenImported:
    """A meta-path finder that registers the env with Gymnasium when Gymnasium is first imported, so that
    ``import astg_rl`` costs no Gymnasium import (the commands never need it). It hands Gymnasium's own
    spec on (found by the finders after it, asked directly), with a loader that registers once the module
    has run; a mere look-up (``importlib.util.find_spec("gymnasium")``, as TorchRL makes) leaves it in
    place for the import."""

    def find_spec(self, name: str, path=None, target=None):
        if name != "gymnasium":
            return None
        finders = sys.meta_path[sys.meta_path.index(self) + 1:] if self in sys.meta_path else sys.meta_path
        for finder in finders:
            spec = finder.find_spec(name, path, target) if hasattr(finder, "find_spec") else None
            if spec is not None:
                if spec.loader is not None:
                    spec.loader = _AfterImport(spec.loader, self)
                return spec
        return None

    def imported(self, module) -> None:
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        try:
            _register(module)
        except Exception as err:  # never the reason an import of Gymnasium fails
            import warnings

            warnings.warn(f"astg_rl: {GYM_ENV_ID} could not be registered with Gymnasium ({err})", stacklevel=2)


class _AfterImport:
    """The loader of a module, which tells ``finder.imported(module)`` once the module has run (every
    other attribute is the module's own loader's)."""

    def __init__(self, loader, finder: _RegisterWhenImported) -> None:
        self._loader, self._finder = loader, finder

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        self._loader.exec_module(module)
        self._finder.imported(module)

    def __getattr__(self, name: str):
        return getattr(self._loader, name)


def _register_gym() -> None:
    if "gymnasium" in sys.modules:
        _register(sys.modules["gymnasium"])
    elif not any(isinstance(finder, _RegisterWhenImported) for finder in sys.meta_path):
        sys.meta_path.insert(0, _RegisterWhenImported())


_register_gym()
