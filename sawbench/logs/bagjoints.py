"""``sensor_msgs/JointState`` messages of a bag: effort (τ) and velocity (ω) per joint, the motor
log of the energy metric (paper Metric 5).

Each message is read into compact rows (:class:`~sawbench.logs.bagrows.Rows`) per publisher
and list of joint names, never kept as an object. Then, before anything is integrated:

- **one publisher per joint.** Two publishers of the same joint would be interleaved into one
  series (energy off by half or worse): that is an error naming them, unless ``ros.publisher``
  picks one (a ROS 1 caller id, or ``connection N`` as the error lists them). Joints split
  over publishers (legs from one driver, arms from another) are fine;
- **stamps in order.** A header stamp earlier than the one before it, from the same
  publisher, is an error (``stamp: receive`` orders by arrival instead), as a CSV log with
  time going backwards is;
- repeated messages with the same stamp and values are dropped (noted); the same stamp with
  different values is an error.

Joints sampled at the same times form one :class:`~sawbench.logs.motorlog.MotorLog`, integrated
by the same code as a CSV log.
"""
from __future__ import annotations

import fnmatch

import numpy as np

from ..errors import ValidationError
from .bagfile import JOINT_STATE, Opened, backward_error, check_topic, publisher_name, stamp_of
from .bagrows import Rows
from .formats import RosSpec
from .motorlog import MotorLog, close_matches


def dedupe(source: str, what: str, t: np.ndarray, values: np.ndarray, notes: list[str]
           ) -> tuple[np.ndarray, np.ndarray]:
    """Sort by time (only when needed); drop repeated samples with equal values; refuse equal
    times with different values."""
    steps = np.diff(t)
    if np.any(steps < 0):
        order = np.argsort(t, kind="stable")
        t, values = t[order], values[order]
        steps = np.diff(t)
    same_t = np.flatnonzero(steps == 0) + 1
    if same_t.size:
        differ = [i for i in same_t if not np.array_equal(values[i], values[i - 1], equal_nan=True)]
        if differ:
            raise ValidationError(
                f"{source}: {what}: {len(differ)} message(s) carry the same stamp as the previous one with different "
                "values (two publishers on one topic with one clock?); set stamp: receive to order them by arrival",
                [f"t = {t[i]:.9f} s: {values[i - 1].tolist()} then {values[i].tolist()}" for i in differ[:5]])
        keep = np.ones(t.size, dtype=bool)
        keep[same_t] = False
        notes.append(f"{what}: {same_t.size} repeated message(s) with the same stamp and values dropped")
        t, values = t[keep], values[keep]
    return t, values


def _capacity(opened: Opened, conn, keep: tuple[float, float] | None) -> int:
    """Rows to allocate for a connection: its message count, or its share inside ``keep``."""
    count = int(conn.msgcount)
    span_s = (opened.end_ns - opened.start_ns) * 1e-9
    if keep is None or span_s <= 0:
        return count
    return min(count, int(count * (keep[1] - keep[0]) / span_s * 1.05) + 64)


def _read(source: str, opened: Opened, ros: RosSpec, conns: list, keep: tuple[float, float] | None
          ) -> dict[tuple[int, tuple[str, ...]], Rows]:
    """Rows (t, τ..., ω...) per (connection, joint names), in arrival order (only around ``keep``)."""
    topic = ros.joint_states
    msgtype = opened.topics[topic][0]
    streams: dict[tuple[int, tuple[str, ...]], Rows] = {}
    first_of: dict[int, bool] = {}
    for conn, t_ns, raw in opened.messages(conns):
        msg = opened.deserialize(raw, msgtype)
        names, eff, vel = tuple(msg.name), msg.effort, msg.velocity
        if len(eff) and len(vel) and len(eff) == len(vel) == len(names):
            key = (conn.id, names)
            rows = streams.get(key)
            if rows is None:  # the index's count for the connection's first list of names
                capacity = 0 if first_of.get(conn.id) else _capacity(opened, conn, keep)
                rows = streams[key] = Rows(2 * len(names), capacity, keep)
                first_of[conn.id] = True
            rows.add(stamp_of(msg, t_ns, opened.start_ns, ros), np.concatenate((eff, vel)))
            continue
        t = stamp_of(msg, t_ns, opened.start_ns, ros)
        for arr, label in ((eff, "effort"), (vel, "velocity")):
            if len(arr) and len(arr) != len(names):
                raise ValidationError(f"{source}: {topic}: the message at t = {t:.6f} s names {len(names)} joints "
                                      f"but has {len(arr)} {label} values")
        # else a position-only message (or effort without velocity): no power in it
    return streams


def _one_publisher_per_joint(source: str, topic: str, ros: RosSpec, conns: list,
                             streams: dict[tuple[int, tuple[str, ...]], Rows]) -> None:
    by_id = {c.id: c for c in conns}
    if ros.publisher is not None:
        chosen = [c.id for c in conns if publisher_name(c) == ros.publisher]
        if not chosen:
            raise ValidationError(f"{source}: {topic}: no publisher {ros.publisher!r} (ros.publisher); the topic's "
                                  f"publishers are: {', '.join(publisher_name(c) for c in conns)}")
        for key in [k for k in streams if k[0] not in chosen]:
            del streams[key]
        return
    publishers: dict[str, set[int]] = {}
    for conn_id, names in streams:
        for name in names:
            publishers.setdefault(name, set()).add(conn_id)
    shared = {j: ids for j, ids in publishers.items() if len(ids) > 1}
    if shared:
        names = sorted({publisher_name(by_id[i]) for ids in shared.values() for i in ids})
        raise ValidationError(
            f"{source}: {topic}: {len(shared)} joint(s) are published by more than one publisher "
            f"({', '.join(names)}); their samples would be interleaved into one series. Pick the one to measure "
            "with ros.publisher in the log format (e.g. publisher: " + repr(names[0]) + ")",
            [f"{j}: {', '.join(sorted(publisher_name(by_id[i]) for i in ids))}" for j, ids in sorted(shared.items())[:8]])


