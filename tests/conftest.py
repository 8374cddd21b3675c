"""Shared test configuration: a deterministic hypothesis profile for CI."""

from __future__ import annotations

import os

# One BLAS/OpenMP thread per test process, set before numpy or torch is imported. The suite's
# matrices are small: on a loaded two-core machine a second thread per pool makes the perception
# tests about five times slower, never faster. Setting the variable yourself overrides this.
for _pool in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_pool, "1")

import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    max_examples=100,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", deadline=None, max_examples=50)
# Mutation testing (pyproject.toml, [tool.mutmut]): the same examples for every mutant, and no
# example database carrying one mutant's counterexamples over to the next.
settings.register_profile(
    "mutation",
    database=None,
    derandomize=True,
    deadline=None,
    max_examples=50,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci" if os.environ.get("CI") else os.environ.get("HYPOTHESIS_PROFILE", "dev"))


@pytest.fixture(autouse=True, scope="session")
def _snapshot_key(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Durable reminders sign their snapshots with a key of the test session, not the
    user's own (``$CTXMEM_SNAPSHOT_KEY``; child processes inherit it)."""
    from ctxmem.runtime import SNAPSHOT_KEY_ENV

    os.environ[SNAPSHOT_KEY_ENV] = str(tmp_path_factory.mktemp("keys") / "snapshot.key")
