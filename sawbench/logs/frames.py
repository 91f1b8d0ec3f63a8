"""A tree of coordinate frames from ``/tf`` and ``/tf_static`` messages, evaluated at any time.

Each transform message gives the pose of a ``child`` frame in its ``parent`` frame at a
time. A frame's pose in a fixed ``world`` frame is the composition of the transforms
along the chain from the world down to the frame; between samples a transform is
interpolated (translation linearly, rotation by spherical linear interpolation, with
SciPy's :class:`~scipy.spatial.transform.Slerp`, a maintained implementation of
quaternion algebra). Static transforms hold at every time.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ValidationError
from .bagrows import Rows


@dataclass
class _Edge:
    parent: str
    static: bool
    rows: Rows = field(default_factory=lambda: Rows(7))   # t; x, y, z, qx, qy, qz, qw
    t: np.ndarray | None = None
    xyz: np.ndarray | None = None
    slerp: object = None
    quat: np.ndarray | None = None


class FrameTree:
    """Transforms by child frame; :meth:`pose` resolves a frame into a world frame at given times."""

    def __init__(self, source: str):
        self.source = source
        self.edges: dict[str, _Edge] = {}

    def add(self, parent: str, child: str, t: float, xyz, quat, static: bool = False) -> None:
        """One transform sample: the pose of ``child`` in ``parent`` at time ``t``."""
        parent, child = parent.lstrip("/"), child.lstrip("/")
        edge = self.edges.setdefault(child, _Edge(parent, static))
        if edge.parent != parent:
            raise ValidationError(f"{self.source}: frame {child!r} has two parents, {edge.parent!r} and {parent!r}")
        edge.static = edge.static and static
        edge.rows.add(t, (*xyz, *quat))

    def backward(self) -> dict[str, tuple[str, int, list[str]]]:
        """Moving transforms whose stamps went backwards as they arrived: child -> (parent, count, examples)."""
        return {child: (e.parent, e.rows.backward, e.rows.describe_backward())
                for child, e in self.edges.items() if e.rows.backward and not e.static}

    def finish(self) -> list[str]:
        """Sort and index the samples; returns notes on what was dropped."""
        from scipy.spatial.transform import Rotation, Slerp

        notes = []
        for child, e in self.edges.items():
            arr = np.column_stack([e.rows.time_s, e.rows.values])
            if e.static:
                arr = arr[-1:]
            arr = arr[np.argsort(arr[:, 0], kind="stable")]
            keep = np.ones(arr.shape[0], dtype=bool)
            keep[1:] = np.diff(arr[:, 0]) > 0
            if not keep.all():
                notes.append(f"tf {e.parent} -> {child}: {int((~keep).sum())} sample(s) at a repeated stamp dropped")
            arr = arr[keep]
            norms = np.linalg.norm(arr[:, 4:8], axis=1)
            if np.any(~np.isfinite(norms)) or np.any(norms < 1e-9):
                raise ValidationError(f"{self.source}: tf {e.parent} -> {child}: a rotation is not a quaternion")
            e.t, e.xyz, e.quat = arr[:, 0], arr[:, 1:4], arr[:, 4:8] / norms[:, None]
            if not e.static and arr.shape[0] >= 2:
                e.slerp = Slerp(e.t, Rotation.from_quat(e.quat))
            else:
                e.static = True
        return notes

    def chain(self, frame: str, world: str) -> list[str]:
        """The frames from ``frame`` up to (not including) ``world``; an error when they are not connected."""
        frame, world = frame.lstrip("/"), world.lstrip("/")
        out, cur = [], frame
        while cur != world:
            if cur not in self.edges:
                known = sorted(set(self.edges) | {e.parent for e in self.edges.values()})
                raise ValidationError(
                    f"{self.source}: frame {frame!r} is not connected to {world!r} by the tf messages"
                    + (f" (it stops at {cur!r})" if cur != frame else "")
                    + f"; the frames are: {', '.join(known[:20])}")
            out.append(cur)
            cur = self.edges[cur].parent
            if len(out) > len(self.edges):
                raise ValidationError(f"{self.source}: the tf frames around {frame!r} form a loop")
        return out

    def sample_times(self, frame: str, world: str) -> np.ndarray:
        """Times to sample ``frame`` at: its own transform's samples where every moving link is known."""
        links = [self.edges[c] for c in self.chain(frame, world)]
        moving = [e for e in links if not e.static]
        if not moving:
            raise ValidationError(f"{self.source}: frame {frame!r} never moves in {world!r} (static transforms only)")
        lo, hi = max(e.t[0] for e in moving), min(e.t[-1] for e in moving)
        own = moving[0].t
        return own[(own >= lo) & (own <= hi)]

    def pose(self, frame: str, world: str, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(positions (n, 3), quaternions (n, 4) as x, y, z, w) of ``frame`` in ``world`` at ``times``."""
        from scipy.spatial.transform import Rotation

        times = np.asarray(times, dtype=float)
        pos = np.zeros((times.size, 3))
        rot = Rotation.identity(times.size)
        for child in self.chain(frame, world):   # from the frame upwards: T = T_parent_child ∘ T
            e = self.edges[child]
            if e.static:
                r_e, p_e = Rotation.from_quat(np.repeat(e.quat[-1:], times.size, axis=0)), np.repeat(
                    e.xyz[-1:], times.size, axis=0)
            else:
                if times.min() < e.t[0] or times.max() > e.t[-1]:
                    raise ValidationError(f"{self.source}: tf {e.parent} -> {child} is known from {e.t[0]:g} to "
                                          f"{e.t[-1]:g} s, not at {times.min():g}-{times.max():g} s")
                r_e = e.slerp(times)
                p_e = np.column_stack([np.interp(times, e.t, e.xyz[:, k]) for k in range(3)])
            pos = p_e + r_e.apply(pos)
            rot = r_e * rot
        return pos, rot.as_quat()
