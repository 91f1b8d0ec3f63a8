"""Running the app under uvicorn: the bind decides whether a token is required."""
from __future__ import annotations

import socket
from dataclasses import dataclass
from pathlib import Path

from ..errors import NotAvailable, SawbenchError
from . import create_app
from .security import is_loopback, new_token

#: Host names a loopback-only app answers to (anything else is refused: DNS rebinding).
LOOPBACK_HOSTS = ["127.0.0.1", "localhost", "::1"]


@dataclass
class ServeConfig:
    """Where and how to serve a campaign."""

    campaign_dir: Path
    host: str = "127.0.0.1"
    port: int = 8000
    token: str | None = None

    @property
    def require_token(self) -> bool:
        """A token is required for every bind except loopback."""
        return not is_loopback(self.host)

    def url(self, token: str | None) -> str:
        """The address to open (with the token when one is required)."""
        host = self.host if self.host not in ("0.0.0.0", "::") else _own_address()
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}/" + (f"?token={token}" if token else "")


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
    token = (config.token or new_token()) if config.require_token else None
    app = create_app(config.campaign_dir, require_token=config.require_token, token=token,
                     allowed_hosts=None if config.require_token else LOOPBACK_HOSTS)
    uv_config = uvicorn.Config(app, host=config.host, port=config.port, log_level="warning",
                               proxy_headers=False, server_header=False, access_log=False)
    return uvicorn.Server(uv_config), app


def serve(config: ServeConfig, on_ready=None) -> None:
    """Serve until interrupted; ``on_ready(url)`` is called with the address to open."""
    server, app = build_server(config)
    if on_ready:
        on_ready(config.url(app.state.token))
    try:
        server.run()
    except OSError as exc:
        raise SawbenchError(f"cannot serve on {config.host}:{config.port}: {exc}") from None
