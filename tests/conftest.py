"""Shared fixtures: robot models and the path to the shared data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path:
    """The shared data folder (``../shared/data`` beside the repo, or $SOTNAV_SHARED/data)."""
    root = Path(os.environ.get("SOTNAV_SHARED", REPO.parent / "shared"))
    return root / "data"


@pytest.fixture(scope="session")
def hrp2():
    from robots import load_robot

    return load_robot("hrp2")


@pytest.fixture(scope="session")
def talos():
    from robots import load_robot

    return load_robot("talos")
