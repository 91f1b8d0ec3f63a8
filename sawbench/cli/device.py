"""``sawbench device``: talk to the impulse applicator (thin layer over :mod:`sawbench.device`).

``sawbench device ...`` loads only this module and the client (``cli/main.py`` registers
just this group for it), so a command starts in a fraction of a second; what a command
needs beyond that (the store, the emulator) is imported inside it.
"""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import typer

from ..device import ImpulseApplicator, list_ports

app = typer.Typer(
    no_args_is_help=True,
    help="Impulse applicator (push device): list ports, check status, tare and calibrate the load cell, arm "
         "and fire.\n\nExample: `sawbench device fire --port /dev/ttyACM0 --duration-ms 300 --arm`",
)

PORT = typer.Option(..., "--port", "-p", help="Serial port of the board, e.g. /dev/ttyACM0 (see `sawbench device ports`).")
TIMEOUT = typer.Option(5.0, "--timeout", min=0.1,
                       help="Seconds to wait for the board: the handshake (through an Uno's reset when the port "
                            "opens) and each reply.")
AS_JSON = typer.Option(False, "--json", help="Print one JSON object.")


def _show(obj: object, as_json: bool) -> None:
    data = dataclasses.asdict(obj) if dataclasses.is_dataclass(obj) else obj
    if as_json:
        typer.echo(json.dumps(data))
    else:
        for key, value in data.items():
            typer.echo(f"{key}: {value}")


def _open(port: str, timeout: float) -> ImpulseApplicator:
    def noise(message: str) -> None:
        typer.echo(f"warning: {message}", err=True)
    return ImpulseApplicator.open(port, timeout=timeout, handshake_timeout=timeout, on_noise=noise)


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
    """Shake hands (HELLO): protocol and firmware version, duration limits, reset cause, and the load
    cell's stored calibration (counts per newton, or none).

    Example: `sawbench device info --port /dev/ttyACM0`
    """
    dev = _open(port, timeout)
    try:
        _show(dev.info, as_json)
    finally:
        dev.close()


@app.command()
def status(port: str = PORT, timeout: float = TIMEOUT, as_json: bool = AS_JSON):
    """Show state, key, e-stop, restart interlock, magnet outputs and their read-back, duration, fault
    and the load cell.

    Example: `sawbench device status --port /dev/ttyACM0 --json`
    """
    dev = _open(port, timeout)
    try:
        _show(dev.status(), as_json)
    finally:
        dev.close()


@app.command()
def arm(port: str = PORT, timeout: float = TIMEOUT):
    """Arm the device (key switch ON, no e-stop; COUPLE grips the rope). Opening the port again
    resets an Uno, which disarms it: to push, use `fire --arm`.

    Example: `sawbench device arm --port /dev/ttyACM0`
    """
    dev = _open(port, timeout)
    try:
        dev.arm()
        typer.echo("ARMED (opening the port again resets an Uno, which disarms it: use `fire --arm`)")
    finally:
        dev.close()


@app.command()
def disarm(port: str = PORT, timeout: float = TIMEOUT):
    """Back to SAFE from ARMED, FIRING (aborts the pull) or RELEASED. An ESTOP or FAULT latch is not
    cleared by this: release the e-stop, then turn the arm key OFF and ON (the device refuses DISARM
    there, 423 or 409).

    Example: `sawbench device disarm --port /dev/ttyACM0`
    """
    dev = _open(port, timeout)
    try:
        dev.disarm()
        typer.echo("SAFE")
    finally:
        dev.close()


@app.command()
def tare(port: str = PORT, timeout: float = TIMEOUT):
    """Zero the load cell with the rope slack (the next 8 readings). Every fire tares by itself; this
    is for checking the load cell. The tare lasts until the board resets.

    Example: `sawbench device tare --port /dev/ttyACM0`
    """
    dev = _open(port, timeout)
    try:
        dev.tare()
        st = dev.status()
        force = "?" if st.force_n is None else f"{st.force_n:.2f} N"
        typer.echo(f"tared: the load cell reads {force} ({'calibrated' if st.calibrated else 'NOT calibrated'})")
    finally:
        dev.close()


