"""Noise on the serial line, through the real firmware under simavr: another program opens the
same port and writes to it (ModemManager's AT probes, a second terminal, binary garbage). The
device answers it with untagged refusals; the client must skip them, push exactly once and
keep every record."""
from __future__ import annotations

import os
import random
import threading

import pytest

from .conftest import board, connect

PROBES = [b"AT\r", b"ATZ\r\n", b"AT+CGSN\r\n", b"ATE0V1\r", b"AT+GCAP\r\n", b"~x~\x7e\x00"]


def garbage(n: int, seed: int) -> bytes:
    """``n`` bytes of modem probes and binary noise (with a line end now and then)."""
    rng = random.Random(seed)
    out = bytearray()
    while len(out) < n:
        if rng.random() < 0.3:
            out += rng.choice(PROBES)
        else:
            out += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 160)))
    return bytes(out[:n])


def write_all(port: str, data: bytes) -> None:
    """Write ``data`` into ``port`` as a second program would (the pty has room for a few kB)."""
    fd = os.open(port, os.O_WRONLY | os.O_NOCTTY)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    finally:
        os.close(fd)


def pulls(emu) -> list[int]:
    return [e.value for e in emu.edges() if e.channel == "HOLD"]


def test_10_kb_of_garbage_before_a_fire_costs_nothing(firmware_built):
    with board(firmware_built, hx711=True) as emu:
        emu.load(98.1)
        noise: list[str] = []
        with connect(emu.port, on_noise=noise.append) as dev:
            dev.set_load_cell_calibration(1000)
            blob = garbage(10_240, seed=1)
            assert b"\n" in blob and blob.count(b"\n") < 200
            write_all(emu.port, blob)
            result = dev.fire(300, arm=True)  # its commands queue behind the garbage
            st = dev.status()
            skipped = dict(dev.link.noise())
    assert result.abort is None and result.ticks == 300 and result.seq == 1
    assert result.measured and result.peak_force_n == pytest.approx(98.1, abs=0.05)
    assert st.fires == 1 and pulls(emu) == [1, 0]  # one push
    # the device answered the garbage's lines; the client skipped those answers and said so
    assert skipped["stale_replies"] >= 10, skipped
    assert noise and "stale replies" in noise[0]


def test_modem_probes_during_fires_lose_no_pull(firmware_built):
    """AT probes every 20 ms of the board's time while three pushes are fired."""
    with board(firmware_built, hx711=True) as emu:
        emu.load(98.1)
        stop = threading.Event()

        def prober():
            rng = random.Random(2)
            fd = os.open(emu.port, os.O_WRONLY | os.O_NOCTTY)
            try:
                while not stop.is_set():
                    os.write(fd, rng.choice(PROBES))
                    emu.wait_sim(20)
            finally:
                os.close(fd)

        with connect(emu.port) as dev:
            dev.set_load_cell_calibration(1000)
            t = threading.Thread(target=prober)
            t.start()
            try:
                results = [dev.fire(200, arm=True) for _ in range(3)]
            finally:
                stop.set()
                t.join()
            st = dev.status()
            skipped = dev.link.noise()
    assert [r.seq for r in results] == [1, 2, 3] and st.fires == 3
    assert all(r.abort is None and r.ticks == 200 and r.measured for r in results)
    assert pulls(emu) == [1, 0] * 3
    assert skipped["stale_replies"] > 0