def joint_groups(source: str, opened: Opened, ros: RosSpec, notes: list[str],
                 keep: tuple[float, float] | None = None) -> list[MotorLog]:
    """The joint states of ``ros.joint_states`` as motor groups (see the module docstring); [] if absent.

    ``keep`` (start, end): the window the energy will be measured over is known already;
    only the samples it needs are kept (:class:`~sawbench.logs.bagrows.Rows`).
    """
    topic = ros.joint_states
    conns = check_topic(opened, source, topic, JOINT_STATE, "energy")
    if conns is None:
        return []
    streams = _read(source, opened, ros, conns, keep)
    if not streams:
        raise ValidationError(f"{source}: {topic}: no message carries both effort and velocity")
    _one_publisher_per_joint(source, topic, ros, conns, streams)
    by_id = {c.id: c for c in conns}
    for (conn_id, _), rows in streams.items():
        if rows.backward and ros.stamp == "header":
            who = f" from {publisher_name(by_id[conn_id])}" if len(conns) > 1 else ""
            raise backward_error(source, f"{topic}{who}", rows.backward, rows.describe_backward())
    joints = list(dict.fromkeys(name for _, names in streams for name in names))
    if ros.joints is not None:
        chosen = [j for j in joints if any(fnmatch.fnmatchcase(j, pat) for pat in ros.joints)]
        absent = [pat for pat in ros.joints if not any(fnmatch.fnmatchcase(j, pat) for j in joints)]
        if absent:
            raise ValidationError(f"{source}: {topic}: no joint matches {', '.join(absent)}; the joints with effort "
                                  f"and velocity are: {', '.join(joints)}",
                                  [f"{pat}: not in the bag{close_matches(pat, joints)}" for pat in absent])
        joints = chosen
    return _groups(source, topic, ros, streams, set(joints), notes)


def _groups(source: str, topic: str, ros: RosSpec, streams: dict[tuple[int, tuple[str, ...]], Rows],
            wanted: set[str], notes: list[str]) -> list[MotorLog]:
    """Joints sampled at the same times as one MotorLog each.

    The usual bag (one list of joint names per publisher) is used as read, without a copy;
    only a joint that comes in several lists of names is gathered from them and re-sorted.
    """
    seen = [name for _, names in streams for name in names if name in wanted]
    shared = {name for name in seen if seen.count(name) > 1} if len(streams) > 1 else set()
    parts: list[tuple[list[str], np.ndarray, np.ndarray, np.ndarray]] = []   # (names, t, τ, ω)
    gathered: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for (_, names), rows in streams.items():
        k = len(names)
        own = [j for j, name in enumerate(names) if name in wanted and name not in shared]
        if own:
            t, v = dedupe(source, f"{topic} ({', '.join(names)})", rows.time_s, rows.values, notes)
            if len(own) == k:
                parts.append((list(names), t, v[:, :k], v[:, k:]))
            else:
                parts.append(([names[j] for j in own], t, v[:, own], v[:, [k + j for j in own]]))
        for j, name in enumerate(names):
            if name in shared:
                gathered.setdefault(name, []).append((rows.time_s, rows.values[:, [j, k + j]]))
    for name, pieces in gathered.items():
        t, v = dedupe(source, f"{topic} joint {name}", np.concatenate([p[0] for p in pieces]),
                      np.concatenate([p[1] for p in pieces]), notes)
        parts.append(([name], t, v[:, :1], v[:, 1:]))
    merged: list[list] = []   # parts sampled at the same times, together
    for part in parts:
        for m in merged:
            if m[0][1].shape == part[1].shape and np.array_equal(m[0][1], part[1]):
                m.append(part)
                break
        else:
            merged.append([part])
    out = []
    for members in merged:
        t = members[0][1]
        names = [n for m in members for n in m[0]]
        tau = members[0][2] if len(members) == 1 else np.column_stack([m[2] for m in members])
        omega = members[0][3] if len(members) == 1 else np.column_stack([m[3] for m in members])
        if ros.effort.scale_to_si != 1.0:
            tau = tau * ros.effort.scale_to_si
        if ros.velocity_scale_to_si != 1.0:
            omega = omega * ros.velocity_scale_to_si
        out.append(MotorLog(
            time_s=t, torque_nm=tau, velocity_rad_s=omega, motor_names=names, source=f"{source} {topic}", files=[],
            locate=lambda r, names=names: f"sample {r} of the joints {', '.join(names)}",
            columns={**{f"{n}.torque_nm": f"{n} effort" for n in names},
                     **{f"{n}.velocity_rad_s": f"{n} velocity" for n in names}}))
    if len(out) > 1:
        notes.append(f"{topic}: joints sampled at {len(out)} different sets of times; each set is integrated on "
                     "its own samples")
    return out
