"""How the engine's parts are wired: configured values reach the plug-ins that use them.

Each test drives :func:`evo.run` or a public planning function and checks an observable
consequence against a brute-force expectation, so a wrong argument at a join is caught.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import evo
from evo.config import GAConfig, MigrationConfig
from evo.migration import plan_migration
from evo.problem import EvaluationResult, GenomeLayout


class LineProblem:
    """Two identical objectives (g, g) of one 16-bit gene: the rank order is the order of g."""

    layout = GenomeLayout(n_genes=1, bits=16)
    objective_names = ("g", "g_again")

    def evaluate(self, genes):
        g = np.asarray(genes, dtype=float)[:, :1]
        return EvaluationResult(objectives=np.hstack([g, g]))


def _elitist(elitism: int) -> GAConfig:
    return GAConfig(
        islands=1,
        island_size=10,
        ranker="quantity",
        reinsertion="uniform",
        elitism=elitism,
        generation_gap=1.0,
        insertion_rate=0.7,
        migration=MigrationConfig(rate=0, interval=0),
    )


@pytest.mark.parametrize("seed", range(6))
def test_configured_elitism_keeps_the_best_parents_in_their_slots(seed):
    """Uniform reinsertion replaces 7 of 10 parents at random; elitism 3 must spare the 3 best.

    Without elitism the 3 best slots would all survive with probability 1 / C(10, 3) = 1/120.
    """
    problem, config = LineProblem(), _elitist(3)
    before = evo.run(
        problem=problem, config=config, termination=evo.Termination(generations=0), seed=seed
    )
    after = evo.run(
        problem=problem, config=config, termination=evo.Termination(generations=1), seed=seed
    )
    g0 = before.genes[0, :, 0]
    best_slots = np.argsort(g0, kind="stable")[:3]  # brute force: lowest g is best
    np.testing.assert_array_equal(after.genes[0, best_slots, 0], g0[best_slots])
    assert (after.genes[0, :, 0] != g0).any()  # a generation did replace parents


def test_extra_immigrants_come_from_a_random_source():
    """3 islands, complete topology: each destination has 2 sources and receives 3 migrants, so
    one source sends 2 and the other 1; which one must be a fair coin, not always the first."""
    ranks = np.tile(np.arange(10, dtype=float), (3, 1))
    adjacency = ~np.eye(3, dtype=bool)
    first_sends_more = 0
    trials = 400
    for seed in range(trials):
        plan = plan_migration(ranks, adjacency, 3, np.random.default_rng(seed))
        to_zero = plan.src_island[plan.dst_island == 0]
        counts = np.bincount(to_zero, minlength=3)
        assert counts[0] == 0 and sorted(counts[1:]) == [1, 2]
        first_sends_more += counts[1] == 2
    assert stats.binomtest(first_sends_more, trials, 0.5).pvalue > 1e-3
