"""Shared fixtures: the real recordings in ../shared/data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
# OCTONAV_SHARED_DATA points elsewhere (a git worktree's parent holds no shared/ folder).
SHARED_DATA = Path(os.environ.get("OCTONAV_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The read-only folder of real recordings beside the repository."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real recordings not found at {SHARED_DATA} (expected ../shared/data)")
    return SHARED_DATA
