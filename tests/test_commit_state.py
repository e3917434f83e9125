"""launch/commit_state.sh: one state commit per checkout, replaced in place, the work tree untouched."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "launch" / "commit_state.sh"
GIT_ENV = {"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@x", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@x", "PATH": "/usr/bin:/bin", "HOME": "/nonexistent"}


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], env=GIT_ENV, capture_output=True, text=True,
                          check=True).stdout.strip()


def commit_state(repo: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(repo / "launch" / "commit_state.sh"), *args], env=GIT_ENV,
                          capture_output=True, text=True, timeout=60)


def landed_repo(tmp_path: Path) -> Path:
    """A repository with this script, checkpoints/paper/ ignored (runs write there), one landed commit."""
    repo = tmp_path / "repo"
    (repo / "launch").mkdir(parents=True)
    shutil.copy(SCRIPT, repo / "launch" / "commit_state.sh")
    (repo / ".gitignore").write_text("checkpoints/paper/\n")
    git(repo, "init", "-q")
    git(repo, "add", ".")
    git(repo, "commit", "-qm", "landed")
    return repo


def test_the_state_commit_is_replaced_not_stacked_and_the_work_tree_is_left_alone(tmp_path):
    repo = tmp_path / "repo"
    (repo / "launch").mkdir(parents=True)
    shutil.copy(SCRIPT, repo / "launch" / "commit_state.sh")
    (repo / "code.py").write_text("x = 1\n")
    (repo / ".gitignore").write_text("checkpoints/paper/\n")  # as in the repository: runs write there
    git(repo, "init", "-q")
    git(repo, "add", ".")
    git(repo, "commit", "-qm", "landed")
    run = repo / "checkpoints" / "paper" / "astg-s0"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text("seed: 0\n")
    (run / "last.pt").write_bytes(b"state 1")
    (run / "log.csv").write_text("step,key,value,wall_s\n10,train/episodes,10,1.0\n")
    (run / "buffer.pt").write_bytes(b"never committed")
    first = commit_state(repo)
    assert first.returncode == 0, first.stderr + first.stdout

    (repo / "code.py").write_text("x = 2\n")  # foreground work lands between two state commits
    git(repo, "commit", "-qam", "code change")
    (run / "last.pt").write_bytes(b"state 2")
    with open(run / "log.csv", "a") as log:  # a run appending to its log while the commit is replaced
        log.write("15,train/episodes,15,1.5\n")
        log.flush()
        inode = (run / "log.csv").stat().st_ino
        second = commit_state(repo)
        log.write("20,train/episodes,20,2.0\n")
    assert second.returncode == 0, second.stderr + second.stdout
    assert (run / "log.csv").stat().st_ino == inode and (run / "log.csv").read_text().endswith("20,2.0\n")

    subjects = git(repo, "log", "--format=%s").splitlines()
    assert subjects == ["state: run folders of checkpoints/paper", "code change", "landed"]
    assert git(repo, "show", "HEAD:checkpoints/paper/astg-s0/last.pt") == "state 2"
    assert git(repo, "show", "HEAD~1:code.py") == "x = 2"
    assert git(repo, "ls-tree", "-r", "--name-only", "HEAD~1") == ".gitignore\ncode.py\nlaunch/commit_state.sh"
    assert "buffer.pt" not in git(repo, "ls-tree", "-r", "--name-only", "HEAD")
    assert "RL episodes logged: astg-s0 15" in git(repo, "log", "-1", "--format=%b")
    # what the run writes after the commit stays out of foreground commits until the next state commit
    assert git(repo, "status", "--porcelain", "--untracked-files=no") == ""
    git(repo, "add", "-A")
    assert git(repo, "diff", "--cached", "--name-only") == ""

    (run / "last.pt").write_bytes(b"state 3")  # the state commit is HEAD: amended
    assert commit_state(repo).returncode == 0
    assert git(repo, "log", "--format=%s").splitlines() == subjects
    assert git(repo, "show", "HEAD:checkpoints/paper/astg-s0/last.pt") == "state 3"

    (run / "last.pt").write_bytes(b"x" * 5_000_000)
    big = commit_state(repo)
    assert big.returncode == 1 and "over the 5 MB limit" in big.stdout
    assert git(repo, "show", "HEAD:checkpoints/paper/astg-s0/last.pt") == "state 3"


def test_only_its_own_state_commit_is_replaced_and_deletions_spaces_and_fresh_clones_are_handled(tmp_path):
    """Review findings: a commit quoting the subject is not a state commit; a file the run deleted
    leaves the commit; folder names may hold spaces; nothing new is exit 0; a fresh clone's committed
    run files are kept out of foreground commits once --mark has run."""
    repo = landed_repo(tmp_path)
    run = repo / "checkpoints" / "paper" / "astg s0"
    run.mkdir(parents=True)
    (run / "last.pt").write_bytes(b"state 1")
    (run / "log.csv").write_text("step,key,value,wall_s\n")
    assert commit_state(repo).returncode == 0
    (repo / "notes.txt").write_text("x")
    git(repo, "add", "notes.txt")
    git(repo, "commit", "-qm", "why 'state: run folders of checkpoints/paper' is amended")
    (run / "last.pt").unlink()  # the run finished: its state goes
    (run / "summary.json").write_text("{}")
    second = commit_state(repo)
    assert second.returncode == 0, second.stdout + second.stderr
    assert git(repo, "log", "--format=%s").splitlines() == [
        "state: run folders of checkpoints/paper", "why 'state: run folders of checkpoints/paper' is amended", "landed"]
    assert git(repo, "ls-tree", "-r", "--name-only", "HEAD", "checkpoints").splitlines() == [
        "checkpoints/paper/astg s0/log.csv", "checkpoints/paper/astg s0/summary.json"]
    again = commit_state(repo)
    assert again.returncode == 0 and "nothing new" in again.stdout

    clone = tmp_path / "clone"  # the next session: its clone does not carry the skip-worktree marks
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], env=GIT_ENV, check=True)
    shutil.copy(SCRIPT, clone / "launch" / "commit_state.sh")
    (clone / "checkpoints" / "paper" / "astg s0" / "log.csv").write_text("step,key,value,wall_s\n1,a,1,1\n")
    assert commit_state(clone, "--mark").returncode == 0
    git(clone, "add", "-A")
    assert git(clone, "diff", "--cached", "--name-only") == ""


def test_a_checkout_that_outlives_its_session_never_rewrites_the_landed_state_commit(tmp_path):
    """The next session may find the same checkout (and its base file): paper.sh's --mark starts a new
    stretch, so its first state commit stacks on the previous session's, which keeps its sha."""
    repo = landed_repo(tmp_path)
    run = repo / "checkpoints" / "paper" / "sarl-s0"
    run.mkdir(parents=True)
    (run / "last.pt").write_bytes(b"session 1")
    assert commit_state(repo).returncode == 0
    (repo / "code.py").write_text("x = 1\n")
    git(repo, "add", "code.py")
    git(repo, "commit", "-qm", "last code of session 1")
    landed = git(repo, "rev-parse", "HEAD")

    assert commit_state(repo, "--mark").returncode == 0  # session 2 starts on the same checkout
    (run / "last.pt").write_bytes(b"session 2")
    second = commit_state(repo)
    assert second.returncode == 0, second.stdout + second.stderr
    assert git(repo, "rev-parse", "HEAD~1") == landed
    assert git(repo, "log", "--format=%s").splitlines() == [
        "state: run folders of checkpoints/paper", "last code of session 1",
        "state: run folders of checkpoints/paper", "landed"]
    assert git(repo, "show", "HEAD~2:checkpoints/paper/sarl-s0/last.pt") == "session 1"
    assert git(repo, "show", "HEAD:checkpoints/paper/sarl-s0/last.pt") == "session 2"


