"""``serve --https``: the campaign's own authority, checked by OpenSSL (Python's ssl) and by Chromium.

A tablet on the LAN gets the offline pages only in a secure context; the test opens the app on
this machine's network address over HTTPS in a Chromium told to trust the served key, and finds
a secure context with the service worker running (plain HTTP on that address has neither).
"""
from __future__ import annotations

import base64
import hashlib
import os
import ssl
import stat
import threading

import httpx
import pytest

from sawbench.serve.server import ServeConfig, build_server
from sawbench.serve.tls import TLS_FOLDER, campaign_tls

from .conftest import own_address

pytest.importorskip("cryptography")
T1 = "push-a-+x-79N-200ms-r1"


def test_the_authority_is_made_once_and_the_server_certificate_follows_the_addresses(push_campaign):
    from cryptography import x509
    first = campaign_tls(push_campaign, "c1", ["192.0.2.7"])
    folder = push_campaign / TLS_FOLDER
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700
    for key in ("ca.key", "server.key"):
        assert stat.S_IMODE(os.stat(folder / key).st_mode) == 0o600
    again = campaign_tls(push_campaign, "c1", ["192.0.2.7"])
    assert again.cert.read_bytes() == first.cert.read_bytes()  # nothing made twice
    moved = campaign_tls(push_campaign, "c1", ["192.0.2.8"])  # the laptop got another address
    assert moved.fingerprint == first.fingerprint  # the same authority: tablets keep trusting it
    leaf = x509.load_pem_x509_certificates(moved.cert.read_bytes())[0]
    san = leaf.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert {str(ip) for ip in san.get_values_for_type(x509.IPAddress)} >= {"192.0.2.8", "127.0.0.1"}
    assert "localhost" in san.get_values_for_type(x509.DNSName)


def _serve(config):
    server, app = build_server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:  # uvicorn sets it once it listens
        if not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        threading.Event().wait(0.05)
    return server, thread, app


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_openssl_accepts_the_chain_and_the_cookies_are_secure(push_campaign):
    config = ServeConfig(campaign_dir=push_campaign, host="127.0.0.1", port=_free_port(), https=True)
    server, thread, app = _serve(config)
    try:
        base = f"https://127.0.0.1:{config.port}"
        ca = push_campaign / TLS_FOLDER / "ca.crt"
        trusting = ssl.create_default_context(cafile=str(ca))
        r = httpx.get(base + f"/trial/{T1}", verify=trusting)
        assert r.status_code == 200 and "; secure" in r.headers["set-cookie"].lower()
        assert httpx.get(base + "/tls/ca.crt", verify=trusting).content == ca.read_bytes()
        with pytest.raises(httpx.ConnectError):  # without the authority the certificate is not trusted
            httpx.get(base + "/", verify=ssl.create_default_context())
        assert config.url(None) == f"https://127.0.0.1:{config.port}/"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


@pytest.mark.browser
def test_a_tablet_on_the_lan_gets_a_secure_context_and_the_offline_pages(push_campaign):
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization
    sync_api = pytest.importorskip("playwright.sync_api")
    from conftest import CHROMIUM, CHROMIUM_ARGS
    address = own_address()
    if address is None or not CHROMIUM.exists():
        pytest.skip("needs a network address and Debian's chromium")
    config = ServeConfig(campaign_dir=push_campaign, host="0.0.0.0", port=_free_port(), https=True)
    server, thread, app = _serve(config)
    try:
        leaf = x509.load_pem_x509_certificates(app.state.tls.cert.read_bytes())[0]
        spki = leaf.public_key().public_bytes(serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo)
        trust = "--ignore-certificate-errors-spki-list=" + base64.b64encode(hashlib.sha256(spki).digest()).decode()
        with sync_api.sync_playwright() as pw:  # a browser that trusts this key, as a tablet with ca.crt installed
            b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS + [trust])
            page = b.new_page()
            url = f"https://{address}:{config.port}/?token={app.state.token}"
            page.goto(url)
            page.wait_for_selector("body[data-ready='1']")
            assert page.evaluate("window.isSecureContext") is True
            page.reload()
            page.wait_for_selector("body[data-worker='1']", timeout=60_000)  # the service worker runs
            b.close()
    finally:
        server.should_exit = True
        thread.join(timeout=10)
