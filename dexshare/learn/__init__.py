"""The joint-learning algorithm (the method's Algorithm 1).

Collect with assistance, keep the valid episodes, fine-tune, repeat.

- :mod:`dexshare.learn.collect`: :func:`collect_episodes` (operator + blender on a task, recorded),
  :func:`evaluate` on held-out seeds, :func:`valid_training_data` (the validity filter);
- :mod:`dexshare.learn.metrics`: per-attempt records, success, horizon and collection speed;
- :mod:`dexshare.learn.loop`: :class:`JointLearningConfig`, :class:`JointLearning`, the rounds.

Names are resolved on first use so that importing this package stays light.
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "EVAL_SEED_OFFSET": "dexshare.learn.collect",
    "collect_episodes": "dexshare.learn.collect",
    "evaluate": "dexshare.learn.collect",
    "make_ratio": "dexshare.learn.collect",
    "valid_training_data": "dexshare.learn.collect",
    "RESET_TIME_S": "dexshare.learn.metrics",
    "CollectionStats": "dexshare.learn.metrics",
    "EpisodeRecord": "dexshare.learn.metrics",
    "collection_speed": "dexshare.learn.metrics",
    "summarize": "dexshare.learn.metrics",
    "AGENT_IDLE_WINDOW": "dexshare.learn.loop",
    "AGENT_OBS_HORIZON": "dexshare.learn.loop",
    "GAMMA_MAPS": "dexshare.learn.loop",
    "JointLearning": "dexshare.learn.loop",
    "JointLearningConfig": "dexshare.learn.loop",
    "JointLearningResult": "dexshare.learn.loop",
    "RoundResult": "dexshare.learn.loop",
    "run_joint_learning": "dexshare.learn.loop",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
