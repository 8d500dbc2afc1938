"""Shared fixtures: the real flight logs live in ../shared/data/ and are never copied."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from threadpoolctl import threadpool_limits

# The test problems are small: one BLAS thread is faster than two fighting over the cores
# CI has, and keeps timings comparable between a busy developer machine and CI.
threadpool_limits(limits=1)

#: Where the developer flight logs are; override with FDI_SHARED_DATA.
SHARED_DATA = Path(
    os.environ.get("FDI_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The ../shared/data folder; tests using it skip when it is absent."""
    if not (SHARED_DATA / "manifest.csv").is_file():
        pytest.skip(f"real flight logs not found at {SHARED_DATA} (set FDI_SHARED_DATA)")
    return SHARED_DATA