def test_a_checkout_made_from_the_landed_history_never_rewrites_its_state_commit(tmp_path):
    """A fresh checkout of what landed may still hold the previous session's base file (it names a
    commit below that session's state commit): the commit the checkout was cloned from counts as
    landed, so the new session's state commit stacks and every landed sha stays."""
    repo = landed_repo(tmp_path)
    run = repo / "checkpoints" / "paper" / "astg-s0"
    run.mkdir(parents=True)
    (run / "last.pt").write_bytes(b"session 1")
    assert commit_state(repo).returncode == 0
    landed = git(repo, "rev-parse", "HEAD")

    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], env=GIT_ENV, check=True)
    shutil.copy(repo / ".git" / "astg-state-base", clone / ".git" / "astg-state-base")  # the stale base
    git(clone, "remote", "remove", "origin")  # nothing but the reflog says where the checkout came from
    (clone / "checkpoints" / "paper" / "astg-s0").mkdir(parents=True, exist_ok=True)
    (clone / "checkpoints" / "paper" / "astg-s0" / "last.pt").write_bytes(b"session 2")
    second = commit_state(clone)
    assert second.returncode == 0, second.stdout + second.stderr
    assert git(clone, "rev-parse", "HEAD~1") == landed
    assert git(clone, "show", "HEAD~1:checkpoints/paper/astg-s0/last.pt") == "session 1"
    assert git(clone, "show", "HEAD:checkpoints/paper/astg-s0/last.pt") == "session 2"


