"""One BLAS thread in every excitation test, as the engine pins its evaluations (the SVDs and
products of these small matrices are several times slower with threads on a shared machine)."""

import pytest
from threadpoolctl import threadpool_limits


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield
