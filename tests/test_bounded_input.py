"""Bounded input: the one YAML loader, regular files only, and the trial-count limit before expansion."""
from __future__ import annotations

import os
import resource
import time

import pytest

from sawbench.campaign import plan_campaign
from sawbench.campaign.schedule import build_schedule, trials_per_controller
from sawbench.errors import ValidationError
from sawbench.inputs import read_bytes, read_text
from sawbench.protocols import parse_protocol
from sawbench.yamlio import YamlLimits, load_yaml, parse_yaml


def _bomb(levels: int, width: int = 9) -> str:
    text = "a0: &a0 [" + ", ".join(['"lol"'] * width) + "]\n"
    for i in range(1, levels + 1):
        text += f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]\n"
    return text


def test_an_alias_bomb_is_refused_quickly_and_small():
    text = _bomb(9)  # 9**10 ~ 3.5e9 values when expanded; about 300 bytes
    assert len(text) < 600
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.process_time()
    with pytest.raises(ValidationError, match=r"bomb.yaml:\d+: YAML refused: its aliases expand to more than 500,000"):
        parse_yaml(text, "bomb.yaml")
    assert time.process_time() - start < 5  # generous: the check never expands anything
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100 * 1024  # KiB


def test_aliases_within_the_limit_still_work():
    data, lines = parse_yaml(_bomb(2, 3), "ok.yaml")  # 3**3 = 27 leaves: fine
    assert data["a2"] == [[["lol"] * 3] * 3] * 3
    assert lines.line_of(("a2",)) == 3
    assert lines.line_of(("a2", 0, 1)) == 1  # a path through an alias maps to the anchored value's line


def test_the_expansion_count_is_exact_at_the_limit():
    """The root mapping (1) + its two keys (2) + a0 (1 + 3) + a1 (1 + 3 x 4) = 20 values."""
    text = _bomb(1, 3)
    parse_yaml(text, "x.yaml", YamlLimits(max_values=20))
    with pytest.raises(ValidationError, match="more than 19 values"):
        parse_yaml(text, "x.yaml", YamlLimits(max_values=19))


@pytest.mark.parametrize("text", ["&a [*a]", "&a {k: *a}", "a: &a [1, [2, *a]]"])
def test_a_value_that_contains_itself_is_refused(text):
    with pytest.raises(ValidationError, match="contains itself"):
        parse_yaml(text, "self.yaml")


@pytest.mark.parametrize("depth, ok", [(64, True), (65, False), (5000, False)])
def test_nesting_depth_is_limited_without_recursion_errors(depth, ok):
    text = "[" * depth + "]" * depth
    if ok:
        data, _ = parse_yaml(text, "deep.yaml")
        for _ in range(depth - 1):
            data = data[0]
        assert data == []
    else:
        with pytest.raises(ValidationError, match="deep.yaml:1: YAML refused: nested deeper than 64 levels"):
            parse_yaml(text, "deep.yaml")


def test_depth_through_aliases_counts_the_expanded_nesting():
    text = "a0: &a0 [1]\n" + "".join(f"a{i}: &a{i} [*a{i - 1}]\n" for i in range(1, 80))
    with pytest.raises(ValidationError, match="with its aliases expanded it nests deeper than 64"):
        parse_yaml(text, "chain.yaml")


def test_size_limit_applies_before_reading(tmp_path):
    p = tmp_path / "big.yaml"
    with open(p, "wb") as fh:
        fh.truncate(9 * 1024 * 1024)
    with pytest.raises(ValidationError, match=r"big.yaml: 9 MiB is larger than the limit for a YAML file \(8 MiB\)"):
        load_yaml(p)
    with pytest.raises(ValidationError, match="YAML syntax error"):  # read, and refused for its NUL bytes
        load_yaml(p, YamlLimits(max_bytes=10 * 1024 * 1024))


