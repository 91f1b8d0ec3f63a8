"""The separation check answers as Konis' linear program does, with or without the shortcut."""
import numpy as np
import pytest
from firthmodels import detect_separation

from sawbench.report.verdict import pushmodel


def _lp(data, X) -> bool:
    Xr, yr, _ = data.rows(X)
    try:
        return bool(detect_separation(Xr, yr, fit_intercept=False).separation)
    except np.linalg.LinAlgError:
        return False


def _data(rng, levels: int, reps: int, shift: float, stop_rule: bool):
    J, T, s, ok = [], [], [], []
    for side in (0, 1):
        for j in np.linspace(20, 80, levels):
            for t in (100.0, 200.0):
                for _ in range(reps):
                    p = 1 / (1 + np.exp((j - 50 - shift * side) / 5))
                    J.append(j), T.append(t), s.append(side), ok.append(int(rng.random() < p))
    if stop_rule:  # survive everything below some impulse, fall above: separated data
        ok = [int(j < 50 + 10 * side) for j, side in zip(J, s)]
    return pushmodel._Data(np.array(J), np.array(T), np.array(s), np.array(ok))


@pytest.mark.parametrize("seed", range(12))
def test_shortcut_and_linear_program_agree(seed):
    rng = np.random.default_rng(seed)
    data = _data(rng, levels=int(rng.integers(2, 7)), reps=int(rng.integers(1, 6)), shift=float(rng.normal(0, 8)),
                 stop_rule=seed % 3 == 0)
    for duration, interaction in ((False, False), (True, False), (False, True), (True, True)):
        X = data.design(duration, interaction)
        assert pushmodel._separated(data, X) == _lp(data, X)


def test_separated_data_are_found():
    data = _data(np.random.default_rng(0), levels=6, reps=3, shift=0.0, stop_rule=True)
    assert pushmodel._separated(data, data.design(False, False))


def test_overlapping_data_take_the_shortcut(monkeypatch):
    data = _data(np.random.default_rng(1), levels=6, reps=20, shift=5.0, stop_rule=False)

    def no_lp(*a, **k):
        raise AssertionError("the linear program should not be needed")

    monkeypatch.setattr(pushmodel, "detect_separation", no_lp)
    assert not pushmodel._separated(data, data.design(True, True))
