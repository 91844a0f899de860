"""What a checkpoint's contents must satisfy before a run resumes from them.

:func:`evo.checkpoint.load_checkpoint` refuses a damaged or edited file; this module checks that
the arrays and counters it holds are a state the engine could have written for *this* run:
every array present with the shape of the configuration and genome layout and the right kind
of dtype, 0/1 chromosomes, genes in range, constraint violations >= 0, objectives finite or NaN (the engine stores every
failed evaluation as NaN, so an infinite objective can only come from outside), one cache row
per evaluated genome, counters that add up and generator states NumPy accepts. (Under
Lamarckian write-back a population genome need not be in the cache: it is keyed by the genome
before the write-back.)
The first violation is raised as one :class:`evo.checkpoint.CheckpointError` naming the file and
the field.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evo.checkpoint import CheckpointError, generator_from_state

__all__ = ["ExpectedState", "check_state"]


@dataclass(frozen=True)
class ExpectedState:
    """The sizes a checkpoint of a run must have.

    Attributes:
        islands, island_size: the configuration's.
        length: bits per chromosome L.
        n_genes: genes per chromosome.
        n_objectives: M.
        max_gene: the largest value a gene may take.
    """

    islands: int
    island_size: int
    length: int
    n_genes: int
    n_objectives: int
    max_gene: int


def _fail(path: Path, field: str, problem: str) -> None:
    raise CheckpointError(f"{path}: {field}: {problem}")


def _array(arrays: Mapping[str, np.ndarray], path: Path, name: str, shape: tuple, kind: str):
    if name not in arrays:
        _fail(path, name, "missing")
    a = arrays[name]
    if a.dtype.kind not in kind:
        _fail(path, name, f"dtype {a.dtype} is not {_KINDS[kind]}")
    if a.shape != shape:
        _fail(path, name, f"shape {a.shape}; expected {shape}")
    return a


_KINDS = {"u": "unsigned integer", "iu": "integer", "f": "floating point", "b": "bool"}


def _count(meta: Mapping, path: Path, name: str) -> int:
    v = meta.get(name)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        _fail(path, name, f"must be an integer >= 0; got {v!r}")
    return v


def _generators(meta: Mapping, path: Path, name: str, count: int | None) -> None:
    states = meta.get(name)
    items = states if count is not None else [states]
    if count is not None and (not isinstance(states, list) or len(states) != count):
        got = len(states) if isinstance(states, list) else type(states).__name__
        _fail(path, name, f"must list {count} generator states; got {got}")
    for k, state in enumerate(items):
        try:
            generator_from_state(state)
        except ValueError as exc:
            _fail(path, f"{name}[{k}]" if count is not None else name, str(exc))


def _objectives(a: np.ndarray, path: Path, name: str) -> None:
    bad = np.isinf(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        _fail(
            path,
            name,
            f"value {float(a[idx])} at {idx}; objectives are finite or NaN (failed evaluation)",
        )


def check_state(
    arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], path: Path, expected: ExpectedState
) -> None:
    """Refuse a checkpoint whose contents are not a state of the expected run.

    Args:
        arrays: the checkpoint's arrays (``genomes``, ``genes``, ``objectives`` and the cache's).
        meta: its metadata (counters, generator states, history, migration log).
        path: the file, for the messages.
        expected: the sizes of the run.

    Raises:
        CheckpointError: the first violation, naming ``path`` and the field.
    """
    e = expected
    pop = (e.islands, e.island_size)
    genomes = _array(arrays, path, "genomes", (*pop, e.length), "u")
    if genomes.size and genomes.max() > 1:
        _fail(path, "genomes", f"holds the value {int(genomes.max())}; chromosomes are 0/1")
    genes = _array(arrays, path, "genes", (*pop, e.n_genes), "iu")
    if genes.size and (genes.min() < 0 or genes.max() > e.max_gene):
        _fail(
            path,
            "genes",
            f"values in [{int(genes.min())}, {int(genes.max())}]; expected [0, {e.max_gene}]",
        )
    objectives = _array(arrays, path, "objectives", (*pop, e.n_objectives), "f")
    _objectives(objectives, path, "objectives")
    keys = arrays.get("cache_keys")
    k = keys.shape[0] if isinstance(keys, np.ndarray) and keys.ndim == 2 else -1
    _array(arrays, path, "cache_keys", (max(k, 0), (e.length + 7) // 8), "u")
    cache_obj = _array(arrays, path, "cache_objectives", (k, e.n_objectives), "f")
    _objectives(cache_obj, path, "cache_objectives")
    cache_genes = _array(arrays, path, "cache_genes", (k, e.n_genes), "iu")
    if cache_genes.size and (cache_genes.min() < 0 or cache_genes.max() > e.max_gene):
        _fail(path, "cache_genes", f"values outside [0, {e.max_gene}]")
    _array(arrays, path, "cache_has_genes", (k,), "b")
    # constraint violations: absent in checkpoints written before constraints existed
    for name, shape in (("violations", pop), ("cache_violations", (k,))):
        if name in arrays:
            v = _array(arrays, path, name, shape, "f")
            if (v < 0).any():
                _fail(path, name, f"holds {float(v[v < 0].min())}; violations are >= 0 or NaN")

    generation = meta.get("generation")
    if isinstance(generation, bool) or not isinstance(generation, int) or generation < 0:
        _fail(path, "generation", f"must be an integer >= 0; got {generation!r}")
    evaluations = _count(meta, path, "evaluations")
    _count(meta, path, "cache_hits")
    failed = _count(meta, path, "failed")
    if evaluations != k:
        _fail(path, "evaluations", f"{evaluations}, but the cache holds {k} evaluated genomes")
    if failed > evaluations:
        _fail(path, "failed", f"{failed} failed of {evaluations} evaluations")
    wall = meta.get("wall_seconds")
    if isinstance(wall, bool) or not isinstance(wall, int | float) or not 0 <= wall < np.inf:
        _fail(path, "wall_seconds", f"must be a finite number >= 0; got {wall!r}")
    for name in ("failure_examples", "history", "migrations"):
        if not isinstance(meta.get(name), list):
            _fail(path, name, f"must be a list; got {type(meta.get(name)).__name__}")
    _generators(meta, path, "island_states", e.islands)
    _generators(meta, path, "migration_state", None)
    _generators(meta, path, "init_state", None)

    if len({bytes(row) for row in keys}) != k:
        _fail(path, "cache_keys", "holds duplicate genomes")
