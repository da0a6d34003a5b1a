"""Where dexshare finds its data: robot configs, simulation assets, and the example-robot-data package."""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

from dexshare.errors import MissingDependencyError

_PACKAGE_DIR = Path(__file__).resolve().parent


def _data_root(name: str) -> Path:
    # A wheel carries the folders inside the package (dexshare/_data/<name>); a source checkout or an editable
    # install finds them at the repository root.
    for candidate in (_PACKAGE_DIR / "_data" / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    return _PACKAGE_DIR.parent / name


def robots_dir() -> Path:
    """The folder of the built-in robot configs (one sub-folder with a ``robot.yaml`` per robot)."""
    return _data_root("robots")


def assets_dir() -> Path:
    """The folder of the simulation assets authored by the project."""
    return _data_root("assets")


def user_cache_dir() -> Path:
    """Dexshare's per-user cache: ``$DEXSHARE_CACHE``, else ``$XDG_CACHE_HOME/dexshare``, else ``~/.cache/dexshare``."""
    if os.environ.get("DEXSHARE_CACHE"):
        return Path(os.environ["DEXSHARE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dexshare"


@functools.lru_cache(maxsize=1)
def example_robot_data_share() -> Path:
    """The ``share/`` folder of the installed ``example-robot-data`` package (URDFs, meshes).

    The package has no Python module; its files live under ``<site-packages>/cmeel.prefix/share``. URDF mesh
    paths of the form ``package://example-robot-data/...`` resolve against this folder.
    """
    for entry in [*sys.path, sys.prefix]:
        for candidate in (Path(entry) / "cmeel.prefix" / "share", Path(entry) / "share"):
            if (candidate / "example-robot-data" / "robots").is_dir():
                return candidate
    raise MissingDependencyError(
        "example-robot-data", "pip install example-robot-data (it ships the Allegro and Panda URDFs dexshare uses)"
    )
