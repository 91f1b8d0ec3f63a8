"""How ``serve`` binds and answers: any loopback address, IPv6 with IPv4, HEAD, and no short tokens."""
from __future__ import annotations

import socket
import threading

import httpx
import pytest

from sawbench.errors import ValidationError
from sawbench.serve.server import ServeConfig, build_server, dual_stack_socket


def _run(server, sock):
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    return thread


def _get(url):
    for _ in range(200):  # wait for the server to accept: a bound on waiting, not a timing assertion
        try:
            return httpx.get(url, timeout=5, follow_redirects=False)
        except httpx.TransportError:
            threading.Event().wait(0.05)
    raise RuntimeError(f"no answer from {url}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_any_loopback_address_is_answered_without_a_token(push_campaign):
    port = _free_port()
    config = ServeConfig(campaign_dir=push_campaign, host="127.0.0.2", port=port)
    assert not config.require_token
    server, _ = build_server(config)
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.2", port))
    sock.listen(8)
    thread = _run(server, sock)
    try:
        assert _get(f"http://127.0.0.2:{port}/").status_code == 200
        # another name for the same address is still refused (DNS rebinding)
        r = httpx.get(f"http://127.0.0.2:{port}/", headers={"host": f"evil.example:{port}"}, timeout=5)
        assert r.status_code == 400
    finally:
        server.should_exit = True
        thread.join(timeout=10)
        sock.close()


def test_head_answers_like_get_without_a_body(push_campaign, client_for):
    client = client_for(push_campaign)
    for path in ("/", "/trials", "/static/serve.css"):
        got, head = client.get(path), client.head(path)
        assert head.status_code == got.status_code == 200, path
        assert head.content == b""
        assert head.headers["content-type"] == got.headers["content-type"]
        assert int(head.headers["content-length"]) == len(got.content)
    assert client.head("/no-such-page").status_code == 404


def test_a_dual_stack_bind_answers_on_ipv4_and_ipv6(push_campaign):
    if not socket.has_ipv6:
        pytest.skip("no IPv6 on this machine")
    port = _free_port()
    config = ServeConfig(campaign_dir=push_campaign, host="::", port=port)
    assert config.require_token
    server, app = build_server(config)
    try:
        sock = dual_stack_socket(port)
    except OSError as exc:
        pytest.skip(f"cannot bind an IPv6 socket here: {exc}")
    thread = _run(server, sock)
    try:
        token = app.state.token
        for host in ("127.0.0.1", "[::1]"):  # the printed URL is an IPv4 address of this machine
            r = _get(f"http://{host}:{port}/?token={token}")
            assert r.status_code == 303, host  # the token is taken and the browser sent on
        assert _get(f"http://127.0.0.1:{port}/").status_code == 401  # still no entry without it
    finally:
        server.should_exit = True
        thread.join(timeout=10)
        sock.close()


@pytest.mark.parametrize("token", ["a", "short-token-15c", "has spaces in it, long", "ünïcode-ünïcode-ü"])
def test_a_short_or_unsafe_token_is_refused(push_campaign, token):
    with pytest.raises(ValidationError, match="--token: expected at least 16 letters"):
        ServeConfig(campaign_dir=push_campaign, host="0.0.0.0", token=token)


def test_a_good_token_is_used(push_campaign):
    config = ServeConfig(campaign_dir=push_campaign, host="0.0.0.0", token="a" * 16 + "-_Z9")
    _, app = build_server(config)
    assert app.state.token == "a" * 16 + "-_Z9"
