"""End-to-end tests of ``python -m experiments.ablation`` on tiny budgets."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from experiments import ablation


def test_ablation_writes_tables_and_plots(tmp_path):
    args = [
        "--problems",
        "zdt1",
        "deceptive-trap",
        "--rankers",
        "block",
        "quantity",
        "--seeds",
        "3",
        "--generations",
        "3",
        "--backend",
        "serial",
        "--out",
        str(tmp_path),
    ]
    assert ablation.main(args) == 0
    runs = pd.read_parquet(tmp_path / "ablation.parquet")
    assert len(runs) == 2 * 2 * 3
    assert set(runs["ranker"]) == {"block", "quantity"}
    assert (runs["generations"] == 3).all()
    table = pd.read_csv(tmp_path / "ablation.csv")
    assert {"problem", "metric", "block", "quantity", "p_block"} <= set(table.columns)
    assert set(table["problem"]) == {"zdt1", "deceptive-trap"}
    p = table["p_block"].dropna()
    assert len(p) and ((p >= 0) & (p <= 1)).all()
    md = (tmp_path / "ablation.md").read_text()
    assert "| problem | metric |" in md and "Mann-Whitney" in md
    conv = pd.read_parquet(tmp_path / "convergence.parquet")
    assert set(conv["generation"]) == {0, 1, 2, 3}
    for problem in ("zdt1", "deceptive-trap"):
        assert (tmp_path / f"convergence_{problem}.png").stat().st_size > 1000
    # same seed, same run
    again = ablation.run_cell("zdt1", "block", 0, 3, 0.01)
    row = runs[(runs["problem"] == "zdt1") & (runs["ranker"] == "block") & (runs["seed"] == 0)]
    assert again["population_digest"] == row["population_digest"].item()
    assert again["score"] == row["score"].item()


def test_median_iqr_cells_match_numpy():
    runs = pd.DataFrame(
        {
            "problem": ["zdt1"] * 8,
            "ranker": ["block"] * 4 + ["quantity"] * 4,
            "score": [1.0, 2.0, 3.0, 4.0, 10.0, 20.0, 30.0, 40.0],
            "hypervolume": np.nan,
            "best_mse": np.nan,
            "evaluations_to_target": [np.inf] * 8,
            "wall_seconds": [1.0] * 8,
        }
    )
    table = ablation.summarise(runs, ["block", "quantity"]).set_index("metric")
    assert table.loc["score", "block"] == "2.5 [1.75, 3.25]"
    assert table.loc["score", "quantity"] == "25 [17.5, 32.5]"
    # fully separated samples of 4 and 4: exact two-sided U p-value is 2 / C(8, 4)
    assert table.loc["score", "p_block"] == pytest.approx(2 / 70)
    assert "hypervolume" not in table.index
    assert table.loc["evaluations_to_target", "block"].startswith("inf")


def test_unknown_ranker_is_a_user_error(capsys):
    with pytest.raises(SystemExit) as exc:
        from experiments._cli import run_main

        run_main(ablation.main, ["--rankers", "nope"])
    assert exc.value.code == 2
    assert "nope" in capsys.readouterr().err
