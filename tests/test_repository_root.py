"""The repository tracks no stray artefacts at its root (a docs example once wrote `filled.csv`
there), and ignores what the documented examples write when they are run from the root."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from paths import REPO

#: What the root of the repository holds.
ROOT_ENTRIES = {".ci", ".gitignore", "README.md", "benchmarks", "docs", "firmware", "protocols", "pyproject.toml",
                "recipes", "reports", "sawbench", "scripts", "tests"}


def _git(*args: str) -> str:
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    return subprocess.run(["git", "-C", str(REPO), *args], check=True, capture_output=True, text=True).stdout


def test_only_the_known_entries_are_tracked_at_the_root():
    tracked = {line.split("/", 1)[0] for line in _git("ls-files").splitlines()}
    assert tracked <= ROOT_ENTRIES, f"stray files at the repository root: {sorted(tracked - ROOT_ENTRIES)}"


@pytest.mark.parametrize("name", ["filled.csv", "small-push.yaml", "topics.yaml", "push.png", "push.mcap",
                                  "sawbench-protocol.schema.json", "out/c/store.sqlite", "demo/report.html"])
def test_what_the_examples_write_is_ignored(name):
    assert _git("check-ignore", "--no-index", name).strip() == name
