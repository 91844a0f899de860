"""The sweep's sampler: Optuna's TPE (or NSGA-II) seeded from (seed, trial number), per trial.

Trial numbers are unique across all workers of a study (the storage assigns them), so a
sampler seeded from them makes workers on any number of processes or machines propose
different parameters, and what a trial draws does not depend on which worker runs it (TPE's
model still depends on which trials had finished when the trial started, as in any
asynchronous parallel study).

:class:`TrialSeededSampler` does this through Optuna's public sampler interface only: it is a
:class:`optuna.samplers.BaseSampler` that delegates every call about a trial to a sampler of its
own, built fresh for that trial number by a factory ``seed -> sampler``. Samplers keep their
model of the study in the storage, not in the object, so a fresh sampler per trial samples
what a long-lived one would, with its random stream fixed by the trial number.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import optuna
from optuna.distributions import BaseDistribution
from optuna.samplers import BaseSampler
from optuna.trial import FrozenTrial, TrialState

__all__ = ["RANDOM_STARTUP", "TrialSeededSampler", "sweep_sampler", "trial_seed"]

#: Trials sampled at random (TPE's startup; NSGA-II's first generation) before the sampler
#: models the study; the pruner waits for as many complete trials. Up to this many trials a
#: study's trials do not depend on each other (each draws from its own seeded stream), so a
#: study of at most ``RANDOM_STARTUP`` trials gives the same trials and values whatever the
#: number of workers and their timing.
RANDOM_STARTUP = 8


def trial_seed(base: int, number: int) -> int:
    """The seed of trial ``number``'s sampler in a study of base seed ``base``."""
    return int(np.random.SeedSequence([base, number]).generate_state(1)[0])


class TrialSeededSampler(BaseSampler):
    """Delegates each trial to ``factory(trial_seed(seed, trial.number))`` (module docstring).

    Args:
        factory: builds a sampler from a seed, e.g. ``lambda s: TPESampler(seed=s)``.
        seed: the study's base seed.
    """

    def __init__(self, factory: Callable[[int], BaseSampler], seed: int = 0) -> None:
        self._factory = factory
        self._seed = int(seed)
        self._by_trial: dict[int, BaseSampler] = {}

    def for_trial(self, number: int) -> BaseSampler:
        """The sampler of trial ``number`` (built on first use)."""
        if number not in self._by_trial:
            self._by_trial[number] = self._factory(trial_seed(self._seed, number))
        return self._by_trial[number]

    def infer_relative_search_space(
        self, study: optuna.Study, trial: FrozenTrial
    ) -> dict[str, BaseDistribution]:
        return self.for_trial(trial.number).infer_relative_search_space(study, trial)

    def sample_relative(
        self,
        study: optuna.Study,
        trial: FrozenTrial,
        search_space: dict[str, BaseDistribution],
    ) -> dict[str, Any]:
        return self.for_trial(trial.number).sample_relative(study, trial, search_space)

    def sample_independent(
        self,
        study: optuna.Study,
        trial: FrozenTrial,
        param_name: str,
        param_distribution: BaseDistribution,
    ) -> Any:
        return self.for_trial(trial.number).sample_independent(
            study, trial, param_name, param_distribution
        )

    def before_trial(self, study: optuna.Study, trial: FrozenTrial) -> None:
        self._by_trial.pop(trial.number, None)  # a re-run trial draws its stream from the start
        self.for_trial(trial.number).before_trial(study, trial)

    def after_trial(
        self,
        study: optuna.Study,
        trial: FrozenTrial,
        state: TrialState,
        values: Sequence[float] | None,
    ) -> None:
        self.for_trial(trial.number).after_trial(study, trial, state, values)
        self._by_trial.pop(trial.number, None)

    def reseed_rng(self) -> None:
        """Nothing to do: every trial's stream is fixed by its number."""


def sweep_sampler(seed: int, multi_objective: bool) -> TrialSeededSampler:
    """TPE (multivariate, constant liar, :data:`RANDOM_STARTUP` random startup trials) for one
    objective; NSGA-II (population :data:`RANDOM_STARTUP`) for (score, wall time); each seeded
    per trial."""
    if multi_objective:
        return TrialSeededSampler(
            lambda s: optuna.samplers.NSGAIISampler(population_size=RANDOM_STARTUP, seed=s), seed
        )
    return TrialSeededSampler(
        lambda s: optuna.samplers.TPESampler(
            n_startup_trials=RANDOM_STARTUP, multivariate=True, constant_liar=True, seed=s
        ),
        seed,
    )
