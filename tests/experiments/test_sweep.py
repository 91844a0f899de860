"""End-to-end tests of ``python -m experiments.sweep`` on tiny budgets (ZDT1: evaluations are cheap)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import uuid
from pathlib import Path

import numpy as np
import optuna
import pandas as pd
import pytest

from experiments import sweep
from experiments._cli import UserError

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--problem", "zdt1", "--generations", "3", "--budget", "400", "--ga-seeds", "1"]


def _run(args, **kw):
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    return subprocess.run(
        [sys.executable, "-m", "experiments.sweep", *args],
        cwd=kw.get("cwd", ROOT),
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _settings(tmp_path: Path, **kw) -> sweep.SweepSettings:
    base = dict(
        study_name=f"t-{uuid.uuid4().hex[:8]}",
        storage=str(tmp_path / "journal.log"),
        problem="zdt1",
        generations=3,
        budget=400,
        ga_seeds=(0,),
    )
    return sweep.SweepSettings(**{**base, **kw})


def test_sweep_writes_outputs_rerun_is_a_new_study_and_resume_adds_trials(tmp_path, capsys):
    args = [*TINY, "--trials", "3", "--task-backend", "serial", "--out", str(tmp_path)]
    assert sweep.main(args) == 0
    study_dir = tmp_path / "ga-zdt1"
    trials = pd.read_parquet(study_dir / "trials.parquet")
    assert list(trials["number"]) == [0, 1, 2]
    assert set(trials["state"]) == {"COMPLETE"}
    best = json.loads((study_dir / "best.json").read_text())
    assert best["n_trials"] == 3 and best["problem"] == "zdt1"
    # a new study starts from the default configuration: trial 0 is the nemes2016 preset
    assert best["default_trial"] == 0
    assert trials["user_attrs_baseline"].iloc[0] == "nemes2016"
    assert best["best_so_far"][-1][1] == pytest.approx(best["best_value"])
    values = list(trials["value"])
    assert [v for _, v in best["best_so_far"]] == pytest.approx(
        [min(values[: k + 1]) for k in range(3)]
    )
    assert best["best_value"] == pytest.approx(trials["value"].min())
    assert set(best["best_params"]) >= {"ranker", "islands", "island_size", "crossover"}
    for name in ("importances.csv", "history.png", "importances.png", "journal.log"):
        assert (study_dir / name).stat().st_size > 0
    assert (study_dir / "importances.csv").read_text().startswith("parameter,importance")
    assert "3 complete trial(s), at least 30 needed" in best["importances_note"]
    assert best["importances"] == {}
    assert all(len(json.loads(s)) == 1 for s in trials["user_attrs_scores"])  # per GA seed

    # the same command again is a new study: the same trials, the same numbers
    assert sweep.main(args) == 0
    assert "replacing study 'ga-zdt1' (3 trial(s)" in capsys.readouterr().err
    rerun = pd.read_parquet(study_dir / "trials.parquet")
    assert list(rerun["number"]) == [0, 1, 2]
    assert list(rerun["value"]) == list(trials["value"])
    assert json.loads((study_dir / "best.json").read_text())["best_value"] == best["best_value"]

    # --resume adds trials to the same study
    # (with the task-level flags' old spellings, which still work)
    again = [
        "--resume",
        *TINY,
        "--trials",
        "2",
        "--backend",
        "serial",
        "--workers",
        "1",
        "--out",
        str(tmp_path),
    ]
    assert sweep.main(again) == 0
    assert "--backend is deprecated here; use --task-backend" in capsys.readouterr().err
    trials = pd.read_parquet(study_dir / "trials.parquet")
    assert list(trials["number"]) == [0, 1, 2, 3, 4]
    params = trials.filter(like="params_").astype(str).agg("|".join, axis=1)
    assert params.nunique() == 5, "every trial proposes its own parameters"


def test_workers_preparing_a_new_study_at_once_enqueue_the_default_once(tmp_path):
    """Every worker opens the study through its own storage object (as separate processes do);
    whichever creates it enqueues the default configuration, the others only load it."""
    from concurrent.futures import ThreadPoolExecutor

    settings = _settings(tmp_path)
    barrier = threading.Barrier(4)

    def prepare(_):
        barrier.wait()
        return sweep.prepare_study(settings)

    with ThreadPoolExecutor(4) as pool:
        list(pool.map(prepare, range(4)))
    study = optuna.load_study(
        study_name=settings.study_name, storage=sweep.make_storage(settings.storage)
    )
    waiting = study.get_trials(states=(optuna.trial.TrialState.WAITING,))
    assert len(waiting) == 1
    assert waiting[0].user_attrs["baseline"] == "nemes2016"
    sweep.prepare_study(settings)  # a later run of an existing study adds no second one
    assert len(study.get_trials()) == 1


def test_trial_values_are_mean_scores_with_the_seeds_as_pruner_steps(tmp_path):
    settings = _settings(tmp_path, ga_seeds=(0, 1, 2), budget=10**6)
    study = sweep.run_sweep(settings, trials=2, workers=1, backend="serial")
    for t in study.trials:
        assert t.state == optuna.trial.TrialState.COMPLETE
        scores = t.user_attrs["scores"]
        assert len(scores) == 3
        assert t.value == pytest.approx(sum(scores) / 3)
        # one report per GA seed: the running mean after it
        assert t.intermediate_values == pytest.approx(
            {k: sum(scores[: k + 1]) / (k + 1) for k in range(3)}
        )
        # common random numbers: every trial ran the same GA seeds
        assert {k for k in t.user_attrs if k.startswith("evaluations_seed")} == {
            "evaluations_seed0",
            "evaluations_seed1",
            "evaluations_seed2",
        }


def test_a_trial_worse_than_the_median_after_its_first_seed_is_pruned(tmp_path, monkeypatch):
    """MedianPruner over the seeds: after RANDOM_STARTUP complete trials, a trial whose first
    seed is worse than their median at that seed stops there (it never runs seed 1). The GA
    runs are replaced by a value no sampler can model: a hash of the trial's configuration."""
    import hashlib

    from experiments import _sweep_trials
    from experiments._sweep_sampler import RANDOM_STARTUP

    class Runner:
        def __init__(self, settings, config, options):
            text = json.dumps(config.to_dict(), sort_keys=True, default=str).encode()
            self.value = int(hashlib.sha256(text).hexdigest()[:8], 16) / 16**8

        def run(self, ga_seed):
            return self.value + 0.01 * ga_seed, {"evaluations": 1}

    monkeypatch.setattr(_sweep_trials, "_SeedRunner", Runner)
    settings = _settings(tmp_path, ga_seeds=(0, 1))
    study = sweep.run_sweep(settings, trials=RANDOM_STARTUP + 8, workers=1, backend="serial")
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    pruned = [t for t in study.trials if t.state == optuna.trial.TrialState.PRUNED]
    assert pruned and all(t.number >= RANDOM_STARTUP for t in pruned)
    for t in pruned:
        assert list(t.intermediate_values) == [0] and len(t.user_attrs["scores"]) == 1
        earlier = [c.intermediate_values[0] for c in complete if c.number < t.number]
        assert t.intermediate_values[0] > np.median(earlier)
    for t in complete[RANDOM_STARTUP:]:  # the others were not worse than the median
        earlier = [c.intermediate_values[0] for c in complete if c.number < t.number]
        assert t.intermediate_values[0] <= np.median(earlier)
    assert study.trials[0].state == optuna.trial.TrialState.COMPLETE  # the default: never


