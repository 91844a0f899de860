"""The engine: cache accounting, determinism across backends, write-back, termination, ZDT1 quality."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pandas as pd
import pytest

import evo
from evo.backends.process import ProcessBackend
from evo.backends.serial import SerialBackend
from evo.encoding import gray_decode
from evo.history import hypervolume, island_rows
from evo.problem import EvaluationResult, GenomeLayout
from problems.benchmarks import ZDT1


class Recorder:
    """A tiny two-objective problem that records every gene vector it is asked to evaluate."""

    objective_names = ("a", "b")

    def __init__(self, n_genes: int = 2, bits: int = 3) -> None:
        self.layout = GenomeLayout(n_genes, bits)
        self.seen: list[tuple[int, ...]] = []
        self.calls = 0

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        self.calls += 1
        self.seen.extend(tuple(int(v) for v in row) for row in genes)
        g = genes.astype(float)
        return EvaluationResult(np.column_stack([g.sum(axis=1), (7 - g).sum(axis=1) + g[:, 0]]))


class EvenRefiner:
    """Refines each gene to the even number below it (a 'local search') and scores the refined genes."""

    objective_names = ("f1", "f2")

    def __init__(self) -> None:
        self.layout = GenomeLayout(4, 6)

    @staticmethod
    def refine(genes: np.ndarray) -> np.ndarray:
        return genes & ~np.int64(1)

    @staticmethod
    def score(genes: np.ndarray) -> np.ndarray:
        g = genes.astype(float)
        return np.column_stack([(g**2).sum(axis=1), ((g - 63) ** 2).sum(axis=1)])

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        refined = self.refine(genes)
        return EvaluationResult(self.score(refined), genes=refined)


class ShuffledBackend:
    """Evaluates in several batches, in a random order, and reassembles the rows (like a pool)."""

    name = "shuffled"
    workers = 3

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)
        self._problem = None

    def start(self, problem) -> None:
        self._problem = problem

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        order = self._rng.permutation(genes.shape[0])
        parts = np.array_split(order, min(3, genes.shape[0]))
        objectives = np.empty((genes.shape[0], len(self._problem.objective_names)))
        for part in reversed(parts):
            objectives[part] = self._problem.evaluate(genes[part]).objectives
        return EvaluationResult(objectives)

    def close(self) -> None:
        self._problem = None


SMALL = evo.preset("nemes2016").replace(islands=3, island_size=10)
_DROP = ["wall_seconds"]


def _same_run(a: evo.RunResult, b: evo.RunResult) -> None:
    assert a.population_digest() == b.population_digest()
    pd.testing.assert_frame_equal(a.history.drop(columns=_DROP), b.history.drop(columns=_DROP))
    pd.testing.assert_frame_equal(a.migrations, b.migrations)
    assert (a.evaluations, a.cache_hits, a.generations) == (
        b.evaluations,
        b.cache_hits,
        b.generations,
    )
    np.testing.assert_array_equal(a.objectives, b.objectives)


def test_cache_evaluates_each_distinct_genome_once_and_counts_hits():
    problem = Recorder()  # 2 genes x 3 bits: only 64 distinct genomes exist
    cfg = SMALL
    gens = 12
    r = evo.run(problem=problem, config=cfg, termination=evo.Termination(generations=gens), seed=3)
    assert len(problem.seen) == len(set(problem.seen)) == r.evaluations <= 64
    requested = cfg.population_size + gens * cfg.islands * cfg.n_offspring
    assert r.evaluations + r.cache_hits == requested
    assert problem.calls <= gens + 1  # at most one evaluate call per generation
    last = r.history[r.history.generation == gens]
    assert (last.evaluations == r.evaluations).all() and (last.cache_hits == r.cache_hits).all()
    # every final individual's objectives are the problem's answer for its genes
    flat = r.genes.reshape(-1, 2)
    np.testing.assert_array_equal(r.objectives.reshape(-1, 2), problem.evaluate(flat).objectives)
    np.testing.assert_array_equal(
        r.genes, gray_decode(r.genomes.reshape(-1, 6), 3).reshape(r.genes.shape)
    )


def test_same_seed_same_run_whatever_the_backend():
    term = evo.Termination(generations=11)
    ref = evo.run(
        problem=ZDT1(6, 8), config=SMALL, termination=term, seed=5, reference_point=[1.1, 10.0]
    )
    again = evo.run(
        problem=ZDT1(6, 8), config=SMALL, termination=term, seed=5, reference_point=[1.1, 10.0]
    )
    _same_run(ref, again)
    shuffled = evo.run(
        problem=ZDT1(6, 8),
        config=SMALL,
        termination=term,
        seed=5,
        backend=ShuffledBackend(0),
        reference_point=[1.1, 10.0],
    )
    _same_run(ref, shuffled)
    with ProcessBackend(workers=2) as backend:
        pooled = evo.run(
            problem=ZDT1(6, 8),
            config=SMALL,
            termination=term,
            seed=5,
            backend=backend,
            reference_point=[1.1, 10.0],
        )
    _same_run(ref, pooled)
    other = evo.run(
        problem=ZDT1(6, 8), config=SMALL, termination=term, seed=6, reference_point=[1.1, 10.0]
    )
    assert other.population_digest() != ref.population_digest()
    # a SeedSequence is not consumed by the run: passing the same one twice gives the same run
    ss = np.random.SeedSequence(5)
    _same_run(
        evo.run(problem=ZDT1(6, 8), config=SMALL, termination=term, seed=ss),
        evo.run(problem=ZDT1(6, 8), config=SMALL, termination=term, seed=ss),
    )
    _same_run(
        ref,
        evo.run(
            problem=ZDT1(6, 8),
            config=SMALL,
            termination=term,
            seed=np.random.SeedSequence(5),
            reference_point=[1.1, 10.0],
        ),
    )


def test_engine_does_not_close_a_backend_it_did_not_create():
    backend = SerialBackend()
    evo.run(
        problem=Recorder(),
        config=SMALL,
        termination=evo.Termination(generations=1),
        backend=backend,
    )
    assert backend._problem is not None  # still started: the caller owns it


@pytest.mark.parametrize("ranker", ["quantity", "block", "slice", "weighted-sum"])
def test_zdt1_reaches_a_documented_fraction_of_the_true_hypervolume(ranker):
    """ZDT1, 30 genes x 16 bits, nemes2016 preset, 200 generations (about 10 000 evaluations), seed 0.

    True front hypervolume for the reference (1.1, 1.1): 1.1 * 1.1 - int_0^1 (1 - sqrt f) df
    = 1.21 - 1/3. The random initial population has hypervolume 0 (every random point has
    f2 > 1.1). Measured fractions, seeds 0 to 4: quantity 0.66 0.56 0.58 0.56 0.65, block
    0.61 0.47 0.55 0.60 0.63, slice 0.65 0.64 0.60 0.61 0.64, weighted-sum 0.39 0.41 0.42 0.40
    0.37. Required (seed 0): 0.45 for the three Pareto-type rankers, 0.30 for the scalar
    weighted-sum baseline.
    """
    cfg = evo.preset("nemes2016").replace(ranker=ranker)
    r = evo.run(problem=ZDT1(), config=cfg, termination=evo.Termination(generations=200), seed=0)
    true_hv = 1.21 - 1.0 / 3.0
    fraction = hypervolume(r.front_objectives, np.array([1.1, 1.1])) / true_hv
    assert fraction >= (0.30 if ranker == "weighted-sum" else 0.45)
    # the front's hypervolume, recomputed by brute force (a sweep over sorted f1), agrees
    f = r.front_objectives[np.all(r.front_objectives < 1.1, axis=1)]
    f = f[np.argsort(f[:, 0])]
    edges = np.append(f[1:, 0], 1.1)
    brute = float(np.sum((edges - f[:, 0]) * (1.1 - np.minimum.accumulate(f[:, 1]))))
    assert brute / true_hv == pytest.approx(fraction, rel=1e-9)
    assert fraction <= 1.0 - 1e-3  # 10 000 evaluations stay short of the true front
    # the population front is mutually non-dominated and duplicate-free
    f = r.front_objectives
    dominated = np.all(f[:, None] <= f[None], axis=2) & np.any(f[:, None] < f[None], axis=2)
    assert not dominated.any()
    assert len(np.unique(r.front_genes, axis=0)) == len(r.front_genes)


def test_lamarckian_writes_refined_genes_back_into_the_chromosome():
    p = EvenRefiner()
    r = evo.run(
        problem=p,
        config=SMALL.replace(write_back="lamarckian"),
        termination=evo.Termination(generations=6),
        seed=2,
    )
    decoded = gray_decode(r.genomes.reshape(-1, p.layout.length), 6)
    np.testing.assert_array_equal(decoded, r.genes.reshape(-1, 4))
    assert np.all(decoded % 2 == 0)  # every chromosome holds refined (even) genes
    np.testing.assert_array_equal(r.objectives.reshape(-1, 2), p.score(decoded))


def test_baldwinian_keeps_the_chromosome_and_uses_the_refined_phenotype():
    p = EvenRefiner()
    r = evo.run(
        problem=p,
        config=SMALL.replace(write_back="baldwinian"),
        termination=evo.Termination(generations=6),
        seed=2,
    )
    decoded = gray_decode(r.genomes.reshape(-1, p.layout.length), 6)
    genes = r.genes.reshape(-1, 4)
    assert np.any(decoded % 2 == 1)  # the chromosomes are not refined
    np.testing.assert_array_equal(genes, p.refine(decoded))
    np.testing.assert_array_equal(r.objectives.reshape(-1, 2), p.score(genes))
    none = evo.run(
        problem=p,
        config=SMALL.replace(write_back="none"),
        termination=evo.Termination(generations=6),
        seed=2,
    )
    decoded = gray_decode(none.genomes.reshape(-1, p.layout.length), 6)
    np.testing.assert_array_equal(none.genes.reshape(-1, 4), decoded)


class HalfFails:
    """Genomes whose first gene is odd fail (NaN objectives, or an exception for gene 1)."""

    objective_names = ("f1", "f2")

    def __init__(self) -> None:
        self.layout = GenomeLayout(3, 4)

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        if np.any(genes[:, 0] == 1):
            raise RuntimeError("gene 0 == 1 is not allowed")
        g = genes.astype(float)
        obj = np.column_stack([g[:, 1], 15 - g[:, 1] + g[:, 2]])
        obj[genes[:, 0] % 2 == 1] = np.nan
        return EvaluationResult(obj)


def _evaluated(problem, config, generations, seed):
    """Gene vectors the problem was asked to evaluate (spied through a wrapper backend)."""
    seen = set()

    class Spy(SerialBackend):
        def evaluate(self, genes):
            seen.update(tuple(int(v) for v in row) for row in genes)
            return super().evaluate(genes)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        evo.run(
            problem=problem,
            config=config,
            termination=evo.Termination(generations=generations),
            seed=seed,
            backend=Spy(),
        )
    return seen


def test_failed_evaluations_rank_worst_and_are_reported():
    with pytest.warns(RuntimeWarning, match="evaluation.s. failed in generation 0"):
        r = evo.run(
            problem=HalfFails(), config=SMALL, termination=evo.Termination(generations=15), seed=4
        )
    # independent count: every evaluated genome is in the cache once; odd first genes fail
    evaluated = _evaluated(HalfFails(), SMALL, 15, 4)
    assert len(evaluated) == r.evaluations
    assert r.failed_evaluations == sum(g[0] % 2 == 1 for g in evaluated) > 0
    assert any("gene 0 == 1 is not allowed" in e for e in r.failure_examples)
    assert "NaN objectives" in r.failure_examples
    first = r.history[r.history.generation == 0].n_failed.sum()
    last = r.history[r.history.generation == 15]
    assert first > 5  # about half of the random initial population fails
    assert last.n_failed.sum() < first  # failures are selected against
    np.testing.assert_array_equal(
        last.n_failed.to_numpy(), np.isnan(r.objectives).any(axis=2).sum(axis=1)
    )
    assert not np.isnan(r.front_objectives).any()
    assert np.all(r.front_genes[:, 0] % 2 == 0)


def test_termination_criteria_and_callbacks():
    p = Recorder(4, 8)
    r = evo.run(problem=p, config=SMALL, termination=evo.Termination(max_evaluations=200), seed=0)
    assert r.stopped_by == "max_evaluations" and r.evaluations >= 200
    prev = r.history[r.history.generation == r.generations - 1].evaluations.iloc[0]
    assert prev < 200
    r0 = evo.run(problem=p, config=SMALL, termination=evo.Termination(generations=0), seed=0)
    assert r0.generations == 0 and r0.evaluations <= SMALL.population_size
    assert r0.history.generation.unique().tolist() == [0]

    # target: stop as soon as one individual has a <= 100 and b <= 1000
    rt = evo.run(
        problem=p,
        config=SMALL,
        termination=evo.Termination(target={0: 100.0, 1: 1000.0}, generations=500),
        seed=0,
    )
    assert rt.stopped_by == "target" and rt.generations > 0
    assert np.any((rt.objectives[..., 0] <= 100.0) & (rt.objectives[..., 1] <= 1000.0))

    reports = []

    def stop_at_3(report):
        reports.append(report)
        return report.generation == 3

    rc = evo.run(
        problem=p,
        config=SMALL,
        termination=evo.Termination(generations=50),
        seed=0,
        callbacks=[stop_at_3],
    )
    assert rc.stopped_by == "callback" and rc.generations == 3
    assert [x.generation for x in reports] == [0, 1, 2, 3]
    last = reports[-1]
    assert len(last.history) == SMALL.islands
    np.testing.assert_array_equal(last.best, rc.objectives.reshape(-1, 2).min(axis=0))
    assert last.evaluations == rc.evaluations and last.cache_hits == rc.cache_hits

    class Pruned(Exception):
        pass

    def prune(report):
        if report.generation == 2:
            raise Pruned

    with pytest.raises(Pruned):
        evo.run(
            problem=p, config=SMALL, termination=evo.Termination(generations=50), callbacks=[prune]
        )


def test_migration_log():
    cfg = SMALL.replace(migration=evo.MigrationConfig(rate=0.2, interval=2))
    r = evo.run(
        problem=Recorder(4, 8), config=cfg, termination=evo.Termination(generations=7), seed=1
    )
    log = r.migrations
    assert log.generation.unique().tolist() == [2, 4, 6]
    # complete net, 3 islands of 10, rate 0.2: each island receives 2 immigrants per migration
    per = log.groupby(["generation", "destination"]).size()
    assert (per == 2).all() and len(per) == 9
    assert (log.source != log.destination).all()
    assert all(len(bytes.fromhex(g)) == 4 for g in log.genome)  # 32 bits packed in 4 bytes
    assert all(len(m) == 2 for m in log.objectives)
    assert set(log.columns) >= {"source_index", "destination_index"}


def test_history_statistics_match_an_independent_computation():
    ref = np.array([60.0, 60.0])
    r = evo.run(
        problem=Recorder(4, 4),
        config=SMALL,
        termination=evo.Termination(generations=3),
        seed=9,
        reference_point=ref,
    )
    last = r.history[r.history.generation == 3].reset_index(drop=True)
    for i in range(SMALL.islands):
        obj = r.objectives[i]
        assert last.best_a[i] == obj[:, 0].min() and last.median_b[i] == np.median(obj[:, 1])
        nd = sum(
            not any(np.all(o2 <= o1) and np.any(o2 < o1) for o2 in obj) for o1 in obj
        )  # brute-force non-dominated count
        assert last.n_nondominated[i] == nd
        # brute-force hypervolume of a 2-D set: sweep over the sorted non-dominated points
        pts = np.unique(obj[np.all(obj < ref, axis=1)], axis=0)
        pts = pts[[not any(np.all(q <= p) and np.any(q < p) for q in pts) for p in pts]]
        pts = pts[np.argsort(pts[:, 0])]
        hv, prev_b = 0.0, ref[1]
        for a, b in pts:
            hv += (ref[0] - a) * (prev_b - b)
            prev_b = b
        assert last.hypervolume[i] == pytest.approx(hv, rel=1e-12)


def test_initial_genes_seed_generation_zero():
    seeds = np.array([[1, 2, 3, 4], [5, 6, 7, 8]])
    r = evo.run(
        problem=Recorder(4, 4),
        config=SMALL,
        termination=evo.Termination(generations=0),
        initial_genes=seeds,
    )
    np.testing.assert_array_equal(r.genes[0, :2], seeds)
    with pytest.raises(ValueError, match="initial_genes must have shape"):
        evo.run(
            problem=Recorder(4, 4),
            config=SMALL,
            termination=evo.Termination(generations=0),
            initial_genes=np.zeros((2, 3), int),
        )
    with pytest.raises(ValueError, match="initial_genes"):
        evo.run(
            problem=Recorder(4, 4),
            config=SMALL,
            termination=evo.Termination(generations=0),
            initial_genes=seeds + 20,
        )


def test_bad_run_arguments_are_named():
    p, term = Recorder(), evo.Termination(generations=1)
    with pytest.raises(ValueError, match="checkpoint_every"):
        evo.run(problem=p, config=SMALL, termination=term, checkpoint_every=0)
    with pytest.raises(ValueError, match="resume=True needs a checkpoint_dir"):
        evo.run(problem=p, config=SMALL, termination=term, resume=True)
    with pytest.raises(ValueError, match="reference_point"):
        evo.run(problem=p, config=SMALL, termination=term, reference_point=[1.0])
    with pytest.raises(ValueError, match="Termination.target names objective 2"):
        evo.run(problem=p, config=SMALL, termination=evo.Termination(target={2: 0.0}))
    with pytest.raises(ValueError, match="seed"):
        evo.run(problem=p, config=SMALL, termination=term, seed=-1)
    with pytest.raises(TypeError, match="config must be a GAConfig"):
        evo.run(problem=p, config={"islands": 2}, termination=term)


def test_island_rows_ignore_failed_individuals_like_nanmedian():
    rng = np.random.default_rng(0)
    obj = rng.normal(size=(4, 7, 3))
    obj[rng.random(obj.shape) < 0.3] = np.nan
    obj[1, :, 2] = np.nan  # one island where every value of an objective failed
    rows = island_rows(2, obj, ("x", "y", "z"), 10, 3, 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        best, median = np.nanmin(obj, axis=1), np.nanmedian(obj, axis=1)
    for i, row in enumerate(rows):
        assert row["island"] == i and row["generation"] == 2 and row["evaluations"] == 10
        for k, name in enumerate("xyz"):
            np.testing.assert_array_equal(row[f"best_{name}"], best[i, k])
            np.testing.assert_array_equal(row[f"median_{name}"], median[i, k])
        assert row["n_failed"] == int(np.isnan(obj[i]).any(axis=1).sum())


class Slow(Recorder):
    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        time.sleep(0.01)
        return super().evaluate(genes)


def test_wall_time_termination_stops_the_run():
    r = evo.run(
        problem=Slow(4, 8),
        config=SMALL,
        termination=evo.Termination(wall_time=0.05, generations=10_000),
        seed=0,
    )
    assert r.stopped_by == "wall_time" and r.wall_seconds >= 0.05
    assert r.generations < 10_000
    assert r.history.wall_seconds.is_monotonic_increasing


class DeclaresFailures(Recorder):
    """Marks genomes with an odd first gene as failed while still returning finite objectives."""

    def evaluate(self, genes: np.ndarray) -> EvaluationResult:
        res = super().evaluate(genes)
        failed = genes[:, 0] % 2 == 1
        return EvaluationResult(res.objectives, failed=failed, reasons=["odd"] * len(genes))


def test_declared_failures_get_nan_objectives():
    with pytest.warns(RuntimeWarning, match="first reason: odd"):
        r = evo.run(
            problem=DeclaresFailures(4, 8),
            config=SMALL,
            termination=evo.Termination(generations=0),
            seed=0,
        )
    flat_genes, flat_obj = r.genes.reshape(-1, 4), r.objectives.reshape(-1, 2)
    odd = flat_genes[:, 0] % 2 == 1
    assert odd.any() and np.isnan(flat_obj[odd]).all() and not np.isnan(flat_obj[~odd]).any()
    assert r.failure_examples == ("odd",)


class _CountingZDT1(ZDT1):
    calls = 0

    def evaluate(self, genes):
        type(self).calls += 1
        return super().evaluate(genes)


def test_ranker_that_cannot_rank_the_objectives_fails_before_any_evaluation():
    problem = _CountingZDT1(n_vars=3, bits=8)
    config = evo.GAConfig(
        islands=1, island_size=10, ranker="weighted-sum", ranker_params={"weights": [1.0, 1.0, 1.0]}
    )  # ZDT1 has 2 objectives
    with pytest.raises(ValueError):
        evo.run(problem=problem, config=config, termination=evo.Termination(generations=1), seed=0)
    assert _CountingZDT1.calls == 0


def test_refined_genes_out_of_range_count_as_failed_evaluations_with_the_reason():
    class Bad(ZDT1):
        def evaluate(self, genes):
            r = super().evaluate(genes)
            r.genes = np.asarray(genes) + (1 << 20)
            return r

    with pytest.warns(RuntimeWarning):
        result = evo.run(
            problem=Bad(n_vars=3, bits=8),
            config=evo.GAConfig(islands=1, island_size=10),
            termination=evo.Termination(generations=1),
            seed=0,
        )
    assert result.failed_evaluations == result.evaluations > 0
    assert "Bad.evaluate returned refined genes outside" in result.failure_examples[0]
