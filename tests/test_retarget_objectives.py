"""Hand-retargeting methods as objectives: the registry, invariants over every registered method, a new method."""

import numpy as np
import pytest

from dexshare.errors import DuplicateNameError, RetargetError, UnknownChoiceError, UnknownRetargetMethodError
from dexshare.retarget import METHODS, RetargetConfig, load_retargeter
from dexshare.retarget.hand import HandRetargeter
from dexshare.retarget.objectives import HAND_OBJECTIVES, HandObjective, ObjectiveTerm, hand_methods
from dexshare.retarget.objectives.base import TIP_INDICES
from dexshare.retarget.objectives.vector import VectorObjective
from dexshare.robot import list_robots, load_robot

HANDS = [r for r in list_robots() if load_robot(r).kind == "hand"]
_RT: dict = {}


def _rt(robot, method):
    if (robot, method) not in _RT:
        _RT[robot, method] = load_retargeter(robot, method)
    return _RT[robot, method]


def test_builtin_methods_are_registered():
    assert set(hand_methods()) == {"vector", "position", "dexpilot"}
    assert set(METHODS) == {*hand_methods(), "gripper", "arm"}
    for name in hand_methods():
        assert issubclass(HAND_OBJECTIVES.get(name), HandObjective)


def test_unknown_method_lists_the_registered_ones():
    with pytest.raises(UnknownRetargetMethodError, match="dexpilot, position, vector") as exc:
        HAND_OBJECTIVES.get("vectr")
    assert isinstance(exc.value, RetargetError) and exc.value.valid == ("dexpilot", "position", "vector")
    robot = load_robot("allegro_right")
    with pytest.raises(UnknownRetargetMethodError, match=r"hand retargeting method 'gripper'.*dexpilot"):
        HandRetargeter(robot, RetargetConfig(method="gripper"))
    with pytest.raises(UnknownChoiceError, match="arm, dexpilot, gripper, position, vector"):
        RetargetConfig(method="vectr")
    with pytest.raises(DuplicateNameError, match="vector"):
        HAND_OBJECTIVES.register("vector", VectorObjective)


@pytest.mark.parametrize("method", sorted(HAND_OBJECTIVES.names()))
@pytest.mark.parametrize("robot", HANDS)
def test_every_method_inverse_mapping_is_exact(robot, method):
    """Before any per-frame adjustment, the targets of ``human_keypoints_for(q)`` are the robot's vectors at q."""
    rt = _rt(robot, method)
    assert len(rt.objective.terms) == rt.terms.n == len(rt.target_names) == len(set(rt.target_names))
    assert np.all(rt.terms.weights > 0) and rt.terms.a.max() < len(rt.terms.frames) > rt.terms.b.max()
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rt.robot.random_q(rng)
        targets = rt.targets(rt._prepare(rt.human_keypoints_for(q)))
        np.testing.assert_allclose(targets, rt.solver.vectors(q), atol=1e-12, rtol=0)


@pytest.mark.parametrize("method", sorted(HAND_OBJECTIVES.names()))
def test_every_method_resets_to_the_same_answers(method):
    """After ``reset`` a method's state (DexPilot's pinches) is forgotten: the same stream gives the same frames."""
    rt = load_retargeter("allegro_right", method)
    human = [rt.human_keypoints_for(rt.robot.random_q(np.random.default_rng(s))) for s in range(4)]
    first = [rt.retarget(h) for h in human]
    rt.reset()
    again = [rt.retarget(h) for h in human]
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a.q, b.q) and a.info == b.info


class _TipsObjective(VectorObjective):
    """A fourth method in a few lines: the vector method on the fingertips alone."""

    def build_terms(self) -> list[ObjectiveTerm]:
        return [t for t in super().build_terms() if t.plus in TIP_INDICES]


def test_a_new_method_is_one_registered_subclass(monkeypatch):
    HAND_OBJECTIVES.names()  # the built-ins first, so that the patch below is undone to them
    monkeypatch.setitem(HAND_OBJECTIVES._items, "tips", _TipsObjective)
    rt = load_retargeter("allegro_right", "tips")
    assert isinstance(rt.objective, _TipsObjective) and rt.terms.n == 4
    assert all(n.endswith("tip-base") for n in rt.target_names)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = rt.robot.random_q(rng)
        human = rt.human_keypoints_for(q)
        rt.reset()
        for _ in range(8):
            res = rt.retarget(human)
        assert res.info["method"] == "tips" and rt.robot.within_limits(res.q, tol=0.0)
        assert np.abs(res.error).max() < 1e-3, res.error
