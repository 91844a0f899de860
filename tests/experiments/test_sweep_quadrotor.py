"""The default sweep problem: a quadrotor case tuned on held-out error, judged on its test window.

Tiny budgets (one generation, 30 evaluations per GA run, one GA seed, two trials).
"""

from __future__ import annotations

import json
import uuid

import numpy as np
import pytest

from experiments import _problems, sweep
from experiments.model_assessment import identified_model
from problems.quadrotor.cases import get_case
from problems.quadrotor.physics import dataset_arrays

ARGS = ["--generations", "1", "--budget", "30", "--ga-seeds", "1", "--trials", "2"]


def _relative_rms(model, df) -> float:
    """||tau_model - tau||_F / ||tau||_F, written out with NumPy."""
    _, q, dq, ddq, tau = dataset_arrays(df)
    return float(np.sqrt(np.sum((model.torque(q, dq, ddq) - tau) ** 2) / np.sum(tau**2)))


@pytest.fixture(scope="module")
def default_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    assert sweep.main([*ARGS, "--task-backend", "serial", "--out", str(out)]) == 0
    return out / "ga-quadrotor"


def test_the_default_problem_is_the_case_scored_by_held_out_error(default_sweep):
    best = json.loads((default_sweep / "best.json").read_text())
    assert best["problem"] == "quadrotor"
    assert best["problem_options"] == {"case": _problems.DEFAULT_CASE}
    assert best["score"] == "log10 held-out MSE"
    spec = _problems.problem_spec("quadrotor", case=_problems.DEFAULT_CASE)
    problem = spec.build()
    assert problem.objective_names[0] == "holdout_mse"
    assert problem.holdout.kind == "blocks" and problem.holdout.fraction == 0.25
    case = get_case(_problems.DEFAULT_CASE)
    assert len({case.params.Ix, case.params.Iy, case.params.Iz}) == 3  # unequal inertias
    assert case.noise > 0


def test_best_json_reports_test_window_errors_of_best_and_default(default_sweep):
    best = json.loads((default_sweep / "best.json").read_text())
    report = best["test_window"]
    assert report["case"] == _problems.DEFAULT_CASE
    assert report["default"]["preset"] == "nemes2016" and report["default"]["trial"] == 0
    assert report["best"]["trial"] == best["best_trial"]
    assert report["ratio_best_to_default"] == pytest.approx(
        report["best"]["mean_test_relative_rms"] / report["default"]["mean_test_relative_rms"]
    )
    # the reported test error is the refitted model's, recomputed here from the stored genes
    import pandas as pd

    trials = pd.read_parquet(default_sweep / "trials.parquet").set_index("number")
    genes = json.loads(trials.loc[best["best_trial"], "user_attrs_model_genes"])[0]
    spec = _problems.problem_spec("quadrotor", case=_problems.DEFAULT_CASE)
    _, test = get_case(_problems.DEFAULT_CASE).datasets()
    model = identified_model(spec.build(), genes)
    assert report["best"]["test_relative_rms"][0] == pytest.approx(
        _relative_rms(model, test), rel=1e-9
    )
    assert 0 < report["best"]["mean_inertia_worst_scaled"] < 1


def test_the_test_window_is_never_used_for_tuning(tmp_path, monkeypatch):
    """Other test data give the same trials (values, parameters, genes), other test errors."""

    def run(test_scale: float) -> tuple[list, dict]:
        train, test = get_case(_problems.DEFAULT_CASE).datasets()
        test = test.copy()
        test[["tau_phi", "tau_theta", "tau_psi"]] *= test_scale
        monkeypatch.setattr(_problems, "_case_datasets", lambda name: (train, test))
        settings = sweep.SweepSettings(
            study_name=f"t-{uuid.uuid4().hex[:8]}",
            storage=str(tmp_path / f"j{test_scale}.log"),
            problem=_problems.problem_spec("quadrotor", case=_problems.DEFAULT_CASE),
            generations=1,
            budget=30,
            ga_seeds=(0,),
        )
        study = sweep.run_sweep(settings, trials=2, workers=1, backend="serial")
        best = sweep.write_outputs(study, tmp_path / f"o{test_scale}", settings)
        seen = [(t.value, t.params, t.user_attrs["model_genes"]) for t in study.trials]
        return seen, best["test_window"]

    a, report_a = run(1.0)
    b, report_b = run(1.5)
    assert a == b
    assert report_a["best"]["test_relative_rms"] != report_b["best"]["test_relative_rms"]


def test_the_paper_case_is_labelled_a_training_fit_benchmark(tmp_path, capsys):
    args = [*ARGS, "--problem", "quadrotor-paper", "--dt", "0.05", "--task-backend", "serial"]
    assert sweep.main([*args, "--out", str(tmp_path)]) == 0
    best = json.loads((tmp_path / "ga-quadrotor-paper" / "best.json").read_text())
    assert best["score"] == "log10 training MSE"
    assert "training-fit benchmark" in best["problem_label"]
    assert "test_window" not in best
    assert "training-fit benchmark" in capsys.readouterr().out
