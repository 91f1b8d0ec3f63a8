"""Rows of numbers read from a bag, one message at a time, kept compact.

A long recording holds millions of messages; keeping each one's deserialised object (or a
tuple of Python floats) costs a kilobyte or two per message. :class:`Rows` keeps a time
and a fixed number of values per message in float64 arrays, preallocated to the count the
bag's index gives and grown in steps otherwise, so a million messages of twelve joints
take about 200 MB, and only the rows around a known window need to be kept at all. It also
watches the order of the stamps as they arrive: a stamp earlier
than the one before it (two publishers with their own clocks, a clock that jumped) is
counted with its first examples, so the reader can refuse it rather than re-sort silently.
"""
from __future__ import annotations

import numpy as np


class Rows:
    """A growing (time, values) table; see the module docstring.

    ``keep`` (start, end): only the rows a measurement over that span needs are kept: the
    first row of the stream, the last one before ``start``, every one inside, and the first
    one after ``end`` (the stamps arrive in order, or the stream is refused anyway).
    """

    def __init__(self, width: int, capacity: int = 0, keep: tuple[float, float] | None = None):
        self.width = width
        self._t = np.empty(max(capacity, 16))
        self._v = np.empty((self._t.size, width))
        self.n = 0
        self.keep = keep
        self._last = -np.inf
        self._past_end = False
        self.backward = 0                          # stamps earlier than the previous one
        self.examples: list[tuple[float, float]] = []   # (previous, this) of the first few

    def add(self, t: float, values) -> None:
        """Append one message's time and values (anything of length ``width``)."""
        if t < self._last:
            self.backward += 1
            if len(self.examples) < 5:
                self.examples.append((float(self._last), float(t)))
        self._last = t
        if self.keep is not None:
            if t < self.keep[0] and self.n == 2 and self._t[1] < self.keep[0]:
                self._t[1] = t  # the latest row before the span replaces the one before it
                self._v[1] = values
                return
            if t > self.keep[1]:
                if self._past_end:
                    return
                self._past_end = True
        if self.n == self._t.size:
            grow = max(16, self.n // 2)
            self._t = np.concatenate([self._t, np.empty(grow)])
            self._v = np.concatenate([self._v, np.empty((grow, self.width))])
        self._t[self.n] = t
        self._v[self.n] = values
        self.n += 1

    @property
    def time_s(self) -> np.ndarray:
        """The times, in arrival order (a view, no copy)."""
        return self._t[: self.n]

    @property
    def values(self) -> np.ndarray:
        """The values (n, width), in arrival order (a view, no copy)."""
        return self._v[: self.n]

    def describe_backward(self) -> list[str]:
        """The first stamps that went backwards, for an error message."""
        return [f"{t:.9f} s after {prev:.9f} s" for prev, t in self.examples]