@app.command()
def calibrate(port: str = PORT,
              known_mass: float = typer.Option(..., "--known-mass", help="The calibration mass in kg."),
              samples: int = typer.Option(16, "--samples", min=2, max=400,
                                          help="Load-cell readings averaged (80 per second)."),
              timeout: float = TIMEOUT, as_json: bool = AS_JSON):
    """Calibrate the load cell with a known mass: tare with the rope slack, hang the mass, store
    counts per newton in the device's EEPROM (kept across resets) and check the force it then reads.

    Example: `sawbench device calibrate --port /dev/ttyACM0 --known-mass 10`
    """
    from ..device.calibration import calibrate as run

    dev = _open(port, timeout)
    try:
        result = run(dev, known_mass, lambda message: typer.prompt(message, default="", show_default=False,
                                                                   err=True), samples=samples)
    finally:
        dev.close()
    if as_json:
        typer.echo(json.dumps(dict(dataclasses.asdict(result), error_n=result.error_n)))
        return
    typer.echo(f"stored LC_CAL {result.counts_per_newton} counts/N ({result.counts:.0f} ± {result.counts_spread:.0f} "
               f"counts over {result.samples} readings for {result.expected_n:.3f} N); the device now reads "
               f"{result.force_n:.3f} N ({result.error_n:+.3f} N)")


@app.command()
def fire(port: str = PORT,
         duration_ms: int = typer.Option(..., "--duration-ms", "-d", help="Pull duration in ms (device limits apply)."),
         do_arm: bool = typer.Option(False, "--arm", help="Arm first (otherwise the device must already be armed)."),
         timeout: float = TIMEOUT, as_json: bool = AS_JSON):
    """Fire one push and print its record: the commanded duration, the MCU's edge interval and, with a
    live calibrated load cell, the measured duration, force and impulse.

    Example: `sawbench device fire --port /dev/ttyACM0 --duration-ms 300 --arm`
    """
    with _open(port, timeout) as dev:
        result = dev.fire(duration_ms, arm=do_arm)
    if as_json:
        typer.echo(json.dumps(dataclasses.asdict(result)))
        return
    typer.echo(result.summary())


@app.command()
def pulls(campaign_dir: Path = typer.Argument(..., help="Campaign folder."), as_json: bool = AS_JSON):
    """List the pushes fired in `sawbench record DIR --device` that no trial record carries (orphan
    pulls: the trial was skipped or taken again, or its record was not stored), with their time and
    the applicator's record.

    Example: `sawbench device pulls out/c`
    """
    from ..store import Store

    with Store.open(campaign_dir) as store:
        found = store.orphan_pulls()
    if as_json:
        typer.echo(json.dumps(found))
        return
    if not found:
        typer.echo("no orphan pulls")
    for o in found:
        rec = o["pull"].get("record") or {}
        force = rec.get("measured_force_n")
        typer.echo(f"{o['id']}: {o['fired_at']}  {o['trial_id']}  fire #{o['pull'].get('seq')}  "
                   f"{rec.get('commanded_duration_ms', '?')} ms"
                   + (f", {force:.2f} N" if force is not None else ", not measured") + f"  ({o['reason']})")


@app.command()
def emulate(hx711: bool = typer.Option(False, "--hx711", help="Emulate a load cell."),
            load_n: float = typer.Option(0.0, "--load-n", help="Force the emulated load cell reads while pulling."),
            key_on: bool = typer.Option(True, "--key-on/--key-off", help="Arm key switch position.")):
    """Run the real firmware under simavr on a pseudo-terminal (dry run without hardware; needs the
    AVR toolchain); then give the printed port to the other commands with `--port`.

    Example: `sawbench device emulate --hx711 --load-n 98.1`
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
