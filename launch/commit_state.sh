#!/usr/bin/env bash
# Commits the compact state of the run folders under OUT_DIR (default checkpoints/paper), so a run that
# outlives this machine continues on a fresh clone (rerun launch/paper.sh there). One state commit per
# checkout: this checkout's earlier state commit is replaced (amended at HEAD, or dropped from the
# history above the checkout's first commit and made again on top), so each binary lands once per
# session. Replacing it drops a commit and gives the code commits above it new hashes: a run's
# provenance.log that names one of them as the commit it started or resumed on is mended to name the
# commit that now holds the same code (for the old state commit, the commit below it), so every commit
# a run records exists in the history that is pushed: in the work tree and in the rebuilt commits, for the
# runs under OUT_DIR and those of another folder's state commit above it (checkpoints/dense beside
# checkpoints/real). Only small files go in: config.yaml, command.txt,
# provenance.log, last.pt, best.pt, log.csv, summary.json, train.out of each folder (a file of 5 MB or
# more is refused, and so is a replay buffer); a file a run has since deleted (last.pt, once the run has
# finished) leaves the commit too.
# Between two state commits the committed files are marked skip-worktree, so that foreground commits
# (git add -A, git commit -a) never pick up a run's changing last.pt or log.csv; `--mark` sets just
# that (launch/paper.sh does, on a fresh clone, before its runs write). `--mark` also starts a new stretch of
# work: HEAD as it is then counts as landed, and no commit at or below it is ever rewritten (a checkout that
# outlives its session must not replace the previous session's state commit; rerunning paper.sh within a
# session therefore stacks one more state commit rather than amending).
# The commit a checkout was cloned or created from, and any remote-tracking ref, count as landed as well,
# so a checkout handed to the next session with the last session's base file never rewrites what landed.
#   bash launch/commit_state.sh [--mark] [OUT_DIR]   (DRY_RUN=1 prints what it would commit)
set -euo pipefail
cd "$(dirname "$0")/.."
mark_only=""
if [ "${1:-}" = "--mark" ]; then mark_only=1; shift; fi
out=${1:-checkpoints/paper}
out=${out%/}
NAMES=(config.yaml command.txt provenance.log last.pt best.pt log.csv summary.json train.out)

mark() {  # skip-worktree on every tracked file under OUT_DIR (names may hold spaces)
  git ls-files -z -- "$out" | xargs -0 -r git update-index --skip-worktree --
}
if [ -n "$mark_only" ]; then  # nothing to protect outside a git checkout or outside its tree
  git rev-parse --verify -q HEAD > /dev/null 2>&1 || exit 0
  git rev-parse HEAD > "$(git rev-parse --git-dir)/astg-state-base"  # this stretch's first commit
  git ls-files --error-unmatch -- "$out" > /dev/null 2>&1 || exit 0
  mark
  exit 0
fi
[ -d "$out" ] || { echo "OUT_DIR: no folder '$out'"; exit 2; }
subject="state: run folders of $out"
base_file="$(git rev-parse --git-dir)/astg-state-base"  # this stretch's first commit: state commits above it are ours
[ -f "$base_file" ] || git rev-parse HEAD > "$base_file"
landed() {  # every commit known to have landed: the base file's, the commit this checkout was made from
  cat "$base_file"  # (the "clone:" or "branch: Created from" entry of HEAD's or its branch's reflog), the
  local ref  # remote-tracking refs
  for ref in HEAD $(git symbolic-ref -q HEAD); do
    git reflog show --format='%H %gs' "$ref" -- 2>/dev/null | awk '$2 == "clone:" || ($2 == "branch:" && $3 == "Created") {print $1}'
  done
  git for-each-ref --format='%(objectname)' refs/remotes refs/in 2>/dev/null
}
base=""  # the newest of them on HEAD's line: no commit at or below it is ever rewritten (a base file left by
for candidate in $(landed); do  # an earlier session's checkout must not make its landed state commit "ours")
  git merge-base --is-ancestor "$candidate" HEAD 2>/dev/null || continue
  if [ -z "$base" ] || git merge-base --is-ancestor "$base" "$candidate"; then base=$candidate; fi
done
[ -n "$base" ] || base=$(git rev-parse HEAD)

files=()
for dir in "$out"/*/; do
  for name in "${NAMES[@]}"; do
    f="$dir$name"
    [ -f "$f" ] || continue
    size=$(stat -c %s "$f")
    [ "$size" -lt 5000000 ] || { echo "$f: $size bytes, over the 5 MB limit of a committed file"; exit 1; }
    files+=("$f")
  done
done
progress=()
for dir in "$out"/*/; do
  [ -d "$dir" ] || continue
  episodes=$(awk -F, '$2 == "train/episodes" {e = $3} END {print e + 0}' "$dir/log.csv" 2>/dev/null || true)
  progress+=("$(basename "$dir") ${episodes:-0}")
done
message="$subject"$'\n\n'"RL episodes logged: $(IFS=,; echo "${progress[*]:-none}" | sed 's/,/, /g')"
if [ -n "${DRY_RUN:-}" ]; then printf '%s\n' "${files[@]}"; echo "$message"; exit 0; fi

