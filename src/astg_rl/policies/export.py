"""A trained policy as one self-contained ONNX file: the value network *and* its planner.

The exported graph is :class:`DecisionModule`: the lookahead actor of evaluation (the candidate actions,
the humans' one-step propagation, the reward estimate, r̂ + γ̄·V(s') and the argmax; SG-DQN's top-k
refinement) with the checkpoint's weights, traced by ``torch.export`` and written by ``torch.onnx``.

Inputs, one per observation key, named by the key joined with "/", with a leading batch dimension
[B] (B = 1 by default: one robot's world, about 10% faster on ONNX Runtime than a file for any B,
``dynamic_batch``) and at most ``max_humans`` humans (fewer are padded, masked)::

    robot/state     [B, 9]        float32   (px, py, vx, vy, radius, gx, gy, v_pref, theta)
    humans/state    [B, N, 5]     float32   (px, py, vx, vy, radius)
    humans/history  [B, N, H, 5]  float32   the last H frames, oldest first (the newest is humans/state)
    humans/mask     [B, N]        bool      the slot holds a person
    humans/static   [B, N]        bool      the person stands (is not propagated)
    step_count      [B, 1]        int64     steps since the episode began (the time limit enters r̂)

Outputs: ``action`` [B, 2] float32, the chosen row of the action table ((vx, vy), or (v, rotation) for a
unicycle robot); ``value`` [B] float32, its score r̂ + γ̄·V(s'); ``index`` [B] int64, its row.

What a runtime needs to use the file without this library (the action table, the step, the inputs'
widths, where the file came from) is JSON in the model's metadata under :data:`METADATA_KEY`
(:mod:`astg_rl.deploy` reads it).
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import platform
import warnings
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict
from torch import nn

from astg_rl import __version__
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv
from astg_rl.envs.state import HUMAN, ROBOT
from astg_rl.io import atomic_write, first_line
from astg_rl.policies.export_format import (  # noqa: F401  (re-exported: their home before export_format)
    FORMAT, INPUTS, MAX_HUMANS_LIMIT, METADATA_KEY, OUTPUTS, ExportError, check_max_humans,
)
from astg_rl.policies.lookahead import SCORES, LookaheadActor
from astg_rl.policies.trained import TrainedPolicy

NO_CHUNKS = 1 << 62  # the exported graph scores all candidates in one call (chunking would fix the batch size)


def input_key(name: str) -> tuple[str, ...] | str:
    """The tensordict key of an input name ("humans/state" -> ("humans", "state"))."""
    parts = tuple(name.split("/"))
    return parts if len(parts) > 1 else parts[0]


class DecisionModule(nn.Module):
    """The policy's whole decision as a module of plain tensors (the graph ``astg-export`` writes).

    forward(robot/state [B, 9], humans/state [B, N, 5], humans/history [B, N, H, 5], humans/mask [B, N],
    humans/static [B, N], step_count [B, 1]) -> (action [B, 2], value [B], index [B]).
    """

    def __init__(self, actor: LookaheadActor):
        super().__init__()
        self.actor = actor

    def forward(self, robot, humans, history, mask, static, step_count):
        td = TensorDict({input_key(name): value for name, value in
                         zip(INPUTS, (robot, humans, history, mask, static, step_count))}, batch_size=robot.shape[:1])
        scores = self.actor.scores(td)  # [B, A]
        value, index = scores.max(dim=-1)
        return self.actor.actions[index], value, index


def decision_module(policy: TrainedPolicy) -> tuple[DecisionModule, CrowdNavEnv]:
    """The policy's :class:`DecisionModule` (evaluation's actor, unchunked) and the one-world env of its
    training config it was built for; ExportError for a planner no file can hold."""
    if policy.planner.query_env:
        raise ExportError(f"checkpoint {str(policy.checkpoint)!r}: its planner asks the simulator for the humans' "
                          f"next states (algorithm.query_env=true), which no robot has; export needs a policy "
                          f"trained with constant-velocity lookahead")
    env = CrowdNavEnv(policy.env, batch_size=[1], phase="test")
    actor = policy.actor(env, query_env=False, chunk_states=NO_CHUNKS)
    return DecisionModule(actor).eval(), env


def example_inputs(env: CrowdNavEnv, max_humans: int, batch: int = 2) -> tuple[torch.Tensor, ...]:
    """Inputs to trace with: ``batch`` reset worlds of ``env`` with their humans padded (masked) or cut
    to ``max_humans`` slots (the values do not matter to the graph, only their shapes and types)."""
    worlds = CrowdNavEnv(env.cfg, batch_size=[batch], phase="test").reset()
    return tuple(pad_humans(worlds.get(input_key(name)), name, max_humans) for name in INPUTS)


def pad_humans(value: torch.Tensor, name: str, slots: int) -> torch.Tensor:
    """An input [B, N, ...] with its humans axis (dim 1) padded with zeros (mask False) or cut to ``slots``."""
    if not name.startswith("humans/"):
        return value
    n = value.shape[1]
    if n >= slots:
        return value[:, :slots].contiguous()
    pad = value.new_zeros((value.shape[0], slots - n, *value.shape[2:]))
    return torch.cat([value, pad], dim=1)


@dataclass
class ExportReport:
    """What :func:`export_onnx` wrote: the file, its size, and the metadata stored in it."""

    path: Path
    bytes: int
    metadata: dict[str, Any]
    agreement: "Agreement | None" = None


def export_onnx(policy: TrainedPolicy, out: str | Path, max_humans: int | None = None,
                command: str | None = None, check_states: int = 0, dynamic_batch: bool = False) -> ExportReport:
    """Writes ``policy`` as one ONNX file at ``out`` (atomically: a failed export leaves no file).

    ``max_humans``: the most humans one decision takes (default: the slots of the env it was trained in);
    ``command``: how the export was made, stored in the metadata beside the checkpoint's own training
    command; ``dynamic_batch``: the file takes any number of worlds at once (else one); ``check_states``:
    before the file is put in place, ONNX Runtime runs it on that many states
    met by the policy in its test worlds and must pick the policy's action on each, up to ties in float
    rounding (:class:`Agreement`, in the report). ExportError naming the part that cannot be exported,
    or the states where the file acts otherwise.
    """
    check_max_humans(max_humans)
    module, env = decision_module(policy)
    if max_humans is None:  # the slots of the worlds it was trained in
        max_humans = int(env.reset().get(("humans", "state")).shape[1])
    inputs = example_inputs(env, max_humans, batch=2 if dynamic_batch else 1)
    batch = torch.export.Dim("batch", min=1, max=1 << 20)
    program = _trace(module, inputs, ({0: batch},) * len(inputs) if dynamic_batch else None, policy)
    model = program.model_proto
    consumed = {name for node in model.graph.node if node.op_type != "Shape" for name in node.input}  # values
    metadata = {**export_metadata(policy, env, max_humans, command), "batch": None if dynamic_batch else 1,
                "reads": [name for name in INPUTS if name in consumed]}  # the inputs the graph uses

    def write(tmp: str) -> None:
        import onnx

        entry = model.metadata_props.add()
        entry.key, entry.value = METADATA_KEY, json.dumps(metadata, sort_keys=True)
        onnx.save_model(model, tmp)
        if check_states > 0:
            observations, scores = record_states(policy, check_states)
            report.agreement = agreement(onnx_session(tmp), observations, scores, max_humans)
            if report.agreement.different:
                raise ExportError(f"the exported decision differs from the policy's: {report.agreement.line()}; "
                                  f"nothing written")

    report = ExportReport(Path(out), 0, metadata)
    atomic_write(str(out), write)
    report.bytes = Path(out).stat().st_size
    return report


def _trace(module: DecisionModule, inputs: tuple[torch.Tensor, ...], dynamic: tuple, policy: TrainedPolicy):
    """torch.onnx's program of ``module`` (dynamo exporter), its chatter kept off the terminal;
    ExportError naming the model and the first line of what failed."""
    try:
        import onnxscript  # noqa: F401  (the exporter's backend: a clear line if it is missing)
    except ImportError as err:
        raise ExportError(f"export needs onnx and onnxscript: pip install -e '.[deploy]' ({err})") from None
    chatter = io.StringIO()
    loggers = [logging.getLogger(name) for name in ("torch.onnx", "torch.export", "torch._export", "onnxscript")]
    levels = [logger.level for logger in loggers]
    try:
        for logger in loggers:
            logger.setLevel(logging.ERROR)
        with torch.no_grad(), warnings.catch_warnings(), redirect_stdout(chatter), redirect_stderr(chatter):
            warnings.simplefilter("ignore")
            return torch.onnx.export(module, inputs, input_names=list(INPUTS), output_names=list(OUTPUTS),
                                     dynamic_shapes=dynamic, dynamo=True, optimize=True, verbose=False)
    except Exception as err:  # torch.export's and onnxscript's own types
        raise ExportError(f"model {policy.model.get('name')!r} of {str(policy.checkpoint)!r}: its decision could "
                          f"not be traced to ONNX ({export_failure(err)})") from None
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def export_failure(err: BaseException) -> str:
    """The line of an exporter's report that names what failed (an operator with no ONNX form, a shape
    that had to be constant), rather than its first line, which is boilerplate."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    for line in lines:
        for marker in ("No ONNX function found for", "Constraints violated", "data-dependent", "Unsupported"):
            if marker in line:
                return line[line.index(marker):][:200]
    return first_line(err, 200)


