"""Navigation, submission ids, the saved secrets and the QR code, through the ASGI test client.

Expected orders and counts are worked out by hand from the small campaigns of conftest.py
(push: +x then -y, 79 N then 100 N, three repeats each, controller a then b per condition).
"""
from __future__ import annotations

import json
import os
import stat
from urllib.parse import quote

import pytest
from bs4 import BeautifulSoup

from sawbench.campaign import load_campaign, plan_campaign
from sawbench.errors import CampaignError
from sawbench.records import Store, record_trial
from sawbench.serve.navigation import PER_PAGE, filter_trials, run_queue
from sawbench.serve.secrets_file import SECRETS_FILE, load_secrets

from .conftest import csrf_of
from .qrread import decode, svg_modules

T1, T2, T3 = (f"push-a-+x-79N-200ms-r{i}" for i in (1, 2, 3))


def soup(r):
    return BeautifulSoup(r.text, "html.parser")


def form_of(page) -> dict[str, str]:
    """The hidden fields of a page's trial form, as a browser would send them."""
    f = soup(page).select_one("#outcome-form")
    return {i["name"]: i["value"] for i in f.select("input[type=hidden]")}


def submit(client, tid, data, page=None):
    page = page or client.get(f"/trial/{tid}")
    return client.post(f"/trial/{tid}", data={**form_of(page), **data}, follow_redirects=False)


def versions(campaign, tid):
    with Store.open(campaign) as st:
        return st.history(tid)


def order_of(campaign) -> list[str]:
    return [t.trial_id for t in sorted(load_campaign(campaign).schedule, key=lambda t: t.order)]


# ---------------------------------------------------------------- submission ids
def test_a_repeated_submission_records_once_and_answers_as_the_first(push_campaign, client_for):
    client = client_for(push_campaign)
    page = client.get(f"/trial/{T1}")
    sid = form_of(page)["submission_id"]
    first = submit(client, T1, {"fell": "yes"}, page=page)  # a fall: two not-run records come with it
    again = submit(client, T1, {"fell": "yes"}, page=page)
    assert first.status_code == again.status_code == 303
    assert first.headers["location"] == again.headers["location"] == f"/next?done={sid}"
    with Store.open(push_campaign) as st:
        assert st.count() == 3
        sub = st.submission(sid)
    assert (sub.trial_id, sub.version, sub.stored) == (T1, 1, [(T1, 1), (T2, 1), (T3, 1)])
    # the confirmation is read back from the store: the same for both answers, after a restart too
    fresh = client_for(push_campaign)
    shown = fresh.get(f"/next?done={sid}")
    assert " ".join(soup(shown).select_one("#flash").get_text().split()).startswith(f"Recorded {T1} (version 1, done)")
    assert [li.b.get_text() for li in soup(shown).select("#skipped li")] == [T2, T3]
    # another form of the same trial (a new id) is a conflict, not a second version
    r = submit(client, T1, {"fell": "no", "submission_id": "another-form-1"}, page=page)
    assert r.status_code == 409 and "Recorded by someone else" in r.text
    assert len(versions(push_campaign, T1)) == 1


def test_a_malformed_submission_id_is_refused(push_campaign, client_for):
    client = client_for(push_campaign)
    r = submit(client, T1, {"fell": "no", "submission_id": "x" * 3})
    assert r.status_code == 400 and "submission id" in soup(r).select_one("#message").get_text()
    assert versions(push_campaign, T1) == []


def test_an_old_store_without_the_submissions_table_reads_as_none(push_campaign):
    with Store.open(push_campaign) as st:
        assert st.submission("abcdefgh12") is None  # the table is made by the first identified write
    record_trial(load_campaign(push_campaign), T1, {"fell": "no"}, submission_id="abcdefgh12")
    with Store.open(push_campaign) as st:
        assert st.submission("abcdefgh12").stored == [(T1, 1)]
        assert st.submission("abcdefgh13") is None


