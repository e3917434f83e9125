#!/usr/bin/env bash
# Commits the compact state of the run folders under OUT_DIR (default checkpoints/paper), so a run that
# outlives this machine continues on a fresh clone (rerun launch/paper.sh there). One state commit per
# checkout: this checkout's earlier state commit is replaced (amended at HEAD, or dropped from the
# history above the checkout's first commit and made again on top), so each binary lands once per
# session. Only small files go in: config.yaml, command.txt, provenance.log, last.pt, best.pt, log.csv,
# summary.json, train.out of each folder (a file of 5 MB or more is refused, and so is a replay buffer).
# Between two state commits the committed files are marked skip-worktree, so that foreground commits
# (git add -A, git commit -a) never pick up a run's changing last.pt or log.csv.
#   bash launch/commit_state.sh [OUT_DIR]   (DRY_RUN=1 prints what it would commit)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-checkpoints/paper}
[ -d "$out" ] || { echo "OUT_DIR: no folder '$out'"; exit 2; }
subject="state: run folders of $out"
base_file="$(git rev-parse --git-dir)/astg-state-base"  # this checkout's first commit: state commits above it are ours
[ -f "$base_file" ] || git rev-parse HEAD > "$base_file"
base=$(cat "$base_file")

files=()
for dir in "$out"/*/; do
  for name in config.yaml command.txt provenance.log last.pt best.pt log.csv summary.json train.out; do
    f="$dir$name"
    [ -f "$f" ] || continue
    size=$(stat -c %s "$f")
    [ "$size" -lt 5000000 ] || { echo "$f: $size bytes, over the 5 MB limit of a committed file"; exit 1; }
    files+=("$f")
  done
done
[ "${#files[@]}" -gt 0 ] || { echo "nothing to commit under $out"; exit 0; }
progress=()
for dir in "$out"/*/; do
  name=$(basename "$dir")
  episodes=$(awk -F, '$2 == "train/episodes" {e = $3} END {print e + 0}' "$dir/log.csv" 2>/dev/null || echo 0)
  progress+=("$name $episodes")
done
message="$subject"$'\n\n'"RL episodes logged: $(IFS=,; echo "${progress[*]}" | sed 's/,/, /g')"
if [ -n "${DRY_RUN:-}" ]; then printf '%s\n' "${files[@]}"; echo "$message"; exit 0; fi

git diff --cached --quiet || { echo "staged changes: commit them first (the state commit is made on its own)"; exit 1; }
previous=$(git log --format=%H --fixed-strings --grep="$subject" "$base"..HEAD | head -1)
if [ -n "$previous" ] && [ "$previous" != "$(git rev-parse HEAD)" ]; then
  # drop the old state commit without touching the work tree (the runs are writing there): rebuild the
  # commits above it with OUT_DIR as it was before it (those commits do not touch OUT_DIR)
  index=$(mktemp)
  tip=$(git rev-parse "$previous^")
  for commit in $(git rev-list --reverse "$previous"..HEAD); do
    GIT_INDEX_FILE=$index git read-tree "$commit"
    GIT_INDEX_FILE=$index git rm -r -q -f --cached --ignore-unmatch -- "$out" > /dev/null
    if git cat-file -e "$previous^:$out" 2>/dev/null; then
      GIT_INDEX_FILE=$index git read-tree --prefix="$out/" "$previous^:$out"
    fi
    tree=$(GIT_INDEX_FILE=$index git write-tree)
    tip=$(GIT_AUTHOR_NAME="$(git log -1 --format=%an "$commit")" GIT_AUTHOR_EMAIL="$(git log -1 --format=%ae "$commit")" \
          GIT_AUTHOR_DATE="$(git log -1 --format=%aI "$commit")" \
          git commit-tree "$tree" -p "$tip" -m "$(git log -1 --format=%B "$commit")")
  done
  rm -f "$index"
  git update-ref -m "commit_state: drop the previous state commit" HEAD "$tip"
  git reset --quiet  # the index follows HEAD; the work tree is left as it is
  previous=""
fi
tracked=$(git ls-files -- "$out")
[ -z "$tracked" ] || git update-index --no-skip-worktree -- $tracked
git add -f -- "${files[@]}"
if [ -n "$previous" ]; then git commit --quiet --amend -m "$message"; else git commit --quiet -m "$message"; fi
# the runs go on writing these files: git add -A and commit -a leave them to the next state commit
git update-index --skip-worktree -- $(git ls-files -- "$out")
git log -1 --stat --format='%h %s'
