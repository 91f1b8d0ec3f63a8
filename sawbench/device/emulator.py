"""Run the real impulse-applicator firmware under simavr, on a pseudo-terminal.

The bridge program (``make simavr-bridge`` in ``firmware/impulse_applicator``) loads
the AVR ELF, bridges UART0 to a pty and lets this class drive the board's inputs
(key, e-stop, fire button, load cell) and see the magnet outputs with their
simulated and wall-clock times. Handy for tests and for a dry run without hardware::

    with EmulatedApplicator() as emu:
        with ImpulseApplicator.open(emu.port) as dev:
            dev.fire(300, arm=True)
"""
from __future__ import annotations

import fcntl
import os
import queue
import shutil
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from sawbench.device.errors import DeviceError

ELF = "build/avr/impulse_applicator.elf"
BRIDGE = "build/simavr_bridge"


def firmware_dir() -> Path:
    """``$SAWBENCH_FIRMWARE_DIR`` or ``firmware/impulse_applicator`` of this checkout."""
    env = os.environ.get("SAWBENCH_FIRMWARE_DIR")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "firmware" / "impulse_applicator"


def toolchain_missing() -> str | None:
    """Why the emulator cannot be built here, or None if it can."""
    for tool in ("make", "avr-gcc", "avr-g++", "avr-size", "gcc"):
        if shutil.which(tool) is None:
            return f"{tool} not found (apt-get install gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev libelf-dev)"
    for header in ("/usr/include/simavr/sim_avr.h", "/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h"):
        if not Path(header).exists():
            return f"{header} missing (apt-get install libsimavr-dev arduino-core-avr)"
    if not (firmware_dir() / "Makefile").exists():
        return f"firmware sources not found in {firmware_dir()}"
    return None


ACTIVE_LOW_BUILD = "build/active_low"


