"""Running an exported policy on a robot: NumPy and ONNX Runtime only (``pip install -e '.[deploy]'``).

Nothing here imports torch, TorchRL, Hydra or the simulator. :class:`Policy` acts on one world's
observation (docs/deploy.md); :mod:`astg_rl.deploy.ros2` is the ROS 2 bridge.
"""

from astg_rl.deploy.policy import Decision, ObservationError, Policy, PolicyFileError

__all__ = ["Decision", "ObservationError", "Policy", "PolicyFileError"]
