"""``python -m experiments.identify``: one fuzzy-genetic identification run (Nemes 2016).

Defaults reproduce the paper: its simulated data (paper trajectory and parameters, dt = 0.01 s),
the ``nemes2016`` GA preset (5 islands of 25, quantity-dominance ranking, ...), variable-projection
refinement with Lamarckian write-back, 50 generations. A user's data set (``--data``), a held-out
validation set (``--validate``), another ranker, a TOML configuration and any backend can be given.

Writes to ``--out`` (default ``results/identify``): ``summary.json``, ``model.json`` (loadable with
``problems.quadrotor.identify.load_model``), ``history.parquet``, ``front.parquet``, a checkpoint
(``--resume`` continues from it) and, with ``--plot``, the paper's figures and convergence curves.
"""

from __future__ import annotations

import argparse
import platform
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
from experiments._results import atomic_write_json, atomic_write_parquet

__all__ = ["PAPER_RESULTS", "main", "build_parser"]

DEFAULT_OUT = Path("results") / "identify"

#: What Nemes (2016) reports for the non-dominated chromosomes (training data only).
PAPER_RESULTS = {
    "mse": 5e-7,
    "max_abs_error": 0.005,
    "condition_number": 1e38,
    "generations": 50,
}


def build_parser() -> argparse.ArgumentParser:
    from evo.backends.cli import add_backend_arguments

    p = ArgumentParser(
        prog="python -m experiments.identify",
        description=(
            "One fuzzy-genetic identification run of the quadrotor inertia matrix. Defaults "
            "reproduce Nemes (2016): paper data, nemes2016 preset, quantity-dominance ranking, "
            "variable-projection refinement, 50 generations."
        ),
    )
    p.add_argument(
        "--data",
        type=existing_file,
        default=None,
        help="training data set (.parquet or .csv in the experiments.simulate schema); "
        "default: the paper's simulated data",
    )
    p.add_argument(
        "--dt",
        type=positive_float,
        default=0.01,
        help="sample time of the default paper data, s (ignored with --data)",
    )
    p.add_argument(
        "--validate",
        type=existing_file,
        default=None,
        help="held-out data set: validation errors of the identified model are reported",
    )
    p.add_argument(
        "--ranker",
        default=None,
        help="ranker (block, slice, quantity, weighted-sum); default: the config's",
    )
    p.add_argument(
        "--generations",
        type=non_negative_int,
        default=50,
        help="generations to run (counted from the start, including before a resume)",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of the whole run")
    p.add_argument(
        "--config",
        type=existing_file,
        default=None,
        help="TOML file with [ga] (and optionally [termination]) tables",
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
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_backend_arguments(p)
    return p


def _load_config(args):
    from evo.config import ConfigError, load_toml, preset

    term_cfg = None
    if args.config is not None:
        try:
            config, term_cfg = load_toml(args.config)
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
    return config, term_cfg


def _termination(args, term_cfg):
    from evo.config import Termination

    d = term_cfg.to_dict() if term_cfg is not None else {}
    d["generations"] = args.generations
    return Termination.from_dict(d)


def _errors(model, arrays) -> tuple[float, float]:
    _, q, dq, ddq, tau = arrays
    err = model.torque(q, dq, ddq) - tau
    return float(np.mean(err**2)), float(np.max(np.abs(err)))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from evo.backends.cli import backend_from_args
    from problems.quadrotor.data import dataset_arrays, load_dataset, simulate_dataset
    from problems.quadrotor.fuzzy_model import fit_model
    from problems.quadrotor.problem import QuadrotorProblem

    config, term_cfg = _load_config(args)
    termination = _termination(args, term_cfg)
    if args.data is not None:
        train = load_dataset(args.data)
        data_source = str(args.data)
    else:
        train = simulate_dataset("paper", dt=args.dt)
        data_source = f"simulated: paper trajectory, dt={args.dt}"
    validation = load_dataset(args.validate) if args.validate is not None else None

    problem_kw: dict[str, Any] = {"refine": not args.no_refine}
    if args.max_nfev is not None:
        problem_kw["max_nfev"] = args.max_nfev
    problem = QuadrotorProblem.from_dataset(train, **problem_kw)

    out: Path = args.out
    ckpt = out / "checkpoint"
    if args.resume and not ckpt.exists():
        raise UserError(f"--resume: no checkpoint in {ckpt} (run once without --resume first)")
    if not args.resume and (out / "summary.json").exists() and ckpt.exists():
        print(f"note: {out} holds an earlier run; it is replaced (use --resume to continue it)")
    out.mkdir(parents=True, exist_ok=True)

    callbacks = []
    if not args.no_progress:
        from evo.progress import ProgressBar

        callbacks.append(
            ProgressBar(
                total_generations=termination.generations,
                objective_names=problem.objective_names,
            )
        )
    try:
        backend = backend_from_args(args)
    except ValueError as exc:  # a flag combination, e.g. --workers 2 with --backend serial
        raise UserError(str(exc)) from None
    print(
        f"identifying on {data_source} ({len(train)} samples): {config.islands} islands x "
        f"{config.island_size}, ranker {config.ranker}, refine {'off' if args.no_refine else 'on'}, "
        f"{termination.generations} generations, backend {backend.name} x {backend.workers}",
        flush=True,
    )
    start = time.perf_counter()
    try:
        result = _run(
            problem,
            config,
            termination,
            seed=args.seed,
            backend=backend,
            checkpoint_dir=ckpt,
            checkpoint_every=args.checkpoint_every,
            resume=args.resume,
            callbacks=callbacks,
        )
    finally:
        for cb in callbacks:
            cb.close()
        backend.close()
    wall = time.perf_counter() - start

    names = list(problem.objective_names)
    front_obj = np.asarray(result.front_objectives)
    front_genes = np.asarray(result.front_genes)
    best = int(np.nanargmin(front_obj[:, names.index("mse")]))
    provenance = {
        "data": data_source,
        "seed": args.seed,
        "ranker": config.ranker,
        "generations": int(result.generations),
        "objectives": dict(zip(names, map(float, front_obj[best]), strict=True)),
        "genes": front_genes[best].tolist(),
        "python": platform.python_version(),
    }
    model = fit_model(front_genes[best], problem.data, refine=False, provenance=provenance)
    model.save(out / "model.json")

    train_mse, train_max = _errors(model, dataset_arrays(train))
    summary: dict[str, Any] = {
        "mse": train_mse,
        "max_abs_error": train_max,
        "condition_number": float(10.0 ** front_obj[best, names.index("log10_cond")]),
        "log10_condition_number": float(front_obj[best, names.index("log10_cond")]),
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
    }
    reached = _first_generation_reaching(result.history, "mse", PAPER_RESULTS["mse"])
    summary["generation_reaching_paper_mse"] = reached
    if validation is not None:
        val_mse, val_max = _errors(model, dataset_arrays(validation))
        summary["validation_data"] = str(args.validate)
        summary["validation_mse"] = val_mse
        summary["validation_max_abs_error"] = val_max

    atomic_write_parquet(result.history, out / "history.parquet")
    atomic_write_parquet(result.front_frame(), out / "front.parquet")
    if args.plot:
        from experiments._identify_plots import write_figures

        figs = write_figures(model, train, result.history, out)
        summary["figures"] = [str(f) for f in figs]
    atomic_write_json(summary, out / "summary.json")
    print(_comparison_table(summary))
    print(
        f"outputs in {out}/ (summary.json, model.json, history.parquet, front.parquet"
        f"{', figures' if args.plot else ''})"
    )
    return 0


def _run(*args, **kwargs):
    """``evo.run``, with a checkpoint from another run reported as a user error."""
    import evo
    from evo.engine import CheckpointMismatchError

    try:
        return evo.run(*args, **kwargs)
    except CheckpointMismatchError as exc:
        raise UserError(f"--resume: the checkpoint is from a different run: {exc}") from None


def _first_generation_reaching(history, objective: str, target: float) -> int | None:
    col = f"best_{objective}"
    if history is None or col not in history:
        return None
    per_gen = history.groupby("generation")[col].min()
    hit = per_gen[per_gen <= target]
    return int(hit.index[0]) if len(hit) else None


def _comparison_table(s: dict) -> str:
    rows = [
        ("mean square error (Nm^2)", f"{s['mse']:.3e}", f"~{PAPER_RESULTS['mse']:.0e}"),
        (
            "max |torque error| (Nm)",
            f"{s['max_abs_error']:.3e}",
            f"< {PAPER_RESULTS['max_abs_error']}",
        ),
        ("condition number of A", f"1e{s['log10_condition_number']:.1f}", "~1e38"),
        ("generations", str(s["generations"]), "~50 to converge"),
        (
            "first generation with MSE <= 5e-7",
            "never"
            if s["generation_reaching_paper_mse"] is None
            else str(s["generation_reaching_paper_mse"]),
            "-",
        ),
        ("evaluations (cache hits)", f"{s['evaluations']} ({s['cache_hits']})", "-"),
        ("wall time (s)", f"{s['wall_seconds']:.1f}", "-"),
    ]
    if "validation_mse" in s:
        rows.append(("validation MSE (Nm^2)", f"{s['validation_mse']:.3e}", "not reported"))
        rows.append(
            ("validation max |error| (Nm)", f"{s['validation_max_abs_error']:.3e}", "not reported")
        )
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows + [("", "this run", "")])
    lines = [f"{'':{w0}}  {'this run':>{w1}}  Nemes (2016)"]
    lines += [f"{a:{w0}}  {b:>{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)


if __name__ == "__main__":
    run_main(main)
