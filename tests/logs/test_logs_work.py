"""Work integration against closed forms and an independent dense-sampling computation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sawbench.errors import ValidationError
from sawbench.logs import integrate_work, per_joint_work, work_from_power

A, B, OMEGA = 30.0, 4.0, 2 * math.pi * 1.3  # N·m, rad/s, rad/s (gait-like 1.3 Hz)


def closed_form(definition: str, phi: float, periods: int) -> float:
    """Work of one motor with τ = A sin(ωt), q̇ = B sin(ωt + φ), over whole periods 2π/ω.

    The power is p = AB sin(x) sin(x + φ) = AB/2 [cos φ − cos θ] with x = ωt and
    θ = 2x + φ, so dt = dθ / (2ω) and one period of τ spans two periods of θ.
    With c = cos φ and 0 ≤ φ ≤ π, p > 0 where cos θ < c, i.e. θ ∈ (φ, 2π − φ):

    - net: ∫ (c − cos θ) dθ over 2π = 2πc, so per τ-period  W = AB/2 · 2 · 2πc / (2ω) = πABc/ω.
    - positive: ∫_φ^{2π−φ} (c − cos θ) dθ = (2π − 2φ)c + 2 sin φ, so per τ-period
      W⁺ = AB/2 · 2 · [(2π − 2φ)c + 2 sin φ] / (2ω) = AB/ω [(π − φ) cos φ + sin φ].
    - absolute: |p| = 2p⁺ − p, so W| | = AB/ω [(π − 2φ) cos φ + 2 sin φ].

    Checks: φ = 0 gives W⁺ = πAB/ω = ∫ AB sin² (all positive); φ = π gives 0.
    """
    c, s = math.cos(phi), math.sin(phi)
    per_period = {
        "net": math.pi * A * B * c / OMEGA,
        "positive_per_joint": A * B / OMEGA * ((math.pi - phi) * c + s),
        "absolute": A * B / OMEGA * ((math.pi - 2 * phi) * c + 2 * s),
    }[definition]
    return periods * per_period


PHASES = [0.0, 0.4, 1.2, math.pi / 2, 2.5]


def irregular_sinusoids(n: int, periods: int, seed: int):
    """Dense irregular samples (sorted uniform times, both ends included) of τ and q̇ per phase."""
    rng = np.random.default_rng(seed)
    end = periods * 2 * math.pi / OMEGA
    t = np.sort(np.concatenate(([0.0, end], rng.uniform(0.0, end, n - 2))))
    phases = np.array(PHASES)
    tau = A * np.sin(OMEGA * t)[:, None] * np.ones(len(PHASES))
    qd = B * np.sin(OMEGA * t[:, None] + phases[None, :])
    return t, tau, qd


@pytest.mark.parametrize("definition", ["positive_per_joint", "net", "absolute"])
def test_sinusoid_closed_form_irregular_sampling(definition):
    periods = 4
    t, tau, qd = irregular_sinusoids(300_000, periods, seed=3)
    got = per_joint_work(t, tau, qd, definition)
    for j, phi in enumerate(PHASES):
        expected = closed_form(definition, phi, periods)
        if abs(expected) < 1e-9:  # net work at φ = π/2 is zero: compare absolutely
            assert abs(got[j]) < 1e-6 * A * B / OMEGA
        else:
            assert got[j] == pytest.approx(expected, rel=1e-6), (definition, phi)


def test_positive_work_sum_over_motors_is_integrate_work():
    t, tau, qd = irregular_sinusoids(20_000, 2, seed=5)
    per = per_joint_work(t, tau, qd)
    assert integrate_work(t, tau, qd) == pytest.approx(float(per.sum()), rel=1e-15)
    expected = sum(closed_form("positive_per_joint", phi, 2) for phi in PHASES)
    assert integrate_work(t, tau, qd) == pytest.approx(expected, rel=1e-5)


def test_zero_crossing_inside_interval_is_integrated_exactly():
    # p = t − 0.35 on [0, 1] sampled every 0.1 s: the crossing at 0.35 lies between samples.
    # Exact: ∫ max(p, 0) = 0.65²/2, ∫ p = 0.15, ∫ |p| = (0.65² + 0.35²)/2.
    t = np.linspace(0.0, 1.0, 11)
    tau = (t - 0.35)[:, None]
    one = np.ones_like(tau)
    assert integrate_work(t, tau, one) == pytest.approx(0.65**2 / 2, abs=1e-15)
    assert integrate_work(t, tau, one, "net") == pytest.approx(0.15, abs=1e-15)
    assert integrate_work(t, tau, one, "absolute") == pytest.approx((0.65**2 + 0.35**2) / 2, abs=1e-15)
    # Clipping the samples first and then the trapezoid rule gives a different (wrong) value.
    naive = float(np.sum(np.diff(t) * 0.5 * (np.maximum(tau[:-1, 0], 0) + np.maximum(tau[1:, 0], 0))))
    assert abs(naive - 0.65**2 / 2) > 1e-3


def test_matches_dense_resampling_of_the_linear_interpolant():
    # Second method: evaluate the piecewise-linear power on a very fine grid and integrate
    # its clipped values; converges to the exact integral as the grid gets finer.
    rng = np.random.default_rng(11)
    t = np.cumsum(rng.uniform(0.001, 0.02, 200))
    p = rng.normal(0, 5, (200, 3))
    fine = np.linspace(t[0], t[-1], 2_000_001)
    for definition, f in (("positive_per_joint", lambda x: np.maximum(x, 0)), ("absolute", np.abs)):
        got = work_from_power(t, p, definition)
        for j in range(3):
            v = f(np.interp(fine, t, p[:, j]))
            ref = float(np.sum(np.diff(fine) * 0.5 * (v[:-1] + v[1:])))
            assert got[j] == pytest.approx(ref, rel=1e-5)


def test_absolute_is_twice_positive_minus_net_on_random_data():
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.0005, 0.003, 5000))
    tau, qd = rng.normal(0, 20, (5000, 4)), rng.normal(0, 2, (5000, 4))
    pos = per_joint_work(t, tau, qd, "positive_per_joint")
    net = per_joint_work(t, tau, qd, "net")
    ab = per_joint_work(t, tau, qd, "absolute")
    np.testing.assert_allclose(ab, 2 * pos - net, rtol=1e-12)
    # Net work is the plain trapezoid rule of τ·q̇.
    np.testing.assert_allclose(net, np.trapezoid(tau * qd, t, axis=0), rtol=1e-12)


def test_positive_work_is_per_joint_not_of_the_total():
    # Motor 0 delivers 2 W, motor 1 absorbs 2 W for 3 s: the sum of powers is zero, but
    # per-joint positive work counts motor 0's 6 J (one motor braking does not pay the other).
    t = np.linspace(0, 3, 31)
    tau = np.column_stack([np.full(31, 2.0), np.full(31, -2.0)])
    qd = np.ones((31, 2))
    np.testing.assert_allclose(per_joint_work(t, tau, qd), [6.0, 0.0], atol=1e-12)
    assert integrate_work(t, tau, qd, "net") == pytest.approx(0.0, abs=1e-12)
    assert integrate_work(t, tau, qd, "absolute") == pytest.approx(12.0)


def test_window_ends_between_samples_are_interpolated():
    # p = t sampled at 0, 0.5, 1: linear, so interpolation at the ends is exact.
    t = np.array([0.0, 0.5, 1.0])
    p = t[:, None]
    assert work_from_power(t, p, "net", window_s=(0.2, 0.7))[0] == pytest.approx((0.7**2 - 0.2**2) / 2)
    # No sample strictly inside the window.
    assert work_from_power(t, p, "net", window_s=(0.6, 0.9))[0] == pytest.approx((0.9**2 - 0.6**2) / 2)
    # A window on sample times equals integrating the sub-array.
    assert work_from_power(t, p, "net", window_s=(0.5, 1.0))[0] == pytest.approx(0.375)


def test_window_with_sign_change_at_an_interpolated_end():
    # p = t − 0.5 on samples 0 and 1 only; window (0.25, 1): positive part ∫_{0.5}^{1} = 0.125.
    t = np.array([0.0, 1.0])
    p = (t - 0.5)[:, None]
    assert work_from_power(t, p, window_s=(0.25, 1.0))[0] == pytest.approx(0.125, abs=1e-15)


@pytest.mark.parametrize("args, message", [
    ({"definition": "total"}, "unknown work definition 'total'"),
    ({"window_s": (0.5, 0.5)}, "empty window"),
    ({"window_s": (-1.0, 0.5)}, "outside the log's time span"),
])
def test_argument_errors(args, message):
    t = np.linspace(0, 1, 5)
    with pytest.raises(ValidationError, match=message):
        per_joint_work(t, np.ones((5, 2)), np.ones((5, 2)), **args)


def test_shape_and_time_errors():
    t = np.linspace(0, 1, 5)
    with pytest.raises(ValidationError, match="torque_nm has shape"):
        per_joint_work(t, np.ones((5, 2)), np.ones((5, 3)))
    with pytest.raises(ValidationError, match=r"expected shape \(5, motors\)"):
        per_joint_work(t, np.ones((4, 2)), np.ones((4, 2)))
    with pytest.raises(ValidationError, match="not strictly increasing at row 3"):
        per_joint_work(np.array([0, 1, 2, 2, 3.0]), np.ones((5, 1)), np.ones((5, 1)))
    bad = np.ones((5, 2))
    bad[3, 1] = np.nan
    with pytest.raises(ValidationError, match="non-finite value at row 3, motor column 1"):
        per_joint_work(t, bad, np.ones((5, 2)))
