"""The README's generated blocks (launch/sync_readme.py): each is the current text of the file it names."""

import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sync = runpy.run_path(str(REPO / "launch" / "sync_readme.py"))


def test_a_block_is_refilled_from_its_file_and_the_rest_is_kept(tmp_path):
    (tmp_path / "t.md").write_text("| a |\n|---|\n| 1 |\n")
    text = "intro\n<!-- from t.md -->\nstale row\n<!-- end -->\noutro\n"
    assert sync["synced"](text, tmp_path) == "intro\n<!-- from t.md -->\n| a |\n|---|\n| 1 |\n<!-- end -->\noutro\n"
    assert sync["synced"]("no blocks\n", tmp_path) == "no blocks\n"
    (tmp_path / "u.md").write_text("no final newline")
    once = sync["synced"]("<!-- from u.md -->\n<!-- end -->\n", tmp_path)
    assert once == "<!-- from u.md -->\nno final newline\n<!-- end -->\n" and sync["synced"](once, tmp_path) == once


def test_a_missing_file_or_an_open_block_is_one_line_and_leaves_the_readme_as_it_was(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("<!-- from results/nothing.md -->\nold\n<!-- end -->\n")
    with pytest.raises(SystemExit, match=r"results/nothing.md \(named at line 1\) does not exist"):
        sync["main"]([str(readme)])
    assert readme.read_text() == "<!-- from results/nothing.md -->\nold\n<!-- end -->\n"
    (tmp_path / "t.md").write_text("x\n")
    with pytest.raises(SystemExit, match="the block from t.md has no '<!-- end -->' line"):
        sync["synced"]("<!-- from t.md -->\nold\n", tmp_path)
    (tmp_path / "m.md").write_text("a\n<!-- end -->\n")  # would grow the block on every sync
    with pytest.raises(SystemExit, match="m.md holds a block marker line itself"):
        sync["synced"]("<!-- from m.md -->\n<!-- end -->\n", tmp_path)


@pytest.mark.parametrize("page,block", [("README.md", "fast/table1.md"), ("docs/results.md", "fast/table2.md"),
                                        ("docs/training.md", "fast/training.md"), ("README.md", "paper/table1.md"),
                                        ("docs/results.md", "paper/table2.md"), ("docs/results.md", "paper/training.md")])
def test_the_pages_show_the_results_as_generated(page, block):
    """Every generated block of README.md, docs/results.md and docs/training.md equals its file under
    results/ (rerun launch/sync_readme.py); the paper-protocol tables (launch/paper_tables.sh) lead."""
    assert page in sync["PAGES"]
    text = (REPO / page).read_text()
    assert f"<!-- from results/{block} -->" in text
    assert sync["synced"](text, REPO) == text


def test_the_readme_is_a_front_door():
    """About 200 lines, and every docs/ page it links to exists."""
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    for target in __import__("re").findall(r"\]\((docs/[^)#]+)\)", text):
        assert (REPO / target).is_file(), target
