"""The sweep's search space: GA hyperparameters (and a problem's refinement) sampled per trial.

:func:`suggest` samples a :class:`evo.config.GAConfig` (ranker, diversity, islands, migration,
selection, crossover, mutation, generation gap, insertion and reinsertion) and, for problems
with a local refinement, ``refine`` and ``max_nfev``; for the quadrotor identification, the
method's own fields too (:mod:`experiments._sweep_method`: membership family and order, knot
range, hold-out, regulariser, evaluation subset). :func:`baseline_params` gives the
parameters that reproduce ``identify``'s default: the ``nemes2016`` preset, the problem's
default refinement and the default method; the sweep enqueues them as its first trial, the
*default configuration* every result is compared with.
"""

from __future__ import annotations

from typing import Any

from experiments._problems import ProblemSpec

__all__ = ["BASELINE_PRESET", "baseline_params", "split_options", "suggest"]

#: The preset the sweep starts from (its first trial) and reports its best configuration against.
BASELINE_PRESET = "nemes2016"
#: The largest refinement budget sampled: an evaluation with 8 costs about 120 ms of CPU on the
#: default case (16: 200 ms; no refinement: 15 ms), which bounds the default sweep's wall time.
MAX_NFEV = 8


def suggest(trial: Any, spec: ProblemSpec) -> tuple[Any, dict]:
    """Sample a GA configuration and the problem's tunable options from ``trial``.

    Args:
        trial: an Optuna trial (or ``optuna.trial.FixedTrial``).
        spec: the problem; its ``tunes_refinement`` adds ``refine`` and ``max_nfev``, its
            ``tunes_method`` the parameters of :data:`experiments._sweep_method.METHOD_PARAMS`.

    Returns:
        ``(GAConfig, problem_options)``: the options hold ``refine``, ``max_nfev`` and the
        method parameters (:func:`split_options` separates them).
    """
    from evo.config import GAConfig, MigrationConfig

    islands = trial.suggest_int("islands", 1, 6)
    island_size = trial.suggest_int("island_size", 10, 40, step=5)
    ranker = trial.suggest_categorical("ranker", ["quantity", "block", "slice", "weighted-sum"])
    diversity = trial.suggest_categorical("diversity", ["none", "crowding"])
    selection = trial.suggest_categorical("selection", ["sus", "tournament"])
    crossover = trial.suggest_categorical(
        "crossover", ["single-point", "two-point", "uniform", "sbx"]
    )
    crossover_rate = trial.suggest_float("crossover_rate", 0.5, 1.0)
    individual_rate = trial.suggest_float("mutation_individual_rate", 0.01, 0.5, log=True)
    bit_rate = trial.suggest_float("mutation_bit_rate", 0.001, 0.1, log=True)
    pressure = trial.suggest_float("selection_pressure", 1.0, 2.0)
    gap = trial.suggest_float("generation_gap", 0.5, 1.0)
    insertion = trial.suggest_float("insertion_rate", 0.5, 1.0)
    reinsertion = trial.suggest_categorical("reinsertion", ["fitness", "elitist"])
    if islands > 1:
        migration = MigrationConfig(
            rate=trial.suggest_float("migration_rate", 0.0, 0.4),
            interval=trial.suggest_int("migration_interval", 1, 20),
            topology=trial.suggest_categorical(
                "migration_topology", ["complete", "ring", "neighbourhood"]
            ),
        )
    else:
        migration = MigrationConfig(rate=0, interval=0)
    config = GAConfig(
        islands=islands,
        island_size=island_size,
        ranker=ranker,
        diversity=None if diversity == "none" else diversity,
        selection=selection,
        selection_pressure=pressure,
        crossover=crossover,
        crossover_rate=crossover_rate,
        mutation="paper",
        mutation_params={"individual_rate": individual_rate, "bit_rate": bit_rate},
        generation_gap=gap,
        insertion_rate=insertion,
        reinsertion=reinsertion,
        migration=migration,
    )
    options: dict = {}
    if spec.tunes_refinement:
        refine = trial.suggest_categorical("refine", [True, False])
        options["refine"] = refine
        if refine:
            options["max_nfev"] = trial.suggest_int("max_nfev", 1, MAX_NFEV, log=True)
    if getattr(spec, "tunes_method", False):
        from experiments._sweep_method import suggest_method

        options.update(suggest_method(trial, spec.sweep_method))
    return config, options


def split_options(options: dict) -> tuple[dict, dict]:
    """``(refinement options, method parameters)`` of :func:`suggest`'s problem options."""
    from experiments._sweep_method import METHOD_PARAMS

    method = {k: v for k, v in options.items() if k in METHOD_PARAMS}
    return {k: v for k, v in options.items() if k not in METHOD_PARAMS}, method


def baseline_params(spec: ProblemSpec) -> dict[str, Any]:
    """The trial parameters for which :func:`suggest` returns the :data:`BASELINE_PRESET`
    configuration, the problem's default refinement (``max_nfev``
    :data:`problems.quadrotor.scoring.MAX_NFEV`) and, for the quadrotor, the default method."""
    from evo.config import preset

    config = preset(BASELINE_PRESET)
    params: dict[str, Any] = {
        "islands": config.islands,
        "island_size": config.island_size,
        "ranker": config.ranker,
        "diversity": config.diversity or "none",
        "selection": config.selection,
        "crossover": config.crossover,
        "crossover_rate": config.crossover_rate,
        "mutation_individual_rate": config.mutation_params["individual_rate"],
        "mutation_bit_rate": config.mutation_params["bit_rate"],
        "selection_pressure": config.selection_pressure,
        "generation_gap": config.generation_gap,
        "insertion_rate": config.insertion_rate,
        "reinsertion": config.reinsertion,
        "migration_rate": config.migration.rate,
        "migration_interval": config.migration.interval,
        "migration_topology": config.migration.topology,
    }
    if spec.tunes_refinement:
        from problems.quadrotor.scoring import MAX_NFEV as DEFAULT_MAX_NFEV

        params.update(refine=True, max_nfev=DEFAULT_MAX_NFEV)
    if getattr(spec, "tunes_method", False):
        from experiments._sweep_method import default_method_params

        params.update(default_method_params(spec.sweep_method))
    return params
