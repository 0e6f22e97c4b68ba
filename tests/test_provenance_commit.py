"""pglab.provenance.git_commit: a build's own outputs do not mark the code that produced them dirty."""

from __future__ import annotations

import subprocess

from pglab.provenance import git_commit


def _git(root, *args) -> str:
    return subprocess.run(["git", *args], cwd=root, check=True, capture_output=True, text=True).stdout.strip()


def test_changed_outputs_are_clean_and_changed_code_is_dirty(tmp_path, monkeypatch):
    for folder in ("src", "figures", "report", "archive"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "f.txt").write_text("v1")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    sha = _git(tmp_path, "rev-parse", "HEAD")
    monkeypatch.setenv("PGLAB_ROOT", str(tmp_path))
    git_commit.cache_clear()  # cached per process; cleared again at the end, for the tests that follow
    assert git_commit() == sha
    for folder in ("figures", "report", "archive"):
        (tmp_path / folder / "f.txt").write_text("v2")
    git_commit.cache_clear()
    assert git_commit() == sha  # a build rewrote its outputs: still the committed code
    (tmp_path / "src" / "f.txt").write_text("v2")
    git_commit.cache_clear()
    assert git_commit() == f"{sha}-dirty"
    git_commit.cache_clear()
