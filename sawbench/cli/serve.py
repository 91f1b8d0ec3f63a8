"""``sawbench serve``: the campaign's data-entry forms in a browser."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``serve`` command."""

    @app.command()
    def serve(
        campaign_dir: Path = typer.Argument(..., metavar="DIR", help="Campaign folder made by `sawbench plan`."),
        host: str = typer.Option("127.0.0.1", "--host", metavar="HOST",
                                 help="Address to bind; any but loopback needs the access token."),
        port: int = typer.Option(8000, "--port", metavar="PORT", min=1, max=65535, help="TCP port."),
        token: Optional[str] = typer.Option(None, "--token", metavar="TOKEN", envvar="SAWBENCH_SERVE_TOKEN",
                                            help="Token for this run instead of the saved one."),
        new_token: bool = typer.Option(False, "--new-token", metavar="",
                                       help="Replace the saved token: each device opens the new address."),
        https: bool = typer.Option(False, "--https", metavar="",
                                   help="HTTPS with the campaign's own authority (offline pages on a tablet)."),
        tls_cert: Optional[Path] = typer.Option(None, "--tls-cert", metavar="FILE",
                                                help="HTTPS with a lab's own certificate (PEM) ..."),
        tls_key: Optional[Path] = typer.Option(None, "--tls-key", metavar="FILE", help="... and its key (PEM)."),
        qr: bool = typer.Option(True, "--qr/--no-qr", metavar="", help="Print a QR code of the address."),
    ):
        """Serve the campaign's forms for a phone or tablet: the next trial's settings large,
        outcomes checked as `sawbench record` checks them; progress, corrections, history,
        sheets; entries made offline are kept on the device and sent once.

        Examples:

        `sawbench serve out/c` (this machine only: http://127.0.0.1:8000/)

        `sawbench serve out/c --host 0.0.0.0 --port 8080` (tablets on the lab network: scan
        the printed QR code once per device)

        `sawbench serve out/c --host 0.0.0.0 --https` (the same over HTTPS, so that the
        forms also work offline: install the printed ca.crt on each tablet first)
        """
        from ..campaign import load_campaign
        from ..serve.server import ServeConfig
        from ..serve.server import serve as run

        load_campaign(campaign_dir)  # a clear error before anything binds
        config = ServeConfig(campaign_dir=campaign_dir, host=host, port=port, token=token, new_token=new_token,
                             https=https, tls_cert=tls_cert, tls_key=tls_key)

        def ready(url: str, tls) -> None:
            from ..serve.qr import qr_terminal
            typer.echo(f"serving campaign {campaign_dir} at {url}")
            if qr:
                typer.echo(qr_terminal(url), nl=False)
            if tls is not None and tls.ca is not None:
                typer.echo(f"HTTPS with the campaign's own authority: install {url.split('?')[0]}tls/ca.crt "
                           f"({tls.ca}) on each tablet once, as a CA certificate; its SHA-256 fingerprint is "
                           f"{tls.fingerprint}")
            if config.require_token:
                typer.echo("bound beyond this machine: the address above carries the access token (kept in "
                           f"{campaign_dir / '.sawbench-serve.json'} across restarts; --new-token replaces it); "
                           "share it only with the people recording")
            typer.echo("Ctrl-C to stop")

        run(config, on_ready=ready)
