"""The exception tree, part: dataset errors (see :mod:`dexshare.errors`)."""

from __future__ import annotations

from collections.abc import Iterable

from dexshare.errors._core import DexshareError, _choices


# -------------------------------------------------------------------------------------------------- datasets
class DatasetError(DexshareError):
    """Base of the datasets layer (``dexshare.datasets``): a LeRobot v3.0 dataset cannot be written or read."""


class DatasetNotFoundError(DatasetError, FileNotFoundError):
    """The folder does not hold a dataset (no ``meta/info.json``)."""

    def __init__(self, root: str, *, hint: str = "") -> None:
        self.root = root
        super().__init__(f"no dataset at {root} (meta/info.json is missing)" + (f"; {hint}" if hint else ""))


class DatasetCorruptError(DatasetError):
    """The files of a dataset disagree with each other (the message says which and how)."""

    def __init__(self, root: str, problem: str) -> None:
        self.root = root
        self.problem = problem
        super().__init__(f"dataset {root} is inconsistent: {problem}")


class DatasetLockedError(DatasetError):
    """Another writer holds the dataset's lock; only one writer may append at a time (readers never take it)."""

    def __init__(self, root: str, holder: str = "") -> None:
        self.root, self.holder = root, holder
        by = f" ({holder})" if holder else ""
        super().__init__(
            f"dataset {root} is open for writing by another DatasetWriter{by}; close it, or use another folder"
        )


class DatasetFileError(DatasetCorruptError):
    """A file of the dataset is missing, truncated, or not in its format (parquet, JSON)."""

    def __init__(self, root: str, path: str, problem: str, expected: str) -> None:
        self.path, self.expected = path, expected
        super().__init__(root, f"{path}: {problem}; expected {expected}")


class DatasetInfoError(DatasetCorruptError, ValueError):
    """``meta/info.json`` lacks a field, has one of the wrong type, or disagrees with the data files."""

    def __init__(self, root: str, field: str, value: object, expected: str) -> None:
        self.field, self.value, self.expected = field, value, expected
        super().__init__(root, f"meta/info.json {field} = {value!r} is invalid: expected {expected}")


class DatasetBusyError(DatasetError, TimeoutError):
    """A reader or a commit waited too long for the dataset's commit lock (its holder does not release it)."""

    def __init__(self, root: str, waited_s: float, lock: str) -> None:
        self.root, self.waited_s = root, waited_s
        super().__init__(f"dataset {root}: waited {waited_s:.0f} s for {lock}; end or resume its holder and retry")


class DatasetPermissionError(DatasetError, PermissionError):
    """The dataset folder (or the folder it is to be created in) cannot be written."""

    def __init__(self, root: str, folder: str, reason: str) -> None:
        self.root, self.folder = root, folder
        super().__init__(f"dataset {root} cannot be written: {folder} is not writable ({reason}); give a writable one")


class DatasetMismatchError(DatasetError, ValueError):
    """An existing dataset was reopened with a different fps, robot type or feature set."""

    def __init__(self, root: str, what: str, existing: object, given: object) -> None:
        self.root = root
        self.what = what
        self.existing = existing
        self.given = given
        super().__init__(f"dataset {root} has {what} {existing!r}, but the writer was given {given!r}")


class UnknownFeatureError(DatasetError, KeyError):
    """A frame or query names a feature the dataset does not have."""

    def __init__(self, feature: str, valid: Iterable[str]) -> None:
        self.feature = feature
        self.valid = tuple(valid)
        super().__init__(f"unknown feature {feature!r}; valid features: {_choices(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class MissingFeatureError(DatasetError, ValueError):
    """A frame lacks a feature that every frame of the dataset must have."""

    def __init__(self, feature: str, required: Iterable[str]) -> None:
        self.feature = feature
        self.required = tuple(required)
        super().__init__(f"frame lacks feature {feature!r}; every frame needs: {_choices(self.required)}")


class InvalidFrameError(DatasetError, ValueError):
    """A frame value has the wrong shape or type, or is not finite."""

    def __init__(self, feature: str, value: object, expected: str) -> None:
        self.feature = feature
        self.value = value
        self.expected = expected
        super().__init__(f"feature {feature!r}: got {value}; expected {expected}")


class EpisodeStateError(DatasetError, RuntimeError):
    """A writer call came out of order (ending an empty episode, writing after close)."""


class EpisodeNotFoundError(DatasetError, IndexError):
    """An episode index is outside the dataset."""

    def __init__(self, index: object, total: int) -> None:
        self.index = index
        self.total = total
        valid = f"0 .. {total - 1}" if total else "(none: the dataset has no episodes)"
        super().__init__(f"episode {index!r} does not exist; valid episode indices: {valid}")