def test_failing_trial_is_recorded_and_the_study_goes_on(tmp_path):
    settings = _settings(tmp_path, fail_trials=(1,))
    study = sweep.run_sweep(settings, trials=3, workers=1, backend="serial")
    states = [t.state for t in study.trials]
    assert states == [
        optuna.trial.TrialState.COMPLETE,
        optuna.trial.TrialState.FAIL,
        optuna.trial.TrialState.COMPLETE,
    ]
    assert "asked to fail" in study.trials[1].user_attrs["error"]
    best = sweep.write_outputs(study, tmp_path / "out", settings)
    assert best["states"] == {"COMPLETE": 2, "FAIL": 1}


def test_parallel_process_workers_share_the_study(tmp_path):
    settings = _settings(tmp_path)
    study = sweep.run_sweep(settings, trials=4, workers=2, backend="process")
    assert len(study.trials) == 4
    assert sorted(t.user_attrs["task"] for t in study.trials) == [0, 1, 2, 3]
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    proposals = {tuple(sorted(t.params.items())) for t in study.trials}
    assert len(proposals) == 4


def test_ray_workers_run_trials(tmp_path, ray_session):
    settings = _settings(tmp_path)
    study = sweep.run_sweep(settings, trials=2, workers=2, backend="ray")
    assert sorted(t.user_attrs["task"] for t in study.trials) == [0, 1]
    assert all(":" in t.user_attrs["worker"] for t in study.trials)  # host:pid
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)


