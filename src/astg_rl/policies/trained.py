"""One way from a checkpoint to an action: :func:`load_policy` reads and checks a trained run once.

    policy = load_policy("checkpoints/astg-s0")       # a run folder (best.pt, else last.pt) or a .pt file
    actor = policy.actor(env)                         # a LookaheadActor for a CrowdNavEnv
    td = actor(env.reset())                           # td["action"]: the chosen action index [B]

Evaluation and renders (:mod:`astg_rl.eval.suite`, once per checkpoint and worker process) build their
actors from it; the trainer builds its own from the same :class:`~astg_rl.policies.lookahead.PlannerConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import torch

from astg_rl.checkpoint import CheckpointError, load_checkpoint
from astg_rl.config import ConfigError, check_plugins_named
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.io import first_line
from astg_rl.models.factory import make_model, model_config
from astg_rl.policies.lookahead import LookaheadActor, PlannerConfig
from astg_rl.run_files import checkpoint_file  # noqa: F401  (re-exported: its home before run_files)

__all__ = ["TrainedPolicy", "checkpoint_file", "load_policy"]


@dataclass(frozen=True)
class TrainedPolicy:
    """A trained value network and how it acts, checked: ``checkpoint`` the file it came from,
    ``model`` its model section (``name`` and keys), ``env`` the env it was trained in, ``planner``
    how it acts, ``weights`` its state dict, ``config`` the whole resolved run config."""

    checkpoint: Path
    model: Mapping[str, Any]
    env: EnvConfig
    planner: PlannerConfig
    weights: Mapping[str, torch.Tensor]
    config: Mapping[str, Any]

    def value_net(self, env: EnvConfig | None = None, device: str | torch.device = "cpu"):
        """The value network with its weights, in eval mode on ``device``, sized for ``env``'s actions
        (default: the env it was trained in)."""
        env = self.env if env is None else env
        model = make_model(self.model, action_count=env.action_count, kinematics=env.robot.kinematics)
        model.load_state_dict(self.weights)
        return model.to(device).eval()

    def actor(self, env: CrowdNavEnv, device: str | torch.device = "cpu", query_env: bool | None = None,
              **kwargs) -> LookaheadActor:
        """The deterministic-when-evaluated lookahead actor for ``env`` (``query_env`` None: as trained)."""
        return LookaheadActor.for_planner(self.value_net(env.cfg, device), env, self.planner, query_env=query_env,
                                          **kwargs)


def load_policy(path: str | Path) -> TrainedPolicy:
    """The :class:`TrainedPolicy` of a run folder or checkpoint file. What acting needs of its config
    (env, plugins, model, planner) is typed and range-checked, and its weights are loaded into the
    network its config describes, so a bad file fails here in one line (CheckpointError), not in a
    worker. Loaded with ``weights_only``; the plugins its config names must have been imported by the user
    (:func:`astg_rl.config.check_plugins_named`: a checkpoint never makes this program import code)."""
    ckpt = checkpoint_file(path)
    state = load_checkpoint(ckpt)
    if not isinstance(state.get("config"), Mapping) or not isinstance(state.get("model"), Mapping):
        raise CheckpointError(f"checkpoint {str(ckpt)!r}: no 'config' or 'model' entry; not a trained run's checkpoint")
    cfg = state["config"]
    try:  # what acting needs of the config, typed and range-checked
        # first: they may register its reward, scenario, layers, model; the user must have imported them
        check_plugins_named(tuple(cfg.get("plugins") or ()), f"checkpoint {str(ckpt)!r}",
                            "astg-eval --plugins {}, or import them before load_policy")
        env = EnvConfig.from_dict(cfg.get("env"))
        model, alg = cfg.get("model"), cfg.get("algorithm")
        model_config(model)
        if not isinstance(alg, Mapping):
            raise ConfigError("algorithm: missing section")
        planner = PlannerConfig.from_algorithm(alg)
    except ConfigError as err:
        raise CheckpointError(f"checkpoint {str(ckpt)!r}: its config is not valid ({err})") from None
    policy = TrainedPolicy(ckpt, dict(model), env, planner, state["model"], cfg)
    try:  # the weights must fit the network its config describes
        policy.value_net()
    except (RuntimeError, KeyError, TypeError) as err:
        raise CheckpointError(f"checkpoint {str(ckpt)!r}: its weights do not fit its model "
                              f"({first_line(err, 160)})") from None
    return policy
