"""Experiments on top of the SDK: the joint-learning study, downstream policy learning and their reports.

- :mod:`dexshare.experiments.study`: :func:`run_study` (unassisted vs assisted, per skill level) and
  :func:`run_downstream` (policies trained on human-only vs shared-control data);
- :mod:`dexshare.experiments.assist`: :func:`run_assist` (assistance arms on the same held-out seeds);
- :mod:`dexshare.experiments.report`: the HTML report and figures of a run.

Nothing below this layer imports it.
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "AssistConfig": "dexshare.experiments.assist",
    "run_assist": "dexshare.experiments.assist",
    "DownstreamConfig": "dexshare.experiments.study",
    "StudyConfig": "dexshare.experiments.study",
    "run_downstream": "dexshare.experiments.study",
    "run_study": "dexshare.experiments.study",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
