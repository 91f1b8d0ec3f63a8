"""Running the app under uvicorn: the bind decides whether a token is required.

The token is the campaign's saved one (``.sawbench-serve.json``, see
:mod:`sawbench.serve.secrets_file`) unless ``--token`` gives another for this run;
``--new-token`` replaces the saved one.
"""
from __future__ import annotations

import re
import socket
from dataclasses import dataclass
from pathlib import Path

from ..errors import NotAvailable, SawbenchError, ValidationError
from . import create_app
from .security import is_loopback

#: Host names a loopback-only app answers to, besides the address it is bound to (anything
#: else is refused: DNS rebinding).
LOOPBACK_HOSTS = ["127.0.0.1", "localhost", "::1"]
#: A token given with ``--token``: long enough not to be guessed, and safe in a URL.
MIN_TOKEN_CHARS = 16
TOKEN_PATTERN = re.compile(rf"[A-Za-z0-9_-]{{{MIN_TOKEN_CHARS},}}")


@dataclass
class ServeConfig:
    """Where and how to serve a campaign."""

    campaign_dir: Path
    host: str = "127.0.0.1"
    port: int = 8000
    token: str | None = None
    new_token: bool = False
    https: bool = False               # serve over TLS with the campaign's own authority (sawbench.serve.tls)
    tls_cert: Path | None = None      # or with a lab's own certificate and key
    tls_key: Path | None = None

    def __post_init__(self):
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ValidationError("--tls-cert and --tls-key go together: give both, or neither (--https makes "
                                  "the campaign's own)")
        if self.token is not None and not TOKEN_PATTERN.fullmatch(self.token):
            raise ValidationError(f"--token: expected at least {MIN_TOKEN_CHARS} letters, digits, '-' or '_' "
                                  f"(got {len(self.token)} character(s)); a short token can be guessed. Leave it "
                                  "out to use the campaign's saved token")

    @property
    def require_token(self) -> bool:
        """A token is required for every bind except loopback."""
        return not is_loopback(self.host)

    @property
    def secure(self) -> bool:
        """Served over HTTPS (the campaign's authority, or a lab's own certificate)."""
        return self.https or self.tls_cert is not None

    def address(self) -> str:
        """The host part of the address to open: an address of this machine when bound to every interface."""
        return self.host if self.host not in ("0.0.0.0", "::") else _own_address()

    def url(self, token: str | None) -> str:
        """The address to open (with the token when one is required)."""
        host = self.address()
        host = f"[{host}]" if ":" in host else host
        return f"{'https' if self.secure else 'http'}://{host}:{self.port}/" + (f"?token={token}" if token else "")

    def tls(self, campaign_id: str):
        """The certificate files to serve with (None for plain HTTP); the campaign's are made as needed."""
        from .tls import campaign_tls, own_tls
        if self.tls_cert is not None:
            return own_tls(self.tls_cert, self.tls_key)
        if not self.https:
            return None
        import socket as _socket
        return campaign_tls(self.campaign_dir, campaign_id, [self.host, self.address(), _socket.gethostname()])


def _own_address() -> str:
    """An address of this machine that others on the network could use (for the printed URL only).

    Tries the host name's addresses, then asks the routing table with an unconnected-UDP
    ``connect`` (which sends no packet); falls back to a placeholder.
    """
    try:
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            addr = info[4][0]
            if not is_loopback(addr):
                return addr
    except OSError:
        pass
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("10.255.255.255", 1))
            addr = s.getsockname()[0]
            if not is_loopback(addr) and addr != "0.0.0.0":
                return addr
    except OSError:
        pass
    return "THIS-MACHINE"


def build_server(config: ServeConfig, sock: socket.socket | None = None):
    """A uvicorn server for ``config`` (not started); returns (server, app)."""
    try:
        import uvicorn
    except ImportError:
        raise NotAvailable("sawbench serve", "serve") from None
    token = config.token if config.require_token else None
    hosts = list(dict.fromkeys(LOOPBACK_HOSTS + [config.host.strip("[]").lower()]))
    app = create_app(config.campaign_dir, require_token=config.require_token, token=token,
                     allowed_hosts=None if config.require_token else hosts, rotate_token=config.new_token,
                     https=config.secure)
    app.state.public_url = config.url(app.state.token)
    tls = config.tls(app.state.campaign.campaign_id)
    app.state.tls = tls
    ssl = {"ssl_certfile": str(tls.cert), "ssl_keyfile": str(tls.key)} if tls is not None else {}
    uv_config = uvicorn.Config(app, host=config.host, port=config.port, log_level="warning",
                               proxy_headers=False, server_header=False, access_log=False, **ssl)
    return uvicorn.Server(uv_config), app


def serve(config: ServeConfig, on_ready=None) -> None:
    """Serve until interrupted; ``on_ready(url, tls)`` is called with the address to open and the
    certificate files (None for plain HTTP)."""
    server, app = build_server(config)
    try:
        sockets = [dual_stack_socket(config.port)] if config.host.strip("[]") == "::" else None
        if on_ready:
            on_ready(config.url(app.state.token), app.state.tls)
        server.run(sockets=sockets)
    except OSError as exc:
        raise SawbenchError(f"cannot serve on {config.host}:{config.port}: {exc}") from None


def dual_stack_socket(port: int) -> socket.socket:
    """A listening socket on every IPv6 and IPv4 address (``--host ::``), so the printed IPv4 URL works too."""
    sock = socket.socket(socket.AF_INET6, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 0)
        sock.bind(("::", port))
        sock.listen(2048)
    except OSError:
        sock.close()
        raise
    return sock
