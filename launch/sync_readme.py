"""Copies generated tables into the README and docs/results.md (issue #11: every number there comes
from a command).

A block of the README written as

    <!-- from results/fast/table1.md -->
    ...anything...
    <!-- end -->

gets the current text of that file (a path relative to the repository root) between its two marker
lines; the rest of the README is left as it is. The README is rewritten atomically, and not at all
when a named file is missing or a block is not closed (a one-line error names it).

    python launch/sync_readme.py [PAGE ...]   (default README.md docs/results.md docs/training.md)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from astg_rl.io import atomic_write

ROOT = Path(__file__).resolve().parents[1]
BEGIN = re.compile(r"^<!-- from (\S+) -->$")
END = "<!-- end -->"


def synced(text: str, root: Path) -> str:
    """``text`` with each ``<!-- from PATH -->`` … ``<!-- end -->`` block refilled from root/PATH."""
    out: list[str] = []
    lines = text.splitlines(keepends=True)
    i = 0
    while i < len(lines):
        out.append(lines[i])
        begin = BEGIN.match(lines[i].rstrip("\n"))
        i += 1
        if begin is None:
            continue
        source = root / begin.group(1)
        if not source.is_file():
            raise SystemExit(f"sync_readme: {begin.group(1)} (named at line {i}) does not exist")
        while i < len(lines) and lines[i].rstrip("\n") != END:
            i += 1
        if i == len(lines):
            raise SystemExit(f"sync_readme: the block from {begin.group(1)} has no '{END}' line")
        body = source.read_text()
        if any(BEGIN.match(line) or line == END for line in body.splitlines()):
            raise SystemExit(f"sync_readme: {begin.group(1)} holds a block marker line itself")
        out.append(body if body.endswith("\n") or not body else body + "\n")
    return "".join(out)


PAGES = ("README.md", "docs/results.md", "docs/training.md")  # the pages with generated blocks


def main(argv: list[str]) -> int:
    pages = [Path(a) for a in argv] if argv else [ROOT / p for p in PAGES]
    new = {page: synced(page.read_text(), ROOT) for page in pages}  # every page checked before any is written
    for page, text in new.items():
        changed = text != page.read_text()
        if changed:
            atomic_write(str(page), lambda p, text=text: Path(p).write_text(text))
        print(f"{page}: {'updated' if changed else 'unchanged'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
