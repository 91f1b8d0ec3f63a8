"""A scripted serial port that answers like the impulse applicator (protocol 3), for client tests.

``Board.on[COMMAND]`` overrides an answer: a payload string (``{tag}`` is replaced by the
command's tag), a list of those (one per call, the last one repeats), ``None`` (no answer:
a lost reply) or a callable ``(board, tag, text) -> bytes``.
"""
from __future__ import annotations

import time

from sawbench.device.protocol import crc16

HELLO = ("200 OK tag={tag} proto=3 fw=3.0.0 dev=x min_ms=50 max_ms=1000 tick_us=1000 reset=UNKNOWN lc=0 cal=0 "
         "lc_cal=0 bod_mv=4300 boot=00A1")
STATUS = ("200 OK tag={tag} state={state} dur_ms=300 key=1 interlock=0 estop=0 hold=0 couple=0 fault=NONE "
          "fires={fires} uptime_ms=5 reset=UNKNOWN lc=0 force_cn=-1 cal=0 tare=0 taring=0 lc_raw=0 lc_n=0 "
          "hold_fb=1 couple_fb=1 bod_mv=4300 boot=00A1")


def line(payload: str) -> bytes:
    return payload.encode() + b"*%04X\r\n" % crc16(payload.encode())


def corrupt(raw: bytes) -> bytes:
    """The same line with one bit flipped in its third byte (as the simavr bridge does)."""
    b = bytearray(raw)
    b[2] ^= 0x01
    return bytes(b)


def fired(seq=1, ticks=300, abort="NONE", rb=1, lc=0, cal=0, tare=0, boot="00A1", peak=-1, mean=-1, onset=-1,
          end=-1, imp=-1, n=0):
    return (f"!FIRED boot={boot} seq={seq} dur_ms=300 ticks={ticks} applied_us={ticks * 1000} release_ms=1000 "
            f"decouple_ms={1000 + ticks} abort={abort} rb={rb} lc={lc} cal={cal} tare={tare} peak_cn={peak} "
            f"mean_cn={mean} onset_ms={onset} end_ms={end} impulse_mns={imp} n={n}")


def fields(payload: str) -> dict[str, str]:
    return dict(tok.split("=", 1) for tok in payload.split() if "=" in tok)


class Board:
    """A scripted board. ``bootloader_s``: after opening, input is swallowed this long (DTR reset)."""

    def __init__(self, bootloader_s: float = 0.0, on=None, record=True):
        self.timeout = 0.1
        self.rx = bytearray()
        self.sent: list[str] = []      # commands received, without tag and checksum
        self.tags: list[int | None] = []
        self.opened = time.monotonic()
        self.bootloader_s = bootloader_s
        self.on = dict(on or {})
        self.fires = 0
        self.state = "SAFE"
        self.record = record  # FIRE sends its !FIRED record

    @property
    def in_waiting(self):
        return len(self.rx)

    def reset_input_buffer(self):
        self.rx.clear()

    def write(self, data: bytes):
        if time.monotonic() - self.opened < self.bootloader_s:
            return  # Optiboot swallows it
        for raw in data.split(b"\n"):
            if raw:
                self._handle(raw.decode())

    def _handle(self, raw: str) -> None:
        body = raw.rsplit("*", 1)[0]
        tag = None
        words = body.split()
        if words and words[-1].startswith("#"):
            tag = int(words.pop()[1:])
        text = " ".join(words)
        self.sent.append(text)
        self.tags.append(tag)
        cmd = words[0]
        answer = self.on.get(cmd, "default")
        if isinstance(answer, list):
            answer = answer.pop(0) if len(answer) > 1 else answer[0]
        if answer is None:
            return
        if callable(answer):
            self.rx += answer(self, tag, text)
            return
        if answer != "default":
            self.rx += line(answer.replace("{tag}", str(tag)))
            return
        if cmd == "HELLO":
            self.rx += line(HELLO.format(tag=tag))
        elif cmd == "STATUS":
            self.rx += line(STATUS.format(tag=tag, fires=self.fires, state=self.state))
        elif cmd == "ARM":
            self.state = "ARMED"
            self.rx += line(f"200 OK tag={tag} state=ARMED")
        elif cmd == "FIRE":
            self.fire(tag)
        elif cmd == "LAST":
            self.rx += line(f"200 OK tag={tag}" + fired(seq=self.fires)[len("!FIRED"):])
        else:
            self.rx += line(f"200 OK tag={tag} state={self.state}")

    def fire(self, tag, reply=True):
        self.fires += 1
        self.state = "SAFE"
        if reply:
            self.rx += line(f"200 OK tag={tag} state=FIRING dur_ms=300 seq={self.fires} boot=00A1")
        if self.record:
            self.rx += line(fired(seq=self.fires))

    def flush(self):
        pass

    def read(self, n):
        if not self.rx:
            time.sleep(min(self.timeout, 0.02))
            return b""
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def close(self):
        pass