def test_only_regular_files_are_read(tmp_path):
    fifo = tmp_path / "p.yaml"
    os.mkfifo(fifo)  # nobody writes to it: opening it for reading would block forever
    for path in (fifo, "/dev/zero"):
        with pytest.raises(ValidationError, match="not a regular file"):
            load_yaml(path)
    with pytest.raises(ValidationError, match="is a folder"):
        read_bytes(tmp_path, 100)
    with pytest.raises(ValidationError, match="no such file"):
        read_bytes(tmp_path / "none", 100)


def test_non_utf8_names_the_line(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_bytes(b"test: push\nname: ok\nnotes: caf\xe9\n")
    with pytest.raises(ValidationError, match=r"x.yaml:3: not UTF-8 text \(byte 0xe9"):
        read_text(p, 1000, "YAML file")


def test_every_yaml_reader_goes_through_the_bounded_loader():
    """No module parses YAML on its own (the generated campaign.yaml and the registry included)."""
    import re
    from pathlib import Path

    import sawbench

    root = Path(sawbench.__file__).parent
    offenders = [str(p.relative_to(root)) for p in root.rglob("*.py") if p.name != "yamlio.py"
                 and re.search(r"yaml\.(safe_load|load|compose|full_load|unsafe_load)\(", p.read_text(encoding="utf-8"))]
    assert offenders == []


GRID = """\
test: push
max_impulse_ns: 1.0e9
trials_per_condition: 100
forces: [{forces}]
durations_ms: [{durations}]
"""


def _grid(n_forces: int, n_durations: int) -> str:
    return GRID.format(forces=", ".join(f"{{force_n: {i + 1}}}" for i in range(n_forces)),
                       durations=", ".join(str(50 + i) for i in range(n_durations)))


def test_trials_are_counted_without_expanding():
    p = parse_protocol(_grid(2000, 500), "grid.yaml")
    assert trials_per_controller([p]) == {"push": 4 * 2000 * 500 * 100}
    with pytest.raises(ValidationError, match=r"400,000,000 trials \(push 400,000,000 per controller, x 1 "):
        build_schedule([p], ["a"])


def test_plan_refuses_more_than_max_trials_before_writing(tmp_path):
    proto = tmp_path / "p.yaml"
    proto.write_text(_grid(5, 5))  # 4 x 5 x 5 x 100 = 10 000 per controller
    with pytest.raises(ValidationError, match="would have 20,000 trials .* more than the limit of 19,999"):
        plan_campaign([proto], ["a", "b"], tmp_path / "c", max_trials=19_999)
    assert not (tmp_path / "c").exists()
    c = plan_campaign([proto], ["a", "b"], tmp_path / "c", max_trials=20_000)
    assert c.n_trials == 20_000


def test_the_safety_check_names_the_first_condition_over_the_limit():
    text = "test: push\nmax_impulse_ns: 100\nforces: [{force_n: 100}, {force_n: 300}, {force_n: 400}]\n" \
           "durations_ms: [200, 400, 300]\n"
    # in protocol order: 100 N is fine with every duration; 300 N x 400 ms = 120 N·s is the first over 100
    with pytest.raises(ValidationError, match="impulse 300.0 N x 400 ms = 120.0 N·s exceeds"):
        parse_protocol(text, "x.yaml")


def test_cli_validate_and_plan_take_max_trials(tmp_path):
    import subprocess
    import sys

    def sawbench(*args):
        return subprocess.run([sys.executable, "-m", "sawbench.cli.main", *map(str, args)], capture_output=True,
                              text=True, env=dict(os.environ, COLUMNS="200"))

    proto = tmp_path / "p.yaml"
    proto.write_text(_grid(5, 5))
    r = sawbench("validate", proto, "--max-trials", 9999)
    assert r.returncode == 2 and "more than the limit of 9,999" in r.stderr
    r = sawbench("validate", proto)
    assert r.returncode == 0 and "10,000 trials per controller" in r.stdout
    r = sawbench("plan", proto, "-c", "a", "--out", tmp_path / "c", "--max-trials", 9999)
    assert r.returncode == 2 and "--max-trials" in r.stderr and not (tmp_path / "c").exists()
