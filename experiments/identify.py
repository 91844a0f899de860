"""``python -m experiments.identify``: one identification run of the quadrotor inertia matrix.

Defaults: the paper's simulated data (paper trajectory and parameters, dt = 0.01 s) and the
method :data:`DEFAULT_METHOD` (:data:`DEFAULT_TEXTS` says what it is). The GA methods
(``smooth-ga``, ``generalising``, ``paper``) run the ``nemes2016`` GA preset (5 islands of 25,
quantity-dominance ranking, ...), variable-projection refinement with Lamarckian write-back,
50 generations; ``generalising`` scores chromosomes by the blocked cross-validation error of a
smoothness-regularised fit (:mod:`problems.quadrotor.scoring.generalising`), ``smooth-ga`` does
so on the smooth model class with a nested final choice (:mod:`problems.quadrotor.smooth_ga`),
and ``--method paper`` scores by the training error with minimum-norm least squares, as
Nemes (2016) does. ``smooth``, ``rigid-body`` and ``greybox`` run no GA (issue 24's class
search; issue 29's rigid-body white-box and its grey-box). Every summary reports the
rigid-body white-box beside the model. A user's data set (``--data``), a test set
(``--validate``: reported, never used for fitting or selection), another ranker, a TOML
configuration and any backend can be given.

Writes to ``--out`` (default ``results/identify``): ``summary.json``, ``model.json`` (loadable with
``problems.quadrotor.fuzzy.load_model``; ``GreyBoxModel`` / ``RigidBodyModel.from_dict`` for the
physical methods, which write nothing else), ``history.parquet``, ``front.parquet``, a checkpoint
(``--resume`` continues from it) and, with ``--plot``, the paper's figures and convergence curves.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from experiments._cli import (
    ArgumentParser,
    UserError,
    existing_file,
    non_negative_int,
    positive_float,
    positive_int,
    run_main,
)
from experiments._flight_data import add_derivative_arguments, add_mixer_arguments, load_flight_data
from experiments._identify_physical import PHYSICAL_METHODS as _PHYSICAL_METHODS
from experiments._out_lock import check_output_dir, lock_output_dir, output_locks_released
from experiments._results import OutputSet, atomic_write_json, atomic_write_parquet

__all__ = ["PAPER_RESULTS", "main", "build_parser"]

DEFAULT_OUT = Path("results") / "identify"
#: The ``--method`` choices beyond the library's scorings: the smooth model class of issue 24
#: (both scored by the generalising method); the default is the one bench_generalisation
#: measured best (docs/identification.md, "Model classes").
MODEL_CLASS_METHODS = ("smooth-ga", "smooth")
#: The physics-based methods of issue 29 (experiments._identify_physical): the rigid-body
#: white-box and the grey-box (rigid body + a fuzzy correction regularised toward zero).
PHYSICAL_METHODS = _PHYSICAL_METHODS
#: The GA on the grey-box's correction (issue 28, problems.quadrotor.greybox_ga).
GREYBOX_GA = "greybox-ga"
METHODS = ("smooth-ga", "generalising", "paper", "smooth", *PHYSICAL_METHODS, GREYBOX_GA)
#: The method run when neither --method nor the --config's [method] names one: the one
#: constant that switches identify's default (issue 29: the grey-box met its targets where
#: smooth-ga did not, docs/identification.md "When is the fuzzy model worth it").
DEFAULT_METHOD = "greybox"
#: What each possible default is, for --help.
DEFAULT_TEXTS = {
    "greybox": "the grey box (--method greybox: the rigid body model W^T I W plus a fuzzy "
    "correction regularised toward zero, its class and strength chosen by cross-validation; "
    "no GA, it reports how much of the torque the correction carries)",
    "smooth-ga": "the smooth-class GA (--method smooth-ga: cubic B-spline memberships, the "
    "class chosen by cross-validation, the final model chosen on a nested hold-out; nemes2016 "
    "preset, 50 generations)",
}
#: Generations run when neither --generations nor the --config's [termination] gives them.
DEFAULT_GENERATIONS = 50

#: What Nemes (2016) reports for the non-dominated chromosomes (training data only).
PAPER_RESULTS = {
    "mse": 5e-7,
    "max_abs_error": 0.005,
    "condition_number": 1e38,
    "generations": 50,
}


def build_parser() -> argparse.ArgumentParser:
    from evo.backends.cli import add_backend_arguments
    from problems.quadrotor.method import (
        DEFAULT_EVALUATION_SAMPLES,
        IdentificationMethod,
    )
    from problems.quadrotor.physics import PAPER_DT
    from problems.quadrotor.solve import PENALTIES

    default = IdentificationMethod()
    lambdas = default.regulariser.lambdas

    p = ArgumentParser(
        prog="python -m experiments.identify",
        description=(
            "One identification run of the quadrotor inertia matrix. By default "
            f"{DEFAULT_TEXTS[DEFAULT_METHOD]} on the paper's data; --method smooth-ga is the "
            "fuzzy-genetic GA on the smooth class; --method greybox-ga is the GA on the "
            "grey-box's correction (its knots), nested against the grey-box; --method paper "
            "reproduces Nemes (2016) "
            "unchanged."
        ),
    )
    p.add_argument(
        "--data",
        type=existing_file,
        default=None,
        help="training data (.parquet or .csv): a data set in the experiments.simulate schema, "
        "or a flight log (t; phi, theta, psi or qw, qx, qy, qz; optional dphi.. or p, q, r; "
        "tau_phi.., tau_x.. or rotor speeds w1..w4), whose missing derivatives are estimated "
        "(--derivatives); default: the paper's simulated data",
    )
    p.add_argument(
        "--dt",
        type=positive_float,
        default=PAPER_DT,
        help="sample time of the default paper data, s (ignored with --data)",
    )
    p.add_argument(
        "--validate",
        type=existing_file,
        default=None,
        help="test data set (e.g. a later window of the flight): the identified model's errors "
        "on it are reported; it is never used for fitting, selection or tuning",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default=None,
        help="smooth-ga: cubic B-spline memberships, the entries' inputs chosen by "
        "cross-validation, the GA over knot counts and positions started from uniform knots, "
        "the final model the better of the GA's and the uniform-knot one on a nested hold-out "
        "(issue 24); generalising: the same hold-out scoring on the paper's Zadeh memberships "
        "and structure; paper: Nemes (2016)'s training-error objectives with minimum-norm least "
        "squares; smooth: no GA, the class search's uniform-knot model; rigid-body: the "
        "white-box, least squares on the six entries of a constant body inertia tensor "
        "(physically valid); greybox: that rigid body plus a fuzzy correction regularised "
        "toward zero, class and strength by cross-validation, reporting the correction's share "
        "of the torque; greybox-ga: the GA over that correction's knot counts and positions "
        "(blocked-CV error and size as objectives), the final model the better of the GA's "
        "and the deterministic grey-box on a nested hold-out; "
        f"default {DEFAULT_METHOD} (or the --config's [method])",
    )
    p.add_argument(
        "--holdout",
        default=None,
        help="which training samples score a chromosome (generalising method), "
        "KIND[:key=value,...]: 'folds' (blocked cross-validation: each of `blocks` time blocks "
        "predicted by the fit on the others; keys blocks, guard [s]), 'blocks' (one selection "
        "part of time blocks spread over the flight; keys blocks, fraction, guard) or 'final' "
        "(the last fraction); 'none' scores the fit on all training data, the strength chosen "
        f"by GCV; default {default.holdout.spec()}",
    )
    p.add_argument(
        "--regularisation",
        choices=PENALTIES,
        default=None,
        help="penalty of the linear step (generalising method): smooth (differences of "
        f"neighbouring rules' local models), ridge, or none; default {default.regulariser.penalty}",
    )
    p.add_argument(
        "--lambdas",
        type=_lambdas_type,
        default=None,
        help="comma-separated dimensionless strengths the regularisation is chosen from "
        f"(one value fixes it); default {lambdas[0]:g},{lambdas[1]:g},...,{lambdas[-1]:g}",
    )
    p.add_argument(
        "--structure",
        default=None,
        metavar="MIN-MAX",
        help="let the GA choose the memberships of each partition in [MIN, MAX] (generalising "
        "method; e.g. 2-7), with the model's number of consequents as an extra objective; the "
        "final model is still the one with the lowest held-out error; default: 5 memberships "
        "everywhere, as in the paper",
    )
    p.add_argument(
        "--evaluation-samples",
        type=int,
        default=None,
        metavar="N",
        help="generalising method: score chromosomes on an evenly spread subset of at most N "
        "training samples (keeping the attitude range), so a long log costs no more per "
        "evaluation than N samples; the final model is refitted on every sample; 0 = every "
        f"sample; default {DEFAULT_EVALUATION_SAMPLES}",
    )
    p.add_argument(
        "--true-inertia",
        type=_inertia_type,
        default=None,
        metavar="IX,IY,IZ",
        help="true principal inertias [kg m^2] for the D(q) assessment, when the data file does "
        "not record its simulation parameters (Parquet files from experiments.simulate do)",
    )
    p.add_argument(
        "--ranker",
        default=None,
        help="ranker (block, slice, quantity, weighted-sum); default: the config's",
    )
    p.add_argument(
        "--generations",
        type=non_negative_int,
        default=None,
        help="generations to run (counted from the start, including before a resume); "
        f"default: the --config's [termination] generations, else {DEFAULT_GENERATIONS}",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of the whole run")
    p.add_argument(
        "--config",
        type=existing_file,
        default=None,
        help="TOML file with [ga] (and optionally [termination]) tables, and optionally a "
        "[method] table: method, holdout, regularisation, lambdas, structure, "
        "evaluation_samples (as the flags; holdout also as a table); a flag given overrides it",
    )
    p.add_argument(
        "--no-refine",
        action="store_true",
        help="score chromosomes by least squares only (no variable-projection refinement)",
    )
    p.add_argument(
        "--max-nfev",
        type=positive_int,
        default=None,
        help="iteration budget of the refinement (default: the problem's)",
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    p.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint"
    )
    p.add_argument(
        "--checkpoint-every",
        type=positive_int,
        default=5,
        help="write a checkpoint every N generations",
    )
    p.add_argument(
        "--plot",
        action="store_true",
        help="write the paper's figures (partitions, torque error) and convergence curves",
    )
    p.add_argument(
        "--quiet",
        "--no-progress",
        dest="quiet",
        action="store_true",
        help="no progress report (a bar on a terminal, else a line every 30 s)",
    )
    add_derivative_arguments(p)
    add_mixer_arguments(p)
    add_backend_arguments(p)
    return p


def _float_list(text: str, what: str, count: int | None = None) -> tuple[float, ...]:
    """Comma-separated numbers (their range is the library's to check)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if count is not None and len(values) != count:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return values


def _lambdas_type(text: str) -> tuple[float, ...]:
    return _float_list(text, "comma-separated numbers")


def _inertia_type(text: str) -> tuple[float, ...]:
    return _float_list(text, "three numbers IX,IY,IZ", 3)


def _load_config(args):
    """``(GAConfig, Termination or None, the [method] table or None)`` of ``--config`` and
    ``--ranker``."""
    from evo.config import ConfigError, load_toml_tables, preset

    term_cfg, method_table = None, None
    if args.config is not None:
        try:
            config, term_cfg, tables = load_toml_tables(args.config, ("method",))
            method_table = tables.get("method")
        except ConfigError as exc:
            raise UserError(f"--config {args.config}: {exc}") from None
        except Exception as exc:  # tomllib.TOMLDecodeError and friends
            raise UserError(f"--config {args.config}: not valid TOML ({exc})") from None
    else:
        config = preset("nemes2016")
    if args.ranker is not None:
        try:
            config = config.replace(ranker=args.ranker)
        except ConfigError as exc:
            raise UserError(f"--ranker: {exc}") from None
    return config, term_cfg, method_table


def _termination(args, term_cfg):
    from evo.config import Termination

    d = term_cfg.to_dict() if term_cfg is not None else {}
    if args.generations is not None:  # a flag overrides the config only when it is given
        d["generations"] = args.generations
    elif d.get("generations") is None:
        d["generations"] = DEFAULT_GENERATIONS
    return Termination.from_dict(d)


def main(argv: list[str] | None = None) -> int:
    """Run the command (see the module docstring and ``--help``); returns the exit code. The
    lock on ``--out`` is released when it returns."""
    with output_locks_released():
        return _main(argv)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from evo.backends.cli import backend_from_args
    from problems.quadrotor.derivative_choice import noise_summary
    from problems.quadrotor.final_model import NoUsableModel, method_summary
    from problems.quadrotor.physics import DerivativeSettings, simulate_dataset
    from problems.quadrotor.problem import QuadrotorProblem

    config, term_cfg, method_table = _load_config(args)
    termination = _termination(args, term_cfg)
    method_name = _method_name(args, method_table)
    method = _method(args, method_table, method_name)
    try:  # before any work: a bad flag combination is refused at once
        backend = backend_from_args(args)
    except ValueError as exc:  # e.g. --workers 2 with --backend serial
        raise UserError(str(exc)) from None
    check_output_dir(args.out)
    if args.resume and method_name != "smooth" and not (args.out / "checkpoint").exists():
        raise UserError(
            f"--resume: no checkpoint in {args.out / 'checkpoint'} (run once without --resume first)"
        )
    flight = None
    if args.data is not None:
        flight = load_flight_data(args.data, args)
        train = flight.dataset
        data_source = str(args.data)
    else:
        if args.derivatives is not None:
            raise UserError("--derivatives: only with --data (a flight log)")
        try:
            train = simulate_dataset("paper", dt=args.dt)
        except ValueError as exc:  # e.g. --dt 1e-9: billions of samples
            raise UserError(f"--dt {args.dt:g}: {exc}") from None
        data_source = f"simulated: paper trajectory, dt={args.dt}"
    validation = None
    if args.validate is not None:  # a test log gets the training log's derivative estimation
        chosen = flight.derivatives if flight is not None and flight.derivatives else None
        # a savgol window kept as a time span: the test log may be sampled at another rate
        settings = DerivativeSettings.from_dict(chosen).in_seconds(chosen["dt"]) if chosen else None
        validation = load_flight_data(args.validate, args, settings).dataset
    if flight is not None and flight.derivatives is not None:
        d = flight.derivatives
        print(
            f"derivatives: {d['spec']} ({d['chosen_by']}); {d['samples_in']} log samples, "
            f"{d['samples_kept']} with an estimate, every {d['decimation']} kept: "
            f"{d['samples_out']}",
            flush=True,
        )

    problem_kw: dict[str, Any] = {"refine": not args.no_refine, "source": data_source}
    if args.max_nfev is not None:
        problem_kw["max_nfev"] = args.max_nfev
    if method_name == "smooth":
        from experiments._identify_smooth import run_smooth

        if args.structure is not None:
            raise UserError("--structure: only with --method generalising (smooth chooses its own)")
        options = {**problem_kw, **method.problem_options()}
        lock_output_dir(args.out)  # one run at a time in --out, whatever the method
        if not args.resume:
            _remove_previous_outputs(args.out)
        run_smooth(args, train, validation, data_source, _true_params(args, train), options)
        return 0
    if method_name in PHYSICAL_METHODS:
        from experiments._identify_physical import run_physical

        lock_output_dir(args.out)  # one run at a time in --out, whatever the method
        _remove_previous_outputs(args.out)  # --resume is refused: no GA, no checkpoint
        lambdas_given = args.lambdas is not None or "lambdas" in (method_table or {})
        run_physical(
            args,
            method_name,
            train,
            validation,
            data_source,
            _true_params(args, train),
            method,
            lambdas=method.regulariser.lambdas if lambdas_given else None,
        )
        return 0
    smooth_ga = None  # a nested-choice GA: SmoothGA or GreyBoxGA
    lock_output_dir(args.out)  # one run at a time in --out: refused before the class search
    try:
        if method_name == "smooth-ga":
            from problems.quadrotor.smooth_ga import SmoothGA

            options = method.problem_options()
            knots = options.pop("structure")
            smooth_ga = SmoothGA.build(train, knots=knots, **options, **problem_kw)
            problem = smooth_ga.problem
        elif method_name == GREYBOX_GA:
            if args.plot:
                raise UserError("--plot: not with --method greybox-ga (no figures of it yet)")
            smooth_ga = _greybox_ga(train, method, method_table, args, data_source)
            problem = smooth_ga.problem
        else:
            problem = QuadrotorProblem.for_method(train, method, **problem_kw)
    except ValueError as exc:  # e.g. a hold-out split that leaves a part empty
        raise UserError(f"{data_source}: {exc}") from None
    truth = _true_params(args, train)

    out: Path = args.out
    ckpt = out / "checkpoint"
    if not args.resume:
        _remove_previous_outputs(out)
    out.mkdir(parents=True, exist_ok=True)

    from evo.progress import progress_callback

    progress = progress_callback(termination.generations, problem.objective_names, args.quiet)
    callbacks = [progress] if progress is not None else []
    described = method.describe()
    if method_name == GREYBOX_GA:
        described = (
            f"greybox-ga (knots {smooth_ga.knots.spec()}, nested hold-out "
            f"{smooth_ga.nested.spec()}; deterministic grey-box on the inner part: "
            f"{smooth_ga.reference.verdict()})"
        )
    elif smooth_ga is not None:
        mc = smooth_ga.choice.best.model_class
        described = (
            f"smooth-ga ({mc.family.spec}, entries {mc.to_dict()['entries']}, knots "
            f"{smooth_ga.knots.spec()} from {mc.knots}, nested hold-out "
            f"{smooth_ga.nested.spec()}; scoring {described})"
        )
    print(
        f"identifying on {data_source} ({len(train)} samples): method {described}, "
        f"{config.islands} islands x {config.island_size}, ranker {config.ranker}, "
        f"refine {'off' if args.no_refine else 'on'}, {termination.generations} generations, "
        f"backend {backend.name} x "
        + (f"{backend.workers}" if backend.workers is not None else "the cluster's CPUs"),
        flush=True,
    )
    start = time.perf_counter()
    # a full disk costs only what does not fit: a checkpoint that cannot be written is
    # reported and the run goes on (the previous checkpoint stays whole), then every output
    # that fits is written
    outputs = OutputSet(out)
    try:
        result = _run(
            problem=problem,
            config=config,
            termination=termination,
            seed=args.seed,
            backend=backend,
            checkpoint_dir=ckpt,
            checkpoint_every=args.checkpoint_every,
            resume=args.resume,
            callbacks=callbacks,
            initial_genes=smooth_ga.initial_genes if smooth_ga is not None else None,
            on_checkpoint_error=lambda exc: outputs.no_room("checkpoint/", exc),
        )
    finally:
        for cb in callbacks:
            cb.close()
        backend.close()
    wall = time.perf_counter() - start

    names = list(problem.objective_names)
    front_obj = np.asarray(result.front_objectives)
    provenance = {
        "data": data_source,
        "seed": args.seed,
        "ranker": config.ranker,
        "method": method.scoring,
        "generations": int(result.generations),
        "python": platform.python_version(),
    }
    choose = smooth_ga.final_model if smooth_ga is not None else problem.final_model
    try:
        final = choose(result.front_genes, front_obj, provenance)
    except NoUsableModel as exc:
        raise UserError(str(exc)) from None
    model, selection, best = final.model, final.selection, final.index
    outputs.write("model.json", lambda: model.save(out / "model.json"))

    from experiments._identify_report import model_assessment, rigid_body_report

    # training, test and D(q) errors, as every method reports them (the D(q) warning included)
    assessed = model_assessment(model, train, validation, truth, args.validate)
    training = assessed["training"]
    # the delivered model's objectives: the front's row, or (index -1) the class search's own
    # point on all the training data, never the front's last row
    if best < 0:  # its own problem's objectives (its names: no count objective, say)
        chosen_obj = {k: float(v) for k, v in model.provenance["objectives"].items()}
    else:
        chosen_obj = dict(zip(names, map(float, front_obj[best]), strict=True))
    if method_name == GREYBOX_GA:
        described_method = smooth_ga.summary(selection)
    else:
        described_method = method_summary(problem, selection, method_name)
    log10_cond = chosen_obj.get("log10_cond")
    summary: dict[str, Any] = {
        "method": described_method,
        "training": training,
        "selection": selection,
        "mse": training["mse"],
        "max_abs_error": training["max_abs"],
        "condition_number": None if log10_cond is None else float(10.0**log10_cond),
        "log10_condition_number": log10_cond,
        "objectives": chosen_obj,
        "structure": model.structure_summary(),
        "n_linear": model.n_linear,
        "front_size": int(front_obj.shape[0]),
        "generations": int(result.generations),
        "evaluations": int(result.evaluations),
        "cache_hits": int(result.cache_hits),
        "wall_seconds": float(result.wall_seconds),
        "this_invocation_seconds": wall,
        "seed": args.seed,
        "data": data_source,
        "refine": not args.no_refine,
        "backend": backend.name,
        "workers": backend.workers,
        "config": config.to_dict(),
        "termination": termination.to_dict(),
        "population_digest": result.population_digest(),
        "paper": PAPER_RESULTS,
        "derivatives": flight.derivatives if flight is not None else None,
        "noise": noise_summary(flight.noise if flight is not None else None, selection),
    }
    # the paper's MSE target is an absolute number for the paper's data; on other data (other
    # units, other torque scale) reaching it means nothing, so it is not claimed
    summary["generation_reaching_paper_mse"] = (
        _first_generation_reaching(result.history, "mse", PAPER_RESULTS["mse"])
        if method.scoring == "paper" and args.data is None
        else None
    )
    summary["paper_target_applies"] = method.scoring == "paper" and args.data is None
    summary["inertia"] = assessed["inertia"]
    if validation is not None:
        test = assessed["test"]
        summary["test_range_coverage"] = _test_range_coverage(train, validation, args.validate)
        summary["test_data"] = assessed["test_data"]
        summary["test"] = test
        summary["validation_data"] = str(args.validate)
        summary["validation_mse"] = test["mse"]
        summary["validation_max_abs_error"] = test["max_abs"]
    summary["steep_transitions"] = _steep_transitions(model, train)
    summary["rigid_body"] = rigid_body_report(train, validation, truth, args.validate)

    outputs.write(
        "history.parquet", lambda: atomic_write_parquet(result.history, out / "history.parquet")
    )
    outputs.write(
        "front.parquet", lambda: atomic_write_parquet(result.front_frame(), out / "front.parquet")
    )
    if args.plot:
        from experiments._identify_plots import write_figures

        def figures() -> None:
            figs = write_figures(
                model,
                train,
                result.history,
                out,
                params=truth[0] if truth is not None else None,
                objective=names[0],
            )
            summary["figures"] = [str(f) for f in figs]

        outputs.write("figures", figures)
    outputs.write("summary.json", lambda: atomic_write_json(summary, out / "summary.json"))
    print(_comparison_table(summary))
    outputs.finish()
    print(
        f"outputs in {out}/ (summary.json, model.json, history.parquet, front.parquet"
        f"{', figures' if args.plot else ''})"
    )
    return 0


def _greybox_ga(train, method, table, args, data_source: str):
    """The :class:`~problems.quadrotor.greybox_ga.GreyBoxGA` of ``train`` with the method's
    hold-out, evaluation subset and (if given) strengths."""
    from problems.quadrotor.greybox import GREYBOX_LAMBDAS
    from problems.quadrotor.greybox_ga import GreyBoxGA

    if method.holdout is None:
        raise UserError(
            "--holdout none: greybox-ga scores corrections on held-out data; give a split "
            "(e.g. folds:blocks=8)"
        )
    given = args.lambdas is not None or "lambdas" in (table or {})
    return GreyBoxGA.build(
        train,
        lambdas=method.regulariser.lambdas if given else GREYBOX_LAMBDAS,
        holdout=method.holdout,
        evaluation_samples=method.evaluation_samples,
        source=data_source,
    )


def _method_name(args, table=None) -> str:
    """``--method``, else the ``[method]`` table's ``method``, else :data:`DEFAULT_METHOD`."""
    name = args.method or (table or {}).get("method") or DEFAULT_METHOD
    if name not in METHODS:
        raise UserError(
            f"--config {args.config} [method] method: must be one of {list(METHODS)}; got {name!r}"
        )
    return name


def _method(args, table=None, name: str | None = None):
    """The :class:`IdentificationMethod` of ``--config``'s ``[method]`` table, overridden by
    ``--method`` and the method flags the user gave; the model-class methods (``smooth``,
    ``smooth-ga``) score chromosomes by the generalising method, and the physical ones
    (``rigid-body``, ``greybox``) take its hold-out and evaluation subset (the flags they have
    no use for are refused)."""
    from problems.quadrotor.method import GENERALISING_FIELDS, IdentificationMethod, MethodError

    # the method flags' dest names are the method's option names
    given = {k: getattr(args, k) for k in GENERALISING_FIELDS if getattr(args, k) is not None}
    name = name or _method_name(args, table)
    scored_as_generalising = name in (*MODEL_CLASS_METHODS, *PHYSICAL_METHODS, GREYBOX_GA)
    given["method"] = "generalising" if scored_as_generalising else name

    def where(field: str) -> str:
        if field in given:
            return "--" + field.replace("_", "-")
        return f"--config {args.config} [method] {field}"

    try:
        method = IdentificationMethod.from_dict({**(table or {}), **given})
    except MethodError as exc:
        if exc.rule == "generalising-only":
            raise UserError(
                f"{', '.join(map(where, exc.fields))}: only with --method generalising"
            ) from None
        if exc.rule == "paper-method" and {"holdout", "regularisation"} <= set(given):
            raise UserError(
                "--holdout none with --regularisation none is the paper's method: use "
                "--method paper"
            ) from None
        raise UserError(f"{where(exc.field)}: {exc}") from None
    if name in (*PHYSICAL_METHODS, GREYBOX_GA):
        from experiments._identify_physical import check_physical_flags

        fields = [k for k in {**(table or {}), **given} if k in GENERALISING_FIELDS]
        check_physical_flags(name, fields, args, where)
    return method


def _true_params(args, train):
    """``(QuadrotorParams, source)`` of the truth, or None when it is not known."""
    from problems.quadrotor.physics import QuadrotorParams, simulation_params

    if args.true_inertia is not None:
        ix, iy, iz = args.true_inertia
        try:
            return QuadrotorParams(Ix=ix, Iy=iy, Iz=iz), "--true-inertia"
        except ValueError as exc:
            raise UserError(f"--true-inertia: {exc}") from None
    params = simulation_params(train)
    return None if params is None else (params, "the data set's simulation parameters")


#: What a fresh run (no ``--resume``) writes into ``--out``, removed before it starts so an
#: interrupted run never leaves an earlier run's results beside its own checkpoint.
OUTPUT_NAMES = (
    "summary.json",
    "model.json",
    "history.parquet",
    "front.parquet",
    "partitions.png",
    "torque_error.png",
    "inertia_entries.png",
    "inertia_error.png",
    "convergence.png",
    "checkpoint/checkpoint.npz",
    "checkpoint/checkpoint.json",
)


def _remove_previous_outputs(out: Path) -> None:
    """Remove an earlier run's outputs from ``out`` (only the files this command writes)."""
    found = [out / name for name in OUTPUT_NAMES if (out / name).is_file()]
    if not found:
        return
    for path in found:
        path.unlink()
    print(
        f"note: {out} held an earlier run; its outputs ({', '.join(p.name for p in found)}) "
        "were removed (use --resume to continue a run instead)",
        flush=True,
    )


def _steep_transitions(model, train) -> list[dict]:
    """The model's too narrow membership transitions; warns of them."""
    from problems.quadrotor.assessment import steep_transition_warning, steep_transitions

    steep = steep_transitions(model, train)
    warning = steep_transition_warning(steep)
    if warning is not None:
        print(f"warning: {warning} (summary.json: steep_transitions)", file=sys.stderr, flush=True)
    return steep


def _test_range_coverage(train, test, path) -> dict[str, float]:
    """How far the test set leaves the training (phi, theta) range; warns when it does."""
    from problems.quadrotor.cases import range_coverage

    cov = range_coverage(train, test)
    report = cov.to_dict()
    if cov.fraction_outside > 0:
        print(
            f"warning: --validate {path}: {100 * cov.fraction_outside:.1f} % of the test samples "
            f"lie outside the training (phi, theta) range, by up to {100 * cov.max_excess:.1f} % "
            "of its width; the model extrapolates there (summary.json: test_range_coverage)",
            file=sys.stderr,
            flush=True,
        )
    return report


def _run(**kwargs):
    """``evo.run``, with a checkpoint from another run, or a bad one, as a user error."""
    import evo
    from evo.checkpoint import CheckpointError
    from evo.engine import CheckpointMismatchError

    try:
        return evo.run(**kwargs)
    except CheckpointMismatchError as exc:
        raise UserError(
            f"--resume: the checkpoint in {kwargs['checkpoint_dir']} is from a different run: "
            f"{exc.explain(kwargs['problem'])}"
        ) from None
    except CheckpointError as exc:
        raise UserError(f"--resume: {exc}") from None


def _first_generation_reaching(history, objective: str, target: float) -> int | None:
    col = f"best_{objective}"
    if history is None or col not in history:
        return None
    per_gen = history.groupby("generation")[col].min()
    hit = per_gen[per_gen <= target]
    return int(hit.index[0]) if len(hit) else None


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.3g} %"


