"""Every snippet of the README and docs/ runs as written (issue #20).

* The Python blocks of each page run verbatim, in order, as one script in a fresh process (so what
  one block defines, the next may use), from a scratch folder where ``checkpoints/`` is the shipped one.
* The README's shell commands run verbatim from the same kind of folder, except those that cannot run
  inside a test: the install and the test command themselves (``.ci/run`` runs exactly those; checked
  here), and training commands that take hours (the full protocol, a placeholder folder), whose
  config is composed and checked as ``astg-train`` would before starting.
* The shell commands of docs/ (runs of hours, placeholder folders) are checked, not run: an
  ``astg-train`` line's config composes and validates, an ``astg-eval`` line parses, and every other
  command names a shipped entry point or launch script.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # trains and evaluates for minutes

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "WANDB_MODE": "disabled", "HYDRA_FULL_ERROR": "0", "MPLBACKEND": "Agg"}
PAGES = ["README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.MULTILINE | re.DOTALL)


def blocks(page: str, language: str) -> list[str]:
    return [body for lang, body in FENCE.findall((REPO / page).read_text()) if lang == language]


def scratch(tmp_path: Path) -> Path:
    """A folder to run snippets from: the shipped checkpoints (read-only use) and nothing else."""
    (tmp_path / "checkpoints").symlink_to(REPO / "checkpoints")
    return tmp_path


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p, "python")])
def test_the_python_blocks_of_a_page_run_in_order(page, tmp_path):
    script = "\n\n".join(blocks(page, "python"))
    out = subprocess.run([sys.executable, "-c", script], cwd=scratch(tmp_path), env=ENV, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, f"{page}:\n{out.stderr[-3000:]}"


def readme_commands() -> list[str]:
    """Each command line of the README's bash blocks, without its trailing comment."""
    lines = []
    for body in blocks("README.md", "bash"):
        for line in body.splitlines():
            command = re.split(r"\s+#\s", line, maxsplit=1)[0].strip()
            if command:
                lines.append(command)
    return lines


def check_train_config(overrides: list[str]) -> None:
    """What astg-train checks before it starts: the composed config, typed and range-checked."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from astg_rl.config import CONFIG_DIR
    from astg_rl.learning.config import train_config

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=overrides)
    train_config({**OmegaConf.to_container(cfg, resolve=True), "resume": None})


QUICK_TRAINING = ("experiment=smoke",)  # training commands short enough to run in a test


def test_the_readme_shell_commands_run_as_written(tmp_path):
    commands = readme_commands()
    ci = (REPO / ".ci" / "run").read_text()
    ran, checked = [], []
    for command in commands:
        if command.startswith("bash launch/install.sh"):  # the first command: install, then the main job
            assert "bash launch/install.sh" in ci
            install, main_job = command.split(" && ")
            check_train_config(shlex.split(main_job)[1:])
            checked.append(command)
            continue
        if "-m pytest" in command:  # CI runs the README's test command itself
            assert command in ci.splitlines(), f".ci/run does not run {command!r}"
            checked.append(command)
            continue
        words = shlex.split(command)
        program = Path(words[0]).name
        if program == "astg-train" and not any(w in words for w in QUICK_TRAINING):
            if any("<" in w for w in words):  # a placeholder folder
                checked.append(command)
                continue
            check_train_config(words[1:])
            checked.append(command)
            continue
        assert program in {"astg-train", "astg-eval", "astg-export"}, f"README command {command!r}: not covered by this test"
        exe = Path(sys.executable).parent / program if words[0].startswith(".venv/") else words[0]
        out = subprocess.run([str(exe), *words[1:]], cwd=scratch(tmp_path) if not ran else tmp_path, env=ENV,
                             capture_output=True, text=True, timeout=900)
        assert out.returncode == 0, f"{command}:\n{out.stderr[-3000:]}"
        ran.append(command)
    assert len(ran) >= 4 and len(checked) >= 4, (ran, checked)


def entry_points() -> set[str]:
    """The console commands pyproject.toml declares."""
    import tomllib

    return set(tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"])


ENTRY_POINTS = entry_points()


@pytest.mark.parametrize("page", [p for p in PAGES if p != "README.md" and blocks(p, "bash")])
def test_the_shell_commands_of_a_docs_page_name_real_commands_and_valid_configs(page):
    from astg_rl.cli.eval import build_parser

    for body in blocks(page, "bash"):
        for line in body.splitlines():
            command = re.split(r"\s+#\s", line, maxsplit=1)[0].strip()
            if not command:
                continue
            words = shlex.split(command)
            if words[0] == "bash":
                assert (REPO / words[1]).is_file(), f"{page}: {command!r}: no {words[1]}"
                continue
            if words[:2] == ["git", "clone"]:  # a public reference checkout (the CrowdNav bench's)
                continue
            if "/" in words[0] and not words[0].startswith(".venv/"):  # a script of the repository
                assert os.access(REPO / words[0], os.X_OK), f"{page}: {command!r}: no executable {words[0]}"
                continue
            program = Path(words[0]).name
            assert program in ENTRY_POINTS, f"{page}: {command!r}: not an entry point of this package"
            if program == "astg-eval":
                build_parser().parse_args(words[1:])  # exits (fails the test) on an unknown flag
            elif program in ("astg-export", "astg-ros2"):
                from astg_rl.cli.export import build_parser as export_parser
                from astg_rl.deploy.ros2 import build_parser as ros2_parser

                (export_parser if program == "astg-export" else ros2_parser)().parse_args(words[1:])
            elif program == "astg-train" and not any("<" in w or "..." in w for w in words):
                check_train_config([w for w in words[1:] if w != "-m"])
