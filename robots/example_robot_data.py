"""Locate the model files shipped by the ``example-robot-data`` distribution.

Version 6 of the PyPI package ships URDF/SRDF/mesh files under its cmeel prefix but no Python
loaders, so the files are found by path: first through the installed distribution's metadata,
then under the cmeel prefix of every site-packages directory, then under ``sys.prefix/share``.
"""

from __future__ import annotations

import site
import sys
from importlib import metadata
from pathlib import Path

from robots.errors import ModelFileError

DISTRIBUTION: str = "example-robot-data"
#: Directory, relative to a ``share`` directory, holding one sub-directory per robot.
ROBOTS_SUBDIR: Path = Path("example-robot-data") / "robots"


def _candidate_share_dirs() -> list[Path]:
    """Return the ``share`` directories to search, most specific first."""
    candidates: list[Path] = []
    try:
        distribution = metadata.distribution(DISTRIBUTION)
        candidates.append(Path(str(distribution.locate_file("cmeel.prefix/share"))))
    except metadata.PackageNotFoundError:
        pass
    site_dirs = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    candidates.extend(Path(p) / "cmeel.prefix" / "share" for p in site_dirs if p)
    candidates.append(Path(sys.prefix) / "share")
    unique: list[Path] = []
    for candidate in candidates:
        if candidate not in unique:
            unique.append(candidate)
    return unique


def share_dir() -> Path:
    """Return the ``share`` directory containing ``example-robot-data/robots``.

    It is also the package directory that resolves the ``package://example-robot-data/...``
    mesh URIs of the shipped URDFs.

    Raises:
        ModelFileError: If no candidate holds the files; lists the places searched.
    """
    candidates = _candidate_share_dirs()
    for candidate in candidates:
        if (candidate / ROBOTS_SUBDIR).is_dir():
            return candidate
    searched = [str(c / ROBOTS_SUBDIR) for c in candidates]
    raise ModelFileError(
        f"example-robot-data model files not found; searched {searched}. Install them with "
        "`pip install example-robot-data`"
    )


def robot_file(relative: str | Path) -> Path:
    """Return the path of a file under ``example-robot-data/robots``.

    Args:
        relative: Path relative to the robots directory, e.g.
            ``"talos_data/robots/talos_reduced.urdf"``.

    Raises:
        ModelFileError: If the distribution or the file is missing.
    """
    path = share_dir() / ROBOTS_SUBDIR / relative
    if not path.is_file():
        raise ModelFileError(
            f"example-robot-data file {str(path)!r} does not exist; the installed "
            f"{DISTRIBUTION} does not ship {str(relative)!r}"
        )
    return path
