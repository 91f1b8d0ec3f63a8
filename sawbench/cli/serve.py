"""``sawbench serve``: the campaign's data-entry forms in a browser."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``serve`` command."""

    @app.command()
    def serve(
        campaign_dir: Path = typer.Argument(..., help="Campaign folder made by `sawbench plan`."),
        host: str = typer.Option("127.0.0.1", "--host", help="Address to bind; anything but loopback needs the "
                                                             "access token printed at start-up."),
        port: int = typer.Option(8000, "--port", min=1, max=65535, help="TCP port."),
        token: Optional[str] = typer.Option(None, "--token", envvar="SAWBENCH_SERVE_TOKEN",
                                            help="Access token for this run instead of the campaign's saved one "
                                                 "(non-loopback binds only)."),
        new_token: bool = typer.Option(False, "--new-token", help="Replace the campaign's saved access token with "
                                                                  "a new one: every device must open the new "
                                                                  "address once."),
        qr: bool = typer.Option(True, "--qr/--no-qr", help="Print a QR code of the address."),
    ):
        """Serve the campaign's forms: the next trial's settings shown large, its outcome entered and
        validated exactly as `sawbench record` does; progress, corrections, history and trial sheets.

        Examples:

        `sawbench serve out/c` (this machine only: open http://127.0.0.1:8000/)

        `sawbench serve out/c --host 0.0.0.0 --port 8080` (phones on the lab network; open the printed URL
        or scan its QR code once per device; the token stays the same across restarts)

        `sawbench serve out/c --host 0.0.0.0 --new-token` (lock out every device that had the old address)
        """
        from ..campaign import load_campaign
        from ..serve.server import ServeConfig
        from ..serve.server import serve as run

        load_campaign(campaign_dir)  # a clear error before anything binds
        config = ServeConfig(campaign_dir=campaign_dir, host=host, port=port, token=token, new_token=new_token)

        def ready(url: str) -> None:
            from ..serve.qr import qr_terminal
            typer.echo(f"serving campaign {campaign_dir} at {url}")
            if qr:
                typer.echo(qr_terminal(url), nl=False)
            if config.require_token:
                typer.echo("bound beyond this machine: the address above carries the access token (kept in "
                           f"{campaign_dir / '.sawbench-serve.json'} across restarts; --new-token replaces it); "
                           "share it only with the people recording")
            typer.echo("Ctrl-C to stop")

        run(config, on_ready=ready)
