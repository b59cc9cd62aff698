"""Shared test fixtures.

``shared_dir`` points at ``../shared`` (the project's read-only data and the
source paper). Tests that need it skip with a stated reason when it is absent,
as on a user's install; in CI it is always present.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("MAXFORCE_SHARED", ROOT.parent / "shared"))


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip(f"../shared not found at {SHARED} (only a development checkout has it)")
    return SHARED


@pytest.fixture(scope="session")
def shared_data(shared_dir) -> Path:
    return shared_dir / "data"


def shared_dataset(shared_data: Path, name: str) -> Path:
    """The folder ``../shared/data/<name>``, or a skip saying it is missing."""
    d = shared_data / name
    if not d.is_dir():
        pytest.skip(f"{name} not in ../shared/data")
    return d


@pytest.fixture(scope="session")
def liggghts_bin() -> str:
    exe = shutil.which("liggghts") or shutil.which("lmp_serial") or shutil.which("lmp")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("CI must have liggghts (.ci/run installs Debian's package)")
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    return exe
