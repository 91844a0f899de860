"""The island-model generation loop (the Sheffield / GEATbx multi-population GA of Nemes 2016).

One generation, for every island ``i`` with its own random stream (method notes, section 6):

1. rank the island's objectives with ``config.ranker`` (lower is better, failed evaluations
   worst), refined within each rank by ``config.diversity`` when one is set
   (:func:`evo.diversity.rank_with_diversity`), with feasibility first when the problem reports
   constraint violations (:mod:`evo.constraints`, Deb 2000), and turn the ranks into
   linear-ranking fitness with selection pressure SP
   (``fitness = 2 - SP + 2 (SP - 1)(pos - 1)/(N - 1)``, notes section 7);
2. select ``n_offspring = round(GGAP * N)`` parents by ``config.selection`` (stochastic
   universal sampling in the paper), recombine them (``config.crossover``, rate ``crossover_rate``)
   and mutate them (``config.mutation``), each on the chromosome bits or, for the operators of
   :mod:`evo.real_coded`, on the decoded genes (Gray-encoded back);

then the offspring of all islands are evaluated together (one ``backend.evaluate`` call per
generation, only the genomes not yet in the cache, each distinct genome once), refined genes are
written back into the chromosomes (Lamarckian) or used as the phenotype only (Baldwinian), and
on every island ``round(insertion_rate * n_offspring)`` offspring replace parents
(``config.reinsertion``; the ``"elitist"`` policy ranks parents and offspring together and keeps
the best N, the (mu + lambda) survival of NSGA-II). The cache is an
:class:`evo.cache.EvaluationCache`. Every ``migration.interval`` generations the islands exchange
individuals (:mod:`evo.migration`), logged as (generation, source, destination, genome,
objectives). Generation 0 is the evaluated random initial population.

:class:`Engine` is the steppable form (``step()``, or ``ask()`` / ``tell()`` when the caller
evaluates); :func:`run` steps it until the termination, with checkpoints and callbacks.

Reproducibility: one ``SeedSequence(seed)`` is spawned into ``n_islands`` island streams, one
migration stream and one initialisation stream, in that order; nothing else draws random
numbers, and nothing depends on the order in which a backend finishes its work, so a run is
bit-identical for every backend and number of workers. A checkpoint (see
:mod:`evo.checkpoint`) holds the complete state, so a run stopped at generation N and resumed to
M equals an uninterrupted M-generation run (apart from the wall-clock columns).
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evo import checkpoint as ckpt
from evo.cache import EvaluationCache
from evo.checkpoint_state import ExpectedState, check_state
from evo.config import GAConfig, Termination
from evo.constraints import feasibility_first_ranks, feasible_mask
from evo.diversity import get_diversity, rank_with_diversity
from evo.encoding import gray_decode, gray_encode, random_genomes
from evo.history import history_frame, island_rows, population_front
from evo.messages import shown
from evo.migration import apply_migration, get_topology, plan_migration
from evo.problem import EvaluationResult, Problem, check_result
from evo.ranking import get_ranker, linear_ranking
from evo.reinsertion import apply_reinsertion, get_reinsertion

__all__ = ["run", "Engine", "RunResult", "GenerationReport", "CheckpointMismatchError"]

_PACKAGE_DIR = str(Path(__file__).resolve().parent)

_FORMAT = 1
#: The field of a checkpoint's identity holding the problem's ``fingerprint()``.
PROBLEM_FINGERPRINT = "problem_fingerprint"


class CheckpointMismatchError(ckpt.CheckpointError):
    """``resume=True`` found a checkpoint written by a different run (config, seed or problem).

    Attributes:
        differences: ``(field, in the checkpoint, now)`` for every field of the run's identity
            that differs, e.g. ``("problem_fingerprint.max_nfev", 1, 4)``.
    """

    def __init__(self, message: str, differences: Sequence[tuple[str, Any, Any]] = ()) -> None:
        super().__init__(message)
        self.differences = tuple(differences)

    def explain(self, problem: Any = None) -> str:
        """One line saying what differs, in a user's terms.

        A field of the problem's ``fingerprint()`` reads ``problem option X: ... in the
        checkpoint, ... now``, or the problem's own words when it has an optional
        ``describe_fingerprint_difference(option, stored, now)`` returning a text (None: the
        default wording); any other identity field is named as it is.

        Args:
            problem: the run's problem (for its wording of its fingerprint), or None.
        """
        describe = getattr(problem, "describe_fingerprint_difference", None)
        parts = []
        for name, stored, now in self.differences:
            option = name.removeprefix(f"{PROBLEM_FINGERPRINT}.")
            text = describe(option, stored, now) if describe and option != name else None
            if text is not None:
                parts.append(text)
            elif option != name:
                parts.append(f"problem option {option}: {stored!r} in the checkpoint, {now!r} now")
            else:
                parts.append(f"{name}: {stored!r} in the checkpoint, {now!r} now")
        return "; ".join(parts) or str(self)


def _problem_fingerprint(problem: Problem) -> Any:
    """``problem.fingerprint()`` as plain JSON values, or None when the problem has none."""
    method = getattr(problem, "fingerprint", None)
    if method is None:
        return None
    fingerprint = method()
    try:
        return json.loads(json.dumps(fingerprint))
    except (TypeError, ValueError):
        raise TypeError(
            f"{type(problem).__name__}.fingerprint() must return JSON-able values; "
            f"got {fingerprint!r}"
        ) from None


@dataclass(frozen=True)
class GenerationReport:
    """What a callback sees after each generation (including generation 0).

    Attributes:
        generation: the generation just completed.
        evaluations: cumulative number of new unique genomes evaluated.
        cache_hits: cumulative number of genomes answered from the cache.
        wall_seconds: cumulative wall time of the run (over resumes).
        best: ``(M,)`` per-objective minima over the population's feasible individuals (NaN if
            none succeeded and is feasible).
        history: this generation's history rows (one dict per island).
        front_objectives: ``(K, M)`` objectives of the non-dominated set of the population's
            feasible individuals.
    """

    generation: int
    evaluations: int
    cache_hits: int
    wall_seconds: float
    best: np.ndarray
    history: list[dict]
    front_objectives: np.ndarray


@dataclass(frozen=True)
class RunResult:
    """The outcome of :func:`run`.

    Attributes:
        config, termination, seed: what the run was given.
        objective_names: the problem's objective names.
        generations: the last generation completed.
        evaluations, cache_hits, wall_seconds: the run's cumulative counters.
        stopped_by: ``"generations"``, ``"max_evaluations"``, ``"wall_time"``, ``"target"`` or
            ``"callback"``.
        genomes: ``(n_islands, island_size, L)`` uint8 final chromosomes (0/1).
        genes: ``(n_islands, island_size, n_genes)`` int64 phenotype (refined genes under the
            Baldwinian write-back, the decoded chromosome otherwise).
        objectives: ``(n_islands, island_size, M)`` float64.
        front_genes, front_objectives: the final non-dominated set of the whole population's
            feasible individuals, duplicates removed, sorted by objectives
            (:func:`evo.history.population_front`).
        history: one row per generation and island (:mod:`evo.history`).
        migrations: the migration log, one row per migrant: generation, source, destination,
            source_index, destination_index, genome (hex of the packed chromosome bits),
            objectives (list of M floats).
        failed_evaluations: how many of the evaluated genomes failed (declared failed, or NaN or
            infinite objectives; all stored as NaN).
        failure_examples: the reasons given for the first (up to 10) distinct failures.
        violations: ``(n_islands, island_size)`` float64 constraint violations of the final
            population (0 = feasible; all 0 for a problem without constraints).
    """

    config: GAConfig
    termination: Termination
    seed: int | np.random.SeedSequence
    objective_names: tuple[str, ...]
    generations: int
    evaluations: int
    cache_hits: int
    wall_seconds: float
    stopped_by: str
    genomes: np.ndarray
    genes: np.ndarray
    objectives: np.ndarray
    front_genes: np.ndarray
    front_objectives: np.ndarray
    history: pd.DataFrame
    migrations: pd.DataFrame = field(repr=False)
    failed_evaluations: int = 0
    failure_examples: tuple[str, ...] = ()
    violations: np.ndarray | None = None

    def population_digest(self) -> str:
        """SHA-256 (hex) of the final genomes' bytes (uint8, C order)."""
        return hashlib.sha256(
            np.ascontiguousarray(self.genomes, dtype=np.uint8).tobytes()
        ).hexdigest()

    def front_frame(self) -> pd.DataFrame:
        """The final non-dominated set as a table: ``gene_0 ... gene_{n-1}`` and one column per objective."""
        cols = {f"gene_{j}": self.front_genes[:, j] for j in range(self.front_genes.shape[1])}
        cols.update({n: self.front_objectives[:, k] for k, n in enumerate(self.objective_names)})
        return pd.DataFrame(cols)


