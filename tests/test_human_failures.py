"""The SimulatedHuman's failure modes: each changes behaviour in the direction and at the rate documented."""

from __future__ import annotations

import numpy as np
import pytest

from dexshare.operators.human import SimulatedHuman, resolve_skill
from dexshare.operators.skill import (
    EXPERT,
    LAPSE_S,
    MAX_SEVERITY,
    RELEASE_OPEN_S,
    TRACKER_DRIFT_RAD_PER_M,
    TRACKER_DRIFT_TAU_S,
    VIEW_DIR_WORLD,
    FailureModes,
    SkillLevel,
    at_severity,
)
from dexshare.sim import make

HZ = 20.0


@pytest.fixture(scope="module")
def push():
    task = make("gripper_push_cube")
    yield task
    task.close()


@pytest.fixture(scope="module")
def pick():
    task = make("gripper_pick_place")
    yield task
    task.close()


def _modes(skill: SkillLevel, seed: int = 0) -> FailureModes:
    f = FailureModes(skill, HZ)
    f.reset(np.random.default_rng(seed))
    return f


def test_tracker_drift_is_an_ou_process_with_the_documented_spread_and_correlation_time():
    f = _modes(SkillLevel(tracker_drift_m=0.01))
    xs = []
    for _ in range(40_000):
        f.step_drift()
        xs.append(f.drift_p.copy())
    x = np.array(xs)
    assert x.std(axis=0) == pytest.approx([0.01] * 3, rel=0.15)
    lag = round(TRACKER_DRIFT_TAU_S * HZ)  # one correlation time
    corr = [np.corrcoef(x[:-lag, k], x[lag:, k])[0, 1] for k in range(3)]
    assert np.mean(corr) == pytest.approx(np.exp(-1.0), abs=0.08)
    one = [np.corrcoef(x[:-1, k], x[1:, k])[0, 1] for k in range(3)]
    assert min(one) > 0.95  # slow: not frame-to-frame jitter
    assert f.drift_r.std() < 0.2  # rotation drift tied to it by TRACKER_DRIFT_RAD_PER_M
    assert TRACKER_DRIFT_RAD_PER_M > 0


def test_drift_makes_the_estimated_wrist_differ_from_the_true_one(push):
    """Without vision noise the SDK's estimated wrist is off the true hand wrist by exactly the drift."""
    errs = {}
    for drift in (0.0, 0.02):
        op = SimulatedHuman(push, SkillLevel("d", tracker_drift_m=drift), noise=None, seed=1)
        obs, info = push.reset(seed=3)
        op.reset(3)
        e = []
        for _ in range(30):
            out = op.act(obs, info)
            assert np.allclose(out.info["wrist_error_m"], out.info["drift_m"], atol=1e-9)
            e.append(np.linalg.norm(out.info["wrist_error_m"]))
            obs, _, _, _, info = push.step(out.action)
        errs[drift] = float(np.mean(e))
    assert errs[0.0] < 1e-9
    assert errs[0.02] > 0.005


def test_depth_misjudgement_scales_the_separation_along_the_line_of_sight(push):
    op = SimulatedHuman(push, SkillLevel("d", depth_error=0.3), noise=None, seed=0)
    op.reset(0)
    op.failures.depth_e = -0.3  # underestimation by 30 %
    obs, _ = push.reset(seed=0)
    seen = op.perceive(obs)
    layout = dict(push.spec.obs_layout)
    names = [n for n, _ in push.spec.obs_layout]

    def seg(o, name):
        at = sum(layout[n] for n in names[: names.index(name)])
        return np.asarray(o[at : at + layout[name]], dtype=float)

    w = seg(obs, "wrist_pos")
    d_true, d_seen = seg(obs, "cube_pos") - w, seg(seen, "cube_pos") - w
    v = VIEW_DIR_WORLD
    assert d_seen @ v == pytest.approx(0.7 * (d_true @ v), abs=1e-6)
    perp = lambda d: d - (d @ v) * v  # noqa: E731
    assert np.allclose(perp(d_seen), perp(d_true), atol=1e-6)
    assert np.allclose(seg(seen, "cube_pos_from_wrist"), d_seen, atol=1e-6)
    assert np.allclose(seg(seen, "wrist_pos"), w)  # the wrist is seen where it is


