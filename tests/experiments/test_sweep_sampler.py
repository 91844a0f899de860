"""The per-trial seeded sampler reaches determinism through Optuna's public sampler API."""

from __future__ import annotations

import numpy as np
import optuna
from optuna.distributions import FloatDistribution

from experiments._sweep_sampler import TrialSeededSampler, sweep_sampler, trial_seed


def _draws(sampler, n: int, study=None) -> list[float]:
    study = study or optuna.create_study(sampler=sampler)
    values = []
    for _ in range(n):
        trial = study.ask()
        values.append(trial.suggest_float("x", 0.0, 1.0))
        study.tell(trial, values[-1])
    return values


def test_trial_k_draws_what_a_fresh_sampler_seeded_from_k_draws():
    wrapped = TrialSeededSampler(lambda s: optuna.samplers.RandomSampler(seed=s), seed=5)
    got = _draws(wrapped, 4)
    # independent computation: RandomSampler draws with numpy's RandomState(seed).uniform
    expected = [float(np.random.RandomState(trial_seed(5, k)).uniform(0.0, 1.0)) for k in range(4)]
    assert got == expected
    assert len(set(got)) == 4


def test_the_seed_of_a_trial_is_the_seed_sequence_of_base_and_number():
    assert trial_seed(0, 3) == int(np.random.SeedSequence([0, 3]).generate_state(1)[0])
    assert trial_seed(0, 3) != trial_seed(1, 3) != trial_seed(0, 4)


def test_a_re_run_trial_draws_the_same_values_again():
    sampler = sweep_sampler(seed=2, multi_objective=False)
    study = optuna.create_study(sampler=sampler)
    trial = study.ask()
    frozen = study.get_trials(deepcopy=False)[0]
    dist = FloatDistribution(0.0, 1.0)
    first = sampler.sample_independent(study, frozen, "y", dist)
    sampler.before_trial(study, frozen)  # a backend re-ran the task of this trial
    assert sampler.sample_independent(study, frozen, "y", dist) == first
    study.tell(trial, 1.0)


def test_tpe_and_nsga2_studies_repeat_with_the_same_seed():
    for multi in (False, True):
        runs = []
        for _ in range(2):
            directions = ["minimize", "minimize"] if multi else ["minimize"]
            study = optuna.create_study(
                sampler=sweep_sampler(seed=1, multi_objective=multi), directions=directions
            )
            for _ in range(9):  # past TPE's 6 startup trials, and NSGA-II's population of 8
                t = study.ask()
                x = t.suggest_float("x", 0.0, 1.0)
                study.tell(t, (x, 1 - x) if multi else (x - 0.3) ** 2)
            runs.append([t.params for t in study.trials])
        assert runs[0] == runs[1]