def test_a_run_started_on_a_rebuilt_commit_names_the_rebuilt_commit(tmp_path):
    """Dropping the old state commit gives the code commits above it new hashes: a run that started
    (or resumed) on one of them must still name a commit of the history that gets pushed, and the one
    that holds its code. Other commits in its provenance.log are left alone."""
    repo = landed_repo(tmp_path)
    landed = git(repo, "rev-parse", "HEAD")
    first = repo / "checkpoints" / "paper" / "astg-s0"
    first.mkdir(parents=True)
    (first / "last.pt").write_bytes(b"state 1")
    (first / "provenance.log").write_text(f"2026-01-01T00:00:00Z start episode=0 commit={landed} load=1/2\n")
    assert commit_state(repo).returncode == 0
    state = git(repo, "rev-parse", "HEAD")  # a run resumed on a fresh clone at the state commit
    with open(first / "provenance.log", "a") as log:
        log.write(f"2026-01-01T00:30:00Z resume episode=5 commit={state} src=abc load=1/2\n")
    (repo / "code.py").write_text("x = 1\n")
    git(repo, "add", "code.py")
    git(repo, "commit", "-qm", "code a second run starts on")
    code = git(repo, "rev-parse", "HEAD")
    second = repo / "checkpoints" / "paper" / "sarl-s0"
    second.mkdir()
    (second / "provenance.log").write_text(f"2026-01-01T01:00:00Z start episode=0 commit={code}+dirty src=abc load=1/2\n")
    with open(first / "provenance.log", "a") as log:
        log.write(f"2026-01-01T02:00:00Z resume episode=10 commit={code} src=abc load=1/2\n")

    result = commit_state(repo)
    assert result.returncode == 0, result.stdout + result.stderr
    rebuilt = git(repo, "rev-parse", "HEAD~1")
    assert rebuilt != code and git(repo, "log", "-1", "--format=%s", rebuilt) == "code a second run starts on"
    assert git(repo, "show", f"{rebuilt}:code.py") == "x = 1"
    assert (second / "provenance.log").read_text() == (
        f"2026-01-01T01:00:00Z start episode=0 commit={rebuilt}+dirty src=abc load=1/2\n")
    assert (first / "provenance.log").read_text().splitlines() == [
        f"2026-01-01T00:00:00Z start episode=0 commit={landed} load=1/2",  # below the rebuild: kept
        f"2026-01-01T00:30:00Z resume episode=5 commit={landed} src=abc load=1/2",  # the dropped state commit's code
        f"2026-01-01T02:00:00Z resume episode=10 commit={rebuilt} src=abc load=1/2"]
    state = git(repo, "rev-parse", "HEAD")  # the state commit is HEAD now: amended, not dropped
    with open(second / "provenance.log", "a") as log:
        log.write(f"2026-01-01T03:00:00Z resume episode=20 commit={state} src=abc load=1/2\n")
    assert commit_state(repo).returncode == 0
    assert git(repo, "rev-parse", "HEAD") != state and git(repo, "rev-parse", "HEAD~1") == rebuilt
    assert (second / "provenance.log").read_text().splitlines()[-1] == (
        f"2026-01-01T03:00:00Z resume episode=20 commit={rebuilt} src=abc load=1/2")
    assert git(repo, "show", "HEAD:checkpoints/paper/sarl-s0/provenance.log") == (
        (second / "provenance.log").read_text().strip())  # the state commit holds the mended logs
    assert sorted(p.name for p in second.iterdir()) == ["provenance.log"]  # no temporary file left


