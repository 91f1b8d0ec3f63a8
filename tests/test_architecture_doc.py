"""docs/architecture.md names real files, and the push trial's path stays short."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"


def _trace_files() -> list[str]:
    text = DOC.read_text(encoding="utf-8")
    table = text[text.index("| step | what happens | file |"):text.index("Twelve files")]
    return [m for row in table.splitlines()[2:] for m in re.findall(r"`(sawbench/[\w/]+\.py)`", row)]


def test_the_traced_files_exist_and_are_at_most_twelve():
    files = _trace_files()
    assert files, "the trace table lost its file column"
    assert len(set(files)) <= 12
    missing = [f for f in files if not (ROOT / f).is_file()]
    assert not missing, missing


def test_every_file_the_doc_names_exists():
    names = set(re.findall(r"`(sawbench/[\w/]+\.py)`", DOC.read_text(encoding="utf-8")))
    names |= {f"sawbench/{m}" for m in re.findall(r"`((?:trials|records|serve|sim|report|campaign)/[\w/]+\.py)`",
                                                    DOC.read_text(encoding="utf-8"))}
    missing = sorted(n for n in names if not (ROOT / n).is_file())
    assert not missing, missing
