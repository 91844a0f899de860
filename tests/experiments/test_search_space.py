"""The sweep's search space, and its first trial: the nemes2016 preset exactly."""

from __future__ import annotations

import optuna
import pytest

from evo.config import GAConfig, preset
from experiments._problems import problem_spec
from experiments._search_space import baseline_params, suggest


@pytest.mark.parametrize("name", ["quadrotor", "zdt1"])
def test_baseline_params_give_the_nemes2016_preset(name):
    spec = problem_spec(name)
    config, options = suggest(optuna.trial.FixedTrial(baseline_params(spec)), spec)
    assert config.to_dict() == preset("nemes2016").to_dict()
    assert options == ({"refine": True, "max_nfev": 4} if name == "quadrotor" else {})
    if name == "quadrotor":  # the problem's own defaults
        import inspect

        from problems.quadrotor.problem import QuadrotorProblem

        defaults = inspect.signature(QuadrotorProblem).parameters
        assert options == {k: defaults[k].default for k in ("refine", "max_nfev")}


def test_every_sampled_configuration_is_valid_and_one_island_has_no_migration():
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    spec = problem_spec("quadrotor")
    seen = set()
    for _ in range(40):
        trial = study.ask()
        config, options = suggest(trial, spec)
        assert isinstance(config, GAConfig)
        if config.islands == 1:
            assert config.migration.interval == 0 and "migration_rate" not in trial.params
        assert ("max_nfev" in options) == options["refine"]
        seen.add((config.diversity, config.crossover, config.reinsertion))
        study.tell(trial, 0.0)
    assert {d for d, _, _ in seen} == {None, "crowding"}
    assert "sbx" in {c for _, c, _ in seen}
