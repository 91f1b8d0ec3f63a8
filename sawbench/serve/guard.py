"""The outermost layer of the app: Host check, access token and CSRF cookie, before any body is read.

An ASGI middleware rather than a route dependency, so that a request without the token
is answered (401) from its headers alone: its body, possibly a 256 MiB upload, is never
read, parsed or spooled to disk. It also issues the per-browser CSRF cookie and puts the
security headers on every answer.
"""
from __future__ import annotations

from urllib.parse import urlencode

from starlette.datastructures import MutableHeaders
from starlette.requests import HTTPConnection
from starlette.responses import RedirectResponse, Response

from ..templating import environment
from .security import (
    CSRF_COOKIE, SECURITY_HEADERS, TOKEN_COOKIE, ASGIApp, Csrf, apply_headers, same_secret,
)

#: Paths served without the token: they hold no campaign data (the token page's stylesheet,
#: the campaign's public TLS certificate authority for a tablet to install).
PUBLIC_PATHS = ("/static/serve.css", "/tls/ca.crt")


class AccessGuard:
    """ASGI middleware: refuse unknown Host names and token-less requests; give each browser a CSRF cookie.

    ``token``: the access token (None: none is required). ``hosts``: the Host names
    answered (None: any). ``secure``: the app is served over HTTPS (cookies get the
    Secure flag).
    """

    def __init__(self, app: ASGIApp, *, token: str | None, hosts: set[str] | None, secure: bool = False):
        self.app, self.token, self.hosts, self.secure = app, token, hosts, secure

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        conn = HTTPConnection(scope)
        refused = self.refusal(conn)
        if refused is not None:
            await refused(scope, receive, send)
            return
        cookie = conn.cookies.get(CSRF_COOKIE) or ""
        fresh = not (16 <= len(cookie) <= 64 and cookie.isascii())
        scope.setdefault("state", {})["csrf_cookie"] = Csrf.new_cookie() if fresh else cookie

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for k, v in SECURITY_HEADERS.items():
                    if k.lower() not in headers:
                        headers[k] = v
                if fresh:
                    headers.append("set-cookie", self.cookie(CSRF_COOKIE, scope["state"]["csrf_cookie"], "strict"))
            await send(message)

        await self.app(scope, receive, send_with_headers)

    def refusal(self, conn: HTTPConnection) -> Response | None:
        """The answer to a request that may not go further (None: let it through)."""
        if self.hosts is not None:
            host = (conn.headers.get("host") or "").rsplit(":", 1)[0].strip("[]").lower()
            if host not in self.hosts:
                return apply_headers(Response("unknown host", status_code=400, media_type="text/plain"))
        if self.token is None:
            return None
        given = conn.query_params.get("token")
        if given is not None and same_secret(given, self.token):
            if conn.scope["method"] in ("GET", "HEAD"):  # once: into a cookie, out of the address bar
                rest = [(k, v) for k, v in conn.query_params.multi_items() if k != "token"]
                resp = RedirectResponse(conn.url.path + ("?" + urlencode(rest) if rest else ""), status_code=303)
                resp.headers.append("set-cookie", self.cookie(TOKEN_COOKIE, self.token, "lax"))
                return apply_headers(resp)
            return None
        if same_secret(conn.cookies.get(TOKEN_COOKIE), self.token) or conn.url.path in PUBLIC_PATHS:
            return None
        return token_page()

    def cookie(self, name: str, value: str, samesite: str) -> str:
        """A Set-Cookie value for the whole app, HttpOnly (and Secure over HTTPS)."""
        return f"{name}={value}; HttpOnly; Path=/; SameSite={samesite}" + ("; Secure" if self.secure else "")


def token_page() -> Response:
    """The only page shown without the token: it says a token is needed and shows nothing else."""
    from starlette.responses import HTMLResponse
    html = environment().get_template("serve/token.html.j2").render()
    return apply_headers(HTMLResponse(html, status_code=401))