def export_metadata(policy: TrainedPolicy, env: CrowdNavEnv, max_humans: int, command: str | None) -> dict[str, Any]:
    """What the file says about itself: the inputs' shapes past the batch (N = ``max_humans``), the action
    table and step, where it came from (the checkpoint, its sha256 and training command) and how it was made."""
    cfg = env.cfg
    history = int(cfg.history)
    shapes = {"robot/state": [ROBOT.width], "humans/state": [max_humans, HUMAN.width],
              "humans/history": [max_humans, history, HUMAN.width], "humans/mask": [max_humans],
              "humans/static": [max_humans], "step_count": [1]}
    dtypes = {"humans/mask": "bool", "humans/static": "bool", "step_count": "int64"}
    ckpt = Path(policy.checkpoint)
    training_command = ckpt.parent / "command.txt"
    return {
        "format": FORMAT,
        "inputs": [{"name": name, "shape": shapes[name], "dtype": dtypes.get(name, "float32")} for name in INPUTS],
        "outputs": list(OUTPUTS),
        "max_humans": max_humans,
        "history": history,
        "model": policy.model.get("name"),
        "kinematics": cfg.robot.kinematics,
        "actions": [[float(v) for v in row] for row in env.actions.tolist()],
        "time_step": float(cfg.time_step),
        "v_pref": float(cfg.robot.v_pref),
        "robot_radius": float(cfg.robot.radius),
        "max_steps": int(cfg.max_steps),
        "gamma": float(policy.planner.gamma),
        "planner": policy.planner.planner,
        "checkpoint": str(ckpt),
        "checkpoint_sha256": hashlib.sha256(ckpt.read_bytes()).hexdigest(),
        "trained_by": training_command.read_text().strip() if training_command.is_file() else None,
        "exported_by": command,
        "astg_rl": __version__,
        "torch": torch.__version__,
        "python": platform.python_version(),
    }


