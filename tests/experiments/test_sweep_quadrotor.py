"""The default sweep problem: identify's default on a case, tuned on the nested choice's outer
error, judged afterwards by a verdict on fresh seeds and the test window.

Small data (every third sample of the cases, so a class search takes seconds) and tiny budgets
(one generation, 20 evaluations per GA run, one GA seed, two or three trials).
"""

from __future__ import annotations

import json
import uuid

import numpy as np
import pytest

from experiments import _problems, _sweep_method, _sweep_verdict, sweep
from problems.quadrotor.cases import get_case
from problems.quadrotor.physics import dataset_arrays

ARGS = ["--generations", "1", "--budget", "20", "--ga-seeds", "1", "--task-backend", "serial"]


def _relative_rms(model, df) -> float:
    """||tau_model - tau||_F / ||tau||_F, written out with NumPy."""
    _, q, dq, ddq, tau = dataset_arrays(df)
    return float(np.sqrt(np.sum((model.torque(q, dq, ddq) - tau) ** 2) / np.sum(tau**2)))


def _thinned(name: str, test_scale: float = 1.0):
    train, test = get_case(name).datasets()
    train = train.iloc[::3].reset_index(drop=True)
    test = test.iloc[::3].reset_index(drop=True)
    test[["tau_phi", "tau_theta", "tau_psi"]] *= test_scale
    return train, test


@pytest.fixture
def small_cases(monkeypatch):
    """Every case with a third of its samples (the verdict and the trials read the same)."""
    monkeypatch.setattr(_problems, "_case_datasets", _thinned)


def test_the_default_trial_is_identifys_default_method(small_cases):
    from problems.quadrotor.method import IdentificationMethod
    from problems.quadrotor.smooth_ga import DEFAULT_KNOTS

    spec = _problems.problem_spec("quadrotor", case=_problems.DEFAULT_CASE, method="smooth-ga")
    params = sweep.baseline_params(spec)
    method = IdentificationMethod()
    assert params["holdout"] == method.holdout.spec()
    assert params["regularisation"] == method.regulariser.penalty
    assert params["evaluation_samples"] == method.evaluation_samples
    assert params["max_knots"] == DEFAULT_KNOTS.max_memberships
    options = _sweep_method.method_options(params)
    assert options["holdout"] == method.holdout and options["knots"] == DEFAULT_KNOTS
    # every choice of the method space contains the default
    for name, choices in _sweep_method.method_choices().items():
        assert params[name] in choices and len(choices) >= 2


def test_a_seed_value_is_the_nested_choice_outer_error(small_cases):
    """The value is log10 of the outer-part MSE of whichever candidate the nested choice keeps,
    recomputed here from the model of the stored chromosome."""
    from problems.quadrotor.assessment import torque_errors

    spec = _problems.problem_spec("quadrotor", case=_problems.DEFAULT_CASE)
    train, _ = spec.datasets()
    params = _sweep_method.default_method_params()
    sg = _sweep_method.smooth_ga_for(train, params, {"refine": False}, "test")
    ref = sg.outer_mse(sg.reference_genes)
    n = sg.problem.layout.n_genes
    # an empty front: the class search's point
    value, chosen, genes = _sweep_method.nested_value(
        sg, np.empty((0, n), dtype=np.int64), np.empty((0, 3)), ref
    )
    assert chosen == "class_search" and genes == [int(g) for g in sg.reference_genes]
    model, _ = sg.problem.model_of(np.asarray(genes))
    assert value == pytest.approx(np.log10(torque_errors(model, sg.outer).mse))
    # a front holding only the class search's point: not better, so not "ga"
    ref_genes = np.asarray(genes)[None, :]
    v2, c2, _ = _sweep_method.nested_value(sg, ref_genes, np.zeros((1, 3)), ref)
    assert c2 == "class_search" and v2 == pytest.approx(value)


def test_sweep_with_verdict_writes_paired_comparisons(small_cases, tmp_path, capsys):
    args = [*ARGS, "--trials", "3", "--verdict-seeds", "2", "--transfer-cases", "small-wide"]
    assert sweep.main([*args, "--out", str(tmp_path)]) == 0
    best = json.loads((tmp_path / "ga-quadrotor" / "best.json").read_text())
    assert best["score"] == "log10 nested-choice MSE"
    assert best["default_trial"] == 0 and best["n_trials"] == 3
    assert "importances_note" in best and best["importances"] == {}
    verdict = best["verdict"]
    out = capsys.readouterr().out
    assert verdict["summary"] in out and out.count("VERDICT") == 1
    if best["best_trial"] == 0:
        assert verdict["better"] is False and "no configuration better" in verdict["summary"]
        return
    assert verdict["seeds"] == [1000, 1001]  # fresh: never a tuning seed
    assert verdict["transfer_cases"] == ["small-wide"]
    assert set(verdict["cases"]) == {sweep.SWEEP_CASE, "small-wide"}
    for d in verdict["cases"].values():
        best_rows, default_rows = d["best"], d["default"]
        assert [r["seed"] for r in best_rows] == [r["seed"] for r in default_rows] == [1000, 1001]
        c = d["comparison"]
        assert c["n"] == 2 and c["p_value"] >= 0.5  # two pairs cannot be significant
        assert "fewer than 6 seeds" in verdict["summary"]
        assert np.all(np.isfinite([r["test"] for r in best_rows + default_rows]))


