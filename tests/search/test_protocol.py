"""The `search:` section of a push protocol and the shipped protocols/push-search.yaml."""
from __future__ import annotations

from pathlib import Path

import pytest

import sawbench
from sawbench.errors import ValidationError
from sawbench.protocols import canonical_json, load_protocol, parse_protocol, protocol_json_schema

from paths import PROTOCOLS

BASE = "test: push\nforces: [{force_n: 79}, {force_n: 214}]\ndurations_ms: [200]\n"


def _problems(text: str) -> list[str]:
    with pytest.raises(ValidationError) as exc:
        parse_protocol(text, "bad.yaml")
    return exc.value.problems


def test_a_minimal_search_section_gets_the_documented_defaults():
    p = parse_protocol(BASE + "search:\n  budget: 7\n  stop_width_ns: 2\n")
    s = p.search
    assert (s.method, s.budget, s.min_trials, s.stop_width_ns, s.lapse, s.force_step_n, s.targets) == (
        "quest_plus", 7, 4, 2.0, 0.02, 2.0, [0.5, 0.9])


@pytest.mark.parametrize("section, line, field, needle", [
    ("  budget: 1\n  stop_width_ns: 2\n", 5, "search.budget", "greater than or equal to 2"),
    ("  budget: 7\n", 4, "search.stop_width_ns", "required field is missing"),
    ("  budget: 7\n  stop_width_ns: 2\n  stop_widht_ns: 2\n", 7, "search.stop_widht_ns", "unknown field"),
    ("  method: staircase\n  budget: 7\n  stop_width_ns: 2\n", 5, "search.method", "'quest_plus'"),
    ("  budget: 7\n  stop_width_ns: 2\n  lapse: 0.5\n", 7, "search.lapse", "less than or equal to 0.2"),
    ("  budget: 7\n  stop_width_ns: 2\n  targets: [0.5, 1.2]\n", 7, "search.targets", "strictly between 0 and 1"),
    ("  budget: 7\n  stop_width_ns: 2\n  targets: [0.5, 0.5]\n", 7, "search.targets", "repeat"),
    ("  budget: 7\n  stop_width_ns: -1\n", 6, "search.stop_width_ns", "greater than 0"),
    ("  budget: 4\n  min_trials: 6\n  stop_width_ns: 2\n", 4, "search", "min_trials 6 is larger than budget 4"),
    ("  budget: 7.5\n  stop_width_ns: 2\n", 5, "search.budget", "valid integer"),
])
def test_bad_search_sections_name_line_and_field(section, line, field, needle):
    problems = _problems(BASE + "search:\n" + section)
    assert any(p.startswith(f"bad.yaml:{line}: {field}: ") and needle in p for p in problems), problems


def test_a_search_needs_a_force_range_wider_than_its_step():
    one = "test: push\nforces: [{force_n: 79}]\ndurations_ms: [200]\nsearch: {budget: 7, stop_width_ns: 2}\n"
    assert any("needs at least two forces" in p for p in _problems(one))
    narrow = BASE.replace("214", "80") + "search: {budget: 7, stop_width_ns: 2}\n"
    assert any("force_step_n 2 N is not smaller than the force range 79 to 80 N" in p for p in _problems(narrow))


def test_a_protocol_without_search_dumps_and_hashes_as_before():
    p = load_protocol(PROTOCOLS / "push.yaml")
    assert p.search is None
    assert "search" not in p.model_dump() and '"search"' not in canonical_json(p)
    # the resolved protocol of a campaign planned before the field existed still loads as the same
    again = parse_protocol(canonical_json(p))
    assert canonical_json(again) == canonical_json(p)


def test_json_schema_describes_the_search_section():
    schema = protocol_json_schema()
    props = schema["$defs"]["PushSearch"]["properties"]
    assert set(props) == {"method", "budget", "min_trials", "stop_width_ns", "lapse", "force_step_n", "targets"}
    assert props["budget"]["minimum"] == 2


def test_shipped_push_search_is_push_yaml_with_a_quarter_of_its_trials():
    grid = load_protocol(PROTOCOLS / "push.yaml")
    p = load_protocol(PROTOCOLS / "push-search.yaml")
    assert p.name == "push-search" and p.search is not None and p.search.method == "quest_plus"
    # the paper's directions, durations and force range, the same grid and safety limit
    assert p.directions == grid.directions and p.durations_ms == grid.durations_ms
    assert [f.newtons for f in p.forces] == [f.newtons for f in grid.forces]
    assert min(f.newtons for f in p.forces) == 79 and max(f.newtons for f in p.forces) == 214
    assert p.max_impulse_ns == 130 and p.trials_per_condition == grid.trials_per_condition == 5
    # 7 trials per direction x duration against the grid's 6 forces x 5 trials = 30
    grid_trials = len(grid.forces) * grid.trials_per_condition
    assert (p.search.budget, grid_trials) == (7, 30) and p.search.budget <= 0.25 * grid_trials
    # everything but the name, description and search is push.yaml's
    same = {k: v for k, v in p.model_dump().items() if k not in ("name", "description", "search")}
    assert same == {k: v for k, v in grid.model_dump().items() if k not in ("name", "description")}


def test_push_search_travels_inside_the_package():
    packaged = Path(sawbench.__file__).parent / "_protocols" / "push-search.yaml"
    assert packaged.read_text(encoding="utf-8") == (PROTOCOLS / "push-search.yaml").read_text(encoding="utf-8")


def test_every_field_of_the_shipped_search_is_explained():
    # each search field is preceded by a comment line saying where its value comes from
    lines = (PROTOCOLS / "push-search.yaml").read_text(encoding="utf-8").splitlines()
    start = lines.index("search:")
    for i, line in enumerate(lines[start + 1:], start + 1):
        if line.strip() and not line.lstrip().startswith("#"):
            assert lines[i - 1].lstrip().startswith("#"), f"line {i + 1} {line!r} has no comment above it"
