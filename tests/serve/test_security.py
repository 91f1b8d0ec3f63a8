"""Access token, CSRF, request-size limit, headers and the bind rules of ``sawbench serve``."""
from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

from sawbench.records import Store
from sawbench.serve.security import MAX_BODY_BYTES, TOKEN_COOKIE, Csrf, is_loopback, same_secret
from sawbench.serve.server import ServeConfig

from .conftest import csrf_of

T1 = "push-a-+x-79N-200ms-r1"
TOKEN = "tok-9f3a1c7e5b2d4a6c8e0f"


def n_records(campaign_dir) -> int:
    with Store.open(campaign_dir) as st:
        return st.count()


@pytest.mark.parametrize("host, loopback", [
    ("127.0.0.1", True), ("127.1.2.3", True), ("localhost", True), ("::1", True), ("[::1]", True),
    ("0.0.0.0", False), ("::", False), ("192.0.2.7", False), ("10.0.0.5", False), ("fd00::2", False),
    ("lab-pc.local", False), ("", False),
])
def test_which_binds_are_loopback(host, loopback):
    assert is_loopback(host) is loopback
    assert ServeConfig(campaign_dir=".", host=host).require_token is (not loopback)


def test_without_the_token_nothing_is_shown(push_campaign, client_for):
    client = client_for(push_campaign, require_token=True, token=TOKEN)
    campaign_id = (push_campaign / "campaign.yaml").read_text().split("campaign_id: ")[1].split()[0]
    for path in ("/", "/next", "/trials", f"/trial/{T1}", f"/trial/{T1}/history", f"/trial/{T1}/state",
                 "/sheets", "/sheets/push-a.html", "/static/serve.js", "/nowhere", f"/?token={TOKEN[:-1]}x",
                 "/?token="):
        r = client.get(path, follow_redirects=False)
        assert r.status_code == 401, path
        assert campaign_id not in r.text and T1 not in r.text and "push" not in r.text.lower(), path
    r = client.post(f"/trial/{T1}", data={"version": "0", "fell": "no"})
    assert r.status_code == 401 and n_records(push_campaign) == 0
    # the stylesheet of the token page is the one thing served without it
    assert client.get("/static/serve.css").status_code == 200


