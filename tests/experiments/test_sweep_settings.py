"""The sweep's settings from the command line: bounds, and short messages when a study's differ."""

from __future__ import annotations

import dataclasses
import uuid

import pytest

from experiments import sweep
from experiments._cli import UserError
from experiments._sweep_study import MAX_GA_SEEDS


def _settings(tmp_path, **changes) -> sweep.SweepSettings:
    journal = str(tmp_path / "journal.log")
    tiny = sweep.SweepSettings("s", journal, "zdt1", generations=2, budget=60, ga_seeds=(0,))
    return dataclasses.replace(tiny, **changes)


@pytest.mark.parametrize("given", [str(MAX_GA_SEEDS + 1), "100000"])
def test_ga_seeds_above_the_bound_is_one_line(given, tmp_path, capsys):
    with pytest.raises(SystemExit) as exited:
        sweep.main(["--ga-seeds", given, "--out", str(tmp_path)])
    assert exited.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"--ga-seeds: expected at most {MAX_GA_SEEDS} GA seeds, got '{given}'" in err
    assert not (tmp_path / "ga-quadrotor").exists()


def test_settings_refuse_too_many_or_no_ga_seeds(tmp_path):
    for seeds in [(), tuple(range(MAX_GA_SEEDS + 1))]:
        with pytest.raises(ValueError, match=f"ga_seeds must hold 1 to {MAX_GA_SEEDS} seeds"):
            _settings(tmp_path, ga_seeds=seeds)
    assert len(_settings(tmp_path, ga_seeds=tuple(range(MAX_GA_SEEDS))).ga_seeds) == MAX_GA_SEEDS


def test_a_study_with_other_ga_seeds_is_refused_in_one_short_line(tmp_path):
    name = f"t-{uuid.uuid4().hex[:8]}"
    sweep.open_study(_settings(tmp_path, study_name=name))
    asked = _settings(tmp_path, study_name=name, ga_seeds=tuple(range(MAX_GA_SEEDS)), budget=61)
    with pytest.raises(UserError) as refused:
        sweep.open_study(asked, create=False)
    message = str(refused.value)
    assert "\n" not in message and len(message) < 300, message
    # each differing field named, with both values (a long list summarised)
    assert "ga_seeds [0] stored, [0, ..., 999] (1000 items) asked" in message
    assert "budget 60 stored, 61 asked" in message
    assert "generations" not in message  # only what differs
