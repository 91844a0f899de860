"""The steppable engine: step() and ask()/tell() give exactly evo.run's run; checkpoints resume."""

from __future__ import annotations

import numpy as np
import pytest

import evo
from evo.history import hypervolume
from problems.benchmarks import ZDT1, get_problem

SMALL_NSGA2 = evo.preset("nsga2").replace(island_size=16)
TERM = evo.Termination(generations=8)


def _same(a: evo.RunResult, b: evo.RunResult) -> None:
    assert a.population_digest() == b.population_digest()
    np.testing.assert_array_equal(a.objectives, b.objectives)
    assert (a.generations, a.evaluations, a.cache_hits) == (
        b.generations,
        b.evaluations,
        b.cache_hits,
    )


@pytest.mark.parametrize("config", [SMALL_NSGA2, evo.preset("nemes2016").replace(island_size=8)])
def test_step_and_ask_tell_equal_run(config):
    problem = ZDT1(6, 8)
    ref = evo.run(problem=problem, config=config, termination=TERM, seed=4)
    with evo.Engine(problem=problem, config=config, seed=4) as engine:
        while engine.stop_reason(TERM) is None:
            engine.step()
        _same(engine.result(TERM), ref)
    engine = evo.Engine(problem=problem, config=config, seed=4)
    while engine.generation < TERM.generations:
        genes = engine.ask()
        np.testing.assert_array_equal(engine.ask(), genes)  # asking again: the same batch
        engine.tell(problem.evaluate(genes).objectives)
    _same(engine.result(TERM), ref)
    assert len(engine.result().history) == len(ref.history)


def test_ask_returns_only_uncached_distinct_genes_and_tell_checks_the_batch(tmp_path):
    engine = evo.Engine(problem=ZDT1(4, 3), config=SMALL_NSGA2, seed=0)
    first = engine.ask()
    assert len({tuple(g) for g in first.tolist()}) == len(first) <= 16
    with pytest.raises(ValueError, match=r"objectives of shape \(1, 2\); expected"):
        engine.tell(np.zeros((1, 2)))
    with pytest.raises(RuntimeError, match="between ask\\(\\) and tell\\(\\)"):
        engine.save_checkpoint(tmp_path)
    engine.tell(ZDT1(4, 3).evaluate(first))
    with pytest.raises(RuntimeError, match="without a pending ask"):
        engine.tell(np.zeros((0, 2)))
    for _ in range(30):  # 3-bit genes: the cache soon answers most of a generation
        engine.tell(ZDT1(4, 3).evaluate(engine.ask()))
    assert engine.cache_hits > 0 and engine.evaluations <= 8**4


def test_checkpoint_and_resume_with_the_new_pieces(tmp_path):
    problem = ZDT1(6, 8)
    full = evo.run(problem=problem, config=SMALL_NSGA2, termination=TERM, seed=2)
    evo.run(
        problem=problem,
        config=SMALL_NSGA2,
        termination=evo.Termination(generations=3),
        seed=2,
        checkpoint_dir=tmp_path,
    )
    resumed = evo.run(
        problem=problem,
        config=SMALL_NSGA2,
        termination=TERM,
        seed=2,
        checkpoint_dir=tmp_path,
        resume=True,
    )
    _same(resumed, full)
    engine = evo.Engine(problem=problem, config=SMALL_NSGA2, seed=2)
    engine.load_checkpoint(tmp_path)  # written at generation 8 by the resumed run
    assert engine.generation == 8
    engine.step()
    longer = evo.run(
        problem=problem, config=SMALL_NSGA2, termination=evo.Termination(generations=9), seed=2
    )
    _same(engine.result(), longer)


@pytest.mark.parametrize("ranker", ["block", "slice", "quantity", "weighted-sum"])
def test_every_ranker_with_diversity_keeps_a_positive_hypervolume(ranker):
    """DTLZ2 and ZDT2 at a small budget; the 10,000-evaluation check is in bench_engine.py."""
    config = evo.preset("nsga2").replace(ranker=ranker, island_size=32)
    for problem in (get_problem("dtlz2", n_vars=7), get_problem("zdt2", n_vars=5)):
        ref = np.full(problem.n_objectives, 1.1)
        for seed in range(5):
            result = evo.run(
                problem=problem,
                config=config,
                termination=evo.Termination(generations=40),
                seed=seed,
            )
            assert hypervolume(result.front_objectives, ref) > 0, (problem, seed)
