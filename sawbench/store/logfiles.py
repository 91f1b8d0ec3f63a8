"""Logs kept in a campaign: copied into ``logs/`` under the sha256 of their bytes."""
from __future__ import annotations

import hashlib
import shutil
from pathlib import Path
from typing import Iterable

from ..errors import StoreError


def files_sha256(files: Iterable[Path]) -> str:
    """SHA-256 (hex) of the files' bytes in order; for a single file, the file's own hash."""
    h = hashlib.sha256()
    for f in files:
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 22), b""):
                h.update(chunk)
    return h.hexdigest()


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    return files_sha256([path])


def log_store_path(src: Path, digest: str) -> str:
    """Where a log with this content lives inside a campaign: ``logs/<sha256><suffixes>``."""
    return (Path("logs") / f"{digest}{''.join(src.suffixes[-2:])}").as_posix()


def copy_log(folder: Path, path: str | Path, files: list[Path] | None = None) -> tuple[str, str, bool]:
    """Copy a log into ``folder/logs/`` under its sha256; (sha256, path relative to ``folder``, whether new).

    ``path`` is a file, or a folder whose log is ``files`` (in order; e.g. a roadrunner
    log's ``logdata_part<k>.pkl`` parts): those are copied into ``logs/<sha256>/`` and the
    digest is over their bytes in that order.
    """
    src = Path(path)
    parts = list(files) if files is not None else ([] if src.is_dir() else [src])
    if not parts:
        raise StoreError(f"{src}: a folder log needs the list of its files")
    digest = files_sha256(parts)
    rel = log_store_path(src, digest)
    dest = folder / rel
    if dest.exists():
        return digest, rel, False
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(dest.name + ".part")
    if src.is_dir():
        tmp.mkdir(exist_ok=True)
        for f in parts:
            shutil.copyfile(f, tmp / Path(f).name)
    else:
        shutil.copyfile(src, tmp)
    tmp.replace(dest)
    return digest, rel, True
