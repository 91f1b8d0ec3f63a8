"""What a simulated record says about the model it ran on: the files of an MJCF model and their hash.

A MuJoCo model is rarely one file: the top MJCF may ``<include>`` others (which may
include more), and meshes, heightfields, textures and skins are read from their own
files. :func:`model_files` lists every file MuJoCo reads to compile the model and
:func:`model_sha256` hashes them in a defined order, so changing any of them, not only the
top file, changes the hash stored in each record's ``sim.robot.model_sha256``.

How the list is made:

- **Includes** are found by reading the XML: ``<include file=...>`` and ``<model
  file=...>`` (attached sub-models), recursively. MuJoCo resolves a relative include path
  against the top model's folder or, failing that, the including file's folder; every
  candidate that exists is listed, so the list may hold a file too many but never one too few.
- **Assets** come from MuJoCo's own parse (:class:`mujoco.MjSpec`, includes already
  merged): the ``file`` of every mesh, heightfield, skin and texture, and the six
  ``cubefiles`` of cube textures, looked for as the compiler does: in ``meshdir`` (meshes,
  heightfields, skins) or ``texturedir`` (textures; ``assetdir`` sets both), relative to
  the top model's folder, and in that folder itself. Again every candidate that exists is
  listed (MuJoCo 3-4 name an asset of an included file differently by kind).

The hash (SHA-256, hex) runs over the files sorted by their path relative to the top
model's folder (POSIX separators, ``..`` where a file lies outside it); for each file it
takes the relative path in UTF-8, a zero byte, the file's size as 8 little-endian bytes
and its bytes. Renaming, adding, removing or editing any file changes it; moving the whole
model folder elsewhere does not.
"""
from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..errors import ValidationError

#: How many hex digits of the hash records keep (as the other hashes of the ``sim`` section).
RECORD_DIGITS = 16


@dataclass(frozen=True)
class ModelFile:
    """One file of a model: its absolute path, its path relative to the model folder, and its role."""

    path: Path
    relative: str
    role: str   # "mjcf", "include", "mesh", "hfield", "skin", "texture"


def _relative(path: Path, root: Path) -> str:
    return Path(os.path.relpath(path, root)).as_posix()


def _includes(top: Path) -> list[Path]:
    """Every XML file reached from ``top`` through ``<include>`` / ``<model>`` (``top`` excluded)."""
    root = top.parent
    seen: dict[Path, None] = {}
    todo = [top]
    while todo:
        current = todo.pop()
        try:
            tree = ET.parse(current)
        except (OSError, ET.ParseError) as exc:
            raise ValidationError(f"{current}: cannot read the MJCF file: {exc}") from None
        for element in tree.iter():
            if element.tag not in ("include", "model") or "file" not in element.attrib:
                continue
            name = Path(element.attrib["file"])
            candidates = [name] if name.is_absolute() else [root / name, current.parent / name]
            found = [c.resolve() for c in candidates if c.is_file()]
            if not found:
                raise ValidationError(f"{current}: <{element.tag} file={str(name)!r}>: no such file "
                                      f"(looked in {root} and {current.parent})")
            for f in found:
                if f not in seen and f != top:
                    seen[f] = None
                    todo.append(f)
    return list(seen)


def _asset_candidates(name: str, folder: str, root: Path) -> list[Path]:
    """Where MuJoCo may read the asset ``name`` from (``folder``: meshdir or texturedir)."""
    base = Path(folder) if folder else Path()
    if not base.is_absolute():
        base = root / base
    p = Path(name)
    if p.is_absolute():
        out = [p]
        try:   # a path MuJoCo made absolute from the model folder may still be read below the asset folder
            out.append(base / p.relative_to(root))
        except ValueError:
            pass
    else:
        out = [base / p, root / p]
    return list(dict.fromkeys(c.resolve() for c in out))


def model_files(mjcf: str | Path) -> list[ModelFile]:
    """Every file MuJoCo reads to compile ``mjcf``, sorted by path relative to its folder."""
    import mujoco

    top = Path(mjcf).resolve()
    root = top.parent
    files: dict[Path, str] = {top: "mjcf"}
    for inc in _includes(top):
        files.setdefault(inc, "include")
    try:
        spec = mujoco.MjSpec.from_file(str(top))
    except Exception as exc:  # MuJoCo's parser error
        raise ValidationError(f"{top}: MuJoCo cannot parse it: {exc}") from None
    meshdir = spec.meshdir or ""
    texturedir = spec.texturedir or ""
    missing = []
    for role, items, folder in (("mesh", spec.meshes, meshdir), ("hfield", spec.hfields, meshdir),
                                ("skin", spec.skins, meshdir), ("texture", spec.textures, texturedir)):
        for item in items:
            names = [item.file] + (list(item.cubefiles) if role == "texture" else [])
            for name in names:
                if not name:
                    continue
                candidates = _asset_candidates(name, folder, root)
                found = [c for c in candidates if c.is_file()]
                if not found:
                    missing.append(f"{role} {name!r} (looked for {', '.join(str(c) for c in candidates)})")
                for c in found:
                    files.setdefault(c, role)
    if missing:
        raise ValidationError(f"{top}: model files not found", missing)
    out = [ModelFile(p, _relative(p, root), role) for p, role in files.items()]
    return sorted(out, key=lambda f: f.relative)


def model_sha256(mjcf: str | Path) -> str:
    """SHA-256 (hex) of every file of the model ``mjcf``, as the module docstring defines it."""
    h = hashlib.sha256()
    for f in model_files(mjcf):
        data = f.path.read_bytes()
        h.update(f.relative.encode("utf-8"))
        h.update(b"\0")
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()
