"""``python -m experiments.sweep``: an Optuna study over the GA's hyperparameters and the
identification method's own fields, then a verdict.

Each trial samples a configuration (:mod:`experiments._search_space`: ranker, diversity,
islands, migration, selection, crossover, mutation, generation gap, insertion, reinsertion,
and for the quadrotor the fields of the tuned method, ``--method``, of
:mod:`experiments._sweep_method`: for ``greybox-ga``, the default, the knot range, strength
grid, cross-validation blocks and evaluation subset; for ``smooth-ga`` the membership family
and order, knot range, hold-out, regulariser, evaluation subset and the local refinement),
runs the GA for each of a few fixed GA seeds (the same in every trial: common random numbers)
within a fixed evaluation budget, and returns the mean over the seeds; the seeds are the
pruner's steps. By default the problem is an identification case (:data:`SWEEP_CASE`,
:mod:`experiments._problems`), and a seed's value is ``log10`` of the outer-part MSE of the
model ``identify --method`` would deliver (the nested final choice of
:mod:`problems.quadrotor.nested_choice`). The case's test window is never used for
tuning: after the study, the verdict (:mod:`experiments._sweep_verdict`) re-runs the best and
the default configuration on fresh seeds, on the tuning case and two others, and compares
their test errors by a paired test. ``--problem quadrotor-paper`` is the paper's data scored by
the training error, a training-fit benchmark.

A new study by default (one of the same name in the same storage is replaced, so re-running a
command gives the same numbers); ``--resume`` adds trials to an existing study.

The work is split along its concerns: storage (:mod:`experiments._storage`,
:mod:`experiments._journal`), the study and its settings (:mod:`experiments._sweep_study`), the
search space (:mod:`experiments._search_space`, :mod:`experiments._sweep_method`), the
sampler (:mod:`experiments._sweep_sampler`), running trials (:mod:`experiments._sweep_trials`),
the verdict (:mod:`experiments._sweep_verdict`), outputs and plots
(:mod:`experiments._sweep_outputs`); this module is the command line.

Outputs in ``<out>/<study>/``: ``trials.parquet`` (one row per trial), ``best.json`` (with the
verdict), ``importances.csv`` and the figures ``history.png`` and ``importances.png``.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

from evo.backends.cli import add_backend_arguments
from experiments._cli import (
    ArgumentParser,
    UserError,
    existing_file,
    non_negative_int,
    positive_float,
    positive_int,
    run_main,
)
from experiments._faults import FAULT_KINDS
from experiments._problems import PROBLEM_NAMES, problem_spec, spec_class
from experiments._search_space import baseline_params, suggest
from experiments._storage import is_url, make_storage, redact_url
from experiments._sweep_method import DEFAULT_SWEEP_METHOD, SWEEP_METHODS
from experiments._sweep_outputs import print_summary, write_outputs
from experiments._sweep_sampler import sweep_sampler
from experiments._sweep_study import (
    MAX_GA_SEEDS,
    SweepSettings,
    check_stored_data,
    discard_study,
    open_study,
    prepare_study,
)
from experiments._sweep_trials import build_problem, run_sweep, run_tasks, run_trial
from experiments._sweep_verdict import FRESH_SEED_BASE, TRANSFER_ORDER
from experiments._trial_liveness import this_process

__all__ = [
    "DEFAULTS",
    "SweepSettings",
    "baseline_params",
    "build_problem",
    "suggest",
    "sweep_sampler",
    "run_sweep",
    "run_tasks",
    "run_trial",
    "open_study",
    "problem_spec",
    "write_outputs",
    "redact_url",
    "make_storage",
    "prepare_study",
    "this_process",
    "main",
]

DEFAULT_OUT = Path("results") / "sweep"
#: The case tuned on when neither ``--case`` nor ``--data`` is given: one where the default
#: grey-box GA's own fields reach the test error (README "Sweep": its strength grid decides
#: whether the rigid body alone wins there), not identify's tuned-on default case.
SWEEP_CASE = "small-sines-noisy"

#: The default study size, chosen so that ``python -m experiments.sweep`` takes at most about
#: 5 minutes on 2 cores (README: measured wall time).
DEFAULTS = {"trials": 8, "generations": 15, "budget": 40, "ga_seeds": 2, "verdict_seeds": 6}


# --------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="python -m experiments.sweep",
        description=(
            "Optuna study over the GA's hyperparameters. Each trial runs the GA for each GA seed "
            "within an evaluation budget and scores the mean log10 held-out MSE (quadrotor: an "
            "identification case, judged afterwards on its test window), log10 training MSE "
            "(quadrotor-paper, a training-fit benchmark) or hypervolume gap (benchmarks). "
            "Then, for a quadrotor case, the verdict: the best and the default configuration "
            "re-run on fresh seeds and judged on the test window with a paired test. A new "
            "study by default; --resume adds trials to an existing one."
        ),
    )
    p.add_argument(
        "--problem",
        choices=PROBLEM_NAMES,
        default="quadrotor",
        help="problem the GA is tuned on: quadrotor (an identification case, held-out error), "
        "quadrotor-paper (the paper's data, training error: a training-fit benchmark) or a "
        "benchmark",
    )
    p.add_argument(
        "--case",
        default=None,
        help=f"quadrotor: identification case of problems.quadrotor.cases to tune on (default "
        f"{SWEEP_CASE}); its test window is only used to report on the result",
    )
    p.add_argument(
        "--method",
        choices=SWEEP_METHODS,
        default=None,
        help="quadrotor: the GA method tuned, its GA hyperparameters and its own fields "
        f"(default {DEFAULT_SWEEP_METHOD}: the GA on the grey-box's correction; smooth-ga: the "
        "GA on the smooth class); the verdict re-runs the same method",
    )
    p.add_argument(
        "--trials",
        type=non_negative_int,
        default=DEFAULTS["trials"],
        help="trials to add to the study in this run (a new study's first is the default "
        "configuration, the nemes2016 preset)",
    )
    p.add_argument(
        "--generations",
        type=positive_int,
        default=DEFAULTS["generations"],
        help="generation cap of each GA run",
    )
    p.add_argument(
        "--budget",
        type=positive_int,
        default=DEFAULTS["budget"],
        help="evaluation budget of each GA run (new unique genomes), enforced inside a "
        "generation: genomes past it count as failed evaluations and the run stops",
    )
    p.add_argument(
        "--ga-seeds",
        type=_ga_seeds_type,
        default=DEFAULTS["ga_seeds"],
        help=f"GA runs per trial (seeds 0..N-1, the same in every trial), 1 to {MAX_GA_SEEDS}",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="base seed of the samplers")
    p.add_argument("--study-name", default=None, help="study name (default: ga-<problem>)")
    p.add_argument(
        "--storage",
        default=None,
        help="Optuna storage URL (e.g. postgresql://user:pw@host/db) or a journal file "
        "path; default <out>/<study>/journal.log",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output root directory")
    p.add_argument(
        "--multi-objective",
        action="store_true",
        help="minimise (score, wall seconds) jointly; disables pruning",
    )
    p.add_argument("--no-prune", action="store_true", help="do not prune trials")
    p.add_argument(
        "--resume",
        action="store_true",
        help="add trials to the study if it exists (default: a new study, replacing one of the "
        "same name and storage, so that re-running a command gives the same numbers)",
    )
    p.add_argument(
        "--verdict-seeds",
        type=non_negative_int,
        default=DEFAULTS["verdict_seeds"],
        help="quadrotor case: after the study, re-run the best and the default configuration "
        f"on this many fresh GA seeds ({FRESH_SEED_BASE}, {FRESH_SEED_BASE + 1}, ...) and judge "
        "them on the test window with a paired test (0: no verdict; p < 0.05 needs >= 6)",
    )
    p.add_argument(
        "--transfer-cases",
        nargs="*",
        default=None,
        metavar="CASE",
        help="cases not tuned on that the verdict also judges (default: two of "
        f"{', '.join(TRANSFER_ORDER)}; none: only the tuning case)",
    )
    p.add_argument(
        "--dt",
        type=positive_float,
        default=None,
        help="quadrotor-paper: sample time of the paper's data, s (default 0.01)",
    )
    p.add_argument(
        "--data",
        type=existing_file,
        default=None,
        help="quadrotor: tune on the held-out error of this data set (.parquet/.csv, the "
        "experiments.simulate schema) instead of a case (no test-window report); "
        "quadrotor-paper: on its training error",
    )
    add_backend_arguments(p, level="task")
    p.add_argument(  # fault injection for the fault tests (experiments._faults); not for users
        "--fault", type=_fault, action="append", default=[], help=argparse.SUPPRESS
    )
    return p


def _ga_seeds_type(text: str) -> int:
    n = positive_int(text)
    if n > MAX_GA_SEEDS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_GA_SEEDS} GA seeds, got {text!r}")
    return n


def _fault(text: str) -> tuple[str, str]:
    kind, sep, path = text.partition("=")
    if not sep or kind not in FAULT_KINDS or not path:
        raise argparse.ArgumentTypeError(
            f"expected KIND=PATH with KIND in {FAULT_KINDS}; got {text!r}"
        )
    return kind, path


#: The flag that sets each fixed problem option.
_OPTION_FLAGS = {"case": "--case", "data_path": "--data", "dt": "--dt", "method": "--method"}


def _spec(args):
    """The problem spec the flags ask for (a bad combination is a one-line error)."""
    given = {k: getattr(args, f.removeprefix("--")) for k, f in _OPTION_FLAGS.items()}
    options = {k: v for k, v in given.items() if v is not None}
    accepts = spec_class(args.problem).accepts or ()
    for key in options:
        if key not in accepts:
            takes = " or ".join(_OPTION_FLAGS[k] for k in accepts if k in _OPTION_FLAGS)
            raise UserError(
                f"{_OPTION_FLAGS[key]} is not an option of --problem {args.problem}"
                + (f" (it takes {takes})" if takes else "")
            )
    if "case" in options and "data_path" in options:
        raise UserError("--case and --data are alternatives: give one")
    if "data_path" in options:
        from problems.quadrotor.physics import data_digest, dataset_arrays, load_dataset

        data = load_dataset(args.data)  # a bad file is a one-line error here, not in every trial
        options["data_path"] = str(Path(args.data).resolve())
        # recorded in the study: a different file behind the same path is refused
        options["data_sha256"] = data_digest(*dataset_arrays(data))
    elif "case" in accepts:
        options.setdefault("case", SWEEP_CASE)
    if "method" in accepts:
        options.setdefault("method", DEFAULT_SWEEP_METHOD)
    try:
        return problem_spec(args.problem, **options)
    except ValueError as exc:
        flag = f"--data {args.data}" if "data_path" in options else "--case"
        raise UserError(f"{flag}: {exc}") from None


def _check_builds(args, spec) -> None:
    """Build a data set's problem once (e.g. too few samples for the held-out split: one line,
    not one per trial)."""
    if "data_path" in spec.options:
        try:
            spec.build()
        except ValueError as exc:
            raise UserError(f"--data {args.data}: {exc}") from None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import optuna

    from evo.backends.cli import task_parallelism_from_args

    try:
        tasks = task_parallelism_from_args(args)
    except ValueError as exc:
        raise UserError(str(exc)) from None

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study_name = args.study_name or f"ga-{args.problem}"
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", study_name) or set(study_name) == {"."}:
        raise UserError(
            f"--study-name {study_name!r} must use letters, digits, '.', '_' or '-' only, "
            "and not only dots (it names a directory inside --out)"
        )
    out_dir = args.out / study_name
    storage = args.storage or str((out_dir / "journal.log").resolve())
    if not is_url(storage):
        storage = str(Path(storage).resolve())
    spec = _spec(args)
    settings = SweepSettings(
        study_name=study_name,
        storage=storage,
        problem=spec,
        generations=args.generations,
        budget=args.budget,
        ga_seeds=tuple(range(args.ga_seeds)),
        seed=args.seed,
        multi_objective=args.multi_objective,
        prune=not args.no_prune,
        faults=tuple(args.fault),
    )
    if args.resume:
        check_stored_data(settings)  # other data behind --data: refused before the class search
    _check_builds(args, spec)
    verdict_plan = _verdict_plan(args, spec, settings)  # a bad flag: an error before any work
    print(
        f"study {study_name!r} on {args.problem}"
        + (f" ({spec.label})" if spec.label else "")
        + f": adding {args.trials} trial(s) with {tasks.workers} {tasks.backend} worker(s); "
        f"storage {redact_url(storage)}",
        flush=True,
    )
    start = time.perf_counter()
    if not args.resume:
        dropped = discard_study(settings)
        if dropped is not None:
            print(
                f"replacing study {study_name!r} ({dropped} trial(s); --resume adds to it instead)",
                file=sys.stderr,
                flush=True,
            )
    for line in prepare_study(settings):
        print(line, file=sys.stderr, flush=True)
    with _shared_session(tasks):  # trials and verdict on the same workers (class search cache)
        try:
            run_tasks(
                settings, args.trials, tasks.workers, tasks.backend, tasks.address, verbose=True
            )
        except BaseException:
            # Interrupted (Ctrl-C, SIGTERM) or a backend gave up: the unfinished trials are
            # marked FAIL already; write the outputs for the trials that did finish, then stop.
            best = write_outputs(open_study(settings, create=False), out_dir, settings)
            print(
                f"stopped early: outputs for {best['n_trials']} finished trial(s) "
                f"{best['states']} written to {out_dir}/",
                file=sys.stderr,
                flush=True,
            )
            raise
        study = open_study(settings, create=False)
        verdict = _verdict(study, settings, verdict_plan, tasks)
    best = write_outputs(study, out_dir, settings, verdict=verdict)
    print_summary(best, settings, out_dir, time.perf_counter() - start)
    return 0


def _verdict_plan(args, spec, settings) -> dict | None:
    """The verdict's fresh seeds and cases, checked before the study runs (None: no verdict)."""
    from experiments._sweep_verdict import fresh_seeds, transfer_cases

    if args.verdict_seeds == 0 or not spec.has_test_window or settings.multi_objective:
        if args.transfer_cases:
            raise UserError(
                "--transfer-cases: only with a verdict (a quadrotor case, "
                "--verdict-seeds >= 1, not --multi-objective)"
            )
        return None
    try:
        seeds = fresh_seeds(args.verdict_seeds, settings.ga_seeds)
    except ValueError as exc:
        raise UserError(f"--ga-seeds {len(settings.ga_seeds)}: {exc}") from None
    if args.transfer_cases is None:
        cases = transfer_cases(spec.case_name)
    else:
        cases = tuple(args.transfer_cases)
        for case in cases:
            try:
                problem_spec("quadrotor", case=case)
            except ValueError as exc:
                raise UserError(f"--transfer-cases {case}: {exc}") from None
    return {"seeds": seeds, "cases": cases}