def test_the_verdict_judges_identifys_final_model(small_cases):
    """A verdict row's test error is the nested final choice's model, refitted on the whole
    training set: recomputed here by SmoothGA.final_model from the same GA run."""
    from evo.config import preset
    from experiments._budget import run_within_budget

    case = "small-wide"
    options = {"refine": False, **_sweep_method.default_method_params()}
    config = preset("nemes2016").to_dict()
    (row,) = _sweep_verdict.judge_configuration(case, "x", config, options, 1, 20, [1000])
    train, test = _problems.problem_spec("quadrotor", case=case).datasets()
    sg = _sweep_method.smooth_ga_for(train, options, {"refine": False}, case)
    result, _ = run_within_budget(
        sg.problem, preset("nemes2016"), 1, 20, 1000, initial_genes=sg.initial_genes
    )
    model = sg.final_model(result.front_genes, result.front_objectives).model
    assert row["test"] == pytest.approx(_relative_rms(model, test), rel=1e-9)
    assert 0 < row["inertia"] < 1


def test_the_test_window_is_never_used_for_tuning(tmp_path, monkeypatch):
    """Other test data give the same trials (values, parameters, genes), other verdicts."""

    def run(test_scale: float) -> tuple[list, list]:
        monkeypatch.setattr(_problems, "_case_datasets", lambda name: _thinned(name, test_scale))
        settings = sweep.SweepSettings(
            study_name=f"t-{uuid.uuid4().hex[:8]}",
            storage=str(tmp_path / f"j{test_scale}.log"),
            problem=_problems.problem_spec(
                "quadrotor", case=_problems.DEFAULT_CASE, method="smooth-ga"
            ),
            generations=1,
            budget=20,
            ga_seeds=(0,),
        )
        study = sweep.run_sweep(settings, trials=2, workers=1, backend="serial")
        seen = [(t.value, t.params, t.user_attrs["model_genes"]) for t in study.trials]
        t0, t1 = study.trials
        verdict = _sweep_verdict.run_verdict(t1, t0, _problems.DEFAULT_CASE, 1, 20, (1000,), ())
        return seen, [r["test"] for r in verdict["cases"][_problems.DEFAULT_CASE]["best"]]

    a, test_a = run(1.0)
    b, test_b = run(1.5)
    assert a == b
    assert test_a != test_b


def test_the_paper_case_is_labelled_a_training_fit_benchmark(tmp_path, capsys):
    args = [*ARGS, "--trials", "2", "--problem", "quadrotor-paper", "--dt", "0.05"]
    assert sweep.main([*args, "--out", str(tmp_path)]) == 0
    best = json.loads((tmp_path / "ga-quadrotor-paper" / "best.json").read_text())
    assert best["score"] == "log10 training MSE"
    assert "training-fit benchmark" in best["problem_label"]
    assert "verdict" not in best
    assert "training-fit benchmark" in capsys.readouterr().out


def _synthetic_verdict(best_tests, default_tests, other_best, other_default):
    from experiments._significance import paired_comparison

    def case(b, d):
        return {
            "best_median_test": float(np.median(b)),
            "default_median_test": float(np.median(d)),
            "comparison": paired_comparison(b, d).to_dict(),
        }

    v = {
        "best_trial": 3,
        "seeds": list(range(1000, 1000 + len(best_tests))),
        "tuning_case": "a",
        "transfer_cases": ["b"],
        "cases": {"a": case(best_tests, default_tests), "b": case(other_best, other_default)},
    }
    v["better"] = _sweep_verdict._better(v["cases"]["a"]["comparison"])
    return v


def test_verdict_lines_say_better_worse_or_none():
    lower = [0.001 * (1 + k / 10) for k in range(6)]
    higher = [2 * x for x in lower]
    better = _sweep_verdict.verdict_lines(_synthetic_verdict(lower, higher, lower, lower))
    assert better[0].startswith("VERDICT: the best configuration (trial 3) is better")
    assert "x0.5 " in better[0] and "lower in 6 of 6 seeds, p = 0.0312" in better[0]
    assert "on b (not tuned on): no worse" in better[0]
    worse_elsewhere = _sweep_verdict.verdict_lines(_synthetic_verdict(lower, higher, higher, lower))
    assert "worse on b" in worse_elsewhere[0]
    none = _sweep_verdict.verdict_lines(_synthetic_verdict(lower[:5], higher[:5], lower, lower))
    assert none[0].startswith("VERDICT: no configuration better than the default")
    assert "fewer than 6 seeds" in none[0]
    assert len(none) == 3  # the verdict, then one line per case


def test_fresh_seeds_and_transfer_cases():
    assert _sweep_verdict.fresh_seeds(3, (0, 1)) == (1000, 1001, 1002)
    with pytest.raises(ValueError, match="tuning seeds must be < 1000"):
        _sweep_verdict.fresh_seeds(3, (0, 1000))
    assert _sweep_verdict.transfer_cases("unequal-wide") == (
        "small-sines-noisy",
        "unequal-sines-noisy",
    )
    assert "unequal-sines-noisy" not in _sweep_verdict.transfer_cases("unequal-sines-noisy")
