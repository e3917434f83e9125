"""What a run folder holds, for everything that writes or reads one (the trainer, astg-eval,
astg-progress, the benchmarks): the file names, the log's schema and key prefixes, which checkpoint
stands for a run, and which validation is the best.

    config.yaml     the resolved config            command.txt     the astg-train command that started it
    provenance.log  one line per start and resume  last.pt         everything a resume needs
    best.pt         the best validated weights     log.csv         rows step,key,value,wall_s
    summary.json    the final summary and test     train.out       a sweep job's own output (astg-train -m)
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

CONFIG, COMMAND, PROVENANCE = "config.yaml", "command.txt", "provenance.log"
LAST, BEST, LOG, SUMMARY = "last.pt", "best.pt", "log.csv", "summary.json"
TRAIN_OUT = "train.out"  # what a sweep job printed (stdout and stderr), appended across resumes
LOCK = ".astg-train.lock"  # flock-ed by the one process that writes the folder
RUN_FILES = (CONFIG, COMMAND, PROVENANCE, LAST, BEST, LOG, SUMMARY)  # any of them: the folder holds a run

LOG_COLUMNS = ("step", "key", "value", "wall_s")  # wall_s: the run's wall time across resumes
VAL_PREFIX = "eval/val_"  # log keys of a validation's metrics (eval/val_success, ...)
TEST_PREFIX = "eval/test_"  # log keys of the final test's metrics


# Keys added after runs, checkpoints and evaluation jobs were written, with the value every one of them
# had before the key existed (today's default): an old config.yaml without one resumes as it was trained
# (learning.config.defaulted_keys), a sweep matches it (learning.run_folder.sweep_job_resume), and an
# evaluation job's key leaves the env ones out at that value (eval.suite.env_key), so stored jobs stay valid.
KEYS_ADDED: dict[str, object] = {
    "env.reward.kind": "crowdnav", "env.reward.progress": 0.0, "env.robot.visible": False,
    "env.human.policy": "orca", "env.placement.square_width": 10.0, "env.human.randomize_attributes": False,
    "env.human.v_pref_range": [0.5, 1.5], "env.human.radius_range": [0.3, 0.5], "env.robot.kinematics": "holonomic",
    "env.robot.rotation_constraint": 1.0471975511965976,
    "algorithm.reward": None, "algorithm.rl_optimizer": "adam", "algorithm.rl_momentum": 0.9,
    "algorithm.min_target_copies": None, "algorithm.sim_experience": 0, "algorithm.keep_demonstrations": False,
    "algorithm.query_env": False, "plugins": [], "collector.ray_address": None, "keep_last": True,
    "env.recording.data": None, "env.recording.seconds_per_frame": 0.04, "env.recording.robot_distance": 8.0,
    "env.recording.path_jitter": 1.0, "env.recording.path_angle": 0.3490658503988659, "env.recording.held_out": None,
    "env.recording.max_people": None, "env.density.dynamic": [5, 20], "env.density.static": [0, 8],
    "algorithm.val_scenarios": [], "algorithm.best_by": "training_world",
}


def is_better(metrics: Mapping[str, float], best: Mapping[str, float] | None) -> bool:
    """Whether a validation beats the best so far (SPEC §2: success first, then the discounted
    return; the first of equals is kept)."""
    return best is None or (metrics["success"], metrics["discounted_return"]) > (best["success"],
                                                                                 best["discounted_return"])


BEST_RULES = ("training_world", "worst_success")  # how validations pick best.pt (algorithm.best_by)


def validation_score(per_world: dict[str, dict[str, float]], rule: str) -> dict[str, float]:
    """What best.pt is chosen by (success, then discounted return): the training world's metrics
    (``training_world``, the SPEC's rule), or (``worst_success``) the lowest success over every validated
    world and the mean discounted return, beside each world's own success (success/<column>)."""
    if rule == "training_world":
        return per_world[""]
    score = {**per_world[""], "success": min(m["success"] for m in per_world.values()),
             "discounted_return": sum(m["discounted_return"] for m in per_world.values()) / len(per_world)}
    score.update({f"success/{label}": m["success"] for label, m in per_world.items() if label})
    return score


def run_checkpoint(run_dir: Path | str) -> Path | None:
    """The checkpoint that stands for a run: its best.pt, else its last.pt, else None."""
    for name in (BEST, LAST):
        if (Path(run_dir) / name).exists():
            return Path(run_dir) / name
    return None


def checkpoint_file(path: str | Path) -> Path:
    """The checkpoint a path names: a run folder's best.pt (else last.pt), or the file itself; ConfigError
    for a folder that holds neither."""
    from astg_rl.config import ConfigError

    p = Path(path)
    if not p.is_dir():
        return p
    ckpt = run_checkpoint(p)
    if ckpt is None:
        raise ConfigError(f"run {str(path)!r}: no {BEST} or {LAST} in it")
    return ckpt
