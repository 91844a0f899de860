"""Shared test fixtures: one lazily started local Ray for the whole test session.

The environment variables are set at import, before any test imports Ray: token authentication
and usage statistics off for the throwaway local clusters, and Ray kept on the loopback
interface (see :data:`evo.backends.ray.LOOPBACK_ENV`).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pytest
from hypothesis import settings

# No per-example deadline for Hypothesis (its default is 200 ms): on a loaded machine one
# example can take seconds, and speed is measured in benchmarks/, never asserted in tests.
settings.register_profile("no-deadline", deadline=None)
settings.load_profile("no-deadline")

os.environ.setdefault("RAY_AUTH_MODE", "disabled")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")

TESTS_DIR = Path(__file__).resolve().parent


@pytest.fixture(scope="session")
def ray_session():
    """A local Ray with 2 CPUs shared by every test that asks for it; started on first use.

    Worker processes get the test directories on their ``PYTHONPATH`` so that problems defined
    in test modules can be unpickled there.
    """
    import ray

    if ray.is_initialized():
        yield ray
        return
    test_paths = [str(TESTS_DIR), str(TESTS_DIR / "evo" / "backends")]
    if os.environ.get("PYTHONPATH"):
        test_paths.append(os.environ["PYTHONPATH"])
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        logging_level=logging.WARNING,
        log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join(test_paths)}},
    )
    try:
        yield ray
    finally:
        ray.shutdown()