# ---------------------------------------------------------------- next trial and its scope
def test_next_can_be_scoped_to_a_test_and_a_controller_and_remembers_it(mixed_campaign, client_for):
    client = client_for(mixed_campaign)
    r = client.get("/next?test=rotation&controller=b", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/trial/rotation-b-0.5rads-5s-r1"
    page = client.get(r.headers["location"])
    assert "rotation trials, controller b" in soup(page).select_one("#nav-next").get_text()
    done = submit(client, "rotation-b-0.5rads-5s-r1", {"angle_error_deg": "2", "drift_m": "0.02"}, page=page)
    nxt = client.get(done.headers["location"], follow_redirects=False)  # the save leads on within the scope
    assert nxt.headers["location"].startswith("/trial/rotation-b-0.5rads-5s-r2?done=")
    assert client.get("/next", follow_redirects=False).headers["location"] == "/trial/rotation-b-0.5rads-5s-r2"
    record_trial(load_campaign(mixed_campaign), "rotation-b-0.5rads-5s-r2", {"angle_error_deg": "-1", "drift_m": "0.01"})
    last = client.get("/next")
    assert last.status_code == 200 and "rotation trials, controller b has a record" in last.text
    # the scope cleared: the whole campaign again, from its first trial
    r = client.get("/next?test=&controller=", follow_redirects=False)
    assert r.headers["location"] == "/trial/push-a-%2Bx-79N-200ms-r1"
    # a test or controller the campaign does not have is ignored
    assert client.get("/next?test=energy&controller=zz", follow_redirects=False).headers["location"] == \
        "/trial/push-a-%2Bx-79N-200ms-r1"


def test_an_aborted_trial_is_offered_again_at_the_end_of_its_condition(push_campaign):
    c = load_campaign(push_campaign)
    record_trial(c, T2, {"status": "aborted"})
    with Store.open(push_campaign) as st:
        queue = [t.trial_id for t in run_queue(c, st.current_states())]
    # r1, r3 of the condition, then the aborted r2 again, then the rest in schedule order
    rest = [t for t in order_of(push_campaign) if t not in (T1, T2, T3)]
    assert queue == [T1, T3, T2] + rest
    # a fall ends the condition (first-failure stop rule): no re-run of the aborted trial
    record_trial(c, T1, {"fell": "no"})
    record_trial(c, T3, {"fell": "yes"})
    with Store.open(push_campaign) as st:
        assert [t.trial_id for t in run_queue(c, st.current_states())] == rest


def test_rerun_aborted_off_leaves_an_aborted_trial_aborted(tmp_path):
    (tmp_path / "rot.yaml").write_text("schema_version: 2\ntest: rotation\nname: rotation\ndurations_s: [5]\n"
                                       "trials: 2\nrerun_aborted: false\n")
    c = plan_campaign([tmp_path / "rot.yaml"], ["a"], tmp_path / "c")
    first, second = (t.trial_id for t in sorted(c.schedule, key=lambda t: t.order))
    record_trial(c, first, {"status": "aborted"})
    with Store.open(c.path) as st:
        assert [t.trial_id for t in run_queue(c, st.current_states())] == [second]


def test_the_rerun_form_is_a_correction_with_its_reason_filled_in(push_campaign, client_for):
    record_trial(load_campaign(push_campaign), T1, {"status": "aborted", "notes": "rope slipped"})
    client = client_for(push_campaign)
    page = client.get(f"/trial/{T1}")
    s = soup(page)
    assert s.select_one("#rerun-note") is not None and s.select_one("#f-reason")["value"] == "re-run after abort"
    assert s.select_one("#f-status-done").has_attr("checked") and s.select_one("#submit").get_text() == "Record outcome"
    assert submit(client, T1, {"fell": "no", "reason": "re-run after abort"}, page=page).status_code == 303
    assert [(r.version, r.status) for r in versions(push_campaign, T1)] == [(1, "aborted"), (2, "done")]


# ---------------------------------------------------------------- the trial page
def _banner(client, tid):
    b = soup(client.get(f"/trial/{tid}")).select_one("#controller-switch")
    return None if b is None or b.has_attr("hidden") else " ".join(b.get_text().split())


def test_the_banner_compares_with_what_was_recorded_last(mixed_campaign, client_for):
    """The field test's cases: a scope switch, a re-run, and a record made elsewhere all show the banner."""
    c = load_campaign(mixed_campaign)
    client = client_for(mixed_campaign)
    a1, a2, b1 = T1, T2, "push-b-+x-79N-200ms-r1"
    assert _banner(client, a1) is None  # nothing recorded anywhere yet: nothing to compare with
    assert submit(client, a1, {"fell": "no"}).status_code == 303  # scoped to a: one a trial recorded
    assert _banner(client, a2) is None  # same controller
    text = _banner(client, b1)  # the scope switched to b: the robot still runs a
    assert text.startswith("Controller change: now b") and f"Last recorded from this device: a ({a1})" in text
    # an aborted b trial re-run, then an a trial is next: the banner again
    record_trial(c, b1, {"status": "aborted"})
    assert submit(client, b1, {"fell": "no", "reason": "re-run after abort"}).status_code == 303
    text = _banner(client, a2)
    assert text.startswith("Controller change: now a") and f"from this device: b ({b1})" in text
    # another device (here the terminal) records an a trial: a b trial warns, naming it
    record_trial(c, a2, {"fell": "no"})
    text = _banner(client, "push-b-+x-79N-200ms-r2")
    assert "from this device" not in text and f"Last recorded in the campaign: a ({a2})" in text
    # the stop rule's not-run records are not what was on the robot: they do not count
    record_trial(c, "push-b-+x-79N-200ms-r2", {"fell": "yes"})
    assert _banner(client, "push-b-+x-79N-200ms-r3") is None


def test_the_stop_rule_is_stated_before_the_outcome(push_campaign, client_for):
    html = client_for(push_campaign).get(f"/trial/{T3}").text
    assert html.index('id="stop-rule-here"') < html.index('id="outcome-form"')
    assert "Last repeat of this impulse: a fall skips nothing more." in html


def test_undo_on_the_confirmation_is_a_correction_with_the_reason_filled_in(push_campaign, client_for):
    client = client_for(push_campaign)
    done = submit(client, T1, {"fell": "yes", "steps_taken": "2"})
    shown = client.get(done.headers["location"])
    undo = soup(shown).select_one("#undo")["href"]
    assert undo == "/trial/push-a-%2Bx-79N-200ms-r1?undo=1"
    page = client.get(undo)
    s = soup(page)
    assert s.select_one("#f-reason")["value"] == "undo of version 1: entered by mistake"
    assert s.select_one("#field-fell input[value=yes]").has_attr("checked")  # what was recorded, to change
    r = submit(client, T1, {"fell": "no", "steps_taken": "2", "reason": s.select_one("#f-reason")["value"]}, page=page)
    assert r.status_code == 303
    page = client.get(f"/trial/{T1}?undo=2")  # undo of a correction: the version before it is filled in
    assert soup(page).select_one("#field-fell input[value=yes]").has_attr("checked")
    assert soup(page).select_one("#f-reason")["value"] == "undo of version 2: entered by mistake"
    assert [(v.version, v.fell, v.reason) for v in versions(push_campaign, T1)] == [
        (1, True, None), (2, False, "undo of version 1: entered by mistake")]
    # an undo link of a version that is no longer current is an ordinary correction form
    assert soup(client.get(f"/trial/{T1}?undo=1")).select_one("#f-reason")["value"] == ""


# ---------------------------------------------------------------- the trial list
def test_filter_trials_pages_and_searches():
    rows = [{"trial_id": f"push-{c}-t{i:03d}", "test": "push", "controller": c, "status": "pending" if i % 3 else "done"}
            for c in "ab" for i in range(60)]
    page = filter_trials(rows, controller="b", status="pending")
    assert (page.matched, page.pages, len(page.rows)) == (40, 1, 40)
    page = filter_trials(rows, page=3)
    assert (page.matched, page.pages, page.page, len(page.rows)) == (120, 3, 3, 120 - 2 * PER_PAGE)
    assert page.rows[0]["trial_id"] == "push-b-t040"
    assert filter_trials(rows, page=99).page == 3 and filter_trials(rows, page=-4).page == 1
    assert [r["trial_id"] for r in filter_trials(rows, q="A-T05").rows].count("push-a-t050") == 1
    assert filter_trials(rows, q="A-T05").matched == 10
    assert filter_trials(rows, test="rotation").matched == 0 and filter_trials(rows, test="rotation").pages == 1


@pytest.fixture(scope="module")
def big_campaign(tmp_path_factory):
    """80 push trials: 4 directions x 2 forces x 5 repeats x 2 controllers."""
    root = tmp_path_factory.mktemp("big")
    (root / "push.yaml").write_text("schema_version: 2\ntest: push\nforces: [{force_n: 79}, {force_n: 100}]\n"
                                    "durations_ms: [200]\n")
    return plan_campaign([root / "push.yaml"], ["a", "b"], root / "c").path


def test_the_trial_list_filters_searches_and_pages(big_campaign, client_for):
    client = client_for(big_campaign)
    s = soup(client.get("/trials"))
    assert len(s.select("#trials tbody tr")) == PER_PAGE and "80 trial(s), page 1 of 2" in s.select_one("#matched").text
    nxt = s.select_one("#pages a[rel=next]")["href"]
    s2 = soup(client.get(nxt))
    assert len(s2.select("#trials tbody tr")) == 80 - PER_PAGE
    shown = [tr.select("td")[1].get_text() for tr in s.select("#trials tbody tr") + s2.select("#trials tbody tr")]
    assert shown == order_of(big_campaign)
    s = soup(client.get("/trials?controller=b&q=-Y-100N"))
    ids = [tr.select("td")[1].get_text() for tr in s.select("#trials tbody tr")]
    assert ids == [f"push-b--y-100N-200ms-r{i}" for i in range(1, 6)]
    assert s.select_one("select[name=controller] option[selected]")["value"] == "b"  # the filter stays shown
    record_trial(load_campaign(big_campaign), "push-a-+x-79N-200ms-r1", {"fell": "no"})
    s = soup(client.get("/trials?status=done"))
    assert [tr.select("td")[1].get_text() for tr in s.select("#trials tbody tr")] == ["push-a-+x-79N-200ms-r1"]
    assert soup(client.get("/trials?page=abc")).select_one("#matched") is not None  # a bad page number: page 1


# ---------------------------------------------------------------- the saved secrets
def test_the_secrets_are_kept_private_in_the_campaign_and_survive_a_restart(push_campaign, client_for):
    first = client_for(push_campaign, require_token=True)
    path = push_campaign / SECRETS_FILE
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    saved = json.loads(path.read_text())
    token = first.app.state.token
    assert saved["token"] == token
    page = first.get(f"/trial/{T1}?token={token}")
    form = form_of(page)
    second = client_for(push_campaign, require_token=True)  # a restart: a new app, the same folder
    assert second.app.state.token == token
    second.cookies.update(first.cookies)  # the same browser
    r = second.post(f"/trial/{T1}", data={**form, "fell": "no"}, follow_redirects=False)
    assert r.status_code == 303  # the form opened before the restart still verifies
    assert len(versions(push_campaign, T1)) == 1


def test_new_token_rotates_the_token_and_keeps_the_forms(push_campaign, client_for):
    old = client_for(push_campaign, require_token=True)
    token = old.app.state.token
    page = old.get(f"/trial/{T1}?token={token}")
    rotated = client_for(push_campaign, require_token=True, rotate_token=True)
    assert rotated.app.state.token != token
    assert json.loads((push_campaign / SECRETS_FILE).read_text())["token"] == rotated.app.state.token
    rotated.cookies.update(old.cookies)
    assert rotated.get("/").status_code == 401  # the old token no longer opens anything
    r = rotated.get(f"/?token={rotated.app.state.token}", follow_redirects=True)
    assert r.status_code == 200
    assert rotated.post(f"/trial/{T1}", data={**form_of(page), "fell": "no"},
                        follow_redirects=False).status_code == 303  # the CSRF secret stayed


def test_a_damaged_secrets_file_is_refused_with_its_path(push_campaign):
    (push_campaign / SECRETS_FILE).write_text("{not json")
    with pytest.raises(CampaignError, match=SECRETS_FILE):
        load_secrets(push_campaign)
    os.chmod(push_campaign / SECRETS_FILE, 0o644)
    (push_campaign / SECRETS_FILE).write_text(json.dumps({"token": "t" * 22, "csrf_secret": "ab" * 32}))
    assert load_secrets(push_campaign).token == "t" * 22
    assert stat.S_IMODE(os.stat(push_campaign / SECRETS_FILE).st_mode) == 0o600  # tightened again



def _terminal_modules(text: str) -> list[list[bool]]:
    """The modules of a QR code printed with half-block characters (light drawn as ink: two rows a line)."""
    top = {" ": True, "▄": True, "▀": False, "█": False}
    bottom = {" ": True, "▀": True, "▄": False, "█": False}
    rows = []
    for line in text.splitlines():
        rows.append([top[ch] for ch in line])
        rows.append([bottom[ch] for ch in line])
    return rows


def test_the_printed_qr_code_decodes_to_the_tokened_address(push_campaign):
    from sawbench.serve.qr import qr_terminal
    from sawbench.serve.server import ServeConfig, build_server
    _, app = build_server(ServeConfig(campaign_dir=push_campaign, host="192.0.2.7", port=8123))
    url = app.state.public_url
    assert url == f"http://192.0.2.7:8123/?token={app.state.token}"
    assert decode(_terminal_modules(qr_terminal(url))) == [url]


def test_the_overview_shows_the_address_and_its_qr_code(push_campaign, client_for):
    url = "http://192.0.2.7:8123/?token=abcdefgh"
    s = soup(client_for(push_campaign, public_url=url).get("/"))
    assert s.select_one("#public-url").get_text() == url
    svg = s.select_one("#qr svg")
    assert svg is not None and svg.select_one("script") is None and not svg.has_attr("style")
    grid = svg_modules(svg, scale=4)
    assert decode(grid) == [url]
    assert s.select_one("#address") is not None
    assert soup(client_for(push_campaign).get("/")).select_one("#address") is None  # no address given: none shown


def test_cli_serve_prints_the_saved_address_and_its_qr_code(push_campaign, monkeypatch):
    from typer.testing import CliRunner

    import sawbench.serve.server as server
    from sawbench.cli.main import app as cli

    def fake_serve(config, on_ready=None):  # everything but binding the port and waiting
        _, web = server.build_server(config)
        on_ready(config.url(web.state.token), web.state.tls)

    monkeypatch.setattr(server, "serve", fake_serve)
    runner = CliRunner()
    first = runner.invoke(cli, ["serve", str(push_campaign), "--host", "192.0.2.7", "--port", "8123"])
    assert first.exit_code == 0, first.output
    token = load_secrets(push_campaign).token
    url = f"http://192.0.2.7:8123/?token={token}"
    assert f"at {url}\n" in first.output
    qr = "\n".join(ln for ln in first.output.splitlines() if ln and set(ln) <= set(" ▀▄█"))
    assert decode(_terminal_modules(qr)) == [url]
    again = runner.invoke(cli, ["serve", str(push_campaign), "--host", "192.0.2.7", "--port", "8123", "--no-qr"])
    assert f"?token={token}\n" in again.output and "█" not in again.output  # a restart: the same address
    rotated = runner.invoke(cli, ["serve", str(push_campaign), "--host", "192.0.2.7", "--port", "8123", "--new-token"])
    new = load_secrets(push_campaign).token
    assert new != token and f"?token={new}\n" in rotated.output
    https = runner.invoke(cli, ["serve", str(push_campaign), "--host", "192.0.2.7", "--port", "8123", "--https",
                                "--no-qr"])
    from sawbench.serve.tls import TLS_FOLDER, fingerprint
    ca = push_campaign / TLS_FOLDER / "ca.crt"
    assert https.exit_code == 0, https.output + repr(https.exception)
    text = " ".join(https.output.split())
    assert f"at https://192.0.2.7:8123/?token={new}" in text
    assert f"install https://192.0.2.7:8123/tls/ca.crt" in text and fingerprint(ca.read_bytes()) in text


def test_a_served_sheet_has_a_qr_code_per_page_that_opens_its_next_trial(mixed_campaign, client_for):
    url = "http://192.0.2.7:8123/?token=abcdefghijklmnop"
    client = client_for(mixed_campaign, public_url=url)
    c = load_campaign(mixed_campaign)
    rows = sorted(c.schedule, key=lambda t: t.order)
    record_trial(c, rows[0].trial_id, {"fell": "no"})
    s = soup(client.get("/sheets/run_order.html"))
    pages = s.select("section.page")
    assert pages and not (mixed_campaign / "sheets" / "run_order.html").read_text().count("<svg")  # plan's: none
    for page in pages:
        first, last = page["data-first-order"], page["data-last-order"]
        assert decode(svg_modules(page.select_one(".qr svg"), scale=2)) == [
            f"http://192.0.2.7:8123/next?from={first}&to={last}"]  # no token on paper
        r = client.get(f"/next?from={first}&to={last}", follow_redirects=False)
        expected = next(t.trial_id for t in rows[1:] if int(first) <= t.order <= int(last))
        assert r.status_code == 303 and r.headers["location"] == f"/trial/{quote(expected, safe='')}"
    # a page whose trials all have a record says so, and leaves the remembered scope alone
    r = client.get("/next?from=1&to=1")
    assert r.status_code == 200 and "Every trial of this sheet page (#1 to #1) has a record." in r.text
    assert "sawbench_scope" not in r.headers.get("set-cookie", "")
