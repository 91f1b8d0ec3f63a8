"""Access control for the browser forms: access token, CSRF, request-size limit, headers.

- The access token is required whenever the app is bound to an address other than
  loopback (decided from the bind configuration, never from the client's address, which
  a proxy or NAT would hide). It arrives once as ``?token=`` and is then kept in an
  HttpOnly cookie; the URL is redirected without it so it does not linger in the
  address bar or the history. Comparison is constant-time.
- CSRF: a random per-browser cookie (SameSite=Strict, HttpOnly) and, in every form, an
  HMAC of it under a per-process secret; a POST without a matching pair is refused.
- Bodies larger than :data:`MAX_BODY_BYTES` are refused with 413 before they are parsed,
  whether or not the client announced a Content-Length.
"""
from __future__ import annotations

import hashlib
import hmac
import ipaddress
import secrets
import tempfile
from typing import Awaitable, Callable

#: An ASGI application: ``await app(scope, receive, send)``.
ASGIApp = Callable[..., Awaitable[None]]

TOKEN_COOKIE = "sawbench_token"
CSRF_COOKIE = "sawbench_csrf"
CSRF_FIELD = "csrf"
#: Largest request body accepted (a trial form is well under 2 KiB).
MAX_BODY_BYTES = 64 * 1024
#: Largest body of a trial form that uploads a motor log (multipart POST to /trial/ID): a
#: 10-minute walk logged at 1 kHz for 20 motors is about 100 MB of CSV. Bodies above
#: MAX_BODY_BYTES are spooled to a temporary file, never held in memory whole.
MAX_UPLOAD_BYTES = 256 * 1024 * 1024
_SPOOL_BYTES = 1024 * 1024
#: Most form fields accepted in one POST (a form has about a dozen).
MAX_FORM_FIELDS = 64

_LOOPBACK_NAMES = {"localhost", "localhost.localdomain", "ip6-localhost"}


def is_loopback(host: str) -> bool:
    """Whether binding to ``host`` only exposes the app to this machine.

    ``0.0.0.0`` and ``::`` (every interface) and any name that is not a well-known
    loopback name count as non-loopback: when in doubt, require the token.
    """
    h = host.strip().strip("[]").lower()
    if h in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    """A fresh random access token (URL-safe, 128 bits)."""
    return secrets.token_urlsafe(16)


def same_secret(given: str | None, expected: str) -> bool:
    """Constant-time comparison of a presented secret with the expected one."""
    if not given:
        return False
    return hmac.compare_digest(_bytes(given), _bytes(expected))


def _bytes(text: str) -> bytes:
    # Request text may hold anything (lone surrogates included); never fail on it.
    return text.encode("utf-8", "replace")


class Csrf:
    """CSRF tokens bound to a per-browser cookie under a per-process secret."""

    def __init__(self, secret: bytes | None = None):
        self._secret = secret or secrets.token_bytes(32)

    @staticmethod
    def new_cookie() -> str:
        """A fresh random value for the CSRF cookie."""
        return secrets.token_urlsafe(24)

    def form_token(self, cookie: str) -> str:
        """The value a form must carry for a browser holding ``cookie``."""
        return hmac.new(self._secret, _bytes(cookie), hashlib.sha256).hexdigest()

    def valid(self, cookie: str | None, form_value: str | None) -> bool:
        """Whether a POST's form value matches its cookie (constant-time)."""
        if not cookie or not form_value:
            return False
        return hmac.compare_digest(_bytes(self.form_token(cookie)), _bytes(str(form_value)))


#: Headers on every response. The CSP allows no inline script and no third-party origin;
#: ``no-referrer`` keeps a token that was in a URL from leaking through links.
SECURITY_HEADERS = {
    "Content-Security-Policy": ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
                                "form-action 'self'; frame-ancestors 'none'; base-uri 'none'"),
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def apply_headers(response):
    """Put the security headers on ``response`` (those it does not set itself); returns it."""
    for k, v in SECURITY_HEADERS.items():
        response.headers.setdefault(k, v)
    return response


#: The printable trial sheets carry their own inline stylesheet.
SHEET_CSP = "default-src 'none'; style-src 'unsafe-inline'; frame-ancestors 'none'; base-uri 'none'"


class BodyLimit:
    """ASGI middleware refusing request bodies over ``max_bytes`` with 413.

    Checks the announced Content-Length first, then reads the body (a chunked upload
    announces none) and stops as soon as it passes the limit, so a large body is never
    buffered whole. A body within the limit is handed on unchanged.
    """

    def __init__(self, app: ASGIApp, max_bytes: int = MAX_BODY_BYTES, upload_max_bytes: int = MAX_UPLOAD_BYTES):
        self.app, self.max_bytes, self.upload_max_bytes = app, max_bytes, upload_max_bytes

    def limit(self, scope) -> int:
        """The limit for this request: the upload limit for a trial form's multipart POST."""
        headers = dict(scope.get("headers", []))
        if (scope.get("method") == "POST" and scope.get("path", "").startswith("/trial/")
                and headers.get(b"content-type", b"").startswith(b"multipart/form-data")):
            return max(self.max_bytes, self.upload_max_bytes)
        return self.max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limit(scope)
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    too_big = int(value) > limit
                except ValueError:
                    await _plain(send, 400, b"bad Content-Length")
                    return
                if too_big:
                    await _plain(send, 413, b"request too large")
                    return
        spool = tempfile.SpooledTemporaryFile(max_size=_SPOOL_BYTES)
        try:
            size = 0
            while True:
                message = await receive()
                if message["type"] != "http.request":  # the client went away
                    return
                chunk = message.get("body", b"")
                size += len(chunk)
                if size > limit:
                    await _plain(send, 413, b"request too large")
                    return
                spool.write(chunk)
                if not message.get("more_body", False):
                    break
            spool.seek(0)
            done = False

            async def replay():
                nonlocal done
                if not done:
                    chunk = spool.read(_SPOOL_BYTES)
                    more = len(chunk) == _SPOOL_BYTES and spool.tell() < size
                    done = not more
                    return {"type": "http.request", "body": chunk, "more_body": more}
                return await receive()  # after the body: wait for the disconnect, as the server would

            await self.app(scope, replay, send)
        finally:
            spool.close()


class HeadAsGet:
    """ASGI middleware answering HEAD like GET without the body (RFC 9110 9.3.2).

    The routes are declared for GET; a HEAD request runs the GET handler, and the
    response keeps its status and headers (Content-Length included) but sends no body.
    """

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope.get("method") != "HEAD":
            await self.app(scope, receive, send)
            return

        async def headless(message):
            if message["type"] == "http.response.body":
                if message.get("more_body", False):
                    return
                message = {"type": "http.response.body", "body": b""}
            await send(message)

        await self.app(dict(scope, method="GET"), receive, headless)


async def _plain(send, status: int, body: bytes) -> None:
    headers = [(b"content-type", b"text/plain; charset=utf-8"), (b"content-length", str(len(body)).encode())]
    headers += [(k.lower().encode(), v.encode()) for k, v in SECURITY_HEADERS.items()]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
