"""The registry: controller kinds from other packages' entry points, and an import graph without cycles."""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

import sawbench
from sawbench.errors import ValidationError
from sawbench.sim import registry
from sawbench.sim.adapters import BUILTIN_KINDS, KIND_GROUP, controller_kinds
from sawbench.sim.robot import SimRobot

sys.path.insert(0, str(Path(__file__).resolve().parent))  # toy_robots
import toy_robots as toys  # noqa: E402

SIM = Path(sawbench.__file__).parent / "sim"

BUILDERS = '''\
import toy_robots


def build(data, path, lines, robot):
    controller = toy_robots.GliderController(lag_s=float(data["lag_s"]))
    controller.built_from = (str(path), robot.profile.name)
    return controller


def not_a_controller(data, path, lines, robot):
    return object()


NOT_CALLABLE = 3
'''


def install_fake_distribution(folder: Path, module: str, entry_points: dict[str, str], monkeypatch) -> None:
    """A distribution ``fake-kinds`` in ``folder`` (on sys.path) whose entry points add controller kinds."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{module}.py").write_text(BUILDERS)
    info = folder / "fake_kinds-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-kinds\nVersion: 1.0\n")
    lines = "".join(f"{name} = {module}:{target}\n" for name, target in entry_points.items())
    (info / "entry_points.txt").write_text(f"[{KIND_GROUP}]\n{lines}")
    monkeypatch.syspath_prepend(str(folder))


@pytest.fixture
def glider(tmp_path):
    return SimRobot.from_profile(toys.write_glider(tmp_path / "glider"))


def test_a_kind_added_by_another_package_resolves_from_a_spec_file(tmp_path, monkeypatch, glider):
    install_fake_distribution(tmp_path / "site", "fake_kind_builders_a", {"glide-toy": "build"}, monkeypatch)
    assert "glide-toy" in controller_kinds() and "glide-toy" in registry.kind_names()
    spec = tmp_path / "glide.yaml"
    spec.write_text("kind: glide-toy\nlag_s: 0.25\n")
    controller = registry.resolve_controller(spec, glider)
    assert isinstance(controller, toys.GliderController)
    assert controller.lag_s == 0.25                     # the spec's data reached the builder
    assert controller.built_from == (str(spec.resolve()), glider.profile.name)


def test_without_the_package_the_kind_is_unknown_and_the_error_names_file_line_and_kinds(tmp_path, glider):
    spec = tmp_path / "glide.yaml"
    spec.write_text("# a spec of a kind no installed package provides\nkind: glide-toy-missing\nlag_s: 0.25\n")
    with pytest.raises(ValidationError) as err:
        registry.resolve_controller(spec, glider)
    text = str(err.value)
    assert f"{spec.resolve()}:2" in text and "glide-toy-missing" in text
    assert "policy" in text and "python" in text and "roadrunner-lstm" in text and KIND_GROUP in text


def test_built_in_kinds_win_over_an_entry_point_of_the_same_name(tmp_path, monkeypatch):
    install_fake_distribution(tmp_path / "site", "fake_kind_builders_b", {"policy": "build"}, monkeypatch)
    assert controller_kinds()["policy"] == BUILTIN_KINDS["policy"] == "sawbench.sim.adapters.policy_spec:controller_from_spec"


@pytest.mark.parametrize("target, message", [("not_a_controller", "lacks the controller interface"),
                                             ("NOT_CALLABLE", "is not callable"),
                                             ("missing_attr", "cannot be loaded")])
def test_a_broken_kind_is_refused_with_a_clear_message(tmp_path, monkeypatch, glider, target, message):
    module = f"fake_kind_builders_{target.lower()}"
    install_fake_distribution(tmp_path / "site", module, {"broken": target}, monkeypatch)
    spec = tmp_path / "broken.yaml"
    spec.write_text("kind: broken\nlag_s: 0.1\n")
    with pytest.raises(ValidationError, match=message):
        registry.resolve_controller(spec, glider)


def _sim_imports(path: Path) -> set[str]:
    """Modules of ``sawbench.sim`` a file imports (relative imports resolved), anywhere in the file."""
    package = ["sawbench"] + list(path.relative_to(SIM.parent).parent.parts)
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            names = [mod + "." + a.name for a in node.names] if not node.module else [mod]
            out.update(n for n in names if n.startswith("sawbench.sim"))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("sawbench.sim"))
    return out


def test_spec_paths_are_a_leaf_and_profile_registry_adapters_have_no_cycle():
    assert _sim_imports(SIM / "specpaths.py") == set()
    profile = _sim_imports(SIM / "profile.py")
    assert profile == {"sawbench.sim.specpaths"}
    adapters = set().union(*(_sim_imports(p) for p in (SIM / "adapters").glob("*.py")))
    assert not any(m.startswith(("sawbench.sim.registry", "sawbench.sim.profile")) for m in adapters)
    assert "sawbench.sim.specpaths" in adapters   # the parser sees their imports
    assert {"sawbench.sim.adapters", "sawbench.sim.profile"} <= _sim_imports(SIM / "registry.py")
