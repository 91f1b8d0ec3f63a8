"""Where commands may write: never over a campaign's own files, over another file only when asked.

Every command that writes a file the user names (``export --out``, ``schema --out``) checks
it with :func:`check_output` first. ``plan --force`` replaces a planned campaign only when
everything in the folder is what ``plan`` wrote (listed in the folder's manifest), so a
user's own files in it are never deleted.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
import uuid
from pathlib import Path

from .errors import CampaignError, ValidationError

#: The files of a campaign folder that hold its definition and its data.
CAMPAIGN_FILES = ("campaign.yaml", "schedule.csv", "results.csv", "store.sqlite", "store.sqlite-wal",
                  "store.sqlite-shm")
#: The list of the files ``plan`` wrote (with their sha256), kept in the campaign folder.
MANIFEST = ".sawbench-plan"
#: The secrets of ``sawbench serve`` (its access token), kept in the campaign folder.
SERVE_SECRETS = ".sawbench-serve.json"
_HASHED_LINE = re.compile(r"([0-9a-f]{64})  (.+)")


def campaign_of(path: Path) -> Path | None:
    """The campaign folder ``path`` lies in (the nearest folder with a campaign.yaml), if any."""
    for folder in Path(path).resolve().parents:
        if (folder / "campaign.yaml").is_file():
            return folder
    return None


def check_output(path: str | Path, *, overwrite: bool = False, flag: str = "--overwrite") -> Path:
    """Refuse to write ``path`` over a campaign's own file, a folder, or (unless ``overwrite``) a file.

    Raises :class:`ValidationError` naming the file and what to do instead.
    """
    p = Path(path)
    folder = campaign_of(p)
    if folder is not None:
        rel = p.resolve().relative_to(folder)
        if (str(rel) in CAMPAIGN_FILES or rel.parts[0] in ("logs", "sheets") or rel.name in (MANIFEST, SERVE_SECRETS)
                or rel.name.startswith("store.sqlite") or (rel.parts[0] == "traces" and rel.suffix == ".parquet")):
            raise ValidationError(f"{p}: this is the campaign's own {rel.as_posix()} ({folder}); sawbench never "
                                  "writes over it: choose another file")
    if p.is_dir():
        raise ValidationError(f"{p}: is a folder; give a file name")
    if p.exists() and not overwrite:
        raise ValidationError(f"{p}: exists; pass {flag} to replace it")
    return p


def staging_folder(final: Path) -> Path:
    """A new, empty sibling of ``final`` to build it in, then move into place with ``os.replace``.

    ``tempfile.mkdtemp`` makes folders only its owner may read (0700); the folder gets the
    permissions any new folder would get (0777 less the umask), so a campaign planned by
    one member of a lab stays readable by the others, as when made with ``mkdir``.
    """
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)
    return tmp


def swap_into_place(stage: Path, final: Path) -> None:
    """Move the complete folder ``stage`` to ``final``, replacing an old ``final`` whole.

    The old folder is moved aside first and removed last, so at every moment one complete
    folder (the old or the new) is in place under ``final``'s name or beside it.
    """
    if final.exists():
        old = final.with_name(f".{final.name}.replaced-{uuid.uuid4().hex[:8]}")
        os.replace(final, old)
        os.replace(stage, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(stage, final)


def write_manifest(folder: Path, written: list[Path], name: str = MANIFEST, hashes: bool = False,
                   unhashed: tuple[str, ...] = ()) -> None:
    """List the files a command wrote into ``folder`` (paths relative to it), one per line, in
    the manifest ``name`` (``plan``'s by default). With ``hashes`` each line is
    ``<sha256>  <path>`` (as ``sha256sum`` writes and checks them), except for the paths in
    ``unhashed`` (files that change by design, such as the store), listed bare."""
    names = sorted({p.relative_to(folder).as_posix() for p in written})
    lines = [f"{file_sha256(folder / n)}  {n}" if hashes and n not in unhashed else n for n in names]
    (folder / name).write_text("\n".join(lines) + "\n", encoding="utf-8")


def file_sha256(path: Path) -> str:
    """Hex sha256 of a file's bytes (read in chunks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 22), b""):
            h.update(chunk)
    return h.hexdigest()


def manifest_entries(folder: Path, name: str = MANIFEST) -> dict[str, str | None] | None:
    """Path -> sha256 (None where the manifest states none) of the manifest ``name`` in ``folder``,
    or None without one."""
    manifest = folder / name
    if not manifest.is_file():
        return None
    out: dict[str, str | None] = {}
    for line in manifest.read_text(encoding="utf-8").splitlines():
        m = _HASHED_LINE.fullmatch(line)
        if m:
            out[m.group(2)] = m.group(1)
        elif line.strip():
            out[line.strip()] = None
    return out


def read_manifest(folder: Path, name: str = MANIFEST) -> set[str] | None:
    """The files the manifest ``name`` in ``folder`` lists, or None without one."""
    entries = manifest_entries(folder, name)
    return None if entries is None else set(entries)


def changed_files(folder: Path, name: str = MANIFEST) -> list[str]:
    """Files the manifest ``name`` lists with a sha256 whose bytes are no longer those (sorted)."""
    entries = manifest_entries(folder, name) or {}
    return sorted(n for n, digest in entries.items()
                  if digest is not None and (folder / n).is_file() and file_sha256(folder / n) != digest)


def files_not_in(folder: Path, own: set[str]) -> list[str]:
    """Files and folders in ``folder`` that are not in ``own`` (relative paths, sorted; a folder
    holding none of ``own`` is listed once, as ``name/``)."""
    found = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if p.is_dir():
            if not any(o.startswith(rel + "/") for o in own):
                found.append(rel + "/")
        elif rel not in own and not any(rel.startswith(f) for f in found if f.endswith("/")):
            found.append(rel)
    return [f for f in found if not any(f != g and f.startswith(g) for g in found if g.endswith("/"))]


def foreign_files(folder: Path) -> list[str]:
    """Files and folders in a campaign folder that ``plan`` did not write (relative paths, sorted).

    Without a manifest (a campaign planned by an older sawbench) only the files ``plan``
    always writes count as its own.
    """
    own = read_manifest(folder)
    if own is None:
        own = {"campaign.yaml", "schedule.csv", "results.csv", "store.sqlite"}
        own |= {f"sheets/{p.name}" for p in (folder / "sheets").glob("*.html")}
    return files_not_in(folder, own | {MANIFEST, "store.sqlite-wal", "store.sqlite-shm"})


def listing(paths: list[str], most: int = 10) -> str:
    """``paths`` as one line for a message: the first ``most``, then how many more."""
    return ", ".join(paths[:most]) + (f" and {len(paths) - most} more" if len(paths) > most else "")


def refuse_foreign(folder: Path) -> None:
    """``plan --force``: refuse when the folder holds anything ``plan`` did not write, listing it."""
    foreign = foreign_files(folder)
    if foreign:
        raise CampaignError(f"{folder} holds files that `sawbench plan` did not write ({listing(foreign)}); --force only "
                            "replaces a campaign's own files. Move them out, or plan into another folder")
