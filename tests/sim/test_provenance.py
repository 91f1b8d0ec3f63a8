"""model_sha256 covers the MJCF, every included file and every asset MuJoCo reads."""
from __future__ import annotations

import hashlib
import shutil
import struct
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sawbench.errors import ValidationError
from sawbench.sim import runner
from sawbench.sim.provenance import RECORD_DIGITS, model_files, model_sha256

sys.path.insert(0, str(Path(__file__).resolve().parent))
import toy_robots as toys  # noqa: E402

# The glider (toy_robots), with a mesh and a texture declared in an included file (which
# includes one more), a heightfield in the top file, and the asset files in assets/.
TOP = (toys.GLIDER_XML
       .replace('<option timestep="0.002"/>',
                '<option timestep="0.002"/>\n  <compiler meshdir="assets" texturedir="assets"/>\n'
                '  <include file="parts/assets.xml"/>\n'
                '  <asset><hfield name="terrain" file="terrain.bin" size="1 1 0.1 0.1"/></asset>')
       .replace('<geom name="torso" type="box" size="0.1 0.1 0.1" mass="10" contype="0" conaffinity="0"/>',
                '<geom name="torso" type="box" size="0.1 0.1 0.1" mass="10" contype="0" conaffinity="0"/>\n'
                '      <geom type="mesh" mesh="tet" material="skin" mass="0" contype="0" conaffinity="0"/>')
       .replace('<geom name="floor" type="plane" size="50 50 0.1"/>',
                '<geom name="floor" type="plane" size="50 50 0.1"/>\n'
                '    <geom type="hfield" hfield="terrain" pos="20 20 0" contype="0" conaffinity="0"/>'))
ASSETS = """<mujoco>
  <asset>
    <mesh name="tet" file="tet.obj"/>
    <material name="skin" texture="check"/>
  </asset>
  <include file="parts/more.xml"/>
</mujoco>
"""
MORE = '<mujoco><asset><texture name="check" type="2d" file="check.png"/></asset></mujoco>\n'
OBJ = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def png(rgb) -> bytes:
    from PIL import Image
    import io
    buf = io.BytesIO()
    Image.new("RGB", (4, 4), rgb).save(buf, format="PNG")
    return buf.getvalue()


def hfield(height: float) -> bytes:
    return struct.pack("<ii", 2, 2) + np.full(4, height, np.float32).tobytes()


def write_model(folder: Path) -> Path:
    pytest.importorskip("PIL")
    (folder / "parts").mkdir(parents=True)
    (folder / "assets").mkdir()
    (folder / "glider.xml").write_text(TOP)
    (folder / "parts" / "assets.xml").write_text(ASSETS)
    (folder / "parts" / "more.xml").write_text(MORE)
    (folder / "assets" / "tet.obj").write_text(OBJ)
    (folder / "assets" / "terrain.bin").write_bytes(hfield(0.0))
    (folder / "assets" / "check.png").write_bytes(png((200, 10, 10)))
    profile = folder / "glider.yaml"
    profile.write_text(toys.GLIDER_PROFILE % {"yaw": 0.0})
    return profile


EXPECTED = [("assets/check.png", "texture"), ("assets/terrain.bin", "hfield"), ("assets/tet.obj", "mesh"),
            ("glider.xml", "mjcf"), ("parts/assets.xml", "include"), ("parts/more.xml", "include")]


def by_hand(folder: Path) -> str:
    """The documented definition: sorted relative paths, each with a zero byte, its size and bytes."""
    h = hashlib.sha256()
    for rel, _ in sorted(EXPECTED):
        data = (folder / rel).read_bytes()
        h.update(rel.encode() + b"\0" + struct.pack("<Q", len(data)) + data)
    return h.hexdigest()


def test_model_files_are_the_mjcf_its_includes_and_its_assets(tmp_path):
    write_model(tmp_path / "m")
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "m" / "glider.xml"))
    assert (model.nmesh, model.nhfield, model.ntex) == (1, 1, 1)   # MuJoCo read them all
    files = model_files(tmp_path / "m" / "glider.xml")
    assert [(f.relative, f.role) for f in files] == EXPECTED
    assert model_sha256(tmp_path / "m" / "glider.xml") == by_hand(tmp_path / "m")


def test_changing_any_file_of_the_model_changes_the_records_model_sha256(tmp_path):
    profile = write_model(tmp_path / "m")
    folder = tmp_path / "m"

    def recorded() -> str:
        runner._CACHE.clear()
        sha = runner._load(str(profile), "toy_robots:GliderController").info["robot"]["model_sha256"]
        assert sha == model_sha256(folder / "glider.xml")[:RECORD_DIGITS]
        return sha

    seen = {recorded()}
    edits = [("parts/more.xml", MORE.replace("2d", "2d\" builtin=\"none")),       # an include of an include
             ("parts/assets.xml", ASSETS + "<!-- a comment -->\n"),             # an include
             ("assets/tet.obj", OBJ.replace("v 0 0 0.1", "v 0 0 0.2")),         # a mesh
             ("assets/terrain.bin", hfield(0.5)),                               # a heightfield
             ("assets/check.png", png((10, 200, 10)))]                          # a texture
    for rel, content in edits:
        path = folder / rel
        (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
        sha = recorded()
        assert sha not in seen, rel
        seen.add(sha)
    # the same files elsewhere: the same hash
    shutil.copytree(folder, tmp_path / "moved")
    assert model_sha256(tmp_path / "moved" / "glider.xml") == model_sha256(folder / "glider.xml")


def test_a_missing_include_or_asset_is_named(tmp_path):
    write_model(tmp_path / "m")
    (tmp_path / "m" / "parts" / "more.xml").unlink()
    with pytest.raises(ValidationError, match=r"<include file='parts/more.xml'>: no such file"):
        model_files(tmp_path / "m" / "glider.xml")
    write_model(tmp_path / "n")
    (tmp_path / "n" / "assets" / "tet.obj").unlink()
    with pytest.raises(ValidationError):
        model_files(tmp_path / "n" / "glider.xml")
