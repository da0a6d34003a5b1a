"""LeRobot v3.0 datasets: an atomic, crash-safe writer and a reader of committed episodes.

- :mod:`dexshare.datasets.writer`: :class:`DatasetWriter`; :mod:`dexshare.datasets.reader`: :class:`DexshareDataset`;
- :mod:`dexshare.datasets.lerobot_format`: the on-disk format (features, info, stats, episode metadata);
- :mod:`dexshare.datasets._atomic`: the locks, atomic commits and atomic creation.

Names are resolved on first use (pyarrow is imported only when dataset code runs).
"""

from __future__ import annotations

from dexshare._lazy import lazy_exports

_LAZY: dict[str, str] = {
    "DatasetWriter": "dexshare.datasets.writer",
    "DexshareDataset": "dexshare.datasets.reader",
    "EpisodeInfo": "dexshare.datasets._files",
    "Feature": "dexshare.datasets.lerobot_format",
    "dexshare_features": "dexshare.datasets.lerobot_format",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