def test_closure_shortfall_is_drawn_per_grasp_and_opens_the_grip():
    f = _modes(SkillLevel(closure_error=0.3))
    us = []
    for _ in range(3000):
        c, released = f.grip(1.0)
        assert not released and c == pytest.approx(1.0 - f.closure_u)
        f.grip(1.0)  # the same grasp: the same shortfall
        assert f.grip(1.0)[0] == pytest.approx(c)
        us.append(f.closure_u)
        f.grip(0.0)  # released by the intent: the next grasp draws anew
    assert np.mean(us) == pytest.approx(0.3 * np.sqrt(2 / np.pi), rel=0.08)
    assert _modes(SkillLevel()).grip(0.9) == (0.9, False)


def test_gripper_closes_less_than_intended_with_a_closure_error(pick):
    op = SimulatedHuman(pick, SkillLevel("c", closure_error=0.5), noise=None, seed=2)
    obs, info = pick.reset(seed=2)
    op.reset(2)
    short = []
    for _ in range(pick.horizon):
        out = op.act(obs, info)
        if out.info["closure_shortfall"] > 0.05 and not out.info["early_release"] and out.info["attending"]:
            short.append(out.info["decision"][6] - out.info["intent"][6])
        obs, _, te, tr, info = pick.step(out.action)
        if te or tr:
            break
    assert short and min(short) > 0.0  # the commanded width is wider than the intent's


def test_early_release_happens_at_the_documented_rate_and_lasts_the_documented_time():
    rate = 0.5
    f = _modes(SkillLevel(release_rate_hz=rate))
    released = np.array([f.grip(1.0)[1] for _ in range(60_000)])
    onsets = int(np.sum(released[1:] & ~released[:-1]))
    holding_steps = int(np.sum(~released))
    edges = np.flatnonzero(np.diff(np.r_[0, released.astype(int), 0]))
    lengths = set((edges[1::2] - edges[::2]).tolist()[:-1])  # the last run may be cut by the end
    p = 1.0 - np.exp(-rate / HZ)
    assert onsets / holding_steps == pytest.approx(p, rel=0.1)
    k = round(RELEASE_OPEN_S * HZ)
    assert min(lengths) == k and all(n % k == 0 for n in lengths)  # back-to-back releases join
    assert _modes(SkillLevel(release_rate_hz=rate)).grip(0.2) == (0.2, False)  # nothing held: nothing dropped


def test_lapses_of_attention_have_the_documented_rate_and_duration():
    rate = 0.2
    f = _modes(SkillLevel(lapse_rate_hz=rate))
    att = np.array([f.attending() for _ in range(100_000)])
    runs, n = [], 0
    for a in att:
        if not a:
            n += 1
        elif n:
            runs.append(n)
            n = 0
    k = round(LAPSE_S * HZ)
    assert min(runs) == k and all(n % k == 0 for n in runs)  # back-to-back lapses join
    expected = rate * LAPSE_S / (1 + rate * LAPSE_S)  # fraction of time in a lapse (renewal)
    assert 1 - att.mean() == pytest.approx(expected, rel=0.15)


def test_during_a_lapse_the_hand_holds_still(push):
    op = SimulatedHuman(push, SkillLevel("l", lapse_rate_hz=2.0), noise=None, seed=0)
    obs, info = push.reset(seed=1)
    op.reset(1)
    lapsed = 0
    for _ in range(60):
        out = op.act(obs, info)
        if not out.info["attending"]:
            lapsed += 1
            assert np.allclose(out.info["intent"][:6], 0.0)
        obs, _, te, tr, info = push.step(out.action)
        if te or tr:
            break
    assert lapsed > 0


def test_severity_scales_every_failure_mode_and_lowers_success(push):
    lo, hi = at_severity(0.0), at_severity(MAX_SEVERITY)
    for name in ("tracker_drift_m", "depth_error", "closure_error", "release_rate_hz", "lapse_rate_hz"):
        assert getattr(lo, name) == 0.0 and getattr(hi, name) > 0.0
    wins = []
    for skill in (lo, hi):
        op = SimulatedHuman(push, skill, seed=0)
        ok = 0
        for seed in range(3):
            obs, info = push.reset(seed=seed)
            op.reset(seed)
            for _ in range(push.horizon):
                obs, _, te, tr, info = push.step(op.act(obs, info).action)
                if te or tr:
                    break
            ok += bool(info["success"])
        wins.append(ok)
    assert wins[0] > wins[1]


def test_named_levels_bracket_typical(push):
    typical = resolve_skill("typical", "gripper_push_cube")
    novice = resolve_skill("novice", "gripper_push_cube")
    for name in ("tracker_drift_m", "depth_error", "closure_error", "release_rate_hz", "lapse_rate_hz"):
        assert getattr(EXPERT, name) <= getattr(typical, name) <= getattr(novice, name)
    assert EXPERT.reaction_time_s <= typical.reaction_time_s <= novice.reaction_time_s