def test_sampler_draws_depend_on_trial_number_not_worker(tmp_path):
    # two separate studies, same seed: trial k proposes the same startup parameters in both
    # (trial 0 is the default configuration in every study)
    a = sweep.run_sweep(_settings(tmp_path, seed=7), trials=3, workers=1, backend="serial")
    b = sweep.run_sweep(_settings(tmp_path, seed=7), trials=3, workers=1, backend="serial")
    c = sweep.run_sweep(_settings(tmp_path, seed=8), trials=2, workers=1, backend="serial")
    assert [t.params for t in a.trials] == [t.params for t in b.trials]
    assert a.trials[0].params == c.trials[0].params == sweep.baseline_params(a_spec())
    assert a.trials[1].params != c.trials[1].params


def a_spec():
    from experiments._problems import problem_spec

    return problem_spec("zdt1")


def test_redact_url_hides_the_password():
    url = "postgresql+psycopg2://alice:s3cr3t@db.example:5432/optuna"
    assert sweep.redact_url(url) == "postgresql+psycopg2://alice:***@db.example:5432/optuna"
    assert "s3cr3t" not in sweep.redact_url(url)
    assert sweep.redact_url("/tmp/journal.log") == "/tmp/journal.log"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--trials", "-1"], "--trials"),
        (["--generations", "zero"], "--generations"),
        (["--problem", "nope"], "--problem"),
        (["--study-name", "a/b"], "--study-name"),
    ],
)
def test_bad_flags_exit_2_with_one_line(tmp_path, args, needle):
    proc = _run([*args, "--out", str(tmp_path)])
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr


def test_changed_settings_on_an_existing_study_is_a_user_error(tmp_path):
    common = [
        "--problem",
        "zdt1",
        "--ga-seeds",
        "1",
        "--trials",
        "1",
        "--task-backend",
        "serial",
        "--out",
        str(tmp_path),
    ]
    proc = _run([*common, "--generations", "2", "--budget", "200"])
    assert proc.returncode == 0, proc.stderr
    proc = _run([*common, "--generations", "3", "--budget", "200", "--resume"])
    assert proc.returncode == 2
    assert "different settings" in proc.stderr and "generations" in proc.stderr
    assert "Traceback" not in proc.stderr
    # nothing already written was damaged
    assert len(pd.read_parquet(tmp_path / "ga-zdt1" / "trials.parquet")) == 1


def test_multi_objective_study_minimises_score_and_wall_time(tmp_path):
    settings = _settings(tmp_path, multi_objective=True)
    study = sweep.run_sweep(settings, trials=3, workers=1, backend="serial")
    assert len(study.directions) == 2
    for t in study.trials:
        assert t.state == optuna.trial.TrialState.COMPLETE
        assert t.values[0] == pytest.approx(sum(t.user_attrs["scores"]) / len(settings.ga_seeds))
        assert t.values[1] == pytest.approx(t.user_attrs["wall_seconds"])
        assert t.intermediate_values == {}  # no pruning reports in multi-objective studies
    best = sweep.write_outputs(study, tmp_path / "out", settings)
    table = pd.read_parquet(tmp_path / "out" / "trials.parquet")
    assert {"values_0", "values_1"} <= set(table.columns) and len(table) == 3
    front = {t["number"] for t in best["best_trials"]}
    walls = [t["values"][1] for t in best["best_trials"]]
    assert walls == sorted(walls)  # the Pareto set, cheapest first
    assert "multi-objective" in best["importances_note"]
    # every Pareto-optimal trial is non-dominated among all trials, checked by brute force
    values = {t.number: t.values for t in study.trials}
    for n in front:
        assert not any(
            all(a <= b for a, b in zip(values[m], values[n], strict=True))
            and values[m] != values[n]
            for m in values
        )


