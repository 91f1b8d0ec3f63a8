"""The shell commands of the docs run, so the docs stay true.

Convention: a fenced ``sh`` block in ``docs/*.md`` is run by this test when the line right
before its opening fence is the HTML comment ``<!-- sawbench:test -->`` (invisible in the
rendered page)::

    <!-- sawbench:test -->
    ```sh
    sawbench plan protocols/push.yaml --controller a --out out/c
    ```

The marked blocks of one page run in order, as one ``bash -euo pipefail`` script, in a fresh
temporary folder that holds a ``protocols`` link to the repository's ``protocols/``, with the
repository's ``.venv/bin`` first on ``PATH``; any failing command fails the test. Mark only
commands that finish in seconds (planning, validating, recording, status, export, a report of a
small campaign); long simulations and runs that need hardware or third-party models stay unmarked.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from paths import REPO

MARKER = "<!-- sawbench:test -->"
_BLOCK = re.compile(r"^" + re.escape(MARKER) + r"[ \t]*\n```sh[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def marked_blocks(text: str) -> list[str]:
    """The bodies of the ``sh`` blocks of a Markdown text marked with :data:`MARKER`."""
    return _BLOCK.findall(text)


PAGES = {p.name: marked_blocks(p.read_text(encoding="utf-8")) for p in sorted((REPO / "docs").glob("*.md"))}
MARKED = sorted(name for name, blocks in PAGES.items() if blocks)


def _bin_dir() -> Path:
    venv = REPO / ".venv" / "bin"
    return venv if (venv / "sawbench").exists() else Path(sys.executable).parent


def test_marker_finds_only_marked_sh_blocks():
    text = ("```sh\nnot marked\n```\n\n" + MARKER + "\n```sh\necho one\n```\n"
            + MARKER + "\n```python\nprint('not sh')\n```\n" + MARKER + "\n\n```sh\nblank line between\n```\n"
            + MARKER + "\n```sh\necho two\necho three\n```\n")
    assert marked_blocks(text) == ["echo one\n", "echo two\necho three\n"]


def test_the_docs_mark_the_commands_ci_can_run():
    assert {"protocols.md", "records.md"} <= set(MARKED)
    commands = "\n".join(block for blocks in PAGES.values() for block in blocks)
    for command in ("plan", "validate", "record", "status", "export", "report"):
        assert re.search(rf"(^|\n)sawbench {command} ", commands), f"no marked `sawbench {command}` in docs/*.md"


@pytest.mark.parametrize("page", MARKED)
@pytest.mark.slow
def test_marked_commands_run(page, tmp_path):
    (tmp_path / "protocols").symlink_to(REPO / "protocols")
    script = "set -euo pipefail\n" + "\n".join(PAGES[page])
    env = {**os.environ, "PATH": f"{_bin_dir()}{os.pathsep}{os.environ.get('PATH', '')}",
           "COLUMNS": "160", "MPLBACKEND": "Agg"}
    proc = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, (f"a marked command of docs/{page} failed (exit {proc.returncode}):\n"
                                  f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
