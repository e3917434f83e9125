"""astg-rl: crowd navigation with attention-based spatial-temporal graphs, on TorchRL.

The simulator is imported on first use (``astg_rl.CrowdNavEnv``), so that :mod:`astg_rl.deploy` runs
with NumPy and ONNX Runtime alone; ``astg_rl/CrowdNav-v0`` is registered with Gymnasium on import
without importing it.
"""

__version__ = "0.1.0"
__all__ = ["CrowdNavEnv", "EnvConfig", "__version__"]

_LAZY = {"CrowdNavEnv": "astg_rl.envs", "EnvConfig": "astg_rl.envs"}
GYM_ENV_ID = "astg_rl/CrowdNav-v0"  # the Gymnasium id of one world (astg_rl.envs.gym)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'astg_rl' has no attribute {name!r}")


def _register_gym() -> None:
    try:
        import gymnasium
    except ImportError:  # a deploy-only install
        return
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point="astg_rl.envs.gym:CrowdNavGymEnv")


_register_gym()