def _verdict(study, settings, plan, tasks) -> dict | None:
    """Run the verdict (:mod:`experiments._sweep_verdict`), or say why there is none."""
    import optuna

    from experiments._sweep_outputs import baseline_trial
    from experiments._sweep_verdict import run_verdict

    if plan is None:
        return None
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    default = baseline_trial(study, settings)
    if not complete or default is None:
        return {"summary": "VERDICT: none (no completed trial of the default configuration)"}
    best = study.best_trial
    if best.number == default.number:
        return {
            "summary": "VERDICT: no configuration better than the default was found at this "
            f"budget: the default (trial {default.number}) has the study's best value "
            f"({best.value:.4g}); nothing to re-run",
            "best_trial": best.number,
            "default_trial": default.number,
            "better": False,
        }
    print(
        f"verdict: trial {best.number} and the default on {len(plan['seeds'])} fresh seeds, "
        f"cases {', '.join([settings.spec.case_name, *plan['cases']])}",
        flush=True,
    )
    return run_verdict(
        best,
        default,
        settings.spec.case_name,
        settings.generations,
        settings.budget,
        plan["seeds"],
        plan["cases"],
        tasks.backend,
        tasks.workers,
        tasks.address,
        method=settings.spec.sweep_method,
    )


def _shared_session(tasks):
    """One Ray session for the trials and the verdict (a no-op for the other backends)."""
    import contextlib

    if tasks.backend != "ray":
        return contextlib.nullcontext()
    from experiments._parallel import ray_session

    return ray_session(tasks.workers, tasks.address)


if __name__ == "__main__":
    run_main(main)
