"""sawbench.reward stays low in the layers: only errors, inputs and yamlio of sawbench."""
from __future__ import annotations

import ast
from pathlib import Path

import sawbench

PACKAGE = Path(sawbench.__file__).parent / "reward"


def test_reward_imports_only_the_leaves():
    seen = set()
    for path in PACKAGE.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level >= 2:
                seen.add((node.module or "").split(".")[0])
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("sawbench."):
                seen.add(node.module.split(".")[1])
            elif isinstance(node, ast.Import):
                seen |= {a.name.split(".")[1] for a in node.names if a.name.startswith("sawbench.")}
    assert seen, "the check found no sawbench import at all"
    assert seen <= {"errors", "inputs", "yamlio"}, seen
