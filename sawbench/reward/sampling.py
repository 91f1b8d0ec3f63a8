"""Drawing an episode's commands, pushes and randomized physics from a :class:`~sawbench.reward.recipe.Recipe`.

Every sampler takes a ``numpy.random.Generator`` and returns arrays over the episode's
control steps, so a training environment (or a test) can replay an episode from its seed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .recipe import CATEGORIES, CATEGORY_COMPONENTS, Recipe, push_duration_steps


def _steps(duration_s: float, dt: float) -> int:
    if duration_s <= 0 or dt <= 0:
        raise ValueError(f"duration_s ({duration_s}) and dt ({dt}) must be positive")
    return int(round(duration_s / dt))


@dataclass(frozen=True)
class CommandSchedule:
    """The commands of one episode, one row per control step."""

    #: ``(n_steps, 3)``: ``[c_x, c_y, c_yaw]`` (m/s, m/s, rad/s).
    command: np.ndarray
    #: ``(n_steps,)``: index into :data:`~sawbench.reward.recipe.CATEGORIES`.
    category: np.ndarray
    #: Steps at which a new command begins (the first is 0).
    starts: np.ndarray


def sample_commands(recipe: Recipe, rng: np.random.Generator, duration_s: float | None = None,
                    dt: float | None = None) -> CommandSchedule:
    """Commands for ``duration_s`` (default: the recipe's episode) at period ``dt`` (default:
    the recipe's control period): a category drawn uniformly from the recipe's, values
    uniform in its ranges for the components the category uses, held for a whole number of
    steps drawn uniformly from ``commands.window_steps``."""
    c = recipe.commands
    dt = recipe.control.dt_s if dt is None else dt
    n = _steps(recipe.episode.duration_s if duration_s is None else duration_s, dt)
    command, category, starts = np.zeros((n, 3)), np.zeros(n, dtype=int), []
    allowed = [CATEGORIES.index(name) for name in c.categories]
    dead = np.array([c.dead_zone.x_mps, c.dead_zone.y_mps, c.dead_zone.yaw_radps])
    weights = None if c.category_weights is None else np.asarray(c.category_weights) / sum(c.category_weights)
    t = 0
    while t < n:
        length = int(rng.integers(c.window_steps[0], c.window_steps[1] + 1))
        cat = allowed[int(rng.integers(len(allowed)) if weights is None else rng.choice(len(allowed), p=weights))]
        value = np.array([rng.uniform(*c.x_mps), rng.uniform(*c.y_mps), rng.uniform(*c.yaw_radps)])
        value = value * np.array(CATEGORY_COMPONENTS[CATEGORIES[cat]])
        value[np.abs(value) <= dead] = 0.0       # the dead zone (none unless the recipe gives one)
        command[t:t + length] = value
        category[t:t + length] = cat
        starts.append(t)
        t += length
    return CommandSchedule(command, category, np.array(starts, dtype=int))


@dataclass(frozen=True)
class PushSchedule:
    """The pushes of one episode: per step, and as a list of events."""

    #: ``(n_steps, 3)``: force on the base (N, world frame), 0 where no push is under way.
    force: np.ndarray
    #: ``(k,)``: step at which each push starts.
    start: np.ndarray
    #: ``(k,)``: control steps each push lasts.
    duration_steps: np.ndarray
    #: ``(k, 3)``: each push's force vector (N).
    force_vector: np.ndarray


def random_directions(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    """``(n, 3)`` unit vectors, uniform in the ground plane (``horizontal``) or over the sphere (``sphere``)."""
    if kind == "horizontal":
        angle = rng.uniform(0.0, 2 * np.pi, n)
        return np.stack([np.cos(angle), np.sin(angle), np.zeros(n)], axis=-1)
    if kind == "sphere":
        v = rng.standard_normal((n, 3))
        return v / np.linalg.norm(v, axis=-1, keepdims=True)
    raise ValueError(f"unknown push direction {kind!r} (horizontal, sphere)")


def sample_pushes(recipe: Recipe, rng: np.random.Generator, duration_s: float | None = None,
                  dt: float | None = None) -> PushSchedule:
    """Pushes for ``duration_s`` at period ``dt`` (defaults: the recipe's): at each step with
    no push under way one starts with probability ``pushes.probability_per_step``; its force
    is uniform in ``force_n``, its duration uniform over the whole steps of ``duration_s``,
    its direction as ``pushes.direction`` says."""
    p = recipe.pushes
    dt = recipe.control.dt_s if dt is None else dt
    n = _steps(recipe.episode.duration_s if duration_s is None else duration_s, dt)
    lo, hi = push_duration_steps(p, dt)
    if hi < lo:
        raise ValueError(f"pushes.duration_s {list(p.duration_s)} holds no whole number of {dt} s steps")
    draws = rng.random(n) < p.probability_per_step
    force = np.zeros((n, 3))
    starts, lengths, vectors = [], [], []
    t = 0
    while t < n:
        if not draws[t]:
            t += 1
            continue
        length = int(rng.integers(lo, hi + 1))
        vec = rng.uniform(*p.force_n) * random_directions(rng, 1, p.direction)[0]
        force[t:t + length] = vec
        starts.append(t)
        lengths.append(length)
        vectors.append(vec)
        t += length
    return PushSchedule(force, np.array(starts, dtype=int), np.array(lengths, dtype=int),
                        np.array(vectors, dtype=float).reshape(-1, 3))


def sample_domain(recipe: Recipe, rng: np.random.Generator, physics_dt_s: float | None = None,
                  n_bodies: int | None = None, n_dofs: int | None = None) -> dict[str, float | int | np.ndarray]:
    """One draw of the recipe's domain randomization (docs/reward.md, "Training recipes").

    Keys, drawn in this order: ``friction_scale``, ``mass_scale``, ``damping_scale``,
    ``com_offset_m``, ``delay_steps`` (control steps), then ``torque_delay_steps`` (physics
    steps of ``physics_dt_s``, default the recipe's ``control.pd_dt_s``), ``motor_strength``,
    ``pd_gain_scale``, ``floor_tilt_rad`` (roll, pitch), ``contact_stiffness_scale``,
    ``spring_scale``. With ``per_body``, ``mass_scale`` is one scale per body
    (``n_bodies``), ``damping_scale`` one per dof (``n_dofs``) and ``com_offset_m`` one offset
    per body (``(n_bodies, 3)``); else one scale each and the base's offset (a 3-vector).
    """
    d = recipe.domain_randomization
    if d.per_body and (n_bodies is None or n_dofs is None):
        raise ValueError(f"recipe {recipe.name!r} draws per body: give n_bodies and n_dofs")
    bodies = n_bodies if d.per_body else None
    out: dict[str, float | int | np.ndarray] = {
        "friction_scale": float(rng.uniform(*d.friction_range)),
        "mass_scale": _uniform(rng, d.mass_scale_range, bodies),
        "damping_scale": _uniform(rng, d.damping_scale_range, n_dofs if d.per_body else None),
        "com_offset_m": rng.uniform(-d.com_offset_m, d.com_offset_m, (bodies, 3) if d.per_body else 3),
        "delay_steps": int(rng.integers(d.delay_steps_range[0], d.delay_steps_range[1] + 1)),
    }
    dt = recipe.control.pd_dt_s if physics_dt_s is None else float(physics_dt_s)
    lo, hi = delay_steps_of(d.torque_delay_s, dt)
    out["torque_delay_steps"] = int(rng.integers(lo, hi + 1))
    out["motor_strength"] = float(rng.uniform(*d.motor_strength_range))
    out["pd_gain_scale"] = float(rng.uniform(*d.pd_gain_scale_range))
    out["floor_tilt_rad"] = rng.uniform(-d.floor_tilt_rad, d.floor_tilt_rad, 2)
    out["contact_stiffness_scale"] = float(rng.uniform(*d.contact_stiffness_scale_range))
    out["spring_scale"] = float(rng.uniform(*d.spring_scale_range))
    return out


def _uniform(rng: np.random.Generator, bounds: tuple[float, float], n: int | None):
    return float(rng.uniform(*bounds)) if n is None else rng.uniform(bounds[0], bounds[1], n)


def delay_steps_of(delay_s: tuple[float, float], dt: float) -> tuple[int, int]:
    """The whole numbers of ``dt`` steps a delay range (s) holds: ``[ceil(lo/dt), floor(hi/dt)]``
    (at least the nearest whole number to ``lo/dt`` when the range holds none)."""
    lo = int(np.ceil(delay_s[0] / dt - 1e-9))
    hi = int(np.floor(delay_s[1] / dt + 1e-9))
    return (lo, hi) if hi >= lo else (int(round(delay_s[0] / dt)),) * 2
