"""End-to-end tests of ``python -m experiments.ablation`` on tiny budgets."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from experiments import ablation
from experiments._problems import problem_spec
from problems.benchmarks.pymoo_reference import pymoo_available


def test_ablation_writes_tables_and_plots(tmp_path):
    args = [
        "--problems",
        "zdt1",
        "deceptive-trap",
        "--rankers",
        "block",
        "quantity",
        "--diversity",
        "off",
        "crowding",
        "--seeds",
        "3",
        "--generations",
        "3",
        "--task-backend",
        "serial",
        "--out",
        str(tmp_path),
    ]
    assert ablation.main(args) == 0
    runs = pd.read_parquet(tmp_path / "ablation.parquet")
    engine = runs[runs["ranker"] != "pymoo-nsga2"]
    assert len(engine) == 2 * 2 * 2 * 3
    assert set(engine["arm"]) == {
        "block/off",
        "block/crowding",
        "quantity/off",
        "quantity/crowding",
    }
    assert (engine["generations"] == 3).all()
    # pymoo's NSGA-II is the reference arm on zdt1 (it has no twin of the deceptive trap),
    # with the GA arms' median evaluation count
    # (pymoo is in the "test" extra, so this arm always runs here)
    assert pymoo_available(), "pymoo is missing: install the test extra, pip install -e '.[test]'"
    reference = runs[runs["ranker"] == "pymoo-nsga2"]
    assert set(reference["problem"]) == {"zdt1"} and len(reference) == 3
    assert sorted(reference["seed"]) == sorted(engine["seed"].unique())
    zdt1 = engine[engine["problem"] == "zdt1"]
    assert (reference["evaluations"] == int(np.median(zdt1["evaluations"]))).all()
    assert (reference["hypervolume"] >= 0).all() and reference["score"].between(0, 1).all()
    table = pd.read_csv(tmp_path / "ablation.csv")
    assert {"problem", "metric", "arm", "cell", "p", "p_holm", "significant"} <= set(table.columns)
    assert set(table["problem"]) == {"zdt1", "deceptive-trap"}
    p = table["p_holm"].dropna()
    assert len(p) and ((p >= 0) & (p <= 1)).all()
    assert (table["p_holm"].dropna() >= table.loc[table["p_holm"].notna(), "p"]).all()
    assert table.loc[table["arm"] == "quantity/off", "p"].isna().all()  # the baseline
    md = (tmp_path / "ablation.md").read_text()
    assert "## zdt1" in md and "| ranker | diversity | hypervolume | p |" in md
    assert "Holm" in md and "| pymoo-nsga2 | - |" in md
    conv = pd.read_parquet(tmp_path / "convergence.parquet")
    assert set(conv["generation"]) == {0, 1, 2, 3}
    for problem in ("zdt1", "deceptive-trap"):
        assert (tmp_path / f"convergence_{problem}.png").stat().st_size > 1000
    # same seed, same run
    again = ablation.run_cell("zdt1", "block", "crowding", 0, 3)
    row = engine[(engine["problem"] == "zdt1") & (engine["arm"] == "block/crowding")]
    row = row[row["seed"] == 0]
    assert again["population_digest"] == row["population_digest"].item()
    assert again["score"] == row["score"].item()


def test_crowding_changes_the_run():
    off = ablation.run_cell("zdt1", "quantity", "off", 0, 3)
    crowding = ablation.run_cell("zdt1", "quantity", "crowding", 0, 3)
    assert off["population_digest"] != crowding["population_digest"]


def test_a_quadrotor_cell_judges_identifys_final_model(monkeypatch):
    """The row's errors are those of the model identify's default delivers: the GA from the
    class search's point, then the nested final choice, refitted (recomputed here)."""
    import evo
    from evo.config import Termination, preset
    from experiments import _problems
    from experiments._sweep_method import default_method_params, smooth_ga_for
    from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
    from problems.quadrotor.cases import get_case

    def thinned(name):  # a third of the samples: the class search in seconds
        train, test = get_case(name).datasets()
        return train.iloc[::3].reset_index(drop=True), test.iloc[::3].reset_index(drop=True)

    monkeypatch.setattr(_problems, "_case_datasets", thinned)
    spec = problem_spec("quadrotor")
    row = ablation.run_cell(spec, "quantity", "crowding", 0, 0)
    assert row["evaluations"] == 125  # generation 0 of the nemes2016 preset
    assert 0 < row["test_relative_rms"] < 1 and 0 < row["inertia_error"] < 1
    assert np.isnan(row["hypervolume"])
    train, test = spec.datasets()
    sg = smooth_ga_for(train, default_method_params(), {"refine": False}, spec.case_name)
    result = evo.run(
        problem=sg.problem,
        config=preset("nemes2016").replace(diversity="crowding"),
        termination=Termination(generations=0),
        seed=0,
        initial_genes=sg.initial_genes,
    )
    model = sg.final_model(result.front_genes, result.front_objectives).model
    assert row["test_relative_rms"] == pytest.approx(torque_errors(model, test).relative_rms)
    params = get_case(spec.case_name).params
    expected = inertia_errors(model, params, inertia_grid(train)).worst_scaled
    assert row["inertia_error"] == pytest.approx(expected)


def test_summary_cells_and_holm_adjusted_p_values():
    runs = pd.DataFrame(
        {
            "problem": ["zdt1"] * 12,
            "ranker": ["block"] * 4 + ["quantity"] * 4 + ["slice"] * 4,
            "diversity": ["off"] * 12,
            "arm": ["block/off"] * 4 + ["quantity/off"] * 4 + ["slice/off"] * 4,
            "score": [1.0, 2.0, 3.0, 4.0, 10.0, 20.0, 30.0, 40.0, 9.0, 11.0, 19.0, 21.0],
            "hypervolume": np.nan,
            "evaluations_to_target": [np.inf] * 12,
            "wall_seconds": [1.0] * 12,
        }
    )
    table = ablation.summarise(runs).set_index(["metric", "arm"])
    assert table.loc[("score", "block/off"), "cell"] == "2.5 [1.75, 3.25]"
    assert table.loc[("score", "quantity/off"), "cell"] == "25 [17.5, 32.5]"
    # fully separated samples of 4 and 4: exact two-sided U p-value is 2 / C(8, 4)
    assert table.loc[("score", "block/off"), "p"] == pytest.approx(2 / 70)
    p_slice = table.loc[("score", "slice/off"), "p"]
    assert p_slice > 2 / 70
    # Holm over the family of two comparisons: the smaller doubled, the larger kept (>= it)
    assert table.loc[("score", "block/off"), "p_holm"] == pytest.approx(2 * 2 / 70)
    assert table.loc[("score", "slice/off"), "p_holm"] == pytest.approx(max(p_slice, 4 / 70))
    assert ("hypervolume", "block/off") not in table.index
    assert table.loc[("evaluations_to_target", "block/off"), "cell"].startswith("inf")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--rankers", "nope"], "nope"),
        (["--diversity", "lots"], "lots"),
        (["--case", "nowhere"], "nowhere"),
    ],
)
def test_bad_names_are_user_errors(capsys, args, needle):
    from experiments._cli import run_main

    with pytest.raises(SystemExit) as exc:
        run_main(ablation.main, args)
    assert exc.value.code == 2
    assert needle in capsys.readouterr().err
