import threading

import numpy as np
import pytest

from dexshare.blend import AdaptiveRatio, FixedRatio, ManualRatio
from dexshare.errors import InvalidFieldError, InvalidGammaError, NonFiniteError, ShapeMismatchError


def test_fixed_ratio():
    r = FixedRatio(0.3)
    assert r.gamma == 0.3 and r.update(np.ones(3), -np.ones(3)).gamma == 0.3
    for bad in (-0.01, 1.01, float("nan"), "x"):
        with pytest.raises(InvalidGammaError):
            FixedRatio(bad)


def test_manual_ratio_is_thread_safe_and_never_clips():
    r = ManualRatio(0.0)
    values = [i / 100 for i in range(101)]
    allowed = set(values) | {0.0}

    def setter(vs):
        for v in vs:
            r.set(v)
            assert r.gamma in allowed  # one of the values set, whole: never clipped, never torn

    threads = [threading.Thread(target=setter, args=(values[i::4],)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert r.gamma in values
    r.set(0.9)
    assert r.nudge(0.05) == pytest.approx(0.95)
    with pytest.raises(InvalidGammaError):
        r.nudge(0.1)
    assert r.gamma == pytest.approx(0.95)  # unchanged after the refused nudge
    with pytest.raises(InvalidGammaError):
        r.set(1.2)


def test_adaptive_ratio_angle_law():
    r = AdaptiveRatio(0.5, smoothing=0.0)
    a = np.array([1.0, 2.0, 0.5])
    assert r.update(a, 3 * a).gamma == pytest.approx(1.0)  # same direction: θ = 0
    assert r.update(a, -a).gamma == pytest.approx(0.0)  # opposite: θ = π
    u = r.update(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    assert u.gamma == pytest.approx(0.5) and u.info["theta"] == pytest.approx(np.pi / 2)
    u = r.update(np.array([1.0, 0]), np.array([1.0, 1.0]))
    assert u.gamma == pytest.approx(0.5 * (1 + np.cos(np.pi / 4)))


def test_adaptive_ratio_smoothing_bounds_and_reset():
    r = AdaptiveRatio(0.5, smoothing=0.8, bounds=(0.2, 0.9))
    a = np.array([1.0, 0.0])
    u = r.update(a, a)  # raw 1
    assert u.gamma == pytest.approx(0.8 * 0.5 + 0.2 * 1.0) and not u.info["bounded"]
    for _ in range(50):
        u = r.update(a, a)
    assert u.gamma == 0.9 and u.info["bounded"] and u.info["gamma_raw"] == pytest.approx(1.0)
    for _ in range(80):
        u = r.update(a, -a)
    assert u.gamma == 0.2 and u.info["bounded"]
    r.reset()
    assert r.gamma == 0.5


def test_adaptive_ratio_components_and_scale():
    # dp agrees, fingers disagree: with only dp in the angle γ -> 1; with only fingers γ -> 0
    h = np.array([0.01, 0.0, 0.0, 0.5, 0.5])
    s = np.array([0.01, 0.0, 0.0, -0.5, -0.5])
    assert AdaptiveRatio(smoothing=0.0, components=[0, 1, 2]).update(h, s).gamma == pytest.approx(1.0)
    assert AdaptiveRatio(smoothing=0.0, components=[3, 4]).update(h, s).gamma == pytest.approx(0.0)
    # unscaled, the fingers (radians) dominate the centimetre-sized dp; scaled, both count
    unscaled = AdaptiveRatio(smoothing=0.0).update(h, s).gamma
    scaled = AdaptiveRatio(smoothing=0.0, scale=[0.01, 0.01, 0.01, 0.5, 0.5]).update(h, s).gamma
    assert unscaled < 0.01 and scaled > 0.2
    hand = AdaptiveRatio.for_hand(smoothing=0.0)
    a = np.random.default_rng(0).standard_normal(22)
    assert hand.update(a, a).gamma == pytest.approx(1.0)


def test_adaptive_ratio_undefined_angle_keeps_gamma_and_says_so():
    r = AdaptiveRatio(0.4, smoothing=0.0)
    u = r.update(np.zeros(3), np.ones(3))
    assert u.gamma == 0.4 and u.info["undefined"]


def test_adaptive_ratio_bad_inputs():
    with pytest.raises(InvalidFieldError):
        AdaptiveRatio(smoothing=1.0)
    with pytest.raises(InvalidFieldError):
        AdaptiveRatio(bounds=(0.8, 0.2))
    with pytest.raises(InvalidFieldError):
        AdaptiveRatio(0.1, bounds=(0.2, 0.9))
    with pytest.raises(InvalidFieldError):
        AdaptiveRatio(scale=[1.0, 0.0])
    r = AdaptiveRatio(scale=[1.0, 1.0, 1.0])
    with pytest.raises(ShapeMismatchError):
        r.update(np.ones(4), np.ones(4))
    with pytest.raises(ShapeMismatchError):
        AdaptiveRatio().update(np.ones(3), np.ones(4))
    with pytest.raises(NonFiniteError):
        AdaptiveRatio().update(np.array([1.0, np.nan]), np.ones(2))
    with pytest.raises(ShapeMismatchError):
        AdaptiveRatio(components=[5]).update(np.ones(3), np.ones(3))