git diff --cached --quiet || { echo "staged changes: commit them first (the state commit is made on its own)"; exit 1; }
only_out() {  # whether a commit touches nothing outside OUT_DIR
  ! git diff-tree --no-commit-id --name-only -r "$1" | grep -qv "^$out/"
}
previous=""
while read -r sha line; do  # this checkout's state commit: that exact subject, touching OUT_DIR only
  if [ "$line" = "$subject" ] && only_out "$sha"; then previous=$sha; break; fi
done < <(git log --format='%H %s' "$base"..HEAD)
# "old new" for each commit this replaces: a run that started or resumed on the old one (provenance.log's
# commit=) is mended to name the new one, whose tree is the same outside OUT_DIR
renamed=()
mend() {  # stdin to stdout: each commit= of a replaced commit names its replacement
  local script=() pair
  for pair in "${renamed[@]}"; do script+=(-e "s/commit=${pair% *}/commit=${pair#* }/"); done
  sed "${script[@]}"
}
mend_committed_logs() {  # in a rebuilt commit's index ($1): the provenance.log of another folder's runs
  local log blob new  # (checkpoints/dense's state commit above checkpoints/real's) may name a commit renamed below it
  [ "${#renamed[@]}" -gt 0 ] || return 0
  while IFS= read -r -d '' log; do
    blob=$(GIT_INDEX_FILE=$1 git rev-parse ":$log")
    new=$(git cat-file blob "$blob" | mend | git hash-object -w --stdin)
    [ "$new" = "$blob" ] || GIT_INDEX_FILE=$1 git update-index --cacheinfo "100644,$new,$log"
  done < <(GIT_INDEX_FILE=$1 git ls-files -z -- '*provenance.log')
}
[ -z "$previous" ] || renamed+=("$previous $(git rev-parse "$previous^")")  # the state commit: the code below it
if [ -n "$previous" ] && [ "$previous" != "$(git rev-parse HEAD)" ]; then
  # drop the old state commit without touching the work tree (the runs are writing there): rebuild the
  # commits above it with OUT_DIR as it was before it (those commits do not touch OUT_DIR)
  index=$(mktemp)
  trap 'rm -f "$index"' EXIT
  tip=$(git rev-parse "$previous^")
  for commit in $(git rev-list --reverse "$previous"..HEAD); do
    GIT_INDEX_FILE=$index git read-tree "$commit"
    GIT_INDEX_FILE=$index git rm -r -q -f --cached --ignore-unmatch -- "$out" > /dev/null
    if git cat-file -e "$previous^:$out" 2>/dev/null; then
      GIT_INDEX_FILE=$index git read-tree --prefix="$out/" "$previous^:$out"
    fi
    mend_committed_logs "$index"
    tree=$(GIT_INDEX_FILE=$index git write-tree)
    tip=$(GIT_AUTHOR_NAME="$(git log -1 --format=%an "$commit")" GIT_AUTHOR_EMAIL="$(git log -1 --format=%ae "$commit")" \
          GIT_AUTHOR_DATE="$(git log -1 --format=%aI "$commit")" \
          git commit-tree "$tree" -p "$tip" -m "$(git log -1 --format=%B "$commit")")
    renamed+=("$commit $tip")
  done
  git update-ref -m "commit_state: drop the previous state commit" HEAD "$tip"
  git reset --quiet  # the index follows HEAD; the work tree is left as it is
  previous=""
fi
if [ "${#renamed[@]}" -gt 0 ]; then
  # written by a run only when it starts or resumes: this folder's runs, those of the other state commits'
  # folders (their rebuilt commits hold the same mended text), and runs no state commit holds yet (a job a
  # sweep just started in another folder), wherever they are in the checkout
  while IFS= read -r -d '' log; do
    [ -f "$log" ] || continue
    mended=$(mktemp "$log.XXXXXX")
    cp -p "$log" "$mended"
    mend < "$log" > "$mended"
    if cmp -s "$log" "$mended"; then rm -f "$mended"; else mv -f "$mended" "$log"; echo "$log: replaced commits renamed"; fi
  done < <({ printf '%s\0' "$out"/*/provenance.log; git ls-files -z -- '*provenance.log'
             find . \( -path ./.git -o -path ./.venv \) -prune -o -name provenance.log -printf '%P\0'; } | sort -zu)
fi
git ls-files -z -- "$out" | xargs -0 -r git update-index --no-skip-worktree --
git ls-files -z -- "$out" | while IFS= read -r -d '' f; do  # a file the run deleted leaves the commit
  [ -e "$f" ] || git rm -q --cached -- "$f"
done
[ "${#files[@]}" -eq 0 ] || git add -f -- "${files[@]}"
if git diff --cached --quiet; then  # the state commit (or none needed) already holds this
  mark
  echo "nothing new under $out to commit"
  exit 0
fi
if [ -n "$previous" ]; then git commit --quiet --amend -m "$message"; else git commit --quiet -m "$message"; fi
mark  # the runs go on writing these files: git add -A and commit -a leave them to the next state commit
git log -1 --stat --format='%h %s'
