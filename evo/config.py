"""Frozen, validated configuration of a GA run.

Three dataclasses describe a run: :class:`MigrationConfig` (how islands exchange individuals),
:class:`GAConfig` (everything the generation loop needs) and :class:`Termination` (when to stop).
They are validated once, at construction, with messages that name the field, the value and what
is expected; the plug-in names (ranker, selection, crossover, mutation, reinsertion, topology,
emigrant and immigrant policies) are checked against their registries, listing the valid names.

A configuration is data: ``to_dict()`` / ``from_dict()`` round-trip, ``from_toml()`` reads a TOML
file (unknown keys are errors naming the key) and ``with_overrides({"migration.rate": 0.1})``
applies dotted overrides (for CLI flags and hyperparameter sweeps).

The paper's settings (Nemes 2016, section 6 of the method notes) are the preset ``"nemes2016"``:
5 islands of 25, migration 0.2 every 5 generations over a complete net, single-point crossover
with rate 0.8, generation gap 0.8, insertion rate 0.8 with fitness-based reinsertion, stochastic
universal sampling on linear-ranking fitness with selection pressure 1.5, mutation of 4 % of the
individuals with 1 % of their bits flipped, no elitism, quantity-dominance ranking.

Single-point crossover is the preset's choice because the paper follows the Sheffield GA toolbox,
whose default recombination for binary chromosomes (``xovsp``) is single-point.

``"nsga2"`` is NSGA-II (Deb, Pratap, Agarwal and Meyarivan 2002) on the Gray-coded genome: one
population of 100, non-dominated sorting (``"slice"``) with crowding distance as the secondary
key, binary tournament on that (rank, crowding) order (linear-ranking fitness with SP 2 is
strictly monotone in it, so the fitter of two is the crowded-comparison winner), SBX with rate
0.9 and eta 15 and polynomial mutation with eta 20 and rate 1/n_genes on the decoded genes
(:mod:`evo.real_coded`), and (mu + lambda) elitist survival with generation gap 1.

``"general"``, the recommended preset for 2 or 3 objectives without constraints (it runs on
any problem), is ``"nsga2"`` with crossover rate 1 and the diversity ``"auto"``, which chooses
by the number of objectives M: the exclusive hypervolume contribution (SMS-EMOA's criterion,
Beume et al. 2007) up to M = 3, the reference-direction niching of NSGA-III (Deb and Jain
2014; Das-Dennis directions, at most 130) above, where exact contributions get expensive
(``benchmarks/bench_engine.py`` compares it with pymoo's algorithms on the standard suite).
Its SBX eta is 30 and its polynomial mutation eta 10 (NSGA-II's 15 and 20): chosen on that
suite (seeds 1-3), where they raised the multimodal ZDT4 (median HV ratio 0.36 over seeds 1-3
before; 0.733 over seeds 1-5 after), OSY and C1-DTLZ1 without lowering the others
(docs/engine.md).

``"general-many"``, the preset for 5 or more objectives, is ``general`` with 330 individuals
and up to 330 reference directions, PBI theta 0.75, SBX eta 50 and mutation eta 20. The size
is NSGA-III's (Deb and Jain 2014): one individual per Das-Dennis direction (7 divisions at 5
objectives, 4 at 8 give 330 each). At 5 and 8 objectives the final front's size, and then its
convergence, limit the hypervolume: at 10,000 evaluations over seeds 6-25 the median HV ratio
on DTLZ2 with 5 objectives is 0.892 (0.883 with 330 individuals and ``general``'s operators
and theta, 0.872 with the former 150 individuals; uncapped SMS-EMOA, at about 3000 times the
wall time, 0.887 on seeds 1-5 and 6-15; docs/engine.md). On two objectives the large
population costs generations, so its population is not ``general``'s.

``"general-constrained"``, the preset for problems with constraints, is ``general`` with
crossover rate 0.9 (NSGA-II's): on OSY the runs that reach the x5 = 5 branch of the front got
more frequent (median HV ratio over seeds 6-25 at 10,000 evaluations 0.978 against ``general``'s
0.957 and pymoo NSGA-II's 0.968), and on C3-DTLZ4 fewer runs collapse; and with boundary
mutation (Michalewicz 1992): a mutating gene goes to one of its bounds with probability 0.05
(``boundary_rate``, :func:`evo.real_coded.polynomial_mutation`), because constrained optima
often lie on bounds (OSY 0.982 on seeds 6-25, and at 50,000 evaluations every run of seeds
6-13 reaches the x5 = 5 branch, against half without it); and one pair in n (n variables)
recombined along the line through the parents (``line_rate="1/n"``,
:func:`evo.real_coded.sbx_crossover`), which follows fronts that lie on constraint surfaces
across the axes (at 10,000 evaluations over seeds 6-105: TNK 0.991 against 0.983 without
it and pymoo NSGA-II's 0.988; OSY 0.981 against 0.979; docs/engine.md).

``"general-v1"`` is ``general`` as it was before (``nsga2`` with one-shot hypervolume
contributions and crossover rate 1): results made with it (``docs/excitation.md``) are
reproduced with ``--preset general-v1``.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from evo.messages import shown
from evo.registry import Registry

__all__ = [
    "ConfigError",
    "MigrationConfig",
    "GAConfig",
    "Termination",
    "PRESETS",
    "preset",
    "load_toml",
    "load_toml_tables",
    "WRITE_BACKS",
    "MAX_POPULATION_SIZE",
]

#: What the engine does with refined genes returned by a problem.
WRITE_BACKS = ("lamarckian", "baldwinian", "none")


class ConfigError(ValueError):
    """An invalid configuration value (a ValueError naming the field and the value)."""


# --------------------------------------------------------------------------- validators


def _is_real(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _check_unit(owner: str, name: str, value: Any) -> float:
    if not _is_real(value) or not 0.0 <= value <= 1.0:
        raise ConfigError(f"{owner}.{name} must be a float in [0, 1]; got {shown(value)}")
    return float(value)


def _check_int(owner: str, name: str, value: Any, low: int, high: int | None = None) -> int:
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
    if ok and high is not None:
        ok = value <= high
    if not ok:
        rng = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ConfigError(f"{owner}.{name} must be an integer {rng}; got {shown(value)}")
    return int(value)


def _check_name(owner: str, name: str, value: Any, valid: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in valid:
        raise ConfigError(f"{owner}.{name} must be one of {sorted(valid)}; got {shown(value)}")
    return value


def _check_params(
    owner: str, name: str, value: Any, func: Callable | None, skip: int, plugin: str
) -> MappingProxyType:
    """Check that ``value`` is a mapping of keyword arguments accepted by ``func``.

    ``skip`` leading positional parameters of ``func`` are the data it works on (not settable).
    Any parameter whose name ends in ``rate`` must be None, a float in [0, 1] or ``"1/n"``
    (one over the number of genes, for the operators that accept it: the probe in
    :func:`_probe_operators` rejects it for the others).
    """
    if value is None:
        value = {}
    if not isinstance(value, Mapping):
        raise ConfigError(
            f"{owner}.{name} must be a mapping of parameter names to values; got {shown(value)}"
        )
    params = dict(value)
    for key in params:
        if not isinstance(key, str):
            raise ConfigError(f"{owner}.{name} keys must be strings; got {key!r}")
    if func is not None and params:
        try:
            sig = inspect.signature(func)
        except (TypeError, ValueError):  # builtins without a signature: accept
            sig = None
        if sig is not None:
            plist = list(sig.parameters.values())
            if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in plist):
                accepted = [
                    p.name
                    for p in plist[skip:]
                    if p.kind
                    in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
                ]
                for key in params:
                    if key not in accepted:
                        raise ConfigError(
                            f"{owner}.{name} has an unknown parameter {key!r} for {plugin}; "
                            f"accepted: {accepted}"
                        )
    for key, v in params.items():
        if key.endswith("rate") and v is not None and v != "1/n":
            if not _is_real(v) or not 0.0 <= v <= 1.0:
                raise ConfigError(
                    f'{owner}.{name}[{key!r}] must be a float in [0, 1] (or "1/n" where the '
                    f"operator accepts it); got {shown(v)}"
                )
    return MappingProxyType(params)


def _check_keys(owner: str, d: Mapping, cls: type) -> None:
    valid = [f.name for f in dataclasses.fields(cls)]
    for key in d:
        if key not in valid:
            raise ConfigError(f"unknown key {key!r} for {owner}; valid keys: {valid}")


def _plain(value: Any) -> Any:
    """Convert read-only containers back to plain dicts / lists (for to_dict and TOML/JSON)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def _probe_operators(
    owner: str, crossover: Callable, crossover_params: Mapping, mutation: Callable, params: Mapping
) -> None:
    """Run both operators once on two one-gene individuals, so a bad parameter value (e.g. a
    negative ``eta``) fails here, naming the field, rather than in the middle of a run."""
    import numpy as np

    from evo.operators import acts_on

    rng = np.random.default_rng(0)
    for key, op, values in (
        ("crossover_params", crossover, crossover_params),
        ("mutation_params", mutation, params),
    ):
        on_genes = acts_on(op) == "genes"
        data = np.zeros((2, 1), dtype=np.int64 if on_genes else np.uint8)
        extra = (1,) if on_genes else ()
        try:
            if key == "crossover_params":
                op(data, 0.5, rng, *extra, **values)
            else:
                op(data, rng, *extra, **values)
        except ValueError as exc:
            raise ConfigError(f"{owner}.{key}={dict(values)!r} rejected: {exc}") from None


