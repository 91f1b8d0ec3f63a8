"""The serve package's shape: routes are module-level handlers, and no function is over 80 lines."""
from __future__ import annotations

import ast
from pathlib import Path

import sawbench.serve

ROOT = Path(sawbench.serve.__file__).parent
MAX_FUNCTION_LINES = 80


def _functions(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            yield node.name, node.end_lineno - first + 1


def test_no_function_in_serve_is_over_80_lines():
    long = {f"{p.name}:{name}": n for p in sorted(ROOT.glob("*.py")) for name, n in _functions(p)
            if n > MAX_FUNCTION_LINES}
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_the_checker_counts_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(85))
    (tmp_path / "m.py").write_text(f"@decorator\ndef f():\n{body}\n")
    assert dict(_functions(tmp_path / "m.py")) == {"f": 87}


def test_every_route_is_a_module_level_handler(push_campaign, client_for):
    from sawbench.serve import entry, pages
    endpoints = [r.endpoint for m in (pages, entry) for r in m.router.routes]
    assert len(endpoints) >= 10
    nested = [f"{e.__module__}.{e.__qualname__}" for e in endpoints if "<locals>" in e.__qualname__]
    assert not nested, f"routes defined inside a function: {nested}"
    # and the app answers through them: a page of each router
    client = client_for(push_campaign)
    assert client.get("/trials").status_code == 200 and client.get("/trial/push-a-+x-79N-200ms-r1").status_code == 200