def test_sweep_on_a_users_data_set(tmp_path):
    from problems.quadrotor.physics import QuadrotorParams, save_dataset, simulate_dataset

    hard = simulate_dataset(
        "excitation", dt=0.08, duration=16.0, params=QuadrotorParams(Ix=0.5, Iy=0.7, Iz=0.9)
    )
    path = save_dataset(hard, tmp_path / "hard.parquet")
    args = [
        "--data",
        str(path),
        "--generations",
        "1",
        "--budget",
        "30",
        "--ga-seeds",
        "1",
        "--trials",
        "2",
        "--task-backend",
        "serial",
        "--out",
        str(tmp_path),
    ]
    assert sweep.main(args) == 0
    best = json.loads((tmp_path / "ga-quadrotor" / "best.json").read_text())
    assert best["n_trials"] == 2 and best["problem"] == "quadrotor"
    assert best["score"] == "log10 nested-choice MSE"
    assert best["best_value"] < 0  # log10 of an MSE well below 1 Nm^2
    assert "verdict" not in best  # a data set has no test window
    assert "no test window" in best["problem_label"]
    # the study remembers its data set: the default case on the same study is refused (in
    # this process: a second interpreter only for the error's wiring, tested elsewhere)
    with pytest.raises(UserError, match="problem_options"):
        sweep.main(
            [
                "--resume",
                "--trials",
                "1",
                "--generations",
                "1",
                "--budget",
                "40",
                "--ga-seeds",
                "1",
                "--task-backend",
                "serial",
                "--out",
                str(tmp_path),
            ]
        )


def test_a_data_set_too_short_for_the_held_out_split_is_one_line(tmp_path):
    from problems.quadrotor.physics import save_dataset, simulate_dataset

    path = save_dataset(simulate_dataset("paper", dt=0.05), tmp_path / "short.parquet")
    # smooth-ga's single selection part is what this data set is too short for
    args = ["--data", str(path), "--method", "smooth-ga", "--trials", "1", "--out", str(tmp_path)]
    proc = _run(args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "short.parquet" in proc.stderr and "samples" in proc.stderr


def test_data_with_a_benchmark_or_a_bad_file_is_a_user_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,phi\n0,1\n")
    proc = _run(["--data", str(bad), "--out", str(tmp_path)])
    assert proc.returncode == 2 and "bad.csv" in proc.stderr and "Traceback" not in proc.stderr
    proc = _run(["--problem", "zdt1", "--data", str(bad), "--out", str(tmp_path)])
    assert proc.returncode == 2 and "--data" in proc.stderr
    proc = _run(["--case", "nope", "--out", str(tmp_path)])
    assert proc.returncode == 2 and "--case" in proc.stderr and "unequal-sines" in proc.stderr
    proc = _run(["--task-backend", "process", "--ray-address", "auto", "--out", str(tmp_path)])
    assert proc.returncode == 2 and "--ray-address needs --task-backend ray" in proc.stderr


def test_unreachable_storage_is_one_line_and_never_shows_the_password(tmp_path):
    url = "postgresql+psycopg2://alice:s3cr3t@127.0.0.1:1/optuna"
    proc = _run(["--storage", url, "--trials", "1", "--out", str(tmp_path)])
    assert proc.returncode == 2
    assert "alice:***@127.0.0.1:1" in proc.stderr and "cannot open the storage" in proc.stderr
    assert "s3cr3t" not in proc.stderr + proc.stdout
    assert "Traceback" not in proc.stderr
