"""Protocol validation: good files load, each bad case gets its own clear message."""
from __future__ import annotations

import json

import pytest

from sawbench.errors import ValidationError
from sawbench.protocols import G_M_S2, load_protocol, parse_protocol, protocol_hash, protocol_json_schema

from paths import PROTOCOLS


@pytest.mark.parametrize("name", ["push", "rotation", "velocity", "energy"])
def test_shipped_protocols_are_the_papers(name):
    p = load_protocol(PROTOCOLS / f"{name}.yaml")
    assert p.test == name
    if name == "push":
        forces = [f.newtons for f in p.forces]
        assert min(forces) == 79 and max(forces) == 214          # "[79, 214] N"
        assert min(p.durations_ms) == 200 and max(p.durations_ms) == 500  # "[200, 500] ms"
        assert p.trials_per_condition == 5 and p.stop_rule == "first_failure"
        assert p.rope_height_m == 1.22 and set(p.directions) == {"+x", "-x", "+y", "-y"}
    if name == "rotation":
        assert p.omega_rad_s == 0.5 and p.durations_s == [1, 5, 30]
        assert p.circle_diameter_m == pytest.approx(2 * 0.3048)
    if name in ("velocity", "energy"):
        assert (p.velocity_x_m_s, p.velocity_y_m_s, p.duration_s) == (1.0, 0.0, 10)


def test_mass_becomes_force():
    p = parse_protocol("test: push\nforces: [{mass_kg: 10}]\ndurations_ms: [300]\n")
    assert p.forces[0].newtons == pytest.approx(10 * 9.80665)
    assert G_M_S2 == 9.80665


def _problems(text):
    with pytest.raises(ValidationError) as exc:
        parse_protocol(text, "bad.yaml")
    return str(exc.value), exc.value.problems


@pytest.mark.parametrize("text, line, needle", [
    ("test: push\nforces: [{force_n: -79}]\ndurations_ms: [200]\n", 2, "greater than 0"),
    ("test: push\nforces: [{force_n: 79}]\ndurations_ms: [200]\ndirections: [\"+z\"]\n", 4, "'+x', '-x', '+y' or '-y'"),
    ("test: push\nforces: [{force_n: 79}]\ndurations_ms: [200]\ntrails_per_condition: 5\n", 4, "unknown field"),
    ("test: push\nforces: [{force_n: 79}]\ndurations_ms:\n  - 200\n  - 0.5\n", 5, "looks like seconds"),
    ("test: push\nforces: [{force_n: 79}, {force_n: 200, mass_kg: 3}]\ndurations_ms: [200]\n", 2, "exactly one of"),
    ("test: rotation\ndurations_s: [1, 5000]\n", 2, "looks like milliseconds"),
    ("test: rotation\nomega_rad_s: 28.6\n", 2, "deg/s"),
    ("test: velocity\nvelocity_x_m_s: 0\n", None, "needs a velocity"),
    ("test: energy\nwork_definition: kinetic\n", 2, "positive_per_joint"),
])
def test_bad_protocols_name_line_and_field(text, line, needle):
    message, problems = _problems(text)
    assert needle in message
    if line is not None:
        assert any(p.startswith(f"bad.yaml:{line}:") for p in problems), problems


def test_every_problem_is_listed_at_once():
    _, problems = _problems("test: push\nforces: [{force_n: -1}]\ndurations_ms: [0.2]\ncolour: red\n")
    assert len(problems) == 3


def test_safety_limit_refuses_large_impulse():
    message, _ = _problems("test: push\nforces: [{force_n: 214}]\ndurations_ms: [500]\nmax_impulse_ns: 100\n")
    assert "107.0 N·s exceeds the safety limit" in message


def test_yaml_syntax_error_names_line():
    with pytest.raises(ValidationError, match=r"bad.yaml:3: YAML syntax error"):
        parse_protocol("test: push\nforces: [{force_n: 79}]\ndurations_ms: [200\n", "bad.yaml")


def test_unknown_test_kind():
    message, _ = _problems("test: jump\n")
    assert "bad.yaml:1: test: expected one of push, rotation, velocity, energy" in message


def test_newer_schema_is_refused():
    message, _ = _problems("schema_version: 99\ntest: rotation\n")
    assert "newer than this sawbench" in message


def test_escalation_needs_ascending_order():
    message, _ = _problems("test: push\nforces: [{force_n: 79}]\ndurations_ms: [200]\n"
                           "stop_rule: escalation\norder: random\n")
    assert "escalation" in message


def test_hash_ignores_formatting_but_not_content():
    a = parse_protocol("test: push\nforces: [{force_n: 79}]\ndurations_ms: [200]\n")
    b = parse_protocol("# comment\ntest:   push\ndurations_ms: [200.0]\nforces:\n  - force_n: 79\n")
    c = parse_protocol("test: push\nforces: [{force_n: 80}]\ndurations_ms: [200]\n")
    assert protocol_hash(a) == protocol_hash(b) != protocol_hash(c)


def test_json_schema_covers_every_kind():
    schema = protocol_json_schema()
    text = json.dumps(schema)
    for field in ("force_n", "mass_kg", "durations_ms", "omega_rad_s", "circle_diameter_m", "work_definition"):
        assert field in text
    assert schema["discriminator"]["propertyName"] == "test" or "oneOf" in schema


