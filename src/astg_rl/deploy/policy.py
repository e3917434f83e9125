"""An exported policy run by ONNX Runtime: NumPy in, a velocity out, no torch, TorchRL, Hydra or simulator.

    from astg_rl.deploy import Policy
    policy = Policy("astg.onnx")                   # a file written by astg-export
    action = policy.act({"robot/state": robot,     # [9]: px, py, vx, vy, radius, gx, gy, v_pref, theta
                         "humans/state": humans,   # [n, 5]: px, py, vx, vy, radius (n <= policy.max_humans)
                         "humans/history": past})  # [n, H, 5]: the last H frames, oldest first (models that read it)
    # action: [2] float32, (vx, vy) in the world frame, or (v, rotation) for a unicycle robot

One world's observation is a dict keyed as the env's observation keys joined with "/", without the
batch dimension: what ``CrowdNavEnv`` gives for one world is a valid observation, so a test and a robot
make the same call. Optional keys: ``humans/mask`` [n] (default: every row is a person),
``humans/static`` [n] (default: nobody stands still), ``step_count`` (default 0: steps since the start,
which the planner's reward estimate reads only near the trained time limit), and ``humans/history`` for a
model that does not read it. Any other key, a wrong shape, more humans than the file takes, or a value
that is not finite is refused with :class:`ObservationError`, one line naming the key.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

METADATA_KEY = "astg_rl"  # as astg_rl.policies.export writes it
FORMATS = (1,)  # the metadata layouts this runtime reads
OPTIONAL = ("humans/mask", "humans/static", "step_count")


class ObservationError(ValueError):
    """An observation this policy cannot act on; the message is one line naming the key."""


class PolicyFileError(ValueError):
    """A file that is not an exported policy this runtime can run; one line."""


@dataclass(frozen=True)
class Decision:
    """One decision: ``action`` [2] float32, ``value`` its score r̂ + γ̄·V(s'), ``index`` its row of
    :attr:`Policy.actions`."""

    action: np.ndarray
    value: float
    index: int


class Policy:
    """An ``astg-export`` file on ONNX Runtime (one thread by default).

    Attributes read from the file: ``metadata`` (all of it), ``max_humans``, ``history`` (frames of
    humans/history), ``kinematics`` ("holonomic" or "unicycle"), ``actions`` [A, 2], ``time_step`` (s),
    ``reads`` (the inputs the policy's graph uses).
    """

    def __init__(self, path: str | os.PathLike, threads: int = 1):
        import onnxruntime as ort

        self.path = os.fspath(path)
        options = ort.SessionOptions()
        options.intra_op_num_threads = options.inter_op_num_threads = int(threads)
        options.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(self.path, options, providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime's own types: a missing, truncated or foreign file
            raise PolicyFileError(f"{self.path}: not a model ONNX Runtime can open "
                                  f"({_first_line(err)})") from None
        raw = self.session.get_modelmeta().custom_metadata_map.get(METADATA_KEY)
        try:
            self.metadata: dict[str, Any] = json.loads(raw) if raw else {}
        except ValueError:
            self.metadata = {}
        if self.metadata.get("format") not in FORMATS:
            raise PolicyFileError(f"{self.path}: not written by astg-export (no '{METADATA_KEY}' metadata of "
                                  f"format {', '.join(map(str, FORMATS))})")
        try:
            self.inputs = {spec["name"]: spec for spec in self.metadata["inputs"]}
            self.max_humans = int(self.metadata["max_humans"])
            self.history = int(self.metadata["history"])
            self.kinematics = str(self.metadata["kinematics"])
            self.actions = np.asarray(self.metadata["actions"], dtype=np.float32).reshape(-1, 2)
            self.time_step = float(self.metadata["time_step"])
            self.reads = tuple(self.metadata.get("reads", self.inputs))
            float(self.metadata["robot_radius"]), float(self.metadata["v_pref"])
        except (KeyError, TypeError, ValueError) as err:
            raise PolicyFileError(f"{self.path}: its '{METADATA_KEY}' metadata is incomplete ({_first_line(err)})") from None

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """The chosen action [2] for one world's observation."""
        return self.decide(observation).action

    def decide(self, observation: Mapping[str, Any]) -> Decision:
        """The chosen action with its score and row (one world)."""
        action, value, index = self.session.run(None, self.feeds(observation))
        return Decision(action[0], float(value[0]), int(index[0]))

    def feeds(self, observation: Mapping[str, Any]) -> dict[str, np.ndarray]:
        """The session's inputs [1, ...] for one observation: checked, defaulted, padded to max_humans."""
        unknown = sorted(set(observation) - set(self.inputs), key=str)
        if unknown:
            raise ObservationError(f"{unknown[0]}: not an input of this policy (its inputs: {', '.join(self.inputs)})")
        humans = self._array(observation, "humans/state", np.float32)
        if humans.ndim != 2:
            raise ObservationError(f"humans/state: must be [n, {self.inputs['humans/state']['shape'][-1]}], got shape "
                                   f"{list(humans.shape)}")
        n = humans.shape[0]
        if n > self.max_humans:
            raise ObservationError(f"humans/state: {n} humans, and this export takes at most {self.max_humans} "
                                   f"(export again with astg-export --max-humans {n}, or pass the nearest)")
        defaults = {"humans/mask": np.ones(n, dtype=bool), "humans/static": np.zeros(n, dtype=bool),
                    "step_count": np.zeros(1, dtype=np.int64)}
        if "humans/history" not in self.reads:
            defaults["humans/history"] = np.zeros((n, self.history, humans.shape[1]), dtype=np.float32)
        feeds = {}
        for name, spec in self.inputs.items():
            dtype = {"bool": bool, "int64": np.int64}.get(spec["dtype"], np.float32)
            if name in observation:
                value = self._array(observation, name, dtype)
            elif name in defaults:
                value = defaults[name]
            else:
                raise ObservationError(f"{name}: missing; this policy ({self.metadata.get('model')}) reads it")
            if name == "step_count":
                value = value.reshape(1) if value.size == 1 else value
            shape = [n if i == 0 and name.startswith("humans/") else size for i, size in enumerate(spec["shape"])]
            if list(value.shape) != shape:
                raise ObservationError(f"{name}: must have shape {shape} (n = {n} humans), got {list(value.shape)}")
            if name.startswith("humans/") and n < self.max_humans:  # empty slots: zeros, not a person
                value = np.concatenate([value, np.zeros((self.max_humans - n, *value.shape[1:]), dtype=value.dtype)])
            feeds[name] = value[None]
        return feeds

    @staticmethod
    def _array(observation: Mapping[str, Any], name: str, dtype) -> np.ndarray:
        try:
            value = np.asarray(observation[name])
        except Exception as err:  # ragged lists and the like
            raise ObservationError(f"{name}: not an array ({_first_line(err)})") from None
        if value.dtype.kind not in "biuf":
            raise ObservationError(f"{name}: must hold numbers, got dtype {value.dtype}")
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            raise ObservationError(f"{name}: holds a value that is not finite (NaN or infinite)")
        return value.astype(dtype, copy=False)


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return text[0][:200] if text else type(err).__name__
