"""docs/reward.md stays true: its Python example runs and its weight table is the shipped spec's."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from sawbench.reward import paper_reward_spec

DOC = Path(__file__).resolve().parents[2] / "docs" / "reward.md"


def test_the_python_example_runs_and_gives_the_hand_value():
    code = re.search(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)
    scope: dict = {}
    exec(compile(code, str(DOC), "exec"), scope)
    # right foot lands after 0.38 s: 0.38 − 0.4 = −0.02
    assert float(scope["r"].terms["feet_airtime"]) == pytest.approx(-0.02)


def test_the_weight_table_matches_the_shipped_spec():
    text = DOC.read_text(encoding="utf-8")
    table = text[text.index("| term (`terms:` key)"):text.index("The dense terms")]
    documented = {}
    for row in [r for r in table.splitlines()[2:] if r.strip()]:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", row.strip().strip("|"))]   # "\|" is a pipe inside a cell
        names = re.findall(r"`(\w+)`", cells[0])
        weights = [float(w) for w in cells[-1].split(",")]
        documented.update(zip(names, weights if len(weights) == len(names) else weights * len(names)))
    assert documented == {n: t.weight for n, t in paper_reward_spec().used_terms().items()}
