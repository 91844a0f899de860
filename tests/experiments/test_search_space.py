"""The sweep's search space, and its first trial: the nemes2016 preset exactly."""

from __future__ import annotations

import optuna
import pytest

from evo.config import GAConfig, preset
from experiments._problems import problem_spec
from experiments._search_space import baseline_params, suggest


@pytest.mark.parametrize("name", ["quadrotor", "zdt1"])
def test_baseline_params_give_the_nemes2016_preset(name):
    spec = problem_spec(name, method="smooth-ga") if name == "quadrotor" else problem_spec(name)
    config, options = suggest(optuna.trial.FixedTrial(baseline_params(spec)), spec)
    assert config.to_dict() == preset("nemes2016").to_dict()
    if name != "quadrotor":
        assert options == {}
        return
    import inspect

    from experiments._search_space import split_options
    from experiments._sweep_method import method_options
    from problems.quadrotor.method import IdentificationMethod
    from problems.quadrotor.problem import QuadrotorProblem
    from problems.quadrotor.smooth_ga import DEFAULT_KNOTS, SmoothGA

    tuned, method = split_options(options)
    # the problem's own refinement defaults, and identify's default method, field by field
    defaults = inspect.signature(QuadrotorProblem).parameters
    assert tuned == {k: defaults[k].default for k in ("refine", "max_nfev")}
    built = method_options(method, "smooth-ga")
    default = IdentificationMethod()
    assert built["holdout"] == default.holdout
    assert built["regulariser"] == default.regulariser
    assert built["evaluation_samples"] == default.evaluation_samples
    assert built["knots"] == DEFAULT_KNOTS
    assert built["family"] == inspect.signature(SmoothGA.build).parameters["family"].default


def test_the_greybox_ga_baseline_is_greybox_gas_own_defaults():
    """The default sweep method's first trial: the nemes2016 preset, no refinement option (the
    grey-box GA has none) and GreyBoxGA.build's defaults, field by field."""
    import inspect

    from experiments._search_space import split_options
    from experiments._sweep_method import method_choices, method_options
    from problems.quadrotor.greybox import GREYBOX_LAMBDAS
    from problems.quadrotor.greybox_ga import DEFAULT_KNOTS, GreyBoxGA
    from problems.quadrotor.scoring import HoldoutSplit

    spec = problem_spec("quadrotor")
    assert spec.sweep_method == "greybox-ga" and not spec.tunes_refinement
    config, options = suggest(optuna.trial.FixedTrial(baseline_params(spec)), spec)
    assert config.to_dict() == preset("nemes2016").to_dict()
    tuned, method = split_options(options)
    assert tuned == {}
    built = method_options(method, "greybox-ga")
    build = inspect.signature(GreyBoxGA.build).parameters
    assert built["knots"] == DEFAULT_KNOTS == build["knots"].default
    assert built["lambdas"] == pytest.approx(GREYBOX_LAMBDAS, rel=1e-12)
    assert built["holdout"] == HoldoutSplit()
    assert built["evaluation_samples"] == build["evaluation_samples"].default
    for name, choices in method_choices("greybox-ga").items():
        assert method[name] == choices[0] and len(set(choices)) == len(choices) > 1
    with pytest.raises(ValueError, match="method must be one of"):
        _ = problem_spec("quadrotor", method="nope").sweep_method


def test_every_sampled_configuration_is_valid_and_one_island_has_no_migration():
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    spec = problem_spec("quadrotor", method="smooth-ga")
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