def test_token_once_in_the_url_then_a_cookie(push_campaign, client_for):
    client = client_for(push_campaign, require_token=True, token=TOKEN)
    r = client.get(f"/trial/{T1}?token={TOKEN}&done=x", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == f"/trial/{T1}?done=x"  # token dropped from the URL
    cookie = r.headers["set-cookie"]
    assert cookie.startswith(f"{TOKEN_COOKIE}={TOKEN};") and "HttpOnly" in cookie and "SameSite=lax" in cookie
    page = client.get(f"/trial/{T1}")
    assert page.status_code == 200
    r = client.post(f"/trial/{T1}", data={"csrf": csrf_of(page.text), "version": "0", "fell": "no"},
                    follow_redirects=False)
    assert r.status_code == 303 and n_records(push_campaign) == 1
    client.cookies.set(TOKEN_COOKIE, TOKEN + "x")
    assert client.get("/").status_code == 401


def test_a_token_is_made_when_none_is_given(push_campaign, client_for):
    client = client_for(push_campaign, require_token=True)
    token = client.app.state.token
    assert isinstance(token, str) and len(token) >= 20
    assert client.get("/").status_code == 401
    assert client.get(f"/?token={token}").status_code == 200  # follows the redirect, cookie set
    assert client_for(push_campaign).app.state.token is None  # loopback: no token at all


def test_constant_time_comparison_helpers():
    assert same_secret("abc", "abc") and not same_secret("abd", "abc") and not same_secret(None, "abc")
    assert not same_secret("\udcff\u00e9", "abc")  # odd text is refused, not an exception
    csrf = Csrf(b"k" * 32)
    tok = csrf.form_token("cookie-value-123456")
    assert csrf.valid("cookie-value-123456", tok) and not csrf.valid("cookie-value-999999", tok)
    assert not csrf.valid("cookie-value-123456", "é" + tok[1:]) and not csrf.valid(None, tok)


def test_csrf_token_is_bound_to_the_browser(push_campaign, client_for):
    alice, mallory = client_for(push_campaign), client_for(push_campaign)
    foreign = csrf_of(mallory.get(f"/trial/{T1}").text)
    alice.get(f"/trial/{T1}")
    r = alice.post(f"/trial/{T1}", data={"csrf": foreign, "version": "0", "fell": "no"})
    assert r.status_code == 403 and "Form expired" in r.text
    fresh = client_for(push_campaign)  # no cookie at all
    assert fresh.post(f"/trial/{T1}", data={"csrf": foreign, "version": "0", "fell": "no"}).status_code == 403
    assert n_records(push_campaign) == 0


def test_request_size_is_limited(push_campaign, client_for):
    client = client_for(push_campaign)
    page = client.get(f"/trial/{T1}")
    body = f"csrf={csrf_of(page.text)}&version=0&fell=no&notes=".encode() + b"x" * MAX_BODY_BYTES
    r = client.post(f"/trial/{T1}", content=body, headers={"content-type": "application/x-www-form-urlencoded"})
    assert r.status_code == 413

    def chunks():  # no Content-Length: counted as it arrives
        yield f"csrf={csrf_of(page.text)}&version=0&fell=no&notes=".encode()
        for _ in range(20):
            yield b"y" * 8192

    r = client.post(f"/trial/{T1}", content=chunks(), headers={"content-type": "application/x-www-form-urlencoded"})
    assert r.status_code == 413
    many = {f"k{i}": "1" for i in range(200)}
    assert client.post(f"/trial/{T1}", data={"csrf": csrf_of(page.text), "version": "0", **many}).status_code == 400
    assert n_records(push_campaign) == 0
    # just under the limit is accepted (a long note)
    r = client.post(f"/trial/{T1}", data={"csrf": csrf_of(page.text), "version": "0", "fell": "no",
                                          "notes": "n" * (MAX_BODY_BYTES - 400)}, follow_redirects=False)
    assert r.status_code == 303 and n_records(push_campaign) == 1


def test_security_headers(push_campaign, client_for):
    client = client_for(push_campaign)
    r = client.get("/")
    assert "script-src 'self'" in r.headers["content-security-policy"]
    assert r.headers["x-frame-options"] == "DENY" and r.headers["referrer-policy"] == "no-referrer"
    csrf_cookie = [v for k, v in r.headers.multi_items() if k == "set-cookie" and v.startswith("sawbench_csrf=")]
    assert csrf_cookie and "HttpOnly" in csrf_cookie[0] and "SameSite=strict" in csrf_cookie[0]
    assert "unsafe-inline" not in r.headers["content-security-policy"]
    assert "unsafe-inline" in client.get("/sheets/push-a.html").headers["content-security-policy"]


def test_loopback_app_refuses_foreign_host_names(push_campaign, client_for):
    from fastapi.testclient import TestClient
    c = client_for(push_campaign, allowed_hosts=["127.0.0.1", "localhost"])
    assert c.get("/").status_code == 400  # Host: testserver (DNS rebinding looks like this)
    ok = TestClient(c.app, base_url="http://127.0.0.1:8000")
    assert ok.get("/").status_code == 200


def test_cli_serve_help_has_an_example():
    from sawbench.cli.main import app
    out = CliRunner().invoke(app, ["serve", "--help"], terminal_width=200).output
    assert "Example" in out and re.search(r"sawbench serve out/c", out) and "--host" in out and "--port" in out


def test_server_url_and_token(push_campaign):
    from sawbench.serve.server import build_server
    cfg = ServeConfig(campaign_dir=push_campaign, host="192.0.2.7", port=8123, token="given-token-1234567")
    server, app = build_server(cfg)
    assert app.state.token == "given-token-1234567"
    assert cfg.url(app.state.token) == "http://192.0.2.7:8123/?token=given-token-1234567"
    local = ServeConfig(campaign_dir=push_campaign, host="127.0.0.1", port=8000, token="ignored-token-123456")
    _, app2 = build_server(local)
    assert app2.state.token is None and local.url(None) == "http://127.0.0.1:8000/"


#: The upload of the probe: a 198 MiB multipart POST without the token.
BIG_UPLOAD = 198 * 1024 * 1024


def _post_without_reading(app, body_bytes: int, cookies: str = "") -> tuple[int, int]:
    """POST a ``body_bytes`` multipart body to the ASGI app directly; (status, bytes the app read).

    The body is made chunk by chunk only when the app asks for it, so the count is what
    the app (its middleware included) consumed before answering.
    """
    import asyncio
    sent = {"read": 0, "status": None}
    chunk = b"x" * (1 << 20)

    async def receive():
        left = body_bytes - sent["read"]
        if left <= 0:
            return {"type": "http.disconnect"}
        piece = chunk[:min(len(chunk), left)]
        sent["read"] += len(piece)
        return {"type": "http.request", "body": piece, "more_body": sent["read"] < body_bytes}

    async def send(message):
        if message["type"] == "http.response.start":
            sent["status"] = message["status"]

    headers = [(b"host", b"192.0.2.7:8080"), (b"content-type", b"multipart/form-data; boundary=b0undary"),
               (b"content-length", str(body_bytes).encode())] + ([(b"cookie", cookies.encode())] if cookies else [])
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST", "scheme": "http",
             "path": f"/trial/{T1}", "raw_path": f"/trial/{T1}".encode(), "query_string": b"", "headers": headers,
             "server": ("192.0.2.7", 8080), "client": ("192.0.2.99", 50000), "root_path": ""}
    asyncio.run(app(scope, receive, send))
    return sent["status"], sent["read"]


