"""The assistance arms of :mod:`dexshare.experiments.assist` (``dexshare bench assist --arms``): text to blender.

An arm is written as text:

- ``0``: the operator alone (:class:`~dexshare.blend.IdentityBlender`);
- a number γ in (0, 1): :class:`~dexshare.blend.DiffusionBlender` at the fixed γ (k = round(γ K));
- ``1``: the agent alone (the operator's action ignored), reported beside every assisted figure;
- ``auto``: :class:`~dexshare.blend.AdaptiveRatio` (γ = ½ (1 + cos θ)) through the diffusion blender;
- ``confidence``, ``confidence:G``, ``confidence/F``, ``confidence@R``, ``confidence@off`` and their combinations
  in that order (``confidence:G/F@RxM``): :class:`~dexshare.blend.ConfidenceBlender` with the ceiling γ = G
  (default 1), the weight floor F, the support radius R and the support's episodes M (defaults: the
  blender's; ``@off``: no support gate);
- ``share:G``: the diffusion blender at γ = G with the ``share`` map (``gamma_map="share"``: k is the step that
  leaves the human 1 − G of the wrist motion, :func:`~dexshare.blend.influence.share_table` measured on
  :data:`~dexshare.learn.loop.SHARE_TABLE_STATES` evenly spaced frames of 5 scripted-expert episodes, their
  actions as the human's).
- any of these but ``0`` with the suffix ``*N`` (e.g. ``0.5*8``, ``confidence*8``, ``1*8``): its blender with
  ``consensus=N`` (every step blended N times, the medoid executed; ``*1`` is the arm itself).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from dexshare.errors import InvalidFieldError, UnknownChoiceError

if TYPE_CHECKING:
    import numpy as np

    from dexshare.agents import DiffusionAgent
    from dexshare.blend import Blender, ControlRatio

__all__ = ["ARM_FORMS", "arm_blender", "parse_arms"]

ARM_FORMS = (
    "a number in [0, 1]",
    "auto",
    "confidence",
    "confidence:G",
    "confidence/F",
    "confidence@R",
    "confidence@RxM",
    "confidence@off",
    "share:G",
    "any of these but 0 with *N (consensus of N samples)",
)
"""The forms an arm may take (see the module docstring)."""


def parse_arms(text: str | Sequence[str]) -> tuple[str, ...]:
    """The arms of a comma-separated list (see the module docstring), validated; duplicates are refused."""
    items = [a.strip() for a in (text.split(",") if isinstance(text, str) else text) if a.strip()]
    if not items:
        raise InvalidFieldError("arms", text, "a comma-separated list, e.g. 0,0.1,0.25,0.5,auto,confidence,1")
    out: list[str] = []
    for item in items:
        a, n = _consensus_arm(item)
        if a == "auto":
            key = a
        elif a == "confidence" or a.startswith(("confidence:", "confidence/", "confidence@")):
            g, f, r = _confidence_arm(a)
            key = ("confidence" if g == 1.0 else f"confidence:{g:g}") + ("" if f is None else f"/{f:g}")
            key += "" if r is None else "@off" if r == "off" else f"@{r[0]:g}" + ("" if r[1] is None else f"x{r[1]}")
        elif a.startswith("share:"):
            g = _number(a.split(":", 1)[1], a)
            if not 0.0 < g < 1.0:
                raise InvalidFieldError("arms", a, "share:G with G in (0, 1)")
            key = f"share:{g:g}"
        else:
            g = _number(a, a)
            if not 0.0 <= g <= 1.0:
                raise InvalidFieldError("arms", a, "one of " + ", ".join(ARM_FORMS))
            key = f"{g:g}"
        if n > 1 and key == "0":
            raise InvalidFieldError("arms", item, "no *N on the operator alone (0): it calls no agent")
        key += f"*{n}" if n > 1 else ""
        if key in out:
            raise InvalidFieldError("arms", text, f"each arm once ({key!r} is repeated)")
        out.append(key)
    return tuple(out)


def _consensus_arm(arm: str) -> tuple[str, int]:
    """(the arm without its ``*N`` suffix, N) with N = 1 where there is none."""
    base, star, n = arm.partition("*")
    if not star:
        return arm, 1
    if not n.isdigit() or int(n) < 1:
        raise InvalidFieldError("arms", arm, "ARM*N with N an integer >= 1 (samples whose medoid is executed)")
    return base, int(n)


def _confidence_arm(arm: str) -> tuple[float, float | None, tuple[float, int | None] | str | None]:
    """(ceiling γ, weight floor, support gate) of a ``confidence[:G][/F][@R[xM]|@off]`` arm, validated.

    The floor and the gate are None for the blender's defaults; the gate is ``"off"`` for none, else
    (radius R, episodes M or None for the blender's default).
    """
    rest, _, gate = arm.partition("@")
    head, _, fl = rest.partition("/")
    g = _number(head.split(":", 1)[1], arm) if ":" in head else 1.0
    if not 0.0 < g <= 1.0:
        raise InvalidFieldError("arms", arm, "confidence:G with G in (0, 1]")
    f = _number(fl, arm) if fl else None
    if f is not None and not 0.0 <= f < 1.0:
        raise InvalidFieldError("arms", arm, "confidence/F with the floor F in [0, 1)")
    if "@" not in arm:
        return g, f, None
    if gate == "off":
        return g, f, "off"
    radius, _, m = gate.partition("x")
    r = _number(radius, arm)
    episodes = int(_number(m, arm)) if m else None
    if not r > 0.0 or (episodes is not None and (episodes < 1 or str(episodes) != m)):
        raise InvalidFieldError("arms", arm, "confidence@R or @RxM with the radius R > 0 and M an integer >= 1")
    return g, f, (r, episodes)


def _number(text: str, arm: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UnknownChoiceError("arm", arm, ARM_FORMS) from None
    if not math.isfinite(v):
        raise InvalidFieldError("arms", arm, "a finite number")
    return v


def arm_blender(
    arm: str, agent: DiffusionAgent, action_dim: int, table: np.ndarray | None = None
) -> tuple[Blender, ControlRatio]:
    """The blender and control-ratio policy of one arm (``table``: the share table of a ``share:G`` arm)."""
    from dexshare.blend import ConfidenceBlender, DiffusionBlender, FixedRatio, IdentityBlender
    from dexshare.learn.collect import make_ratio

    arm, n = _consensus_arm(arm)
    if arm == "0":
        return IdentityBlender(action_dim), FixedRatio(0.0)
    if arm == "auto":
        return DiffusionBlender(agent, consensus=n), make_ratio("auto", agent)
    if arm.startswith("confidence"):
        g, floor, radius = _confidence_arm(arm)
        kw: dict[str, Any] = {"consensus": n} if floor is None else {"floor": floor, "consensus": n}
        if radius == "off":
            kw["support_radius"] = None
        elif radius is not None:
            kw["support_radius"] = radius[0]
            if radius[1] is not None:
                kw["support_episodes"] = radius[1]
        return ConfidenceBlender(agent, **kw), FixedRatio(g)
    if arm.startswith("share:"):
        if table is None:
            raise InvalidFieldError("table", None, "the measured share table of a share:G arm")
        return DiffusionBlender(agent, share_table=table, consensus=n), FixedRatio(float(arm.split(":", 1)[1]))
    return DiffusionBlender(agent, consensus=n), FixedRatio(float(arm))