# ---------------------------------------------------------------------- the export acts as its policy
@dataclass
class Agreement:
    """How an exported file's choices compare with its policy's on ``states`` recorded states: ``same``
    picked the same action; ``ties`` picked another whose policy score equals the best to float rounding
    (|Δ| ≤ ``tolerance``·max(1, |best|)); ``different`` the rest; ``worst`` the largest difference between
    the file's score of its choice and the policy's best score."""

    states: int
    same: int
    ties: int
    different: int
    worst: float
    tolerance: float

    def line(self) -> str:
        return (f"the same action as the policy on {self.same} of {self.states} states, a tie in float rounding on "
                f"{self.ties}, another action on {self.different} (scores within {self.worst:.2g})")


def record_states(policy: TrainedPolicy, states: int, batch: int = 100,
                  env_overrides: dict[str, Any] | None = None) -> tuple[TensorDict, torch.Tensor]:
    """``states`` observations [S] met by the policy acting on its env's test worlds (``batch`` worlds at a
    time, episode after episode, as the suite runs them; ``env_overrides`` such as ``{"n_dynamic": 20}``),
    and the policy's scores of every action in each [S, A]."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from astg_rl.envs.crowd_nav import make_env_config

    cfg = make_env_config(policy.env, **env_overrides) if env_overrides else policy.env
    env = CrowdNavEnv(cfg, batch_size=[batch], phase="test")
    actor = policy.actor(env, query_env=False)
    kept, scores, found = [], [], 0
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset()
        while found < states:
            td = actor(td)
            kept.append(td.select(*OBSERVATION_KEYS).clone())
            scores.append(td.get(SCORES).clone())
            found += batch
            _, td = env.step_and_maybe_reset(td)
    return torch.cat(kept)[:states], torch.cat(scores)[:states]


def agreement(session, observations: TensorDict, scores: torch.Tensor, max_humans: int | None = None,
              tolerance: float = 1e-5, batch: int = 256) -> Agreement:
    """Compares an exported file's ONNX Runtime ``session`` with the policy's ``scores`` [S, A] on
    ``observations`` [S] (their humans padded to the file's ``max_humans`` slots, masked)."""
    picked, values = [], []
    fixed = session.get_inputs()[0].shape[0]
    batch = fixed if isinstance(fixed, int) else batch  # a file for one world takes one at a time
    arrays = {name: observations.get(input_key(name)) for name in INPUTS}
    if max_humans is not None:
        arrays = {name: pad_humans(value, name, max_humans) for name, value in arrays.items()}
    arrays = {name: value.contiguous().numpy() for name, value in arrays.items()}  # sliced as views below
    for start in range(0, observations.shape[0], batch):
        value, index = session.run(["value", "index"], {name: v[start:start + batch] for name, v in arrays.items()})
        picked.append(torch.as_tensor(index))
        values.append(torch.as_tensor(value))
    index, value = torch.cat(picked).long(), torch.cat(values)
    best = scores.max(dim=-1)
    gap = (best.values - scores.gather(-1, index[:, None]).squeeze(-1)).abs()
    same = index == best.indices
    tie = ~same & (gap <= tolerance * best.values.abs().clamp(min=1.0))
    return Agreement(states=int(index.numel()), same=int(same.sum()), ties=int(tie.sum()),
                     different=int((~same & ~tie).sum()), worst=float((value - best.values).abs().max()),
                     tolerance=tolerance)


def onnx_session(path: str | Path):
    """An ONNX Runtime session of an exported file on one thread (what the deploy runtime opens)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    options.log_severity_level = 3
    return ort.InferenceSession(os.fspath(path), options, providers=["CPUExecutionProvider"])
