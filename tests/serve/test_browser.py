"""End to end in a real headless Chromium: a small push campaign recorded through the forms.

The same outcomes entered with ``sawbench record`` give the same ``summary.json``.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from sawbench.campaign import load_campaign
from sawbench.records import Store
from sawbench.serve import create_app
from sawbench.serve.server import ServeConfig, build_server

from .conftest import copy_campaign, live_server, own_address

pytestmark = pytest.mark.browser

T1 = "push-a-+x-79N-200ms-r1"
#: The outcomes the experimenter enters: these trials fell, every other trial stood.
FELL = {"push-a-+x-100N-200ms-r2", "push-a--y-100N-200ms-r1"}
STEPS = {"push-a-+x-79N-200ms-r1": "1", "push-a-+x-100N-200ms-r2": "3", "push-a--y-79N-200ms-r3": "2"}
#: What the first-failure stop rule must then skip (worked out by hand from the schedule:
#: the remaining repeats of each condition after its first fall).
SKIPPED = {"push-a-+x-100N-200ms-r3": "push-a-+x-100N-200ms-r2",
           "push-a--y-100N-200ms-r2": "push-a--y-100N-200ms-r1",
           "push-a--y-100N-200ms-r3": "push-a--y-100N-200ms-r1"}
TOKEN = "lab-token-5c1e9a7f3b"


def _normalized_summary(path):
    """summary.json without its timestamps (they differ between any two recordings)."""
    def strip(v):
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if not k.endswith("_at")}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v
    return strip(json.loads(path.read_text()))


@pytest.mark.slow
def test_record_a_campaign_through_the_forms(browser, _template_campaigns, tmp_path):
    via_form = copy_campaign(_template_campaigns["push"], tmp_path / "form")
    entered: list[tuple[str, dict]] = []
    skipped_seen: dict[str, str] = {}
    with live_server(create_app(via_form, require_token=False)) as url:
        page = browser.new_page(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True)
        page.goto(url + "/")
        page.click("#go-next")
        first = True
        while page.locator("#trial-id").count():
            tid = page.locator("#trial-id").inner_text()
            settings = page.locator("#settings dd").all_inner_texts()
            row = load_campaign(via_form).trial(tid)
            assert settings[2] == f"set {row.duration_ms:g} ms"
            fell = "yes" if tid in FELL else "no"
            page.locator(f"#field-fell label:has(input[value={fell}])").tap()
            if first:  # a typing slip first: refused, the message next to its field, nothing stored
                page.fill("#f-steps_taken", "2.5")
                page.click("#submit")
                assert "whole number" in page.locator("#field-steps_taken .error").inner_text()
                assert page.locator(f"#field-fell input[value={fell}]").is_checked()
                with Store.open(via_form) as st:
                    assert st.count() == 0
                first = False
            page.fill("#f-steps_taken", STEPS.get(tid, ""))
            page.click("#submit")
            page.wait_for_selector(f"#flash[data-trial-id='{tid}']")  # the script sends, then opens the next trial
            assert f"Recorded {tid} (version 1, done)" in page.locator("#flash").inner_text()
            for li in page.locator("#skipped li").all_text_contents():
                skipped_id, why = li.split(" (", 1)
                skipped_seen[skipped_id] = why
            entered.append((tid, {"fell": fell, **({"steps_taken": STEPS[tid]} if tid in STEPS else {})}))
        assert page.locator("#message").inner_text() == "Every planned trial of the campaign has a record."
        page.goto(url + "/")
        assert page.locator("#push-rates tbody tr").all_inner_texts() == ["a\t+x\t4 / 5\t80 %", "a\t-y\t3 / 4\t75 %"]
        page.close()
    assert skipped_seen == {t: f"stop rule first_failure: {by} fell)" for t, by in SKIPPED.items()}
    assert [t for t, _ in entered] == [r.trial_id for r in load_campaign(via_form).schedule
                                       if r.trial_id not in SKIPPED]

    # the same outcomes, entered at the terminal with `sawbench record`
    via_cli = copy_campaign(_template_campaigns["push"], tmp_path / "cli")
    from sawbench.cli.main import app
    runner = CliRunner()
    for tid, values in entered:
        args = ["record", str(via_cli), "--trial", tid] + [a for k, v in values.items() for a in ("--set", f"{k}={v}")]
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output

    from sawbench.report import build_report
    build_report([via_form], tmp_path / "report-form")
    build_report([via_cli], tmp_path / "report-cli")
    form_doc = _normalized_summary(tmp_path / "report-form" / "summary.json")
    cli_doc = _normalized_summary(tmp_path / "report-cli" / "summary.json")
    # the summary says what was entered: (trials run, stood) per condition, counted by hand from FELL
    rows = {(r["direction"], r["force_n"]): (r["trials"], r["successes"]) for r in form_doc["push"]}
    assert rows == {("+x", 79.0): (3, 3), ("+x", 100.0): (2, 1), ("-y", 79.0): (3, 3), ("-y", 100.0): (1, 0)}
    assert form_doc == cli_doc


def test_refused_without_the_token_on_a_non_loopback_bind(browser, push_campaign):
    host = own_address()
    connect = host or "127.0.0.1"
    config = ServeConfig(campaign_dir=push_campaign, host=host or "0.0.0.0", port=0, token=TOKEN)
    assert config.require_token  # decided by the bind, whoever connects
    _, app = build_server(config)
    with live_server(app, host=config.host) as url:
        url = url.replace("0.0.0.0", connect)
        page = browser.new_page()
        for path in ("/", "/next", f"/trial/{T1}", "/sheets/push-a.html"):
            resp = page.goto(url + path)
            assert resp.status == 401, path
            assert page.locator("h1").inner_text() == "Access token required"
            assert T1 not in page.content() and load_campaign(push_campaign).campaign_id not in page.content()
        page.fill("#f-token", "wrong-token")
        page.click("button[type=submit]")
        assert page.locator("h1").inner_text() == "Access token required"
        resp = page.goto(f"{url}/trial/{T1}?token={TOKEN}")
        assert resp.status == 200 and "token" not in page.url and page.locator("#trial-id").inner_text() == T1
        (cookie,) = [c for c in page.context.cookies() if c["name"] == "sawbench_token"]
        assert cookie["httpOnly"] is True
        page.locator("#field-fell label:has(input[value=no])").click()
        page.click("#submit")
        page.wait_for_selector("#flash")
        page.close()
    with Store.open(push_campaign) as st:
        assert st.latest(T1).fell is False


def test_a_concurrent_record_is_reported_not_overwritten(browser, push_campaign):
    with live_server(create_app(push_campaign, require_token=False)) as url:
        page = browser.new_page()
        page.goto(url + "/next")
        assert page.locator("#trial-id").inner_text() == T1
        page.locator("#field-fell label:has(input[value=no])").click()
        # meanwhile, someone records the same trial at the terminal
        done = subprocess.run([sys.executable, "-m", "sawbench.cli.main", "record", str(push_campaign), "-t", T1,
                               "--set", "fell=yes", "--set", "steps_taken=4", "--operator", "Bo"],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        # with JavaScript, the open form warns before anything is submitted
        page.wait_for_selector("#live-conflict:not([hidden])", timeout=20_000)
        assert "version 1" in page.locator("#live-conflict").inner_text()
        page.click("#submit")
        assert "Recorded by someone else" in page.locator("#conflict h2").inner_text()
        record = dict(zip(page.locator("#conflict-record dt").all_inner_texts(),
                          page.locator("#conflict-record dd").all_inner_texts()))
        assert (record["Did it fall?"], record["Steps taken"], record["Operator"]) == ("yes", "4", "Bo")
        page.close()
    with Store.open(push_campaign) as st:
        (only,) = st.history(T1)
    assert only.fell is True and only.operator == "Bo"


def test_works_without_javascript(browser, push_campaign):
    with live_server(create_app(push_campaign, require_token=False)) as url:
        context = browser.new_context(java_script_enabled=False)
        page = context.new_page()
        page.goto(url + "/next")
        page.locator("#field-fell label:has(input[value=yes])").click()
        page.click("#submit")
        assert "Stop rule: 2 trial(s) not run" in page.locator("#stop-notice").inner_text()
        assert "not run" not in page.locator("#flash").inner_text()  # the success box says only what was stored
        context.close()
    with Store.open(push_campaign) as st:
        assert st.latest(T1).fell is True and st.latest("push-a-+x-79N-200ms-r3").status == "not_run"
