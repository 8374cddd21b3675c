"""Shared test configuration: a deterministic hypothesis profile for CI."""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    max_examples=100,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", deadline=None, max_examples=50)
settings.load_profile("ci" if os.environ.get("CI") else os.environ.get("HYPOTHESIS_PROFILE", "dev"))


@pytest.fixture(autouse=True, scope="session")
def _snapshot_key(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Durable reminders sign their snapshots with a key of the test session, not the
    user's own (``$CTXMEM_SNAPSHOT_KEY``; child processes inherit it)."""
    from ctxmem.runtime import SNAPSHOT_KEY_ENV

    os.environ[SNAPSHOT_KEY_ENV] = str(tmp_path_factory.mktemp("keys") / "snapshot.key")