# --------------------------------------------------------------------------- migration


@dataclass(frozen=True)
class MigrationConfig:
    """How islands exchange individuals (see :mod:`evo.migration`).

    Attributes:
        rate: immigrants per island at each migration: a float in [0, 1] is a fraction of the
            island size (rounded, the Sheffield ``migrate`` convention), an int >= 0 a count.
        interval: migrate every ``interval`` generations (0 disables migration).
        topology: ``"complete"``, ``"ring"``, ``"neighbourhood"`` or an explicit adjacency list:
            ``topology[i]`` lists the islands that island ``i`` sends emigrants to.
        neighbours: for ``"neighbourhood"``, islands within this ring distance (both sides) are
            connected.
        emigrants: ``"best"`` (best-ranked of each source island) or ``"uniform"``.
        immigrants: which residents the immigrants replace: ``"worst"`` or ``"uniform"``.
    """

    rate: float | int = 0.2
    interval: int = 5
    topology: str | tuple[tuple[int, ...], ...] = "complete"
    neighbours: int = 1
    emigrants: str = "best"
    immigrants: str = "worst"

    def __post_init__(self) -> None:
        from evo import migration

        owner = "MigrationConfig"
        rate = self.rate
        if isinstance(rate, bool) or not _is_real(rate):
            raise ConfigError(
                f"{owner}.rate must be a float in [0, 1] (fraction of the island size) or an "
                f"integer >= 0 (count); got {shown(rate)}"
            )
        if isinstance(rate, float):
            _check_unit(owner, "rate", rate)
        else:
            _check_int(owner, "rate", rate, 0)
        _check_int(owner, "interval", self.interval, 0)
        _check_int(owner, "neighbours", self.neighbours, 1)
        topo = self.topology
        if isinstance(topo, str):
            _check_name(owner, "topology", topo, list(migration.TOPOLOGIES))
        else:
            if not isinstance(topo, Sequence) or not all(isinstance(t, Sequence) for t in topo):
                raise ConfigError(
                    f"{owner}.topology must be a topology name {sorted(migration.TOPOLOGIES)} or an "
                    f"adjacency list (a list of lists of island indices); got {topo!r}"
                )
            adj = tuple(tuple(t) for t in topo)
            n = len(adj)
            for i, targets in enumerate(adj):
                for j in targets:
                    if not isinstance(j, int) or isinstance(j, bool) or not 0 <= j < n or j == i:
                        raise ConfigError(
                            f"{owner}.topology[{i}] must list other island indices in [0, {n}); "
                            f"got {list(targets)!r}"
                        )
                if len(set(targets)) != len(targets):
                    raise ConfigError(
                        f"{owner}.topology[{i}] lists an island twice; got {list(targets)!r}"
                    )
            object.__setattr__(self, "topology", adj)
        _check_name(owner, "emigrants", self.emigrants, list(migration.EMIGRANT_SELECTIONS))
        _check_name(owner, "immigrants", self.immigrants, list(migration.IMMIGRANT_REPLACEMENTS))

    def n_migrants(self, island_size: int) -> int:
        """Immigrants each island receives per migration, for islands of ``island_size``."""
        if isinstance(self.rate, float):
            return int(round(self.rate * island_size))
        return int(self.rate)

    def to_dict(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: Mapping) -> MigrationConfig:
        if not isinstance(d, Mapping):
            raise ConfigError(f"GAConfig.migration must be a mapping; got {d!r}")
        _check_keys("MigrationConfig", d, cls)
        return cls(**dict(d))


