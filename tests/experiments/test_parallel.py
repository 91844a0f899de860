"""Task-level parallelism: results in submission order whatever the completion order."""

from __future__ import annotations

import json
import time

import pytest

from experiments._parallel import map_tasks


def _slow_square(x: int, delay: float) -> int:
    time.sleep(delay)
    return x * x


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_results_in_submission_order(backend):
    calls = [(i, 0.3 if i == 0 else 0.0) for i in range(5)]  # the first finishes last
    seen = []
    out = map_tasks(_slow_square, calls, backend, workers=2, on_result=lambda i, r: seen.append(i))
    assert out == [0, 1, 4, 9, 16]
    assert sorted(seen) == [0, 1, 2, 3, 4]


def test_ray_results_in_submission_order(ray_session):
    # a library function, because Ray workers cannot import functions defined in test modules
    calls = [([i] * i,) for i in range(6)]
    seen = []
    out = map_tasks(json.dumps, calls, "ray", workers=2, on_result=lambda i, r: seen.append((i, r)))
    assert out == [json.dumps([i] * i) for i in range(6)]
    assert sorted(seen) == list(enumerate(out))


def test_unknown_backend_names_the_valid_ones():
    with pytest.raises(ValueError, match=r"backend must be one of \['serial', 'process', 'ray'\]"):
        map_tasks(_slow_square, [(1, 0.0)], "dask")
