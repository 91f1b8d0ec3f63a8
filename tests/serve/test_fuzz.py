"""Property tests of the form endpoints: the form accepts exactly what ``record`` accepts, and
no input, however malformed, makes the app fail (5xx) or corrupts the store."""
from __future__ import annotations

import tempfile
from pathlib import Path
from urllib.parse import quote

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from sawbench.campaign import load_campaign
from sawbench.errors import ValidationError
from sawbench.records import Store, record_trial

from .conftest import copy_campaign, csrf_of

FIELDS = ["fell", "steps_taken", "measured_force_n", "measured_duration_ms", "status", "notes", "operator"]
INTERESTING = ["yes", "no", "YES", " no ", "true", "false", "1", "0", "fell", "stood", "maybe", "", " ", "2", "2.5",
               "-1", "101", "100", "1e3", "5000", "5001", "nan", "inf", "-inf", "0,5", "0.2", "9", "200", "1e400",
               "done", "aborted", "invalid", "not_run", "DONE", "skipped", "0x10", "½", "٣"]
text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=40)
value = st.one_of(st.sampled_from(INTERESTING), text)


def _num(lo, hi):
    return st.one_of(st.floats(lo, hi).map(lambda x: f"{x:g}"), st.integers(int(lo), int(hi)).map(str))


#: Per field: mostly values a person might type (valid or near misses), sometimes anything.
PLAUSIBLE = {
    "fell": st.sampled_from(["yes", "no", "Yes", " no", "true", "false", "1", "0", "fell", "stood", "y", "n"]),
    "steps_taken": st.one_of(st.integers(-2, 110).map(str), st.sampled_from(["2.5", "3.0", "1e1"])),
    "measured_force_n": _num(-10, 5100),
    "measured_duration_ms": _num(-1, 10100),
    "status": st.sampled_from(["done", "aborted", "invalid", "not_run", "Done", "skipped"]),
    "notes": text,
    "operator": text,
}
_typed = st.fixed_dictionaries({"fell": PLAUSIBLE["fell"]},
                               optional={k: st.one_of(v, v, v, v, v, value) for k, v in PLAUSIBLE.items() if k != "fell"})
outcome = st.one_of(
    _typed, _typed, _typed,
    st.fixed_dictionaries({}, optional={k: st.one_of(v, value) for k, v in PLAUSIBLE.items()}),
    st.dictionaries(st.one_of(st.sampled_from(FIELDS), st.sampled_from(["drift_m", "distance_m", "foo"])),
                    value, max_size=6),
)
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _client(campaign_dir):
    from fastapi.testclient import TestClient

    from sawbench.serve import create_app
    return TestClient(create_app(campaign_dir, require_token=False))


def _comparable(records):
    return [r.model_dump(exclude={"recorded_at"}) for r in records]


def _all_versions(campaign_dir):
    with Store.open(campaign_dir) as s:
        return {row.trial_id: s.history(row.trial_id) for row in load_campaign(campaign_dir).schedule}


@SETTINGS
@given(values=outcome, allow=st.booleans(), trial_index=st.integers(0, 11), first=st.sampled_from(
    [None, {"fell": "no"}, {"fell": "yes"}]), reason=st.sampled_from(["", "  ", "re-measured", "video shows a fall"]))
def test_form_accepts_and_refuses_exactly_what_record_accepts(_template_campaigns, values, allow, trial_index,
                                                              first, reason):
    template = _template_campaigns["push"]
    tid = load_campaign(template).schedule[trial_index].trial_id
    with tempfile.TemporaryDirectory() as tmp:
        via_form, via_cli = copy_campaign(template, Path(tmp) / "f"), copy_campaign(template, Path(tmp) / "c")
        if first is not None:  # an existing record: the entry is a correction
            for d in (via_form, via_cli):
                record_trial(load_campaign(d), tid, first)
        client = _client(via_form)
        page = client.get(f"/trial/{tid}")
        version = "1" if first is not None else "0"
        data = {**values, "csrf": csrf_of(page.text), "version": version, "reason": reason}
        if allow:
            data["allow_suspicious"] = "1"
        r = client.post(f"/trial/{tid}", data=data, follow_redirects=False)
        client.close()
        try:
            record_trial(load_campaign(via_cli), tid, values, reason=reason or None, allow_suspicious=allow)
            cli_ok = True
        except ValidationError:
            cli_ok = False
        event(f"status {r.status_code}")
        assert r.status_code == (303 if cli_ok else 422), (values, r.status_code, r.text[-600:])
        form_store, cli_store = _all_versions(via_form), _all_versions(via_cli)
        assert {t: _comparable(v) for t, v in form_store.items()} == {t: _comparable(v) for t, v in cli_store.items()}