_MIGRATION_COLUMNS = [
    "generation",
    "source",
    "destination",
    "source_index",
    "destination_index",
    "genome",
    "objectives",
]


def _seed_sequence(seed: int | np.random.SeedSequence) -> np.random.SeedSequence:
    """A fresh copy (spawning from the caller's SeedSequence would change it)."""
    if isinstance(seed, np.random.SeedSequence):
        return np.random.SeedSequence(
            seed.entropy, spawn_key=seed.spawn_key, pool_size=seed.pool_size
        )
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(
            f"seed must be an integer >= 0 or a numpy.random.SeedSequence; got {shown(seed)}"
        )
    return np.random.SeedSequence(int(seed))


def _seed_json(seed: int | np.random.SeedSequence) -> dict:
    ss = _seed_sequence(seed)
    return {"entropy": str(ss.entropy), "spawn_key": [int(k) for k in ss.spawn_key]}


class Engine:
    """One run of the island-model GA that a caller drives generation by generation.

    The loop of :func:`run` is ``engine.step()`` until a :class:`~evo.config.Termination` says
    stop; the same engine can be driven by hand, either one whole generation at a time with
    :meth:`step` (evaluating on the engine's backend) or ask/tell style, evaluating the genomes
    yourself (the pattern of pymoo's ``Algorithm.ask/tell`` and Optuna's ``Study.ask/tell``)::

        engine = evo.Engine(problem=problem, config=evo.preset("nsga2"), seed=1)
        while engine.generation < 50:
            genes = engine.ask()                      # (B, n_genes) genes not yet evaluated
            engine.tell(problem.evaluate(genes))      # an EvaluationResult, or objectives (B, M)
        result = engine.result()

    :meth:`ask` returns only distinct genomes absent from the evaluation cache (possibly none);
    calling it again before :meth:`tell` returns the same batch. The first ask/tell pair
    evaluates the initial population (generation 0); each later pair completes one generation
    (variation, evaluation, write-back, reinsertion, migration when due). Driving an engine
    with ``step`` or ``ask``/``tell`` gives exactly the run :func:`run` gives for the same seed.

    Args:
        problem: a :class:`evo.problem.Problem`.
        config: the GA settings, e.g. ``evo.preset("nsga2")``.
        seed: an integer or a ``SeedSequence``; it alone determines the run.
        backend: what :meth:`step` evaluates on (:mod:`evo.backends`); None creates a
            ``SerialBackend``, which :meth:`close` closes. A given backend is started on first
            use and never closed by the engine.
        reference_point: ``(M,)``; when given the history gets a ``hypervolume`` column.
        initial_genes: ``(k, n_genes)`` or ``(n_islands, island_size, n_genes)`` integer genes
            that replace the first k random individuals of generation 0 (island-major order).

    Attributes:
        generation: the last completed generation (-1 before the initial population is told).
        evaluations, cache_hits, failed_evaluations, wall_seconds: cumulative counters.
        genomes, genes, objectives, violations: the current population,
            ``(n_islands, island_size, ...)``; violations are 0 where feasible (always, for a
            problem without constraints).
    """

    def __init__(
        self,
        *,
        problem: Problem,
        config: GAConfig,
        seed: int | np.random.SeedSequence = 0,
        backend: Any | None = None,
        reference_point: np.ndarray | Sequence[float] | None = None,
        initial_genes: np.ndarray | None = None,
    ) -> None:
        from evo import operators, selection  # imported here to keep ``import evo`` light

        if not isinstance(config, GAConfig):
            raise TypeError(f"config must be a GAConfig; got {type(config).__name__}")
        for attr in ("layout", "objective_names", "evaluate"):
            if not hasattr(problem, attr):
                raise TypeError(
                    f"problem {type(problem).__name__} has no {attr!r} (see evo.problem.Problem)"
                )
        self.problem = problem
        self.config = config
        self.seed = seed
        self.names = tuple(str(n) for n in problem.objective_names)
        self.m = len(self.names)
        if self.m < 1:
            raise ValueError("problem.objective_names must name at least one objective")
        self.layout = problem.layout
        self.fingerprint = _problem_fingerprint(problem)
        self.bits = int(self.layout.bits)
        self.length = int(self.layout.length)
        self.ref = None
        if reference_point is not None:
            ref = np.asarray(reference_point, dtype=np.float64)
            if ref.shape != (self.m,) or not np.all(np.isfinite(ref)):
                raise ValueError(
                    f"reference_point must be {self.m} finite values (one per objective); got {shown(reference_point)}"
                )
            self.ref = ref
        self.ranker = get_ranker(config.ranker, **config.ranker_params)
        # fail before anything is evaluated when the ranker cannot rank M objectives (e.g. a
        # weighted sum with a different number of weights)
        self.ranker(np.zeros((1, self.m)))
        self.diversity = (
            None
            if config.diversity is None
            else get_diversity(config.diversity, **config.diversity_params)
        )
        self.select = selection.SELECTIONS[config.selection]
        self.crossover = operators.CROSSOVERS[config.crossover]
        self.crossover_on_genes = operators.acts_on(self.crossover) == "genes"
        self.crossover_params = dict(config.crossover_params)
        self.mutate = operators.MUTATIONS[config.mutation]
        self.mutation_on_genes = operators.acts_on(self.mutate) == "genes"
        self.mutation_params = dict(config.mutation_params)
        self.reinsert = get_reinsertion(config.reinsertion)
        self.joint_ranking = bool(getattr(self.reinsert, "joint_ranking", False))
        mig = config.migration
        self.adjacency = get_topology(mig.topology, mig.neighbours).adjacency(config.islands)
        self.n_migrants = mig.n_migrants(config.island_size)

        ss = _seed_sequence(seed)
        children = ss.spawn(config.islands + 2)
        self.island_rngs = [np.random.default_rng(c) for c in children[: config.islands]]
        self.migration_rng = np.random.default_rng(children[config.islands])
        self.init_rng = np.random.default_rng(children[config.islands + 1])

        shape = (config.islands, config.island_size)
        self.genomes = np.zeros((*shape, self.length), dtype=np.uint8)
        self.genes = np.zeros((*shape, self.layout.n_genes), dtype=np.int64)
        self.objectives = np.full((*shape, self.m), np.nan)
        self.violations = np.zeros(shape)
        self.cache = EvaluationCache(self.length, self.layout.n_genes, self.m)
        self.generation = -1
        self.evaluations = 0
        self.cache_hits = 0
        self.failed_evaluations = 0
        self.failure_examples: list[str] = []
        self.wall_seconds = 0.0
        self.history: list[dict] = []
        self.migration_log: list[dict] = []
        self._initial = self._initial_genomes(initial_genes)
        self._pending: _Pending | None = None
        self._clock: tuple[float, float] | None = None  # (perf_counter, wall_seconds) at start
        self._owns_backend = backend is None
        if backend is None:
            from evo.backends.serial import SerialBackend

            backend = SerialBackend()
        self.backend = backend
        self._backend_started = False

    # ------------------------------------------------------------------ driving

    def step(self) -> None:
        """Run one generation (the initial population first), evaluating on the backend."""
        if not self._backend_started:
            self.backend.start(self.problem)
            self._backend_started = True
        genes = self.ask()
        if len(genes):
            self.tell(self.backend.evaluate(genes))
        else:
            self.tell(EvaluationResult(objectives=np.zeros((0, self.m))))

    def ask(self) -> np.ndarray:
        """The genes to evaluate for the next generation: ``(B, n_genes)`` int64, B >= 0.

        Only distinct genomes not in the evaluation cache are asked for, in first-occurrence
        order. The variation is drawn on the first call; repeated calls before :meth:`tell`
        return the same batch.
        """
        if self._clock is None:
            self._clock = (time.perf_counter(), self.wall_seconds)
        if self._pending is None:
            if self.generation < 0:
                offspring, parent_ranks = self._initial, None
            else:
                offspring, parent_ranks = self._vary()
            keys = self.cache.keys(offspring)
            missing = self.cache.missing(keys)
            decoded = gray_decode(offspring, self.bits)
            self._pending = _Pending(offspring, parent_ranks, keys, missing, decoded)
        p = self._pending
        return p.decoded[p.missing].copy()

    def tell(self, result: EvaluationResult | np.ndarray) -> None:
        """Give the evaluation of the genes of the last :meth:`ask` and complete the generation.

        Args:
            result: an :class:`~evo.problem.EvaluationResult` with one row per asked gene
                vector, in order, or the objectives ``(B, M)`` alone.

        Raises:
            RuntimeError: no :meth:`ask` is pending.
            ValueError: the result does not match the asked batch (named in the message).
        """
        p = self._pending
        if p is None:
            raise RuntimeError("Engine.tell called without a pending ask(); call ask() first")
        if not isinstance(result, EvaluationResult):
            result = EvaluationResult(objectives=result)
        # any backend, even a user's own, is held to the problem contract
        result = check_result(result, len(p.missing), self.problem)
        self._store(p, result)
        genomes, genes, obj = self._phenotype(p)
        violations = self.cache.lookup_violations(p.keys)
        if self.generation < 0:
            shape = (self.config.islands, self.config.island_size)
            self.genomes = genomes.reshape(*shape, self.length)
            self.genes = genes.reshape(*shape, -1)
            self.objectives = obj.reshape(*shape, self.m)
            self.violations = violations.reshape(shape)
            self.generation = 0
        else:
            self._survive(p.parent_ranks, genomes, genes, obj, violations)
        self._pending = None
        start, wall0 = self._clock
        self.wall_seconds = wall0 + (time.perf_counter() - start)
        self.history.extend(self._history_rows())

    def close(self) -> None:
        """Close the backend if the engine created it."""
        if self._owns_backend:
            self.backend.close()
        self._backend_started = False

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ ranking and variation

    def ranks(
        self,
        objectives: np.ndarray,
        violations: np.ndarray | None = None,
        keep: int | None = None,
    ) -> np.ndarray:
        """Ranks ``(N,)`` of ``(N, M)`` objectives: the ranker's, refined by the diversity.

        With constraint violations ``(N,)``, feasibility first (:mod:`evo.constraints`): the
        feasible individuals ranked so among themselves, then the infeasible by violation.
        ``keep``: the number a truncation will keep (the diversity may order the rank it cuts
        by its own truncation rule, :func:`evo.diversity.rank_with_diversity`).
        """
        return feasibility_first_ranks(
            objectives,
            violations,
            lambda f: rank_with_diversity(self.ranker(f), f, self.diversity, keep),
        )

    def _initial_genomes(self, initial_genes: np.ndarray | None) -> np.ndarray:
        n = self.config.population_size
        flat = random_genomes(n, self.length, self.init_rng).astype(np.uint8)
        if initial_genes is not None:
            g = np.asarray(initial_genes)
            if g.ndim == 3:
                g = g.reshape(-1, g.shape[-1])
            if g.ndim != 2 or g.shape[1] != self.layout.n_genes or g.shape[0] > n:
                raise ValueError(
                    f"initial_genes must have shape (k, {self.layout.n_genes}) with k <= {n} "
                    f"(the population size); got shape {np.shape(initial_genes)}"
                )
            try:
                flat[: g.shape[0]] = gray_encode(g, self.bits)
            except ValueError as exc:
                raise ValueError(f"initial_genes: {exc}") from None
        return flat

    def _check_plugin_output(self, what: str, arr: np.ndarray, shape: tuple) -> np.ndarray:
        arr = np.asarray(arr)
        if arr.shape != shape:
            raise ValueError(f"{what} returned shape {arr.shape}; expected {shape}")
        return arr

    def _recombine(self, parents: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Crossover then mutation of ``(n, L)`` parent chromosomes, each on bits or on genes."""
        c = self.config
        top = self.layout.max_value
        if self.crossover_on_genes:
            kids = self.crossover(
                gray_decode(parents, self.bits), c.crossover_rate, rng, top, **self.crossover_params
            )
        else:
            kids = self.crossover(parents, c.crossover_rate, rng, **self.crossover_params)
        if self.mutation_on_genes:
            if not self.crossover_on_genes:
                kids = gray_decode(kids, self.bits)
            return gray_encode(self.mutate(kids, rng, top, **self.mutation_params), self.bits)
        if self.crossover_on_genes:
            kids = gray_encode(kids, self.bits)
        return self.mutate(kids, rng, **self.mutation_params)

    def _vary(self) -> tuple[np.ndarray, list[np.ndarray]]:
        """Selection and variation on every island: ``(offspring (I * n_off, L), parent ranks)``."""
        c = self.config
        n_off = c.n_offspring
        offspring = np.empty((c.islands, n_off, self.length), dtype=np.uint8)
        parent_ranks = []
        for i, rng in enumerate(self.island_rngs):
            ranks = self.ranks(self.objectives[i], self.violations[i])
            parent_ranks.append(ranks)
            fitness = linear_ranking(ranks, c.selection_pressure)
            chosen = self._check_plugin_output(
                f"selection {c.selection!r}", self.select(fitness, n_off, rng), (n_off,)
            )
            kids = self._recombine(self.genomes[i, chosen], rng)
            offspring[i] = self._check_plugin_output(
                f"crossover {c.crossover!r} + mutation {c.mutation!r}", kids, (n_off, self.length)
            )
        return offspring.reshape(-1, self.length), parent_ranks

    # ------------------------------------------------------------------ evaluation results

    def _store(self, p: _Pending, result: EvaluationResult) -> None:
        """Put a checked result for the pending batch in the cache and count it."""
        obj = result.objectives
        infinite = np.isinf(obj).any(axis=1)  # an overflow: as useless as NaN
        failed = np.isnan(obj).any(axis=1) | infinite
        violation = result.violation
        no_violation = np.zeros(len(obj), dtype=bool)
        if violation is not None:
            no_violation = np.isnan(violation)
            failed |= no_violation
        if result.failed is not None:
            failed |= np.asarray(result.failed, dtype=bool)
        if failed.any():
            obj = obj.copy()
            obj[failed] = np.nan  # a declared failure ranks worst whatever it returned
            if violation is not None:
                violation = np.where(failed, 0.0, violation)
            reasons = list(result.reasons or [""] * len(obj))
            for j in np.flatnonzero(infinite):
                reasons[j] = reasons[j] or "infinite objectives"
            for j in np.flatnonzero(no_violation):
                reasons[j] = reasons[j] or "NaN constraint violation"
            self._note_failures(failed, reasons)
        self.cache.store([p.keys[i] for i in p.missing], obj, result.genes, violation)
        self.evaluations += len(p.missing)
        self.cache_hits += len(p.keys) - len(p.missing)

    def _phenotype(self, p: _Pending) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(genomes after write-back (B, L), phenotype genes (B, n_genes), objectives (B, M))``."""
        objectives, refined, has = self.cache.lookup(p.keys)
        phenotype = p.decoded.copy()
        write_back = self.config.write_back
        genomes = p.genomes
        if has.any() and write_back != "none":
            phenotype[has] = refined[has]
            if write_back == "lamarckian":
                genomes = genomes.copy()
                genomes[has] = gray_encode(phenotype[has], self.bits)
        return genomes, phenotype, objectives

    def _note_failures(self, failed: np.ndarray, reasons: Sequence[str] | None) -> None:
        first = self.failed_evaluations == 0
        self.failed_evaluations += int(failed.sum())
        for j in np.flatnonzero(failed):
            reason = (
                reasons[j] if reasons is not None and j < len(reasons) else ""
            ) or "NaN objectives"
            if len(self.failure_examples) < 10 and reason not in self.failure_examples:
                self.failure_examples.append(reason)
        if first:
            # attribute the warning to the first caller outside this package
            level, frame = 1, sys._getframe()
            while frame is not None and frame.f_code.co_filename.startswith(_PACKAGE_DIR):
                frame, level = frame.f_back, level + 1
            warnings.warn(
                f"{type(self.problem).__name__}: {int(failed.sum())} evaluation(s) failed in "
                f"generation {self.generation + 1} (they rank worst); first reason: "
                f"{self.failure_examples[0]}. RunResult.failure_examples lists more.",
                RuntimeWarning,
                stacklevel=level,
            )

    # ------------------------------------------------------------------ survival and migration

    def _survive(
        self,
        parent_ranks: list[np.ndarray],
        genomes: np.ndarray,
        genes: np.ndarray,
        obj: np.ndarray,
        violations: np.ndarray,
    ) -> None:
        c = self.config
        n_off, n_ins, n = c.n_offspring, c.n_inserted, c.island_size
        genomes = genomes.reshape(c.islands, n_off, self.length)
        genes = genes.reshape(c.islands, n_off, -1)
        obj = obj.reshape(c.islands, n_off, self.m)
        violations = violations.reshape(c.islands, n_off)
        for i, rng in enumerate(self.island_rngs):
            if self.joint_ranking:  # (mu + lambda): parents and offspring ranked together
                joint = self.ranks(
                    np.concatenate([self.objectives[i], obj[i]]),
                    np.concatenate([self.violations[i], violations[i]]),
                    keep=n,
                )
                ranks_parents, ranks_offspring = joint[:n], joint[n:]
            else:
                ranks_parents = parent_ranks[i]
                ranks_offspring = self.ranks(obj[i], violations[i])
            slots, chosen = self.reinsert(ranks_parents, ranks_offspring, n_ins, rng, c.elitism)
            apply_reinsertion(slots, chosen, self.genomes[i], genomes[i])
            apply_reinsertion(slots, chosen, self.genes[i], genes[i])
            apply_reinsertion(slots, chosen, self.objectives[i], obj[i])
            apply_reinsertion(slots, chosen, self.violations[i], violations[i])
        self.generation += 1
        mig = c.migration
        if (
            mig.interval
            and self.n_migrants
            and c.islands > 1
            and self.generation % mig.interval == 0
        ):
            self._migrate()

    def _migrate(self) -> None:
        mig = self.config.migration
        ranks = np.stack(
            [self.ranks(o, v) for o, v in zip(self.objectives, self.violations, strict=True)]
        )
        plan = plan_migration(
            ranks,
            self.adjacency,
            self.n_migrants,
            self.migration_rng,
            mig.emigrants,
            mig.immigrants,
        )
        if len(plan) == 0:
            return
        packed = np.packbits(self.genomes[plan.src_island, plan.src_index], axis=1)
        moved_obj = self.objectives[plan.src_island, plan.src_index]
        for t in range(len(plan)):
            self.migration_log.append(
                {
                    "generation": int(self.generation),
                    "source": int(plan.src_island[t]),
                    "destination": int(plan.dst_island[t]),
                    "source_index": int(plan.src_index[t]),
                    "destination_index": int(plan.dst_index[t]),
                    "genome": packed[t].tobytes().hex(),
                    "objectives": [float(v) for v in moved_obj[t]],
                }
            )
        apply_migration(plan, self.genomes, self.genes, self.objectives, self.violations)

    # ------------------------------------------------------------------ reports and results

    def _history_rows(self) -> list[dict]:
        return island_rows(
            self.generation,
            self.objectives,
            self.names,
            self.evaluations,
            self.cache_hits,
            self.wall_seconds,
            self.ref,
            self.violations,
        )

    def report(self) -> GenerationReport:
        """What a callback sees about the last completed generation."""
        _, front = population_front(self.genes, self.objectives, self.violations)
        with np.errstate(invalid="ignore"):
            flat = self.objectives.reshape(-1, self.m)
            flat = np.where(feasible_mask(flat, self.violations.reshape(-1))[:, None], flat, np.nan)
            best = np.where(np.isnan(flat), np.inf, flat).min(axis=0)
            best[np.all(np.isnan(flat), axis=0)] = np.nan
        rows = [r for r in self.history if r["generation"] == self.generation]
        return GenerationReport(
            generation=self.generation,
            evaluations=self.evaluations,
            cache_hits=self.cache_hits,
            wall_seconds=self.wall_seconds,
            best=best,
            history=rows,
            front_objectives=front,
        )

    def stop_reason(self, termination: Termination) -> str | None:
        """The first criterion of ``termination`` the run meets now, or None."""
        t = termination
        if self.generation < 0:
            return None
        if t.generations is not None and self.generation >= t.generations:
            return "generations"
        if t.max_evaluations is not None and self.evaluations >= t.max_evaluations:
            return "max_evaluations"
        if t.wall_time is not None and self.wall_seconds >= t.wall_time:
            return "wall_time"
        if t.target is not None:
            ok = self.violations == 0  # only a feasible individual meets a target
            for k, v in t.target.items():
                with np.errstate(invalid="ignore"):
                    ok &= self.objectives[..., k] <= v
            if ok.any():
                return "target"
        return None

    def result(
        self, termination: Termination | None = None, stopped_by: str = "caller"
    ) -> RunResult:
        """The run so far as a :class:`RunResult` (``termination`` defaults to the generations run)."""
        if termination is None:
            termination = Termination(generations=max(self.generation, 0))
        front_genes, front_obj = population_front(self.genes, self.objectives, self.violations)
        columns = ["generation", "island", "evaluations", "cache_hits", "wall_seconds"]
        return RunResult(
            config=self.config,
            termination=termination,
            seed=self.seed,
            objective_names=self.names,
            generations=self.generation,
            evaluations=self.evaluations,
            cache_hits=self.cache_hits,
            wall_seconds=self.wall_seconds,
            stopped_by=stopped_by,
            genomes=self.genomes.copy(),
            genes=self.genes.copy(),
            objectives=self.objectives.copy(),
            front_genes=front_genes,
            front_objectives=front_obj,
            history=history_frame(self.history, columns),
            migrations=history_frame(self.migration_log, _MIGRATION_COLUMNS),
            failed_evaluations=self.failed_evaluations,
            failure_examples=tuple(self.failure_examples),
            violations=self.violations.copy(),
        )

    # ------------------------------------------------------------------ checkpoints

    def _identity(self) -> dict:
        """What must match for a checkpoint to be resumed (everything but the termination).

        A problem with a ``fingerprint()`` method (see :class:`evo.problem.Problem`) adds it as
        ``problem_fingerprint``, e.g. a digest of its data and its options.
        """
        identity = json.loads(
            json.dumps(
                {
                    "format": _FORMAT,
                    "problem": type(self.problem).__qualname__,
                    "config": self.config.to_dict(),
                    "seed": _seed_json(self.seed),
                    "layout": [int(self.layout.n_genes), int(self.layout.bits)],
                    "objective_names": list(self.names),
                    "reference_point": None if self.ref is None else [float(v) for v in self.ref],
                }
            )
        )
        if self.fingerprint is not None:
            identity[PROBLEM_FINGERPRINT] = self.fingerprint
        return identity

    def save_checkpoint(
        self, directory: str | Path, termination: Termination | None = None
    ) -> None:
        """Write the complete state to ``directory`` (atomically; see :mod:`evo.checkpoint`).

        Raises:
            RuntimeError: between :meth:`ask` and :meth:`tell` (a generation is half done).
        """
        if self._pending is not None:
            raise RuntimeError(
                "cannot checkpoint between ask() and tell(); tell the pending evaluation first"
            )
        arrays = {
            "genomes": self.genomes,
            "genes": self.genes,
            "objectives": self.objectives,
            "violations": self.violations,
            **self.cache.to_arrays(),
        }
        meta = {
            "identity": self._identity(),
            "termination": None if termination is None else termination.to_dict(),
            "generation": self.generation,
            "evaluations": self.evaluations,
            "cache_hits": self.cache_hits,
            "failed": self.failed_evaluations,
            "failure_examples": self.failure_examples,
            "wall_seconds": self.wall_seconds,
            "island_states": [ckpt.generator_state(r) for r in self.island_rngs],
            "migration_state": ckpt.generator_state(self.migration_rng),
            "init_state": ckpt.generator_state(self.init_rng),
            "history": self.history,
            "migrations": self.migration_log,
        }
        ckpt.save_checkpoint(Path(directory), arrays, meta)

    def load_checkpoint(self, directory: str | Path) -> None:
        """Replace the state by the checkpoint in ``directory``, written by the same run.

        Raises:
            CheckpointMismatchError: the checkpoint comes from another configuration, seed,
                problem (its type or its ``fingerprint()``), layout, objective names or
                reference point.
            CheckpointError: the file is damaged or edited, or its contents are not a state of
                this run (:mod:`evo.checkpoint_state`); the message names the file and field.
            FileNotFoundError: no checkpoint in ``directory``.
        """
        directory = Path(directory)
        arrays, meta = ckpt.load_checkpoint(directory)
        stored, now = meta.get("identity", {}), self._identity()
        if stored != now:
            diffs = _differences(stored, now)
            raise CheckpointMismatchError(
                f"the checkpoint in {directory} was written by a different run; only the "
                f"termination may change on resume. Differences (checkpoint vs now): "
                + "; ".join(f"{k}: {a!r} vs {b!r}" for k, a, b in diffs),
                diffs,
            )
        c = self.config
        check_state(
            arrays,
            meta,
            directory / ckpt.CHECKPOINT_NAME,
            ExpectedState(
                c.islands,
                c.island_size,
                self.length,
                self.layout.n_genes,
                self.m,
                self.layout.max_value,
            ),
        )
        self.genomes = arrays["genomes"].astype(np.uint8)
        self.genes = arrays["genes"].astype(np.int64)
        self.objectives = arrays["objectives"].astype(np.float64)
        shape = (c.islands, c.island_size)
        self.violations = (
            arrays["violations"].astype(np.float64) if "violations" in arrays else np.zeros(shape)
        )
        self.cache = EvaluationCache.from_arrays(arrays, self.length, self.layout.n_genes, self.m)
        self.generation = int(meta["generation"])
        self.evaluations = int(meta["evaluations"])
        self.cache_hits = int(meta["cache_hits"])
        self.failed_evaluations = int(meta["failed"])
        self.failure_examples = list(meta["failure_examples"])
        self.wall_seconds = float(meta["wall_seconds"])
        self.island_rngs = [ckpt.generator_from_state(s) for s in meta["island_states"]]
        self.migration_rng = ckpt.generator_from_state(meta["migration_state"])
        self.init_rng = ckpt.generator_from_state(meta["init_state"])
        self.history = list(meta["history"])
        self.migration_log = list(meta["migrations"])
        self._pending = None
        self._clock = None


@dataclass(frozen=True)
class _Pending:
    """A generation between ask and tell: its chromosomes, keys and the genomes to evaluate."""

    genomes: np.ndarray  # (B, L) uint8 offspring (or the initial population)
    parent_ranks: list[np.ndarray] | None  # per island, the ranks used for selection
    keys: list[bytes]  # cache keys of the B chromosomes
    missing: np.ndarray  # positions of the distinct uncached chromosomes
    decoded: np.ndarray  # (B, n_genes) decoded genes


def _differences(a: Any, b: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """``(dotted field, a's value, b's value)`` wherever two JSON documents differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += _differences(a.get(key), b.get(key), f"{prefix}{key}.")
        return out
    return [] if a == b else [(prefix.rstrip("."), a, b)]


def run(
    *,
    problem: Problem,
    config: GAConfig,
    termination: Termination,
    seed: int | np.random.SeedSequence = 0,
    backend: Any | None = None,
    checkpoint_dir: str | Path | None = None,
    checkpoint_every: int = 1,
    resume: bool = False,
    callbacks: Sequence[Callable[[GenerationReport], bool | None]] = (),
    reference_point: np.ndarray | Sequence[float] | None = None,
    initial_genes: np.ndarray | None = None,
    on_checkpoint_error: Callable[[OSError], None] | None = None,
) -> RunResult:
    """Evolve ``problem`` under ``config`` until ``termination`` (keyword arguments only).

    This is :class:`Engine` stepped until the termination, with checkpoints and callbacks.

    Args:
        problem: a :class:`evo.problem.Problem` (genome layout, objective names, ``evaluate``).
        config: the GA settings, e.g. ``evo.preset("nsga2")``.
        termination: when to stop (checked after every generation, generation 0 included).
        seed: an integer or a ``SeedSequence``; it alone determines the run.
        backend: an evaluation backend (:mod:`evo.backends`); None uses a ``SerialBackend``.
            The engine calls ``backend.start(problem)``, and ``close()`` only on a backend it
            created itself.
        checkpoint_dir: where to write ``checkpoint.npz`` (None: no checkpoints).
        checkpoint_every: write a checkpoint every this many generations (and always at the end).
        resume: continue from the checkpoint in ``checkpoint_dir`` (which must exist and come from
            a run with the same configuration, seed, problem layout, problem fingerprint, objective
            names and reference point; only the termination may differ, and its ``generations``
            may not be fewer than the checkpoint's). ``initial_genes`` is then ignored.
        callbacks: called after each generation (after the checkpoint is written) with a
            :class:`GenerationReport`; returning True stops the run. Exceptions propagate.
        reference_point: ``(M,)``; when given the history gets a ``hypervolume`` column.
        initial_genes: ``(k, n_genes)`` or ``(n_islands, island_size, n_genes)`` integer genes
            that replace the first k random individuals of generation 0 (island-major order).
        on_checkpoint_error: None (a checkpoint that cannot be written, e.g. on a full disk,
            raises its ``OSError``), or called with that ``OSError`` and the run goes on: the
            previous checkpoint stays whole (written atomically) and the run's result is kept.

    Returns:
        A :class:`RunResult`.

    Raises:
        CheckpointMismatchError: ``resume=True`` with a checkpoint of a different run.
        CheckpointError: ``resume=True`` with a damaged or edited checkpoint, or one already
            past ``termination.generations``.
        FileNotFoundError: ``resume=True`` and no checkpoint in ``checkpoint_dir``.
        ValueError: bad arguments (named in the message).
    """
    if not isinstance(termination, Termination):
        raise TypeError(f"termination must be a Termination; got {type(termination).__name__}")
    if (
        isinstance(checkpoint_every, bool)
        or not isinstance(checkpoint_every, int)
        or checkpoint_every < 1
    ):
        raise ValueError(f"checkpoint_every must be an integer >= 1; got {checkpoint_every!r}")
    if resume and checkpoint_dir is None:
        raise ValueError("resume=True needs a checkpoint_dir to resume from")
    if callable(callbacks):
        callbacks = (callbacks,)
    if termination.target is not None:
        m = len(getattr(problem, "objective_names", ()))
        for k in termination.target:
            if k >= m:
                raise ValueError(
                    f"Termination.target names objective {k}; the problem has {m} objectives"
                )
    engine = Engine(
        problem=problem,
        config=config,
        seed=seed,
        backend=backend,
        reference_point=reference_point,
        initial_genes=None if resume else initial_genes,
    )
    directory = None if checkpoint_dir is None else Path(checkpoint_dir)
    saved_at = None

    def save() -> None:
        try:
            engine.save_checkpoint(directory, termination)
        except OSError as exc:
            if on_checkpoint_error is None:
                raise
            on_checkpoint_error(exc)

    with engine:
        if resume:
            engine.load_checkpoint(directory)
            saved_at = engine.generation
            if termination.generations is not None and engine.generation > termination.generations:
                raise ckpt.CheckpointError(
                    f"the checkpoint in {directory} is at generation {engine.generation}, past "
                    f"the {termination.generations} generations asked for; resume with at "
                    f"least {engine.generation} (the generations count from the start)"
                )
        stopped = engine.stop_reason(termination)
        while stopped is None:
            engine.step()
            stopped = engine.stop_reason(termination)
            if directory is not None and (
                stopped is not None or engine.generation % checkpoint_every == 0
            ):
                save()
                saved_at = engine.generation
            if callbacks:
                report = engine.report()
                for cb in callbacks:
                    if cb(report) is True and stopped is None:
                        stopped = "callback"
        if directory is not None and saved_at != engine.generation:
            save()
        return engine.result(termination, stopped)