def _structure_text(structure: dict) -> str:
    """``D13 5, D22 3, D23 4x5, ...``: the memberships of each fuzzy entry."""
    return ", ".join(
        f"{name} {'x'.join(map(str, e['memberships']))}"
        for name, e in structure.items()
        if e["memberships"]
    )


def _comparison_table(s: dict) -> str:
    generalising = s["method"]["name"] != "paper"
    rows = [
        ("method", s["method"]["name"], "training error only"),
        ("training MSE (Nm^2)", f"{s['training']['mse']:.3e}", f"~{PAPER_RESULTS['mse']:.0e}"),
        (
            "training max |torque error| (Nm)",
            f"{s['training']['max_abs']:.3e}",
            f"< {PAPER_RESULTS['max_abs_error']}",
        ),
        ("training relative RMS error", _pct(s["training"]["relative_rms"]), "< 0.1 %"),
    ]
    sel = s.get("selection") or {}
    if generalising and "relative_rms" in sel:
        rows.append(
            (f"held-out relative RMS error ({sel['kind']})", _pct(sel["relative_rms"]), "-")
        )
    if generalising:
        strength = sel.get("regularisation", 0.0)
        # None: greybox-ga delivered the rigid body alone (an infinite strength, no correction)
        text = "inf (no correction)" if strength is None else f"{strength:.0e}"
        rows.append(("regularisation strength", text, "-"))
    rows.append(
        (
            "memberships per entry (consequents)",
            _structure_text(s["structure"]) + f" ({s['n_linear']})",
            "D13 5, D22 5, D23 5x5, D33 5x5 (172)",
        )
    )
    if "test" in s:
        rows += [
            ("test relative RMS error", _pct(s["test"]["relative_rms"]), "not reported"),
            ("test MSE (Nm^2)", f"{s['test']['mse']:.3e}", "not reported"),
            ("test max |torque error| (Nm)", f"{s['test']['max_abs']:.3e}", "not reported"),
        ]
    inertia = s.get("inertia")
    if inertia:
        rows += [
            (
                "worst D(q) entry error (% of max |J|)",
                f"{inertia['worst_entry']} {_pct(inertia['worst_scaled'])}",
                "not reported",
            ),
            (
                "smallest eigenvalue of D(q) (kg m^2)",
                f"{inertia['min_eigenvalue']:.3g}"
                + ("" if inertia["positive_definite"] else " NOT POSITIVE DEFINITE"),
                "not reported",
            ),
        ]
    rigid = s.get("rigid_body")
    if rigid:
        part = "test" if "test" in rigid else "training"
        rows.append(
            (
                f"rigid-body white-box {part} relative RMS error",
                _pct(rigid[part]["relative_rms"]),
                "not reported",
            )
        )
    d = s.get("derivatives")
    if d:
        rows.append(
            (f"derivatives ({d['chosen_by']})", d["spec"], "exact (simulated)"),
        )
        rows.append(
            (
                "samples: log / estimated / used",
                f"{d['samples_in']} / {d['samples_kept']} / {d['samples_out']}",
                "-",
            )
        )
    noise = s.get("noise")
    if noise:
        if noise["angle_std"] is not None:
            rows.append(
                (
                    "estimated attitude noise (mrad)",
                    ", ".join(f"{1e3 * v:.3g}" for v in noise["angle_std"]),
                    "-",
                )
            )
        rows.append(("torque noise floor (relative RMS)", _pct(noise["relative_rms"]), "-"))
        ratio = noise["held_out_over_floor"]
        rows.append(
            (
                "held-out error / noise floor",
                "-"
                if ratio is None
                else f"{ratio:.2f} ({'reached' if noise['reached'] else 'not reached'})",
                "-",
            )
        )
    if s["log10_condition_number"] is not None:  # greybox-ga's objectives have none
        rows.append(("condition number of A", f"1e{s['log10_condition_number']:.1f}", "~1e38"))
    rows.append(("generations", str(s["generations"]), "~50 to converge"))
    if not generalising:
        reached = s["generation_reaching_paper_mse"]
        if not s.get("paper_target_applies", True):
            reached_text = "n/a (not the paper's data)"
        else:
            reached_text = "never" if reached is None else str(reached)
        rows.append(("first generation with MSE <= 5e-7", reached_text, "-"))
    rows += [
        ("evaluations (cache hits)", f"{s['evaluations']} ({s['cache_hits']})", "-"),
        ("wall time (s)", f"{s['wall_seconds']:.1f}", "-"),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows + [("", "this run", "")])
    lines = [f"{'':{w0}}  {'this run':>{w1}}  Nemes (2016)"]
    lines += [f"{a:{w0}}  {b:>{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)


if __name__ == "__main__":
    run_main(main)
