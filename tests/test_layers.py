"""The packages form layers: a module imports only from its own layer or the ones below.

    trials (the vocabulary) < store < campaign < records < report, serve, sim, device < cli

Every import is checked, including the ones inside functions (a lazy import that calls
back up is still a cycle).
"""
from __future__ import annotations

import ast
from pathlib import Path

import sawbench

ROOT = Path(sawbench.__file__).parent
#: Layer of each top-level part of the package (higher may import lower, never the reverse).
LAYERS = {
    "errors": 0, "inputs": 0, "outputs": 0, "trials": 1, "protocols": 1, "yamlio": 0, "templating": 0, "store": 2, "search": 2, "campaign": 3,
    "logs": 2, "reward": 2, "records": 4, "report": 5, "serve": 5, "sim": 5, "device": 5, "robots": 6, "demo": 7, "envs": 7, "train": 7, "cli": 8,
}


def _part(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "sawbench" else None


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every sawbench import in a file."""
    rel = path.relative_to(ROOT.parent).with_suffix("")
    package = list(rel.parts[:-1])  # the package a relative import starts from
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("sawbench")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("sawbench"):
                if mod == "sawbench":  # from sawbench import x: x is the part
                    out += [(node.lineno, f"sawbench.{a.name}") for a in node.names]
                else:
                    out.append((node.lineno, mod))
    return out


def test_no_module_imports_from_a_higher_layer():
    problems = []
    for path in sorted(ROOT.rglob("*.py")):
        own = _part(".".join(path.relative_to(ROOT.parent).with_suffix("").parts))
        if own is None or own not in LAYERS:
            continue
        for line, mod in _imports(path):
            other = _part(mod)
            if other in LAYERS and LAYERS[other] > LAYERS[own]:
                problems.append(f"{path.relative_to(ROOT.parent)}:{line}: {own} imports {mod} (a higher layer)")
    assert not problems, "\n".join(problems)


def test_campaign_and_records_have_no_cycle():
    campaign_imports = {mod for p in (ROOT / "campaign").rglob("*.py") for _, mod in _imports(p)}
    assert not any(m.startswith("sawbench.records") for m in campaign_imports)
    records_imports = {mod for p in (ROOT / "records").rglob("*.py") for _, mod in _imports(p)}
    assert any(m.startswith("sawbench.campaign") for m in records_imports)  # the direction that is allowed


def test_the_checker_sees_relative_imports():
    # a check that cannot fail is no check: the parser must resolve "from ..records import x"
    found = dict((mod, line) for line, mod in _imports(ROOT / "campaign" / "folder.py"))
    assert "sawbench.store" in found and "sawbench.trials.trial" in found


#: The rooms of the report package, in layers (docs/architecture.md): a room imports only from
#: its own layer or the ones below; the top modules (build, summary) may import every room.
REPORT_LAYERS = {"output": 0, "stats": 0, "metrics": 1, "verdict": 2, "render": 3, "summary": 4, "build": 5}


def _report_room(module: str) -> str | None:
    parts = module.split(".")
    if parts[:2] != ["sawbench", "report"] or len(parts) < 3:
        return None
    return parts[2]


def test_report_rooms_import_only_from_lower_rooms():
    problems = []
    report = ROOT / "report"
    for path in sorted(report.rglob("*.py")):
        own = _report_room(".".join(path.relative_to(ROOT.parent).with_suffix("").parts))
        if own == "__init__":
            continue  # the package's __init__: the public API, which may import anything of it
        assert own in REPORT_LAYERS, f"{path}: a module of the report outside its rooms ({own})"
        for line, mod in _imports(path):
            other = _report_room(mod)
            if other in REPORT_LAYERS and REPORT_LAYERS[other] > REPORT_LAYERS[own]:
                problems.append(f"{path.relative_to(ROOT.parent)}:{line}: {own} imports {mod} (a higher room)")
    assert not problems, "\n".join(problems)


def test_every_report_room_says_what_it_holds_and_may_import():
    for room in ("stats", "metrics", "verdict", "render"):
        doc = (ROOT / "report" / room / "__init__.py").read_text(encoding="utf-8")
        assert "May import" in doc, room
