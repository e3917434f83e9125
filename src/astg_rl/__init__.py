"""astg-rl: crowd navigation with attention-based spatial-temporal graphs, on TorchRL."""

from astg_rl.envs import CrowdNavEnv, EnvConfig

__version__ = "0.1.0"
__all__ = ["CrowdNavEnv", "EnvConfig", "__version__"]

from astg_rl.envs.gym import register as _register_gym

_register_gym()
