"""The island-model generation loop (the Sheffield / GEATbx multi-population GA of Nemes 2016).

One generation, for every island ``i`` with its own random stream (method notes, section 6):

1. rank the island's objectives with ``config.ranker`` (lower is better, failed evaluations
   worst) and turn the ranks into linear-ranking fitness with selection pressure SP
   (``fitness = 2 - SP + 2 (SP - 1)(pos - 1)/(N - 1)``, notes section 7);
2. select ``n_offspring = round(GGAP * N)`` parents by ``config.selection`` (stochastic
   universal sampling in the paper), recombine them (``config.crossover``, rate ``crossover_rate``)
   and mutate them (``config.mutation``);

then the offspring of all islands are evaluated together (one ``backend.evaluate`` call per
generation, only the genomes not yet in the cache, each distinct genome once), refined genes are
written back into the chromosomes (Lamarckian) or used as the phenotype only (Baldwinian), and
on every island ``round(insertion_rate * n_offspring)`` offspring replace parents
(``config.reinsertion``). Every ``migration.interval`` generations the islands exchange
individuals (:mod:`evo.migration`), logged as (generation, source, destination, genome,
objectives). Generation 0 is the evaluated random initial population.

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
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evo import checkpoint as ckpt
from evo.atomic import atomic_write
from evo.config import GAConfig, Termination
from evo.encoding import gray_decode, gray_encode, random_genomes
from evo.history import history_frame, island_rows, population_front
from evo.migration import apply_migration, get_topology, plan_migration
from evo.problem import Problem, check_result
from evo.ranking import get_ranker, linear_ranking
from evo.reinsertion import apply_reinsertion, get_reinsertion

__all__ = ["run", "RunResult", "GenerationReport", "CheckpointMismatchError"]

_FORMAT = 1


class CheckpointMismatchError(ValueError):
    """``resume=True`` found a checkpoint written by a different run (config, seed or problem)."""


@dataclass(frozen=True)
class GenerationReport:
    """What a callback sees after each generation (including generation 0).

    Attributes:
        generation: the generation just completed.
        evaluations: cumulative number of new unique genomes evaluated.
        cache_hits: cumulative number of genomes answered from the cache.
        wall_seconds: cumulative wall time of the run (over resumes).
        best: ``(M,)`` per-objective minima over the whole population (NaN if all failed).
        history: this generation's history rows (one dict per island).
        front_objectives: ``(K, M)`` objectives of the population's non-dominated set.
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
        front_genes, front_objectives: the final non-dominated set of the whole population,
            duplicates removed, sorted by objectives (:func:`evo.history.population_front`).
        history: one row per generation and island (:mod:`evo.history`).
        migrations: the migration log, one row per migrant: generation, source, destination,
            source_index, destination_index, genome (hex of the packed chromosome bits),
            objectives (list of M floats).
        failed_evaluations: how many of the evaluated genomes failed (NaN objectives).
        failure_examples: the reasons given for the first (up to 10) distinct failures.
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

    def save(self, directory: str | Path) -> dict[str, Path]:
        """Write ``history.parquet``, ``front.parquet``, ``migrations.parquet`` and ``summary.json``
        (each atomically)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        paths = {
            "history": directory / "history.parquet",
            "front": directory / "front.parquet",
            "migrations": directory / "migrations.parquet",
            "summary": directory / "summary.json",
        }
        for key, table in (
            ("history", self.history),
            ("front", self.front_frame()),
            ("migrations", self.migrations),
        ):
            atomic_write(paths[key], lambda fh, table=table: table.to_parquet(fh, index=False))
        summary = {
            "config": self.config.to_dict(),
            "termination": self.termination.to_dict(),
            "seed": _seed_json(self.seed),
            "generations": self.generations,
            "evaluations": self.evaluations,
            "cache_hits": self.cache_hits,
            "wall_seconds": self.wall_seconds,
            "stopped_by": self.stopped_by,
            "failed_evaluations": self.failed_evaluations,
            "failure_examples": list(self.failure_examples),
            "population_digest": self.population_digest(),
        }
        text = json.dumps(summary, indent=1)
        atomic_write(paths["summary"], lambda fh: fh.write(text.encode()))
        return paths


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
            f"seed must be an integer >= 0 or a numpy.random.SeedSequence; got {seed!r}"
        )
    return np.random.SeedSequence(int(seed))


def _seed_json(seed: int | np.random.SeedSequence) -> dict:
    ss = _seed_sequence(seed)
    return {"entropy": str(ss.entropy), "spawn_key": [int(k) for k in ss.spawn_key]}


class _Engine:
    """Holds one run's components and state (the public entry point is :func:`run`)."""

    def __init__(
        self,
        problem: Problem,
        config: GAConfig,
        termination: Termination,
        seed: int | np.random.SeedSequence,
        reference_point: np.ndarray | None,
    ) -> None:
        from evo import operators, selection  # imported here to keep ``import evo`` light

        if not isinstance(config, GAConfig):
            raise TypeError(f"config must be a GAConfig; got {type(config).__name__}")
        if not isinstance(termination, Termination):
            raise TypeError(f"termination must be a Termination; got {type(termination).__name__}")
        for attr in ("layout", "objective_names", "evaluate"):
            if not hasattr(problem, attr):
                raise TypeError(
                    f"problem {type(problem).__name__} has no {attr!r} (see evo.problem.Problem)"
                )
        self.problem = problem
        self.config = config
        self.termination = termination
        self.seed = seed
        self.names = tuple(str(n) for n in problem.objective_names)
        self.m = len(self.names)
        if self.m < 1:
            raise ValueError("problem.objective_names must name at least one objective")
        if termination.target is not None:
            for k in termination.target:
                if k >= self.m:
                    raise ValueError(
                        f"Termination.target names objective {k}; the problem has {self.m} objectives"
                    )
        self.layout = problem.layout
        self.bits = int(self.layout.bits)
        self.length = int(self.layout.length)
        self.ref = None
        if reference_point is not None:
            ref = np.asarray(reference_point, dtype=np.float64)
            if ref.shape != (self.m,) or not np.all(np.isfinite(ref)):
                raise ValueError(
                    f"reference_point must be {self.m} finite values (one per objective); got {reference_point!r}"
                )
            self.ref = ref
        self.ranker = get_ranker(config.ranker, **config.ranker_params)
        # fail before anything is evaluated when the ranker cannot rank M objectives (e.g. a
        # weighted sum with a different number of weights)
        self.ranker(np.zeros((1, self.m)))
        self.select = selection.SELECTIONS[config.selection]
        self.crossover = operators.CROSSOVERS[config.crossover]
        self.mutate = operators.MUTATIONS[config.mutation]
        self.mutation_params = dict(config.mutation_params)
        self.reinsert = get_reinsertion(config.reinsertion)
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
        self.cache: dict[bytes, tuple[np.ndarray, np.ndarray | None]] = {}
        self.generation = -1
        self.evaluations = 0
        self.cache_hits = 0
        self.failed = 0
        self.failure_examples: list[str] = []
        self.wall_seconds = 0.0
        self.history: list[dict] = []
        self.migration_log: list[dict] = []
        self.backend = None

    # ------------------------------------------------------------------ evaluation

    def _evaluate(self, genomes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate ``(B, L)`` genomes through the cache.

        Returns:
            ``(genomes_after_write_back (B, L), phenotype genes (B, n_genes), objectives (B, M))``.
        """
        packed = np.packbits(genomes, axis=1)
        keys = [row.tobytes() for row in packed]
        cache = self.cache
        new_rows: list[int] = []
        pending: set[bytes] = set()
        for i, k in enumerate(keys):
            if k not in cache and k not in pending:
                pending.add(k)
                new_rows.append(i)
        decoded = gray_decode(genomes, self.bits)
        if new_rows:
            batch = decoded[new_rows]
            # any backend, even a user's own, is held to the problem contract
            result = check_result(self.backend.evaluate(batch), len(new_rows), self.problem)
            obj = result.objectives
            refined = result.genes
            failed = np.isnan(obj).any(axis=1)
            if result.failed is not None:
                failed |= np.asarray(result.failed, dtype=bool)
            if failed.any():
                obj = obj.copy()
                obj[failed] = np.nan  # a declared failure ranks worst whatever it returned
                self._note_failures(failed, result.reasons)
            for j, i in enumerate(new_rows):
                cache[keys[i]] = (obj[j].copy(), None if refined is None else refined[j].copy())
        self.evaluations += len(new_rows)
        self.cache_hits += len(keys) - len(new_rows)
        entries = [cache[k] for k in keys]
        objectives = np.stack([e[0] for e in entries]) if entries else np.zeros((0, self.m))
        phenotype = decoded.copy()
        has = [i for i, e in enumerate(entries) if e[1] is not None]
        write_back = self.config.write_back
        if has and write_back != "none":
            phenotype[has] = np.stack([entries[i][1] for i in has])
        out_genomes = genomes
        if has and write_back == "lamarckian":
            out_genomes = genomes.copy()
            out_genomes[has] = gray_encode(phenotype[has], self.bits)
        return out_genomes, phenotype, objectives

    def _note_failures(self, failed: np.ndarray, reasons: Sequence[str] | None) -> None:
        first = self.failed == 0
        self.failed += int(failed.sum())
        for j in np.flatnonzero(failed):
            reason = (
                reasons[j] if reasons is not None and j < len(reasons) else ""
            ) or "NaN objectives"
            if len(self.failure_examples) < 10 and reason not in self.failure_examples:
                self.failure_examples.append(reason)
        if first:
            warnings.warn(
                f"{type(self.problem).__name__}: {int(failed.sum())} evaluation(s) failed in "
                f"generation {self.generation + 1} (they rank worst); first reason: "
                f"{self.failure_examples[0]}. RunResult.failure_examples lists more.",
                RuntimeWarning,
                stacklevel=5,
            )

    # ------------------------------------------------------------------ generations

    def initialise(self, initial_genes: np.ndarray | None) -> None:
        """Generation 0: a uniformly random population (optionally seeded), evaluated."""
        c = self.config
        n = c.population_size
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
        genomes, genes, obj = self._evaluate(flat)
        shape = (c.islands, c.island_size)
        self.genomes = genomes.reshape(*shape, self.length)
        self.genes = genes.reshape(*shape, -1)
        self.objectives = obj.reshape(*shape, self.m)
        self.generation = 0

    def _check_plugin_output(self, what: str, arr: np.ndarray, shape: tuple) -> np.ndarray:
        arr = np.asarray(arr)
        if arr.shape != shape:
            raise ValueError(f"{what} returned shape {arr.shape}; expected {shape}")
        return arr

    def step(self) -> None:
        """One generation on every island, then migration when it is due."""
        c = self.config
        n_off, n_ins = c.n_offspring, c.n_inserted
        offspring = np.empty((c.islands, n_off, self.length), dtype=np.uint8)
        parent_ranks = []
        for i, rng in enumerate(self.island_rngs):
            ranks = self.ranker(self.objectives[i])
            parent_ranks.append(ranks)
            fitness = linear_ranking(ranks, c.selection_pressure)
            chosen = self._check_plugin_output(
                f"selection {c.selection!r}", self.select(fitness, n_off, rng), (n_off,)
            )
            parents = self.genomes[i, chosen]
            kids = self.crossover(parents, c.crossover_rate, rng)
            kids = self.mutate(kids, rng, **self.mutation_params)
            offspring[i] = self._check_plugin_output(
                f"crossover {c.crossover!r} + mutation {c.mutation!r}", kids, (n_off, self.length)
            )
        genomes, genes, obj = self._evaluate(offspring.reshape(-1, self.length))
        genomes = genomes.reshape(c.islands, n_off, self.length)
        genes = genes.reshape(c.islands, n_off, -1)
        obj = obj.reshape(c.islands, n_off, self.m)
        for i, rng in enumerate(self.island_rngs):
            slots, chosen = self.reinsert(
                parent_ranks[i], self.ranker(obj[i]), n_ins, rng, c.elitism
            )
            apply_reinsertion(slots, chosen, self.genomes[i], genomes[i])
            apply_reinsertion(slots, chosen, self.genes[i], genes[i])
            apply_reinsertion(slots, chosen, self.objectives[i], obj[i])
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
        ranks = np.stack([self.ranker(o) for o in self.objectives])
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
        apply_migration(plan, self.genomes, self.genes, self.objectives)

    # ------------------------------------------------------------------ bookkeeping

    def record(self) -> list[dict]:
        rows = island_rows(
            self.generation,
            self.objectives,
            self.names,
            self.evaluations,
            self.cache_hits,
            self.wall_seconds,
            self.ref,
        )
        self.history.extend(rows)
        return rows

    def report(self, rows: list[dict]) -> GenerationReport:
        _, front = population_front(self.genes, self.objectives)
        with np.errstate(invalid="ignore"):
            flat = self.objectives.reshape(-1, self.m)
            best = np.where(np.isnan(flat), np.inf, flat).min(axis=0)
            best[np.all(np.isnan(flat), axis=0)] = np.nan
        return GenerationReport(
            generation=self.generation,
            evaluations=self.evaluations,
            cache_hits=self.cache_hits,
            wall_seconds=self.wall_seconds,
            best=best,
            history=rows,
            front_objectives=front,
        )

    def stop_reason(self) -> str | None:
        t = self.termination
        if t.generations is not None and self.generation >= t.generations:
            return "generations"
        if t.max_evaluations is not None and self.evaluations >= t.max_evaluations:
            return "max_evaluations"
        if t.wall_time is not None and self.wall_seconds >= t.wall_time:
            return "wall_time"
        if t.target is not None:
            ok = np.ones(self.objectives.shape[:2], dtype=bool)
            for k, v in t.target.items():
                with np.errstate(invalid="ignore"):
                    ok &= self.objectives[..., k] <= v
            if ok.any():
                return "target"
        return None

    def result(self, stopped_by: str) -> RunResult:
        front_genes, front_obj = population_front(self.genes, self.objectives)
        columns = ["generation", "island", "evaluations", "cache_hits", "wall_seconds"]
        return RunResult(
            config=self.config,
            termination=self.termination,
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
            failed_evaluations=self.failed,
            failure_examples=tuple(self.failure_examples),
        )

    # ------------------------------------------------------------------ checkpoints

    def _identity(self) -> dict:
        """What must match for a checkpoint to be resumed (everything but the termination)."""
        return json.loads(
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

    def save(self, directory: Path) -> None:
        keys = list(self.cache)
        nb = (self.length + 7) // 8
        k = len(keys)
        cache_keys = np.frombuffer(b"".join(keys), dtype=np.uint8).reshape(k, nb)
        cache_obj = np.stack([self.cache[x][0] for x in keys]) if k else np.zeros((0, self.m))
        has = np.array([self.cache[x][1] is not None for x in keys], dtype=bool)
        cache_genes = np.zeros((k, self.layout.n_genes), dtype=np.int64)
        for j, x in enumerate(keys):
            if has[j]:
                cache_genes[j] = self.cache[x][1]
        arrays = {
            "genomes": self.genomes,
            "genes": self.genes,
            "objectives": self.objectives,
            "cache_keys": cache_keys,
            "cache_objectives": cache_obj,
            "cache_genes": cache_genes,
            "cache_has_genes": has,
        }
        meta = {
            "identity": self._identity(),
            "termination": self.termination.to_dict(),
            "generation": self.generation,
            "evaluations": self.evaluations,
            "cache_hits": self.cache_hits,
            "failed": self.failed,
            "failure_examples": self.failure_examples,
            "wall_seconds": self.wall_seconds,
            "island_states": [ckpt.generator_state(r) for r in self.island_rngs],
            "migration_state": ckpt.generator_state(self.migration_rng),
            "init_state": ckpt.generator_state(self.init_rng),
            "history": self.history,
            "migrations": self.migration_log,
        }
        ckpt.save_checkpoint(directory, arrays, meta)

    def restore(self, directory: Path) -> None:
        arrays, meta = ckpt.load_checkpoint(directory)
        stored, now = meta.get("identity", {}), self._identity()
        if stored != now:
            diffs = _differences(stored, now)
            raise CheckpointMismatchError(
                f"the checkpoint in {directory} was written by a different run; only the "
                f"termination may change on resume. Differences (checkpoint vs now): {'; '.join(diffs)}"
            )
        self.genomes = arrays["genomes"].astype(np.uint8)
        self.genes = arrays["genes"].astype(np.int64)
        self.objectives = arrays["objectives"].astype(np.float64)
        self.cache = {}
        for j in range(arrays["cache_keys"].shape[0]):
            g = arrays["cache_genes"][j].copy() if arrays["cache_has_genes"][j] else None
            self.cache[arrays["cache_keys"][j].tobytes()] = (
                arrays["cache_objectives"][j].copy(),
                g,
            )
        self.generation = int(meta["generation"])
        self.evaluations = int(meta["evaluations"])
        self.cache_hits = int(meta["cache_hits"])
        self.failed = int(meta["failed"])
        self.failure_examples = list(meta["failure_examples"])
        self.wall_seconds = float(meta["wall_seconds"])
        self.island_rngs = [ckpt.generator_from_state(s) for s in meta["island_states"]]
        self.migration_rng = ckpt.generator_from_state(meta["migration_state"])
        self.init_rng = ckpt.generator_from_state(meta["init_state"])
        self.history = list(meta["history"])
        self.migration_log = list(meta["migrations"])


def _differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += _differences(a.get(key), b.get(key), f"{prefix}{key}.")
        return out
    return [] if a == b else [f"{prefix.rstrip('.')}: {a!r} vs {b!r}"]


def run(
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
) -> RunResult:
    """Evolve ``problem`` under ``config`` until ``termination``.

    Args:
        problem: a :class:`evo.problem.Problem` (genome layout, objective names, ``evaluate``).
        config: the GA settings, e.g. ``evo.preset("nemes2016")``.
        termination: when to stop (checked after every generation, generation 0 included).
        seed: an integer or a ``SeedSequence``; it alone determines the run.
        backend: an evaluation backend (:mod:`evo.backends`); None uses a ``SerialBackend``.
            The engine calls ``backend.start(problem)``, and ``close()`` only on a backend it
            created itself.
        checkpoint_dir: where to write ``checkpoint.npz`` (None: no checkpoints).
        checkpoint_every: write a checkpoint every this many generations (and always at the end).
        resume: continue from the checkpoint in ``checkpoint_dir`` (which must exist and come from
            a run with the same configuration, seed, problem layout, objective names and reference
            point; only the termination may differ). ``initial_genes`` is then ignored.
        callbacks: called after each generation (after the checkpoint is written) with a
            :class:`GenerationReport`; returning True stops the run. Exceptions propagate.
        reference_point: ``(M,)``; when given the history gets a ``hypervolume`` column.
        initial_genes: ``(k, n_genes)`` or ``(n_islands, island_size, n_genes)`` integer genes
            that replace the first k random individuals of generation 0 (island-major order).

    Returns:
        A :class:`RunResult`.

    Raises:
        CheckpointMismatchError: ``resume=True`` with a checkpoint of a different run.
        FileNotFoundError: ``resume=True`` and no checkpoint in ``checkpoint_dir``.
        ValueError: bad arguments (named in the message).
    """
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
    engine = _Engine(problem, config, termination, seed, reference_point)
    directory = None if checkpoint_dir is None else Path(checkpoint_dir)
    created = backend is None
    if created:
        from evo.backends.serial import SerialBackend

        backend = SerialBackend()
    engine.backend = backend
    saved_at = None
    try:
        if resume:
            engine.restore(directory)
            saved_at = engine.generation
            stopped = engine.stop_reason()
            if stopped is not None:
                return engine.result(stopped)
        backend.start(problem)
        t0 = time.perf_counter()
        wall0 = engine.wall_seconds
        stopped = None
        while stopped is None:
            if engine.generation < 0:
                engine.initialise(initial_genes)
            else:
                engine.step()
            engine.wall_seconds = wall0 + (time.perf_counter() - t0)
            rows = engine.record()
            stopped = engine.stop_reason()
            if directory is not None and (
                stopped is not None or engine.generation % checkpoint_every == 0
            ):
                engine.save(directory)
                saved_at = engine.generation
            if callbacks:
                report = engine.report(rows)
                for cb in callbacks:
                    if cb(report) is True and stopped is None:
                        stopped = "callback"
        if directory is not None and saved_at != engine.generation:
            engine.save(directory)
        return engine.result(stopped)
    finally:
        if created:
            backend.close()
