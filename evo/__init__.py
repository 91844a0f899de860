"""evo: a generic island-model multi-objective genetic algorithm.

The package knows nothing about quadrotors: a user brings a :class:`evo.problem.Problem`
(a genome layout plus a vectorised ``evaluate``) and a configuration, and the engine evolves
islands of Gray-coded binary genomes on a chosen evaluation backend::

    import evo
    result = evo.run(
        problem=problem,
        config=evo.preset("nsga2"),
        termination=evo.Termination(max_evaluations=10_000),
        seed=1,
    )

or, generation by generation, :class:`evo.Engine` (``step()``, or ``ask()`` / ``tell()``).

The engine (which imports pandas and moocore) is loaded on first use of ``run`` / ``RunResult``,
so ``import evo`` stays light.
"""

from evo.config import GAConfig, MigrationConfig, Termination, load_toml, preset

__version__ = "0.1.0"

__all__ = [
    "run",
    "Engine",
    "RunResult",
    "GenerationReport",
    "GAConfig",
    "MigrationConfig",
    "Termination",
    "preset",
    "load_toml",
]

_LAZY = {"run", "Engine", "RunResult", "GenerationReport"}


def __getattr__(name: str):
    if name in _LAZY:
        from evo import engine

        return getattr(engine, name)
    raise AttributeError(f"module 'evo' has no attribute {name!r}")
