"""No module of the package is over 400 lines: a module that long holds several jobs.

The modules listed in :data:`OVER_LIMIT` were already longer when the limit came in and
are still to be split; the list must name exactly the modules still over the limit, so a
module split below it leaves the list and no other module joins it.
"""
from __future__ import annotations

from pathlib import Path

import sawbench

ROOT = Path(sawbench.__file__).parent
MAX_LINES = 400
#: Modules (relative to the package) over the limit when it came in, still to be split.
OVER_LIMIT: set[str] = set()


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def _sizes() -> dict[str, int]:
    return {p.relative_to(ROOT).as_posix(): _lines(p) for p in sorted(ROOT.rglob("*.py"))}


def test_line_count_is_the_editor_line_count(tmp_path):
    # the count the limit is about: a file of 3 lines with a final newline has 3, without one too
    (tmp_path / "a.py").write_text("a = 1\nb = 2\nc = 3\n")
    (tmp_path / "b.py").write_text("a = 1\nb = 2\nc = 3")
    assert _lines(tmp_path / "a.py") == _lines(tmp_path / "b.py") == 3


def test_the_walk_sees_every_subpackage():
    sizes = _sizes()
    assert "sim/runner.py" in sizes and "cli/main.py" in sizes and "store/core.py" in sizes
    assert len(sizes) > 100


def test_no_module_is_over_the_limit():
    too_long = {name: n for name, n in _sizes().items() if n > MAX_LINES and name not in OVER_LIMIT}
    assert not too_long, f"modules over {MAX_LINES} lines (split them by job): {too_long}"


def test_the_older_long_modules_leave_the_list_once_split():
    sizes = _sizes()
    done = sorted(name for name in OVER_LIMIT if sizes.get(name, 0) <= MAX_LINES)
    assert not done, f"now at most {MAX_LINES} lines (or gone): remove from OVER_LIMIT: {done}"
