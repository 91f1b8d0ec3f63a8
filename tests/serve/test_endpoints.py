"""Every endpoint of ``sawbench serve``, through the ASGI test client."""
from __future__ import annotations

import json

import pytest
from bs4 import BeautifulSoup

from sawbench.campaign import load_campaign
from sawbench.records import Store, record_trial

from .conftest import csrf_of

T1, T2, T3 = (f"push-a-+x-79N-200ms-r{i}" for i in (1, 2, 3))
Y100 = "push-a--y-100N-200ms-r1"


def soup(r):
    return BeautifulSoup(r.text, "html.parser")


def table(r, table_id):
    rows = soup(r).select(f"#{table_id} tbody tr")
    return [[td.get_text(strip=True) for td in tr.find_all("td")] for tr in rows]


def post(client, tid, data, page=None):
    """Submit the trial form the way a browser does: CSRF and version taken from the page."""
    page = page or client.get(f"/trial/{tid}")
    form = soup(page).select_one("#outcome-form")
    version = form.select_one("input[name=version]")["value"]
    return client.post(f"/trial/{tid}", data={"csrf": csrf_of(page.text), "version": version, **data},
                       follow_redirects=False)


def stored(campaign_dir, tid):
    with Store.open(campaign_dir) as st:
        return st.history(tid)


def test_overview_progress_and_success_rates(push_campaign, client_for):
    c = load_campaign(push_campaign)
    record_trial(c, T1, {"fell": "no"})
    record_trial(c, T2, {"fell": "yes"})  # the stop rule marks r3 not run
    r = client_for(push_campaign).get("/")
    assert r.status_code == 200
    progress = table(r, "progress")
    # test, controller, done, pending, not run, aborted, invalid, total, falls
    assert progress == [["push", "a", "2", "9", "1", "0", "0", "12", "1"]]
    assert table(r, "push-rates") == [["a", "+x", "1 / 2", "50 %"]]
    assert soup(r).select_one("#go-next").get_text().endswith("push-a-+x-100N-200ms-r1")
    assert [a["href"] for a in soup(r).select(".sheets a")] == ["/sheets/push-a.html"]


