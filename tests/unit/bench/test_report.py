"""bench.report: marker replacement, the stamp and the staleness check (no command is run)."""
from __future__ import annotations

import os
import subprocess

import pytest

from bench import report
from bench.report import Block, Stamp

DOC = """# Title

text before
<!-- begin generated: solve -->
old solve output
<!-- end generated: solve -->
between
<!-- begin generated: cases -->
old cases output
<!-- end generated: cases -->
after
"""


def stamp(tree="a" * 40, dirty=False) -> Stamp:
    return Stamp(commit="c" * 40, dirty=dirty, tree=tree, machine="CPU X, 2 cores (2 usable)",
                 load_before="1.00 / 0.50 / 0.25", load_after="2.00 / 1.00 / 0.50", date="2026-12-17 05:00 UTC",
                 wall_s=1.5)


def test_replace_regions_rewrites_only_the_named_region():
    new, done = report.replace_regions(DOC, {"cases": "NEW\n"})
    assert done == ["cases"]
    assert "NEW\n<!-- end generated: cases -->" in new
    assert "old cases output" not in new
    # everything outside the region is byte for byte the same
    before, _, rest = DOC.partition("old cases output\n")
    assert new.startswith(before) and new.endswith(rest)


def test_replace_regions_is_idempotent_and_keeps_markers():
    once, _ = report.replace_regions(DOC, {"solve": "S\n", "cases": "C\n"})
    twice, _ = report.replace_regions(once, {"solve": "S\n", "cases": "C\n"})
    assert once == twice
    assert [r.name for r in report.find_regions(twice)] == ["solve", "cases"]


def test_a_begin_marker_without_its_end_names_file_and_block():
    broken = DOC.replace("<!-- end generated: solve -->\n", "")
    with pytest.raises(ValueError, match=r"docs/x\.md.*begin generated: solve"):
        report.find_regions(broken, "docs/x.md")


def test_render_body_carries_the_command_output_and_a_readable_stamp():
    body = report.render_body(Block("solve", "solve"), "rlv solve", "line 1\nline 2\n", stamp())
    assert "```text\n$ rlv solve\nline 1\nline 2\n```" in body
    assert report.read_stamp(body) == {"commit": "c" * 12, "dirty": False, "tree": "a" * 40}
    visible = body.splitlines()[-1]
    for part in ("commit cccccccccccc (clean)", "CPU X, 2 cores", "1.00 / 0.50 / 0.25 before",
                 "2.00 / 1.00 / 0.50 after", "2026-12-17 05:00 UTC", "1.5 s"):
        assert part in visible
    assert "(dirty)" in report.render_body(Block("solve", "solve"), "rlv solve", "x", stamp(dirty=True))


def test_trailing_blanks_of_padded_columns_are_dropped():
    body = report.render_body(Block("x", "solve"), "rlv x", "a   \nb\t\n\n", stamp())
    assert "$ rlv x\na\nb\n```" in body


def test_an_output_containing_a_fence_gets_a_longer_fence():
    body = report.render_body(Block("x", "solve"), "rlv x", "```\ninner\n```", stamp())
    assert "````text\n$ rlv x\n```\ninner\n```\n````" in body


def test_keep_functions():
    text = "\n".join(f"l{i}" for i in range(10))
    assert report.head(2)(text) == "l0\nl1\n..."
    assert report.head(2, tail=1)(text) == "l0\nl1\n...\nl9"
    assert report.head(20)(text) == text
    bench = "1. latency\nrow\n7. Targets\ntarget row\nwall time"
    assert report.section(r"^\s*\d+\.\s+Targets")(bench) == "7. Targets\ntarget row\nwall time"
    assert report.chain(report.section(r"Targets"), report.head(1))(bench) == "7. Targets\n..."


def test_only_selects_blocks_by_block_or_run_name():
    present = {"cases", "cases-short", "solve"}
    assert report.selected(None, present) == [n for n in report.BLOCKS if n in present]
    assert report.selected(["cases"], present) == ["cases", "cases-short"]       # a run: all its blocks
    assert report.selected(["cases-short"], present) == ["cases-short"]
    with pytest.raises(ValueError, match="nope"):
        report.selected(["nope"], present)


def _git(repo, *args):
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}
    subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True, env=env)


@pytest.fixture
def repo(tmp_path):
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("<!-- begin generated: solve -->\n<!-- end generated: solve -->\n")
    (tmp_path / "docs" / "a.md").write_text("<!-- begin generated: mystery -->\n<!-- end generated: mystery -->\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "commit", "-q", "-m", "init")
    return tmp_path


def test_code_tree_ignores_the_documents_and_follows_the_code(repo):
    s0 = report.code_state(repo)
    assert s0["dirty"] is False and len(s0["tree"]) == 40
    (repo / "README.md").write_text("edited\n")
    (repo / "docs" / "new.md").write_text("new page\n")
    assert report.code_state(repo) == s0                        # documentation edits: same code tree, clean
    (repo / "code.py").write_text("x = 2\n")
    s1 = report.code_state(repo)
    assert s1["tree"] != s0["tree"] and s1["dirty"] is True
    (repo / "code.py").write_text("x = 1\n")
    assert report.code_state(repo) == s0
    (repo / "new_module.py").write_text("y = 1\n")               # an untracked file is part of the tree
    s2 = report.code_state(repo)
    assert s2["tree"] not in (s0["tree"], s1["tree"]) and s2["dirty"] is True
    (repo / "new_module.py").unlink()
    (repo / "docs" / "grid.toml").write_text("[g]\n")           # a non-page file in docs/ (a shown input) too
    assert report.code_state(repo)["tree"] != s0["tree"]


def test_check_tells_fresh_from_stale_and_unknown(repo):
    state = report.code_state(repo)
    body = report.render_body(Block("solve", "solve"), "rlv solve", "out", stamp(tree=state["tree"]))
    text, _ = report.replace_regions((repo / "README.md").read_text(), {"solve": body})
    (repo / "README.md").write_text(text)
    rep = report.check(repo)
    assert rep["fresh"] == ["README.md:solve"] and rep["stale"] == []
    assert rep["unknown"] == ["docs/a.md:mystery"]
    assert "cases" in rep["missing"]
    assert rep["readme_bytes"] == (repo / "README.md").stat().st_size
    (repo / "code.py").write_text("x = 3\n")
    rep = report.check(repo)
    assert rep["fresh"] == [] and rep["stale"][0].startswith("README.md:solve")


def test_generate_writes_successful_runs_and_keeps_failed_blocks(repo, monkeypatch):
    (repo / "docs" / "b.md").write_text("<!-- begin generated: cases -->\nkept\n<!-- end generated: cases -->\n")

    def fake_execute(run, state, repo_, echo):
        if run.name == "cases":
            raise RuntimeError("rlv cases: exit code 1")
        return f"output of {run.name}\n", stamp(tree=state["tree"])

    monkeypatch.setattr(report, "execute", fake_execute)
    rep = report.generate(None, repo, echo=lambda *_: None)
    assert rep["written"] == {"README.md": ["solve"]}
    assert set(rep["failed"]) == {"cases"}
    assert "$ rlv solve\noutput of solve" in (repo / "README.md").read_text()
    assert "kept" in (repo / "docs" / "b.md").read_text()
    assert report.check(repo)["fresh"] == ["README.md:solve"]