def test_a_run_of_another_folders_state_commit_names_the_rebuilt_commit_too(tmp_path):
    """Two run folders, two state commits (checkpoints/real, then checkpoints/dense above it): replacing
    real's drops it and rebuilds the code commit a dense run started on and dense's state commit. The
    dense run's provenance.log, in the work tree and in the rebuilt dense state commit, names the rebuilt
    code commit (the CI of session 23 found a dense log naming a commit real's replacement had renamed)."""
    repo = landed_repo(tmp_path)
    (repo / ".gitignore").write_text("checkpoints/real/\ncheckpoints/dense/\n")
    git(repo, "commit", "-qam", "two run folders")
    real = repo / "checkpoints" / "real" / "astg-loo-eth-s0"
    real.mkdir(parents=True)
    (real / "last.pt").write_bytes(b"real 1")
    assert commit_state(repo, "checkpoints/real").returncode == 0
    (repo / "code.py").write_text("x = 1\n")
    git(repo, "add", "code.py")
    git(repo, "commit", "-qm", "code the dense run starts on")
    code = git(repo, "rev-parse", "HEAD")
    dense = repo / "checkpoints" / "dense" / "astg-s0"
    dense.mkdir(parents=True)
    start = f"2026-01-01T00:00:00Z start episode=0 commit={code} src=abc load=1/2\n"
    (dense / "provenance.log").write_text(start)
    (dense / "last.pt").write_bytes(b"dense 1")
    assert commit_state(repo, "checkpoints/dense").returncode == 0
    (real / "last.pt").write_bytes(b"real 2")
    later = repo / "checkpoints" / "dense" / "sarl-s0"  # a job started since: in no state commit yet
    later.mkdir()
    (later / "provenance.log").write_text(start)

    result = commit_state(repo, "checkpoints/real")
    assert result.returncode == 0, result.stdout + result.stderr
    assert git(repo, "log", "--format=%s").splitlines() == [
        "state: run folders of checkpoints/real", "state: run folders of checkpoints/dense",
        "code the dense run starts on", "two run folders", "landed"]
    rebuilt = git(repo, "rev-parse", "HEAD~2")
    assert rebuilt != code and git(repo, "show", f"{rebuilt}:code.py") == "x = 1"
    mended = start.replace(code, rebuilt)
    assert (dense / "provenance.log").read_text() == mended
    assert (later / "provenance.log").read_text() == mended
    assert git(repo, "show", "HEAD~1:checkpoints/dense/astg-s0/provenance.log") + "\n" == mended
    assert git(repo, "show", "HEAD~1:checkpoints/dense/astg-s0/last.pt") == "dense 1"  # the rest as it was
    assert git(repo, "show", "HEAD:checkpoints/real/astg-loo-eth-s0/last.pt") == "real 2"
    assert git(repo, "status", "--porcelain") == ""  # the work tree matches its state commits


def test_every_commit_a_shipped_run_names_is_in_the_history():
    """provenance.log's commit= of every shipped run folder (finished or in flight) names a commit of
    this checkout's history, which holds the code the run started or resumed on (a replaced state commit,
    or a code commit its rebuild renamed, would name nothing on a fresh clone)."""
    repo = SCRIPT.parents[1]
    inside = subprocess.run(["git", "-C", str(repo), "rev-parse", "--is-shallow-repository"], capture_output=True,
                            text=True)
    if inside.returncode != 0 or inside.stdout.strip() != "false":
        pytest.skip("not a full git checkout: no history to look the commits up in")
    tracked = subprocess.run(["git", "-C", str(repo), "ls-files", "--", "checkpoints/*provenance.log"],
                             capture_output=True, text=True, check=True).stdout.split()
    logs = sorted(repo / path for path in tracked)  # what ships, not a user's own runs beside it
    assert logs, "no shipped run folder has a provenance.log"
    named = {}
    for log in logs:
        for line in log.read_text().splitlines():
            commit = re.search(r" commit=([0-9a-f]{40})", line)
            assert commit, f"{log}: a line without a commit: {line!r}"
            named.setdefault(commit.group(1), []).append(str(log.relative_to(repo)))
    missing = {commit: logs for commit, logs in named.items()
               if subprocess.run(["git", "-C", str(repo), "merge-base", "--is-ancestor", commit, "HEAD"],
                                 capture_output=True).returncode != 0}
    assert not missing, f"commits that are not in the history: {missing}"
