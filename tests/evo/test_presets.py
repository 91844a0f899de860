"""Presets: ``nemes2016`` must keep producing exactly the runs it produced before issue 10.

The digests below were computed on the main branch *before* the engine gained diversity,
elitist survival and value-space operators (commit 57b8d4f). They are the one legitimate
hard-coded expected value in the suite: a regression guard, not a reference result. If a change
to the engine alters them, ``nemes2016`` runs are no longer the paper's runs.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import evo
from evo.config import Termination, preset
from problems.benchmarks import get_problem

#: (problem, population digest, objectives digest, evaluations, cache hits, migrants) of
#: ``evo.run(problem=get_problem(name), config=preset("nemes2016"),
#: termination=Termination(generations=12), seed=2016)`` on commit 57b8d4f.
NEMES2016_DIGESTS = [
    (
        "zdt1",
        "1092f79c91ca640eddb6ebf5acd49e040496a2247dd1468b6fb56953b05d21e2",
        "be5521513739ddd68df764af5223c96076137ab441b47659ada3e1f3937227df",
        954,
        371,
        50,
    ),
    (
        "dtlz2",
        "f4f5b782943a68949a55277732a5f3d2ff32ba3f832efca988c475afb105cf4f",
        "7d918f9595229cebb593833381b5d903202eda100528d34c5a81482a1ff40787",
        872,
        453,
        50,
    ),
]


@pytest.mark.parametrize(
    ("name", "population", "objectives", "evaluations", "cache_hits", "migrants"),
    NEMES2016_DIGESTS,
)
def test_nemes2016_runs_are_unchanged(
    name, population, objectives, evaluations, cache_hits, migrants
):
    """A short nemes2016 run gives bit-for-bit the population recorded before issue 10."""
    result = evo.run(
        problem=get_problem(name),
        config=preset("nemes2016"),
        termination=Termination(generations=12),
        seed=2016,
    )
    assert result.population_digest() == population
    digest = hashlib.sha256(np.ascontiguousarray(result.objectives).tobytes()).hexdigest()
    assert digest == objectives
    assert (result.evaluations, result.cache_hits, len(result.migrations)) == (
        evaluations,
        cache_hits,
        migrants,
    )
