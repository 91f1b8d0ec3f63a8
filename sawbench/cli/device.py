"""``sawbench device``: talk to the impulse applicator (thin layer over :mod:`sawbench.device`)."""
from __future__ import annotations

import dataclasses
import json
import time

import typer

from ..device import ImpulseApplicator, list_ports

app = typer.Typer(
    no_args_is_help=True,
    help="Impulse applicator (push device): list ports, check status, arm and fire.\n\n"
         "Example: `sawbench device fire --port /dev/ttyACM0 --duration-ms 300 --arm`",
)

PORT = typer.Option(..., "--port", "-p", help="Serial port of the board, e.g. /dev/ttyACM0 (see `sawbench device ports`).")
TIMEOUT = typer.Option(1.0, "--timeout", help="Seconds to wait for each reply.")
AS_JSON = typer.Option(False, "--json", help="Print one JSON object.")


def _show(obj: object, as_json: bool) -> None:
    data = dataclasses.asdict(obj) if dataclasses.is_dataclass(obj) else obj
    if as_json:
        typer.echo(json.dumps(data))
    else:
        for key, value in data.items():
            typer.echo(f"{key}: {value}")


@app.command()
def ports(as_json: bool = AS_JSON):
    """List serial ports; likely Uno/Nano boards are marked with `*`.

    Example: `sawbench device ports`
    """
    found = list_ports()
    if as_json:
        typer.echo(json.dumps([dataclasses.asdict(p) for p in found]))
        return
    if not found:
        typer.echo("no serial ports found")
    for p in found:
        typer.echo(f"{'*' if p.likely_board else ' '} {p.device}  {p.description}  {p.hwid}")


@app.command()
def info(port: str = PORT, timeout: float = TIMEOUT, as_json: bool = AS_JSON):
    """Shake hands (HELLO): protocol and firmware version, duration limits, reset cause.

    Example: `sawbench device info --port /dev/ttyACM0`
    """
    dev = ImpulseApplicator.open(port, timeout=timeout)
    try:
        _show(dev.info, as_json)
    finally:
        dev.close()


@app.command()
def status(port: str = PORT, timeout: float = TIMEOUT, as_json: bool = AS_JSON):
    """Show state, key, e-stop, magnet outputs, duration and fault.

    Example: `sawbench device status --port /dev/ttyACM0 --json`
    """
    dev = ImpulseApplicator.open(port, timeout=timeout)
    try:
        _show(dev.status(), as_json)
    finally:
        dev.close()


@app.command()
def arm(port: str = PORT, timeout: float = TIMEOUT):
    """Arm the device (key switch must be ON; COUPLE grips the rope).

    Example: `sawbench device arm --port /dev/ttyACM0`
    """
    dev = ImpulseApplicator.open(port, timeout=timeout)
    try:
        dev.arm()
        typer.echo("ARMED (opening the port again resets an Uno, which disarms it: use `fire --arm`)")
    finally:
        dev.close()


@app.command()
def disarm(port: str = PORT, timeout: float = TIMEOUT):
    """Back to SAFE from any state; also acknowledges a released e-stop or a fault.

    Example: `sawbench device disarm --port /dev/ttyACM0`
    """
    dev = ImpulseApplicator.open(port, timeout=timeout)
    try:
        dev.disarm()
        typer.echo("SAFE")
    finally:
        dev.close()


@app.command()
def fire(port: str = PORT,
         duration_ms: int = typer.Option(..., "--duration-ms", "-d", help="Pull duration in ms (device limits apply)."),
         do_arm: bool = typer.Option(False, "--arm", help="Arm first (otherwise the device must already be armed)."),
         timeout: float = TIMEOUT, as_json: bool = AS_JSON):
    """Fire one push and print what the device measured (duration, release times, force).

    Example: `sawbench device fire --port /dev/ttyACM0 --duration-ms 300 --arm`
    """
    with ImpulseApplicator.open(port, timeout=timeout) as dev:
        result = dev.fire(duration_ms, arm=do_arm)
    if as_json:
        typer.echo(json.dumps(dataclasses.asdict(result)))
        return
    typer.echo(result.summary())


@app.command()
def emulate(hx711: bool = typer.Option(False, "--hx711", help="Emulate a load cell."),
            load_n: float = typer.Option(0.0, "--load-n", help="Force the emulated load cell reads while pulling."),
            key_on: bool = typer.Option(True, "--key-on/--key-off", help="Arm key switch position.")):
    """Run the real firmware under simavr on a pseudo-terminal (dry run without hardware; needs the AVR toolchain).

    Example: `sawbench device emulate --hx711 --load-n 98.1`  (then use the printed port with `--port`)
    """
    from ..device.emulator import EmulatedApplicator

    with EmulatedApplicator(hx711=hx711 or load_n > 0, key_on=key_on) as emu:
        if load_n > 0:
            emu.load(load_n)
        typer.echo(f"emulated impulse applicator on {emu.port} (Ctrl-C to stop)")
        try:
            while True:
                time.sleep(1)
        except KeyboardInterrupt:
            pass
