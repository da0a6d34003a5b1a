"""``HandEstimator``: the plug point for anything that turns images (or a simulation) into hand keypoints."""

from __future__ import annotations

import abc
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from dexshare.hand.keypoints import HandKeypoints


@dataclass(frozen=True)
class HandFrame:
    """One frame of an estimator's stream.

    Attributes:
        index: frame number in the source (0-based).
        timestamp: [s] from the source (video time, camera clock or simulation time).
        keypoints: the hand, or ``None`` when no hand was detected in this frame (never zeros).
        info: facts about the frame (e.g. the estimator's handedness label and score).

    """

    index: int
    timestamp: float
    keypoints: HandKeypoints | None
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def detected(self) -> bool:
        """Whether a hand was found in this frame."""
        return self.keypoints is not None


class HandEstimator(abc.ABC):
    """Estimates hand keypoints frame by frame.

    Subclasses implement :meth:`frames` (a stream of :class:`HandFrame`); :meth:`close` releases resources.
    Estimators are context managers.
    """

    @abc.abstractmethod
    def frames(self) -> Iterator[HandFrame]:
        """The stream of frames, in order; a frame without a hand has ``keypoints=None``."""

    def close(self) -> None:  # noqa: B027 - optional hook, most estimators hold nothing
        """Release the estimator's resources (model, camera)."""

    def __enter__(self) -> HandEstimator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[HandFrame]:
        return self.frames()
