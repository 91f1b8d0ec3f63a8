"""``sawbench trace``: the summary, the PNG, the MCAP; ``sawbench simulate --no-traces``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sawbench.cli.main import app
from sawbench.records import Store

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_robots
import toy_robots as toys  # noqa: E402
from cli_run import run_cli  # noqa: E402

GLIDE = "toy_robots:GliderController"
WALK = ("test: velocity\nvelocity_x_m_s: 0.6\nduration_s: 2\ntrials: 1\nsettle_s: 0.5\nsettle_after_s: 1.0\n"
        "sim: {init_qpos_noise: 0.0}\n")
ENERGY = WALK.replace("test: velocity", "test: energy")
TRIAL = "velocity-glide-0.6mps-0mps-2s-r1"


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def run_main(capsys, *args) -> tuple[int, str]:
    """Exit code and stderr of the command line as ``sawbench`` runs it (errors translated)."""
    code, _, err = run_cli(args, capsys)
    return code, err


@pytest.fixture(scope="module")
def glided(tmp_path_factory):
    """The glider's walk simulated through the command line, with traces and without."""
    root = tmp_path_factory.mktemp("trace_cli")
    profile = toys.write_glider(root / "glider", yaw_rad=0.3)
    (root / "v.yaml").write_text(WALK)
    (root / "e.yaml").write_text(ENERGY)
    out = {}
    for name, extra in (("traced", []), ("untraced", ["--no-traces"])):
        result = invoke("simulate", root / "v.yaml", root / "e.yaml", "--robot", profile, "--controller",
                        f"glide={GLIDE}", "--out", root / name, "--no-progress", *extra)
        assert result.exit_code == 0, result.output
        out[name] = root / name
    return root, out


def record(folder):
    with Store.open(folder) as st:
        return st.current()[TRIAL]


def test_trace_prints_the_summary_and_draws_the_png(glided):
    root, camps = glided
    png = root / "walk.png"
    result = invoke("trace", camps["traced"], TRIAL, "--out", png, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    rec = record(camps["traced"])
    assert summary["energy_j"] == pytest.approx(rec.positive_work_j, rel=1e-9)
    # the glider's positive work is the kinetic energy it gains: ½·m·v² (mass as varied in the record)
    assert summary["energy_j"] == pytest.approx(0.5 * rec.sim["robot_mass_kg"] * 0.6 ** 2, rel=0.02)
    assert summary["energy_window_s"] == pytest.approx(rec.window_s)
    assert summary["fell"] is False and summary["status"] == "done"
    assert summary["duration_s"] == pytest.approx(0.5 + 2 + 1.0)
    assert summary["push_peak_n"] == 0.0 and summary["max_tilt_deg"] == pytest.approx(0.0, abs=1e-3)
    assert summary["base_travel_m"] == pytest.approx(rec.distance_m, abs=0.05)
    assert summary["written"] == [str(png)]
    from matplotlib.image import imread
    img = imread(str(png))
    assert img.shape[:2] == (900, 900)                        # FIGSIZE_IN x DPI
    colours = np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 20                                  # lines, fills and text, not a blank page


def test_trace_text_output_default_png_and_mcap(glided):
    pytest.importorskip("rosbags")
    from sawbench.logs import compute_energy

    root, camps = glided
    mcap = root / "walk.mcap"
    result = invoke("trace", camps["traced"], TRIAL, "--mcap", mcap)
    assert result.exit_code == 0, result.output
    assert "energy" in result.output and "fell          no" in result.output
    default_png = camps["traced"] / "traces" / f"{TRIAL}.png"
    assert default_png.is_file() and str(mcap) in result.output
    energy = compute_energy(mcap, window_s=None, max_gap_factor=None)
    assert energy.work_j == pytest.approx(record(camps["traced"]).positive_work_j, rel=1e-9)


def test_trace_refuses_what_it_cannot_do(glided, capsys):
    root, camps = glided
    png = root / "taken.png"
    png.write_bytes(b"mine")
    code, err = run_main(capsys, "trace", camps["traced"], TRIAL, "--out", png)
    assert code == 2 and "--overwrite" in err and png.read_bytes() == b"mine"
    code, err = run_main(capsys, "trace", camps["traced"], TRIAL, "--out",
                         camps["traced"] / "traces" / f"{TRIAL}.parquet", "--overwrite")
    assert code == 2 and "never writes over it" in err
    code, err = run_main(capsys, "trace", camps["traced"], "velocity-glide-9mps-0mps-2s-r1")
    assert code == 2 and "velocity-glide-9mps-0mps-2s-r1" in err
    code, err = run_main(capsys, "trace", camps["untraced"], TRIAL)
    assert code == 2 and "has no trace" in err
    assert not (camps["untraced"] / "traces").exists()
    assert record(camps["untraced"]).positive_work_j == record(camps["traced"]).positive_work_j


def test_trace_help_has_an_example():
    result = invoke("trace", "--help")
    assert result.exit_code == 0 and "Example" in result.output and "sawbench trace" in result.output