def test_the_token_is_checked_before_the_body_is_read(push_campaign, tmp_path, monkeypatch):
    import tempfile

    from sawbench.serve import create_app
    spool = tmp_path / "tmp"
    spool.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(spool))  # where a spooled body would go
    app = create_app(push_campaign, require_token=True, token=TOKEN)
    status, read = _post_without_reading(app, BIG_UPLOAD)
    assert (status, read) == (401, 0)  # answered from the headers: not one byte read, nothing on disk
    assert list(spool.iterdir()) == []
    # the same body with the token is read (and refused for its content, not for the token): the count is real
    status, read = _post_without_reading(app, 3 << 20, cookies=f"{TOKEN_COOKIE}={TOKEN}")
    assert status != 401 and read == 3 << 20
    assert n_records(push_campaign) == 0


def test_a_live_server_answers_401_before_the_upload_is_sent(push_campaign):
    """Over a real socket: the headers of a 198 MiB upload alone get the 401."""
    import socket

    from sawbench.serve import create_app

    from .conftest import live_server
    with live_server(create_app(push_campaign, require_token=True, token=TOKEN)) as url:
        host, port = url.removeprefix("http://").split(":")
        with socket.create_connection((host, int(port)), timeout=30) as s:
            s.sendall((f"POST /trial/{T1} HTTP/1.1\r\nHost: {host}\r\nContent-Type: multipart/form-data; "
                       f"boundary=b0undary\r\nContent-Length: {BIG_UPLOAD}\r\n\r\n").encode() + b"--b0undary\r\n")
            answer = s.recv(4096)
    assert answer.startswith(b"HTTP/1.1 401 "), answer[:80]


def test_cli_serve_help_reads_at_80_columns():
    from sawbench.cli.main import app
    out = CliRunner().invoke(app, ["serve", "--help"], terminal_width=80, env={"COLUMNS": "80"}).output
    lines = out.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "…" not in out  # nothing cut off
    options = [line for line in lines if line.startswith("│ --") and "--help" not in line]
    assert {o.split()[1] for o in options} >= {"--host", "--port", "--token", "--new-token", "--https", "--tls-cert",
                                              "--tls-key", "--qr"}
    assert not any("<bool>" in o for o in options)  # a flag takes no value
    assert "sawbench serve out/c --host 0.0.0.0 --https" in " ".join(out.split())
