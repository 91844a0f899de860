"""The sweep's verdict: the best configuration against the default, on fresh seeds and test data.

After the study, the best trial's configuration (GA hyperparameters, refinement and method
fields) and the default configuration (``identify``'s default, the study's first trial) are
re-run on *fresh* GA seeds (:data:`FRESH_SEED_BASE` on, never a tuning seed), on the tuning
case and on cases not tuned on (:func:`transfer_cases`), at the study's budget. Each run's
model is what ``identify`` delivers (the nested final choice, refitted on the whole training
set), judged on the case's test window (exact torques, never read by the study) by its
relative RMS torque error, and by its D(q) error against the true J(q).

Per case, the two configurations' test errors are paired by seed and compared by
:func:`experiments._significance.paired_comparison` (two-sided Wilcoxon signed-rank test on
``log10`` errors; Hodges-Lehmann ratio best / default with its confidence interval). The
verdict line says whether the best configuration is better on the tuning case (p < 0.05 and a
ratio below 1), by how much, and how sure, and whether it is no worse on the other cases (not
significantly worse there: p >= 0.05 or a ratio <= 1).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from experiments._significance import paired_comparison

__all__ = [
    "ALPHA",
    "FRESH_SEED_BASE",
    "TRANSFER_ORDER",
    "fresh_seeds",
    "judge_configuration",
    "run_verdict",
    "transfer_cases",
    "verdict_lines",
]

#: Fresh GA seeds start here; a study's tuning seeds must lie below (checked).
FRESH_SEED_BASE = 1000
#: The significance level of the verdict.
ALPHA = 0.05
#: Cases the verdict checks transfer on, the first two that are not the tuning case: another
#: excitation of the same airframe, another airframe, another noise level.
TRANSFER_ORDER = ("unequal-wide", "small-sines-noisy", "unequal-sines-noisy")


def fresh_seeds(n: int, tuning: Sequence[int]) -> tuple[int, ...]:
    """``n`` GA seeds from :data:`FRESH_SEED_BASE`, none of them a tuning seed.

    Raises:
        ValueError: ``n < 1`` or a tuning seed is >= :data:`FRESH_SEED_BASE`.
    """
    if n < 1:
        raise ValueError(f"the verdict needs at least 1 fresh seed; got {n}")
    if any(s >= FRESH_SEED_BASE for s in tuning):
        raise ValueError(
            f"tuning seeds must be < {FRESH_SEED_BASE} (the verdict's fresh seeds start there)"
        )
    return tuple(range(FRESH_SEED_BASE, FRESH_SEED_BASE + n))


def transfer_cases(tuning_case: str, n: int = 2) -> tuple[str, ...]:
    """The first ``n`` cases of :data:`TRANSFER_ORDER` other than ``tuning_case``."""
    return tuple(c for c in TRANSFER_ORDER if c != tuning_case)[:n]


def judge_configuration(
    case: str,
    name: str,
    config: Mapping[str, Any],
    options: Mapping[str, Any],
    generations: int,
    budget: int,
    seeds: Sequence[int],
    method: str = "smooth-ga",
) -> list[dict[str, Any]]:
    """Task: run one configuration on ``case`` for each seed, judge ``identify``'s model.

    Args:
        case: an identification case of :mod:`problems.quadrotor.cases`.
        name: the configuration's label (``"best"``, ``"default"``), copied into the rows.
        config: a :meth:`evo.config.GAConfig.to_dict`.
        options: the trial's problem options (refinement and method parameters).
        generations, budget: the study's generation cap and evaluation budget per run.
        seeds: the GA seeds.
        method: the tuned GA method (:data:`experiments._sweep_method.SWEEP_METHODS`).

    Returns:
        One row per seed: ``case``, ``config``, ``seed``, ``test`` (relative RMS torque error
        on the test window), ``inertia`` (worst D(q) entry's error, fraction of max |J|),
        ``value`` (log10 outer-part MSE of the nested choice), ``chosen``, ``seconds``.
    """
    from experiments._parallel import one_blas_thread

    with one_blas_thread():
        return _judge(case, name, config, options, generations, budget, seeds, method)


def _judge(case, name, config, options, generations, budget, seeds, method):
    """:func:`judge_configuration`'s work."""
    from evo.config import GAConfig
    from experiments._budget import run_within_budget
    from experiments._problems import problem_spec
    from experiments._search_space import split_options
    from experiments._sweep_method import nested_ga_for, nested_value
    from problems.quadrotor.assessment import inertia_errors, inertia_grid, torque_errors
    from problems.quadrotor.cases import get_case
    from problems.quadrotor.final_model import NoUsableModel

    train, test = problem_spec("quadrotor", case=case).datasets()
    tuned, fields = split_options(dict(options))
    sg = nested_ga_for(train, fields, tuned, case, method)
    reference_mse = sg.reference_outer_mse()
    params, grid = get_case(case).params, inertia_grid(train)
    ga = GAConfig.from_dict(dict(config))
    rows = []
    for seed in seeds:
        start = time.perf_counter()
        result, _ = run_within_budget(
            sg.problem, ga, generations, budget, seed, initial_genes=sg.initial_genes
        )
        value, chosen, _ = nested_value(
            sg, result.front_genes, result.front_objectives, reference_mse
        )
        try:
            model = sg.final_model(result.front_genes, result.front_objectives).model
            test_rms = torque_errors(model, test).relative_rms
            inertia = inertia_errors(model, params, grid).worst_scaled
        except NoUsableModel:
            test_rms = inertia = float("inf")
        rows.append(
            {
                "case": case,
                "config": name,
                "seed": int(seed),
                "test": float(test_rms),
                "inertia": float(inertia),
                "value": float(value),
                "chosen": chosen,
                "seconds": time.perf_counter() - start,
            }
        )
    return rows


def _configuration(trial) -> tuple[dict, dict]:
    """``(GAConfig dict, problem options)`` of a trial: refinement and method parameters."""
    from experiments._sweep_method import METHOD_PARAMS

    keep = ("refine", "max_nfev", *METHOD_PARAMS)
    options = {k: v for k, v in trial.params.items() if k in keep}
    return dict(trial.user_attrs["config"]), options


def run_verdict(
    best_trial,
    default_trial,
    tuning_case: str,
    generations: int,
    budget: int,
    seeds: Sequence[int],
    cases: Sequence[str],
    backend: str = "serial",
    workers: int = 1,
    address: str | None = None,
    method: str = "smooth-ga",
) -> dict[str, Any]:
    """Re-run the best and the default configuration on fresh seeds and judge them.

    Args:
        best_trial, default_trial: the study's trials (``FrozenTrial``).
        tuning_case: the case the study tuned on (judged first).
        generations, budget: the study's.
        seeds: fresh GA seeds (:func:`fresh_seeds`).
        cases: cases not tuned on (:func:`transfer_cases`).
        backend, workers, address: where the runs go (:func:`experiments._parallel.map_tasks`;
            one task per case and configuration).
        method: the tuned GA method.

    Returns:
        The verdict (JSON-able): per case the per-seed rows of both configurations and their
        paired comparison, and the one-line ``summary``.
    """
    from experiments._parallel import map_tasks

    configs = {"best": _configuration(best_trial), "default": _configuration(default_trial)}
    order = [tuning_case, *[c for c in cases if c != tuning_case]]
    calls = [
        (case, name, cfg, opts, generations, budget, tuple(seeds), method)
        for case in order
        for name, (cfg, opts) in configs.items()
    ]
    start = time.perf_counter()
    results = map_tasks(judge_configuration, calls, backend, workers=workers, address=address)
    rows = [row for rs in results for row in rs]
    verdict: dict[str, Any] = {
        "best_trial": best_trial.number,
        "default_trial": default_trial.number,
        "seeds": list(seeds),
        "tuning_case": tuning_case,
        "method": method,
        "transfer_cases": [c for c in order if c != tuning_case],
        "test": "two-sided Wilcoxon signed-rank test on paired log10 test errors (same seeds)",
        "alpha": ALPHA,
        "cases": {},
        "seconds": time.perf_counter() - start,
    }
    for case in order:
        best, default = (
            sorted(
                (r for r in rows if r["case"] == case and r["config"] == name),
                key=lambda r: r["seed"],
            )
            for name in ("best", "default")
        )
        cmp = paired_comparison([r["test"] for r in best], [r["test"] for r in default])
        verdict["cases"][case] = {
            "best": best,
            "default": default,
            "best_median_test": float(np.median([r["test"] for r in best])),
            "default_median_test": float(np.median([r["test"] for r in default])),
            "comparison": cmp.to_dict(),
        }
    verdict["better"] = _better(verdict["cases"][tuning_case]["comparison"])
    verdict["no_worse_elsewhere"] = all(
        not _worse(verdict["cases"][c]["comparison"]) for c in verdict["transfer_cases"]
    )
    verdict["summary"] = verdict_lines(verdict)[0]
    return verdict


def _better(c: Mapping) -> bool:
    return bool(c["p_value"] < ALPHA and c["ratio"] < 1)


def _worse(c: Mapping) -> bool:
    return bool(c["p_value"] < ALPHA and c["ratio"] > 1)


def _effect(c: Mapping) -> str:
    lo, hi = c["ratio_ci"]
    return (
        f"test error x{c['ratio']:.3g} ({100 * c['ci_level']:.1f} % CI {lo:.3g}-{hi:.3g}), "
        f"lower in {c['wins']} of {c['n']} seeds, p = {c['p_value']:.3g}"
    )


def verdict_lines(verdict: Mapping) -> list[str]:
    """The verdict in one line, then one line per case."""
    tuning = verdict["tuning_case"]
    c = verdict["cases"][tuning]["comparison"]
    n = len(verdict["seeds"])
    where = f"{n} fresh seeds, test window of {tuning}"
    if verdict["better"]:
        head = f"VERDICT: the best configuration (trial {verdict['best_trial']}) is better"
    elif _worse(c):
        head = f"VERDICT: the best configuration (trial {verdict['best_trial']}) is worse"
    else:
        head = "VERDICT: no configuration better than the default was found at this budget"
    head += f" ({where}): {_effect(c)}"
    if n < 6:
        head += " (fewer than 6 seeds: the signed-rank test cannot reach p < 0.05)"
    others = verdict["transfer_cases"]
    if others:
        worse = [k for k in others if _worse(verdict["cases"][k]["comparison"])]
        head += f"; on {', '.join(others)} (not tuned on): " + (
            f"worse on {', '.join(worse)}" if worse else "no worse"
        )
    lines = [head]
    for case, d in verdict["cases"].items():
        lines.append(
            f"  {case}{' (tuned on)' if case == tuning else ''}: median test error best "
            f"{100 * d['best_median_test']:.3g} %, default {100 * d['default_median_test']:.3g} %;"
            f" {_effect(d['comparison'])}"
        )
    return lines