# -- settle_s: one field, one meaning (schema 2) ---------------------------------------------

@pytest.mark.parametrize("test, extra", [
    ("push", "forces: [{force_n: 79}]\ndurations_ms: [200]\n"),
    ("rotation", ""), ("velocity", ""), ("energy", ""),
])
def test_every_protocol_has_its_own_settle_s_and_sim_has_none(test, extra):
    p = parse_protocol(f"test: {test}\n{extra}settle_s: 1.25\n")
    assert p.settle_s == 1.25
    assert p.schema_version == 2
    assert "settle_s" not in p.sim.model_dump()


@pytest.mark.parametrize("name, settle", [("push", 3.0), ("rotation", 2.0), ("velocity", 2.0), ("energy", 2.0)])
def test_shipped_protocols_are_current_and_keep_their_standing_time(name, settle):
    # 2.0 s is what the simulation stood before rotations and walks in schema 1 (sim.settle_s).
    p = load_protocol(PROTOCOLS / f"{name}.yaml")
    assert p.schema_version == 2 and p.settle_s == settle
    assert "sim:\n  settle_s" not in (PROTOCOLS / f"{name}.yaml").read_text()


def test_current_protocol_with_the_removed_sim_settle_s_names_its_line_and_the_new_field():
    message, _ = _problems("test: rotation\nsim:\n  init_qpos_noise: 0.0\n  settle_s: 1.0\n")
    assert message.startswith("bad.yaml:4: sim.settle_s: removed in protocol schema 2")
    assert "the protocol's own `settle_s`" in message and "schema_version: 1" in message


def test_schema_1_rotation_and_walks_take_sim_settle_s_as_their_settle_s():
    for test in ("rotation", "velocity", "energy"):
        p = parse_protocol(f"schema_version: 1\ntest: {test}\nsim: {{settle_s: 0.75, init_qpos_noise: 0.01}}\n")
        assert (p.schema_version, p.settle_s, p.sim.init_qpos_noise) == (2, 0.75, 0.01)
        # Without sim.settle_s, schema 1 stood for its default, 2 s.
        assert parse_protocol(f"schema_version: 1\ntest: {test}\n").settle_s == 2.0


def test_schema_1_push_keeps_its_settle_s_and_drops_the_unread_sim_settle_s():
    p = parse_protocol("schema_version: 1\ntest: push\nforces: [{force_n: 79}]\ndurations_ms: [200]\n"
                       "settle_s: 4.0\nsim: {settle_s: 2.0, push_onset_jitter_s: 0.1}\n")
    assert (p.schema_version, p.settle_s, p.sim.push_onset_jitter_s) == (2, 4.0, 0.1)
    default = parse_protocol("schema_version: 1\ntest: push\nforces: [{force_n: 79}]\ndurations_ms: [200]\n")
    assert default.settle_s == 3.0


def test_upgraded_protocol_hashes_like_the_same_protocol_written_in_schema_2():
    old = parse_protocol("schema_version: 1\ntest: velocity\nsim: {settle_s: 1.5}\n")
    new = parse_protocol("schema_version: 2\ntest: velocity\nsettle_s: 1.5\n")
    assert protocol_hash(old) == protocol_hash(new)


@pytest.mark.parametrize("version", [0, -1, "2", True])
def test_schema_version_that_is_not_one_is_refused(version):
    message, _ = _problems(f"schema_version: {json.dumps(version)}\ntest: rotation\n")
    assert "schema_version" in message


def test_sheets_state_the_settle_time_of_every_test():
    from sawbench.campaign.sheets import sheet_layout
    for test, text in [("push", "forces: [{force_n: 79}]\ndurations_ms: [200]\n"), ("rotation", ""), ("velocity", "")]:
        p = parse_protocol(f"test: {test}\n{text}settle_s: 1.75\n")
        assert "Command stand; wait 1.75 s;" in sheet_layout(test, p, energy=False)["procedure"]


def test_campaign_planned_under_schema_1_still_loads_with_its_recorded_hash(tmp_path):
    import yaml

    from sawbench.campaign import load_campaign, plan_campaign
    (tmp_path / "r.yaml").write_text("test: rotation\ndurations_s: [1]\ntrials: 1\nsettle_s: 1.5\n")
    folder = plan_campaign([tmp_path / "r.yaml"], ["a"], tmp_path / "c").path
    meta = yaml.safe_load((folder / "campaign.yaml").read_text())
    resolved = meta["protocols"][0]["resolved"]      # written back as schema 1 would have had it
    resolved["schema_version"] = 1
    resolved["sim"]["settle_s"] = resolved.pop("settle_s")
    from sawbench.campaign.integrity import resolved_hash
    old_hash = resolved_hash(resolved)               # the hash plan gave that definition then
    meta["protocols"][0]["hash"] = old_hash
    (folder / "campaign.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    campaign = load_campaign(folder)
    assert campaign.protocols["rotation"].settle_s == 1.5
    assert campaign.protocol_hashes["rotation"] == old_hash != resolved_hash(
        campaign.protocols["rotation"].model_dump(mode="json"))  # kept, not that of the upgraded protocol
