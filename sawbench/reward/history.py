"""History-dependent fields of a :class:`~sawbench.reward.state.RewardState`.

Two ways to the same numbers: the ``*_series`` functions take whole traces (time on
axis 0, any robot axes after it), :class:`ContactTracker` is updated one step at a time
(for a stepping environment). Conventions shared by both:

- before the first sample both feet are taken to be in contact (episodes start standing),
  so a foot in the air at sample 0 lifted off at sample 0 and no touchdown happens at 0;
- a foot airborne at samples ``s .. t-1`` and in contact at ``t`` touches down at ``t``
  with air time ``(t − s)·dt``;
- time since single contact at sample ``t`` is ``(t − s)·dt`` for the last sample
  ``s ≤ t`` with exactly one foot in contact, ``inf`` if there was none.
"""
from __future__ import annotations

import numpy as np

from . import quaternions as quat


def _check_contact(contact: np.ndarray) -> np.ndarray:
    contact = np.asarray(contact, dtype=bool)
    if contact.ndim < 1 or contact.shape[-1] != 2:
        raise ValueError(f"feet contact: expected shape (..., 2) (left, right), got {contact.shape}")
    return contact


def time_since_single_contact_series(contact: np.ndarray, dt: float) -> np.ndarray:
    """``(T, ...)`` seconds since exactly one foot was in contact, from ``contact`` ``(T, ..., 2)``."""
    contact = _check_contact(contact)
    single = contact.sum(axis=-1) == 1
    idx = np.arange(single.shape[0]).reshape((-1,) + (1,) * (single.ndim - 1))
    last = np.maximum.accumulate(np.where(single, idx, -1), axis=0)
    return np.where(last >= 0, (idx - last) * float(dt), np.inf)


def touchdown_series(contact: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(touchdown, air_time)``, both ``(T, ..., 2)``, from ``contact`` ``(T, ..., 2)``.

    ``air_time`` is the flight that ends at the touchdown (0 where there is none).
    """
    contact = _check_contact(contact)
    before = np.concatenate([np.ones_like(contact[:1]), contact[:-1]], axis=0)
    touchdown = contact & ~before
    idx = np.arange(contact.shape[0]).reshape((-1,) + (1,) * (contact.ndim - 1))
    # last sample in contact strictly before t (the assumed contact before the start is -1)
    last_contact = np.maximum.accumulate(np.where(contact, idx, -1), axis=0)
    last_before = np.concatenate([np.full_like(last_contact[:1], -1), last_contact[:-1]], axis=0)
    air = (idx - (last_before + 1)) * float(dt)
    return touchdown, np.where(touchdown, air, 0.0)


def previous_series(x: np.ndarray) -> np.ndarray:
    """``x`` shifted one step along axis 0, its first sample repeated (the previous action)."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([x[:1], x[:-1]], axis=0)


def acceleration_series(velocity: np.ndarray, dt: float) -> np.ndarray:
    """Backward difference ``(v_t − v_{t−1}) / dt`` along axis 0 (0 at the first sample)."""
    v = np.asarray(velocity, dtype=float)
    return (v - previous_series(v)) / float(dt)


def heading_target(yaw_rate_command: np.ndarray, dt: float, initial_heading: np.ndarray | float = 0.0) -> np.ndarray:
    """Commanded heading at each sample: ``initial + dt·Σ_{k<t} c_yaw[k]`` along axis 0 (rad).

    The heading the robot would have at time ``t·dt`` had it turned exactly at the commanded
    rate from the start; the orientation terms compare the base's yaw with it.
    """
    c = np.asarray(yaw_rate_command, dtype=float)
    turned = np.concatenate([np.zeros_like(c[:1]), np.cumsum(c, axis=0)[:-1]], axis=0) * float(dt)
    return np.asarray(initial_heading, dtype=float) + turned


def to_heading_frame(vec_world: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """World vectors ``(..., 3)`` (or ``(..., 2)``) turned into the base's heading frame."""
    v = np.asarray(vec_world, dtype=float)
    yaw = quat.yaw_of(base_quat)
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = v[..., 0], v[..., 1]
    out = np.stack([c * x + s * y, -s * x + c * y], axis=-1)
    return np.concatenate([out, v[..., 2:]], axis=-1)


def rpy_in_heading_frame(body_quat: np.ndarray, base_quat: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (z-y-x Euler, rad) of bodies ``(..., K, 4)`` (the feet: ``K = 2``)
    relative to the heading frame of ``base_quat`` ``(..., 4)``: the ``feet_rpy`` field."""
    return quat.euler_zyx(quat.relative_to_heading(body_quat, base_quat))


class ContactTracker:
    """Carries the contact history of robots stepped one control step at a time.

    ``ContactTracker(dt, shape=(N,))`` for ``N`` robots; :meth:`update` with this step's
    contact ``(N, 2)`` returns what :func:`time_since_single_contact_series` and
    :func:`touchdown_series` give for the same samples. :meth:`reset` starts episodes
    again (all robots, or those where ``mask`` is true).
    """

    def __init__(self, dt: float, shape: tuple = ()):
        self.dt = float(dt)
        self.shape = tuple(shape)
        self.reset()

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Forget the history (of the robots where ``mask``, or all)."""
        if mask is None or not hasattr(self, "_prev"):
            self._prev = np.ones(self.shape + (2,), dtype=bool)
            self._air = np.zeros(self.shape + (2,))
            self._since = np.full(self.shape, np.inf)
            return
        mask = np.asarray(mask, dtype=bool)
        self._prev[mask] = True
        self._air[mask] = 0.0
        self._since[mask] = np.inf

    def update(self, contact: np.ndarray, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(time_since_single_contact, touchdown, air_time)`` after this step's ``contact``.

        With ``rows`` (indices into the first axis of ``shape``), only those robots took a
        step: ``contact`` is theirs, ``(len(rows), 2)``, and so are the results.
        """
        contact = _check_contact(contact)
        if rows is None:
            if contact.shape != self.shape + (2,):
                raise ValueError(f"feet contact: expected shape {self.shape + (2,)}, got {contact.shape}")
            prev, air, since = self._prev, self._air, self._since
        else:
            rows = np.asarray(rows, dtype=int)
            if contact.shape != (len(rows), 2):
                raise ValueError(f"feet contact: expected shape {(len(rows), 2)}, got {contact.shape}")
            prev, air, since = self._prev[rows], self._air[rows], self._since[rows]
        touchdown = contact & ~prev
        air_time = np.where(touchdown, air, 0.0)
        air = np.where(contact, 0.0, air + self.dt)
        single = contact.sum(axis=-1) == 1
        since = np.where(single, 0.0, since + self.dt)
        if rows is None:
            self._prev, self._air, self._since = contact.copy(), air, since
        else:
            self._prev[rows], self._air[rows], self._since[rows] = contact, air, since
        return since.copy(), touchdown, air_time