def build(targets: tuple[str, ...] = ("all", "simavr-bridge"), *, make_vars: tuple[str, ...] = ()) -> None:
    """Build the firmware and the bridge (serialised across processes with a lock file).

    ``make_vars`` (e.g. ``("BUILD=build/active_low", "EXTRA_DEFS=-DIA_OUTPUT_ACTIVE_LOW=1")``)
    builds a variant of the firmware in its own folder.
    """
    fw = firmware_dir()
    (fw / "build").mkdir(exist_ok=True)
    with open(fw / "build" / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        proc = subprocess.run(["make", "-C", str(fw), *make_vars, *targets], capture_output=True, text=True)
    if proc.returncode:
        raise DeviceError(f"building the firmware failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")


@dataclass(frozen=True)
class Edge:
    """One change of a magnet channel output."""

    channel: str  # "HOLD" or "COUPLE"
    value: int
    sim_us: int   # the MCU's time (its resonator)
    wall_us: int
    true_us: int  # real time (differs from sim_us by the resonator error, ``clock_ppm``)


class EmulatedApplicator:
    """One simulated board; see the module docstring. Start with ``start()`` or ``with``."""

    def __init__(self, *, speed: float = 1.0, hx711: bool = False, key_on: bool = True, build_first: bool = True,
                 dtr_reset_ms: int | None = None, bootloader: str = "none", clock_ppm: float = 0.0,
                 efuse: int | None = None, active_low: bool = False):
        """``dtr_reset_ms``: reset the MCU whenever the port is opened, with a bootloader that
        ignores input for that long (a stock Uno); ``bootloader``: "none", "stock" (Optiboot
        4.4, passes no reset cause) or "r2" (Optiboot 8); ``clock_ppm``: resonator error;
        ``efuse``: the extended fuse the firmware reads (default 0xFC, brown-out at 4.3 V);
        ``active_low``: the firmware built with ``IA_OUTPUT_ACTIVE_LOW=1`` driving a power
        stage that energises on LOW (built in ``build/active_low``)."""
        self.speed, self.hx711, self.key_on_at_start, self.build_first = speed, hx711, key_on, build_first
        self.dtr_reset_ms, self.bootloader, self.clock_ppm, self.efuse = dtr_reset_ms, bootloader, clock_ppm, efuse
        self.active_low = active_low
        self.resets = 0
        self.reset_causes: list[str] = []  # "DTR" (port opened), "WATCHDOG", "EXTERNAL", "BROWNOUT", "POWER"
        self.port = ""
        self._proc: subprocess.Popen[str] | None = None
        self._acks: queue.Queue[str] = queue.Queue()
        self._times: queue.Queue[tuple[int, int]] = queue.Queue()
        self._latency: queue.Queue[dict[str, float]] = queue.Queue()
        self._edges: list[Edge] = []
        self._lock = threading.Lock()

    def start(self) -> "EmulatedApplicator":
        fw = firmware_dir()
        if self.build_first:
            build()
        elf = fw / ELF
        if self.active_low:
            build(("all",), make_vars=(f"BUILD={ACTIVE_LOW_BUILD}", "EXTRA_DEFS=-DIA_OUTPUT_ACTIVE_LOW=1"))
            elf = fw / ACTIVE_LOW_BUILD / "avr" / "impulse_applicator.elf"
        cmd = [str(fw / BRIDGE), "--speed", str(self.speed), "--bootloader", self.bootloader,
               "--clock-ppm", str(self.clock_ppm)] + (["--hx711"] if self.hx711 else [])
        if self.active_low:
            cmd.append("--active-low")
        if self.efuse is not None:
            cmd += ["--efuse", f"{self.efuse:02X}"]
        if self.dtr_reset_ms is not None:
            cmd += ["--dtr-reset", str(int(self.dtr_reset_ms))]
        cmd.append(str(elf))
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                      text=True, bufsize=1)
        first = self._proc.stdout.readline() if self._proc.stdout else ""
        if not first.startswith("PTY "):
            self.stop()
            raise DeviceError(f"simavr bridge did not start: {first!r}")
        self.port = first.split(maxsplit=1)[1].strip()
        threading.Thread(target=self._reader, daemon=True).start()
        # Power-up with the key OFF (the firmware reads it OFF within 20 ms, so no restart
        # interlock), then the key ON as an operator turns it; both on the simulated clock.
        self.wait_until_sim(60_000)
        if self.key_on_at_start:
            self.key(True)
        self.wait_sim(40)
        return self

    def _reader(self) -> None:
        assert self._proc and self._proc.stdout
        for line in self._proc.stdout:
            parts = line.split()
            if not parts:
                continue
            kv = dict(p.split("=", 1) for p in parts if "=" in p)
            if parts[0] == "ACK":
                self._acks.put(line.strip())
            elif parts[0] == "EDGE":
                with self._lock:
                    self._edges.append(Edge(parts[1], int(parts[2]), int(kv["sim_us"]), int(kv["wall_us"]),
                                            int(kv.get("true_us", kv["sim_us"]))))
            elif parts[0] == "RESET":
                with self._lock:
                    self.resets += 1
                    self.reset_causes.append(parts[1])
            elif parts[0] == "LATENCY":
                self._latency.put({k: float(v) for k, v in kv.items()})
            elif parts[0] == "TIME":
                self._times.put((int(kv["sim_us"]), int(kv["wall_us"])))

    def _control(self, line: str, timeout: float = 30.0) -> None:
        if not self._proc or self._proc.poll() is not None or not self._proc.stdin:
            raise DeviceError("simavr bridge is not running")
        self._proc.stdin.write(line + "\n")
        self._proc.stdin.flush()
        try:
            ack = self._acks.get(timeout=timeout)
        except queue.Empty:
            raise DeviceError(f"simavr bridge did not acknowledge {line!r}") from None
        if not ack.startswith("ACK " + line):
            raise DeviceError(f"simavr bridge answered {ack!r} to {line!r}")

    # ---- the outside world ----
    def key(self, on: bool) -> None:
        self._control(f"SET KEY {int(on)}")

    def estop(self, pressed: bool = True) -> None:
        self._control(f"SET ESTOP {int(pressed)}")

    def button(self, pressed: bool) -> None:
        self._control(f"SET FIRE {int(pressed)}")

    def supply(self, on: bool) -> None:
        """Coil supply of the power stage (off: both drains read LOW on A0/A1)."""
        self._control(f"SET SUPPLY {int(on)}")

    def mosfet(self, channel: str, ok: bool) -> None:
        """``ok=False``: the ``HOLD`` or ``COUPLE`` MOSFET stays open when driven."""
        self._control(f"SET {channel.upper()}_MOSFET {int(ok)}")

    def load_cell_dropout(self, dropped: bool = True) -> None:
        """The HX711 stops converting (DOUT stays high), like a loose wire."""
        self._control(f"HX DROP {int(dropped)}")

    def load(self, newtons: float) -> None:
        """Force the load cell reads while the weight pulls the rope (enables the HX711)."""
        self._control(f"LOAD {newtons:g}")

    def hang(self, newtons: float) -> None:
        """Force the load cell reads at rest, e.g. a calibration mass hung on it (enables the HX711)."""
        self._control(f"HANG {newtons:g}")

    def reset(self, cause: str) -> None:
        """Reset the MCU: ``WATCHDOG``, ``EXTERNAL`` (the reset pin; with ``dtr_reset_ms`` the
        bootloader delay follows), ``BROWNOUT`` or ``POWER`` (a power cycle: RAM is lost,
        EEPROM kept). The bootloader hands over as after every reset."""
        self._control(f"RESET {cause.upper()}")

    def reset_during_load_cell_read(self, pulse: int) -> None:
        """Reset the MCU (its reset pin, as a DTR edge does) at the ``pulse``-th clock pulse
        (1..25) of the next HX711 read, so the read is abandoned midway: the moment a port
        opened at a random instant can land on a real board."""
        if not 1 <= pulse <= 25:
            raise ValueError(f"pulse {pulse}: an HX711 read has pulses 1..25")
        self._control(f"HX RESET AT {pulse}")

    # ---- fault injection ----
    def pause(self) -> None:
        self._control("PAUSE")

    def resume(self) -> None:
        self._control("RESUME")

    def mute(self, on: bool = True) -> None:
        self._control(f"MUTE {int(on)}")

    def inject(self, text: str) -> None:
        """Send ``text`` + CRLF to the host as if the device had sent it."""
        self._control(f"INJECT {text}")

    def corrupt_next_line(self, starting_with: str = "") -> None:
        """Flip one bit in the next line the device sends (that starts with ``starting_with``, two characters)."""
        self._control(f"CORRUPT {starting_with[:2]}".rstrip())

    def unplug(self) -> None:
        """Kill the board: the pty vanishes, like pulling the USB cable."""
        if self._proc and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait(timeout=5)

    # ---- observation ----
    def edges(self) -> list[Edge]:
        with self._lock:
            return list(self._edges)

    def clock(self) -> tuple[int, int]:
        """(simulated us, wall us) since the bridge started."""
        if not self._proc or not self._proc.stdin:
            raise DeviceError("simavr bridge is not running")
        self._proc.stdin.write("TIME\n")
        self._proc.stdin.flush()
        try:
            return self._times.get(timeout=30)
        except queue.Empty:
            raise DeviceError("simavr bridge did not report its clock") from None

    def latency(self) -> dict[str, float]:
        """Tick-interrupt entry latency since the last call: ``n``, ``p50_us``, ``p99_us``,
        ``p999_us``, ``max_us`` (Timer1 compare to its vector, in simulated µs)."""
        if not self._proc or not self._proc.stdin:
            raise DeviceError("simavr bridge is not running")
        self._proc.stdin.write("LATENCY\n")
        self._proc.stdin.flush()
        try:
            return self._latency.get(timeout=30)
        except queue.Empty:
            raise DeviceError("simavr bridge did not report the latency") from None

    def wait_sim(self, ms: float, timeout: float = 120.0) -> None:
        """Sleep until the simulated board has run ``ms`` more milliseconds (robust on a busy host)."""
        self.wait_until_sim(self.clock()[0] + int(ms * 1000), timeout)

    def wait_until_sim(self, sim_us: int, timeout: float = 120.0) -> None:
        """Sleep until the simulated clock reads ``sim_us``; ``timeout`` only catches a board
        that stopped advancing (a loaded host runs it slower, never wrongly)."""
        deadline = time.monotonic() + timeout
        while self.clock()[0] < sim_us:
            if time.monotonic() > deadline:
                raise DeviceError("simulated board is not advancing")
            time.sleep(0.01)

    def wait_edges(self, count: int, timeout: float = 30.0) -> list[Edge]:
        deadline = time.monotonic() + timeout
        while len(self.edges()) < count and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.edges()

    def stop(self) -> None:
        if self._proc:
            if self._proc.poll() is None:
                self._proc.kill()
            self._proc.wait(timeout=5)
            for stream in (self._proc.stdin, self._proc.stdout):
                try:
                    if stream:
                        stream.close()
                except OSError:
                    pass
            self._proc = None

    def __enter__(self) -> "EmulatedApplicator":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
