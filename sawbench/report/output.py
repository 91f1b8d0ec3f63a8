"""The report's output folder: built aside, swapped in whole, never over a user's files.

A report is written into a staging sibling of ``--out`` and moved into place only when it
is complete, so an interrupted report (Ctrl-C, a full disk, an error) leaves the previous
report as it was and nothing half-written. The figure cache of the previous report is
copied into the staging folder first, so unchanged figures are still not redrawn.

``--out`` may be a new folder, an empty one, or a folder holding a report: its files are
listed in ``.sawbench-report``, and a folder holding anything else (a user's notes, another
tool's output) is refused, listing what is in the way.
"""
from __future__ import annotations

import shutil
from pathlib import Path

from ..errors import ValidationError
from ..outputs import staging_folder, swap_into_place

#: The list of the files a report wrote, kept in its folder.
MANIFEST = ".sawbench-report"
#: What a report writes (a folder made before the manifest existed is recognised by these).
_REPORT_PARTS = ("report.html", "summary.json", "tables", "figures")


def _written(folder: Path) -> set[str]:
    manifest = folder / MANIFEST
    if manifest.is_file():
        return set(manifest.read_text(encoding="utf-8").split()) | {MANIFEST}
    return {p.relative_to(folder).as_posix() for part in _REPORT_PARTS for p in
            ([folder / part] if (folder / part).is_file() else (folder / part).rglob("*"))
            if p.is_file()}


def check_report_folder(out: Path) -> None:
    """Refuse ``out`` when it holds anything a report did not write (listing it)."""
    if not out.exists():
        return
    if not out.is_dir():
        raise ValidationError(f"{out}: exists and is not a folder; give a folder for the report")
    own = _written(out)
    foreign = sorted(p.relative_to(out).as_posix() for p in out.rglob("*")
                     if p.is_file() and p.relative_to(out).as_posix() not in own)
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise ValidationError(f"{out}: holds files a report did not write ({shown}); sawbench replaces only "
                              "its own report there. Choose a new or empty folder for --out")


def begin(out: Path) -> Path:
    """Check ``out`` and make the staging folder to build the report in (with the old figure cache)."""
    check_report_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = staging_folder(out)
    old_figures = out / "figures"
    if old_figures.is_dir():
        shutil.copytree(old_figures, stage / "figures")  # copies, never links: the old report stays intact
    return stage


def finish(stage: Path, out: Path) -> None:
    """Write the manifest and move the complete report from ``stage`` to ``out``."""
    files = sorted(p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_file())
    (stage / MANIFEST).write_text("\n".join(files) + "\n", encoding="utf-8")
    swap_into_place(stage, out)


def abandon(stage: Path) -> None:
    """Remove an unfinished staging folder."""
    shutil.rmtree(stage, ignore_errors=True)