# --------------------------------------------------------------------------- GA


#: The largest population (islands * island_size) a configuration may ask for. A population
#: of chromosomes of L bits needs about ``population * (L + 8 * n_genes + 8 * M)`` bytes, twice
#: over for the offspring, plus the evaluation cache: a million individuals of the quadrotor
#: problem (L = 384) take about 1.2 GB before the cache.
MAX_POPULATION_SIZE = 1_000_000


@dataclass(frozen=True)
class GAConfig:
    """Settings of the island-model GA (defaults are the paper's, ``preset("nemes2016")``).

    Attributes:
        islands: number of islands (subpopulations).
        island_size: individuals per island.
        ranker: name in :data:`evo.ranking.RANKERS` (``"quantity"``, ``"block"``, ``"slice"``,
            ``"weighted-sum"``, ...); ``ranker_params`` are passed to it (e.g. ``weights``).
        selection: name in :data:`evo.selection.SELECTIONS`.
        selection_pressure: linear-ranking SP in [1, 2] (best gets SP, worst 2 - SP).
        crossover: name in :data:`evo.operators.CROSSOVERS`; ``crossover_rate`` in [0, 1];
            ``crossover_params`` its keyword arguments (``"sbx"``: ``eta``, ``variable_rate``).
        mutation: name in :data:`evo.operators.MUTATIONS`; ``mutation_params`` its keyword
            arguments (``"paper"``: ``individual_rate``, ``bit_rate``; ``"per-bit"``: ``rate``;
            ``"polynomial"``: ``eta``, ``rate``).
        generation_gap: offspring per island = round(generation_gap * island_size) (>= 2).
        insertion_rate: offspring inserted = round(insertion_rate * n_offspring).
        reinsertion: ``"fitness"`` (best offspring replace worst parents), ``"uniform"`` or
            ``"elitist"`` ((mu + lambda) truncation over parents and offspring ranked together).
        diversity: None, or a name in :data:`evo.diversity.DIVERSITIES` (``"crowding"``,
            ``"reference-directions"``, ``"hv-contribution"``): the secondary key within a rank
            wherever ranks are used (selection, reinsertion, migration); ``diversity_params``
            its keyword arguments.
        elitism: number of best parents per island that can never be replaced (0 = off).
        write_back: ``"lamarckian"`` (refined genes written into the chromosome),
            ``"baldwinian"`` (fitness from the refined genes, chromosome unchanged, refined genes
            kept as the phenotype) or ``"none"`` (refined genes ignored).
        migration: a :class:`MigrationConfig`.
    """

    islands: int = 5
    island_size: int = 25
    ranker: str = "quantity"
    ranker_params: Mapping[str, Any] = field(default_factory=dict)
    selection: str = "sus"
    selection_pressure: float = 1.5
    crossover: str = "single-point"
    crossover_rate: float = 0.8
    crossover_params: Mapping[str, Any] = field(default_factory=dict)
    mutation: str = "paper"
    mutation_params: Mapping[str, Any] = field(
        default_factory=lambda: {"individual_rate": 0.04, "bit_rate": 0.01}
    )
    generation_gap: float = 0.8
    insertion_rate: float = 0.8
    reinsertion: str = "fitness"
    diversity: str | None = None
    diversity_params: Mapping[str, Any] = field(default_factory=dict)
    elitism: int = 0
    write_back: str = "lamarckian"
    migration: MigrationConfig = field(default_factory=MigrationConfig)

    def __post_init__(self) -> None:
        from evo import diversity, operators, ranking, reinsertion, selection

        owner = "GAConfig"
        _check_int(owner, "islands", self.islands, 1)
        _check_int(owner, "island_size", self.island_size, 2)
        if self.islands * self.island_size > MAX_POPULATION_SIZE:
            raise ConfigError(
                f"{owner}.islands * island_size = {self.islands} * {self.island_size} = "
                f"{self.islands * self.island_size:,} individuals; at most "
                f"{MAX_POPULATION_SIZE:,} are supported (evo.config.MAX_POPULATION_SIZE: the "
                "population, its offspring and the evaluation cache must fit in memory)"
            )
        _check_name(owner, "ranker", self.ranker, list(ranking.RANKERS))
        params = _check_params(
            owner, "ranker_params", self.ranker_params, None, 0, f"ranker {self.ranker!r}"
        )
        try:
            ranking.get_ranker(self.ranker, **params)
        except ValueError as exc:
            raise ConfigError(f"{owner}.ranker_params={dict(params)!r} rejected: {exc}") from None
        object.__setattr__(self, "ranker_params", params)
        _check_name(owner, "selection", self.selection, list(selection.SELECTIONS))
        sp = self.selection_pressure
        if not _is_real(sp) or not 1.0 <= sp <= 2.0:
            raise ConfigError(
                f"{owner}.selection_pressure must be a float in [1, 2]; got {shown(sp)}"
            )
        _check_name(owner, "crossover", self.crossover, list(operators.CROSSOVERS))
        _check_unit(owner, "crossover_rate", self.crossover_rate)
        crossover = operators.CROSSOVERS[self.crossover]
        # data arguments first: (parents, rate, rng) and, on genes, max_value
        skip = 4 if operators.acts_on(crossover) == "genes" else 3
        object.__setattr__(
            self,
            "crossover_params",
            _check_params(
                owner,
                "crossover_params",
                self.crossover_params,
                crossover,
                skip,
                f"crossover {self.crossover!r}",
            ),
        )
        _check_name(owner, "mutation", self.mutation, list(operators.MUTATIONS))
        mutation = operators.MUTATIONS[self.mutation]
        skip = 3 if operators.acts_on(mutation) == "genes" else 2  # (genomes, rng[, max_value])
        object.__setattr__(
            self,
            "mutation_params",
            _check_params(
                owner,
                "mutation_params",
                self.mutation_params,
                mutation,
                skip,
                f"mutation {self.mutation!r}",
            ),
        )
        _probe_operators(owner, crossover, self.crossover_params, mutation, self.mutation_params)
        gap = self.generation_gap
        if not _is_real(gap) or gap <= 0:
            raise ConfigError(f"{owner}.generation_gap must be a float > 0; got {shown(gap)}")
        n_off = self.n_offspring
        if n_off < 2:
            raise ConfigError(
                f"{owner}.island_size={self.island_size} is too small for "
                f"generation_gap={shown(gap)}: round(generation_gap * island_size) = {n_off} offspring; "
                "at least 2 are needed"
            )
        _check_unit(owner, "insertion_rate", self.insertion_rate)
        _check_name(owner, "reinsertion", self.reinsertion, list(reinsertion.REINSERTIONS))
        if self.diversity is not None:
            _check_name(owner, "diversity", self.diversity, list(diversity.DIVERSITIES))
        params = _check_params(
            owner, "diversity_params", self.diversity_params, None, 0, "diversity"
        )
        if params and self.diversity is None:
            raise ConfigError(
                f"{owner}.diversity_params={dict(params)!r} given without a diversity; set "
                f"{owner}.diversity to one of {sorted(diversity.DIVERSITIES)}"
            )
        if self.diversity is not None:
            try:
                diversity.get_diversity(self.diversity, **params)
            except ValueError as exc:
                raise ConfigError(
                    f"{owner}.diversity_params={dict(params)!r} rejected: {exc}"
                ) from None
        object.__setattr__(self, "diversity_params", params)
        _check_int(owner, "elitism", self.elitism, 0, self.island_size - 1)
        n_ins = self.n_inserted
        if n_ins > self.island_size - self.elitism:
            raise ConfigError(
                f"{owner}.elitism={self.elitism} leaves {self.island_size - self.elitism} replaceable "
                f"parents per island but {n_ins} offspring are to be inserted "
                "(round(insertion_rate * round(generation_gap * island_size)))"
            )
        _check_name(owner, "write_back", self.write_back, WRITE_BACKS)
        mig = self.migration
        if isinstance(mig, Mapping):
            mig = MigrationConfig.from_dict(mig)
            object.__setattr__(self, "migration", mig)
        if not isinstance(mig, MigrationConfig):
            raise ConfigError(f"{owner}.migration must be a MigrationConfig; got {mig!r}")
        n_mig = mig.n_migrants(self.island_size)
        if n_mig >= self.island_size:
            raise ConfigError(
                f"MigrationConfig.rate={mig.rate!r} gives {n_mig} immigrants per island, which must be "
                f"fewer than GAConfig.island_size={self.island_size}"
            )
        if not isinstance(mig.topology, str):
            if len(mig.topology) != self.islands:
                raise ConfigError(
                    f"MigrationConfig.topology is an adjacency list of {len(mig.topology)} islands; "
                    f"GAConfig.islands is {self.islands}"
                )

    # ------------------------------------------------------------------ derived sizes

    @property
    def n_offspring(self) -> int:
        """Offspring per island and generation: round(generation_gap * island_size)."""
        return int(round(self.generation_gap * self.island_size))

    @property
    def n_inserted(self) -> int:
        """Offspring inserted per island: round(insertion_rate * n_offspring) (<= n_offspring)."""
        return min(int(round(self.insertion_rate * self.n_offspring)), self.n_offspring)

    @property
    def population_size(self) -> int:
        return self.islands * self.island_size

    # ------------------------------------------------------------------ (de)serialisation

    def __hash__(self) -> int:
        # the generated hash would fail on the read-only mappings; hash the canonical dict instead
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    def to_dict(self) -> dict:
        """A plain, JSON- and TOML-able dict; ``GAConfig.from_dict(c.to_dict()) == c``."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.to_dict() if isinstance(v, MigrationConfig) else _plain(v)
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> GAConfig:
        """Build from a mapping; an optional ``"preset"`` key names a base preset to override.

        Unknown keys raise a :class:`ConfigError` naming the key.
        """
        if not isinstance(d, Mapping):
            raise ConfigError(f"GAConfig.from_dict expects a mapping; got {d!r}")
        d = dict(d)
        base: dict = {}
        if "preset" in d:
            base = preset(d.pop("preset")).to_dict()
        _check_keys("GAConfig", d, cls)
        merged = {**base, **d}
        mig = dict(base.get("migration", {}))
        if "migration" in d:
            if not isinstance(d["migration"], Mapping):
                raise ConfigError(f"GAConfig.migration must be a mapping; got {d['migration']!r}")
            _check_keys("MigrationConfig", d["migration"], MigrationConfig)
            mig.update(d["migration"])
        if mig or "migration" in merged:
            merged["migration"] = MigrationConfig.from_dict(mig)
        return cls(**merged)

    @classmethod
    def from_toml(cls, path: str | Path) -> GAConfig:
        """Read the ``[ga]`` table of a TOML file (see :func:`load_toml`)."""
        return load_toml(path)[0]

    def replace(self, **changes: Any) -> GAConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_overrides(self, overrides: Mapping[str, Any]) -> GAConfig:
        """A copy with dotted overrides applied, e.g. ``{"ranker": "block", "migration.rate": 0.1}``."""
        d = self.to_dict()
        for key, value in overrides.items():
            parts = key.split(".")
            if len(parts) == 1:
                _check_keys("GAConfig", {key: None}, GAConfig)
                d[key] = value
            elif len(parts) == 2 and parts[0] == "migration":
                _check_keys("MigrationConfig", {parts[1]: None}, MigrationConfig)
                d["migration"][parts[1]] = value
            else:
                raise ConfigError(
                    f"unknown override key {key!r}; use a GAConfig field or 'migration.<field>'"
                )
        return GAConfig.from_dict(d)


# --------------------------------------------------------------------------- termination


@dataclass(frozen=True)
class Termination:
    """When a run stops (the first criterion met wins; at least one must be set).

    Criteria are checked after each generation, so a run may exceed ``max_evaluations`` or
    ``wall_time`` by at most one generation.

    Attributes:
        generations: stop once this many generations have been run (counted from the start of
            the run, including generations run before a resume).
        max_evaluations: stop once this many genomes have been evaluated (cache hits excluded).
        wall_time: stop after this many seconds of wall time (accumulated over resumes).
        target: ``{objective index: value}``; stop once one individual has, for every listed
            objective, a value <= the target.
    """

    generations: int | None = None
    max_evaluations: int | None = None
    wall_time: float | None = None
    target: Mapping[int, float] | None = None

    def __post_init__(self) -> None:
        owner = "Termination"
        if self.generations is not None:
            _check_int(owner, "generations", self.generations, 0)
        if self.max_evaluations is not None:
            _check_int(owner, "max_evaluations", self.max_evaluations, 1)
        if self.wall_time is not None and (not _is_real(self.wall_time) or self.wall_time <= 0):
            raise ConfigError(
                f"{owner}.wall_time must be a number of seconds > 0; got {shown(self.wall_time)}"
            )
        if self.target is not None:
            if not isinstance(self.target, Mapping) or not self.target:
                raise ConfigError(
                    f"{owner}.target must be a non-empty mapping of objective index to value; "
                    f"got {self.target!r}"
                )
            target = {}
            for k, v in self.target.items():
                try:
                    idx = int(k)
                except (TypeError, ValueError):
                    idx = None
                if idx is None or isinstance(k, bool) or idx < 0 or str(idx) != str(k).strip():
                    raise ConfigError(
                        f"{owner}.target keys must be objective indices >= 0; got {k!r}"
                    )
                if not _is_real(v):
                    raise ConfigError(
                        f"{owner}.target[{idx}] must be a finite number; got {shown(v)}"
                    )
                target[idx] = float(v)
            object.__setattr__(self, "target", MappingProxyType(target))
        if all(getattr(self, f.name) is None for f in dataclasses.fields(self)):
            raise ConfigError(
                "Termination needs at least one of generations, max_evaluations, wall_time or target"
            )

    def __hash__(self) -> int:
        # the generated hash would fail on the read-only mappings; hash the canonical dict instead
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if d["target"] is not None:
            d["target"] = {str(k): v for k, v in d["target"].items()}
        return {k: v for k, v in d.items() if v is not None}

    @classmethod
    def from_dict(cls, d: Mapping) -> Termination:
        if not isinstance(d, Mapping):
            raise ConfigError(f"Termination.from_dict expects a mapping; got {d!r}")
        _check_keys("Termination", d, cls)
        return cls(**dict(d))


# --------------------------------------------------------------------------- presets and TOML


def _nemes2016() -> GAConfig:
    return GAConfig(
        islands=5,
        island_size=25,
        ranker="quantity",
        selection="sus",
        selection_pressure=1.5,
        crossover="single-point",
        crossover_rate=0.8,
        mutation="paper",
        mutation_params={"individual_rate": 0.04, "bit_rate": 0.01},
        generation_gap=0.8,
        insertion_rate=0.8,
        reinsertion="fitness",
        elitism=0,
        write_back="lamarckian",
        migration=MigrationConfig(
            rate=0.2, interval=5, topology="complete", emigrants="best", immigrants="worst"
        ),
    )


def _nsga2() -> GAConfig:
    return GAConfig(
        islands=1,
        island_size=100,
        ranker="slice",
        diversity="crowding",
        selection="tournament",
        selection_pressure=2.0,
        crossover="sbx",
        crossover_rate=0.9,
        crossover_params={"eta": 15.0},
        mutation="polynomial",
        mutation_params={"eta": 20.0},
        generation_gap=1.0,
        insertion_rate=1.0,
        reinsertion="elitist",
        elitism=0,
        write_back="lamarckian",
        migration=MigrationConfig(rate=0, interval=0),
    )


def _general() -> GAConfig:
    return _nsga2().replace(
        diversity="auto",
        crossover_rate=1.0,
        crossover_params={"eta": 30.0},
        mutation_params={"eta": 10.0},
    )


def _general_many() -> GAConfig:
    # NSGA-III's sizing: one individual per reference direction (330 Das-Dennis directions at
    # both 5 and 8 objectives: 7 divisions at 5, 4 at 8); with their small gaps, narrower steps
    # (SBX eta 50, mutation eta 20) and a smaller PBI penalty (0.75) converge faster
    return _general().replace(
        island_size=330,
        diversity_params={"max_directions": 330, "theta": 0.75},
        crossover_params={"eta": 50.0},
        mutation_params={"eta": 20.0},
    )


def _general_constrained() -> GAConfig:
    return _general().replace(
        crossover_rate=0.9,
        crossover_params={"eta": 30.0, "line_rate": "1/n"},
        mutation_params={"eta": 10.0, "boundary_rate": 0.05},
    )


def _general_v1() -> GAConfig:
    # the general preset before issue 25, so that results made with it can be reproduced
    return _nsga2().replace(
        diversity="hv-contribution",
        diversity_params={"greedy_truncation": False},
        crossover_rate=1.0,
    )


#: Named configurations; values are zero-argument factories (configs are built on demand so that
#: importing this module does not import the plug-in registries).
PRESETS = Registry("preset")
PRESETS.register("nemes2016", _nemes2016)
PRESETS.register("nsga2", _nsga2)
PRESETS.register("general", _general)
PRESETS.register("general-many", _general_many)
PRESETS.register("general-constrained", _general_constrained)
PRESETS.register("general-v1", _general_v1)


def preset(name: str) -> GAConfig:
    """The named preset, e.g. ``preset("nemes2016")`` (see the module docstring)."""
    try:
        factory = PRESETS.get(name)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return factory()


def load_toml(path: str | Path) -> tuple[GAConfig, Termination | None]:
    """Read a run configuration from TOML.

    Layout (every table optional; ``preset`` names a base that the ``[ga]`` table overrides)::

        [ga]
        preset = "nemes2016"
        ranker = "block"
        [ga.migration]
        rate = 0.1            # float: fraction of the island size; integer: count
        [termination]
        generations = 100

    Returns:
        ``(GAConfig, Termination or None)``.
    """
    ga, term, _ = load_toml_tables(path)
    return ga, term


def load_toml_tables(
    path: str | Path, extra_tables: Sequence[str] = ()
) -> tuple[GAConfig, Termination | None, dict[str, Any]]:
    """:func:`load_toml`, plus a command's own tables (e.g. a problem's ``[method]``).

    Args:
        path: the TOML file.
        extra_tables: the names of the other tables the file may hold; they are returned as
            read, for their owner to validate.

    Returns:
        ``(GAConfig, Termination or None, {name: table})`` (only the extra tables present).

    Raises:
        ConfigError: a table that is neither ``ga``, ``termination`` nor in ``extra_tables``,
            or a bad ``[ga]`` / ``[termination]`` value.
    """
    path = Path(path)
    with path.open("rb") as fh:
        data = tomllib.load(fh)
    valid = ["ga", "termination", *extra_tables]
    for key in data:
        if key not in valid:
            raise ConfigError(f"unknown table {key!r} in {path}; valid tables: {valid}")
    ga = GAConfig.from_dict(data.get("ga", {}))
    term = Termination.from_dict(data["termination"]) if "termination" in data else None
    return ga, term, {k: data[k] for k in extra_tables if k in data}