def test_next_is_the_first_pending_trial_in_schedule_order(push_campaign, client_for):
    client = client_for(push_campaign)
    r = client.get("/next", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/trial/push-a-%2Bx-79N-200ms-r1"
    c = load_campaign(push_campaign)
    record_trial(c, T1, {"fell": "no"})
    assert client.get("/next", follow_redirects=False).headers["location"].endswith("%2Bx-79N-200ms-r2")
    for row in c.schedule:
        if row.trial_id != T1:
            record_trial(c, row.trial_id, {"status": "invalid"})  # aborted ones would be offered again
    r = client.get("/next", follow_redirects=False)
    assert r.status_code == 200 and "All trials recorded" in r.text


def test_trial_page_shows_the_settings_large(push_campaign, client_for):
    r = client_for(push_campaign).get(f"/trial/{Y100}")
    assert r.status_code == 200
    s = soup(r)
    settings = {dt.get_text(): dd.get_text() for dt, dd in zip(s.select("#settings dt"), s.select("#settings dd"))}
    kg = 100 / 9.80665  # the weight that pulls with 100 N
    assert settings == {"Direction to rig": "-y (pull to its right)",
                        "Weight to hang": f"hang {kg:.2f} kg (100.0 N)", "Duration on device": "set 200 ms",
                        "Impulse": "20.0 N·s"}
    assert "stop testing an impulse at its first failure" in s.select_one("#stop-rule").get_text().lower()
    names = [i["name"] for i in s.select("#outcome-form [name]")]
    # the outcome and the status first (on the first screen), then the optional inputs
    assert names == ["csrf", "version", "submission_id", "fell", "fell", "steps_taken", "status", "status", "status",
                     "measured_force_n", "measured_duration_ms", "operator", "notes"]
    assert [i["value"] for i in s.select("#field-status input")] == ["done", "aborted", "invalid"]
    assert s.select_one("#f-status-done").has_attr("checked")
    # the stop rule for this trial, stated before the outcome: r1 of three repeats leaves two
    assert " ".join(s.select_one("#stop-rule-here").get_text().split()) == (
        "Stop rule: If it falls, the 2 remaining repeats of this impulse are not run.")
    assert s.select_one("input[name=version]")["value"] == "0"
    assert s.select_one("#f-reason") is None  # no record yet: not a correction


def test_record_through_the_form(push_campaign, client_for):
    client = client_for(push_campaign)
    r = post(client, T1, {"fell": "no", "steps_taken": "2", "operator": "Ana", "notes": "clean"})
    assert r.status_code == 303 and r.headers["location"].startswith("/next?done=")
    (rec,) = stored(push_campaign, T1)
    assert (rec.fell, rec.steps_taken, rec.operator, rec.notes, rec.status, rec.version) == (
        False, 2, "Ana", "clean", "done", 1)
    page = client.get(r.headers["location"])  # -> next trial, with the confirmation
    assert page.url.path == f"/trial/{T2}"
    flash = " ".join(soup(page).select_one("#flash").get_text().split())
    assert "Recorded push-a-+x-79N-200ms-r1 (version 1, done)" in flash
    assert soup(page).select_one("#f-operator")["value"] == "Ana"  # remembered for the next trial


def test_validation_error_next_to_its_field_and_nothing_stored(push_campaign, client_for):
    client = client_for(push_campaign)
    r = post(client, T1, {"fell": "no", "steps_taken": "2.5"})
    assert r.status_code == 422
    s = soup(r)
    assert "whole number" in s.select_one("#field-steps_taken .error").get_text()
    assert s.select_one("#f-steps_taken")["value"] == "2.5"  # what was typed is kept
    assert s.select_one("#field-fell input[value=no]").has_attr("checked")
    assert s.select_one("#field-fell .error") is None
    assert stored(push_campaign, T1) == []
    r = post(client, T1, {"steps_taken": "1"})  # no outcome for a done trial
    s = soup(r)
    text = s.select_one("#field-fell .error").get_text()
    assert r.status_code == 422 and text.startswith("“Did it fall?” needs an answer: the trial was done")
    assert "needs fell" not in s.get_text() and "record:" not in s.get_text()  # the form's words, not the model's
    # the summary at the top names the field by its label and links to it; the field gets the focus
    (item,) = s.select("#error-summary li")
    assert item.select_one("a")["href"] == "#field-fell" and item.get_text().startswith("Did it fall?: needs an answer")
    assert s.select_one("#f-fell-yes").has_attr("autofocus")


def test_suspicious_value_needs_confirmation(push_campaign, client_for):
    client = client_for(push_campaign)
    r = post(client, T1, {"fell": "no", "measured_duration_ms": "0.2"})
    assert r.status_code == 422
    s = soup(r)
    assert "looks like seconds" in s.select_one("#field-measured_duration_ms .error").get_text()
    assert s.select_one("input[name=allow_suspicious]") is not None
    r = post(client, T1, {"fell": "no", "measured_duration_ms": "0.2", "allow_suspicious": "1"}, page=r)
    assert r.status_code == 303
    (rec,) = stored(push_campaign, T1)
    assert rec.measured_duration_ms == 0.2 and "suspicious: measured_duration_ms 0.2 looks like seconds" in rec.notes


def test_stop_rule_applied_as_in_the_cli(push_campaign, client_for):
    client = client_for(push_campaign)
    r = post(client, T1, {"fell": "yes"})
    page = client.get(r.headers["location"])
    assert page.url.path == "/trial/push-a-%2Bx-100N-200ms-r1".replace("%2B", "+")
    skipped = [" ".join(li.get_text().split()) for li in soup(page).select("#skipped li")]
    assert skipped == [f"{t} (stop rule first_failure: {T1} fell)" for t in (T2, T3)]
    for t in (T2, T3):
        (rec,) = stored(push_campaign, t)
        assert rec.status == "not_run"


def test_correction_needs_a_reason_and_keeps_history(push_campaign, client_for):
    client = client_for(push_campaign)
    record_trial(load_campaign(push_campaign), T1, {"fell": "no", "steps_taken": "1"})
    page = client.get(f"/trial/{T1}")
    s = soup(page)
    assert s.select_one("input[name=version]")["value"] == "1"
    assert s.select_one("#field-fell input[value=no]").has_attr("checked")  # prefilled from the record
    assert s.select_one("#f-steps_taken")["value"] == "1"
    r = post(client, T1, {"fell": "yes"}, page=page)
    assert r.status_code == 422 and "“Reason for the correction”" in soup(r).select_one("#field-reason .error").get_text()
    assert soup(r).select_one("#f-reason").has_attr("autofocus")
    assert len(stored(push_campaign, T1)) == 1
    r = post(client, T1, {"fell": "yes", "reason": "video shows a fall"}, page=page)
    assert r.status_code == 303
    v1, v2 = stored(push_campaign, T1)
    assert (v1.fell, v2.fell, v2.version, v2.reason) == (False, True, 2, "video shows a fall")
    h = client.get(f"/trial/{T1}/history")
    versions = soup(h).select(".version")
    assert len(versions) == 2 and "video shows a fall" in versions[1].get_text()


def test_conflict_shows_what_was_recorded(push_campaign, client_for):
    client = client_for(push_campaign)
    page = client.get(f"/trial/{T1}")  # the form is opened (version 0) ...
    record_trial(load_campaign(push_campaign), T1, {"fell": "yes", "steps_taken": "4"}, operator="Bo")  # ... elsewhere
    r = post(client, T1, {"fell": "no"}, page=page)
    assert r.status_code == 409
    s = soup(r)
    rec = {dt.get_text(): dd.get_text() for dt, dd in zip(s.select("#conflict-record dt"),
                                                          s.select("#conflict-record dd"))}
    # under the form's labels, as people read them
    assert (rec["Did it fall?"], rec["Steps taken"], rec["Operator"], rec["Version"]) == ("yes", "4", "Bo", "1")
    assert "Did it fall?" in s.select_one("#conflict-submitted").get_text()
    assert s.select_one("input[name=version]")["value"] == "1"  # a correction of what is there now
    (only,) = stored(push_campaign, T1)
    assert only.fell is True  # nothing overwritten


def test_state_endpoint(push_campaign, client_for):
    client = client_for(push_campaign)
    assert client.get(f"/trial/{T1}/state").json() == {"trial_id": T1, "version": 0, "status": "pending"}
    record_trial(load_campaign(push_campaign), T1, {"fell": "yes"})
    assert client.get(f"/trial/{T1}/state").json() == {"trial_id": T1, "version": 1, "status": "done"}
    assert client.get(f"/trial/{T2}/state").json()["status"] == "not_run"


def test_trials_list(push_campaign, client_for):
    record_trial(load_campaign(push_campaign), T1, {"fell": "yes"})
    rows = table(client_for(push_campaign).get("/trials"), "trials")
    assert len(rows) == 12 and [r[0] for r in rows] == [str(i) for i in range(1, 13)]
    assert rows[0][1:4] == [T1, "done", "1"] and rows[1][2] == "not run" and rows[3][2] == "pending"


def _ids_of(s):
    return [tr["data-trial-id"] for tr in s.select("table.trials tbody tr")]


def test_sheets_only_the_listed_files(push_campaign, client_for):
    client = client_for(push_campaign)
    r = client.get("/sheets")
    assert [a.get_text() for a in soup(r).select("#sheets a")] == ["push-a.html"]
    r = client.get("/sheets/push-a.html")  # drawn afresh, with a QR code per page for this address
    written = BeautifulSoup((push_campaign / "sheets" / "push-a.html").read_text(), "html.parser")
    assert r.status_code == 200 and _ids_of(soup(r)) == _ids_of(written)
    assert len(soup(r).select("section.page .qr svg")) == len(written.select("section.page")) > 0
    for bad in ("campaign.yaml", "..%2Fcampaign.yaml", "..%2F..%2Fetc%2Fpasswd", "%2Fetc%2Fpasswd", "push-b.html"):
        assert client.get(f"/sheets/{bad}").status_code == 404, bad


def test_static_files(push_campaign, client_for):
    client = client_for(push_campaign)
    assert client.get("/static/serve.css").headers["content-type"].startswith("text/css")
    for name in ("serve.js", "entry.js", "db.js"):
        r = client.get(f"/static/{name}")
        assert r.headers["content-type"].startswith("text/javascript") and "use strict" in r.text
    assert "fetch(" in client.get("/static/db.js").text
    sw = client.get("/sw.js")  # at the root, so that it controls every page
    assert sw.headers["content-type"].startswith("text/javascript") and "__SHELL_VERSION__" not in sw.text
    assert client.get("/static/app.py").status_code == 404 and client.get("/static/sw.js").status_code == 404


@pytest.mark.parametrize("path", ["/trial/nope", "/trial/nope/history", "/trial/nope/state", "/nowhere"])
def test_unknown_paths_are_404(push_campaign, client_for, path):
    assert client_for(push_campaign).get(path).status_code == 404


def test_post_unknown_trial_and_broken_forms(push_campaign, client_for):
    client = client_for(push_campaign)
    page = client.get(f"/trial/{T1}")
    token = csrf_of(page.text)
    assert client.post("/trial/nope", data={"csrf": token, "version": "0", "fell": "no"}).status_code == 404
    assert client.post(f"/trial/{T1}", data={"csrf": token, "version": "x", "fell": "no"}).status_code == 400
    assert client.post(f"/trial/{T1}", data={"csrf": token, "fell": "no"}).status_code == 400
    assert client.post(f"/trial/{T1}", data={"version": "0", "fell": "no"}).status_code == 403
    assert stored(push_campaign, T1) == []


def test_rotation_form_in_a_mixed_campaign(mixed_campaign, client_for):
    client = client_for(mixed_campaign)
    c = load_campaign(mixed_campaign)
    tid = next(r.trial_id for r in c.schedule if r.test == "rotation" and r.controller == "b")
    page = client.get(f"/trial/{tid}")
    assert [i["name"] for i in soup(page).select("#outcome-form input[type=text]")][:3] == [
        "actual_rotation_deg", "angle_error_deg", "drift_m"]
    r = post(client, tid, {"actual_rotation_deg": "150", "drift_m": "0,05"}, page=page)  # decimal comma accepted
    assert r.status_code == 303
    (rec,) = stored(mixed_campaign, tid)
    commanded = 0.5 * 5 * 180 / 3.141592653589793
    assert rec.angle_error_deg == pytest.approx(150 - commanded, abs=1e-3) and rec.drift_m == 0.05
    means = table(client.get("/"), "means")
    assert [m[:4] for m in means] == [["rotation", "b", "angle_error_deg", "1"], ["rotation", "b", "drift_m", "1"]]


def test_json_state_is_json(push_campaign, client_for):
    r = client_for(push_campaign).get(f"/trial/{T1}/state")
    assert r.headers["content-type"] == "application/json" and json.loads(r.text)["version"] == 0


@pytest.mark.parametrize("reason", ["", "re-measured"])
def test_conflict_in_the_instant_between_check_and_write(push_campaign, client_for, monkeypatch, reason):
    """Another writer gets in after the form's version check: the store's own check reports it."""
    import sawbench.serve.entry as serve_app
    real = serve_app.record_trial

    def other_writer_first(campaign, trial_id, values, **kw):
        real(campaign, trial_id, {"fell": "yes"}, operator="Bo")  # lands just before our write
        return real(campaign, trial_id, values, **kw)

    client = client_for(push_campaign)
    page = client.get(f"/trial/{T1}")
    monkeypatch.setattr(serve_app, "record_trial", other_writer_first)
    r = post(client, T1, {"fell": "no", "reason": reason}, page=page)
    assert r.status_code == 409 and soup(r).select_one("#conflict") is not None
    (only,) = stored(push_campaign, T1)
    assert only.fell is True and only.operator == "Bo"


@pytest.mark.parametrize("reason", ["", "re-measured"])
def test_the_same_submission_stored_in_the_instant_between_check_and_write(push_campaign, client_for,
                                                                            monkeypatch, reason):
    """Two identical POSTs at once (a retry racing the first): the first stores after the
    second's check. Without a reason the second's own write fails as a correction with no
    reason, with one it meets the newer version; either way it answers as the first did,
    never "recorded meanwhile" about its own entry."""
    import sawbench.serve.entry as serve_app
    real = serve_app.record_trial

    def twin_first(campaign, trial_id, values, **kw):
        real(campaign, trial_id, values, **kw)  # the twin request lands just before this one's write
        return real(campaign, trial_id, values, **kw)

    client = client_for(push_campaign)
    page = client.get(f"/trial/{T1}")
    sid = soup(page).select_one("input[name=submission_id]")["value"]
    monkeypatch.setattr(serve_app, "record_trial", twin_first)
    r = post(client, T1, {"fell": "no", "steps_taken": "2", "reason": reason, "submission_id": sid}, page=page)
    assert r.status_code == 303 and r.headers["location"] == f"/next?done={sid}"
    (only,) = stored(push_campaign, T1)
    assert (only.version, only.steps_taken) == (1, 2)
