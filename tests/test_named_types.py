"""Tests and metrics are named by their types, not by bare strings repeated across modules.

A test is named by :class:`sawbench.trials.trial.TestName` (``TestName.PUSH``), a verdict
metric by :class:`sawbench.report.metrics.registry.MetricId`. The checks below parse every
module of the package with :mod:`ast` and look at its string constants (docstrings and the
arguments of ``Literal[...]`` annotations, which must be plain strings for pydantic's
schemas, are left out), so a comment or a docstring cannot hide a literal or raise a false
alarm.

A module that holds such a string for a reason of its own is listed with how many it holds:
a new literal there fails the check as anywhere else, and one removed asks for the count to
come down, so the allowance never outgrows what it is for.
"""
from __future__ import annotations

import ast
from functools import lru_cache
from pathlib import Path

import sawbench
from sawbench.report.metrics.registry import MetricId
from sawbench.trials import trial


ROOT = Path(sawbench.__file__).parent
TEST_NAMES = {t.value for t in trial.TestName}  # (by its module: pytest collects a Test* name)
METRIC_IDS = {m.value for m in MetricId}

#: Modules allowed to spell a test's name, how many times, and why.
TEST_NAME_ALLOWED = {
    "trials/trial.py": (4, "defines TestName"),
    "yamlio.py": (4, "below trials in the layers: pydantic's discriminator tags in error locations"),
    "protocols/models.py": (1, "prose: the schema's description of settle_s ('... and the push')"),
    "logs/bagjoints.py": (2, "a joint state's velocity, and what a joint-state topic is read for"),
    "logs/pickle_part.py": (1, "the motor velocity channel of a log"),
    "logs/roadrunner.py": (1, "the motor velocity channel of a log"),
    "sim/trace.py": (4, "arrays of a trace: the push force, the joint velocities"),
    "envs/audit.py": (2, "the push force of a step sample"),
    "serve/offline.py": (1, "a JSON key of the offline form: whether the trial takes energy"),
    "report/build.py": (27, "names of the report's tables (push.csv, ...) and of report.html's sections"),
    "report/summary.py": (11, "names of the report's tables in summary.json, and of its methods"),
    "report/render/figure_plan.py": (17, "names of the report's tables and of the figure sections"),
    "report/render/figures.py": (12, "the walk figure's panels and their titles"),
    "report/render/tradeoff.py": (1, "the name of the push success table"),
}

#: Modules allowed to spell a metric's id, how many times, and why.
METRIC_ID_ALLOWED = {
    "report/metrics/registry.py": (8, "defines MetricId"),
    "report/metrics/values.py": (3, "the per-trial energy columns (named as their metric ids)"),
    "report/metrics/continuous.py": (7, "the per-trial energy columns of the energy table"),
    "report/__init__.py": (1, "the public function push_success in __all__"),
}


def _unexplained_strings(tree: ast.AST) -> list[ast.Constant]:
    """The string constants of a module that are neither docstrings nor ``Literal[...]`` arguments."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            skip.add(id(node.value))  # a docstring (of a module, class or function, or an attribute's)
        elif isinstance(node, ast.Subscript) and (getattr(node.value, "id", None) == "Literal"
                                                  or getattr(node.value, "attr", None) == "Literal"):
            skip |= {id(sub) for sub in ast.walk(node.slice)}
    return [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)
            and id(n) not in skip]


def _literals(names: set[str]) -> dict[str, list[str]]:
    """Per module (path under sawbench/), the ``line: 'literal'`` of each string constant in ``names``."""
    out: dict[str, list[str]] = {}
    for module, strings in _package_strings():
        found = sorted((line, value) for line, value in strings if value in names)
        if found:
            out[module] = [f"{line}: {value!r}" for line, value in found]
    return out


@lru_cache(maxsize=1)
def _package_strings() -> tuple[tuple[str, tuple[tuple[int, str], ...]], ...]:
    """(module, its (line, string) constants) of every module of the package, parsed once."""
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        out.append((path.relative_to(ROOT).as_posix(), tuple((n.lineno, n.value) for n in _unexplained_strings(tree))))
    return tuple(out)


def _problems(found: dict[str, list[str]], allowed: dict[str, tuple[int, str]], named_by: str) -> list[str]:
    problems = []
    for module, hits in found.items():
        limit = allowed.get(module, (0, ""))[0]
        if len(hits) > limit:
            problems.append(f"sawbench/{module}: {len(hits)} bare literal(s), {limit} allowed; name them by "
                            f"{named_by}: " + ", ".join(hits))
    for module, (limit, why) in allowed.items():
        have = len(found.get(module, []))
        if have < limit:
            problems.append(f"sawbench/{module}: allowed {limit} literal(s) ({why}) but holds {have}; "
                            "lower its allowance")
    return problems


def test_test_names_are_named_by_test_name():
    problems = _problems(_literals(TEST_NAMES), TEST_NAME_ALLOWED, "TestName (sawbench.trials.trial)")
    assert not problems, "\n".join(problems)


def test_metric_ids_are_named_by_metric_id():
    problems = _problems(_literals(METRIC_IDS), METRIC_ID_ALLOWED, "MetricId (sawbench.report.metrics.registry)")
    assert not problems, "\n".join(problems)


def test_the_check_sees_literals_and_not_docstrings_comments_or_literal_types():
    # a check that cannot fail is no check: run the parser on a module written here
    source = '''"""A docstring that says "push"."""
from typing import Literal

# a comment: "push"
kind: Literal["push"] = "push"


def f(test):
    """Compare with "rotation"."""
    return test == "rotation" or test in ("velocity", "energy") or test == "pushing"
'''
    found = sorted((n.lineno, n.value) for n in _unexplained_strings(ast.parse(source)) if n.value in TEST_NAMES)
    assert found == [(5, "push"), (10, "energy"), (10, "rotation"), (10, "velocity")]
    problems = _problems({"x.py": ["5: 'push'"]}, {}, "TestName")
    assert problems and "sawbench/x.py: 1 bare literal(s), 0 allowed" in problems[0]
    assert _problems({}, {"x.py": (1, "why")}, "TestName") == [
        "sawbench/x.py: allowed 1 literal(s) (why) but holds 0; lower its allowance"]


def test_named_members_are_their_plain_strings_where_output_is_written():
    # the values written to CSV, JSON and file names must stay the plain strings
    import csv
    import io
    import json

    assert [str(t) for t in trial.TestName] == ["push", "rotation", "velocity", "energy"]
    assert f"{trial.TestName.PUSH}-grid" == "push-grid" and "{}".format(MetricId.PUSH_SUCCESS) == "push_success"
    assert json.dumps({trial.TestName.ENERGY: trial.TestName.ENERGY}) == '{"energy": "energy"}'
    buf = io.StringIO()
    csv.writer(buf).writerow([trial.TestName.ROTATION, MetricId.ROTATION_DRIFT])
    assert buf.getvalue().strip() == "rotation,rotation_drift_m"
    assert {"velocity": 1}[trial.TestName.VELOCITY] == 1 and hash(trial.TestName.PUSH) == hash("push")
