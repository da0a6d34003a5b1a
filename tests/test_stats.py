"""dexshare.stats: the Wilson interval and the paired difference of two arms on the same seeds."""

import numpy as np
import pytest

from dexshare.errors import InvalidFieldError
from dexshare.stats import paired_difference, wilson_interval


def test_paired_difference_is_the_mean_per_seed_difference_with_a_normal_interval():
    rng = np.random.default_rng(0)
    a, b = rng.random(40) < 0.7, rng.random(40) < 0.4
    out = paired_difference(a, b)
    d = a.astype(float) - b.astype(float)
    half = 1.959964 * d.std(ddof=1) / np.sqrt(d.size)
    assert out["diff"] == round(d.mean(), 4)
    assert out["ci95"] == [round(d.mean() - half, 4), round(d.mean() + half, 4)]


def test_paired_difference_of_identical_arms_is_exactly_zero():
    a = [True, False, True, True]
    assert paired_difference(a, a) == {"diff": 0.0, "ci95": [0.0, 0.0]}


def test_pairing_is_tighter_than_independent_intervals_when_the_arms_agree_on_most_seeds():
    a = np.array([True] * 20 + [False] * 10)
    b = a.copy()
    b[:6] = False  # b fails 6 seeds that a wins, and agrees everywhere else
    lo = paired_difference(a, b)["ci95"][0]
    assert lo > 0.0  # the paired interval excludes 0 ...
    assert wilson_interval(20, 30)[0] < wilson_interval(14, 30)[1]  # ... where the two rates' intervals overlap


@pytest.mark.parametrize("b", [[True, False], [], [[True, False, True]]])
def test_unpaired_outcomes_are_refused(b):
    a = [True, False, True] if b != [] else []
    with pytest.raises(InvalidFieldError, match="equal-length"):
        paired_difference(a, b)
