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
                                            help="Access token to use instead of a random one (non-loopback "
                                                 "binds only)."),
    ):
        """Serve the campaign's forms: the next trial's settings shown large, its outcome entered and
        validated exactly as `sawbench record` does; progress, corrections, history and trial sheets.

        Examples:

        `sawbench serve out/c` (this machine only: open http://127.0.0.1:8000/)

        `sawbench serve out/c --host 0.0.0.0 --port 8080` (phones on the lab network; open the printed URL)
        """
        from ..campaign import load_campaign
        from ..serve.server import ServeConfig
        from ..serve.server import serve as run

        load_campaign(campaign_dir)  # a clear error before anything binds
        config = ServeConfig(campaign_dir=campaign_dir, host=host, port=port, token=token)

        def ready(url: str) -> None:
            typer.echo(f"serving campaign {campaign_dir} at {url}")
            if config.require_token:
                typer.echo("bound beyond this machine: the address above carries the access token; "
                           "share it only with the people recording")
            typer.echo("Ctrl-C to stop")

        run(config, on_ready=ready)