@pytest.fixture(scope="module")
def fuzz_target(tmp_path_factory, _template_campaigns):
    d = copy_campaign(_template_campaigns["push"], tmp_path_factory.mktemp("fuzz") / "c")
    client = _client(d)
    yield d, client
    client.close()


trial_path = st.one_of(st.sampled_from(["push-a-+x-79N-200ms-r1", "push-a-+x-79N-200ms-r2", "push-a--y-100N-200ms-r3"]),
                       text)
form_key = st.one_of(st.sampled_from(FIELDS + ["csrf", "version", "reason", "allow_suspicious"]), text)
form_value = st.one_of(value, st.sampled_from(["0", "1", "2", "-1", "x", "99999999999999999999"]),
                       st.text(max_size=3000, alphabet=st.characters(blacklist_categories=("Cs",))))


@SETTINGS
@given(tid=trial_path, form=st.dictionaries(form_key, form_value, max_size=12), with_csrf=st.booleans(),
       version=st.sampled_from([None, "0", "1", "2", "-3", "zz", ""]))
def test_no_form_input_makes_a_server_error(fuzz_target, tid, form, with_csrf, version):
    campaign_dir, client = fuzz_target
    data = dict(form)
    if with_csrf:
        data["csrf"] = csrf_of(client.get("/trial/push-a-+x-79N-200ms-r1").text)
    if version is not None:
        data["version"] = version
    r = client.post(f"/trial/{quote(tid, safe='')}", data=data, follow_redirects=False)
    event(f"status {r.status_code}")
    assert r.status_code < 500
    assert r.status_code in (303, 400, 403, 404, 409, 413, 422)
    _check_store(campaign_dir)


@SETTINGS
@given(body=st.binary(max_size=4000), content_type=st.sampled_from([
    "application/x-www-form-urlencoded", "multipart/form-data; boundary=xyz", "multipart/form-data",
    "application/json", "text/plain", "multipart/form-data; boundary=", ""]))
def test_no_raw_body_makes_a_server_error(fuzz_target, body, content_type):
    campaign_dir, client = fuzz_target
    headers = {"content-type": content_type} if content_type else {}
    r = client.post("/trial/push-a-+x-79N-200ms-r1", content=body, headers=headers)
    assert r.status_code < 500
    _check_store(campaign_dir)


def test_multipart_files_are_refused(fuzz_target):
    campaign_dir, client = fuzz_target
    page = client.get("/trial/push-a-+x-79N-200ms-r1")
    r = client.post("/trial/push-a-+x-79N-200ms-r1", data={"csrf": csrf_of(page.text), "version": "0"},
                    files={"fell": ("x.txt", b"yes")})
    assert r.status_code == 400 and "Only a motor log" in r.text
    # a log is the one file a form takes, and only a walk that measures energy takes one
    r = client.post("/trial/push-a-+x-79N-200ms-r1", data={"csrf": csrf_of(page.text), "version": "0", "fell": "no"},
                    files={"log": ("walk.csv", b"time_s,m.torque_nm,m.velocity_rad_s\n0,1,1\n1,1,1\n")})
    assert r.status_code == 422 and "energy is measured on walks" in r.text
    with Store.open(campaign_dir) as s:
        assert s.count() == 0


@SETTINGS
@given(prefix=st.sampled_from(["/trial/", "/sheets/", "/static/", "/", "/trial/push-a-+x-79N-200ms-r1/"]),
       segment=text, query=st.dictionaries(st.sampled_from(["done", "token", "x"]), text, max_size=3))
def test_no_url_makes_a_server_error(fuzz_target, prefix, segment, query):
    _, client = fuzz_target
    r = client.get(prefix + quote(segment, safe=""), params=query, follow_redirects=False)
    assert r.status_code < 500


def _check_store(campaign_dir):
    """Every stored record parses and each trial's versions run 1, 2, ... without gaps."""
    with Store.open(campaign_dir) as s:
        total = 0
        for row in load_campaign(campaign_dir).schedule:
            versions = [r.version for r in s.history(row.trial_id)]
            assert versions == list(range(1, len(versions) + 1))
            total += len(versions)
        assert total == s.count()
